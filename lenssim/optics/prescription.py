"""A sequential lens prescription: surfaces, their media, and the stop.

The data side of real lens systems (docs/physics.md, "Real lens systems"): what a lens *is*
(radii, thicknesses, glasses, clear apertures, conics and even aspheres), with no ray tracing. The
tracer (``lenssim.optics.lens_trace``, the camera plugin) and the first-order calculations consume a
``LensPrescription``; the lens files (``lenssim.optics.lens_files``) and the glass catalogues
(``lenssim.optics.glass``) produce one. Pure numpy: importable without mitsuba or drjit.

Conventions (Zemax / CODE V / rayoptics): surfaces are listed object side first; a radius R > 0
has its centre of curvature on the image side, R = 0 is a flat; ``thickness_mm`` is the axial
distance to the next vertex; ``material`` is the medium *after* the surface (None: air); the object
side of the first surface is air. The sag of a surface at height r is

    z(r) = c r² / (1 + √(1 − (1 + k) c² r²)) + A4 r⁴ + A6 r⁶ + …,   c = 1/R,

with k the conic constant and ``aspheric = (A4, A6, A8, …)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "REFERENCE_WAVELENGTH_NM",
    "LensError",
    "LensPrescription",
    "Material",
    "Surface",
    "load_lens",
]

#: The largest finite 32-bit float (the renderer's ray arithmetic).
FLOAT32_MAX = float(np.finfo(np.float32).max)

#: The d line (helium, 587.56 nm): the reference wavelength of first-order data and of n_d.
REFERENCE_WAVELENGTH_NM = 587.5618


class LensError(ValueError):
    """A problem with a lens prescription, a lens file or a glass name.

    Parameters
    ----------
    message
        One line saying what was wrong and what was expected.
    line
        1-based line in the lens file, or None (inline surfaces, or no file line applies).
    key
        Where in the prescription, e.g. ``"surfaces[3].material"``; None if it is the whole file.
    path
        The lens file, or None for an inline prescription.

    Notes
    -----
    ``str(error)`` reads ``PATH:LINE: key: message`` with the parts that are known; the scene
    loader reads ``line``, ``key`` and ``message`` to report it against the scene file instead.

    Examples
    --------
    >>> str(LensError("unknown glass 'N-BK8'", line=12, key="surfaces[2].material", path="a.zmx"))
    "a.zmx:12: surfaces[2].material: unknown glass 'N-BK8'"
    """

    def __init__(
        self,
        message: str,
        *,
        line: int | None = None,
        key: str | None = None,
        path: str | Path | None = None,
    ) -> None:
        self.message = message
        self.line = line
        self.key = key
        self.path = None if path is None else str(path)
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path + (f":{self.line}" if self.line is not None else "") + ": "
        elif self.line is not None:
            where = f"line {self.line}: "
        return where + (f"{self.key}: " if self.key else "") + self.message

    def __str__(self) -> str:
        return self._format()

    def with_context(
        self, *, line: int | None = None, key_prefix: str | None = None, path: str | Path | None = None
    ) -> LensError:
        """A copy with a file, a line (if not yet known) and a key prefix filled in."""
        key = self.key
        if key_prefix:
            key = key_prefix if not key else (key_prefix + ("" if key.startswith("[") else ".") + key)
        return LensError(
            self.message,
            line=self.line if self.line is not None else line,
            key=key,
            path=self.path if self.path is not None else path,
        )


@runtime_checkable
class Material(Protocol):
    """A medium with a refractive index: ``index(wavelength_nm)`` broadcasts over numpy arrays.

    Implementations are in ``lenssim.optics.glass`` (catalogue glasses, model glasses, constants).
    """

    name: str

    def index(self, wavelength_nm: ArrayLike) -> float | NDArray[np.float64]: ...


def _finite(value: Any, key: str) -> float:
    try:
        out = float(value)
    except OverflowError:  # an int beyond float's range (``float(10**400)``)
        raise LensError(
            f"expected a finite number, got an integer of {len(str(abs(value)))} digits", key=key
        ) from None
    except (TypeError, ValueError):
        raise LensError(f"expected a number, got {value!r}", key=key) from None
    if not math.isfinite(out):
        raise LensError(f"expected a finite number, got {value!r}", key=key)
    return out


@dataclass(frozen=True)
class Surface:
    """One refracting surface (or a flat stop) of a sequential lens.

    Attributes
    ----------
    radius_mm
        Radius of curvature, Zemax/CODE V sign (R > 0: centre of curvature on the image side);
        0.0 for a flat.
    thickness_mm
        Axial distance to the next vertex; 0.0 on the last surface (the sensor distance is solved
        elsewhere).
    semi_diameter_mm
        Clear-aperture radius; a ray meeting the surface farther from the axis is blocked.
    material
        The medium after this surface; None is air.
    conic
        Conic constant k (0 sphere, −1 paraboloid, < −1 hyperboloid).
    aspheric
        Even-asphere coefficients (A4, A6, A8, …) of r⁴, r⁶, r⁸, … in mm^(1−2j).
    stop
        True on the aperture stop (exactly one surface of a prescription).
    """

    radius_mm: float
    thickness_mm: float
    semi_diameter_mm: float
    material: Material | None = None
    conic: float = 0.0
    aspheric: tuple[float, ...] = ()
    stop: bool = False

    def __post_init__(self) -> None:
        for name in ("radius_mm", "thickness_mm", "semi_diameter_mm", "conic"):
            object.__setattr__(self, name, _finite(getattr(self, name), name))
        if self.semi_diameter_mm <= 0.0:
            raise LensError(f"must be > 0, got {self.semi_diameter_mm:g}", key="semi_diameter_mm")
        c = 0.0 if self.radius_mm == 0.0 else 1.0 / self.radius_mm
        if (1.0 + self.conic) * c * c * self.semi_diameter_mm**2 > 1.0:
            # The sag's square root 1 − (1 + k)c²h² goes negative inside the clear aperture: a
            # sphere of radius R (or a conic) has no surface farther than 1/(|c|·√(1 + k)) from the axis.
            h_max = 1.0 / (abs(c) * math.sqrt(1.0 + self.conic))
            raise LensError(
                f"{self.semi_diameter_mm:g} mm is wider than the surface itself: a "
                + (
                    f"sphere of radius {abs(self.radius_mm):g} mm"
                    if self.conic == 0.0
                    else f"conic (R = {self.radius_mm:g} mm, k = {self.conic:g})"
                )
                + f" reaches only {h_max:.6g} mm from the axis; expected semi_diameter_mm <= {h_max:.6g}",
                key="semi_diameter_mm",
            )
        if self.thickness_mm < 0.0:
            raise LensError(
                f"must be >= 0 (surfaces in order along the axis), got {self.thickness_mm:g}",
                key="thickness_mm",
            )
        coeffs = self.aspheric
        if isinstance(coeffs, str | bytes) or not hasattr(coeffs, "__iter__"):
            raise LensError(f"expected a list [A4, A6, ...], got {coeffs!r}", key="aspheric")
        object.__setattr__(
            self, "aspheric", tuple(_finite(a, f"aspheric[{i}]") for i, a in enumerate(coeffs))
        )
        if self.aspheric:
            # The renderer traces in 32-bit floats: the aspheric sag Σ A_2j r^2j and its slope
            # Σ 2j A_2j r^(2j−1) must stay finite there over the whole clear aperture.
            r = np.linspace(0.0, self.semi_diameter_mm, 65)
            with np.errstate(all="ignore"):
                sag = sum(a * r ** (2 * j) for j, a in enumerate(self.aspheric, start=2))
                slope = sum(2 * j * a * r ** (2 * j - 1) for j, a in enumerate(self.aspheric, start=2))
            worst = float(np.nanmax(np.abs(np.concatenate([sag, slope]))))
            if not (worst <= FLOAT32_MAX):
                raise LensError(
                    f"the aspheric terms {list(self.aspheric)} give a sag or slope of {worst:.3g} within "
                    f"the semi-diameter {self.semi_diameter_mm:g} mm, beyond 32-bit floats "
                    f"({FLOAT32_MAX:.3g}); expected coefficients A4, A6, … of a real surface (mm^(1−2j))",
                    key="aspheric",
                )
        object.__setattr__(self, "stop", bool(self.stop))
        if self.material is not None and not isinstance(self.material, Material):
            raise LensError(f"expected a Material, got {self.material!r}", key="material")

    @property
    def curvature_per_mm(self) -> float:
        """c = 1/R (0 for a flat)."""
        return 0.0 if self.radius_mm == 0.0 else 1.0 / self.radius_mm

    def sag_mm(self, r_mm: ArrayLike) -> NDArray[np.float64]:
        """Sag z(r) of the surface at height r (mm), conic plus even asphere.

        Examples
        --------
        >>> s = Surface(radius_mm=50.0, thickness_mm=5.0, semi_diameter_mm=10.0)
        >>> round(float(s.sag_mm(10.0)), 6) == round(50 - (50**2 - 10**2) ** 0.5, 6)
        True
        """
        r2 = np.asarray(r_mm, dtype=np.float64) ** 2
        c = self.curvature_per_mm
        z = c * r2 / (1.0 + np.sqrt(np.maximum(1.0 - (1.0 + self.conic) * c * c * r2, 0.0)))
        power = r2 * r2
        for a in self.aspheric:
            z = z + a * power
            power = power * r2
        return z


@dataclass(frozen=True)
class LensPrescription:
    """A sequential lens, object side first, in air on both sides.

    Attributes
    ----------
    surfaces
        The refracting surfaces (and the stop), object side first.
    name
        A short name (the file stem, or the file's own name for the lens).
    source
        Where the prescription comes from: the patent or book (and page), or the file it was read
        from.
    image_distance_mm
        The design's distance from the last vertex to its image plane, when the file gives one
        (Zemax: the DISZ of the surface before the image; pbrt: the last row's thickness); None
        otherwise. Informative only: lenssim solves the sensor distance by focusing.
    path
        The lens file, or None for an inline prescription.

    Examples
    --------
    >>> from lenssim.optics.glass import material
    >>> lens = LensPrescription(
    ...     surfaces=(
    ...         Surface(50.0, 4.0, 10.0, material("N-BK7"), stop=True),
    ...         Surface(0.0, 0.0, 10.0),
    ...     ),
    ...     name="plano-convex",
    ...     source="example",
    ... )
    >>> lens.indices(587.5618).round(4).tolist()
    [1.5168, 1.0]
    >>> lens.stop_index()
    0
    >>> lens.scaled_stop(5.0).surfaces[0].semi_diameter_mm
    5.0
    """

    surfaces: tuple[Surface, ...]
    name: str
    source: str
    image_distance_mm: float | None = None
    path: str | None = field(default=None, compare=False)
    surface_lines: tuple[int | None, ...] = field(default=(), compare=False)
    """The line of each surface in the lens file (empty when not known)."""

    def __post_init__(self) -> None:
        surfaces = tuple(self.surfaces)
        object.__setattr__(self, "surfaces", surfaces)
        if len(surfaces) < 1:
            raise LensError("a lens needs at least one surface", key="surfaces")
        for i, s in enumerate(surfaces):
            if not isinstance(s, Surface):
                raise LensError(f"expected a Surface, got {type(s).__name__}", key=f"surfaces[{i}]")
        stops = [i for i, s in enumerate(surfaces) if s.stop]
        if len(stops) > 1:
            raise LensError(
                f"more than one stop (surfaces {', '.join(map(str, stops))}); mark exactly one",
                key=f"surfaces[{stops[1]}].stop",
            )
        if surfaces[-1].material is not None:
            raise LensError(
                f"the medium after the last surface must be air (the sensor is in air), "
                f"got {surfaces[-1].material.name}",
                key=f"surfaces[{len(surfaces) - 1}].material",
            )

    def indices(self, wavelength_nm: ArrayLike = REFERENCE_WAVELENGTH_NM) -> NDArray[np.float64]:
        """Refractive index of the medium after each surface; the object side is air.

        Parameters
        ----------
        wavelength_nm
            A vacuum wavelength (nm), a scalar: the result has ``len(surfaces)`` entries. An array
            of wavelengths gives shape ``(len(surfaces),) + wavelength.shape``.
        """
        wl = np.asarray(wavelength_nm, dtype=np.float64)
        rows = []
        for s in self.surfaces:
            n = 1.0 if s.material is None else s.material.index(wl)
            rows.append(np.broadcast_to(np.asarray(n, dtype=np.float64), wl.shape))
        return np.stack(rows)

    def stop_index(self) -> int:
        """Index of the aperture stop.

        Without a surface marked ``stop``, the surface with the smallest clear aperture is taken
        (a convention for files that mark none, e.g. a singlet; the caller may override it).
        """
        for i, s in enumerate(self.surfaces):
            if s.stop:
                return i
        return int(np.argmin([s.semi_diameter_mm for s in self.surfaces]))

    def scaled_stop(self, semi_diameter_mm: float) -> LensPrescription:
        """The same lens with the stop's clear aperture set to ``semi_diameter_mm``.

        The other clear apertures are kept (stopping down a real lens leaves its barrel alone);
        the f-number solve that chooses the value is the caller's.
        """
        sd = _finite(semi_diameter_mm, "semi_diameter_mm")
        if sd <= 0.0:
            raise LensError(f"the stop's semi-diameter must be > 0, got {sd:g}", key="semi_diameter_mm")
        i = self.stop_index()
        surfaces = list(self.surfaces)
        surfaces[i] = replace(surfaces[i], semi_diameter_mm=sd, stop=True)
        return replace(self, surfaces=tuple(surfaces))

    @property
    def total_track_mm(self) -> float:
        """First vertex to last vertex (mm); the sensor distance is not included."""
        return float(sum(s.thickness_mm for s in self.surfaces[:-1]))

    def describe(self, wavelength_nm: float = REFERENCE_WAVELENGTH_NM) -> list[dict[str, Any]]:
        """The prescription as plain dictionaries (for meta.json and ``lenssim info``), with the index
        after each surface at ``wavelength_nm``."""
        out = []
        for s, n in zip(self.surfaces, self.indices(wavelength_nm), strict=True):
            row: dict[str, Any] = {
                "radius_mm": s.radius_mm,
                "thickness_mm": s.thickness_mm,
                "semi_diameter_mm": s.semi_diameter_mm,
                "material": "air" if s.material is None else s.material.name,
                "index": float(n),
            }
            if s.conic:
                row["conic"] = s.conic
            if s.aspheric:
                row["aspheric"] = list(s.aspheric)
            if s.stop:
                row["stop"] = True
            out.append(row)
        return out


def load_lens(spec: Any, base_dir: str | Path | None = None) -> LensPrescription:
    """Load a prescription from a scene's ``lens`` value.

    Parameters
    ----------
    spec
        ``{file: PATH}`` (``.zmx``, ``.dat`` or ``.yaml``), ``{surfaces: [...]}`` (inline, object
        side first, dictionaries with ``radius_mm``, ``thickness_mm``, ``material``,
        ``semi_diameter_mm``, ``conic``, ``aspheric``, ``stop``), a path, or the bare name of a
        lens shipped with lenssim (``"double_gauss_50mm"``; see ``lenssim/lenses/``).
    base_dir
        Directory relative paths are resolved against (the scene file's); default: the current one.

    Raises
    ------
    LensError
        For any problem, with the file line and the key where known.
    """
    from lenssim.optics import lens_files

    return lens_files.load_lens(spec, base_dir)


def _as_mapping(value: Any, key: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise LensError(f"expected a mapping, got {type(value).__name__}", key=key)
    return value
