"""Bayer colour filter arrays: pattern names, masks, mosaicking and a filter-colour view.

The pattern name reads the top-left 2×2 block row by row (docs/contributing.md, docs/physics.md "Sensor and
colour"): ``RGGB`` has red at (row 0, col 0), green at (0, 1) and (1, 0), blue at (1, 1). The masks
come from colour-demosaicing's :func:`colour_demosaicing.masks_CFA_Bayer`, which follows the same
convention; this module pins the names, validates them once, and adds the "none" case (a sensor
without a mosaic, such as a three-chip camera or a Foveon-like stack).

Images are numpy arrays indexed ``img[row, col]`` (H×W mosaics, H×W×3 RGB with channels R, G, B).
"""

from __future__ import annotations

import numpy as np
from colour_demosaicing import masks_CFA_Bayer, mosaicing_CFA_Bayer
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "NO_CFA",
    "PATTERNS",
    "cfa_colour_image",
    "cfa_masks",
    "mosaic",
    "pattern_channels",
    "validate_pattern",
]

#: The Bayer patterns, named by the top-left 2×2 block read row by row.
PATTERNS: tuple[str, ...] = ("RGGB", "BGGR", "GRBG", "GBRG")

#: The pattern name of a sensor without a colour filter array: every pixel sees R, G and B.
NO_CFA = "none"

_CHANNEL_INDEX = {"R": 0, "G": 1, "B": 2}


def validate_pattern(pattern: str, *, allow_none: bool = True) -> str:
    """Return the canonical spelling of a CFA pattern name, or raise ValueError.

    Parameters
    ----------
    pattern : str
        One of :data:`PATTERNS` (any case), or ``"none"`` when ``allow_none`` is true.
    allow_none : bool, optional
        Whether ``"none"`` (no mosaic) is accepted.

    Returns
    -------
    str
        The upper-case Bayer name, or ``"none"``.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known ones.

    Examples
    --------
    >>> validate_pattern("rggb")
    'RGGB'
    >>> validate_pattern("RGBG")
    Traceback (most recent call last):
    ...
    ValueError: unknown CFA pattern 'RGBG'; known patterns: RGGB, BGGR, GRBG, GBRG, none
    """
    known = PATTERNS + ((NO_CFA,) if allow_none else ())
    if isinstance(pattern, str):
        if pattern.upper() in PATTERNS:
            return pattern.upper()
        if allow_none and pattern.lower() == NO_CFA:
            return NO_CFA
    raise ValueError(f"unknown CFA pattern {pattern!r}; known patterns: {', '.join(known)}")


def pattern_channels(pattern: str) -> NDArray[np.int_]:
    """Channel index (0 = R, 1 = G, 2 = B) of each site of the pattern's 2×2 block.

    Parameters
    ----------
    pattern : str
        A Bayer pattern of :data:`PATTERNS`.

    Returns
    -------
    ndarray of int, shape (2, 2)
        ``block[row, col]``; the full sensor repeats it with period 2 in both directions.

    Examples
    --------
    >>> pattern_channels("GBRG")
    array([[1, 2],
           [0, 1]])
    """
    pattern = validate_pattern(pattern, allow_none=False)
    return np.array([_CHANNEL_INDEX[c] for c in pattern]).reshape(2, 2)


def cfa_masks(shape_hw: tuple[int, int], pattern: str) -> NDArray[np.bool_]:
    """Boolean masks of the red, green and blue sites of a Bayer sensor.

    Parameters
    ----------
    shape_hw : tuple of int
        Sensor size (height, width) in pixels.
    pattern : str
        A Bayer pattern of :data:`PATTERNS`.

    Returns
    -------
    ndarray of bool, shape (H, W, 3)
        ``masks[..., c]`` is true where the filter passes channel c (R, G, B); exactly one channel
        is true at each pixel.

    Notes
    -----
    Wraps :func:`colour_demosaicing.masks_CFA_Bayer`, stacking its (R, G, B) tuple on the last
    axis so that ``rgb * masks`` keeps each pixel's own colour.

    References
    ----------
    .. [1] Bayer, B. E. (1976). Color imaging array. US Patent 3,971,065.

    Examples
    --------
    >>> cfa_masks((2, 2), "RGGB")[..., 0]
    array([[ True, False],
           [False, False]])
    """
    pattern = validate_pattern(pattern, allow_none=False)
    if len(shape_hw) != 2 or min(shape_hw) < 1:
        raise ValueError(f"shape_hw must be (height, width) with positive sizes, got {shape_hw}")
    return np.stack(masks_CFA_Bayer(tuple(int(s) for s in shape_hw), pattern), axis=-1)


def mosaic(rgb: ArrayLike, pattern: str) -> NDArray[np.float64]:
    """Sample a full-colour image through a colour filter array.

    Parameters
    ----------
    rgb : array_like, shape (H, W, 3)
        Per-channel signal at every pixel (for example electrons per channel, before noise).
    pattern : str
        A Bayer pattern of :data:`PATTERNS`, or ``"none"``.

    Returns
    -------
    ndarray
        H×W: each pixel's value in the channel of its filter. For ``"none"`` the H×W×3 input is
        returned unchanged (as a float64 array): there is no mosaic to apply, and every later stage
        (:func:`lenssim.pipeline.demosaic.demosaic`, :func:`cfa_colour_image`) passes it through.

    Notes
    -----
    Wraps :func:`colour_demosaicing.mosaicing_CFA_Bayer`:
    ``raw[i, j] = rgb[i, j, c(i mod 2, j mod 2)]`` with c from :func:`pattern_channels`.

    Examples
    --------
    >>> rgb = np.dstack([np.full((2, 2), 1.0), np.full((2, 2), 2.0), np.full((2, 2), 3.0)])
    >>> mosaic(rgb, "BGGR")
    array([[3., 2.],
           [2., 1.]])
    """
    pattern = validate_pattern(pattern)
    rgb = np.asarray(rgb, dtype=np.float64)
    if rgb.ndim != 3 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb must have shape (H, W, 3), got {rgb.shape}")
    if pattern == NO_CFA:
        return rgb
    return np.asarray(mosaicing_CFA_Bayer(rgb, pattern), dtype=np.float64)


def cfa_colour_image(raw2d: ArrayLike, pattern: str) -> NDArray[np.float64]:
    """Show a mosaic in its filter colours: each site lit only in its own channel.

    Parameters
    ----------
    raw2d : array_like, shape (H, W)
        A mosaic (digital numbers, electrons, …). For ``pattern="none"`` an H×W×3 image, returned
        unchanged.
    pattern : str
        A Bayer pattern of :data:`PATTERNS`, or ``"none"``.

    Returns
    -------
    ndarray, shape (H, W, 3)
        ``raw2d`` at the red sites in channel R and zero in G and B, and so on: the familiar
        red–green–blue checkerboard picture of a raw file (for ``raw.png``; scale it for display).

    Examples
    --------
    >>> cfa_colour_image(np.array([[1.0, 2.0], [3.0, 4.0]]), "RGGB")[..., 2]
    array([[0., 0.],
           [0., 4.]])
    """
    pattern = validate_pattern(pattern)
    raw = np.asarray(raw2d, dtype=np.float64)
    if pattern == NO_CFA:
        if raw.ndim != 3 or raw.shape[-1] != 3:
            raise ValueError(f'with pattern "none" the raw image must be H×W×3, got {raw.shape}')
        return raw
    if raw.ndim != 2:
        raise ValueError(f"raw2d must be a 2-D mosaic, got shape {raw.shape}")
    return raw[..., None] * cfa_masks(raw.shape, pattern)
