"""Projective measurements on renders: lines fitted to bright strips, their vanishing point,
the corners of a bright quadrilateral, and PSNR.

Each function is numpy (scipy.ndimage for labelling); the geometry is that of
:mod:`lenssim.geometry` (homogeneous 3-vectors for points and lines). ``docs/calibration.md``
says how each measurement is made and why it is unbiased.
"""

from __future__ import annotations

import numpy as np

from lenssim import geometry
from lenssim.validation.measure import luminance

__all__ = [
    "fit_line_tls",
    "psnr_db",
    "quad_corners",
    "quad_mask",
    "smooth_target_texture",
    "strip_lines",
    "warp_homography",
]

#: Fraction of the image's maximum above which a pixel belongs to a strip (antialiased edge
#: pixels included: a strip's profile is read with its faint edges, not cut at half height).
STRIP_THRESHOLD = 0.02
#: Fraction of a strip's length left out at each end, where the strip's short end edge cuts
#: the cross-sections and pulls their centroids.
END_TRIM = 0.08


def fit_line_tls(points: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The total-least-squares line through N×2 points, as a homogeneous 3-vector with unit normal.

    The line passes through the (weighted) centroid along the principal axis of the scatter.

    >>> l = fit_line_tls(np.array([[0.0, 1.0], [1.0, 2.0], [2.0, 3.0]]))
    >>> np.round(l / l[2], 9).tolist()  # x − y + 1 = 0
    [1.0, -1.0, 1.0]
    """
    p = np.asarray(points, dtype=float)
    w = np.ones(len(p)) if weights is None else np.asarray(weights, dtype=float)
    c = (w[:, None] * p).sum(axis=0) / w.sum()
    d = p - c
    cov = (w[:, None] * d).T @ d
    _, vecs = np.linalg.eigh(cov)
    normal = vecs[:, 0]  # smallest eigenvalue: across the line
    return np.array([normal[0], normal[1], -normal @ c])


def _cross_section_centroids(values: np.ndarray, mask: np.ndarray, along_u: bool) -> np.ndarray:
    """(u, v) of the intensity centroid of each column (along_u) or row of a strip's pixels."""
    v_idx, u_idx = np.nonzero(mask)
    w = values[v_idx, u_idx]
    key, other = (u_idx, v_idx) if along_u else (v_idx, u_idx)
    lo, hi = key.min(), key.max()
    trim = int(np.ceil(END_TRIM * (hi - lo))) + 1
    out = []
    for k in range(lo + trim, hi - trim + 1):
        sel = key == k
        total = w[sel].sum()
        if total <= 0:
            continue
        c = float((w[sel] * other[sel]).sum() / total)
        out.append((k, c) if along_u else (c, k))
    return np.asarray(out, dtype=float)


def strip_lines(image: np.ndarray, min_pixels: int = 50) -> list[np.ndarray]:
    """Fit a line to the centre of each bright strip (a thin emissive rectangle) in an image.

    Parameters
    ----------
    image : H×W or H×W×C
        A render of thin bright strips on a dark background, no two touching.
    min_pixels
        Connected regions smaller than this are ignored.

    Returns
    -------
    list of ndarray (3,)
        One homogeneous line per strip, unit normal, ordered as scipy labels them.

    Notes
    -----
    A strip's two long edges are images of parallel 3D lines, so both pass through their
    vanishing point, and so does the line of their midpoints (between ``v = a₁u + b₁`` and
    ``v = a₂u + b₂`` the midpoint is linear in u and meets both where they meet). A box-filtered
    pixel holds the strip's covered area, and the area-weighted centroid of a one-pixel-wide
    cross-section of a region between two straight edges lies exactly on their midpoint line:
    ``∫(l₂² − l₁²)/2 du / ∫(l₂ − l₁) du = m(ū)`` for the midpoint ``m = (l₁ + l₂)/2``. The
    cross-sections run across the strip's long axis (columns for a strip nearer horizontal, rows
    otherwise); the fit is total least squares through their centroids.
    """
    from scipy import ndimage

    lum = luminance(np.asarray(image, dtype=np.float64))
    mask = lum > STRIP_THRESHOLD * lum.max()
    labels, n = ndimage.label(mask, structure=np.ones((3, 3)))
    lines = []
    for k in range(1, n + 1):
        region = labels == k
        if region.sum() < min_pixels:
            continue
        v_idx, u_idx = np.nonzero(region)
        axis = fit_line_tls(np.column_stack([u_idx, v_idx]), lum[v_idx, u_idx])
        along_u = abs(axis[1]) > abs(axis[0])  # normal mostly along v: the strip runs along u
        pts = _cross_section_centroids(lum, region, along_u)
        lines.append(fit_line_tls(pts))
    return lines


def quad_corners(image: np.ndarray, threshold: float = 0.5) -> np.ndarray:
    """The four corners (4×2, pixels) of the one bright convex quadrilateral in an image.

    Its boundary is found at ``threshold`` of the region's 99th-percentile brightness (a target
    with a uniform bright frame on a black background has its edge exactly there); each side is
    fitted with a line through the sub-pixel edge points (crossings of the threshold along rows
    or columns, whichever crosses the side more steeply) between the corners of the region's
    convex hull, and neighbouring sides are intersected (:func:`lenssim.geometry.intersect`).
    The corners are ordered as the hull's polygon, starting from the one nearest the image origin.
    """
    from scipy import ndimage, spatial

    lum = luminance(np.asarray(image, dtype=np.float64))
    region = lum > 0.05 * lum.max()
    labels, n = ndimage.label(region)
    if n == 0:
        raise ValueError("no bright region in the image")
    sizes = ndimage.sum(region, labels, range(1, n + 1))
    region = labels == 1 + int(np.argmax(sizes))
    level = threshold * float(np.percentile(lum[region], 99))
    v_idx, u_idx = np.nonzero(region)
    hull = spatial.ConvexHull(np.column_stack([u_idx, v_idx]).astype(float))
    poly = hull.points[hull.vertices]
    corners = _four_corners(poly)
    edge_pts = _edge_points(lum, level)
    lines = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        d = b - a
        length = np.linalg.norm(d)
        nrm = np.array([-d[1], d[0]]) / length
        rel = edge_pts - a
        s = rel @ d / length**2
        dist = np.abs(rel @ nrm)
        sel = (s > 0.1) & (s < 0.9) & (dist < 3.0)
        lines.append(fit_line_tls(edge_pts[sel]))
    out = np.array([geometry.from_homogeneous(geometry.intersect(lines[i - 1], lines[i])) for i in range(4)])
    start = int(np.argmin(np.linalg.norm(out, axis=1)))
    return np.roll(out, -start, axis=0)


def _four_corners(poly: np.ndarray) -> np.ndarray:
    """The four vertices of a convex polygon that span the largest quadrilateral (greedy)."""
    # Start from the two farthest-apart vertices, then add the farthest from their diagonal on
    # each side: the corners of a quadrilateral whose hull has extra vertices on its sides.
    d = np.linalg.norm(poly[:, None] - poly[None], axis=-1)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    a, b = poly[i], poly[j]
    n = np.array([-(b - a)[1], (b - a)[0]])
    side = (poly - a) @ n
    k, m = int(np.argmax(side)), int(np.argmin(side))
    idx = sorted({int(i), int(j), k, m})
    return poly[idx]


def _edge_points(lum: np.ndarray, level: float) -> np.ndarray:
    """Sub-pixel points where ``lum`` crosses ``level`` between horizontal or vertical neighbours."""
    pts = []
    for axis in (0, 1):
        a = lum if axis == 1 else lum.T
        left, right = a[:, :-1], a[:, 1:]
        r, c = np.nonzero((left - level) * (right - level) < 0)
        frac = (level - left[r, c]) / (right[r, c] - left[r, c])
        x = c + frac
        pts.append(np.column_stack([x, r]) if axis == 1 else np.column_stack([r, x]))
    return np.concatenate(pts).astype(float)


def psnr_db(test: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio ``10·log10(peak² / MSE)`` in dB, peak = the reference's maximum
    over the mask.

    >>> round(psnr_db(np.full((4, 4), 0.9), np.ones((4, 4))), 6)
    20.0
    """
    t = np.asarray(test, dtype=float)
    r = np.asarray(reference, dtype=float)
    m = np.ones(r.shape[:2], bool) if mask is None else np.asarray(mask, bool)
    err = (t - r)[m]
    peak = float(r[m].max())
    return float(10 * np.log10(peak**2 / np.mean(err**2)))


def quad_mask(shape: tuple[int, int], corners: np.ndarray, inset_px: float = 0.0) -> np.ndarray:
    """Pixels (H×W bool) whose centres lie inside a convex quadrilateral, ``inset_px`` from its sides."""
    H, W = shape
    v, u = np.mgrid[0:H, 0:W]
    pts = np.column_stack([u.ravel(), v.ravel()]).astype(float)
    centre = corners.mean(axis=0)
    inside = np.ones(len(pts), bool)
    for i in range(4):
        line = geometry.line_through(corners[i], corners[(i + 1) % 4])
        sign = np.sign(geometry.line_distance_px(line, centre[None])[0])
        inside &= sign * geometry.line_distance_px(line, pts) >= inset_px
    return inside.reshape(H, W)


def warp_homography(image: np.ndarray, H: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Resample ``image`` so that output pixel p shows input pixel ``H⁻¹ p`` (bilinear; 0 outside).

    ``H`` maps input pixels to output pixels (u, v, 1), pixel centres at integers as everywhere
    in lenssim; ``shape`` is the output's (H, W).
    """
    from scipy import ndimage

    h, w = shape
    v, u = np.mgrid[0:h, 0:w].astype(float)
    src = np.linalg.inv(H) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
    su, sv = src[0] / src[2], src[1] / src[2]
    img = np.asarray(image, dtype=np.float64)
    channels = img[..., None] if img.ndim == 2 else img
    out = np.stack(
        [
            ndimage.map_coordinates(channels[..., c], [sv, su], order=1, cval=0.0)
            for c in range(channels.shape[-1])
        ],
        axis=-1,
    ).reshape(h, w, -1)
    return out[..., 0] if img.ndim == 2 else out


def smooth_target_texture(
    width: int = 320, height: int = 240, seed: int = 8, frame_px: int = 12
) -> np.ndarray:
    """The homography target's texture (H×W×3 uint8): smooth colour blobs inside a white frame.

    Gaussian blobs of 25–60 texel standard deviation (so that foreshortening by 2× keeps them
    resolved) on a grey ground, values 0.1–0.75, inside a frame of reflectance 0.95 whose outer
    edge is the target's sharp, uniformly bright outline. ``scenes/textures/homography_target.png``
    is this function's output (``tests/physics/test_homography.py`` regenerates and compares it).
    """
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:height, 0:width].astype(float)
    img = np.full((height, width, 3), 0.3)
    for _ in range(14):
        cu, cv = rng.uniform(0, width), rng.uniform(0, height)
        sigma = rng.uniform(25, 60)
        amp = rng.uniform(-0.25, 0.35, size=3)
        img += amp * np.exp(-((u - cu) ** 2 + (v - cv) ** 2) / (2 * sigma**2))[..., None]
    img = np.clip(img, 0.1, 0.75)
    frame = (u < frame_px) | (u >= width - frame_px) | (v < frame_px) | (v >= height - frame_px)
    img[frame] = 0.95
    return np.rint(img * 255).astype(np.uint8)
