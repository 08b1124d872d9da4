"""Brown–Conrady lens distortion, checked against OpenCV's ``cv2.projectPoints``.

The camera renders the distorted image: each film sample is undistorted by the fixed-point
iteration of ``cv2.undistortPoints`` (:func:`lenssim.optics.analytic.undistort_brown_conrady`)
and the ray leaves along the undistorted direction (docs/physics.md, Lens distortion).

Tolerances:

* centroids: 0.15 px (the issue's). The image of a small sphere is not centred on the projected
  centre; to second order the offset is ½·∇²u·σ², σ² = ρ²/4 per axis for a disc of angular
  radius ρ. For u = f·x(1 + k1 r²), ∇²u = 8 f k1 x, so the offset is f·k1·x·ρ² ≤
  300 · 0.25 · 0.6 · 0.0075² ≈ 0.003 px here. Monte Carlo noise at 64 spp: ~30 edge pixels of a
  ~2 px disc, σ ≤ 0.5/√64 each, centroid σ ≈ √30·0.06·2/13 ≈ 0.05 px; 0.15 px is 3σ. The same
  render must miss the undistorted projection and a k1 10 % off by more than 2 × 0.15 px (the
  check can fail).
* line curvature: the sagitta of each rendered line (its deviation from the chord over the fitted
  span) within 0.15 px of the model's, the centroid tolerance; each line must bend by more than
  5 × 0.15 px.
* irradiance under a uniform sky: 0.3 % per 8×8 block (see :func:`sky_irradiance`).

Quick runs keep every case and setting: 64 spp is already the least the centroid σ allows
(at 16 spp σ ≈ 0.1 px would leave under 1.5σ), and the renders are small.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.measure import blob_centroids
from lenssim.validation.registry import Check, add, compare, say

TOLERANCE_PX = 0.15
SAGITTA_TOLERANCE_PX = 0.15
SKY_TOLERANCE = 3e-3
W, H = 320, 240
FX, FY, CX, CY = 300.0, 296.0, 161.7, 118.2
RADIUS_M = 0.018
AREA = "Lens distortion"
TEST = "tests/physics/test_distortion.py"
SOURCE = "OpenCV cv2.projectPoints (Brown–Conrady, rational model); docs/physics.md (Lens distortion)"

#: Barrel (k1 < 0) and pincushion (k1 > 0), with tangential terms and, for pincushion, the
#: rational k4–k6 (OpenCV's CALIB_RATIONAL_MODEL).
COEFFS = {
    "barrel": {"k1": -0.25, "k2": 0.06, "p1": 0.002, "p2": -0.0015, "k3": -0.004},
    "pincushion": {"k1": 0.18, "k2": 0.02, "p1": -0.001, "p2": 0.002, "k3": 0.0, "k4": 0.05, "k5": 0.01},
}


def _cv2():
    import cv2

    return cv2


def cv_dist(c: dict) -> np.ndarray:
    """OpenCV's distortion vector (k1, k2, p1, p2, k3, k4, k5, k6) of a coefficient dict."""
    return np.array([c.get(k, 0.0) for k in analytic.DISTORTION_KEYS])


def K() -> np.ndarray:
    return np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]])


def pose():
    rvec = np.array([0.09, -0.14, 0.06])
    R, _ = _cv2().Rodrigues(rvec)
    return rvec, R, np.array([0.05, -0.03, 0.12])


def target_points(c: dict) -> np.ndarray:
    """World points whose distorted images form a 5 × 3 grid reaching the corners (15 points)."""
    uv = np.array([[u, v] for v in np.linspace(11, H - 12, 3) for u in np.linspace(11, W - 12, 5)])
    xd, yd = (uv[:, 0] - CX) / FX, (uv[:, 1] - CY) / FY
    xn, yn = analytic.undistort_brown_conrady(xd, yd, tuple(cv_dist(c)), iterations=200)
    z = np.linspace(2.0, 3.0, len(uv))
    _, R, t = pose()
    return (np.column_stack([xn * z, yn * z, z]) - t) @ R


def distortion_scene(c: dict, world: np.ndarray) -> dict:
    _, R, t = pose()
    return {
        "name": "distortion",
        "render": {"spp": 64, "seed": 5, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 6.4, "resolution": [W, H]},
            "intrinsics": {"fx": FX, "fy": FY, "cx": CX, "cy": CY},
            "pose": {"R": R.tolist(), "t": t.tolist()},
            "radiometry": "radiance",
            "distortion": c,
        },
        "objects": [
            {"type": "sphere", "center": p.tolist(), "radius": RADIUS_M, "emission": 1.0} for p in world
        ],
    }


def cv2_project(world: np.ndarray, dist) -> np.ndarray:
    rvec, _, t = pose()
    uv, _ = _cv2().projectPoints(world.reshape(-1, 1, 3), rvec, t, K(), np.asarray(dist, dtype=float))
    return uv.reshape(-1, 2)


def centroids_vs_cv2(render, quick, *, name):
    c = COEFFS[name]
    world = target_points(c)
    res = render(distortion_scene(c, world))
    expected = cv2_project(world, cv_dist(c))
    measured = blob_centroids(res.image, expected, window_px=6)
    err = np.hypot(*(measured - expected).T)
    say(
        f"{name}: centroid − cv2.projectPoints over {len(err)} points: "
        f"max {err.max():.4f} px, mean {err.mean():.4f} px"
    )
    wrong = dict(c, k1=c["k1"] * 1.1)
    miss = {
        label: float(np.hypot(*(measured - cv2_project(world, dist)).T).max())
        for label, dist in (("no distortion", np.zeros(5)), ("k1 × 1.1", cv_dist(wrong)))
    }
    say(f"{name}: the same centroids vs " + ", ".join(f"{k}: max {v:.3f} px" for k, v in miss.items()))
    return [
        compare(
            f"max centroid error, {len(err)} spheres ({name})",
            err.max(),
            analytic=0.0,
            tolerance=TOLERANCE_PX,
            kind="abs",
            unit="px",
        ),
        compare("spheres measured (≥ 15)", len(expected), tolerance=14.5, kind="above"),
        *(
            compare(
                f"max centroid error against {label} (must exceed 2 × tolerance)",
                v,
                tolerance=2 * TOLERANCE_PX,
                kind="above",
                unit="px",
            )
            for label, v in miss.items()
        ),
    ]


# --- straight lines bend --------------------------------------------------------------------

LINE_Z_M = 2.0
LINE_Y_M = (-0.55, -0.3, 0.3, 0.55)  # image rows near the top and bottom edges bend the most
LINE_HALF_WIDTH_M = 1.4
LINE_THICKNESS_M = 0.008


def line_scene(c: dict) -> dict:
    rect = [
        {
            "type": "rectangle",
            "center": [0.0, y, LINE_Z_M],
            "size": [2 * LINE_HALF_WIDTH_M, LINE_THICKNESS_M],
            "normal": [0.0, 0.0, -1.0],
            "emission": 1.0,
        }
        for y in LINE_Y_M
    ]
    return {
        "name": "lines",
        "render": {"spp": 32, "seed": 2, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 6.4, "resolution": [W, H]},
            "intrinsics": {"fx": FX, "fy": FY, "cx": CX, "cy": CY},
            "radiometry": "radiance",
            "distortion": c,
        },
        "objects": rect,
    }


def sagitta(u: np.ndarray, v: np.ndarray) -> float:
    """Deviation of the fitted parabola's middle from its chord, v = a + b u + c u²: c·(span/2)²."""
    c = np.polyfit(u - u.mean(), v, 2)[0]
    return float(c * (np.ptp(u) / 2) ** 2)


def lines_bend(render, quick, *, name):
    """Horizontal 3D lines image as curves: barrel bows them outward at the image's top and
    bottom, pincushion inward. The per-column row centroid is fitted with a parabola and its
    sagitta compared with that of the model's curve (``CameraGeometry.project`` of the line)."""
    res = render(line_scene(COEFFS[name]))
    img = res.image.mean(axis=2)
    geom = res.geometry
    records = []
    for y in LINE_Y_M:
        xs = np.linspace(-LINE_HALF_WIDTH_M, LINE_HALF_WIDTH_M, 4001)
        curve = geom.project(np.column_stack([xs, np.full_like(xs, y), np.full_like(xs, LINE_Z_M)]))
        cols = np.arange(8, W - 8)
        v_model = np.interp(cols, curve[:, 0], curve[:, 1])
        keep = (v_model > 8) & (v_model < H - 9)
        cols, v_model = cols[keep], v_model[keep]
        rows = np.arange(H)[:, None]
        win = np.abs(rows - v_model[None, :]) <= 5
        wts = np.where(win, img[:, cols], 0.0)
        v_meas = (wts * rows).sum(axis=0) / wts.sum(axis=0)
        s_meas, s_model = sagitta(cols, v_meas), sagitta(cols, v_model)
        say(f"{name} y={y:+.2f} m: sagitta rendered {s_meas:+.3f} px, model {s_model:+.3f} px")
        records += [
            compare(
                f"sagitta of the line at y = {y:+.2f} m ({name})",
                s_meas,
                analytic=s_model,
                tolerance=SAGITTA_TOLERANCE_PX,
                kind="abs",
                unit="px",
            ),
            compare(
                f"|model sagitta| at y = {y:+.2f} m (the line must visibly bend, > 5 × tolerance)",
                abs(s_model),
                tolerance=5 * SAGITTA_TOLERANCE_PX,
                kind="above",
                unit="px",
            ),
        ]
    return records


THIN_LENS_SCENE = {
    "name": "distortion_thin_lens",
    "render": {"spp": 64, "seed": 9, "integrator": "direct"},
    "camera": {
        "model": "thin_lens",
        "sensor": {"width_mm": 6.4, "resolution": [W, H]},
        "focal_length_mm": 4.8,
        "f_number": 8.0,
        "focus_distance_m": 2.5,
        "radiometry": "radiance",
        "distortion": COEFFS["barrel"],
    },
}


def thin_lens_centroids(render, quick):
    """The thin lens renders the same distorted image: spheres on its focus plane (no defocus
    blur) land where ``cv2.projectPoints`` puts them with the lens's K (f/8, 4.8 mm lens)."""
    from lenssim.camera.geometry import geometry_from_scene
    from lenssim.scene.schema import Scene

    c = COEFFS["barrel"]
    scene = {**THIN_LENS_SCENE, "camera": dict(THIN_LENS_SCENE["camera"])}
    Kt = geometry_from_scene(Scene.model_validate(scene).camera).K
    uv = np.array([[u, v] for v in np.linspace(11, H - 12, 3) for u in np.linspace(11, W - 12, 5)])
    xd, yd = (uv[:, 0] - Kt[0, 2]) / Kt[0, 0], (uv[:, 1] - Kt[1, 2]) / Kt[1, 1]
    xn, yn = analytic.undistort_brown_conrady(xd, yd, tuple(cv_dist(c)), iterations=200)
    world = np.column_stack([xn * 2.5, yn * 2.5, np.full_like(xn, 2.5)])
    scene["objects"] = [
        {"type": "sphere", "center": p.tolist(), "radius": 0.02, "emission": 1.0} for p in world
    ]
    res = render(scene)
    expected, _ = _cv2().projectPoints(world.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), Kt, cv_dist(c))
    expected = expected.reshape(-1, 2)
    measured = blob_centroids(res.image, expected, window_px=6)
    err = np.hypot(*(measured - expected).T)
    say(f"thin lens + barrel: centroid − cv2.projectPoints: max {err.max():.4f} px, mean {err.mean():.4f} px")
    return [
        compare(
            f"max centroid error, {len(err)} spheres on the focus plane (thin lens, barrel)",
            err.max(),
            analytic=0.0,
            tolerance=TOLERANCE_PX,
            kind="abs",
            unit="px",
        )
    ]


SKY_W, SKY_H = 64, 48
SKY_F = 60.0


def sky_scene(name: str) -> dict:
    return {
        "render": {"spp": 16, "integrator": "direct", "seed": 3},
        "camera": {
            "model": "pinhole",
            "intrinsics": {"fx": SKY_F, "fy": SKY_F, "cx": (SKY_W - 1) / 2, "cy": (SKY_H - 1) / 2},
            "sensor": {"width_mm": 6.4, "resolution": [SKY_W, SKY_H]},
            "distortion": COEFFS[name],
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


def sky_irradiance(render, quick, *, name):
    """An ideal pinhole under a uniform sky of radiance 1: the undistorted image has relative
    irradiance cos⁴θ; the distorted film spreads each area dA_u over J·dA_u
    (analytic.brown_conrady_area_scale), so pixel (u, v) reads cos⁴θ(x_n)/J(x_n) with
    x_n = undistort(K⁻¹(u, v)) (docs/physics.md, Lens distortion).

    Tolerance 0.3 % per 8×8 block: the prediction is evaluated at pixel centres while a pixel
    averages over its area (second-order error ≈ f''/24 per px², below 1e-4 here), and with a
    box filter and a constant sky the only Monte Carlo noise is that sub-pixel position (≤ 0.1 %
    per pixel at 16 spp, far less over a block). Without the area term the corners are off by
    more than 5 %, which the second record pins."""
    cx, cy = (SKY_W - 1) / 2, (SKY_H - 1) / 2
    image = render(sky_scene(name)).image.mean(axis=-1).astype(np.float64)
    uu, vv = np.meshgrid(np.arange(SKY_W, dtype=float), np.arange(SKY_H, dtype=float))
    xn, yn = analytic.undistort_brown_conrady((uu - cx) / SKY_F, (vv - cy) / SKY_F, cv_dist(COEFFS[name]))
    cos4 = 1.0 / (1.0 + xn * xn + yn * yn) ** 2
    area = analytic.brown_conrady_area_scale(xn, yn, cv_dist(COEFFS[name]))
    predicted = cos4 / area

    def blocks(a):
        return a.reshape(SKY_H // 8, 8, SKY_W // 8, 8).mean(axis=(1, 3))

    ratio = blocks(image) / blocks(predicted)
    without_area = blocks(image) / blocks(cos4)
    say(
        f"{name}: rendered / (cos⁴θ / J) per 8×8 block: {ratio.min():.5f}–{ratio.max():.5f}; "
        f"against cos⁴θ alone: {without_area.min():.4f}–{without_area.max():.4f}"
    )
    return [
        compare(
            f"max |rendered / (cos⁴θ/J) − 1| over the 8×8 blocks ({name})",
            float(np.abs(ratio - 1.0).max()),
            analytic=0.0,
            tolerance=SKY_TOLERANCE,
            kind="abs",
        ),
        compare(
            "max |rendered / cos⁴θ − 1| without the area term (must exceed 5 %)",
            float(np.abs(without_area - 1.0).max()),
            tolerance=0.05,
            kind="above",
            formula="E/E₀ = cos⁴θ",
        ),
    ]


CENTROID_TOL = (
    "0.15 px (the issue's): second-order blob offset ≤ 0.003 px, centroid σ ≈ 0.05 px at 64 spp (3σ)"
)

for _name in COEFFS:
    add(
        Check(
            name=f"distortion.centroids[{_name}]",
            area=AREA,
            quantity=f"sphere centroids through {_name} distortion, rotated + translated pose",
            formula="cv2.projectPoints with the distortion vector",
            source=SOURCE,
            tolerance=CENTROID_TOL + "; undistorted and k1 × 1.1 projections must miss by > 0.3 px",
            test=TEST,
            fn=partial(centroids_vs_cv2, name=_name),
        )
    )
    add(
        Check(
            name=f"distortion.line-sagitta[{_name}]",
            area=AREA,
            quantity=f"sagitta of four straight 3D lines under {_name} distortion",
            formula="parabola fit of per-column row centroids vs CameraGeometry.project of the line",
            source=SOURCE,
            tolerance="0.15 px (the centroid tolerance); each line bends > 0.75 px",
            test=TEST,
            fn=partial(lines_bend, name=_name),
        )
    )
    add(
        Check(
            name=f"distortion.sky-irradiance[{_name}]",
            area=AREA,
            quantity=f"relative irradiance under a uniform sky, {_name} distortion",
            formula="E/E₀ = cos⁴θ(x_n) / J(x_n), J = analytic.brown_conrady_area_scale",
            source="docs/physics.md (Lens distortion): area change of the distortion map",
            tolerance="0.3 % per 8×8 block (pixel-centre evaluation ≲ 1e-4, sub-pixel noise ≤ 0.1 %/px); "
            "cos⁴θ alone must miss by > 5 %",
            test=TEST,
            fn=partial(sky_irradiance, name=_name),
        )
    )

add(
    Check(
        name="distortion.thin-lens[barrel]",
        area=AREA,
        quantity="sphere centroids on the focus plane of a distorting thin lens (4.8 mm, f/8)",
        formula="cv2.projectPoints with the lens's K",
        source=SOURCE,
        tolerance=CENTROID_TOL,
        test=TEST,
        fn=thin_lens_centroids,
    )
)
