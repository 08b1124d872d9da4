"""Brown–Conrady lens distortion, checked against OpenCV's ``cv2.projectPoints``.

The camera renders the distorted image: each film sample is undistorted by the fixed-point
iteration of ``cv2.undistortPoints`` (:func:`lenssim.optics.analytic.undistort_brown_conrady`)
and the ray leaves along the undistorted direction (docs/physics.md, Lens distortion).

Tolerances:
* centroids: 0.15 px (the issue's). The image of a small sphere is not centred on the projected
  centre; to second order the offset is ½·∇²u·σ², σ² = ρ²/4 per axis for a disc of angular
  radius ρ. For u = f·x(1 + k1 r²), ∇²u = 8 f k1 x, so the offset is f·k1·x·ρ² ≤
  300 · 0.25 · 0.6 · 0.0075² ≈ 0.003 px here. Monte Carlo noise at 64 spp: ~30 edge pixels of a
  ~2 px disc, σ ≤ 0.5/√64 each, centroid σ ≈ √30·0.06·2/13 ≈ 0.05 px; 0.15 px is 3σ.
* the inverse iteration: :data:`~lenssim.optics.analytic.UNDISTORT_TOLERANCE_PX` (1e-6 px in
  float64; the plugin computes in float32, whose rounding of normalised coordinates is ~1e-7 ×
  f ≈ 3e-5 px).
* line curvature: the sagitta of each rendered line (its deviation from the chord over the fitted
  span) within 0.15 px of the model's, the centroid tolerance.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.validation.measure import blob_centroids

TOLERANCE_PX = 0.15
SAGITTA_TOLERANCE_PX = 0.15
W, H = 320, 240
FX, FY, CX, CY = 300.0, 296.0, 161.7, 118.2
RADIUS_M = 0.018

#: Barrel (k1 < 0) and pincushion (k1 > 0), with tangential terms and, for pincushion, the
#: rational k4–k6 (OpenCV's CALIB_RATIONAL_MODEL).
COEFFS = {
    "barrel": {"k1": -0.25, "k2": 0.06, "p1": 0.002, "p2": -0.0015, "k3": -0.004},
    "pincushion": {"k1": 0.18, "k2": 0.02, "p1": -0.001, "p2": 0.002, "k3": 0.0, "k4": 0.05, "k5": 0.01},
}


def _cv_dist(c: dict) -> np.ndarray:
    return np.array([c.get(k, 0.0) for k in analytic.DISTORTION_KEYS])


def K() -> np.ndarray:
    return np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]])


def pose():
    rvec = np.array([0.09, -0.14, 0.06])
    R, _ = cv2.Rodrigues(rvec)
    return rvec, R, np.array([0.05, -0.03, 0.12])


def target_points(c: dict) -> np.ndarray:
    """World points whose distorted images form a 5 × 3 grid reaching the corners (15 points)."""
    uv = np.array([[u, v] for v in np.linspace(11, H - 12, 3) for u in np.linspace(11, W - 12, 5)])
    xd, yd = (uv[:, 0] - CX) / FX, (uv[:, 1] - CY) / FY
    xn, yn = analytic.undistort_brown_conrady(xd, yd, tuple(_cv_dist(c)), iterations=200)
    z = np.linspace(2.0, 3.0, len(uv))
    _, R, t = pose()
    return (np.column_stack([xn * z, yn * z, z]) - t) @ R


def distortion_scene(c: dict, world: np.ndarray) -> dict:
    _, R, t = pose()
    return {
        "name": "distortion",
        "render": {"spp": 64, "seed": 5, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 6.4, "resolution": [W, H]},
            "intrinsics": {"fx": FX, "fy": FY, "cx": CX, "cy": CY},
            "pose": {"R": R.tolist(), "t": t.tolist()},
            "radiometry": "radiance",
            "distortion": c,
        },
        "objects": [
            {"type": "sphere", "center": p.tolist(), "radius": RADIUS_M, "emission": 1.0} for p in world
        ],
    }


@functools.cache
def _render(render_scene, name: str):
    world = target_points(COEFFS[name])
    return world, render_scene(distortion_scene(COEFFS[name], world))


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_inverse_iteration_reaches_its_tolerance_over_the_frame(name):
    """distort(undistort(x_d)) = x_d to 1e-6 px at every film point, corners included."""
    c = tuple(_cv_dist(COEFFS[name]))
    u, v = np.meshgrid(np.linspace(-0.5, W - 0.5, 81), np.linspace(-0.5, H - 0.5, 61))
    xd, yd = (u - CX) / FX, (v - CY) / FY
    xn, yn = analytic.undistort_brown_conrady(xd, yd, c)
    xr, yr = analytic.distort_brown_conrady(xn, yn, c)
    residual = np.hypot((xr - xd) * FX, (yr - yd) * FY).max()
    # OpenCV's own inverse (5 iterations by default; given 50 here) lands on the same points.
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT, 50, 0.0)
    cv_xy = cv2.undistortPoints(pts, K(), _cv_dist(COEFFS[name]), None, None, None, crit).reshape(-1, 2)
    gap = np.abs(cv_xy - np.stack([xn.ravel(), yn.ravel()], axis=1)).max() * FX
    print(
        f"{name}: residual after {analytic.UNDISTORT_ITERATIONS} iterations {residual:.2e} px; "
        f"vs cv2 {gap:.2e} px"
    )
    assert residual < analytic.UNDISTORT_TOLERANCE_PX
    assert gap < 1e-4


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_geometry_project_is_cv2_projectPoints(name):
    """``CameraGeometry.project`` (what ``lenssim info`` prints) is OpenCV's model to rounding."""
    from lenssim.camera.geometry import geometry_from_scene
    from lenssim.scene.schema import Scene

    world = target_points(COEFFS[name])
    geom = geometry_from_scene(Scene.model_validate(distortion_scene(COEFFS[name], world)).camera)
    rvec, _, t = pose()
    expected, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), _cv_dist(COEFFS[name]))
    assert np.allclose(geom.project(world), expected.reshape(-1, 2), atol=1e-9)


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_rendered_centroids_match_cv2_projectPoints(render_scene, name):
    world, res = _render(render_scene, name)
    rvec, _, t = pose()
    expected, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), _cv_dist(COEFFS[name]))
    expected = expected.reshape(-1, 2)
    assert len(expected) >= 15
    measured = blob_centroids(res.image, expected, window_px=6)
    err = np.hypot(*(measured - expected).T)
    print(
        f"{name}: centroid − cv2.projectPoints over {len(err)} points: "
        f"max {err.max():.4f} px, mean {err.mean():.4f} px"
    )
    assert err.max() < TOLERANCE_PX


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_distortion_error_would_be_seen(render_scene, name):
    """The rendered centroids disagree with the undistorted projection and with k1 off by 10 %:
    the 0.15 px check can fail."""
    world, res = _render(render_scene, name)
    rvec, _, t = pose()
    right, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), _cv_dist(COEFFS[name]))
    measured = blob_centroids(res.image, right.reshape(-1, 2), window_px=6)
    wrong = dict(COEFFS[name], k1=COEFFS[name]["k1"] * 1.1)
    for dist in (np.zeros(5), _cv_dist(wrong)):
        uv, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), dist)
        assert np.hypot(*(measured - uv.reshape(-1, 2)).T).max() > 2 * TOLERANCE_PX


# --- straight lines bend --------------------------------------------------------------------

LINE_Z_M = 2.0
LINE_Y_M = (-0.55, -0.3, 0.3, 0.55)  # image rows near the top and bottom edges bend the most
LINE_HALF_WIDTH_M = 1.4
LINE_THICKNESS_M = 0.008


def line_scene(c: dict) -> dict:
    rect = [
        {
            "type": "rectangle",
            "center": [0.0, y, LINE_Z_M],
            "size": [2 * LINE_HALF_WIDTH_M, LINE_THICKNESS_M],
            "normal": [0.0, 0.0, -1.0],
            "emission": 1.0,
        }
        for y in LINE_Y_M
    ]
    return {
        "name": "lines",
        "render": {"spp": 32, "seed": 2, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 6.4, "resolution": [W, H]},
            "intrinsics": {"fx": FX, "fy": FY, "cx": CX, "cy": CY},
            "radiometry": "radiance",
            "distortion": c,
        },
        "objects": rect,
    }


def _sagitta(u: np.ndarray, v: np.ndarray) -> float:
    """Deviation of the fitted parabola's middle from its chord, v = a + b u + c u²: c·(span/2)²."""
    c = np.polyfit(u - u.mean(), v, 2)[0]
    return float(c * (np.ptp(u) / 2) ** 2)


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_straight_lines_bend_as_the_model_predicts(render_scene, name):
    """Horizontal 3D lines image as curves: barrel bows them outward at the image's top and
    bottom, pincushion inward. The per-column row centroid is fitted with a parabola and its
    sagitta compared with that of the model's curve (``CameraGeometry.project`` of the line)."""
    res = render_scene(line_scene(COEFFS[name]))
    img = res.image.mean(axis=2)
    geom = res.geometry
    for y in LINE_Y_M:
        xs = np.linspace(-LINE_HALF_WIDTH_M, LINE_HALF_WIDTH_M, 4001)
        curve = geom.project(np.column_stack([xs, np.full_like(xs, y), np.full_like(xs, LINE_Z_M)]))
        cols = np.arange(8, W - 8)
        v_model = np.interp(cols, curve[:, 0], curve[:, 1])
        keep = (v_model > 8) & (v_model < H - 9)
        cols, v_model = cols[keep], v_model[keep]
        rows = np.arange(H)[:, None]
        win = np.abs(rows - v_model[None, :]) <= 5
        wts = np.where(win, img[:, cols], 0.0)
        v_meas = (wts * rows).sum(axis=0) / wts.sum(axis=0)
        s_meas, s_model = _sagitta(cols, v_meas), _sagitta(cols, v_model)
        print(f"{name} y={y:+.2f} m: sagitta rendered {s_meas:+.3f} px, model {s_model:+.3f} px")
        assert abs(s_model) > 5 * SAGITTA_TOLERANCE_PX, "the line must visibly bend"
        assert abs(s_meas - s_model) < SAGITTA_TOLERANCE_PX


def test_thin_lens_with_distortion_matches_cv2_projectPoints(render_scene):
    """The thin lens renders the same distorted image: spheres on its focus plane (no defocus
    blur) land where ``cv2.projectPoints`` puts them with the lens's K (f/8, 4.8 mm lens)."""
    c = COEFFS["barrel"]
    scene = {
        "name": "distortion_thin_lens",
        "render": {"spp": 64, "seed": 9, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 6.4, "resolution": [W, H]},
            "focal_length_mm": 4.8,
            "f_number": 8.0,
            "focus_distance_m": 2.5,
            "radiometry": "radiance",
            "distortion": c,
        },
    }
    from lenssim.camera.geometry import geometry_from_scene
    from lenssim.scene.schema import Scene

    Kt = geometry_from_scene(Scene.model_validate(scene).camera).K
    uv = np.array([[u, v] for v in np.linspace(11, H - 12, 3) for u in np.linspace(11, W - 12, 5)])
    xd, yd = (uv[:, 0] - Kt[0, 2]) / Kt[0, 0], (uv[:, 1] - Kt[1, 2]) / Kt[1, 1]
    xn, yn = analytic.undistort_brown_conrady(xd, yd, tuple(_cv_dist(c)), iterations=200)
    world = np.column_stack([xn * 2.5, yn * 2.5, np.full_like(xn, 2.5)])
    scene["objects"] = [
        {"type": "sphere", "center": p.tolist(), "radius": 0.02, "emission": 1.0} for p in world
    ]
    res = render_scene(scene)
    expected, _ = cv2.projectPoints(world.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), Kt, _cv_dist(c))
    expected = expected.reshape(-1, 2)
    measured = blob_centroids(res.image, expected, window_px=6)
    err = np.hypot(*(measured - expected).T)
    print(
        f"thin lens + barrel: centroid − cv2.projectPoints: max {err.max():.4f} px, mean {err.mean():.4f} px"
    )
    assert err.max() < TOLERANCE_PX


@pytest.mark.parametrize("name", ["barrel", "pincushion"])
def test_irradiance_under_a_uniform_sky_follows_the_area_change_of_the_distortion(render_scene, name):
    """An ideal pinhole under a uniform sky of radiance 1: the undistorted image has relative
    irradiance cos⁴θ; the distorted film spreads each area dA_u over J·dA_u
    (analytic.brown_conrady_area_scale), so pixel (u, v) reads cos⁴θ(x_n)/J(x_n) with
    x_n = undistort(K⁻¹(u, v)) (docs/physics.md, Lens distortion).

    Tolerance 0.3 % per 8×8 block: the prediction is evaluated at pixel centres while a pixel
    averages over its area (second-order error ≈ f''/24 per px², below 1e-4 here), and with a
    box filter and a constant sky the only Monte Carlo noise is that sub-pixel position (≤ 0.1 %
    per pixel at 16 spp, far less over a block). Without the area term the corners are off by
    more than 5 %, which the last assertion pins."""
    W_, H_ = 64, 48
    fx = fy = 60.0
    cx, cy = (W_ - 1) / 2, (H_ - 1) / 2
    scene = {
        "render": {"spp": 16, "integrator": "direct", "seed": 3},
        "camera": {
            "model": "pinhole",
            "intrinsics": {"fx": fx, "fy": fy, "cx": cx, "cy": cy},
            "sensor": {"width_mm": 6.4, "resolution": [W_, H_]},
            "distortion": COEFFS[name],
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }
    image = render_scene(scene).image.mean(axis=-1).astype(np.float64)
    uu, vv = np.meshgrid(np.arange(W_, dtype=float), np.arange(H_, dtype=float))
    xn, yn = analytic.undistort_brown_conrady((uu - cx) / fx, (vv - cy) / fy, _cv_dist(COEFFS[name]))
    cos4 = 1.0 / (1.0 + xn * xn + yn * yn) ** 2
    area = analytic.brown_conrady_area_scale(xn, yn, _cv_dist(COEFFS[name]))
    predicted = cos4 / area

    def blocks(a):
        return a.reshape(H_ // 8, 8, W_ // 8, 8).mean(axis=(1, 3))

    ratio = blocks(image) / blocks(predicted)
    without_area = blocks(image) / blocks(cos4)
    print(
        f"{name}: rendered / (cos⁴θ / J) per 8×8 block: {ratio.min():.5f}–{ratio.max():.5f}; "
        f"against cos⁴θ alone: {without_area.min():.4f}–{without_area.max():.4f}"
    )
    assert np.all(np.abs(ratio - 1.0) < 3e-3)
    assert np.abs(without_area - 1.0).max() > 0.05
