"""Orthographic and weak-perspective projection, and parallel lines in parallel and perspective views.

Formulas (docs/physics.md, Parallel projections): orthographic u = cx + X·W/view_width_m,
v = cy + Y·W/view_width_m with cx = (W − 1)/2, cy = (H − 1)/2; weak perspective
u = cx + fx·X/Z₀, v = cy + fy·Y/Z₀ (camera-frame X, Y, Z). The expectation is written out here
from those formulas, independently of ``CameraGeometry.project``.

Tolerance: 0.1 px (the issue's). In a parallel projection a sphere images as an exact disc
centred on its centre's projection, so only Monte Carlo noise remains (≈ 0.03 px for a ~3 px
disc at 64 spp, as in the projection checks); the perspective projection of the same points
must be more than 1 px away (the check can fail). Line directions: the angle between two fitted
rails within 1 mrad of the formula's (per-row centroid noise ≈ 0.05 px over ≥ 60 rows gives a
slope error ≈ 0.05·√(12/60)/60 ≈ 0.4 mrad); under perspective the rails must converge by more
than 50 mrad.

Quick runs keep these settings (200×150 renders, a tenth of a second each).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from lenssim.camera.geometry import look_at_rotation
from lenssim.validation.measure import blob_centroids
from lenssim.validation.registry import Check, add, compare, say

TOLERANCE_PX = 0.1
ANGLE_TOLERANCE_RAD = 1e-3
W, H = 200, 150
VIEW_WIDTH_M = 1.6
FX, FY, CX, CY, Z0 = 260.0, 255.0, 101.3, 73.6, 2.5
POSE = {"position": [0.3, -0.4, -0.5], "look_at": [0.1, 0.05, 3.0], "up": [0.0, -1.0, 0.0]}
RADIUS_M = 0.02
AREA = "Parallel projections"
TEST = "tests/physics/test_parallel_projection.py"
SOURCE = "docs/physics.md (Parallel projections); Hartley & Zisserman §6.3 (affine cameras)"
PARALLEL_MODELS = ("orthographic", "weak_perspective")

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

#: Two rails along world +z (a track seen from above and to the side), 1.5 to 6 m deep.
RAILS_X_M = (-0.25, 0.25)
RAIL_Y_M = 0.3


def R_t():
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


def sphere_centroids(render, quick, *, model):
    R, t = R_t()
    world = (POINTS_CAM - t) @ R
    scene = {
        "name": model,
        "render": {"spp": 64, "seed": 11, "integrator": "direct"},
        "camera": {**camera_section(model), "radiometry": "radiance"},
        "objects": [
            {"type": "sphere", "center": p.tolist(), "radius": RADIUS_M, "emission": 1.0} for p in world
        ],
    }
    res = render(scene)
    expected = formula_uv(model, POINTS_CAM)
    own = float(np.abs(res.geometry.project(world) - expected).max())
    measured = blob_centroids(res.image, expected, window_px=6)
    err = np.hypot(*(measured - expected).T)
    persp = float(np.hypot(*(measured - formula_uv("pinhole", POINTS_CAM)).T).max())
    depths = ", ".join(f"{z:g}" for z in POINTS_CAM[:, 2])
    say(
        f"{model}: centroid − formula at depths {depths} m: max {err.max():.4f} px, "
        f"mean {err.mean():.4f} px; "
        f"vs perspective {persp:.2f} px"
    )
    return [
        compare(
            f"max centroid error, {len(err)} spheres at 1.5–6 m ({model})",
            err.max(),
            analytic=0.0,
            tolerance=TOLERANCE_PX,
            kind="abs",
            unit="px",
        ),
        compare(
            "CameraGeometry.project vs the formula",
            own,
            analytic=0.0,
            tolerance=1e-9,
            kind="abs",
            unit="px",
        ),
        compare(
            "max centroid error against the perspective projection (must exceed 10 × tolerance)",
            persp,
            tolerance=10 * TOLERANCE_PX,
            kind="above",
            unit="px",
            formula="u = cx + fx·X/Z",
        ),
    ]


def rail_angles(img: np.ndarray, uv_ends: list[np.ndarray]) -> list[float]:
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


def rails(render, quick, *, model):
    """Parallel 3D rails image as parallel lines under orthographic and weak perspective, and
    converge (toward their vanishing point) under perspective: the angle between the fitted
    rendered rails equals the formula's, 0 for the parallel models."""
    R, t = R_t()
    objects = [
        {"type": "cube", "center": [x, RAIL_Y_M, 3.75], "size": [0.015, 0.015, 4.5], "emission": 1.0}
        for x in RAILS_X_M
    ]
    scene = {
        "name": "rails",
        "render": {"spp": 32, "seed": 4, "integrator": "direct"},
        "camera": {**camera_section(model), "radiometry": "radiance"},
        "objects": objects,
    }
    res = render(scene)
    ends = []
    for x in RAILS_X_M:
        pw = np.array([[x, RAIL_Y_M, 1.5], [x, RAIL_Y_M, 6.0]])
        ends.append(formula_uv(model, pw @ R.T + t))
    measured = rail_angles(res.image, ends)
    predicted = [float(np.arctan((e[1, 0] - e[0, 0]) / (e[1, 1] - e[0, 1]))) for e in ends]
    between_meas = measured[1] - measured[0]
    between_pred = predicted[1] - predicted[0]
    say(
        f"{model}: angle between rendered rails {np.degrees(between_meas):+.4f}°, "
        f"formula {np.degrees(between_pred):+.4f}°"
    )
    records = [
        compare(
            f"angle between the rendered rails ({model})",
            between_meas,
            analytic=between_pred,
            tolerance=ANGLE_TOLERANCE_RAD,
            kind="abs",
            unit="rad",
        )
    ]
    if model == "pinhole":
        records.append(
            compare(
                "|angle between the rails| under perspective (they must converge, > 50 mrad)",
                abs(between_meas),
                tolerance=50 * ANGLE_TOLERANCE_RAD,
                kind="above",
                unit="rad",
            )
        )
    else:
        records.append(
            compare(
                "the formula's angle between parallel rails (0)",
                between_pred,
                analytic=0.0,
                tolerance=1e-12,
                kind="abs",
                unit="rad",
            )
        )
    return records


for _model in PARALLEL_MODELS:
    add(
        Check(
            name=f"parallel.centroids[{_model}]",
            area=AREA,
            quantity=f"sphere centroids at depths 1.5–6 m, {_model.replace('_', ' ')}",
            formula=(
                "u = cx + X·W/view_width, v = cy + Y·W/view_width"
                if _model == "orthographic"
                else "u = cx + fx·X/Z₀, v = cy + fy·Y/Z₀"
            ),
            source=SOURCE,
            tolerance="0.1 px (the issue's): a sphere images as an exact disc, centroid σ ≈ 0.03 px at "
            "64 spp; the perspective projection must miss by > 1 px",
            test=TEST,
            fn=partial(sphere_centroids, model=_model),
        )
    )
for _model in (*PARALLEL_MODELS, "pinhole"):
    add(
        Check(
            name=f"parallel.rails[{_model}]",
            area=AREA,
            quantity=f"angle between two parallel 3D rails, {_model.replace('_', ' ')}",
            formula="0 in a parallel projection; from the perspective formula otherwise",
            source=SOURCE,
            tolerance="1 mrad (slope σ ≈ 0.4 mrad from per-row centroids)"
            + ("; perspective rails converge by > 50 mrad" if _model == "pinhole" else ""),
            test=TEST,
            fn=partial(rails, model=_model),
        )
    )
