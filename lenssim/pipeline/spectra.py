"""Spectra and colorimetry: camera sensitivities, illuminants, ColorChecker references, ΔE2000.

Everything spectral or colorimetric is colour-science's (:mod:`colour`): the camera sensitivity
datasets (:data:`colour.MSDS_CAMERA_SENSITIVITIES`) or a CSV file of them, the illuminants
(:data:`colour.SDS_ILLUMINANTS`), the ColorChecker reflectances (:data:`COLORCHECKER` of
:data:`colour.SDS_COLOURCHECKERS`), the CIE 1931 2° observer and CIE ΔE2000. This module chooses
the conventions once; the colour-correction fit built on it is
:mod:`lenssim.pipeline.colour_correction`.

- **Camera RGB** of a reflectance R under an illuminant S is the energy integral
  ∫ R(λ) S(λ) s_c(λ) dλ with the camera's relative spectral sensitivities s_c, on the camera's own
  wavelength samples (trapezoidal rule). The colour-science datasets are measured against
  radiant power, so this is proportional, channel by channel, to the photoelectrons of
  :func:`lenssim.pipeline.electrons.electrons_from_spectral_irradiance` with the quantum
  efficiencies of :func:`quantum_efficiency_curves`; a white balance absorbs the constant.
- **XYZ** is relative colorimetry: CIE 1931 2°, normalised so that the perfect white diffuser
  under the illuminant has Y = 1. CIELAB and ΔE2000 use that white as reference white.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import colour
import numpy as np
from colour.characterisation import RGB_CameraSensitivities
from colour.colorimetry import sds_and_msds_to_msds
from colour.utilities import suppress_warnings
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "COLORCHECKER",
    "CSV_COLUMNS",
    "NEUTRAL_PATCHES",
    "OBSERVER",
    "WHITE_PATCH",
    "ColorCheckerReference",
    "camera_rgb",
    "camera_sensitivities",
    "colorchecker_reference",
    "delta_e2000_from_xyz",
    "illuminant_sd",
    "load_sensitivities_csv",
    "quantum_efficiency_curves",
    "resolve_sensitivities",
    "white_xyz",
    "whitepoint_xy",
]

#: The colour-matching functions of all colorimetry here.
OBSERVER = "CIE 1931 2 Degree Standard Observer"

#: The ColorChecker reflectance set of colour-science used for the fit and the ΔE reference:
#: the one name of it in the pipeline and its tests.
COLORCHECKER = "ColorChecker N Ohta"

#: The six neutral patches (white 9.5 to black 2) are the last row of the chart: indices 18–23.
NEUTRAL_PATCHES = slice(18, 24)

#: Index of the white patch (white 9.5 (.05 D)), the brightest neutral.
WHITE_PATCH = 18

#: Columns of a sensitivity CSV file (a header line, any order).
CSV_COLUMNS = ("wavelength_nm", "r", "g", "b")

Spectrum = colour.SpectralDistribution | colour.MultiSpectralDistributions


# --- spectra -------------------------------------------------------------------------------------


def camera_sensitivities(name: str) -> RGB_CameraSensitivities:
    """A camera's relative RGB spectral sensitivities from colour-science's datasets.

    Parameters
    ----------
    name : str
        A key of :data:`colour.MSDS_CAMERA_SENSITIVITIES`, for example ``"Nikon 5100 (NPL)"``.

    Returns
    -------
    colour.characterisation.RGB_CameraSensitivities
        A copy (the dataset is left untouched), each channel peaking at 1.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known cameras.

    References
    ----------
    .. [1] Darrodi, M. M., Finlayson, G., Goodman, T., & Mackiewicz, M. (2015). Reference data set
       for camera spectral sensitivity estimation. JOSA A, 32(3), 381–391 (the NPL datasets).

    Examples
    --------
    >>> camera_sensitivities("Nikon 5100 (NPL)").shape
    SpectralShape(380.0, 780.0, 5.0)
    """
    known = list(colour.MSDS_CAMERA_SENSITIVITIES)
    if not isinstance(name, str) or name not in colour.MSDS_CAMERA_SENSITIVITIES:
        raise ValueError(
            f"unknown camera sensitivities {name!r}; known cameras: {', '.join(known)} "
            "(or give a CSV file with columns wavelength_nm, r, g, b)"
        )
    return colour.MSDS_CAMERA_SENSITIVITIES[name].copy()


def load_sensitivities_csv(path: str | os.PathLike[str]) -> RGB_CameraSensitivities:
    """Read RGB spectral sensitivities from a CSV file.

    Parameters
    ----------
    path : str or path-like
        A text file with a header line naming the columns ``wavelength_nm, r, g, b`` (any order,
        case and surrounding spaces ignored) and one row per wavelength: wavelengths in nanometres,
        strictly increasing (not necessarily evenly spaced), sensitivities non-negative, in any
        consistent relative unit per unit radiant power.

    Returns
    -------
    colour.characterisation.RGB_CameraSensitivities
        Named after the file's stem; linear interpolation between the samples and zero outside
        them (a filter passes nothing where it was not measured).

    Raises
    ------
    ValueError
        When the columns are not those four, a row has the wrong number of fields, a value is not
        a finite number, a sensitivity is negative, a channel is zero everywhere, the wavelengths
        are not strictly increasing, or there are fewer than two rows. The message names the file
        and line.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp) / "cam.csv"
    ...     _ = path.write_text("wavelength_nm,r,g,b\\n400,0,0,1\\n550,0,1,0\\n700,1,0,0\\n")
    ...     sens = load_sensitivities_csv(path)
    >>> sens.wavelengths
    array([400., 550., 700.])
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as error:
        raise ValueError(f"{path}: cannot read the sensitivity file ({error.strerror})") from error
    # Keep each non-blank row with its line number, for messages that point into the file.
    numbered = [
        (line, row)
        for line, row in enumerate(csv.reader(text.splitlines()), start=1)
        if any(cell.strip() for cell in row)
    ]
    if not numbered:
        raise ValueError(f"{path}: the file is empty; expected a header {', '.join(CSV_COLUMNS)}")
    lines = [line for line, _ in numbered]
    rows = [row for _, row in numbered]
    header = [cell.strip().lower() for cell in rows[0]]
    if sorted(header) != sorted(CSV_COLUMNS):
        raise ValueError(
            f"{path}:{lines[0]}: the columns must be {', '.join(CSV_COLUMNS)}, got {', '.join(header)}"
        )
    order = [header.index(column) for column in CSV_COLUMNS]
    data = np.empty((len(rows) - 1, 4))
    for k, (row, line) in enumerate(zip(rows[1:], lines[1:], strict=True)):
        if len(row) != 4:
            raise ValueError(f"{path}:{line}: expected 4 values, got {len(row)}")
        for j, column in zip(order, CSV_COLUMNS, strict=True):
            cell = row[j].strip()
            try:
                value = float(cell)
            except ValueError:
                raise ValueError(f"{path}:{line}: {column} {cell!r} is not a number") from None
            if not np.isfinite(value):
                raise ValueError(f"{path}:{line}: {column} {cell!r} is not finite")
            data[k, CSV_COLUMNS.index(column)] = value
    if data.shape[0] < 2:
        raise ValueError(f"{path}: at least two wavelengths are needed, got {data.shape[0]}")
    wavelengths_nm, values = data[:, 0], data[:, 1:]
    steps = np.diff(wavelengths_nm)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise ValueError(
            f"{path}:{lines[k + 1]}: wavelength_nm must be strictly increasing, "
            f"got {wavelengths_nm[k]:g} after {wavelengths_nm[k - 1]:g}"
        )
    if np.any(wavelengths_nm <= 0):
        raise ValueError(f"{path}: wavelength_nm must be positive")
    if np.any(values < 0):
        k, c = np.argwhere(values < 0)[0]
        raise ValueError(
            f"{path}:{lines[k + 1]}: {CSV_COLUMNS[c + 1]} must be non-negative, got {values[k, c]:g}"
        )
    for c, column in enumerate(CSV_COLUMNS[1:]):
        if not np.any(values[:, c] > 0):
            raise ValueError(f"{path}: channel {column} is zero at every wavelength")
    return RGB_CameraSensitivities(
        values,
        wavelengths_nm,
        name=path.stem,
        interpolator=colour.LinearInterpolator,
        extrapolator_kwargs={"method": "Constant", "left": 0.0, "right": 0.0},
    )


def resolve_sensitivities(sensitivities: str | os.PathLike[str] | Spectrum) -> RGB_CameraSensitivities:
    """Sensitivities from a camera name, a CSV path or a three-channel MultiSpectralDistributions."""
    if isinstance(sensitivities, colour.MultiSpectralDistributions):
        if sensitivities.values.shape[1] != 3:
            raise ValueError(f"sensitivities must have three channels, got {sensitivities.values.shape[1]}")
        return sensitivities
    if isinstance(sensitivities, os.PathLike) or (
        isinstance(sensitivities, str) and sensitivities.lower().endswith(".csv")
    ):
        return load_sensitivities_csv(sensitivities)
    return camera_sensitivities(sensitivities)


def illuminant_sd(illuminant: str | colour.SpectralDistribution) -> colour.SpectralDistribution:
    """The spectral power distribution of an illuminant, by CIE name or as given.

    Parameters
    ----------
    illuminant : str or colour.SpectralDistribution
        A key of :data:`colour.SDS_ILLUMINANTS` ("D65", "D50", "A", "FL2", …) or a spectrum.

    Returns
    -------
    colour.SpectralDistribution
        A copy of the named illuminant, or the spectrum itself.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known illuminants.

    Examples
    --------
    >>> illuminant_sd("D65").shape
    SpectralShape(300.0, 780.0, 5.0)
    """
    if isinstance(illuminant, colour.SpectralDistribution):
        return illuminant
    if isinstance(illuminant, str) and illuminant in colour.SDS_ILLUMINANTS:
        return colour.SDS_ILLUMINANTS[illuminant].copy()
    known = ", ".join(name for name in colour.SDS_ILLUMINANTS if not name.startswith("ISO"))
    raise ValueError(f"unknown illuminant {illuminant!r}; known illuminants: {known}")


def _as_msds(
    spectra: Spectrum | Mapping | Sequence | ArrayLike, wavelengths_nm: ArrayLike | None
) -> tuple[colour.MultiSpectralDistributions | None, bool]:
    """Reflectances as one MultiSpectralDistributions, and whether a single one was given.

    ``None`` stands for a scalar, spectrally flat reflectance (defined at every wavelength).
    """
    if isinstance(spectra, colour.SpectralDistribution):
        return sds_and_msds_to_msds([spectra]), True
    if isinstance(spectra, colour.MultiSpectralDistributions):
        return spectra, False
    if isinstance(spectra, Mapping):
        return sds_and_msds_to_msds(list(spectra.values())), False
    if (
        isinstance(spectra, Sequence)
        and spectra
        and all(isinstance(s, colour.SpectralDistribution) for s in spectra)
    ):
        return sds_and_msds_to_msds(list(spectra)), False
    values = np.asarray(spectra, dtype=np.float64)
    if values.ndim == 0:
        return None, True  # a spectrally flat reflectance: camera_rgb fills it in on its grid
    if wavelengths_nm is None:
        raise ValueError("reflectances given as an array need wavelengths_nm")
    wavelengths_nm = np.asarray(wavelengths_nm, dtype=np.float64)
    single = values.ndim == 1
    values = np.atleast_2d(values)
    if values.ndim != 2 or values.shape[1] != wavelengths_nm.size:
        raise ValueError(
            f"reflectances must have shape (N, {wavelengths_nm.size}) to match wavelengths_nm, "
            f"got {np.shape(spectra)}"
        )
    msds = colour.MultiSpectralDistributions(
        values.T,
        wavelengths_nm,
        labels=[f"reflectance {i}" for i in range(values.shape[0])],
        interpolator=colour.LinearInterpolator,
    )
    return msds, single


def _common_shape(*spectra: Spectrum, interval_nm: float) -> colour.SpectralShape:
    """The grid of step ``interval_nm`` over the wavelengths where all spectra are defined."""
    start = max(float(s.wavelengths[0]) for s in spectra)
    end = min(float(s.wavelengths[-1]) for s in spectra)
    if end <= start:
        raise ValueError(f"the spectra share no wavelength range (overlap {start:g}–{end:g} nm)")
    steps = np.floor((end - start) / interval_nm + 1e-9)
    return colour.SpectralShape(start, start + steps * interval_nm, interval_nm)


def camera_rgb(
    reflectances: Spectrum | Mapping | Sequence | ArrayLike,
    illuminant: str | colour.SpectralDistribution,
    sensitivities: str | os.PathLike[str] | Spectrum,
    wavelengths_nm: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Camera RGB of reflecting surfaces under an illuminant: the spectral integral.

    Parameters
    ----------
    reflectances : SpectralDistribution, MultiSpectralDistributions, mapping or sequence of them, \
or array_like
        Spectral reflectances in [0, 1]. An array is (N, n_λ) or (n_λ,) on ``wavelengths_nm``; a
        scalar is a spectrally flat reflectance (1.0: the perfect white diffuser).
    illuminant : str or SpectralDistribution
        The illuminant's spectral power distribution (see :func:`illuminant_sd`).
    sensitivities : str, path or MultiSpectralDistributions
        A camera of :data:`colour.MSDS_CAMERA_SENSITIVITIES`, a CSV file
        (:func:`load_sensitivities_csv`) or three spectral sensitivities.
    wavelengths_nm : array_like, optional
        Wavelengths of an array of reflectances, in nanometres.

    Returns
    -------
    ndarray, shape (N, 3) or (3,)
        Camera R, G, B (relative units; (3,) for a single reflectance).

    Notes
    -----
    .. math:: C_c = \\int R(\\lambda)\\, S(\\lambda)\\, s_c(\\lambda)\\, d\\lambda

    evaluated with the trapezoidal rule on a common :class:`colour.SpectralShape`: the camera's
    sampling interval, over the wavelengths where the sensitivities, the illuminant and the
    reflectances are all defined (colour-science's ``align`` interpolates each onto it; nothing is
    extrapolated).

    Examples
    --------
    The perfect white under D65, as the Nikon 5100 sees it:

    >>> white = camera_rgb(1.0, "D65", "Nikon 5100 (NPL)")
    >>> (white / white[1]).round(3)
    array([0.581, 1.   , 0.853])
    """
    sens = resolve_sensitivities(sensitivities)
    ill = illuminant_sd(illuminant)
    msds, single = _as_msds(reflectances, wavelengths_nm)
    interval_nm = float(np.min(np.diff(sens.wavelengths)))
    defined = (sens, ill) if msds is None else (sens, ill, msds)
    shape = _common_shape(*defined, interval_nm=interval_nm)
    wl = shape.wavelengths
    s = sens.copy().align(shape).values  # (n_λ, 3)
    e = ill.copy().align(shape).values  # (n_λ,)
    if msds is None:
        r = np.full((1, wl.size), float(np.asarray(reflectances)))
    else:
        r = msds.copy().align(shape).values.T  # (N, n_λ)
    rgb = np.trapezoid(r[:, :, None] * (e[:, None] * s)[None], wl, axis=1)
    return rgb[0] if single else rgb


def quantum_efficiency_curves(
    sensitivities: str | os.PathLike[str] | Spectrum,
    wavelengths_nm: ArrayLike,
    peak_quantum_efficiency: float,
) -> NDArray[np.float64]:
    """Absolute quantum efficiency per channel from relative (per unit power) sensitivities.

    Parameters
    ----------
    sensitivities : str, path or MultiSpectralDistributions
        Relative spectral sensitivities per unit radiant power, as colour-science's camera
        datasets are measured.
    wavelengths_nm : array_like, shape (n_λ,)
        Wavelengths at which to return η, in nanometres.
    peak_quantum_efficiency : float
        The largest quantum efficiency of any channel at any wavelength, in (0, 1] (the scene's
        ``quantum_efficiency``: the datasets give shapes, not absolute values).

    Returns
    -------
    ndarray, shape (n_λ, 3)
        η_c(λ), electrons per photon, for
        :func:`lenssim.pipeline.electrons.electrons_from_spectral_irradiance`; zero outside the
        measured range, linear between the samples.

    Notes
    -----
    A response per unit power s(λ) is a response per photon divided by the photon energy hc/λ,
    so the quantum efficiency is proportional to s(λ)/λ:

    .. math:: \\eta_c(\\lambda) = \\eta_\\mathrm{peak}\\, \\frac{s_c(\\lambda)/\\lambda}
              {\\max_{c', \\lambda'} s_{c'}(\\lambda')/\\lambda'}

    With it the electron count of a reflectance is proportional to :func:`camera_rgb`, channel by
    channel, so the ColorChecker fit applies unchanged to the simulated raw data.

    Examples
    --------
    >>> wl = np.array([450.0, 530.0, 600.0])
    >>> bool(quantum_efficiency_curves("Nikon 5100 (NPL)", wl, 0.6).max() <= 0.6)
    True
    """
    if not 0 < peak_quantum_efficiency <= 1:
        raise ValueError(f"peak_quantum_efficiency must lie in (0, 1], got {peak_quantum_efficiency}")
    sens = resolve_sensitivities(sensitivities)
    native_wl = np.asarray(sens.wavelengths, dtype=np.float64)
    per_photon = np.asarray(sens.values, dtype=np.float64) / native_wl[:, None]
    scale = peak_quantum_efficiency / per_photon.max()
    wl = np.asarray(wavelengths_nm, dtype=np.float64)
    return (
        np.stack(
            [np.interp(wl, native_wl, per_photon[:, c], left=0.0, right=0.0) for c in range(3)],
            axis=-1,
        )
        * scale
    )


# --- colorimetry ---------------------------------------------------------------------------------


def _cmfs() -> colour.MultiSpectralDistributions:
    return colour.MSDS_CMFS[OBSERVER]


@lru_cache(maxsize=32)
def _white_xyz_named(name: str) -> tuple[float, float, float]:
    return tuple(_white_xyz(illuminant_sd(name)))


def _white_xyz(ill: colour.SpectralDistribution) -> NDArray[np.float64]:
    white = colour.sd_ones(ill.shape)
    with suppress_warnings(colour_runtime_warnings=True):
        return colour.sd_to_XYZ(white, _cmfs(), ill) / 100.0


def white_xyz(illuminant: str | colour.SpectralDistribution = "D65") -> NDArray[np.float64]:
    """CIE XYZ of the perfect white diffuser under an illuminant, normalised to Y = 1.

    Parameters
    ----------
    illuminant : str or SpectralDistribution
        See :func:`illuminant_sd`.

    Returns
    -------
    ndarray, shape (3,)
        :func:`colour.sd_to_XYZ` of a constant reflectance of 1 (ASTM E308), divided by 100.

    Examples
    --------
    >>> white_xyz("D65").round(4)
    array([0.9505, 1.    , 1.089 ])
    """
    if isinstance(illuminant, str):
        return np.array(_white_xyz_named(illuminant))
    return _white_xyz(illuminant_sd(illuminant))


def whitepoint_xy(illuminant: str | colour.SpectralDistribution = "D65") -> NDArray[np.float64]:
    """Chromaticity of the perfect white diffuser under an illuminant (CIE 1931 2°).

    Parameters
    ----------
    illuminant : str or SpectralDistribution
        See :func:`illuminant_sd`.

    Returns
    -------
    ndarray, shape (2,)
        CIE xy, computed from the spectrum with :func:`colour.sd_to_XYZ` (so that the reference
        white of CIELAB is exactly the white of the XYZ values here).

    Examples
    --------
    >>> whitepoint_xy("D65").round(4)
    array([0.3127, 0.329 ])
    """
    return colour.XYZ_to_xy(white_xyz(illuminant))


@dataclass(frozen=True)
class ColorCheckerReference:
    """The 24 ColorChecker patches: names, spectral reflectances and XYZ under an illuminant.

    Attributes
    ----------
    names : tuple of str
        Patch names in chart order (dark skin … black 2); the last six are the neutrals.
    reflectances : colour.MultiSpectralDistributions
        Spectral reflectances (24 channels).
    xyz : ndarray, shape (24, 3)
        CIE 1931 2° XYZ, perfect white Y = 1 (read-only).
    illuminant : str
        The illuminant's name (or its spectrum's name).
    whitepoint_xy : ndarray, shape (2,)
        Chromaticity of the perfect white under the illuminant.
    """

    names: tuple[str, ...]
    reflectances: colour.MultiSpectralDistributions
    xyz: NDArray[np.float64]
    illuminant: str
    whitepoint_xy: NDArray[np.float64]


def _readonly(a: ArrayLike) -> NDArray[np.float64]:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def colorchecker_reference(
    illuminant: str | colour.SpectralDistribution = "D65",
) -> ColorCheckerReference:
    """Spectral reflectances of the 24 ColorChecker patches and their XYZ under an illuminant.

    Parameters
    ----------
    illuminant : str or SpectralDistribution, optional
        See :func:`illuminant_sd`; D65 by default.

    Returns
    -------
    ColorCheckerReference
        The patches of colour-science's "ColorChecker N Ohta" reflectances and their CIE 1931 2°
        XYZ, normalised so that the perfect white has Y = 1.

    Notes
    -----
    .. math:: X = k \\int R(\\lambda) S(\\lambda) \\bar x(\\lambda)\\, d\\lambda, \\qquad
              k = 1 / \\int S(\\lambda) \\bar y(\\lambda)\\, d\\lambda

    computed by :func:`colour.msds_to_XYZ` (ASTM E308 weighting), divided by 100. The
    reflectances are tabulated from 380 nm; ASTM E308 extends them to the observer's 360 nm by
    repeating the end value, as colour-science does (its "Aligning … spectral data" runtime
    warning is silenced here).

    References
    ----------
    .. [1] Ohta, N. (1997). The basis of color reproduction engineering (ColorChecker spectral
       reflectances), as packaged in colour-science.
    .. [2] CIE 015:2018, *Colorimetry*, 4th edition.

    Examples
    --------
    >>> ref = colorchecker_reference("D65")
    >>> ref.names[18], round(float(ref.xyz[18, 1]), 3)
    ('white 9.5 (.05 D)', 0.887)
    """
    ill = illuminant_sd(illuminant)
    sds = colour.SDS_COLOURCHECKERS[COLORCHECKER]
    msds = sds_and_msds_to_msds(list(sds.values()))
    with suppress_warnings(colour_runtime_warnings=True):  # the 360–380 nm extension, below
        xyz = colour.msds_to_XYZ(msds, _cmfs(), ill) / 100.0
    name = illuminant if isinstance(illuminant, str) else ill.name
    return ColorCheckerReference(
        names=tuple(sds.keys()),
        reflectances=msds,
        xyz=_readonly(xyz),
        illuminant=name,
        whitepoint_xy=_readonly(whitepoint_xy(illuminant)),
    )


def delta_e2000_from_xyz(
    xyz_a: ArrayLike, xyz_b: ArrayLike, illuminant: str | colour.SpectralDistribution = "D65"
) -> NDArray[np.float64]:
    """CIE ΔE2000 between two sets of XYZ colours.

    Parameters
    ----------
    xyz_a, xyz_b : array_like, shape (…, 3)
        CIE XYZ, perfect white Y = 1.
    illuminant : str or SpectralDistribution, optional
        The reference white of CIELAB: the perfect diffuser under this illuminant.

    Returns
    -------
    ndarray, shape (…,)
        ΔE2000 (k_L = k_C = k_H = 1).

    Notes
    -----
    Both colours go to CIELAB with :func:`colour.XYZ_to_Lab` relative to
    :func:`whitepoint_xy`, then :func:`colour.delta_E` with method "CIE 2000".

    References
    ----------
    .. [1] Sharma, G., Wu, W., & Dalal, E. N. (2005). The CIEDE2000 color-difference formula:
       Implementation notes, supplementary test data, and mathematical observations. Color
       Research & Application, 30(1), 21–30.

    Examples
    --------
    >>> float(delta_e2000_from_xyz([0.2, 0.2, 0.2], [0.2, 0.2, 0.2]))
    0.0
    """
    wp = whitepoint_xy(illuminant)
    lab_a = colour.XYZ_to_Lab(np.asarray(xyz_a, dtype=np.float64), wp)
    lab_b = colour.XYZ_to_Lab(np.asarray(xyz_b, dtype=np.float64), wp)
    return np.asarray(colour.delta_E(lab_a, lab_b, method="CIE 2000"), dtype=np.float64)
