"""The projection formulas of lenssim.optics.analytic against OpenCV and against finite differences."""

from __future__ import annotations

import cv2
import numpy as np

from lenssim.optics import analytic

K = np.array([[812.0, 0.0, 333.1], [0.0, 790.5, 241.7], [0.0, 0.0, 1.0]])


def _points(rng, n=200, spread=0.6):
    z = rng.uniform(1.0, 5.0, n)
    return np.column_stack([rng.uniform(-spread, spread, (n, 2)) * z[:, None], z])


def test_brown_conrady_is_cv2_projectPoints_with_the_rational_model():
    rng = np.random.default_rng(1)
    pts = _points(rng)
    d = np.array([-0.21, 0.05, 0.0012, -0.0021, -0.004, 0.03, 0.008, -0.002])
    expected, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, d)
    assert np.allclose(analytic.project_brown_conrady(pts, K, d), expected.reshape(-1, 2), atol=1e-9)


def test_fisheye_is_cv2_fisheye_projectPoints():
    rng = np.random.default_rng(2)
    pts = _points(rng, spread=3.0)  # field angles up to ~77°
    k = np.array([0.04, -0.011, 0.003, -0.0005])
    expected, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, k)
    assert np.allclose(analytic.project_fisheye(pts, K, k), expected.reshape(-1, 2), atol=1e-9)


def test_radial_slope_is_the_derivative_of_the_radial_map():
    c = (-0.21, 0.05, 0.0, 0.0, -0.004, 0.03, 0.008, -0.002)
    r = np.linspace(0.01, 0.9, 50)
    h = 1e-6
    f = lambda r: analytic.distort_brown_conrady(r, 0.0 * r, c)[0]  # noqa: E731
    assert np.allclose(analytic.radial_distortion_slope(r, c), (f(r + h) - f(r - h)) / (2 * h), atol=1e-7)


def test_fisheye_irradiance_is_the_solid_angle_per_film_area_times_cos():
    """E/E(0) = cos θ · dω/dA normalised on axis, dω/dA from finite differences of the mapping."""
    k = (0.04, -0.011, 0.003, -0.0005)
    theta = np.linspace(0.05, 1.5, 40)
    h = 1e-6
    td = analytic.fisheye_distort_angle(theta, k)
    dtd = (analytic.fisheye_distort_angle(theta + h, k) - analytic.fisheye_distort_angle(theta - h, k)) / (
        2 * h
    )
    expected = np.cos(theta) * np.sin(theta) / (td * dtd)
    assert np.allclose(analytic.fisheye_relative_irradiance(theta, k), expected, rtol=1e-7)
    # r = tan θ (a pinhole written in the same form) gives the cos⁴ law.
    pinhole = np.cos(theta) * np.sin(theta) / (np.tan(theta) / np.cos(theta) ** 2)
    assert np.allclose(pinhole, np.cos(theta) ** 4)


def test_weak_perspective_equals_perspective_at_the_reference_depth():
    pts = np.array([[0.3, -0.2, 2.5], [-0.4, 0.1, 2.5]])
    persp = analytic.project_brown_conrady(pts, K)
    assert np.allclose(analytic.project_weak_perspective(pts, K, 2.5), persp, atol=1e-12)


def test_a_fisheye_frame_beyond_its_image_circle_is_accepted_and_reported(tmp_path):
    """fx 4 on a 32 px frame: the circle r = 4·π/2 px lies inside the frame (a circular fisheye
    image; docs/scene-format.md: film beyond it gets no light). fov stays 180°, and the record
    says how far the frame reaches (θ_d = 4 at the edge midpoints, 5 at the corner)."""
    from lenssim.io.outputs import camera_record
    from lenssim.scene.loader import load_scene

    scene = tmp_path / "fish.yaml"
    scene.write_text(
        "name: fish\ncamera:\n  model: fisheye\n  sensor: {width_mm: 6.4, resolution: [32, 24]}\n"
        "  intrinsics: {fx: 4.0, fy: 4.0, cx: 15.5, cy: 11.5}\nobjects: []\nlights: []\n"
    )
    record = camera_record(load_scene(scene).geometry())
    assert np.allclose([record["fov_deg"]["x"], record["fov_deg"]["y"]], 180.0)
    circle = record["fisheye_image_circle"]
    assert np.allclose(circle["radius_px"], 2 * np.pi)
    assert np.allclose(circle["theta_d_edge_rad"], [4.0, 3.0]) and np.isclose(
        circle["theta_d_corner_rad"], 5.0
    )
    assert circle["frame_beyond_circle"] is True
