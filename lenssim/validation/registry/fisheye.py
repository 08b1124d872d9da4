"""OpenCV's fisheye (equidistant) model, checked against ``cv2.fisheye.projectPoints``.

θ_d = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸), (u, v) = K·θ_d·(cos φ, sin φ); the camera inverts θ_d
per film sample by Newton's method (docs/physics.md, Fisheye).

Tolerance: 0.2 px (the issue's). A sphere of angular radius ρ images as a near-ellipse; its
centroid moves from the projected centre by the mapping's second-order term, of order
f·|θ_d''|·ρ²/8 plus the tangential stretch (θ_d/sin θ − θ_d')·ρ²/(8 θ) ≤ 0.01 px for ρ = 0.02 and
f = 95 px; Monte Carlo noise at 64 spp ≈ 0.05 px (as in the distortion checks). The equidistant
model without the k's must miss the same centroids by more than 5 × 0.2 px (the check can fail).

Irradiance: under a uniform sky E/E(0) = cos θ sin θ / (θ_d θ_d')
(analytic.fisheye_relative_irradiance), black beyond 90°; every pixel within 5σ of the formula
averaged over the pixel, σ = the formula's spread within the pixel / √spp.

Quick runs keep these settings (one 320×320 render at 64 spp and one 64×64 at 16 spp).
"""

from __future__ import annotations

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.measure import blob_centroids
from lenssim.validation.registry import Check, add, compare, say

TOLERANCE_PX = 0.2
Z_MAX = 5.0
W, H = 320, 320
FX, FY, CX, CY = 95.0, 93.5, 161.2, 158.4
K4 = (0.03, -0.012, 0.002, -0.0004)
DISTANCE_M = 2.0
RADIUS_M = 0.04  # ρ = 0.02 rad, ~2 px
FIELD_ANGLES_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 70.0, 80.0)
AREA = "Fisheye"
TEST = "tests/physics/test_fisheye.py"
SOURCE = "OpenCV cv2.fisheye.projectPoints (equidistant + k1–k4); docs/physics.md (Fisheye)"


def _cv2():
    import cv2

    return cv2


def K() -> np.ndarray:
    return np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]])


def pose():
    rvec = np.array([0.1, 0.2, -0.15])
    R, _ = _cv2().Rodrigues(rvec)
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


def cv2_fisheye(world: np.ndarray, k4=K4) -> np.ndarray:
    rvec, _, t = pose()
    uv, _ = _cv2().fisheye.projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), np.array(k4, dtype=float))
    return uv.reshape(-1, 2)


def centroids_vs_cv2(render, quick):
    res = render(fisheye_scene())
    world = world_points()
    expected = cv2_fisheye(world)
    in_view = bool(np.all((expected > 8) & (expected < [W - 9, H - 9])))
    measured = blob_centroids(res.image, expected, window_px=7)
    err = np.hypot(*(measured - expected).T)
    ideal = float(np.hypot(*(measured - cv2_fisheye(world, np.zeros(4))).T).max())
    say(
        f"fisheye: centroid − cv2.fisheye.projectPoints at {len(err)} points, field angles up to "
        f"{max(FIELD_ANGLES_DEG):g}°: max {err.max():.4f} px, mean {err.mean():.4f} px; "
        f"vs the equidistant model without k's: max {ideal:.2f} px"
    )
    return [
        compare(
            f"max centroid error, {len(err)} spheres at field angles 0–{max(FIELD_ANGLES_DEG):g}°",
            err.max(),
            analytic=0.0,
            tolerance=TOLERANCE_PX,
            kind="abs",
            unit="px",
        ),
        compare("points in view (8 px margin)", float(in_view), tolerance=0.5, kind="above"),
        compare(
            "max centroid error against k1–k4 = 0 (must exceed 5 × tolerance)",
            ideal,
            tolerance=5 * TOLERANCE_PX,
            kind="above",
            unit="px",
            formula="θ_d = θ",
        ),
    ]


IRR_N, IRR_F, IRR_C, IRR_SPP = 64, 17.0, 31.5, 16


def irradiance_scene() -> dict:
    scene = fisheye_scene("irradiance")
    scene["objects"] = []
    scene["lights"] = [{"type": "constant", "radiance": 1.0}]
    scene["camera"]["sensor"]["resolution"] = [IRR_N, IRR_N]
    scene["camera"]["intrinsics"] = {"fx": IRR_F, "fy": IRR_F, "cx": IRR_C, "cy": IRR_C}
    scene["render"]["spp"] = IRR_SPP
    return scene


def irradiance_follows_the_mapping(render, quick):
    """Under a uniform sky of radiance 1 the irradiance image is
    E/E(0) = cos θ sin θ / (θ_d θ_d') (analytic.fisheye_relative_irradiance), black beyond 90°."""
    img = render(irradiance_scene()).image[..., 1]
    # The formula averaged over each pixel (8×8 sub-samples), and its spread within the pixel,
    # which sets the Monte Carlo noise of a pixel: σ = std / √spp.
    sub = (np.arange(8) + 0.5) / 8 - 0.5
    v, u = np.mgrid[0:IRR_N, 0:IRR_N]
    uu = u[..., None, None] + sub[None, None, None, :]
    vv = v[..., None, None] + sub[None, None, :, None]
    theta_d = np.hypot(uu - IRR_C, vv - IRR_C) / IRR_F
    circle = analytic.fisheye_distort_angle(np.pi / 2, K4)  # the image circle, θ = 90°
    theta = analytic.fisheye_undistort_angle(np.minimum(theta_d, circle), K4)
    e_sub = np.where(theta_d <= circle, analytic.fisheye_relative_irradiance(theta, K4), 0.0)
    expected, sigma = e_sub.mean(axis=(2, 3)), e_sub.std(axis=(2, 3)) / np.sqrt(IRR_SPP)
    z = np.abs(img - expected) / np.maximum(sigma, 1e-4)
    say(f"fisheye relative irradiance: max |render − formula| / σ = {z.max():.2f} over {z.size} px")
    theta_d = np.hypot(u - IRR_C, v - IRR_C) / IRR_F
    outside = img[theta_d > circle + 1.0 / IRR_F]
    return [
        compare(
            f"max |render − formula| / σ over {z.size} px",
            float(z.max()),
            tolerance=Z_MAX,
            kind="below",
        ),
        compare(
            "max pixel beyond the image circle (θ > 90°) (must be 0)",
            float(np.abs(outside).max()),
            analytic=0.0,
            tolerance=1e-300,
            kind="abs",
            formula="E = 0 for θ > 90°",
        ),
    ]


add(
    Check(
        name="fisheye.centroids",
        area=AREA,
        quantity="sphere centroids at field angles 0–80°, equidistant fisheye with k1–k4",
        formula="cv2.fisheye.projectPoints",
        source=SOURCE,
        tolerance="0.2 px (the issue's): second-order blob offset ≤ 0.01 px, centroid σ ≈ 0.05 px at "
        "64 spp; k1–k4 = 0 must miss by > 1 px",
        test=TEST,
        fn=centroids_vs_cv2,
    )
)
add(
    Check(
        name="fisheye.irradiance",
        area=AREA,
        quantity="relative irradiance of a fisheye under a uniform sky",
        formula="E/E(0) = cos θ sin θ / (θ_d θ_d′), 0 beyond θ = 90°",
        source="docs/physics.md (Fisheye); analytic.fisheye_relative_irradiance",
        tolerance="5σ per pixel over 4096 px, σ = the formula's spread within the pixel / √16",
        test=TEST,
        fn=irradiance_follows_the_mapping,
    )
)
