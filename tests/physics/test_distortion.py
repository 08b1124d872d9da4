"""Brown–Conrady lens distortion, checked against OpenCV's ``cv2.projectPoints``.

The render checks (sphere centroids vs ``cv2.projectPoints`` within 0.15 px for barrel and
pincushion and the same centroids missing the undistorted and the k1 × 1.1 projections; the
sagitta of straight lines; the thin lens with distortion; the irradiance under a uniform sky,
cos⁴θ/J within 0.3 % per block) and the derivations of their tolerances are defined once, in
``lenssim/validation/registry/distortion.py``, and run both here and by ``lenssim validate``;
these tests assert that every record passed and print what was measured (``pytest -s``).

The inverse iteration and ``CameraGeometry.project`` involve no render and stay here: the inverse
reaches :data:`~lenssim.optics.analytic.UNDISTORT_TOLERANCE_PX` (1e-6 px in float64; the plugin
computes in float32, whose rounding of normalised coordinates is ~1e-7 × f ≈ 3e-5 px).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.distortion import (
    COEFFS,
    CX,
    CY,
    FX,
    FY,
    SAGITTA_TOLERANCE_PX,
    TOLERANCE_PX,
    H,
    K,
    W,
    cv_dist,
    distortion_scene,
    pose,
    target_points,
)


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_inverse_iteration_reaches_its_tolerance_over_the_frame(name):
    """distort(undistort(x_d)) = x_d to 1e-6 px at every film point, corners included."""
    c = tuple(cv_dist(COEFFS[name]))
    u, v = np.meshgrid(np.linspace(-0.5, W - 0.5, 81), np.linspace(-0.5, H - 0.5, 61))
    xd, yd = (u - CX) / FX, (v - CY) / FY
    xn, yn = analytic.undistort_brown_conrady(xd, yd, c)
    xr, yr = analytic.distort_brown_conrady(xn, yn, c)
    residual = np.hypot((xr - xd) * FX, (yr - yd) * FY).max()
    # OpenCV's own inverse (5 iterations by default; given 50 here) lands on the same points.
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT, 50, 0.0)
    cv_xy = cv2.undistortPoints(pts, K(), cv_dist(COEFFS[name]), None, None, None, crit).reshape(-1, 2)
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
    expected, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), cv_dist(COEFFS[name]))
    assert np.allclose(geom.project(world), expected.reshape(-1, 2), atol=1e-9)


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_rendered_centroids_match_cv2_projectPoints_and_an_error_would_be_seen(render_scene, name):
    result = run_check(f"distortion.centroids[{name}]", render_scene)
    assert result.records[0].tolerance == TOLERANCE_PX
    # The check can fail: the undistorted projection and k1 off by 10 % miss by > 2 × 0.15 px.
    assert [r.tolerance for r in result.records[2:]] == [2 * TOLERANCE_PX] * 2
    assert_passed(result)


@pytest.mark.parametrize("name", sorted(COEFFS))
def test_straight_lines_bend_as_the_model_predicts(render_scene, name):
    result = run_check(f"distortion.line-sagitta[{name}]", render_scene)
    assert len(result.records) == 8
    assert {r.tolerance for r in result.records[::2]} == {SAGITTA_TOLERANCE_PX}
    assert_passed(result)


def test_thin_lens_with_distortion_matches_cv2_projectPoints(render_scene):
    result = run_check("distortion.thin-lens[barrel]", render_scene)
    assert result.records[0].tolerance == TOLERANCE_PX
    assert_passed(result)


@pytest.mark.parametrize("name", ["barrel", "pincushion"])
def test_irradiance_under_a_uniform_sky_follows_the_area_change_of_the_distortion(render_scene, name):
    result = run_check(f"distortion.sky-irradiance[{name}]", render_scene)
    assert [r.tolerance for r in result.records] == [3e-3, 0.05]
    assert_passed(result)
