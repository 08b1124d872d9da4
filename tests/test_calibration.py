"""The calibration round trip (Zhang's method through OpenCV) and the DLT on rendered images.

docs/calibration.md states the methods. The truth is the camera that rendered the views: its K
(``CameraGeometry.K``) and its Brown–Conrady distortion (``camera.distortion``).

Tolerances are the issue's: fx, fy within 0.5 %, cx, cy within 2 px, k1 within 5 %, RMS
reprojection error below 0.2 px; for the DLT, K within 0.5 %, rotation within 0.1°, camera centre
within 0.5 % of its distance. Their reason: an image corner is located to about 0.1 px (the
antialiased edges of a 16-spp render, measured here at 0.06–0.09 px RMS against the true
projection), and with ~750 corners over 16 views that constrains f to ~0.05 % and the principal
point to ~0.3 px, an order below the tolerances; the DLT's 14 sphere centroids carry the
≤ 0.02 px errors bounded in tests/physics/test_projection.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from lenssim import geometry
from lenssim.calibration import (
    board_from_scene,
    calibrate_scene,
    decompose_projection_matrix,
    detect_corners,
    generate_poses,
    order_like,
    projection_matrix_dlt,
    render_view,
)
from lenssim.scene.loader import load_scene, scene_from_data
from lenssim.validation.measure import blob_centroids

SCENE = str(Path(__file__).resolve().parents[1] / "scenes" / "calibration_checkerboard.yaml")
SMALL = [
    "camera.sensor.resolution=[480, 360]",
    "camera.intrinsics={fx: 450.0, fy: 450.0, cx: 243.0, cy: 177.5}",
]
VIEWS = 16

FOCAL_REL_TOL = 0.005  # the 0.5 %
PRINCIPAL_POINT_TOL_PX = 2.0  # the issue's
K1_REL_TOL = 0.05  # the 5 %
RMS_TOL_PX = 0.2  # the issue's
# One corner's detection error: cornerSubPix on a 16-spp box-filtered render. Measured 0.06–0.09 px
# RMS per view, at most 0.2 px; the bound leaves room for other seeds.
CORNER_RMS_TOL_PX = 0.15
CORNER_MAX_TOL_PX = 0.35


def test_board_corners_are_where_the_camera_projects_them(variant):
    """The board's inner corners, derived from the rectangle (width along +x, height along
    normal × width, a colour change every size/squares), land on the detected corners: the
    object points given to calibrateCamera are the rendered ones."""
    loaded = load_scene(SCENE, SMALL)
    board = board_from_scene(loaded)
    geom = loaded.geometry()
    assert board.pattern_size == (8, 6) and np.allclose(board.square_m, 0.04)
    pose = generate_poses(board, geom, 1, seed=5)[0]
    image = render_view(loaded, pose["R"], pose["t"], variant)
    import dataclasses

    predicted = dataclasses.replace(geom, R=pose["R"], t=pose["t"]).project(
        board.to_world(board.object_points())
    )
    found = detect_corners(image, board.pattern_size)
    assert found is not None
    found = order_like(found, predicted, board.pattern_size)
    err = np.linalg.norm(found - predicted, axis=1)
    print(f"detected vs projected corners: RMS {np.sqrt(np.mean(err**2)):.3f} px, max {err.max():.3f} px")
    assert np.sqrt(np.mean(err**2)) < CORNER_RMS_TOL_PX
    assert err.max() < CORNER_MAX_TOL_PX


@pytest.mark.parametrize("k1", [0.0, -0.15, 0.12], ids=["no-distortion", "barrel", "pincushion"])
def test_calibration_recovers_the_rendering_camera(variant, k1):
    """cv2.calibrateCamera on 16 rendered views returns the K and k1 that rendered them."""
    loaded = load_scene(SCENE, [*SMALL, f"camera.distortion={{k1: {k1}}}"])
    r = calibrate_scene(loaded, n_views=VIEWS, seed=1, variant=variant)
    e = r.errors
    used = sum(v["used"] for v in r.views)
    print(
        f"k1={k1:+.2f}: fx {100 * e['fx_rel']:+.3f} %, fy {100 * e['fy_rel']:+.3f} %, "
        f"cx {e['cx_px']:+.3f} px, cy {e['cy_px']:+.3f} px, k1 {r.dist[0]:+.5f} "
        f"(true {k1:+.2f}), RMS {r.rms_px:.4f} px, {used}/{VIEWS} views"
    )
    assert used == VIEWS
    assert abs(e["fx_rel"]) < FOCAL_REL_TOL and abs(e["fy_rel"]) < FOCAL_REL_TOL
    assert abs(e["cx_px"]) < PRINCIPAL_POINT_TOL_PX and abs(e["cy_px"]) < PRINCIPAL_POINT_TOL_PX
    if k1:
        assert abs(e["k1_rel"]) < K1_REL_TOL
    else:  # no distortion: the estimate's own k1 stays at the size a 0.1 px corner error allows
        assert abs(r.dist[0]) < 0.01
    assert r.rms_px < RMS_TOL_PX
    assert all(v["reprojection_rms_px"] < RMS_TOL_PX for v in r.views)


def test_calibration_with_a_square_corner_grid_resolves_the_quarter_turns(variant):
    """A 7 × 7 board (6 × 6 corners) has four orderings; the views still agree with the truth."""
    loaded = load_scene(
        SCENE,
        [
            *SMALL,
            "objects[0].size=[0.28, 0.28]",
            "objects[0].reflectance={checkerboard: {squares: [7, 7], colors: [0.8, 0.05]}}",
        ],
    )
    r = calibrate_scene(loaded, n_views=6, seed=2, variant=variant)
    worst = max(v["detected_vs_true_max_px"] for v in r.views if v["used"])
    print(f"square grid: worst detected-vs-true corner {worst:.3f} px, RMS {r.rms_px:.4f} px")
    assert worst < CORNER_MAX_TOL_PX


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


def test_dlt_recovers_K_R_and_the_centre_from_rendered_points(render_scene):
    """M from the normalised DLT on 14 measured centroids, RQ-decomposed: K, R, C of the camera."""
    world, R, t, data = dlt_scene()
    geom = scene_from_data(data).geometry()
    assert np.allclose(geom.K, DLT_K)
    image = render_scene(data).image
    uv = blob_centroids(image, geom.project(world), window_px=8)
    M = projection_matrix_dlt(world, uv)
    K, R_est, t_est = decompose_projection_matrix(M)
    C_est = -R_est.T @ t_est
    k_err = np.abs(np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]]) / DLT_K[[0, 1, 0, 1], [0, 1, 2, 2]] - 1)
    skew_err = abs(K[0, 1] - DLT_K[0, 1]) / DLT_K[0, 0]
    rot_err = geometry.rotation_angle_deg(R, R_est)
    distance = np.linalg.norm(world.mean(axis=0) - DLT_CENTRE)
    c_err = np.linalg.norm(C_est - DLT_CENTRE) / distance
    residual = np.abs(geom.project(world) - uv).max()
    print(
        f"DLT: centroid vs projection max {residual:.3f} px; fx, fy, cx, cy errors "
        f"{np.array2string(100 * k_err, precision=3)} %, skew {K[0, 1]:.2f} (true 3), "
        f"rotation {rot_err:.4f} deg, centre {100 * c_err:.3f} % of {distance:.2f} m"
    )
    assert np.all(k_err < K_REL_TOL) and skew_err < K_REL_TOL
    assert rot_err < ROTATION_TOL_DEG
    assert c_err < CENTRE_REL_TOL
    assert np.linalg.det(R_est) > 0 and K[0, 0] > 0 and K[1, 1] > 0


def test_dlt_is_exact_without_noise_and_degrades_gracefully_with_it():
    """Noise-free points give M exactly; 0.1 px noise keeps K within 0.5 % (numpy only)."""
    world, R, t, _ = dlt_scene()
    P = DLT_K @ np.c_[R, t]
    x = np.c_[world, np.ones(len(world))] @ P.T
    uv = x[:, :2] / x[:, 2:]
    K, R_est, t_est = decompose_projection_matrix(projection_matrix_dlt(world, uv))
    assert np.allclose(K, DLT_K, rtol=1e-9) and np.allclose(R_est, R, atol=1e-9)
    assert np.allclose(t_est, t, atol=1e-9)
    rng = np.random.default_rng(0)
    K_n, _, _ = decompose_projection_matrix(projection_matrix_dlt(world, uv + rng.normal(0, 0.1, uv.shape)))
    assert np.all(np.abs(np.diag(K_n)[:2] / np.diag(DLT_K)[:2] - 1) < K_REL_TOL)


def test_dlt_needs_six_points():
    world, *_ = dlt_scene()
    with pytest.raises(ValueError, match="N ≥ 6"):
        projection_matrix_dlt(world[:5], np.zeros((5, 2)))


# -------------------------------------------------------------------------------------------
# The command


def test_calibrate_command_writes_calibration_json_and_the_corner_figure(tmp_path, capsys, variant):
    from lenssim.cli import main

    out = tmp_path / "calib"
    argv = ["calibrate", SCENE, "-o", str(out), "--views", "4", "--variant", variant]
    for o in SMALL:
        argv += ["--set", o]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "RMS reprojection" in text and "k1" in text
    record = json.loads((out / "calibration.json").read_text())
    assert record["views_used"] == 4 and len(record["views"]) == 4
    assert record["true"]["distortion"]["k1"] == -0.15
    assert set(record["errors"]) >= {"fx_rel", "fy_rel", "cx_px", "cy_px", "k1_rel"}
    png = cv2.imread(str(out / "corners.png"))
    assert png is not None and png.shape[2] == 3


@pytest.mark.parametrize(
    "args,words",
    [
        (["--views", "2"], "--views: got 2"),
        (["--tilt-deg", "50", "20"], "--tilt-deg"),
        (["--distance-m", "0", "1"], "--distance-m"),
        (["--distance-m", "1", "inf"], "--distance-m: got 1 inf"),
        (["--distance-m", "nan", "1"], "--distance-m: got nan 1"),
        (["--views", "10000"], "--views: got 10000; expected at most 200"),
        (["--set", "objects[0].reflectance=0.5"], "no rectangle with a checkerboard"),
    ],
)
def test_calibrate_refuses_bad_input_in_one_line(tmp_path, capsys, args, words):
    from lenssim.cli import main

    out = tmp_path / "calib"
    assert main(["calibrate", SCENE, "-o", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err
    assert not out.exists()


def test_calibrate_without_opencv_says_so_in_one_line(tmp_path, capsys, monkeypatch):
    import sys

    from lenssim.cli import main

    monkeypatch.setitem(sys.modules, "cv2", None)  # import cv2 raises ImportError
    assert main(["calibrate", SCENE, "-o", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs OpenCV" in err and "opencv-python-headless" in err and "\n" not in err


def test_calibrate_refuses_a_fisheye_camera(tmp_path, capsys):
    from lenssim.cli import main

    fisheye = (
        "camera={model: fisheye, sensor: {width_mm: 6.4, resolution: [64, 48]}, "
        "intrinsics: {fx: 20.0, fy: 20.0, cx: 31.5, cy: 23.5}}"
    )
    code = main(["calibrate", SCENE, "-o", str(tmp_path / "c"), "--set", fisheye])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "pinhole or thin_lens" in err and "\n" not in err, err


def test_poses_are_seeded_and_within_the_stated_ranges():
    """generate_poses: same seed, same poses; tilt and distance inside their ranges; the board
    (through the camera's distortion) inside the frame; the camera on the board's lit side."""
    loaded = load_scene(SCENE, SMALL)
    board, geom = board_from_scene(loaded), loaded.geometry()
    a = generate_poses(board, geom, 12, tilt_deg=(20, 40), distance_m=(0.5, 0.7), seed=3)
    b = generate_poses(board, geom, 12, tilt_deg=(20, 40), distance_m=(0.5, 0.7), seed=3)
    assert all(
        np.array_equal(p["R"], q["R"]) and np.array_equal(p["t"], q["t"]) for p, q in zip(a, b, strict=True)
    )
    import dataclasses

    W, H = geom.resolution
    normal = board.frame[:, 2]
    for p in a:
        assert 20 <= p["tilt_deg"] <= 40 and 0.5 <= p["distance_m"] <= 0.7
        centre = -p["R"].T @ p["t"]
        assert (centre - board.center_m) @ normal > 0  # in front of the reflecting side
        uv = dataclasses.replace(geom, R=p["R"], t=p["t"]).project(board.outline_world())
        assert np.all((uv >= 0) & (uv <= [W - 1, H - 1]))
    c = generate_poses(board, geom, 12, tilt_deg=(20, 40), distance_m=(0.5, 0.7), seed=4)
    assert not np.array_equal(a[0]["R"], c[0]["R"])
