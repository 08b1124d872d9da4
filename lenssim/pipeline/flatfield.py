"""Flat-field (vignetting) correction: divide by the relative illumination of the optics.

The relative-illumination map is the sensor irradiance of a uniform scene (L = 1) divided by its
on-axis value without stops, πL·sin²α: natural vignetting (the exact cos⁴-like fall-off of the
aperture disc) times optical vignetting (front stops), computed by quadrature over the lens
(:func:`lenssim.optics.analytic.vignetted_irradiance`). A rendered flat field (a render of a
uniform emitter through the same camera) can be used instead.

Pixels the optics leave dark are not divided: they come back as 0 and are reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lenssim.optics import analytic
from lenssim.units import MM_PER_M


@dataclass
class FlatFieldResult:
    """A corrected image and the pixels that could not be corrected."""

    image: np.ndarray
    """The image divided by the flat field; 0 where the flat field is dark."""
    dark: np.ndarray
    """Boolean H×W mask of pixels whose flat-field value is ≤ ``min_relative`` (no light)."""

    @property
    def n_dark(self) -> int:
        return int(self.dark.sum())


def relative_illumination(
    geom, step_px: int | None = None, n_radial: int = 96, n_angular: int = 192
) -> np.ndarray:
    """Relative illumination (H×W) of a camera: E(u, v) / (π·sin²α on axis), for L = 1.

    Parameters
    ----------
    geom : lenssim.camera.geometry.CameraGeometry
        The camera (aperture, image distance, K, front stops).
    step_px : int, optional
        Evaluate the quadrature on a grid every ``step_px`` pixels and interpolate bilinearly
        (the map is smooth but for kinks where a stop starts to clip); default: every pixel up
        to 10 000 pixels, else 4.
    n_radial, n_angular : int
        Quadrature resolution over the lens.

    Notes
    -----
    An ideal pinhole (a = 0) has the relative illumination cos⁴θ of the chief ray.
    """
    w, h = geom.resolution
    Kinv = np.linalg.inv(geom.K)
    if step_px is None:
        step_px = 1 if w * h <= 10_000 else 4
    us = np.unique(np.r_[np.arange(0, w, step_px), w - 1]).astype(float)
    vs = np.unique(np.r_[np.arange(0, h, step_px), h - 1]).astype(float)
    uu, vv = np.meshgrid(us, vs)
    xn = Kinv[0, 0] * uu + Kinv[0, 1] * vv + Kinv[0, 2]
    yn = Kinv[1, 1] * vv + Kinv[1, 2]
    a, v = geom.aperture_radius_mm, geom.image_distance_mm
    if a == 0:
        coarse = 1.0 / (1.0 + xn**2 + yn**2) ** 2
    else:
        conj = geom.focus_distance_m * MM_PER_M if geom.model == "thin_lens" else -v
        e = analytic.vignetted_irradiance(
            1.0,
            a,
            v,
            np.stack([xn, yn], -1),
            stops=list(geom.stops),
            conjugate_distance_mm=conj,
            aperture=geom.aperture,  # circle, polygon or mask: the camera's own shape
            n_radial=n_radial,
            n_angular=n_angular,
        )
        coarse = e / analytic.on_axis_irradiance(1.0, a, v)
    if step_px == 1:
        return coarse
    from scipy.interpolate import RegularGridInterpolator

    interp = RegularGridInterpolator((vs, us), coarse)
    gv, gu = np.meshgrid(np.arange(h, dtype=float), np.arange(w, dtype=float), indexing="ij")
    return interp(np.stack([gv, gu], -1))


def correct(image: np.ndarray, flat: np.ndarray, min_relative: float = 1e-6) -> FlatFieldResult:
    """Divide ``image`` (H×W or H×W×C) by a flat field (H×W or matching), reporting dark pixels.

    Parameters
    ----------
    image : ndarray
        The sensor image.
    flat : ndarray
        Relative illumination (:func:`relative_illumination`) or a rendered flat field; only its
        shape matters for normalisation: it is used as given (a rendered flat field should be
        divided by its on-axis value first if absolute levels matter).
    min_relative : float
        A pixel whose flat value is ≤ min_relative × max(flat) counts as dark.

    Examples
    --------
    >>> r = correct(np.array([[2.0, 1.0, 0.0]]), np.array([[1.0, 0.5, 0.0]]))
    >>> r.image.tolist(), r.n_dark
    ([[2.0, 2.0, 0.0]], 1)
    """
    image = np.asarray(image, dtype=float)
    flat = np.asarray(flat, dtype=float)
    flat2d = flat.mean(-1) if flat.ndim == 3 else flat
    dark = flat2d <= min_relative * float(np.max(flat2d))
    f = flat if flat.ndim == image.ndim else (flat[..., None] if image.ndim == 3 else flat)
    safe = np.where(f > 0, f, 1.0)
    out = np.where(
        np.broadcast_to(dark[..., None] if image.ndim == 3 else dark, image.shape), 0.0, image / safe
    )
    return FlatFieldResult(image=out, dark=dark)
