"""White balance: per-channel gains that make a neutral surface read equal R, G and B.

Gains are always normalised so that green is 1: green is the channel with the most sites in a
Bayer mosaic and usually the highest signal, so leaving it untouched keeps the noise of the
luminance-like channel and the headroom of the others as they were. Gains apply to linear camera
RGB (after black-level subtraction), on the last axis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "NoLightError",
    "apply_gains",
    "gains_from_illuminant",
    "gains_gray_world",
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
