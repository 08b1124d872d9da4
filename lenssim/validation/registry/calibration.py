"""The calibration round trip (Zhang's method through OpenCV) and the DLT on rendered images.

docs/calibration.md states the methods. The truth is the camera that rendered the views: its K
(``CameraGeometry.K``) and its Brown–Conrady distortion (``camera.distortion``).

Tolerances are the issue's: fx, fy within 0.5 %, cx, cy within 2 px, k1 within 5 %, RMS
reprojection error below 0.2 px; for the DLT, K within 0.5 %, rotation within 0.1°, camera centre
within 0.5 % of its distance. Their reason: an image corner is located to about 0.1 px (the
antialiased edges of a 16-spp render, measured at 0.06–0.09 px RMS against the true projection
by ``calibration.board-corners``), and with ~750 corners over 16 views that constrains f to
~0.05 % and the principal point to ~0.3 px, an order below the tolerances; the DLT's 14 sphere
centroids carry the ≤ 0.02 px errors bounded by the projection checks.

``lenssim.calibration.calibrate_scene`` renders its views itself, through lenssim's API in a
given variant; the check learns the variant of the ``render`` callable from a 1×1 probe render
(:func:`render_variant`), so that the views are rendered as every other check's are.

Quick runs keep the settings but run one round trip of three (16 views of 480×360 at 16 spp
each, ~3 s on 2 cores): the barrel case, the scene's own camera, where K and a non-zero k1 are
both estimated; the round trips without distortion and with pincushion are full-run-only.
"""

from __future__ import annotations

import dataclasses
from functools import partial
from pathlib import Path

import numpy as np

from lenssim import geometry
from lenssim.validation.measure import blob_centroids
from lenssim.validation.registry import Check, add, compare, say

SCENE = Path(__file__).resolve().parents[3] / "scenes" / "calibration_checkerboard.yaml"
SMALL = [
    "camera.sensor.resolution=[480, 360]",
    "camera.intrinsics={fx: 450.0, fy: 450.0, cx: 243.0, cy: 177.5}",
]
VIEWS = 16

FOCAL_REL_TOL = 0.005  # the 0.5 %
PRINCIPAL_POINT_TOL_PX = 2.0  # the issue's
K1_REL_TOL = 0.05  # the 5 %
K1_ZERO_TOL = 0.01  # no distortion: the size of k1 a 0.1 px corner error allows
RMS_TOL_PX = 0.2  # the issue's
# One corner's detection error: cornerSubPix on a 16-spp box-filtered render. Measured 0.06–0.09 px
# RMS per view, at most 0.2 px; the bound leaves room for other seeds.
CORNER_RMS_TOL_PX = 0.15
CORNER_MAX_TOL_PX = 0.35
K1_CASES = {"no-distortion": 0.0, "barrel": -0.15, "pincushion": 0.12}
#: The round trip --quick runs (the scene's own k1); the other two are full-run-only.
QUICK_CASE = "barrel"

AREA = "Calibration"
TEST = "tests/test_calibration.py"
SOURCE = (
    "Zhang 2000 via cv2.calibrateCamera; Hartley & Zisserman §7.1 (DLT), §6.2.4 (RQ); docs/calibration.md"
)

_PROBE = {
    "render": {"spp": 1, "integrator": "direct"},
    "camera": {
        "model": "pinhole",
        "focal_length_mm": 20.0,
        "sensor": {"width_mm": 1.0, "resolution": [1, 1]},
    },
}


def render_variant(render) -> str:
    """The Mitsuba variant ``render`` renders in (from a 1×1, 1-spp probe render)."""
    return render(_PROBE).variant


def board_corners(render, quick):
    """The board's inner corners, derived from the rectangle (width along +x, height along
    normal × width, a colour change every size/squares), land on the detected corners: the
    object points given to calibrateCamera are the rendered ones."""
    from lenssim.calibration import board_from_scene, detect_corners, generate_poses, order_like
    from lenssim.scene.loader import load_scene

    loaded = load_scene(SCENE, SMALL)
    board = board_from_scene(loaded)
    geom = loaded.geometry()
    pose = generate_poses(board, geom, 1, seed=5)[0]
    data = loaded.scene.model_dump(mode="python", exclude_unset=True)
    data["camera"]["pose"] = {"R": pose["R"].tolist(), "t": pose["t"].tolist()}
    image = render(data).image
    predicted = dataclasses.replace(geom, R=pose["R"], t=pose["t"]).project(
        board.to_world(board.object_points())
    )
    found = detect_corners(image, board.pattern_size)
    records = [
        compare(
            "board: 8 × 6 inner corners of 40 mm squares",
            float(board.pattern_size == (8, 6) and np.allclose(board.square_m, 0.04)),
            tolerance=0.5,
            kind="above",
        ),
        compare(
            "corners found by cv2.findChessboardCorners",
            float(found is not None),
            tolerance=0.5,
            kind="above",
        ),
    ]
    if found is None:
        return records
    found = order_like(found, predicted, board.pattern_size)
    err = np.linalg.norm(found - predicted, axis=1)
    rms = float(np.sqrt(np.mean(err**2)))
    say(f"detected vs projected corners: RMS {rms:.3f} px, max {err.max():.3f} px")
    return [
        compare(
            "detected vs projected corners (RMS)",
            rms,
            tolerance=CORNER_RMS_TOL_PX,
            kind="below",
            unit="px",
            formula="cornerSubPix vs K[R|t]X of the board's corners",
        ),
        compare(
            "detected vs projected corners (max)",
            float(err.max()),
            tolerance=CORNER_MAX_TOL_PX,
            kind="below",
            unit="px",
        ),
        *records,
    ]


def recovers_the_camera(render, quick, *, k1):
    """cv2.calibrateCamera on 16 rendered views returns the K and k1 that rendered them."""
    from lenssim.calibration import calibrate_scene
    from lenssim.scene.loader import load_scene

    loaded = load_scene(SCENE, [*SMALL, f"camera.distortion={{k1: {k1}}}"])
    r = calibrate_scene(loaded, n_views=VIEWS, seed=1, variant=render_variant(render))
    e = r.errors
    used = sum(v["used"] for v in r.views)
    say(
        f"k1={k1:+.2f}: fx {100 * e['fx_rel']:+.3f} %, fy {100 * e['fy_rel']:+.3f} %, "
        f"cx {e['cx_px']:+.3f} px, cy {e['cy_px']:+.3f} px, k1 {r.dist[0]:+.5f} "
        f"(true {k1:+.2f}), RMS {r.rms_px:.4f} px, {used}/{VIEWS} views"
    )
    K, K_true = r.K, r.K_true
    records = [
        compare(f"fx (k1 = {k1:+.2f})", K[0, 0], analytic=K_true[0, 0], tolerance=FOCAL_REL_TOL, unit="px"),
        compare("fy", K[1, 1], analytic=K_true[1, 1], tolerance=FOCAL_REL_TOL, unit="px"),
        compare(
            "cx", K[0, 2], analytic=K_true[0, 2], tolerance=PRINCIPAL_POINT_TOL_PX, kind="abs", unit="px"
        ),
        compare(
            "cy", K[1, 2], analytic=K_true[1, 2], tolerance=PRINCIPAL_POINT_TOL_PX, kind="abs", unit="px"
        ),
    ]
    if k1:
        records.append(
            compare("k1", r.dist[0], analytic=k1, tolerance=K1_REL_TOL, formula="camera.distortion.k1")
        )
    else:
        records.append(
            compare(
                "|k1| without distortion",
                abs(r.dist[0]),
                tolerance=K1_ZERO_TOL,
                kind="below",
                formula="k1 = 0",
            )
        )
    records += [
        compare("RMS reprojection error", r.rms_px, tolerance=RMS_TOL_PX, kind="below", unit="px"),
        compare(
            "worst view's RMS reprojection error",
            max(v["reprojection_rms_px"] for v in r.views),
            tolerance=RMS_TOL_PX,
            kind="below",
            unit="px",
        ),
        compare("views used", used, analytic=VIEWS, tolerance=0.5, kind="abs", formula="all corners found"),
    ]
    return records


def square_grid(render, quick):
    """A 7 × 7 board (6 × 6 corners) has four orderings; the views still agree with the truth."""
    from lenssim.calibration import calibrate_scene
    from lenssim.scene.loader import load_scene

    loaded = load_scene(
        SCENE,
        [
            *SMALL,
            "objects[0].size=[0.28, 0.28]",
            "objects[0].reflectance={checkerboard: {squares: [7, 7], colors: [0.8, 0.05]}}",
        ],
    )
    r = calibrate_scene(loaded, n_views=6, seed=2, variant=render_variant(render))
    worst = max(v["detected_vs_true_max_px"] for v in r.views if v["used"])
    say(f"square grid: worst detected-vs-true corner {worst:.3f} px, RMS {r.rms_px:.4f} px")
    return [
        compare(
            "worst detected-vs-true corner over 6 views of a 6 × 6 corner grid",
            worst,
            tolerance=CORNER_MAX_TOL_PX,
            kind="below",
            unit="px",
            formula="detected corners, ordered by order_like, vs K[R|t]X",
        )
    ]


# -------------------------------------------------------------------------------------------
# DLT

DLT_K = np.array([[620.0, 3.0, 331.5], [0.0, 600.0, 236.0], [0.0, 0.0, 1.0]])
DLT_EULER = (0.12, -0.25, 0.08)  # α, β, γ of R = Rz(γ)Ry(β)Rx(α), radians
DLT_CENTRE = np.array([-0.6, 0.35, -0.9])
K_REL_TOL = 0.005  # the 0.5 %, for each of fx, fy, cx, cy (skew: 0.5 % of fx)
ROTATION_TOL_DEG = 0.1  # the issue's
CENTRE_REL_TOL = 0.005  # the issue's: of the centre's distance from the points
SPHERE_RADIUS_M = 0.01


def dlt_scene():
    """14 emissive spheres at the corners, edge midpoints and centre of a box, 2.2–3.8 m away."""
    R = geometry.rotation_from_euler(*DLT_EULER)
    t = -R @ DLT_CENTRE
    cam = np.array(
        [[x, y, z] for x in (-0.5, 0.5) for y in (-0.35, 0.35) for z in (2.2, 3.8)]
        + [[0, 0, 3.0], [0.5, 0, 3.0], [-0.5, 0, 3.0], [0, 0.35, 3.0], [0, -0.35, 3.0], [0.25, -0.2, 2.6]]
    )
    world = (cam - t) @ R  # X_w = Rᵀ (X_c − t)
    data = {
        "render": {"spp": 128, "seed": 4, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 6.4, "resolution": [640, 480]},
            "intrinsics": {"fx": 620.0, "fy": 600.0, "cx": 331.5, "cy": 236.0, "skew": 3.0},
            "pose": {"R": R.tolist(), "t": t.tolist()},
            "radiometry": "radiance",
        },
        "objects": [
            {"type": "sphere", "center": p.tolist(), "radius": SPHERE_RADIUS_M, "emission": 1.0}
            for p in world
        ],
    }
    return world, R, t, data


def dlt_from_rendered_points(render, quick):
    """M from the normalised DLT on 14 measured centroids, RQ-decomposed: K, R, C of the camera."""
    from lenssim.calibration import decompose_projection_matrix, projection_matrix_dlt

    world, R, t, data = dlt_scene()
    res = render(data)
    geom = res.geometry
    uv = blob_centroids(res.image, geom.project(world), window_px=8)
    M = projection_matrix_dlt(world, uv)
    K, R_est, t_est = decompose_projection_matrix(M)
    C_est = -R_est.T @ t_est
    rot_err = geometry.rotation_angle_deg(R, R_est)
    distance = float(np.linalg.norm(world.mean(axis=0) - DLT_CENTRE))
    c_err = float(np.linalg.norm(C_est - DLT_CENTRE)) / distance
    residual = float(np.abs(geom.project(world) - uv).max())
    k_err = np.abs(np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]]) / DLT_K[[0, 1, 0, 1], [0, 1, 2, 2]] - 1)
    say(
        f"DLT: centroid vs projection max {residual:.3f} px; fx, fy, cx, cy errors "
        f"{np.array2string(100 * k_err, precision=3)} %, skew {K[0, 1]:.2f} (true 3), "
        f"rotation {rot_err:.4f} deg, centre {100 * c_err:.3f} % of {distance:.2f} m"
    )
    records = [
        compare(f"DLT {name}", K[i, j], analytic=DLT_K[i, j], tolerance=K_REL_TOL, unit="px")
        for name, (i, j) in (("fx", (0, 0)), ("fy", (1, 1)), ("cx", (0, 2)), ("cy", (1, 2)))
    ]
    records += [
        compare(
            "DLT skew (± 0.5 % of fx)",
            K[0, 1],
            analytic=DLT_K[0, 1],
            tolerance=K_REL_TOL * DLT_K[0, 0],
            kind="abs",
            unit="px",
        ),
        compare("DLT rotation error", rot_err, tolerance=ROTATION_TOL_DEG, kind="below", unit="°"),
        compare(
            f"DLT camera centre error / its distance ({distance:.2f} m)",
            c_err,
            tolerance=CENTRE_REL_TOL,
            kind="below",
            formula="C = −Rᵀt",
        ),
        compare(
            "det R > 0, fx > 0, fy > 0",
            float(np.linalg.det(R_est) > 0 and K[0, 0] > 0 and K[1, 1] > 0),
            tolerance=0.5,
            kind="above",
        ),
        compare(
            "the scene's K is the K the DLT is compared with",
            float(np.abs(geom.K - DLT_K).max()),
            tolerance=1e-8,
            kind="below",
            unit="px",
        ),
    ]
    return records


add(
    Check(
        name="calibration.board-corners",
        area=AREA,
        quantity="detected checkerboard corners of a rendered view vs their projections",
        formula="cv2.findChessboardCorners + cornerSubPix vs K[R|t]X",
        source=SOURCE,
        tolerance="RMS < 0.15 px, max < 0.35 px (measured 0.06–0.09 px RMS per view at 16 spp)",
        test=TEST,
        fn=board_corners,
    )
)
for _case, _k1 in K1_CASES.items():
    add(
        Check(
            name=f"calibration.round-trip[{_case}]",
            area=AREA,
            quantity=f"cv2.calibrateCamera on 16 rendered views (k1 = {_k1:+.2f}) recovers K and k1",
            formula="estimated vs the rendering camera's K and k1; RMS reprojection error",
            source=SOURCE,
            tolerance="fx, fy 0.5 %, cx, cy 2 px, k1 5 % (|k1| < 0.01 without), RMS < 0.2 px (the issue's); "
            "~750 corners at ~0.1 px constrain f to ~0.05 %",
            test=TEST,
            fn=partial(recovers_the_camera, k1=_k1),
            quick=(
                "same settings as the full run"
                if _case == QUICK_CASE
                else f"full run only (16 renders, ~3 s on 2 cores); --quick runs the {QUICK_CASE} "
                "round trip, the scene's own camera"
            ),
            full_only=_case != QUICK_CASE,
        )
    )
add(
    Check(
        name="calibration.square-grid",
        area=AREA,
        quantity="a 6 × 6 corner grid (four orderings) is ordered like the truth",
        formula="order_like vs K[R|t]X",
        source=SOURCE,
        tolerance="worst corner < 0.35 px",
        test=TEST,
        fn=square_grid,
    )
)
add(
    Check(
        name="calibration.dlt",
        area=AREA,
        quantity="DLT + RQ on 14 rendered sphere centroids recovers K, R and the camera centre",
        formula="normalised DLT of M, M = K[R|t] by RQ",
        source=SOURCE,
        tolerance="K 0.5 %, rotation 0.1°, centre 0.5 % of its distance (the issue's); centroids ≤ 0.02 px",
        test=TEST,
        fn=dlt_from_rendered_points,
    )
)
