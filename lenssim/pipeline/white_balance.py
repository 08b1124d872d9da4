"""White balance: per-channel gains that make a neutral surface read equal R, G and B.

Gains are always normalised so that green is 1: green is the channel with the most sites in a
Bayer mosaic and usually the highest signal, so leaving it untouched keeps the noise of the
luminance-like channel and the headroom of the others as they were. Gains apply to linear camera
signal after black-level subtraction: on the last axis of an RGB image (:func:`apply_gains`), or
site by site on a Bayer mosaic before demosaicing (:func:`apply_gains_mosaic`, the order of
:mod:`lenssim.pipeline.chain` and of dcraw's ``scale_colors``; docs/pipeline.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lenssim.pipeline.cfa import NO_CFA, cfa_masks, pattern_channels, validate_pattern

__all__ = [
    "NoLightError",
    "apply_gains",
    "apply_gains_mosaic",
    "gains_from_illuminant",
    "gains_gray_world",
    "gains_gray_world_mosaic",
    "highlight_clip_level",
    "mosaic_channel_means",
]


class NoLightError(ValueError):
    """Grey world was asked for gains of an image with no light in some channel."""


def _gains_from_neutral(rgb_of_neutral: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    if rgb_of_neutral.shape != (3,):
        raise ValueError(f"{what} must have three components (R, G, B), got {rgb_of_neutral.shape}")
    if not np.all(np.isfinite(rgb_of_neutral)) or np.any(rgb_of_neutral <= 0):
        raise ValueError(f"{what} must be finite and positive in every channel, got {rgb_of_neutral}")
    return rgb_of_neutral[1] / rgb_of_neutral


def gains_from_illuminant(camera_rgb_of_white: ArrayLike) -> NDArray[np.float64]:
    """White-balance gains from the camera's response to a white (or grey) surface.

    Parameters
    ----------
    camera_rgb_of_white : array_like, shape (3,)
        Camera R, G, B of a perfect diffuser (or any spectrally flat grey) under the scene
        illuminant, in linear units, for example
        :func:`lenssim.pipeline.colour_correction.camera_rgb` of a constant reflectance.

    Returns
    -------
    ndarray, shape (3,)
        Gains (G/R, 1, G/B): after them the white reads R = G = B.

    Notes
    -----
    .. math:: g_c = \\frac{W_G}{W_c}, \\qquad c \\in \\{R, G, B\\}

    the von Kries-style diagonal correction applied in camera space, as a raw converter does
    with the "as shot" neutral.

    Examples
    --------
    >>> gains_from_illuminant([0.5, 1.0, 0.8])
    array([2.  , 1.  , 1.25])
    """
    return _gains_from_neutral(np.asarray(camera_rgb_of_white, dtype=np.float64), "camera_rgb_of_white")


def gains_gray_world(rgb: ArrayLike) -> NDArray[np.float64]:
    """White-balance gains under the grey-world assumption (Buchsbaum 1980).

    Parameters
    ----------
    rgb : array_like, shape (…, 3)
        Linear camera RGB image (black level subtracted); non-finite pixels are ignored.

    Returns
    -------
    ndarray, shape (3,)
        Gains (mean G / mean R, 1, mean G / mean B).

    Raises
    ------
    NoLightError
        (a ValueError) when a channel's mean is zero or negative: a black image has no
        illuminant to estimate.

    Notes
    -----
    The scene's average reflectance is assumed achromatic, so the image's channel means are
    taken as the camera's response to the illuminant:

    .. math:: g_c = \\frac{\\bar G}{\\bar c}

    It fails on scenes dominated by one colour (a lawn, a sky); the illuminant method does not.

    References
    ----------
    .. [1] Buchsbaum, G. (1980). A spatial processor model for object colour perception.
       Journal of the Franklin Institute, 310(1), 1–26.

    Examples
    --------
    >>> img = np.dstack([np.full((2, 2), 0.2), np.full((2, 2), 0.4), np.full((2, 2), 0.1)])
    >>> gains_gray_world(img)
    array([2., 1., 4.])
    """
    rgb = np.asarray(rgb, dtype=np.float64)
    if rgb.ndim < 1 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb must have three channels on its last axis, got shape {rgb.shape}")
    pixels = rgb.reshape(-1, 3)
    pixels = pixels[np.all(np.isfinite(pixels), axis=1)]
    if pixels.size == 0:
        raise ValueError("rgb has no finite pixels")
    means = pixels.mean(axis=0)
    if np.any(means <= 0):
        dark = ", ".join("RGB"[c] for c in np.flatnonzero(means <= 0))
        raise NoLightError(f"the image is black (mean {dark} ≤ 0); gray_world needs light in every channel")
    return _gains_from_neutral(means, "the mean of rgb")


def apply_gains(rgb: ArrayLike, gains: ArrayLike) -> NDArray[np.float64]:
    """Multiply each channel of an image by its white-balance gain.

    Parameters
    ----------
    rgb : array_like, shape (…, 3)
        Linear camera RGB.
    gains : array_like, shape (3,)
        Positive gains for R, G, B (from :func:`gains_from_illuminant`, :func:`gains_gray_world`,
        or given by the user).

    Returns
    -------
    ndarray of float64, shape (…, 3)
        ``rgb * gains``.

    Examples
    --------
    >>> apply_gains([[0.5, 1.0, 0.8]], [2.0, 1.0, 1.25])
    array([[1., 1., 1.]])
    """
    rgb = np.asarray(rgb, dtype=np.float64)
    gains = np.asarray(gains, dtype=np.float64)
    if gains.shape != (3,):
        raise ValueError(f"gains must have three components (R, G, B), got shape {gains.shape}")
    if not np.all(np.isfinite(gains)) or np.any(gains <= 0):
        raise ValueError(f"gains must be finite and positive, got {gains}")
    if rgb.ndim < 1 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb must have three channels on its last axis, got shape {rgb.shape}")
    return rgb * gains


def mosaic_channel_means(raw2d: ArrayLike, pattern: str) -> NDArray[np.float64]:
    """Mean of the red, green and blue sites of a Bayer mosaic, each over its own sites.

    Parameters
    ----------
    raw2d : array_like, shape (H, W)
        The mosaic, black level subtracted; non-finite sites are ignored. For ``pattern="none"``
        an H×W×3 image, whose per-channel means are returned.
    pattern : str
        One of :data:`lenssim.pipeline.cfa.PATTERNS`, or ``"none"``.

    Returns
    -------
    ndarray, shape (3,)
        (mean R sites, mean G sites, mean B sites); NaN for a channel with no finite site.

    Examples
    --------
    >>> mosaic_channel_means(np.array([[1.0, 2.0], [4.0, 3.0]]), "RGGB")
    array([1., 3., 3.])
    """
    pattern = validate_pattern(pattern)
    raw = np.asarray(raw2d, dtype=np.float64)
    if pattern == NO_CFA:
        if raw.ndim != 3 or raw.shape[-1] != 3:
            raise ValueError(f'with pattern "none" the image must be H×W×3, got shape {raw.shape}')
        pixels = raw.reshape(-1, 3)
        pixels = pixels[np.all(np.isfinite(pixels), axis=1)]
        return pixels.mean(axis=0) if pixels.size else np.full(3, np.nan)
    if raw.ndim != 2:
        raise ValueError(f"raw2d must be a 2-D mosaic, got shape {raw.shape}")
    masks = cfa_masks(raw.shape, pattern) & np.isfinite(raw)[..., None]
    means = np.full(3, np.nan)
    for c in range(3):
        if masks[..., c].any():
            means[c] = raw[masks[..., c]].mean()
    return means


def gains_gray_world_mosaic(raw2d: ArrayLike, pattern: str) -> NDArray[np.float64]:
    """Grey-world gains (Buchsbaum 1980) estimated on the mosaic, before demosaicing.

    Parameters
    ----------
    raw2d : array_like, shape (H, W)
        The mosaic, black level subtracted (H×W×3 for ``pattern="none"``).
    pattern : str
        One of :data:`lenssim.pipeline.cfa.PATTERNS`, or ``"none"``.

    Returns
    -------
    ndarray, shape (3,)
        (mean G / mean R, 1, mean G / mean B), the means over each channel's own CFA sites
        (:func:`mosaic_channel_means`).

    Raises
    ------
    NoLightError
        When a channel's mean is zero, negative or undefined (no finite site).

    Notes
    -----
    :func:`gains_gray_world` takes the channel means of a full-colour image; in the chain the
    gains are applied before demosaicing, so the demosaiced image does not exist yet. Each
    channel's mean over its own sites is an unbiased estimate of that channel's mean over the
    image (the sites sample the image on a regular lattice); on an image that is smooth on the
    scale of 2 pixels the two estimates agree, and bilinear interpolation of the sites gives the
    same mean up to the border pixels.

    Examples
    --------
    >>> raw = np.tile([[0.2, 0.4], [0.4, 0.1]], (2, 2))  # RGGB: R 0.2, G 0.4, B 0.1
    >>> gains_gray_world_mosaic(raw, "RGGB")
    array([2., 1., 4.])
    """
    means = mosaic_channel_means(raw2d, pattern)
    bad = ~(means > 0)  # NaN (no finite site) counts as no light
    if np.any(bad):
        dark = ", ".join("RGB"[c] for c in np.flatnonzero(bad))
        raise NoLightError(f"the image is black (mean {dark} ≤ 0); gray_world needs light in every channel")
    return _gains_from_neutral(means, "the mean of the mosaic's channels")


def highlight_clip_level(saturation_dn: ArrayLike, gains: ArrayLike) -> NDArray[np.float64]:
    """The level every site is clipped at after the white-balance gains: saturation × min(gains).

    Parameters
    ----------
    saturation_dn : array_like
        The signal (DN above black, after any flat field) at which a site saturates: a scalar, or
        an H×W map when a flat field has scaled it pixel by pixel.
    gains : array_like, shape (3,)
        The white-balance gains.

    Returns
    -------
    ndarray
        ``saturation_dn * min(gains)``.

    Notes
    -----
    A saturated site's true value is unknown, only that it is at least the saturation level S.
    Multiplied by its gain it would read S·g_c, a different value in each channel, so a blown
    highlight would demosaic to a colour (pink, with green's gain the smallest but one). dcraw's
    ``scale_colors`` (highlight mode 0, "clip", its default) normalises the multipliers so the
    smallest is 1 and clips every scaled value at the white level; in lenssim's units (green = 1)
    that is S·min(g). A saturated site of any channel then reads the same value, and a blown
    highlight is neutral white. The price: a site of a channel with a larger gain that was below
    saturation but above S·min(g)/g_c is clipped too (dcraw's "-H 1", unclipped, keeps them and
    lets highlights go pink; lenssim follows the default).

    Examples
    --------
    >>> highlight_clip_level(4000.0, [0.9, 1.0, 1.2])
    array(3600.)
    """
    gains = np.asarray(gains, dtype=np.float64)
    return np.asarray(np.asarray(saturation_dn, dtype=np.float64) * float(gains.min()))


def apply_gains_mosaic(
    raw2d: ArrayLike, pattern: str, gains: ArrayLike, clip_level: ArrayLike | None = None
) -> tuple[NDArray[np.float64], int]:
    """Multiply each site of a Bayer mosaic by the gain of its filter's channel, then clip.

    Parameters
    ----------
    raw2d : array_like, shape (H, W)
        The mosaic, black level subtracted (H×W×3 for ``pattern="none"``).
    pattern : str
        One of :data:`lenssim.pipeline.cfa.PATTERNS`, or ``"none"``.
    gains : array_like, shape (3,)
        Positive gains for R, G, B.
    clip_level : array_like, optional
        Upper limit after the gains (scalar or H×W, :func:`highlight_clip_level`); none by
        default. Values below zero (read noise under the black level) are kept: clipping them
        would bias dark regions.

    Returns
    -------
    (ndarray of float64, int)
        The balanced mosaic, and the number of sites the clip lowered.

    Notes
    -----
    .. math:: y_{ij} = \\min(g_{c(i,j)}\\, x_{ij},\\ \\mathrm{clip}_{ij})

    with c(i, j) the channel of site (i, j) (:func:`lenssim.pipeline.cfa.pattern_channels`).
    Without the clip, and for any demosaicer that interpolates each channel from its own sites
    only (bilinear), this commutes with demosaicing; demosaicers that use the other channels
    (Malvar 2004's gradient correction, Menon 2007's colour differences) assume the channels are
    on a comparable scale, which the gains provide.

    Examples
    --------
    >>> out, n = apply_gains_mosaic(np.ones((2, 2)), "RGGB", [2.0, 1.0, 1.5])
    >>> out.tolist(), n
    ([[2.0, 1.0], [1.0, 1.5]], 0)
    """
    pattern = validate_pattern(pattern)
    raw = np.asarray(raw2d, dtype=np.float64)
    gains = np.asarray(gains, dtype=np.float64)
    if gains.shape != (3,):
        raise ValueError(f"gains must have three components (R, G, B), got shape {gains.shape}")
    if not np.all(np.isfinite(gains)) or np.any(gains <= 0):
        raise ValueError(f"gains must be finite and positive, got {gains}")
    if pattern == NO_CFA:
        balanced = apply_gains(raw, gains)
        level = None if clip_level is None else np.asarray(clip_level, dtype=np.float64)
        if level is not None and level.ndim == 2:
            level = level[..., None]
    else:
        if raw.ndim != 2:
            raise ValueError(f"raw2d must be a 2-D mosaic, got shape {raw.shape}")
        h, w = raw.shape
        block = gains[pattern_channels(pattern)]
        balanced = raw * np.tile(block, ((h + 1) // 2, (w + 1) // 2))[:h, :w]
        level = None if clip_level is None else np.asarray(clip_level, dtype=np.float64)
    if level is None:
        return balanced, 0
    over = balanced > level
    return np.where(over, level, balanced), int(np.count_nonzero(over))
