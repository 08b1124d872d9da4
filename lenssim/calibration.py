"""Camera calibration on rendered checkerboards, and the DLT with its RQ decomposition.

``lenssim calibrate scene.yaml`` renders a planar checkerboard (the scene's first rectangle with a
``checkerboard`` reflectance) from seeded camera poses, detects its inner corners with OpenCV,
runs ``cv2.calibrateCamera`` and compares the estimate with the camera that rendered the views.
The DLT (:func:`projection_matrix_dlt`, :func:`decompose_projection_matrix`) estimates
M = K[R|t] from known 3D points and their measured pixels, as the lectures derive it.
The method, the board's geometry and the tolerances are in ``docs/calibration.md``.

OpenCV is imported inside the functions that use it: the DLT and the pose generation are numpy.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lenssim.camera.geometry import look_at_rotation

__all__ = [
    "Board",
    "CalibrationResult",
    "DEFAULT_TILT_DEG",
    "DEFAULT_VIEWS",
    "MAX_VIEWS",
    "board_from_scene",
    "calibrate_scene",
    "decompose_projection_matrix",
    "detect_corners",
    "generate_poses",
    "hartley_normalisation",
    "homography_dlt",
    "projection_matrix_dlt",
    "render_view",
    "rq_decomposition",
    "write_calibration",
]

#: Views rendered by ``lenssim calibrate`` (the issue asks for at least 15).
DEFAULT_VIEWS = 16
#: Most views ``lenssim calibrate`` renders (each is a full-size render; 10 000 would run for hours).
MAX_VIEWS = 200
#: Range of the angle between the board's normal and the direction to the camera, degrees. Zhang's
#: method needs views that are not parallel to each other; near 0° the focal length is poorly
#: constrained, beyond ~50° the far squares shrink and the corner detector loses accuracy.
DEFAULT_TILT_DEG = (15.0, 45.0)
#: Fraction of the image width the board spans (at zero tilt) at the far and near distances;
#: the default distance range follows from it, the board's width and fx.
DEFAULT_FILL = (0.45, 0.8)
#: The camera aims at a point up to this fraction of the board's size from its centre, so that
#: the board also reaches the image's corners, where the distortion is largest.
AIM_OFFSET = 0.1
#: Margin kept between the board's outline and the image border, pixels.
MARGIN_PX = 8.0
#: The distortion terms calibrateCamera estimates: k1, k2, p1, p2 (k3 fixed at 0 unless the
#: camera has one; more terms than the data constrain trade off against each other).
DIST_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


def _cv2():
    try:
        import cv2
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(
            "lenssim calibrate needs OpenCV: pip install 'lenssim[calibrate]' (opencv-python-headless)"
        ) from exc
    return cv2


# ---------------------------------------------------------------------------------------------
# The board


@dataclass(frozen=True)
class Board:
    """A checkerboard rectangle of the scene, in world coordinates.

    Attributes
    ----------
    index : int
        Its position in the scene's ``objects``.
    squares : (nu, nv)
        Squares along the rectangle's width and height.
    size_m : (w, h)
        The rectangle's width and height, metres.
    center_m : ndarray (3,)
        Its centre.
    frame : ndarray (3, 3)
        Columns: the width axis, the height axis and the normal (``lenssim.scene.to_mitsuba._frame``,
        pinned by ``tests/test_conventions.py``).

    Notes
    -----
    Mitsuba's checkerboard texture changes colour at every ``1/nu`` of the rectangle's u (which
    runs along the width, from −w/2 to +w/2) and every ``1/nv`` of v (along the height), so the
    inner corner (i, j), i = 1…nu−1, j = 1…nv−1, lies at board coordinates
    ``(−w/2 + i·w/nu, −h/2 + j·h/nv, 0)``. They are listed row by row (j outer), as OpenCV
    lists the corners of a ``(nu − 1, nv − 1)`` pattern.
    """

    index: int
    squares: tuple[int, int]
    size_m: tuple[float, float]
    center_m: np.ndarray
    frame: np.ndarray

    @property
    def pattern_size(self) -> tuple[int, int]:
        """Inner corners per row and per column, OpenCV's ``patternSize``."""
        return self.squares[0] - 1, self.squares[1] - 1

    @property
    def square_m(self) -> tuple[float, float]:
        return self.size_m[0] / self.squares[0], self.size_m[1] / self.squares[1]

    def object_points(self) -> np.ndarray:
        """Inner corners in board coordinates (N×3, z = 0, metres), row by row."""
        (nu, nv), (w, h) = self.squares, self.size_m
        j, i = np.mgrid[1:nv, 1:nu]
        return np.column_stack([-w / 2 + i.ravel() * w / nu, -h / 2 + j.ravel() * h / nv, np.zeros(i.size)])

    def to_world(self, points_board: np.ndarray) -> np.ndarray:
        """Board coordinates (N×3) to world coordinates."""
        return self.center_m + np.asarray(points_board, dtype=float) @ self.frame.T

    def outline_world(self) -> np.ndarray:
        w, h = self.size_m
        return self.to_world(np.array([[-w, -h, 0], [w, -h, 0], [w, h, 0], [-w, h, 0]]) / 2)

    def camera_from_board(self, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The board's pose in a camera with world-to-camera pose (R, t)."""
        return R @ self.frame, R @ self.center_m + t


def board_from_scene(loaded) -> Board:
    """The first rectangle with a checkerboard reflectance in a loaded scene.

    Raises
    ------
    SceneError
        If the scene has none, or its squares give no inner corner grid OpenCV can find.
    """
    from lenssim.scene.to_mitsuba import _frame

    for i, obj in enumerate(loaded.scene.objects):
        refl = getattr(obj, "reflectance", None)
        if obj.type == "rectangle" and hasattr(refl, "checkerboard"):
            nu, nv = (int(n) for n in refl.checkerboard.squares)
            if min(nu, nv) < 3:
                raise loaded.error(
                    ("objects", i, "reflectance", "checkerboard", "squares"),
                    f"got {nu} × {nv}; calibration needs at least 3 × 3 squares (2 × 2 inner corners)",
                )
            return Board(
                index=i,
                squares=(nu, nv),
                size_m=(float(obj.size[0]), float(obj.size[1])),
                center_m=np.asarray(obj.center, dtype=float),
                frame=_frame(obj.normal),
            )
    raise loaded.error(
        ("objects",),
        "no rectangle with a checkerboard reflectance; expected the calibration target, e.g. "
        "{type: rectangle, size: [0.36, 0.27], reflectance: {checkerboard: {squares: [9, 7]}}}",
    )


# ---------------------------------------------------------------------------------------------
# Poses


def default_distance_range_m(board: Board, K: np.ndarray, width_px: int) -> tuple[float, float]:
    """Distances at which the board spans :data:`DEFAULT_FILL` of the image width (fronto-parallel)."""
    w = board.size_m[0]
    return float(K[0, 0] * w / (DEFAULT_FILL[1] * width_px)), float(
        K[0, 0] * w / (DEFAULT_FILL[0] * width_px)
    )


def _moved(geom, R, t):
    """The camera geometry with its pose replaced (world-to-camera R, t)."""
    return dataclasses.replace(geom, R=np.asarray(R, dtype=float), t=np.asarray(t, dtype=float))


def generate_poses(
    board: Board,
    geom,
    n_views: int = DEFAULT_VIEWS,
    tilt_deg: tuple[float, float] = DEFAULT_TILT_DEG,
    distance_m: tuple[float, float] | None = None,
    seed: int = 0,
    max_tries: int = 200,
) -> list[dict]:
    """Seeded camera poses that see the whole board, within the stated tilt and distance ranges.

    Parameters
    ----------
    board, geom
        The target and the camera (a :class:`lenssim.camera.geometry.CameraGeometry`, whose
        ``project`` includes its distortion); its pose is ignored.
    n_views
        Number of poses.
    tilt_deg
        Range of the angle between the board's normal and the direction from the board to the
        camera, degrees; the azimuth of that direction about the normal is uniform in [0°, 360°).
    distance_m
        Range of the camera's distance from the board's aim point, metres (default:
        :func:`default_distance_range_m`). Drawn uniformly.
    seed
        Seed of the ``np.random.Generator`` that draws everything.

    Returns
    -------
    list of dict
        ``{"R", "t", "tilt_deg", "azimuth_deg", "distance_m", "roll_deg"}``; R, t world-to-camera.

    Notes
    -----
    The camera looks at a point within ±:data:`AIM_OFFSET` of the board's size from its centre, with an image
    "up" turned by a roll uniform in ±20° from the board's height axis. A draw whose board outline
    falls within :data:`MARGIN_PX` of the image border is drawn again.
    """
    W, H = geom.resolution
    if distance_m is None:
        distance_m = default_distance_range_m(board, geom.K, W)
    rng = np.random.default_rng(seed)
    wax, hax, n = board.frame.T
    poses = []
    for _ in range(n_views):
        for _ in range(max_tries):
            tilt = np.radians(rng.uniform(*tilt_deg))
            az = rng.uniform(0, 2 * np.pi)
            d = rng.uniform(*distance_m)
            roll = np.radians(rng.uniform(-20, 20))
            aim = board.center_m + rng.uniform(-AIM_OFFSET, AIM_OFFSET) * board.size_m[0] * wax
            aim = aim + rng.uniform(-AIM_OFFSET, AIM_OFFSET) * board.size_m[1] * hax
            direction = np.cos(tilt) * n + np.sin(tilt) * (np.cos(az) * wax + np.sin(az) * hax)
            position = aim + d * direction
            up = np.cos(roll) * hax + np.sin(roll) * wax
            R = look_at_rotation(position, aim, up)
            t = -R @ position
            uv = _moved(geom, R, t).project(board.outline_world())
            inside = (uv[:, 0] >= MARGIN_PX) & (uv[:, 0] <= W - 1 - MARGIN_PX)
            inside &= (uv[:, 1] >= MARGIN_PX) & (uv[:, 1] <= H - 1 - MARGIN_PX)
            if inside.all():
                poses.append(
                    {
                        "R": R,
                        "t": t,
                        "tilt_deg": float(np.degrees(tilt)),
                        "azimuth_deg": float(np.degrees(az)),
                        "distance_m": float(d),
                        "roll_deg": float(np.degrees(roll)),
                    }
                )
                break
        else:
            raise ValueError(
                f"no pose within tilt {tilt_deg} deg and distance {distance_m} m keeps the whole "
                f"board in the {W}×{H} image after {max_tries} draws; move the range farther"
            )
    return poses


# ---------------------------------------------------------------------------------------------
# Rendering and detection


def _scene_with_pose(loaded, R, t):
    from lenssim.scene.loader import scene_from_data

    data = loaded.scene.model_dump(mode="python", exclude_unset=True)
    data["camera"]["pose"] = {"R": np.asarray(R).tolist(), "t": np.asarray(t).tolist()}
    return scene_from_data(data, source=loaded.source, base_dir=loaded.base_dir, name=loaded.name)


def render_view(loaded, R, t, variant: str | None = None) -> np.ndarray:
    """Render the scene with the camera moved to the world-to-camera pose (R, t); H×W×3 image."""
    from lenssim.api import render

    return render(_scene_with_pose(loaded, R, t), variant=variant).image


def to_gray8(image: np.ndarray) -> np.ndarray:
    """The mean of the channels, scaled so its 99.5th percentile is 255, as 8-bit."""
    from lenssim.validation.measure import luminance

    lum = luminance(np.asarray(image, dtype=np.float64))
    top = float(np.percentile(lum, 99.5)) or 1.0
    return np.clip(np.rint(lum * (255.0 / top)), 0, 255).astype(np.uint8)


def detect_corners(image: np.ndarray, pattern_size: tuple[int, int]) -> np.ndarray | None:
    """Inner checkerboard corners (N×2 pixels, OpenCV's order) of a rendered view, or None.

    ``cv2.findChessboardCorners`` finds the grid on the 8-bit image; ``cv2.cornerSubPix`` refines
    each corner on the float image (no 8-bit rounding) in a window of a quarter of the smallest
    corner spacing (at most 11 × 11 px), so that the window never reaches the next corner.
    """
    cv2 = _cv2()
    from lenssim.validation.measure import luminance

    gray8 = to_gray8(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray8, pattern_size, flags=flags)
    if not found:
        return None
    grid = corners.reshape(pattern_size[1], pattern_size[0], 2)
    spacing = min(
        np.linalg.norm(np.diff(grid, axis=0), axis=-1).min(),
        np.linalg.norm(np.diff(grid, axis=1), axis=-1).min(),
    )
    half = int(np.clip(spacing / 4, 2, 5))
    lum = luminance(np.asarray(image, dtype=np.float64))
    lum = (lum / (float(np.percentile(lum, 99.5)) or 1.0)).astype(np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    refined = cv2.cornerSubPix(lum, corners.astype(np.float32), (half, half), (-1, -1), criteria)
    return refined.reshape(-1, 2).astype(np.float64)


def order_like(detected: np.ndarray, predicted: np.ndarray, pattern_size: tuple[int, int]) -> np.ndarray:
    """Reorder detected corners to the board's own order, choosing among the grid's symmetries.

    OpenCV's order is the board's up to the symmetries of the corner grid (a half turn; also
    quarter turns and transposes for a square grid). The candidate closest to the corners
    predicted from the true camera is kept: the renderer knows the board's pose; a real rig
    tells the half turn apart by the colour of a corner square or by markers.
    """
    cols, rows = pattern_size
    grid = detected.reshape(rows, cols, 2)
    candidates = [grid, grid[::-1, ::-1], grid[::-1, :], grid[:, ::-1]]
    if rows == cols:
        candidates += [c.transpose(1, 0, 2) for c in candidates]
    errors = [np.abs(c.reshape(-1, 2) - predicted).max() for c in candidates]
    return candidates[int(np.argmin(errors))].reshape(-1, 2)


# ---------------------------------------------------------------------------------------------
# Calibration


def true_distortion(geom) -> np.ndarray:
    """The camera's OpenCV distortion vector (k1, k2, p1, p2, k3, k4, k5, k6); zeros without one."""
    return np.array(geom.distortion, dtype=float) if geom.distortion else np.zeros(8)


@dataclass
class CalibrationResult:
    """What :func:`calibrate_scene` measured; :meth:`record` is the ``calibration.json`` content."""

    K_true: np.ndarray
    dist_true: np.ndarray
    K: np.ndarray
    dist: np.ndarray
    rms_px: float
    views: list[dict]
    settings: dict
    images: list[np.ndarray] = field(default_factory=list, repr=False)
    corners: list[np.ndarray | None] = field(default_factory=list, repr=False)

    @property
    def errors(self) -> dict:
        """Estimated minus true: fx, fy relative; cx, cy in px; each distortion term."""
        e = {
            "fx_rel": float(self.K[0, 0] / self.K_true[0, 0] - 1),
            "fy_rel": float(self.K[1, 1] / self.K_true[1, 1] - 1),
            "cx_px": float(self.K[0, 2] - self.K_true[0, 2]),
            "cy_px": float(self.K[1, 2] - self.K_true[1, 2]),
        }
        for name, est, true in zip(DIST_NAMES, self.dist, self.dist_true, strict=False):
            e[f"{name}_abs"] = float(est - true)
            if true != 0:
                e[f"{name}_rel"] = float(est / true - 1)
        return e

    def record(self) -> dict:
        used = [v for v in self.views if v["used"]]
        return {
            "settings": self.settings,
            "true": {
                "K": self.K_true.tolist(),
                "distortion": dict(zip(DIST_NAMES, self.dist_true.tolist(), strict=True)),
            },
            "estimated": {
                "K": self.K.tolist(),
                "distortion": dict(zip(DIST_NAMES, self.dist.tolist(), strict=True)),
            },
            "errors": self.errors,
            "rms_reprojection_px": self.rms_px,
            "views_used": len(used),
            "views": self.views,
        }


def calibrate_scene(
    loaded,
    n_views: int = DEFAULT_VIEWS,
    tilt_deg: tuple[float, float] = DEFAULT_TILT_DEG,
    distance_m: tuple[float, float] | None = None,
    seed: int = 0,
    variant: str | None = None,
    progress=None,
) -> CalibrationResult:
    """Render ``n_views`` seeded views of the scene's checkerboard and calibrate on them.

    Parameters
    ----------
    loaded
        A :class:`lenssim.scene.loader.LoadedScene` holding a checkerboard rectangle
        (:func:`board_from_scene`); its camera is the truth the estimate is compared with, and its
        pose is replaced per view.
    n_views, tilt_deg, distance_m, seed
        As in :func:`generate_poses`.
    variant
        Mitsuba variant (default: the scene's ``render.variant``).
    progress
        Called as ``progress(i, n, view_record)`` after each view, or None.

    Returns
    -------
    CalibrationResult

    Notes
    -----
    ``cv2.calibrateCamera`` (Zhang's method followed by Levenberg–Marquardt on the reprojection
    error) estimates fx, fy, cx, cy (no skew: OpenCV's model has none) and the distortion terms
    that the true camera has, at least k1, k2, p1, p2 (``docs/calibration.md``). A view whose
    corners are not all found is reported and left out.
    """
    cv2 = _cv2()
    board = board_from_scene(loaded)
    geom = loaded.geometry()
    K_true = np.asarray(geom.K, dtype=float)
    dist_true = true_distortion(geom)
    W, H = geom.resolution
    if distance_m is None:
        distance_m = default_distance_range_m(board, K_true, W)
    if geom.model not in ("pinhole", "thin_lens"):  # OpenCV's calibrateCamera model is perspective
        raise loaded.error(
            ("camera", "model"),
            f"got {geom.model}; lenssim calibrate takes a pinhole or thin_lens camera (OpenCV's "
            "perspective model)",
        )
    poses = generate_poses(board, geom, n_views, tilt_deg, distance_m, seed)
    obj = board.object_points()
    object_points, image_points, views, images, corners_all = [], [], [], [], []
    for i, pose in enumerate(poses):
        image = render_view(loaded, pose["R"], pose["t"], variant)
        images.append(image)
        predicted = _moved(geom, pose["R"], pose["t"]).project(board.to_world(obj))
        corners = detect_corners(image, board.pattern_size)
        view = {k: pose[k] for k in ("tilt_deg", "azimuth_deg", "distance_m", "roll_deg")}
        view.update(R=pose["R"].tolist(), t=pose["t"].tolist(), used=corners is not None)
        if corners is not None:
            corners = order_like(corners, predicted, board.pattern_size)
            view["detected_vs_true_max_px"] = float(np.linalg.norm(corners - predicted, axis=1).max())
            view["detected_vs_true_rms_px"] = float(np.sqrt(np.mean(np.sum((corners - predicted) ** 2, 1))))
            object_points.append(obj.astype(np.float32))
            image_points.append(corners.astype(np.float32).reshape(-1, 1, 2))
        corners_all.append(corners)
        views.append(view)
        if progress is not None:
            progress(i, len(poses), view)
    if len(object_points) < 3:
        raise ValueError(
            f"the corners were found in {len(object_points)} of {len(poses)} views; calibration "
            "needs at least 3 (check the board's contrast and the lighting)"
        )
    flags = 0 if dist_true[4] else cv2.CALIB_FIX_K3
    if np.any(dist_true[5:]):
        flags = cv2.CALIB_RATIONAL_MODEL
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        object_points, image_points, (W, H), None, None, flags=flags
    )
    dist = np.zeros(8) + np.pad(dist.ravel(), (0, max(0, 8 - dist.size)))[:8]
    used = [v for v in views if v["used"]]
    for v, objp, imgp, rvec, tvec in zip(used, object_points, image_points, rvecs, tvecs, strict=True):
        uv, _ = cv2.projectPoints(objp, rvec, tvec, K, dist)
        r = uv.reshape(-1, 2) - imgp.reshape(-1, 2)
        v["reprojection_rms_px"] = float(np.sqrt(np.mean(np.sum(r**2, axis=1))))
    settings = {
        "scene": str(loaded.source),
        "views": n_views,
        "seed": seed,
        "tilt_deg": list(tilt_deg),
        "distance_m": [float(d) for d in distance_m],
        "resolution": [W, H],
        "spp": loaded.scene.render.spp,
        "board": {
            "squares": list(board.squares),
            "size_m": list(board.size_m),
            "inner_corners": list(board.pattern_size),
            "square_m": list(board.square_m),
        },
        "estimated_terms": "k1 k2 p1 p2"
        + (" k3" if not flags & cv2.CALIB_FIX_K3 else "")
        + (" k3 k4 k5 k6" if np.any(dist_true[5:]) else ""),
    }
    return CalibrationResult(
        K_true, dist_true, np.asarray(K), dist, float(rms), views, settings, images, corners_all
    )


def corners_figure(
    result: CalibrationResult, pattern_size: tuple[int, int], max_tiles: int = 16
) -> np.ndarray:
    """A montage (BGR, 8-bit) of the views with the detected corners drawn by OpenCV, half size."""
    cv2 = _cv2()
    tiles = []
    for image, corners in list(zip(result.images, result.corners, strict=True))[:max_tiles]:
        bgr = cv2.cvtColor(to_gray8(image), cv2.COLOR_GRAY2BGR)
        if corners is not None:
            cv2.drawChessboardCorners(bgr, pattern_size, corners.astype(np.float32).reshape(-1, 1, 2), True)
        else:
            cv2.putText(bgr, "not found", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 1.0, (0, 0, 255), 2)
        h, w = bgr.shape[:2]
        tiles.append(cv2.resize(bgr, (w // 2, h // 2), interpolation=cv2.INTER_AREA))
    cols = int(np.ceil(np.sqrt(len(tiles))))
    rows = int(np.ceil(len(tiles) / cols))
    th, tw = tiles[0].shape[:2]
    sheet = np.zeros((rows * th, cols * tw, 3), np.uint8)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, cols)
        sheet[r * th : (r + 1) * th, c * tw : (c + 1) * tw] = tile
    return sheet


def write_calibration(result: CalibrationResult, out_dir, pattern_size: tuple[int, int]) -> Path:
    """Write ``calibration.json`` and ``corners.png`` into ``out_dir``, atomically as one folder."""
    cv2 = _cv2()
    from lenssim.io import to_jsonable
    from lenssim.io.atomic import atomic_output_dir

    ok, png = cv2.imencode(".png", corners_figure(result, pattern_size))
    if not ok:  # pragma: no cover
        raise OSError("OpenCV could not encode corners.png")
    out = Path(out_dir)
    with atomic_output_dir(out) as tmp:
        (tmp / "calibration.json").write_text(json.dumps(to_jsonable(result.record()), indent=2) + "\n")
        (tmp / "corners.png").write_bytes(png.tobytes())
    return out


# ---------------------------------------------------------------------------------------------
# DLT, RQ, homography


def hartley_normalisation(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Similarity T moving the points' centroid to 0 and their mean distance to √d (d = 2 or 3).

    Returns the normalised points and T ((d+1)×(d+1)), so that ``x̃ = T x`` (Hartley 1997, "In
    defense of the eight-point algorithm"; the DLT is then well conditioned).

    >>> xn, T = hartley_normalisation(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]))
    >>> np.round(np.linalg.norm(xn, axis=1), 12).tolist()
    [1.414213562373, 1.414213562373, 1.414213562373, 1.414213562373]
    """
    p = np.asarray(points, dtype=float)
    d = p.shape[1]
    c = p.mean(axis=0)
    s = np.sqrt(d) / np.mean(np.linalg.norm(p - c, axis=1))
    T = np.eye(d + 1)
    T[:d, :d] *= s
    T[:d, d] = -s * c
    return (p - c) * s, T


def projection_matrix_dlt(points_world: np.ndarray, points_px: np.ndarray) -> np.ndarray:
    """The 3×4 projection matrix M ~ K[R|t] from N ≥ 6 points by the normalised DLT.

    Parameters
    ----------
    points_world : N×3
        Known 3D points (not all on one plane), metres.
    points_px : N×2
        Their measured pixels (u, v).

    Returns
    -------
    ndarray (3, 4)
        M, scaled to unit Frobenius norm with the sign that puts the points in front (w > 0).

    Notes
    -----
    Each correspondence gives two rows of A m = 0 (m the 12 entries of M, row by row):
    ``[Xᵀ, 0, −u Xᵀ]`` and ``[0, Xᵀ, −v Xᵀ]`` with X homogeneous. After Hartley normalisation of
    both point sets, m is the right singular vector of A with the smallest singular value, and
    ``M = T_px⁻¹ M̃ T_world`` (Abdel-Aziz & Karara 1971; Hartley & Zisserman, *Multiple View
    Geometry*, alg. 7.1; ``docs/calibration.md``).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, (8, 3)) + [0, 0, 5]
    >>> M = np.array([[500.0, 0, 320, 10], [0, 500, 240, -5], [0, 0, 1, 0.2]])
    >>> x = (np.c_[X, np.ones(8)] @ M.T)
    >>> Me = projection_matrix_dlt(X, x[:, :2] / x[:, 2:])
    >>> bool(np.allclose(Me / Me[2, 2], M / M[2, 2]))
    True
    """
    X = np.asarray(points_world, dtype=float)
    x = np.asarray(points_px, dtype=float)
    if X.shape[0] < 6 or X.shape[0] != x.shape[0]:
        raise ValueError(f"need N ≥ 6 matching 3D and 2D points, got {X.shape[0]} and {x.shape[0]}")
    M = _normalised_dlt(X, x)
    M /= np.linalg.norm(M)
    if np.mean(np.c_[X, np.ones(len(X))] @ M[2]) < 0:
        M = -M
    return M


def rq_decomposition(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A = R·Q with R upper triangular with a positive diagonal and Q orthogonal (3×3).

    From numpy's QR of the row-reversed transpose: with P the reversal permutation,
    ``(P A)ᵀ = Q̃ R̃`` gives ``A = (P R̃ᵀ P)(P Q̃ᵀ)``, and P R̃ᵀ P is upper triangular.

    >>> A = np.array([[2.0, 1, 3], [0, 4, 1], [1, 0, 5]])
    >>> R, Q = rq_decomposition(A)
    >>> bool(np.allclose(R @ Q, A) and np.allclose(np.tril(R, -1), 0) and np.all(np.diag(R) > 0))
    True
    """
    P = np.eye(3)[::-1]
    Qt, Rt = np.linalg.qr((P @ np.asarray(A, dtype=float)).T)
    R = P @ Rt.T @ P
    Q = P @ Qt.T
    S = np.diag(np.sign(np.diag(R)))  # flip signs so that diag(R) > 0 (S² = I)
    return R @ S, S @ Q


def decompose_projection_matrix(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K, R, t with M ~ K[R|t], K upper triangular with K[2, 2] = 1 and positive focal lengths.

    The left 3×3 block is RQ-decomposed (:func:`rq_decomposition`) after fixing M's sign so
    that ``det(M[:, :3]) > 0`` (then R is a rotation, det R = +1); ``t = K⁻¹ M[:, 3] / scale``.
    The camera centre is ``C = −Rᵀ t``, the null vector of M.

    >>> K = np.array([[500.0, 2, 320], [0, 480, 240], [0, 0, 1]])
    >>> R = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    >>> Ke, Re, te = decompose_projection_matrix(-3 * K @ np.c_[R, [1.0, 2, 3]])
    >>> bool(np.allclose(Ke, K) and np.allclose(Re, R) and np.allclose(te, [1, 2, 3]))
    True
    """
    M = np.asarray(M, dtype=float)
    if np.linalg.det(M[:, :3]) < 0:
        M = -M
    K, R = rq_decomposition(M[:, :3])
    scale = K[2, 2]
    t = np.linalg.solve(K, M[:, 3])
    return K / scale, R, t


def homography_dlt(src_px: np.ndarray, dst_px: np.ndarray) -> np.ndarray:
    """The 3×3 homography H (dst ~ H src) from N ≥ 4 point pairs by the normalised DLT.

    Each pair gives ``[xᵀ, 0, −u' xᵀ]`` and ``[0, xᵀ, −v' xᵀ]``; h is the smallest right
    singular vector after Hartley normalisation, H = T_dst⁻¹ H̃ T_src, scaled to H[2, 2] = 1.

    >>> H = np.array([[1.2, 0.1, 5], [-0.05, 0.9, 3], [1e-3, 2e-4, 1]])
    >>> src = np.array([[0.0, 0], [100, 0], [100, 80], [0, 80], [50, 40]])
    >>> d = np.c_[src, np.ones(5)] @ H.T
    >>> bool(np.allclose(homography_dlt(src, d[:, :2] / d[:, 2:]), H))
    True
    """
    s = np.asarray(src_px, dtype=float)
    d = np.asarray(dst_px, dtype=float)
    if s.shape[0] < 4 or s.shape != d.shape:
        raise ValueError(f"need N ≥ 4 matching point pairs, got {s.shape[0]} and {d.shape[0]}")
    H = _normalised_dlt(s, d)
    return H / H[2, 2]


def _normalised_dlt(src: np.ndarray, dst_px: np.ndarray) -> np.ndarray:
    """The 3×(D+1) matrix P with dst ~ P·src (src in D = 2 or 3 dimensions) by the DLT with
    Hartley normalisation: each pair gives the rows ``[xᵀ, 0, −u' xᵀ]`` and ``[0, xᵀ, −v' xᵀ]``
    of the normalised points, p is the smallest right singular vector, P = T_dst⁻¹ P̃ T_src."""
    sn, Ts = hartley_normalisation(src)
    dn, Td = hartley_normalisation(dst_px)
    xh = np.c_[sn, np.ones(len(sn))]
    zero = np.zeros_like(xh)
    A = np.empty((2 * len(xh), 3 * xh.shape[1]))
    A[0::2] = np.c_[xh, zero, -dn[:, :1] * xh]
    A[1::2] = np.c_[zero, xh, -dn[:, 1:2] * xh]
    _, _, vt = np.linalg.svd(A)
    return np.linalg.inv(Td) @ vt[-1].reshape(3, xh.shape[1]) @ Ts
