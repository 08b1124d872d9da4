"""OpenCV's fisheye (equidistant) model, checked against ``cv2.fisheye.projectPoints``.

θ_d = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸), (u, v) = K·θ_d·(cos φ, sin φ); the camera inverts θ_d
per film sample by Newton's method (docs/physics.md, Fisheye).

Tolerance: 0.2 px (the issue's). A sphere of angular radius ρ images as a near-ellipse; its
centroid moves from the projected centre by the mapping's second-order term, of order
f·|θ_d''|·ρ²/8 plus the tangential stretch (θ_d/sin θ − θ_d')·ρ²/(8 θ) ≤ 0.01 px for ρ = 0.02 and
f = 95 px; Monte Carlo noise at 64 spp ≈ 0.05 px (as in test_distortion.py).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from lenssim.optics import analytic
from lenssim.validation.measure import blob_centroids

TOLERANCE_PX = 0.2
W, H = 320, 320
FX, FY, CX, CY = 95.0, 93.5, 161.2, 158.4
K4 = (0.03, -0.012, 0.002, -0.0004)
DISTANCE_M = 2.0
RADIUS_M = 0.04  # ρ = 0.02 rad, ~2 px
FIELD_ANGLES_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 70.0, 80.0)


def K() -> np.ndarray:
    return np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]])


def pose():
    rvec = np.array([0.1, 0.2, -0.15])
    R, _ = cv2.Rodrigues(rvec)
    return rvec, R, np.array([0.1, 0.05, -0.2])


def world_points() -> np.ndarray:
    """Points at field angles 0–80° and azimuths spread around the circle, 2 m from the centre."""
    pts = []
    for i, a in enumerate(FIELD_ANGLES_DEG):
        for j in range(1 if a == 0 else 3):
            phi = np.radians(37.0 * i + 120.0 * j)
            th = np.radians(a)
            pts.append(
                DISTANCE_M * np.array([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)])
            )
    _, R, t = pose()
    return (np.array(pts) - t) @ R


def fisheye_scene(radiometry: str = "radiance") -> dict:
    _, R, t = pose()
    return {
        "name": "fisheye",
        "render": {"spp": 64, "seed": 7, "integrator": "direct"},
        "camera": {
            "model": "fisheye",
            "sensor": {"width_mm": 6.4, "resolution": [W, H]},
            "intrinsics": {"fx": FX, "fy": FY, "cx": CX, "cy": CY},
            "fisheye": dict(zip(("k1", "k2", "k3", "k4"), K4, strict=True)),
            "pose": {"R": R.tolist(), "t": t.tolist()},
            "radiometry": radiometry,
        },
        "objects": [
            {"type": "sphere", "center": p.tolist(), "radius": RADIUS_M, "emission": 1.0}
            for p in world_points()
        ],
    }


def cv2_fisheye(world: np.ndarray) -> np.ndarray:
    rvec, _, t = pose()
    uv, _ = cv2.fisheye.projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), np.array(K4))
    return uv.reshape(-1, 2)


@functools.cache
def _render(render_scene):
    return render_scene(fisheye_scene())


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
    res = _render(render_scene)
    world = world_points()
    expected = cv2_fisheye(world)
    assert np.all((expected > 8) & (expected < [W - 9, H - 9])), "points must be in view"
    measured = blob_centroids(res.image, expected, window_px=7)
    err = np.hypot(*(measured - expected).T)
    print(
        f"fisheye: centroid − cv2.fisheye.projectPoints at {len(err)} points, field angles up to "
        f"{max(FIELD_ANGLES_DEG):g}°: max {err.max():.4f} px, mean {err.mean():.4f} px"
    )
    assert err.max() < TOLERANCE_PX
    # The check can fail: the equidistant model without the k's is off by pixels at 80°.
    ideal, _ = cv2.fisheye.projectPoints(world.reshape(-1, 1, 3), *pose()[::2], K(), np.zeros(4))
    assert np.hypot(*(measured - ideal.reshape(-1, 2)).T).max() > 5 * TOLERANCE_PX


def test_fisheye_irradiance_follows_the_mapping(render_scene):
    """Under a uniform sky of radiance 1 the irradiance image is
    E/E(0) = cos θ sin θ / (θ_d θ_d') (analytic.fisheye_relative_irradiance), black beyond 90°."""
    scene = fisheye_scene("irradiance")
    scene["objects"] = []
    scene["lights"] = [{"type": "constant", "radiance": 1.0}]
    scene["camera"]["sensor"]["resolution"] = [64, 64]
    scene["camera"]["intrinsics"] = {"fx": 17.0, "fy": 17.0, "cx": 31.5, "cy": 31.5}
    scene["render"]["spp"] = 4
    spp = scene["render"]["spp"] = 16
    img = render_scene(scene).image[..., 1]
    # The formula averaged over each pixel (8×8 sub-samples), and its spread within the pixel,
    # which sets the Monte Carlo noise of a pixel: σ = std / √spp.
    sub = (np.arange(8) + 0.5) / 8 - 0.5
    v, u = np.mgrid[0:64, 0:64]
    uu = u[..., None, None] + sub[None, None, None, :]
    vv = v[..., None, None] + sub[None, None, :, None]
    theta_d = np.hypot(uu - 31.5, vv - 31.5) / 17.0
    circle = analytic.fisheye_distort_angle(np.pi / 2, K4)  # the image circle, θ = 90°
    theta = analytic.fisheye_undistort_angle(np.minimum(theta_d, circle), K4)
    e_sub = np.where(theta_d <= circle, analytic.fisheye_relative_irradiance(theta, K4), 0.0)
    expected, sigma = e_sub.mean(axis=(2, 3)), e_sub.std(axis=(2, 3)) / np.sqrt(spp)
    z = np.abs(img - expected) / np.maximum(sigma, 1e-4)
    print(f"fisheye relative irradiance: max |render − formula| / σ = {z.max():.2f} over {z.size} px")
    assert z.max() < 5.0  # 5σ over 4096 pixels
    theta_d = np.hypot(u - 31.5, v - 31.5) / 17.0
    assert np.all(img[theta_d > circle + 1.0 / 17.0] == 0)
