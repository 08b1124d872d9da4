"""The calibration round trip (Zhang's method through OpenCV) and the DLT on rendered images.

docs/calibration.md states the methods. The render checks (detected corners vs their
projections; cv2.calibrateCamera on 16 rendered views recovering fx, fy within 0.5 %, cx, cy
within 2 px, k1 within 5 %, RMS reprojection below 0.2 px, without distortion, barrel and
pincushion; the square grid's orderings; the DLT + RQ on rendered centroids recovering K within
0.5 %, R within 0.1°, the centre within 0.5 %) and the derivations of their tolerances are
defined once, in ``lenssim/validation/registry/calibration.py``, and run both here and by
``lenssim validate``; these tests assert that every record passed and print what was measured
(``pytest -s``). The noise-free DLT, the command and its bad-input handling stay here.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from lenssim.calibration import (
    board_from_scene,
    decompose_projection_matrix,
    generate_poses,
    projection_matrix_dlt,
)
from lenssim.scene.loader import load_scene
from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.calibration import (
    CORNER_MAX_TOL_PX,
    CORNER_RMS_TOL_PX,
    DLT_K,
    FOCAL_REL_TOL,
    K1_CASES,
    K1_REL_TOL,
    K1_ZERO_TOL,
    K_REL_TOL,
    PRINCIPAL_POINT_TOL_PX,
    RMS_TOL_PX,
    ROTATION_TOL_DEG,
    SMALL,
    dlt_scene,
)
from lenssim.validation.registry.calibration import SCENE as _SCENE

SCENE = str(_SCENE)


def test_board_corners_are_where_the_camera_projects_them(render_scene):
    result = run_check("calibration.board-corners", render_scene)
    assert [r.tolerance for r in result.records[:2]] == [CORNER_RMS_TOL_PX, CORNER_MAX_TOL_PX]
    assert_passed(result)


@pytest.mark.parametrize("case", list(K1_CASES))
def test_calibration_recovers_the_rendering_camera(render_scene, case):
    """cv2.calibrateCamera on 16 rendered views returns the K and k1 that rendered them."""
    result = run_check(f"calibration.round-trip[{case}]", render_scene)
    k1_tol = K1_REL_TOL if K1_CASES[case] else K1_ZERO_TOL
    assert [r.tolerance for r in result.records[:7]] == [
        FOCAL_REL_TOL,
        FOCAL_REL_TOL,
        PRINCIPAL_POINT_TOL_PX,
        PRINCIPAL_POINT_TOL_PX,
        k1_tol,
        RMS_TOL_PX,
        RMS_TOL_PX,
    ]
    assert_passed(result)


def test_calibration_with_a_square_corner_grid_resolves_the_quarter_turns(render_scene):
    """A 7 × 7 board (6 × 6 corners) has four orderings; the views still agree with the truth."""
    result = run_check("calibration.square-grid", render_scene)
    assert result.records[0].tolerance == CORNER_MAX_TOL_PX
    assert_passed(result)


# -------------------------------------------------------------------------------------------
# DLT


def test_dlt_recovers_K_R_and_the_centre_from_rendered_points(render_scene):
    """M from the normalised DLT on 14 measured centroids, RQ-decomposed: K, R, C of the camera."""
    result = run_check("calibration.dlt", render_scene)
    assert [r.tolerance for r in result.records[:4]] == [K_REL_TOL] * 4
    assert result.records[5].tolerance == ROTATION_TOL_DEG
    assert_passed(result)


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
