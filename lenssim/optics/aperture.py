"""The camera's aperture: a circle, a regular polygon of blades, or a transmission mask.

This is the one definition of the aperture's shape. The camera geometry
(:class:`lenssim.camera.geometry.CameraGeometry` holds one), the Mitsuba plugin (which takes its
polygon's vertices and its area from one at construction), the analytic vignetting quadrature
(:func:`lenssim.optics.analytic.vignetted_irradiance`) and the diffraction kernels
(:func:`lenssim.optics.diffraction.aperture_psf`) all read an :class:`Aperture`, so the shape that
is rendered, predicted and diffracted cannot differ.

Conventions (pinned by ``tests/optics/test_aperture.py`` and ``tests/physics/test_bokeh_blades.py``),
in the lens plane with the camera frame's lateral axes (x right, y down, OpenCV):

- A polygon of n blades is the regular n-gon *inscribed* in the circle of the nominal diameter D:
  vertex k sits at angle ``rotation_deg + 360 k / n`` on the circle of radius D/2, angles measured
  from +x toward +y (clockwise on the screen, since y points down).
- A mask spans the square circumscribing that circle (side D, centred on the axis); its rows run
  along +y and its columns along +x, and it holds the intensity transmission T in [0, 1]. The
  aperture is the whole square weighted by T (the circle does not clip it).

Pure numpy: importable without mitsuba, drjit or scipy (Pillow only inside
:func:`load_aperture_mask`).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Aperture", "load_aperture_mask"]

FloatArray = NDArray[np.float64]


def load_aperture_mask(path: str | Path) -> FloatArray:
    """Read a mask image as intensity transmission in [0, 1].

    Parameters
    ----------
    path : str or Path
        An image Pillow can read: grey values are divided by the largest code (255, or 65535 for
        16-bit images); colour images are averaged over R, G, B; float images are clipped to
        [0, 1].

    Returns
    -------
    numpy.ndarray
        Shape (H, W): row 0 is the aperture's −y edge (the top of the image), column 0 its −x edge.

    Raises
    ------
    ValueError
        If the mask transmits nothing.
    """
    from PIL import Image

    with Image.open(path) as im:
        arr = np.asarray(im)
    if arr.ndim == 3:
        arr = arr[..., :3].mean(axis=-1) if arr.shape[-1] >= 3 else arr[..., 0]
    maxval = 65535.0 if arr.dtype == np.uint16 or arr.max() > 255 else 255.0
    t = np.clip(arr.astype(float) / maxval, 0.0, 1.0) if arr.dtype.kind in "ui" else np.clip(arr, 0, 1)
    if t.sum() <= 0:
        raise ValueError(f"aperture mask {path} transmits nothing")
    return t


def _check_blades(blades: int) -> int:
    try:
        n = operator.index(blades)
    except TypeError:
        raise ValueError(f"blades must be an integer, got {blades!r}") from None
    if n != 0 and n < 3:
        raise ValueError(f"blades must be 0 (circle) or at least 3, got {n}")
    return n


def _check_mask(mask: ArrayLike) -> FloatArray:
    t = np.array(mask, dtype=np.float64)  # a copy: the aperture owns it
    if t.ndim != 2 or min(t.shape) < 1:
        raise ValueError(f"mask must be a 2-D array, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or t.min() < 0.0 or t.max() > 1.0:
        raise ValueError("mask holds intensity transmission: values must lie in [0, 1]")
    if not t.any():
        raise ValueError("mask is opaque everywhere: no light passes")
    t.setflags(write=False)
    return t


@dataclass(frozen=True, eq=False)
class Aperture:
    """A camera aperture of nominal diameter D: circle, inscribed regular polygon, or mask.

    Parameters
    ----------
    diameter_mm : float
        Nominal diameter D in mm (f/N for a thin lens, the hole for a pinhole; 0 is an ideal
        pinhole). A polygon is inscribed in this circle; a mask spans the square of side D.
    blades : int, optional
        0 (default) for a circle or a mask, n >= 3 for a regular n-gon.
    rotation_deg : float, optional
        Angle of the polygon's first vertex from +x toward +y, in degrees.
    mask : array_like, optional
        Intensity transmission T in [0, 1] on an H x W grid spanning the square of side D (rows
        along +y, columns along +x); exclusive with ``blades``. Stored as a read-only copy.

    Raises
    ------
    ValueError
        For a negative or non-finite diameter or rotation, 1, 2 or negative blades, blades given
        together with a mask, or a mask that is not 2-D, leaves [0, 1] or is opaque everywhere.

    Notes
    -----
    Area: a circle π (D/2)²; the n-gon (n/2) (D/2)² sin(2π/n); a mask ∫ T dA = mean(T) D².
    The polygon's edge k has its outward normal at ``rotation + (k + 1/2) 360/n`` degrees, at the
    apothem (D/2) cos(π/n) from the centre (Coxeter, *Regular Polytopes*, 3rd ed., 1973, §2.1).

    Examples
    --------
    >>> hexagon = Aperture(2.0, blades=6)
    >>> round(hexagon.area_mm2, 6)  # (6/2) sin(60°) = 3√3/2
    2.598076
    >>> hexagon.contains([0.0, 0.9, 0.0], [0.0, 0.0, 0.9]).tolist()  # vertex on +x, edge on +y
    [True, True, False]
    >>> round(Aperture(2.0).light_fraction, 12)
    1.0
    """

    diameter_mm: float
    blades: int = 0
    rotation_deg: float = 0.0
    mask: FloatArray | None = None

    def __post_init__(self) -> None:
        d = float(self.diameter_mm)
        if not math.isfinite(d) or d < 0.0:
            raise ValueError(f"diameter_mm must be a finite number >= 0, got {self.diameter_mm!r}")
        rot = float(self.rotation_deg)
        if not math.isfinite(rot):
            raise ValueError(f"rotation_deg must be finite, got {self.rotation_deg!r}")
        n = _check_blades(self.blades)
        object.__setattr__(self, "diameter_mm", d)
        object.__setattr__(self, "blades", n)
        object.__setattr__(self, "rotation_deg", rot)
        if self.mask is not None:
            if n != 0:
                raise ValueError("give either blades or mask, not both")
            object.__setattr__(self, "mask", _check_mask(self.mask))

    @classmethod
    def from_mask_file(cls, diameter_mm: float, path: str | Path) -> Aperture:
        """The mask aperture of diameter ``diameter_mm`` read from an image (`load_aperture_mask`)."""
        return cls(diameter_mm, mask=load_aperture_mask(path))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Aperture):
            return NotImplemented
        same_mask = (self.mask is None and other.mask is None) or (
            self.mask is not None and other.mask is not None and np.array_equal(self.mask, other.mask)
        )
        return (self.diameter_mm, self.blades, self.rotation_deg) == (
            other.diameter_mm,
            other.blades,
            other.rotation_deg,
        ) and same_mask

    def __hash__(self) -> int:
        key = None if self.mask is None else (self.mask.shape, self.mask.tobytes())
        return hash((self.diameter_mm, self.blades, self.rotation_deg, key))

    def __repr__(self) -> str:
        mask = "None" if self.mask is None else f"<{self.mask.shape[0]}x{self.mask.shape[1]} array>"
        return (
            f"Aperture(diameter_mm={self.diameter_mm!r}, blades={self.blades!r}, "
            f"rotation_deg={self.rotation_deg!r}, mask={mask})"
        )

    # ------------------------------------------------------------------------------------------
    # Shape
    # ------------------------------------------------------------------------------------------

    @property
    def radius_mm(self) -> float:
        """Nominal radius D/2, in mm (the polygon's circumradius, half the mask's side)."""
        return 0.5 * self.diameter_mm

    @property
    def kind(self) -> str:
        """``"circle"``, ``"polygon"`` or ``"mask"``."""
        if self.mask is not None:
            return "mask"
        return "polygon" if self.blades else "circle"

    @property
    def vertices_mm(self) -> FloatArray:
        """The polygon's vertices (x, y) in mm, shape (n, 2), in order of increasing angle.

        Vertex k is at angle θ_k = rotation + 2πk/n on the circle of radius D/2:
        (x_k, y_k) = (D/2)(cos θ_k, sin θ_k). A circle or a mask has none: shape (0, 2).

        Examples
        --------
        >>> print(np.round(Aperture(2.0, blades=4).vertices_mm, 6) + 0.0)
        [[ 1.  0.]
         [ 0.  1.]
         [-1.  0.]
         [ 0. -1.]]
        """
        n = self.blades
        if n == 0:
            return np.empty((0, 2))
        theta = math.radians(self.rotation_deg) + 2.0 * np.pi * np.arange(n) / n
        return self.radius_mm * np.stack([np.cos(theta), np.sin(theta)], axis=1)

    @property
    def apothem_mm(self) -> float:
        """Distance from the centre to each polygon edge, (D/2) cos(π/n); D/2 for a circle."""
        return self.radius_mm * math.cos(math.pi / self.blades) if self.blades else self.radius_mm

    @property
    def edge_normal_angles_rad(self) -> FloatArray:
        """Angles of the polygon edges' outward normals, rotation + (k + 1/2) 2π/n, shape (n,)."""
        n = self.blades
        return math.radians(self.rotation_deg) + np.pi * (2.0 * np.arange(n) + 1.0) / n

    @property
    def mask_cell_mm(self) -> tuple[float, float]:
        """Size (x, y) in mm of one mask cell: D / W across, D / H down."""
        if self.mask is None:
            raise ValueError("a circle or polygon aperture has no mask cells")
        h, w = self.mask.shape
        return self.diameter_mm / w, self.diameter_mm / h

    def signed_distance_mm(self, x_mm: ArrayLike, y_mm: ArrayLike) -> FloatArray:
        """Signed distance from the rim, negative inside, for a circle or a polygon.

        Parameters
        ----------
        x_mm, y_mm : array_like
            Points in the lens plane, mm (broadcast together).

        Returns
        -------
        numpy.ndarray
            Circle: √(x² + y²) − D/2. Polygon: max_k (x cos φ_k + y sin φ_k) − apothem over the
            edge normals φ_k, which is the Euclidean signed distance inside and wherever the
            nearest rim point lies on an edge, and a lower bound beyond a vertex.

        Raises
        ------
        ValueError
            For a mask aperture (it has transmission, not a rim).

        Examples
        --------
        >>> Aperture(2.0, blades=4, rotation_deg=45.0).signed_distance_mm([0.0, 1.0], 0.0).round(6)
        array([-0.707107,  0.292893])
        """
        if self.mask is not None:
            raise ValueError("a mask aperture has no rim: use transmission()")
        x = np.asarray(x_mm, dtype=np.float64)
        y = np.asarray(y_mm, dtype=np.float64)
        if self.blades == 0:
            return np.hypot(x, y) - self.radius_mm
        # A running maximum over the edges (not an (..., n) array): callers pass large grids.
        out = np.full(np.broadcast(x, y).shape, -np.inf)
        for phi in self.edge_normal_angles_rad:
            np.maximum(out, x * math.cos(phi) + y * math.sin(phi), out=out)
        return out - self.apothem_mm

    def transmission(self, x_mm: ArrayLike, y_mm: ArrayLike) -> FloatArray:
        """Intensity transmission at points of the lens plane: 1 inside, 0 outside, or the mask's T.

        Parameters
        ----------
        x_mm, y_mm : array_like
            Points in the lens plane, mm (broadcast together).

        Returns
        -------
        numpy.ndarray
            Float64 in [0, 1]. A mask is read at the cell holding each point (nearest cell, no
            interpolation: the plugin samples it cell by cell too) and is 0 outside its square.

        Examples
        --------
        >>> half = Aperture(2.0, mask=[[0.0, 1.0], [0.0, 1.0]])  # open on +x
        >>> half.transmission([-0.5, 0.5, 1.5], 0.0).tolist()
        [0.0, 1.0, 0.0]
        """
        x = np.asarray(x_mm, dtype=np.float64)
        y = np.asarray(y_mm, dtype=np.float64)
        if self.mask is None:
            return self.contains(x, y).astype(np.float64)
        h, w = self.mask.shape
        dx, dy = self.mask_cell_mm
        x, y = np.broadcast_arrays(x, y)
        col = np.floor((x + self.radius_mm) / dx) if dx > 0 else np.full(x.shape, -1.0)
        row = np.floor((y + self.radius_mm) / dy) if dy > 0 else np.full(y.shape, -1.0)
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        t = np.zeros(x.shape)
        t[inside] = self.mask[row[inside].astype(np.intp), col[inside].astype(np.intp)]
        return t

    def contains(self, x_mm: ArrayLike, y_mm: ArrayLike) -> NDArray[np.bool_]:
        """Whether points of the lens plane pass light (rim included; a mask: T > 0).

        Parameters
        ----------
        x_mm, y_mm : array_like
            Points in the lens plane, mm (broadcast together).

        Returns
        -------
        numpy.ndarray of bool

        Examples
        --------
        >>> Aperture(2.0, blades=4).contains([0.0, 0.99, 0.95], [0.0, 0.0, 0.3]).tolist()
        [True, True, False]
        """
        if self.mask is not None:
            return self.transmission(x_mm, y_mm) > 0.0
        x = np.asarray(x_mm, dtype=np.float64)
        y = np.asarray(y_mm, dtype=np.float64)
        if self.blades == 0:
            return x * x + y * y <= self.radius_mm * self.radius_mm
        return self.signed_distance_mm(x, y) <= 0.0

    # ------------------------------------------------------------------------------------------
    # Light
    # ------------------------------------------------------------------------------------------

    @property
    def area_mm2(self) -> float:
        """The aperture's true, transmission-weighted area in mm²: π a², the n-gon's, or ∫ T dA.

        Examples
        --------
        >>> round(Aperture(2.0, blades=6).area_mm2, 6)  # hexagon in a unit circle: 3√3/2
        2.598076
        >>> Aperture(2.0, mask=[[0.0, 1.0], [0.0, 1.0]]).area_mm2  # half of the 2 x 2 square
        2.0
        """
        a = self.radius_mm
        if self.mask is not None:
            return float(self.mask.mean()) * self.diameter_mm**2
        if self.blades:
            n = self.blades
            return 0.5 * n * a * a * math.sin(2.0 * math.pi / n)
        return math.pi * a * a

    @property
    def nominal_area_mm2(self) -> float:
        """Area of the circle of the nominal diameter, π (D/2)², in mm²."""
        return math.pi * self.radius_mm**2

    @property
    def light_fraction(self) -> float:
        """Fraction of the nominal circle's light that the aperture passes, area / π (D/2)².

        1 for an ideal pinhole (D = 0). A mask can exceed 1: it spans the circumscribing square.

        Examples
        --------
        >>> round(Aperture(2.0, blades=4).light_fraction, 6)  # 2 / π
        0.63662
        """
        nominal = self.nominal_area_mm2
        return self.area_mm2 / nominal if nominal > 0 else 1.0
