"""Unit conversion factors, written once: multiply a value in the unit on the right to get the left.

lenssim carries units in names (``focal_length_mm``, ``focus_distance_m``, ``wavelength_nm``) and
converts with these factors instead of bare literals, so that ``x_mm = x_m * MM_PER_M`` reads as
a unit check. Plain floats (Python ``float``, not numpy scalars: the camera plugin multiplies them
with drjit arrays). No imports: usable from every layer, with or without mitsuba.

Physical constants (Planck's h, the speed of light c) live in :mod:`lenssim.pipeline.electrons`,
the one module that turns irradiance into photons.

Examples
--------
>>> 50.0 / MM_PER_M  # a 50 mm focal length in metres
0.05
>>> 540.0 * MM_PER_NM  # a wavelength of 540 nm in mm
0.00054
>>> MM2_PER_M2 == MM_PER_M**2
True
"""

from __future__ import annotations

__all__ = [
    "MM2_PER_M2",
    "MM_PER_M",
    "MM_PER_NM",
    "MM_PER_UM",
    "M_PER_NM",
    "M_PER_UM",
    "NM_PER_M",
    "NM_PER_MM",
    "UM_PER_M",
    "UM_PER_MM",
]

#: Millimetres per metre.
MM_PER_M: float = 1000.0
#: Micrometres per millimetre.
UM_PER_MM: float = 1000.0
#: Nanometres per millimetre.
NM_PER_MM: float = 1.0e6
#: Micrometres per metre.
UM_PER_M: float = 1.0e6
#: Nanometres per metre.
NM_PER_M: float = 1.0e9
#: Square millimetres per square metre (areas).
MM2_PER_M2: float = MM_PER_M * MM_PER_M

#: Millimetres per micrometre.
MM_PER_UM: float = 1.0e-3
#: Millimetres per nanometre.
MM_PER_NM: float = 1.0e-6
#: Metres per micrometre.
M_PER_UM: float = 1.0e-6
#: Metres per nanometre.
M_PER_NM: float = 1.0e-9
