"""Demosaicing: estimating the two missing colours at every site of a Bayer mosaic.

The algorithms are colour-demosaicing's, reached through :data:`DEMOSAICING_METHODS` and the one
dispatcher :func:`demosaic` (colour-science style). The keys are the names the scene file uses:

========== ====================================================================================
key        algorithm
========== ====================================================================================
bilinear   bilinear interpolation of each channel from its own sites
malvar2004 Malvar, He & Cutler (2004): bilinear plus a gradient correction from the other channels
menon2007  Menon, Andriani & Calvagno (2007): directional filtering with a posteriori decision
           (DDFAPD), with the refining step
========== ====================================================================================

On natural images the ranking is Menon 2007 > Malvar 2004 > bilinear, by about 1–2 dB and 3–4 dB
of CPSNR (docs/physics.md, "Sensor and colour"); :func:`cpsnr` is the measure.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from colour_demosaicing import (
    demosaicing_CFA_Bayer_bilinear,
    demosaicing_CFA_Bayer_Malvar2004,
    demosaicing_CFA_Bayer_Menon2007,
)
from numpy.typing import ArrayLike, NDArray

from lenssim.pipeline.cfa import NO_CFA, validate_pattern

__all__ = [
    "CPSNR_BORDER_PX",
    "DEMOSAICING_METHODS",
    "cpsnr",
    "demosaic",
]

#: Demosaicing algorithms by scene-file name; each takes ``(cfa, pattern)`` and returns H×W×3.
DEMOSAICING_METHODS: dict[str, Callable[..., NDArray[np.float64]]] = {
    "bilinear": demosaicing_CFA_Bayer_bilinear,
    "malvar2004": demosaicing_CFA_Bayer_Malvar2004,
    "menon2007": demosaicing_CFA_Bayer_Menon2007,
}

#: Pixels excluded on each side by :func:`cpsnr`: the demosaicers' 5×5 kernels (Malvar 2004) and
#: Menon's 5-tap directional filters plus its refining step reach 2–4 px, and colour-demosaicing
#: pads by mirroring, so the outer ring is scored on invented neighbours. 8 px leaves a margin.
CPSNR_BORDER_PX = 8


def demosaic(raw2d: ArrayLike, pattern: str, method: str = "menon2007") -> NDArray[np.float64]:
    """Full-colour image from a Bayer mosaic.

    Parameters
    ----------
    raw2d : array_like, shape (H, W)
        The mosaic, black level already subtracted (any linear unit: DN, electrons); in the
        chain also white-balanced, site by site, so that the channels are on one scale, which
        Malvar 2004 and Menon 2007 assume (docs/pipeline.md). For
        ``pattern="none"`` an H×W×3 image, returned unchanged.
    pattern : str
        One of :data:`lenssim.pipeline.cfa.PATTERNS`, or ``"none"``.
    method : str, optional
        A key of :data:`DEMOSAICING_METHODS` (case-insensitive); ``"menon2007"`` by default.

    Returns
    -------
    ndarray of float64, shape (H, W, 3)
        Linear camera RGB. Inside the image, bilinear and Malvar 2004 keep the known channel of
        each site as measured (Menon 2007's refining step may adjust it). colour-demosaicing
        convolves with reflected borders, which double-count the edge sites: the outer one or
        two pixels are wrong even on a flat field (see :data:`CPSNR_BORDER_PX`).

    Raises
    ------
    ValueError
        For an unknown method or pattern (the message lists the known ones) or a non-2-D mosaic.

    References
    ----------
    .. [1] Malvar, H. S., He, L.-W., & Cutler, R. (2004). High-quality linear interpolation for
       demosaicing of Bayer-patterned color images. ICASSP 2004, iii-485.
    .. [2] Menon, D., Andriani, S., & Calvagno, G. (2007). Demosaicing with directional filtering
       and a posteriori decision. IEEE Transactions on Image Processing, 16(1), 132–141.

    Examples
    --------
    A flat grey mosaic demosaics to flat grey with every method:

    >>> out = demosaic(np.full((8, 8), 0.5), "RGGB", method="malvar2004")
    >>> out.shape, bool(np.allclose(out, 0.5))
    ((8, 8, 3), True)
    """
    key = method.lower() if isinstance(method, str) else method
    if key not in DEMOSAICING_METHODS:
        raise ValueError(
            f"unknown demosaicing method {method!r}; known methods: {', '.join(DEMOSAICING_METHODS)}"
        )
    pattern = validate_pattern(pattern)
    raw = np.asarray(raw2d, dtype=np.float64)
    if pattern == NO_CFA:
        if raw.ndim != 3 or raw.shape[-1] != 3:
            raise ValueError(f'with pattern "none" the raw image must be H×W×3, got {raw.shape}')
        return raw
    if raw.ndim != 2:
        raise ValueError(f"raw2d must be a 2-D mosaic, got shape {raw.shape}")
    if min(raw.shape) < 4:
        raise ValueError(f"the mosaic must be at least 4×4 pixels, got {raw.shape}")
    return np.asarray(DEMOSAICING_METHODS[key](raw, pattern), dtype=np.float64)


def cpsnr(
    reference_rgb: ArrayLike,
    test_rgb: ArrayLike,
    peak: float = 1.0,
    border_px: int = CPSNR_BORDER_PX,
) -> float:
    """Colour peak signal-to-noise ratio of an image against a reference, in decibels.

    Parameters
    ----------
    reference_rgb, test_rgb : array_like, shape (H, W, 3)
        The ground truth (for demosaicing: the full-colour image before mosaicking) and the
        estimate, in the same linear unit.
    peak : float, optional
        The largest possible value (1 for images in [0, 1], 255 for 8-bit).
    border_px : int, optional
        Pixels dropped on each of the four sides before scoring (see :data:`CPSNR_BORDER_PX`).

    Returns
    -------
    float
        CPSNR in dB; ``inf`` for identical images.

    Notes
    -----
    One mean squared error over all three channels and all interior pixels (not the mean of
    per-channel PSNRs):

    .. math:: \\mathrm{CPSNR} = 10 \\log_{10} \\frac{\\mathrm{peak}^2}
              {\\frac{1}{3N} \\sum_{c \\in \\{R,G,B\\}} \\sum_{i} (I_{c,i} - \\hat I_{c,i})^2}

    the measure of the demosaicing literature, for example Menon et al. (2007) [1]_.

    References
    ----------
    .. [1] Menon, D., Andriani, S., & Calvagno, G. (2007). Demosaicing with directional filtering
       and a posteriori decision. IEEE Transactions on Image Processing, 16(1), 132–141.

    Examples
    --------
    An error of 0.01 everywhere is 40 dB:

    >>> round(cpsnr(np.zeros((20, 20, 3)), np.full((20, 20, 3), 0.01)), 6)
    40.0
    """
    ref = np.asarray(reference_rgb, dtype=np.float64)
    test = np.asarray(test_rgb, dtype=np.float64)
    if ref.shape != test.shape or ref.ndim != 3 or ref.shape[-1] != 3:
        raise ValueError(f"both images must have the same H×W×3 shape, got {ref.shape} and {test.shape}")
    if not peak > 0:
        raise ValueError(f"peak must be positive, got {peak}")
    b = int(border_px)
    if b < 0 or 2 * b >= min(ref.shape[:2]):
        raise ValueError(f"border_px={border_px} leaves no pixels in a {ref.shape[:2]} image")
    if b:
        ref, test = ref[b:-b, b:-b], test[b:-b, b:-b]
    mse = float(np.mean((ref - test) ** 2))
    if mse == 0:
        return float("inf")
    return float(10.0 * np.log10(peak**2 / mse))
