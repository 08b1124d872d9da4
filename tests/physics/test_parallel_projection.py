"""Orthographic and weak-perspective projection, and parallel lines in parallel and perspective views.

Formulas (docs/physics.md, Parallel projections): orthographic u = cx + X·W/view_width_m,
v = cy + Y·W/view_width_m with cx = (W − 1)/2, cy = (H − 1)/2; weak perspective
u = cx + fx·X/Z₀, v = cy + fy·Y/Z₀ (camera-frame X, Y, Z). The expectation is written out here
from those formulas, independently of ``CameraGeometry.project``.

Tolerance: 0.1 px (the issue's). In a parallel projection a sphere images as an exact disc
centred on its centre's projection, so only Monte Carlo noise remains (≈ 0.03 px for a ~3 px
disc at 64 spp, as in test_projection.py). Line directions: the angle between two fitted rails
within 1 mrad of the formula's (per-row centroid noise ≈ 0.05 px over ≥ 60 rows gives a slope
error ≈ 0.05·√(12/60)/60 ≈ 0.4 mrad).
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.camera.geometry import look_at_rotation
from lenssim.validation.measure import blob_centroids

TOLERANCE_PX = 0.1
ANGLE_TOLERANCE_RAD = 1e-3
W, H = 200, 150
VIEW_WIDTH_M = 1.6
FX, FY, CX, CY, Z0 = 260.0, 255.0, 101.3, 73.6, 2.5
POSE = {"position": [0.3, -0.4, -0.5], "look_at": [0.1, 0.05, 3.0], "up": [0.0, -1.0, 0.0]}
RADIUS_M = 0.02

#: Camera-frame points at depths 1.5 to 6 m.
POINTS_CAM = np.array(
    [
        [0.0, 0.0, 1.5],
        [0.5, 0.3, 2.0],
        [-0.6, -0.35, 3.0],
        [0.35, -0.4, 4.5],
        [-0.3, 0.45, 6.0],
        [0.65, -0.2, 5.0],
        [-0.55, 0.1, 2.5],
    ]
)


def _R_t():
    R = look_at_rotation(POSE["position"], POSE["look_at"], POSE["up"])
    return R, -R @ np.asarray(POSE["position"])


def camera_section(model: str) -> dict:
    cam = {"model": model, "sensor": {"width_mm": 6.4, "resolution": [W, H]}, "pose": POSE}
    if model == "orthographic":
        cam["view_width_m"] = VIEW_WIDTH_M
    elif model == "weak_perspective":
        cam["intrinsics"] = {"fx": FX, "fy": FY, "cx": CX, "cy": CY}
        cam["reference_depth_m"] = Z0
    else:
        cam["intrinsics"] = {"fx": FX, "fy": FY, "cx": CX, "cy": CY}
    return cam


def formula_uv(model: str, pc: np.ndarray) -> np.ndarray:
    if model == "orthographic":
        s = W / VIEW_WIDTH_M
        return np.column_stack([(W - 1) / 2 + pc[:, 0] * s, (H - 1) / 2 + pc[:, 1] * s])
    if model == "weak_perspective":
        return np.column_stack([CX + FX * pc[:, 0] / Z0, CY + FY * pc[:, 1] / Z0])
    return np.column_stack([CX + FX * pc[:, 0] / pc[:, 2], CY + FY * pc[:, 1] / pc[:, 2]])


@pytest.mark.parametrize("model", ["orthographic", "weak_perspective"])
def test_sphere_centroids_follow_the_parallel_formula_at_several_depths(render_scene, model):
    R, t = _R_t()
    world = (POINTS_CAM - t) @ R
    scene = {
        "name": model,
        "render": {"spp": 64, "seed": 11, "integrator": "direct"},
        "camera": {**camera_section(model), "radiometry": "radiance"},
        "objects": [
            {"type": "sphere", "center": p.tolist(), "radius": RADIUS_M, "emission": 1.0} for p in world
        ],
    }
    res = render_scene(scene)
    expected = formula_uv(model, POINTS_CAM)
    assert np.allclose(res.geometry.project(world), expected, atol=1e-9)
    measured = blob_centroids(res.image, expected, window_px=6)
    err = np.hypot(*(measured - expected).T)
    depths = ", ".join(f"{z:g}" for z in POINTS_CAM[:, 2])
    print(
        f"{model}: centroid − formula at depths {depths} m: max {err.max():.4f} px, mean {err.mean():.4f} px"
    )
    assert err.max() < TOLERANCE_PX
    # The check can fail: the perspective projection of the same points is pixels away.
    persp = formula_uv("pinhole", POINTS_CAM)
    assert np.hypot(*(measured - persp).T).max() > 10 * TOLERANCE_PX


#: Two rails along world +z (a track seen from above and to the side), 1.5 to 6 m deep.
RAILS_X_M = (-0.25, 0.25)
RAIL_Y_M = 0.3


def _rail_angles(img: np.ndarray, uv_ends: list[np.ndarray]) -> list[float]:
    """Direction (angle of du/dv) of each rendered rail from per-row centroids near its model line."""
    lum = img.mean(axis=2)
    angles = []
    for (u0, v0), (u1, v1) in uv_ends:
        rows = np.arange(int(np.ceil(min(v0, v1))) + 3, int(np.floor(max(v0, v1))) - 3)
        rows = rows[(rows > 2) & (rows < H - 3)]
        u_line = u0 + (rows - v0) * (u1 - u0) / (v1 - v0)
        cols = np.arange(W)[None, :]
        win = np.abs(cols - u_line[:, None]) <= 5
        wts = np.where(win, lum[rows, :], 0.0)
        u_meas = (wts * cols).sum(axis=1) / wts.sum(axis=1)
        slope = np.polyfit(rows, u_meas, 1)[0]
        angles.append(float(np.arctan(slope)))
    return angles


@pytest.mark.parametrize("model", ["orthographic", "weak_perspective", "pinhole"])
def test_parallel_lines_stay_parallel_only_in_the_parallel_models(render_scene, model):
    """Parallel 3D rails image as parallel lines under orthographic and weak perspective, and
    converge (toward their vanishing point) under perspective: the angle between the fitted
    rendered rails equals the formula's, 0 for the parallel models."""
    R, t = _R_t()
    rails = [
        {
            "type": "cube",
            "center": [x, RAIL_Y_M, 3.75],
            "size": [0.015, 0.015, 4.5],
            "emission": 1.0,
        }
        for x in RAILS_X_M
    ]
    scene = {
        "name": "rails",
        "render": {"spp": 32, "seed": 4, "integrator": "direct"},
        "camera": {**camera_section(model), "radiometry": "radiance"},
        "objects": rails,
    }
    res = render_scene(scene)
    ends = []
    for x in RAILS_X_M:
        pw = np.array([[x, RAIL_Y_M, 1.5], [x, RAIL_Y_M, 6.0]])
        ends.append(formula_uv(model, pw @ R.T + t))
    measured = _rail_angles(res.image, ends)
    predicted = [float(np.arctan((e[1, 0] - e[0, 0]) / (e[1, 1] - e[0, 1]))) for e in ends]
    between_meas = measured[1] - measured[0]
    between_pred = predicted[1] - predicted[0]
    print(
        f"{model}: angle between rendered rails {np.degrees(between_meas):+.4f}°, "
        f"formula {np.degrees(between_pred):+.4f}°"
    )
    assert abs(between_meas - between_pred) < ANGLE_TOLERANCE_RAD
    if model == "pinhole":
        assert abs(between_meas) > 50 * ANGLE_TOLERANCE_RAD, "perspective rails must converge"
    else:
        assert between_pred == pytest.approx(0.0, abs=1e-12)
