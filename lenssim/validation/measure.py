"""Measurements on rendered images: centroids, edge blur, disc moments, block statistics.

Pure numpy/scipy (no mitsuba, no drjit), so that renders saved to disk can be measured anywhere.

Pixel convention (docs/physics.md, "Conventions"): pixel ``(u, v)`` is (column, row) and the centre of
the top-left pixel is ``(0, 0)``; images are numpy arrays indexed ``img[row, col]`` (H×W or
H×W×C). A pixel is treated as the integral of the irradiance over a 1 × 1 px square centred on
its coordinates (a box reconstruction filter), which is why the edge model below carries a 1-px box
and the second-moment estimator subtracts the box variance 1/12 px².
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from lenssim.optics import analytic

__all__ = [
    "ESF_10_90_WIDTH_PER_DIAMETER",
    "block_means",
    "block_stderr",
    "blob_centroids",
    "disc_second_moment_blur_px",
    "edge_profile",
    "edge_spread_disc",
    "edge_spread_disc_box",
    "fit_edge_blur_px",
    "luminance",
    "radial_coordinate_px",
]

#: 10–90 % width of the uniform-disc edge-spread function, in units of the disc diameter c
#: (docs/physics.md, "Measuring renders"; derived in ``analytic.edge_width_10_90``).
ESF_10_90_WIDTH_PER_DIAMETER = analytic.DISC_ESF_10_90_WIDTH


def luminance(img: np.ndarray) -> np.ndarray:
    """Reduce an image to one channel: the unweighted mean of its channels.

    Parameters
    ----------
    img : ndarray, H×W or H×W×C
        Image; a 2-D image is returned unchanged.

    Returns
    -------
    ndarray, H×W
        ``img.mean(axis=-1)`` for a multi-channel image, ``img`` itself for a 2-D one.

    Notes
    -----
    The channels are weighted equally, not with the Rec. 709 luminance weights: the measurements
    here compare geometry (where the light lands), and an achromatic emitter renders the same in
    every channel, so the plain mean keeps the most signal and makes no colour-space assumption.

    Examples
    --------
    >>> luminance(np.array([[[0.0, 3.0, 6.0]]]))
    array([[3.]])
    """
    img = np.asarray(img)
    if img.ndim == 2:
        return img
    if img.ndim == 3:
        return img.mean(axis=-1)
    raise ValueError(f"expected an H×W or H×W×C image, got shape {img.shape}")


def _window(
    img: np.ndarray, center_uv: tuple[float, float], window_px: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels whose centres lie within ``|u - u_c| <= window_px`` and ``|v - v_c| <= window_px``.

    Returns the window's values and the (u, v) coordinates of its pixel centres (2-D arrays).
    Raises ValueError when part of the window lies outside the image.
    """
    if not window_px > 0:
        raise ValueError(f"window_px must be positive, got {window_px}")
    height, width = img.shape
    uc, vc = float(center_uv[0]), float(center_uv[1])
    u_lo, u_hi = int(np.ceil(uc - window_px)), int(np.floor(uc + window_px))
    v_lo, v_hi = int(np.ceil(vc - window_px)), int(np.floor(vc + window_px))
    if u_lo < 0 or v_lo < 0 or u_hi > width - 1 or v_hi > height - 1 or u_lo > u_hi or v_lo > v_hi:
        raise ValueError(
            f"window of half-size {window_px} px around (u, v) = ({uc}, {vc}) falls outside the "
            f"{width}×{height} image"
        )
    values = img[v_lo : v_hi + 1, u_lo : u_hi + 1].astype(np.float64)
    v, u = np.mgrid[v_lo : v_hi + 1, u_lo : u_hi + 1].astype(np.float64)
    return values, u, v


def _border_median(values: np.ndarray) -> float:
    """Median of the outermost rows and columns of a window."""
    border = np.concatenate([values[0], values[-1], values[1:-1, 0], values[1:-1, -1]])
    return float(np.median(border))


def blob_centroids(
    img: np.ndarray,
    expected_uv: np.ndarray,
    window_px: float,
    background: float | None = None,
) -> np.ndarray:
    """Intensity-weighted centroids of blobs near expected positions.

    Parameters
    ----------
    img : ndarray, H×W or H×W×C
        Image (a colour image is reduced with :func:`luminance`).
    expected_uv : array_like, N×2 (or a single pair)
        Expected blob positions (u, v) in pixels.
    window_px : float
        Half-size of the square window, in pixels: the pixels whose centres lie within
        ``window_px`` of the expected point along both u and v are used.
    background : float or None
        Level subtracted before weighting; ``None`` takes the median of the window's border pixels.

    Returns
    -------
    ndarray, N×2
        Centroids (u, v) in pixels, u = column, v = row, (0, 0) the centre of the top-left pixel.

    Raises
    ------
    ValueError
        If a window reaches outside the image or holds no signal above the background.

    Notes
    -----
    The weights are ``max(img - background, 0)``; clipping keeps noise below the background from
    pulling the centroid. The window should hold the whole blob: a blob cut by the window
    biases the centroid toward the window centre.

    Examples
    --------
    >>> img = np.zeros((7, 9))
    >>> img[5, 3] = 1.0  # row 5, column 3
    >>> blob_centroids(img, [(3.4, 4.8)], window_px=1.5, background=0.0)
    array([[3., 5.]])
    """
    lum = luminance(img)
    points = np.atleast_2d(np.asarray(expected_uv, dtype=np.float64))
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"expected_uv must be N×2 (u, v) pairs, got shape {points.shape}")
    centroids = np.empty_like(points)
    for i, center in enumerate(points):
        values, u, v = _window(lum, center, window_px)
        level = _border_median(values) if background is None else float(background)
        weight = np.clip(values - level, 0.0, None)
        total = weight.sum()
        if not (np.isfinite(total) and total > 0):
            raise ValueError(f"no signal above the background in the window around {tuple(center)}")
        centroids[i] = (np.sum(weight * u) / total, np.sum(weight * v) / total)
    return centroids


def edge_profile(img: np.ndarray, axis: int, rows_or_cols: slice | None = None) -> np.ndarray:
    """Average an image of a straight edge into a 1-D profile across the edge.

    Parameters
    ----------
    img : ndarray, H×W or H×W×C
        Image of an edge perpendicular to ``axis`` (a colour image is reduced with
        :func:`luminance`).
    axis : {0, 1}
        Direction along which the profile runs. ``axis=1``: the edge is vertical, rows are
        averaged and the profile runs along the columns (index u). ``axis=0``: the edge is
        horizontal, columns are averaged and the profile runs along the rows (index v).
    rows_or_cols : slice or None
        Which rows (``axis=1``) or columns (``axis=0``) to average; ``None`` takes all.

    Returns
    -------
    ndarray
        Profile of length W (``axis=1``) or H (``axis=0``); element k belongs to pixel
        coordinate k.

    Examples
    --------
    >>> img = np.array([[0.0, 1.0, 1.0], [0.0, 3.0, 3.0]])
    >>> edge_profile(img, axis=1)
    array([0., 2., 2.])
    >>> edge_profile(img, axis=0, rows_or_cols=slice(1, None))
    array([1., 3.])
    """
    lum = luminance(img).astype(np.float64)
    sel = slice(None) if rows_or_cols is None else rows_or_cols
    if axis == 1:
        return lum[sel, :].mean(axis=0)
    if axis == 0:
        return lum[:, sel].mean(axis=1)
    raise ValueError(f"axis must be 0 or 1, got {axis}")


def edge_spread_disc(x_px: np.ndarray, c_px: float) -> np.ndarray:
    """Edge-spread function of a uniform disc blur of diameter c (pixels).

    The formula lives in :func:`lenssim.optics.analytic.disc_edge_spread`; this is its
    pixel-unit form used by the fits here.

    Examples
    --------
    >>> edge_spread_disc(np.array([-1.0, 0.0, 1.0]), 2.0)
    array([0. , 0.5, 1. ])
    """
    return np.asarray(analytic.disc_edge_spread(x_px, c_px), dtype=np.float64)


def _t(x: np.ndarray, c: float) -> np.ndarray:
    """t = clip(2x/c, −1, 1), taken as sign(x) for c = 0 (a step)."""
    if c > 0:
        with np.errstate(over="ignore"):
            return np.clip(2.0 * x / c, -1.0, 1.0)
    return np.sign(x)


def _esf_antiderivative_dc(x: np.ndarray, c: float) -> np.ndarray:
    """∂F/∂c = (1 − t²)^{3/2} / (3π), zero outside |x| < c/2 (F: the ESF's antiderivative).

    With G(t) the antiderivative of the ESF in t = 2x/c (see
    :func:`lenssim.optics.analytic.disc_edge_spread_box`), F(x) = (c/2)·G(t) + max(x − c/2, 0),
    so ∂F/∂c = [G(t) − t·ESF(t)]/2 = (1 − t²)^{3/2}/(3π): the analytic Jacobian of
    :func:`fit_edge_blur_px`.
    """
    t = _t(x, c)
    return (1.0 - t * t) ** 1.5 / (3.0 * np.pi)


def edge_spread_disc_box(x_px: np.ndarray, c_px: float) -> np.ndarray:
    """Uniform-disc edge-spread function integrated over a 1-px box (a pixel).

    ESFbox(x) = ∫_{x−½}^{x+½} ESF(s) ds, in closed form in
    :func:`lenssim.optics.analytic.disc_edge_spread_box`; it tends to the linear ramp
    clip(x + ½, 0, 1) of a sharp, pixel-integrated edge as c → 0.

    Examples
    --------
    >>> edge_spread_disc_box(np.array([-1.0, -0.25, 0.0, 0.25, 1.0]), 0.0)
    array([0.  , 0.25, 0.5 , 0.75, 1.  ])
    """
    if c_px < 0:
        raise ValueError(f"blur diameter must be non-negative, got {c_px}")
    return np.asarray(analytic.disc_edge_spread_box(x_px, c_px), dtype=np.float64)


def _crossing(x: np.ndarray, p: np.ndarray, level: float) -> float:
    """Median position where the normalised profile p crosses ``level`` (linear interpolation).

    The median over all crossings keeps one noisy wiggle from moving the estimate.
    """
    d = p - level
    idx = np.nonzero(np.signbit(d[:-1]) != np.signbit(d[1:]))[0]
    if idx.size == 0:
        return float(x[np.argmin(np.abs(d))])
    frac = d[idx] / (d[idx] - d[idx + 1])
    return float(np.median(x[idx] + frac * (x[idx + 1] - x[idx])))


def fit_edge_blur_px(profile: np.ndarray, x_px: np.ndarray | None = None) -> dict[str, float]:
    """Fit a pixel-integrated uniform-disc edge to a profile and return the blur diameter.

    Parameters
    ----------
    profile : array_like, 1-D
        Edge profile (e.g. from :func:`edge_profile`), one value per pixel.
    x_px : array_like or None
        Pixel coordinate of each sample; defaults to ``np.arange(len(profile))``.

    Returns
    -------
    dict
        ``blur_diameter_px`` (c, px), ``edge_px`` (x0, edge position in the coordinates of
        ``x_px``), ``lo`` (level far left of the edge, small x), ``hi`` (level far right; smaller
        than ``lo`` for a falling edge), ``rms_residual`` (profile units), and
        ``blur_diameter_stderr_px`` (1σ standard error of c from the fit's Jacobian and residual
        scatter; meaningful for noisy profiles, ≈ 0 for exact ones, ``inf`` when the profile does
        not depend on c, see Notes).

    Notes
    -----
    Model: ``lo + (hi − lo)·ESFbox(x − x0; c)`` (:func:`edge_spread_disc_box`), fitted with
    :func:`scipy.optimize.least_squares` over (x0, c, lo, hi) with c ≥ 0 and an analytic
    Jacobian. Initial guesses: lo and hi from the medians of the first and last tenth of the
    profile, x0 from the 50 % crossing, c from the 10–90 % width divided by 0.687049.

    The profile must reach both plateaus. A blur smaller than a pixel (c < 1) can only be
    measured when the blur straddles a pixel boundary: if the whole transition lies inside one
    pixel, that pixel holds the covered fraction whatever c is, and any c up to
    1 − 2·|x0 − round(x0)| fits equally well. Of equally good fits the smallest blur is
    reported, so a sharp edge gives 0 wherever it falls; when the fitted blur lies inside one
    pixel, ``blur_diameter_px`` is 0 and ``blur_diameter_stderr_px`` is ``inf``.

    Examples
    --------
    >>> x = np.arange(40.0)
    >>> y = 0.1 + 0.8 * edge_spread_disc_box(x - 19.3, 6.0)
    >>> fit = fit_edge_blur_px(y)
    >>> round(fit["blur_diameter_px"], 6), round(fit["edge_px"], 6)
    (6.0, 19.3)
    """
    y = np.asarray(profile, dtype=np.float64)
    if y.ndim != 1 or y.size < 5:
        raise ValueError(f"profile must be 1-D with at least 5 samples, got shape {y.shape}")
    x = np.arange(y.size, dtype=np.float64) if x_px is None else np.asarray(x_px, np.float64)
    if x.shape != y.shape:
        raise ValueError(f"x_px has shape {x.shape}, profile has {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("profile contains non-finite values")

    n_end = max(1, y.size // 10)
    lo0, hi0 = float(np.median(y[:n_end])), float(np.median(y[-n_end:]))
    if lo0 == hi0:
        raise ValueError("profile has no edge: both ends have the same level")
    p = (y - lo0) / (hi0 - lo0)
    x0_0 = _crossing(x, p, 0.5)
    width_10_90 = abs(_crossing(x, p, 0.9) - _crossing(x, p, 0.1))
    c0 = max(width_10_90 / ESF_10_90_WIDTH_PER_DIAMETER, 0.1)

    def residual(q: np.ndarray) -> np.ndarray:
        x0, c, lo, hi = q
        return lo + (hi - lo) * edge_spread_disc_box(x - x0, c) - y

    def jacobian(q: np.ndarray) -> np.ndarray:
        x0, c, lo, hi = q
        s = x - x0
        e = edge_spread_disc_box(s, c)
        jac = np.empty((y.size, 4))
        jac[:, 0] = -(hi - lo) * (edge_spread_disc(s + 0.5, c) - edge_spread_disc(s - 0.5, c))
        dc = _esf_antiderivative_dc(s + 0.5, c) - _esf_antiderivative_dc(s - 0.5, c)
        jac[:, 1] = (hi - lo) * dc
        jac[:, 2] = 1.0 - e
        jac[:, 3] = e
        return jac

    # Several starting diameters: the 10–90 % guess includes the pixel box, so it overestimates
    # small blurs, and a start at c = 0 finds the sharp solution when the blur hides in a pixel.
    fits = []
    for c_start in sorted({c0, max(c0 - 1.0, 0.1), 0.5 * c0, 2.0 * c0, 0.0}):
        fits.append(
            least_squares(
                residual,
                x0=[x0_0, c_start, lo0, hi0],
                jac=jacobian,
                bounds=([-np.inf, 0.0, -np.inf, -np.inf], np.inf),
                method="trf",
                x_scale="jac",
                ftol=1e-15,
                xtol=1e-15,
                gtol=1e-15,
                max_nfev=2000,
            )
        )
    # Fits that are equally good up to round-off differ only where the cost is flat in c; of
    # those, report the smallest blur.
    cost_tie = min(f.cost for f in fits) + 1e-13 * float(np.sum((y - y.mean()) ** 2))
    best = min((f for f in fits if f.cost <= cost_tie), key=lambda f: f.x[1])
    x0, c, lo, hi = best.x
    res = best.fun
    # The profile does not depend on c while the whole blur stays inside one pixel, i.e. for
    # c below twice the distance from x0 to the nearest pixel boundary.
    c_flat = 2.0 * float(np.min(np.abs(np.concatenate([x - 0.5, x + 0.5]) - x0)))
    if c < c_flat:
        c, c_stderr = 0.0, np.inf
    else:
        jac = jacobian(best.x)
        cov = np.linalg.pinv(jac.T @ jac) * (np.sum(res**2) / max(y.size - 4, 1))
        c_stderr = np.sqrt(max(cov[1, 1], 0.0))
    return {
        "blur_diameter_px": float(c),
        "edge_px": float(x0),
        "lo": float(lo),
        "hi": float(hi),
        "rms_residual": float(np.sqrt(np.mean(res**2))),
        "blur_diameter_stderr_px": float(c_stderr),
    }


def disc_second_moment_blur_px(
    img: np.ndarray,
    center_uv: tuple[float, float],
    window_px: float,
    source_diameter_px: float = 0.0,
) -> float:
    """Blur diameter from the second moment of the image of a small emissive disc.

    Parameters
    ----------
    img : ndarray, H×W or H×W×C
        Image (a colour image is reduced with :func:`luminance`).
    center_uv : (float, float)
        Approximate centre (u, v) of the blurred disc, in pixels.
    window_px : float
        Half-size of the square window (as in :func:`blob_centroids`); it must hold the whole
        blurred disc and leave a border of background pixels.
    source_diameter_px : float
        Diameter s of the source's own (sharp) image, in pixels.

    Returns
    -------
    float
        c = √(16·(σ² − 1/12) − s²), with σ² the mean of the two per-axis variances; 0 when the
        measured variance is below that of the pixel box and the source.

    Notes
    -----
    A uniform disc of diameter c has per-axis variance c²/16; variances add under convolution,
    so the blurred source disc integrated over a pixel gives σ² = c²/16 + s²/16 + 1/12 px²
    (docs/physics.md, "Measuring renders"). The background (median of the window border) is subtracted
    but negative values are kept: the variance is linear in the weights, so zero-mean noise
    averages out, whereas clipping it would add positive weight at the largest radii.
    The moments are taken about the window's own centroid.

    Sampling the pixel-integrated disc at pixel centres is not exact for small discs: the
    estimate of a disc centred on a pixel is off by 1.4 % at c = 5 px, 6 % at 3 px and 11 % at
    2 px (less for off-centre discs); above 8 px it is within 0.3 %. Prefer
    :func:`fit_edge_blur_px` for small blurs.

    Examples
    --------
    A disc of diameter 10 px centred on (11.5, 11.5), integrated over each pixel by 8×8
    supersampling:

    >>> v, u = (np.mgrid[0:192, 0:192] + 0.5) / 8 - 0.5  # sub-sample centres in pixel units
    >>> sub = (np.hypot(u - 11.5, v - 11.5) < 5.0).astype(float)
    >>> img = sub.reshape(24, 8, 24, 8).mean(axis=(1, 3))
    >>> round(disc_second_moment_blur_px(img, (11.5, 11.5), 11.5), 1)
    10.0
    """
    values, u, v = _window(luminance(img), center_uv, window_px)
    weight = values - _border_median(values)
    total = weight.sum()
    if not (np.isfinite(total) and total > 0):
        raise ValueError(f"no signal above the background in the window around {tuple(center_uv)}")
    mu_u, mu_v = np.sum(weight * u) / total, np.sum(weight * v) / total
    var_u = np.sum(weight * (u - mu_u) ** 2) / total
    var_v = np.sum(weight * (v - mu_v) ** 2) / total
    variance = 0.5 * (var_u + var_v)
    c_squared = 16.0 * (variance - 1.0 / 12.0) - float(source_diameter_px) ** 2
    return float(np.sqrt(max(c_squared, 0.0)))


def _tiles(img2d: np.ndarray, block: int) -> np.ndarray:
    """View of the image as (rows, cols, block·block) tiles, dropping a ragged border."""
    img = np.asarray(img2d, dtype=np.float64)
    if img.ndim != 2:
        raise ValueError(f"expected a 2-D image, got shape {img.shape}")
    if block < 1:
        raise ValueError(f"block must be a positive integer, got {block}")
    n_rows, n_cols = img.shape[0] // block, img.shape[1] // block
    if n_rows == 0 or n_cols == 0:
        raise ValueError(f"image of shape {img.shape} holds no full {block}×{block} block")
    tiles = img[: n_rows * block, : n_cols * block].reshape(n_rows, block, n_cols, block)
    return tiles.transpose(0, 2, 1, 3).reshape(n_rows, n_cols, block * block)


def block_means(img2d: np.ndarray, block: int) -> np.ndarray:
    """Mean of each non-overlapping block×block tile.

    Parameters
    ----------
    img2d : ndarray, H×W
        Image.
    block : int
        Tile size in pixels. Rows and columns beyond the last full tile are dropped.

    Returns
    -------
    ndarray, (H // block)×(W // block)
        Tile means; element [i, j] covers rows i·block … (i + 1)·block − 1 and the same columns.

    Examples
    --------
    >>> block_means(np.arange(20.0).reshape(4, 5), 2)
    array([[ 3.,  5.],
           [13., 15.]])
    """
    return _tiles(img2d, block).mean(axis=-1)


def block_stderr(img2d: np.ndarray, block: int) -> np.ndarray:
    """Standard error of each block's mean, estimated from the scatter of the pixels in it.

    Parameters
    ----------
    img2d : ndarray, H×W
        Image.
    block : int
        Tile size in pixels, ≥ 2 (one pixel has no scatter).

    Returns
    -------
    ndarray, (H // block)×(W // block)
        s/√(block²), s the sample standard deviation (ddof = 1) of the tile's pixels.

    Notes
    -----
    This treats the pixels of a tile as independent draws around one mean. Where the signal
    itself varies within a tile (an edge, a falloff gradient) that variation counts as noise, so
    the standard error is overestimated there; it is exact only for a locally flat signal with
    independent pixel noise.

    Examples
    --------
    >>> block_stderr(np.array([[0.0, 2.0], [0.0, 2.0]]), 2)
    array([[0.57735027]])
    """
    if block < 2:
        raise ValueError(f"block must be at least 2 to estimate a scatter, got {block}")
    tiles = _tiles(img2d, block)
    return tiles.std(axis=-1, ddof=1) / block


def radial_coordinate_px(shape: tuple[int, ...], cx: float, cy: float) -> np.ndarray:
    """Distance of every pixel centre from the point (cx, cy), in pixels.

    Parameters
    ----------
    shape : tuple of int
        Image shape (H, W) or (H, W, C); only H and W are used.
    cx, cy : float
        Centre (u, v) in pixels: cx along columns, cy along rows.

    Returns
    -------
    ndarray, H×W
        ``r[v, u] = hypot(u − cx, v − cy)``.

    Examples
    --------
    >>> radial_coordinate_px((2, 3), 0.0, 1.0)
    array([[1.        , 1.41421356, 2.23606798],
           [0.        , 1.        , 2.        ]])
    """
    height, width = int(shape[0]), int(shape[1])
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    return np.hypot(u - cx, v - cy)
