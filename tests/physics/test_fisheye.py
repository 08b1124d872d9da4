"""OpenCV's fisheye (equidistant) model, checked against ``cv2.fisheye.projectPoints``.

The render checks (centroids within 0.2 px of ``cv2.fisheye.projectPoints`` up to 80° and more
than 1 px from the model without k's; the irradiance under a uniform sky within 5σ per pixel of
cos θ sin θ / (θ_d θ_d'), black beyond 90°) and the derivations of their tolerances are defined
once, in ``lenssim/validation/registry/fisheye.py``, and run both here and by ``lenssim
validate``; these tests assert that every record passed and print what was measured
(``pytest -s``). The projection and the Newton inverse involve no render and stay here.
"""

from __future__ import annotations

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.fisheye import FX, K4, TOLERANCE_PX, cv2_fisheye, fisheye_scene, world_points


def test_geometry_project_is_cv2_fisheye_projectPoints():
    from lenssim.camera.geometry import geometry_from_scene
    from lenssim.scene.schema import Scene

    geom = geometry_from_scene(Scene.model_validate(fisheye_scene()).camera)
    world = world_points()
    assert np.allclose(geom.project(world), cv2_fisheye(world), atol=1e-9)


def test_newton_inverse_recovers_the_field_angle_to_90_degrees():
    theta = np.linspace(0.0, np.pi / 2, 1001)
    back = analytic.fisheye_undistort_angle(analytic.fisheye_distort_angle(theta, K4), K4)
    err_px = np.abs(back - theta).max() * FX
    print(f"fisheye Newton inverse over 0–90°: max error {err_px:.2e} px-equivalent")
    assert err_px < analytic.UNDISTORT_TOLERANCE_PX


def test_rendered_centroids_match_cv2_fisheye_up_to_80_degrees(render_scene):
    result = run_check("fisheye.centroids", render_scene)
    assert result.records[0].tolerance == TOLERANCE_PX
    assert result.records[2].tolerance == 5 * TOLERANCE_PX  # the check can fail
    assert_passed(result)


def test_fisheye_irradiance_follows_the_mapping(render_scene):
    result = run_check("fisheye.irradiance", render_scene)
    assert result.records[0].tolerance == 5.0  # 5σ over 4096 pixels
    assert_passed(result)
