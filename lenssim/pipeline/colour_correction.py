"""Colour correction: the camera RGB → XYZ fit on the ColorChecker, and the one XYZ → sRGB path.

The spectra, illuminants, sensitivities and reference colours come from
:mod:`lenssim.pipeline.spectra` (its names are re-exported here for older imports).

- **Colour correction** maps white-balanced camera RGB, scaled so that the perfect white reads
  (1, 1, 1), to XYZ with one 3×3 matrix fitted on the 24 ColorChecker patches. The default fit,
  "Finlayson 1997", is the white-point preserving least squares: the perfect white maps exactly
  to the illuminant's white, so a white-balanced neutral stays neutral (the unconstrained
  "Cheung 2004" fit leaves the perfect white under A at a* = −0.35, b* = +0.75 after adaptation).
- **XYZ → sRGB** is :func:`xyz_to_linear_srgb`, used by the sensor chain and by
  :func:`xyz_to_srgb_encoded`: a von Kries adaptation with the **Bradford** transform
  (:data:`CHROMATIC_ADAPTATION_TRANSFORM`, colour-science's
  :func:`colour.adaptation.matrix_chromatic_adaptation_VonKries`; Lam 1985, as ICC profiles and
  Adobe's DNG use it) from the source white to sRGB's D65 white (x, y) = (0.3127, 0.3290), then
  IEC 61966-2-1's XYZ → linear sRGB matrix. Y is preserved.

**The source white** is the XYZ that a white-balanced neutral (camera R = G = B) has after the
colour correction; :func:`lenssim.pipeline.chain.adaptation_source` picks it per case:

- white balance ``illuminant`` (spectral film, ColorChecker fit): the fit is made under
  ``white_balance.illuminant``, so a neutral maps to that illuminant's white point;
- ``gray_world`` and given ``gains``: these also make a neutral read R = G = B, and the matrix is
  the one fitted under ``white_balance.illuminant`` (default D65), so the same white point;
- ``none``: nothing is balanced, so nothing is known to be neutral: D65, no adaptation (the raw
  cast is shown, which is what ``none`` is for);
- ``color_correction: none``: camera RGB is shown as linear sRGB, whose white is D65: none;
- a given ``color_correction.matrix``: assumed to map to XYZ relative to
  ``white_balance.illuminant`` (default D65: no adaptation);
- RGB variants: the camera RGB is the renderer's linear sRGB and the white balance already
  equalises the white in that space, so the white is sRGB's D65: no adaptation.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import colour
import numpy as np
from colour.characterisation import RGB_CameraSensitivities
from numpy.typing import ArrayLike, NDArray

# Re-exported: these lived here before the split (lenssim/scene/loader.py imports
# load_sensitivities_csv from this module).
from lenssim.pipeline.spectra import (  # noqa: F401
    COLORCHECKER,
    CSV_COLUMNS,
    NEUTRAL_PATCHES,
    OBSERVER,
    ColorCheckerReference,
    _readonly,
    camera_rgb,
    camera_sensitivities,
    colorchecker_reference,
    delta_e2000_from_xyz,
    illuminant_sd,
    load_sensitivities_csv,
    quantum_efficiency_curves,
    resolve_sensitivities,
    white_xyz,
    whitepoint_xy,
)
from lenssim.pipeline.white_balance import apply_gains, gains_from_illuminant

__all__ = [
    "CHROMATIC_ADAPTATION_TRANSFORM",
    "COLORCHECKER",
    "COLOUR_CORRECTION_METHODS",
    "CSV_COLUMNS",
    "DEFAULT_METHOD",
    "NEUTRAL_PATCHES",
    "OBSERVER",
    "SRGB_WHITE_XY",
    "ColorCheckerFit",
    "ColorCheckerReference",
    "apply_colour_correction",
    "camera_rgb",
    "camera_sensitivities",
    "chromatic_adaptation_record",
    "colorchecker_reference",
    "delta_e2000_from_xyz",
    "fit_colorchecker_matrix",
    "fit_colour_correction_matrix",
    "illuminant_sd",
    "load_sensitivities_csv",
    "quantum_efficiency_curves",
    "whitepoint_xy",
    "xyz_to_linear_srgb",
    "xyz_to_srgb_encoded",
]

#: The chromatic adaptation transform of the one XYZ → sRGB path (colour-science's name).
CHROMATIC_ADAPTATION_TRANSFORM = "Bradford"

#: sRGB's white, CIE 1931 xy (IEC 61966-2-1; colour-science's sRGB colourspace whitepoint).
SRGB_WHITE_XY: tuple[float, float] = (0.3127, 0.3290)

#: 3×3 colour-correction fits. "Cheung 2004" and "Finlayson 2015" are colour-science's
#: :func:`colour.matrix_colour_correction` with the arguments that make it return a 3×3 matrix
#: (linear terms only; at degree 1 the root-polynomial fit is Cheung's three-term least squares).
#: "Finlayson 1997" is the same least squares constrained to map the perfect white exactly.
COLOUR_CORRECTION_METHODS: dict[str, dict[str, int]] = {
    "Finlayson 1997": {},
    "Cheung 2004": {"terms": 3},
    "Finlayson 2015": {"degree": 1},
}

#: The fit the sensor chain uses: white-point preserving (see the module notes).
DEFAULT_METHOD = "Finlayson 1997"


# --- XYZ → sRGB: the one path ------------------------------------------------------------------


@lru_cache(maxsize=64)
def _xyz_to_srgb_matrix(source_white_xy: tuple[float, float]) -> NDArray[np.float64]:
    cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(
        colour.xy_to_XYZ(np.asarray(source_white_xy, dtype=np.float64)),
        colour.xy_to_XYZ(np.asarray(SRGB_WHITE_XY, dtype=np.float64)),
        transform=CHROMATIC_ADAPTATION_TRANSFORM,
    )
    to_rgb = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB, dtype=np.float64)
    return _readonly(to_rgb @ cat)


def _white_key(source_white_xy: ArrayLike) -> tuple[float, float]:
    xy = np.asarray(source_white_xy, dtype=np.float64)
    if xy.shape != (2,) or not np.all(np.isfinite(xy)) or not (0 < xy[1] and 0 < xy[0] < 1):
        raise ValueError(f"source_white_xy must be a chromaticity (x, y) with y > 0, got {xy}")
    return (float(xy[0]), float(xy[1]))


def xyz_to_linear_srgb(xyz: ArrayLike, source_white_xy: ArrayLike = SRGB_WHITE_XY) -> NDArray[np.float64]:
    """Linear sRGB from XYZ relative to a source white, adapted to sRGB's D65 white (Bradford).

    Parameters
    ----------
    xyz : array_like, shape (…, 3)
        CIE XYZ (any scale; the perfect white of the scene at Y = 1 for display-referred use).
    source_white_xy : array_like, shape (2,), optional
        CIE 1931 xy of the white the XYZ are relative to (see the module notes for which white
        the chain takes). sRGB's D65 by default: no adaptation.

    Returns
    -------
    ndarray, shape (…, 3)
        Linear sRGB, not clipped.

    Notes
    -----
    .. math:: \\mathbf{rgb} = M_{\\mathrm{sRGB}}\\, M_A^{-1}\\,
              \\mathrm{diag}\\!\\left(\\frac{M_A \\mathbf{w}_{D65}}{M_A \\mathbf{w}_s}\\right) M_A\\,
              \\mathbf{XYZ}

    with :math:`M_A` the Bradford cone-response matrix, :math:`\\mathbf{w}` the whites' XYZ at
    Y = 1 and :math:`M_{\\mathrm{sRGB}}` IEC 61966-2-1's XYZ → linear sRGB matrix.

    References
    ----------
    .. [1] Lam, K. M. (1985). Metamerism and colour constancy. PhD thesis, University of
       Bradford (the Bradford transform).
    .. [2] IEC 61966-2-1:1999, Multimedia systems and equipment — Colour measurement and
       management — Part 2-1: Default RGB colour space — sRGB.

    Examples
    --------
    The white of illuminant A, adapted, is sRGB white:

    >>> xyz_to_linear_srgb(white_xyz("A"), whitepoint_xy("A")).round(3)
    array([1., 1., 1.])
    """
    m = _xyz_to_srgb_matrix(_white_key(source_white_xy))
    return np.asarray(xyz, dtype=np.float64) @ m.T


def chromatic_adaptation_record(source_white_xy: ArrayLike) -> dict:
    """What :func:`xyz_to_linear_srgb` did, for meta.json: transform and the two whites.

    A source white that is sRGB's own D65 is not adapted at all: the record says ``"none"``
    rather than naming a transform that did nothing.

    Examples
    --------
    >>> chromatic_adaptation_record(whitepoint_xy("A"))["transform"]
    'Bradford'
    >>> chromatic_adaptation_record((0.3127, 0.329))["transform"]
    'none'
    """
    x, y = _white_key(source_white_xy)
    identity = (round(x, 6), round(y, 6)) == tuple(SRGB_WHITE_XY)
    return {
        "transform": "none" if identity else CHROMATIC_ADAPTATION_TRANSFORM,
        "from_white_xy": [round(x, 6), round(y, 6)],
        "to_white_xy": list(SRGB_WHITE_XY),
    }


def xyz_to_srgb_encoded(
    xyz: ArrayLike,
    illuminant: str | colour.SpectralDistribution = "D65",
    clip: bool = False,
) -> NDArray[np.float64]:
    """Display-encoded sRGB from XYZ (IEC 61966-2-1), through :func:`xyz_to_linear_srgb`.

    Parameters
    ----------
    xyz : array_like, shape (…, 3)
        CIE XYZ with the scene's white at Y = 1.
    illuminant : str or SpectralDistribution, optional
        The scene illuminant: its white (:func:`whitepoint_xy`) is adapted to sRGB's D65 white
        with the Bradford transform.
    clip : bool, optional
        Clip the encoded values to [0, 1] (for an 8-bit PNG). Off by default: out-of-gamut and
        over-exposed values are returned as they are.

    Returns
    -------
    ndarray, shape (…, 3)
        sRGB R'G'B' with the sRGB transfer function (piecewise: 12.92·x below 0.0031308,
        1.055·x^(1/2.4) − 0.055 above), colour-science's ``cctf_encoding(…, "sRGB")``.

    Examples
    --------
    The perfect white is sRGB white:

    >>> xyz_to_srgb_encoded(white_xyz("D65")).round(3)
    array([1., 1., 1.])
    """
    linear = xyz_to_linear_srgb(xyz, whitepoint_xy(illuminant))
    srgb = np.asarray(colour.cctf_encoding(linear, function="sRGB"), dtype=np.float64)
    return np.clip(srgb, 0.0, 1.0) if clip else srgb


# --- colour correction ---------------------------------------------------------------------------


def _check_method(method: str) -> None:
    """The one check of a colour-correction method name."""
    if method not in COLOUR_CORRECTION_METHODS:
        raise ValueError(
            f"unknown colour-correction method {method!r}; known methods: "
            f"{', '.join(COLOUR_CORRECTION_METHODS)}"
        )


def fit_colour_correction_matrix(
    camera_rgb_24: ArrayLike,
    xyz_24: ArrayLike,
    method: str = "Cheung 2004",
    white_target_xyz: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Least-squares 3×3 matrix from camera RGB to XYZ over a set of training colours.

    Parameters
    ----------
    camera_rgb_24 : array_like, shape (N, 3)
        White-balanced camera RGB of the training patches (N ≥ 3; the 24 ColorChecker patches).
    xyz_24 : array_like, shape (N, 3)
        Their reference XYZ.
    method : str, optional
        A key of :data:`COLOUR_CORRECTION_METHODS`: "Cheung 2004" (three linear terms,
        unconstrained) by default, or "Finlayson 1997" (white-point preserving, which
        :func:`fit_colorchecker_matrix` uses by default).
    white_target_xyz : array_like, shape (3,), optional
        For "Finlayson 1997": the XYZ that the camera white (1, 1, 1) must map to exactly
        (required by that method, ignored by the others).

    Returns
    -------
    ndarray, shape (3, 3)
        M such that ``xyz ≈ rgb @ M.T`` (see :func:`apply_colour_correction`).

    Notes
    -----
    :func:`colour.matrix_colour_correction` solves

    .. math:: M = \\arg\\min_M \\sum_i \\lVert M\\, \\mathbf{c}_i - \\mathbf{x}_i \\rVert^2

    in XYZ (not in CIELAB): the fit is linear and unique, and a diagonal white balance applied
    before it does not change the fitted colours (M absorbs it). "Finlayson 1997" adds the
    constraint :math:`M\\,\\mathbf{1} = \\mathbf{x}_w`; with :math:`C` the N×3 camera RGB and
    :math:`M_0` the unconstrained solution, each row :math:`\\mathbf{m}_k` of M is, by a Lagrange
    multiplier,

    .. math:: \\mathbf{m}_k = \\mathbf{m}_{0,k} - \\frac{\\mathbf{m}_{0,k}\\cdot\\mathbf{1} - x_{w,k}}
              {\\mathbf{1}^T (C^T C)^{-1} \\mathbf{1}}\\,(C^T C)^{-1}\\mathbf{1}.

    References
    ----------
    .. [1] Cheung, V., Westland, S., Connah, D., & Ripamonti, C. (2004). A comparative study of
       the characterisation of colour cameras by means of neural networks and polynomial
       transforms. Coloration Technology, 120(1), 19–25.
    .. [2] Finlayson, G. D., Mackiewicz, M., & Hurlbert, A. (2015). Color correction using
       root-polynomial regression. IEEE Transactions on Image Processing, 24(5), 1460–1470.
    .. [3] Finlayson, G. D., & Drew, M. S. (1997). White-point preserving color correction.
       Proc. IS&T/SID 5th Color Imaging Conference, 258–261.

    Examples
    --------
    >>> rgb = np.eye(3)
    >>> fit_colour_correction_matrix(rgb, 2 * rgb, method="Cheung 2004").round(6)
    array([[2., 0., 0.],
           [0., 2., 0.],
           [0., 0., 2.]])
    """
    _check_method(method)
    rgb = np.asarray(camera_rgb_24, dtype=np.float64)
    xyz = np.asarray(xyz_24, dtype=np.float64)
    if rgb.ndim != 2 or rgb.shape[1] != 3 or rgb.shape != xyz.shape or rgb.shape[0] < 3:
        raise ValueError(
            f"camera_rgb_24 and xyz_24 must both be (N, 3) with N >= 3, got {rgb.shape} and {xyz.shape}"
        )
    if method != "Finlayson 1997":
        return np.asarray(
            colour.matrix_colour_correction(rgb, xyz, method=method, **COLOUR_CORRECTION_METHODS[method]),
            dtype=np.float64,
        )
    if white_target_xyz is None:
        raise ValueError(
            'method "Finlayson 1997" needs white_target_xyz, the XYZ of the camera white (1, 1, 1)'
        )
    target = np.asarray(white_target_xyz, dtype=np.float64)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"white_target_xyz must be three finite numbers, got {target}")
    unconstrained = np.linalg.lstsq(rgb, xyz, rcond=None)[0].T  # rows map rgb to X, Y, Z
    ones = np.ones(3)
    direction = np.linalg.solve(rgb.T @ rgb, ones)
    excess = unconstrained @ ones - target
    return unconstrained - np.outer(excess, direction) / (ones @ direction)


def apply_colour_correction(rgb: ArrayLike, matrix: ArrayLike) -> NDArray[np.float64]:
    """Apply a 3×3 colour-correction matrix to the last axis of an image.

    Parameters
    ----------
    rgb : array_like, shape (…, 3)
        White-balanced camera RGB (perfect white at (1, 1, 1) for the ColorChecker fit).
    matrix : array_like, shape (3, 3)
        From :func:`fit_colour_correction_matrix` or given by the user.

    Returns
    -------
    ndarray, shape (…, 3)
        ``rgb @ matrix.T`` (XYZ for a fitted matrix).

    Examples
    --------
    >>> apply_colour_correction([[1.0, 2.0, 3.0]], np.diag([1.0, 0.5, 2.0]))
    array([[1., 1., 6.]])
    """
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (3, 3):
        raise ValueError(f"matrix must be 3×3, got shape {m.shape}")
    rgb = np.asarray(rgb, dtype=np.float64)
    if rgb.ndim < 1 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb must have three channels on its last axis, got shape {rgb.shape}")
    return rgb @ m.T


@dataclass(frozen=True)
class ColorCheckerFit:
    """A colour-correction matrix fitted on the ColorChecker, with its inputs and its ΔE2000.

    To use it on a camera image: subtract the black level, demosaic, ``apply_gains(rgb, gains)``,
    divide by the signal of a perfect white in green (an exposure scale; in relative use any
    scale), then ``apply_colour_correction(rgb, matrix)`` gives XYZ with that white at Y = 1.
    All arrays are read-only (the fit is cached and shared).

    Attributes
    ----------
    sensitivities : str
        Camera name or file/spectrum name.
    illuminant : str
        Illuminant name.
    method : str
        Colour-correction method (:data:`COLOUR_CORRECTION_METHODS`).
    white_rgb : ndarray, shape (3,)
        Camera RGB of the perfect white (:func:`camera_rgb` units).
    gains : ndarray, shape (3,)
        White-balance gains from that white, green = 1.
    camera_rgb : ndarray, shape (24, 3)
        White-balanced patch RGB, perfect white at (1, 1, 1): the fit's input.
    xyz_reference : ndarray, shape (24, 3)
        The patches' XYZ (:func:`colorchecker_reference`).
    matrix : ndarray, shape (3, 3)
        The fitted matrix, camera RGB → XYZ.
    xyz_fitted : ndarray, shape (24, 3)
        ``camera_rgb @ matrix.T``.
    delta_e2000 : ndarray, shape (24,)
        ΔE2000 between fitted and reference XYZ, per patch.
    """

    sensitivities: str
    illuminant: str
    method: str
    white_rgb: NDArray[np.float64]
    gains: NDArray[np.float64]
    camera_rgb: NDArray[np.float64]
    xyz_reference: NDArray[np.float64]
    matrix: NDArray[np.float64]
    xyz_fitted: NDArray[np.float64]
    delta_e2000: NDArray[np.float64]

    @property
    def delta_e_mean(self) -> float:
        """Mean ΔE2000 over the 24 patches."""
        return float(self.delta_e2000.mean())

    @property
    def delta_e_max(self) -> float:
        """Largest ΔE2000 of the 24 patches."""
        return float(self.delta_e2000.max())

    @property
    def delta_e_neutral_mean(self) -> float:
        """Mean ΔE2000 over the six neutral patches (:data:`NEUTRAL_PATCHES`)."""
        return float(self.delta_e2000[NEUTRAL_PATCHES].mean())

    @property
    def delta_e_neutral_max(self) -> float:
        """Largest ΔE2000 of the six neutral patches."""
        return float(self.delta_e2000[NEUTRAL_PATCHES].max())


def _fit(
    sens: RGB_CameraSensitivities,
    sens_name: str,
    illuminant: str | colour.SpectralDistribution,
    method: str,
) -> ColorCheckerFit:
    ref = colorchecker_reference(illuminant)
    patches_rgb = camera_rgb(ref.reflectances, illuminant, sens)
    white_rgb = camera_rgb(1.0, illuminant, sens)
    gains = gains_from_illuminant(white_rgb)
    # After the gains the white reads (W_G, W_G, W_G); dividing by W_G puts it at (1, 1, 1).
    balanced = apply_gains(patches_rgb, gains) / white_rgb[1]
    # The perfect white's reference XYZ, on the same (ASTM E308) footing as the patches'.
    matrix = fit_colour_correction_matrix(
        balanced, ref.xyz, method=method, white_target_xyz=white_xyz(illuminant)
    )
    fitted = apply_colour_correction(balanced, matrix)
    return ColorCheckerFit(
        sensitivities=sens_name,
        illuminant=ref.illuminant,
        method=method,
        white_rgb=_readonly(white_rgb),
        gains=_readonly(gains),
        camera_rgb=_readonly(balanced),
        xyz_reference=ref.xyz,
        matrix=_readonly(matrix),
        xyz_fitted=_readonly(fitted),
        delta_e2000=_readonly(delta_e2000_from_xyz(fitted, ref.xyz, illuminant)),
    )


@lru_cache(maxsize=32)
def _fit_cached(key: tuple, illuminant: str, method: str) -> ColorCheckerFit:
    kind, name = key[0], key[1]
    sens = camera_sensitivities(name) if kind == "camera" else load_sensitivities_csv(name)
    return _fit(sens, name if kind == "camera" else Path(name).stem, illuminant, method)


def fit_colorchecker_matrix(
    sensitivities: str | os.PathLike[str] | colour.MultiSpectralDistributions,
    illuminant: str | colour.SpectralDistribution = "D65",
    method: str = DEFAULT_METHOD,
) -> ColorCheckerFit:
    """Fit the camera-RGB → XYZ matrix on the 24 ColorChecker patches for a camera and illuminant.

    Parameters
    ----------
    sensitivities : str, path or MultiSpectralDistributions
        A camera of :data:`colour.MSDS_CAMERA_SENSITIVITIES`, a CSV file, or three spectral
        sensitivities.
    illuminant : str or SpectralDistribution, optional
        The scene illuminant; D65 by default.
    method : str, optional
        A key of :data:`COLOUR_CORRECTION_METHODS`.

    Returns
    -------
    ColorCheckerFit
        The matrix, the white-balance gains and the ΔE2000 of the fit. Fits by name (camera,
        CSV path, illuminant) are cached: the same arguments return the same object. A CSV file
        is re-read when its modification time changes; spectra given as objects are not cached.

    Notes
    -----
    1. Camera RGB of the 24 reflectances and of the perfect white under the illuminant
       (:func:`camera_rgb`); 2. white balance from the white (:func:`gains_from_illuminant`),
       scaled so that white is (1, 1, 1); 3. 3×3 least squares to the patches' XYZ
       (:func:`fit_colour_correction_matrix`); 4. ΔE2000 of the fitted colours.

    For "Nikon 5100 (NPL)" under D65, on the camera's 5 nm samples, the default white-point
    preserving fit (Finlayson 1997) gives ΔE2000 mean 0.885, max 3.318 (patch 17, cyan), neutral
    patches mean 0.187 and max 0.633; the unconstrained Cheung 2004 fit mean 0.988, max 2.767,
    neutral mean 0.611 and max 0.755 (it trades the neutrals for the saturated colours).

    Examples
    --------
    >>> fit = fit_colorchecker_matrix("Nikon 5100 (NPL)", "D65")
    >>> round(fit.delta_e_mean, 2), round(fit.delta_e_max, 2)
    (0.88, 3.32)
    """
    _check_method(method)  # before anything is computed or cached
    if isinstance(sensitivities, colour.MultiSpectralDistributions) or not isinstance(illuminant, str):
        sens = resolve_sensitivities(sensitivities)
        return _fit(sens, sens.name, illuminant, method)
    illuminant_sd(illuminant)  # a clear error for an unknown name before anything is cached
    if isinstance(sensitivities, os.PathLike) or str(sensitivities).lower().endswith(".csv"):
        path = Path(sensitivities).resolve()
        try:
            mtime_ns = path.stat().st_mtime_ns
        except OSError:
            load_sensitivities_csv(path)  # raises the file error
            raise
        return _fit_cached(("csv", str(path), mtime_ns), illuminant, method)
    camera_sensitivities(sensitivities)  # a clear error, listing the cameras
    return _fit_cached(("camera", sensitivities), illuminant, method)
