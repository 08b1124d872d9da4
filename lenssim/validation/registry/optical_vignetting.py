"""Optical (mechanical) vignetting: a front stop in front of the lens, against quadrature.

Model (``docs/physics.md``, Asada, Amano & Baba 1996): a circular stop of radius r_s at d_s in
front of a thin lens focused at S₁ passes the lens points whose ray crosses z = d_s within r_s.
Prediction: E = L ∫_{aperture ∩ accepted} cos⁴θ/v² dA, integrated by deterministic quadrature
(``analytic.vignetted_irradiance``), independent of the renderer's Monte Carlo estimator.

Tolerance (issue 3): every 8×8 block within 1 % of the prediction, or 4σ of that block's Monte
Carlo noise where larger (heavily vignetted blocks are noisy). σ is estimated from the render:
the scatter of image / prediction within the block (the ratio removes the smooth fall-off)
divided by √64.

The cat's eye: an off-axis defocused point images as the overlap of the aperture with the
stop's accepted disc computed for the point's own depth z (radius r_s·z/(z − d_s), centre
z·tanφ·d_s/(z − d_s) off axis), scaled by the defocus k = |1 − v₁/v_z| / pitch. Measured in
radiance mode, where the bokeh of a point is flat, so its area is Σ I / plateau exactly (the
source's own image only blurs the edge; the sum is unchanged). Tolerance 3 % (issue 3).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from lenssim.optics import analytic
from lenssim.units import MM_PER_M
from lenssim.validation.measure import block_means, block_stderr
from lenssim.validation.registry import Check, add, compare, say
from lenssim.validation.registry._cache import PerRender

TEST = "tests/physics/test_optical_vignetting.py"
AREA = "Optical vignetting"
SOURCE = "docs/physics.md (Optical vignetting); Asada, Amano & Baba 1996; analytic.vignetted_irradiance"
BARREL_F_NUMBERS = (1.4, 4.0)
CATS_EYE_POINTS = {"field-9.7deg": (0.06, 0.0, 0.35), "field-17deg": (0.09, 0.06, 0.35)}

FOCAL_MM, FOCUS_M = 50.0, 3.0
STOP = {"stop_diameter_mm": 36.0, "stop_distance_mm": 30.0}
W, H, BLOCK = 96, 64, 8


def barrel_scene(f_number: float, spp: int = 256) -> dict:
    return {
        "render": {"spp": spp, "seed": 11, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 36.0, "resolution": [W, H]},
            "focal_length_mm": FOCAL_MM,
            "f_number": f_number,
            "focus_distance_m": FOCUS_M,
            "vignetting": STOP,
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


def predicted(geom) -> np.ndarray:
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    Kinv = np.linalg.inv(geom.K)
    xn = Kinv[0, 0] * u + Kinv[0, 1] * v + Kinv[0, 2]
    yn = Kinv[1, 1] * v + Kinv[1, 2]
    return analytic.vignetted_irradiance(
        1.0,
        geom.aperture_radius_mm,
        geom.image_distance_mm,
        np.stack([xn, yn], -1),
        stops=list(geom.stops),
        conjugate_distance_mm=geom.focus_distance_m * MM_PER_M,
        n_radial=100,
        n_angular=200,  # quadrature error ≤ 6e-4 here (against 400 × 800 points)
    )


class BarrelCase:
    """A render with its two quadrature predictions (with the stop, and natural only)."""

    def __init__(self, res):
        self.res, self.geometry = res, res.geometry
        self.image = res.image
        self.pred = predicted(res.geometry)
        g = res.geometry
        u, v = np.meshgrid(np.arange(W), np.arange(H))
        rho = np.hypot(u - g.K[0, 2], v - g.K[1, 2]) * g.pixel_pitch_mm[0]
        self.natural = analytic.disc_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm, rho)


_BARRELS = PerRender()  # keyed by the render callable itself (see _cache)


def barrel(render, f_number: float) -> BarrelCase:
    """The barrel render at ``f_number`` with its predictions, computed once per ``render``
    callable (three checks share the two renders, as the tests' module fixture did)."""
    key = (render, f_number)
    if key not in _BARRELS:
        _BARRELS[key] = BarrelCase(render(barrel_scene(f_number)))
    return _BARRELS[key]


def block_irradiance(render, quick, *, f_number):
    res = barrel(render, f_number)
    img = res.image[..., 1].astype(float)
    pred, natural = res.pred, res.natural
    m, p = block_means(img, BLOCK), block_means(pred, BLOCK)
    sigma = block_stderr(img / np.maximum(pred, 1e-30), BLOCK) * p
    tol = np.maximum(0.01 * p, 4 * sigma)
    dev = np.abs(m - p)
    clipped = 1 - (block_means(pred, BLOCK) / block_means(natural, BLOCK))
    say(
        f"f/{f_number}: worst block |E − E_pred| / E_pred = {100 * (dev / p).max():.3f} % "
        f"(worst relative to its tolerance {np.max(dev / tol):.2f}); optical vignetting "
        f"removes up to {100 * clipped.max():.1f} % of the light"
    )
    worst = int(np.argmax(dev / tol))
    records = [
        compare(
            f"worst 8×8 block at f/{f_number} (of its tolerance 1 % or 4σ)",
            m.flat[worst],
            analytic=p.flat[worst],
            tolerance=tol.flat[worst],
            kind="abs",
            unit="W/m²",
        )
    ]
    if f_number == 1.4:
        records.append(
            compare(
                "light removed by the barrel (clips heavily: > 30 %)",
                clipped.max(),
                tolerance=0.3,
                kind="above",
            )
        )
        # Against natural vignetting alone the f/1.4 render fails the same block check.
        mn, pn = block_means(img, BLOCK), block_means(natural, BLOCK)
        records.append(
            compare(
                "worst block vs natural vignetting alone (must exceed 10 %)",
                np.abs(mn / pn - 1).max(),
                tolerance=0.1,
                kind="above",
            )
        )
    else:
        records.append(
            compare(
                "light removed by the barrel (barely: < 5 %)", clipped.max(), tolerance=0.05, kind="below"
            )
        )
    return records


def vignetting_grows(render, quick):
    """Fraction of the natural-vignetting light removed by the stop, f/1.4 vs f/4, at the corners."""
    fractions = {}
    for n in BARREL_F_NUMBERS:
        res = barrel(render, n)
        fractions[n] = (
            1
            - block_means(res.image[..., 1].astype(float), BLOCK)[0, 0]
            / block_means(res.natural, BLOCK)[0, 0]
        )
    say(
        f"corner block light removed by the barrel: f/1.4 {100 * fractions[1.4]:.1f} %, "
        f"f/4 {100 * fractions[4.0]:.1f} %"
    )
    return [
        compare(
            "corner light removed, f/1.4 minus f/4 (> 20 %)",
            fractions[1.4] - fractions[4.0],
            tolerance=0.2,
            kind="above",
        )
    ]


CAT_PITCH_MM = 0.1
SOURCE_IMAGE_RADIUS_PX = 4.0


def cats_eye_scene(point_xyz, spp=2048) -> dict:
    # The source's own image through one lens point has radius r·v₁/(z·pitch) ≈ 4 px: big
    # enough for ~50 hits per bokeh pixel at 2048 spp, small against the ~45 px bokeh.
    v1 = float(analytic.image_distance_mm(FOCAL_MM, FOCUS_M))
    radius_m = SOURCE_IMAGE_RADIUS_PX * CAT_PITCH_MM * point_xyz[2] / v1
    return {
        "render": {"spp": spp, "seed": 2, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 36.0, "resolution": [int(36.0 / CAT_PITCH_MM), int(24.0 / CAT_PITCH_MM)]},
            "focal_length_mm": FOCAL_MM,
            "f_number": 1.4,
            "focus_distance_m": FOCUS_M,
            "vignetting": STOP,
            "radiometry": "radiance",
        },
        "objects": [{"type": "sphere", "center": list(point_xyz), "radius": radius_m, "emission": 1.0}],
    }


def analytic_cats_eye(geom, point_xyz):
    """(area px², radial width px) of the bokeh of a point at camera-frame ``point_xyz``."""
    x, y, z = (c * MM_PER_M for c in point_xyz)  # mm
    a = geom.aperture_radius_mm
    d_s = STOP["stop_distance_mm"]
    radius = 0.5 * STOP["stop_diameter_mm"] * z / (z - d_s)
    offset = math.hypot(x, y) * d_s / (z - d_s)
    v1 = geom.image_distance_mm
    v_z = float(analytic.image_distance_mm(FOCAL_MM, z / MM_PER_M))
    k = abs(1 - v1 / v_z) / geom.pixel_pitch_mm[0]
    area = float(analytic.circle_overlap_area(a, radius, offset)) * k * k
    width = (min(a, offset + radius) - max(-a, offset - radius)) * k
    return area, width


def measure_bokeh(img, radial_dir):
    """Area Σ I / plateau, and the half-plateau width along the radial line through the centroid.

    The width is read on the image smoothed with a Gaussian (σ = 1.5 px), which cuts the
    per-pixel Monte Carlo noise ~5× and moves the half-level contour of an edge of curvature
    radius R ≈ 20 px by only ≈ σ²/2R ≈ 0.06 px."""
    from scipy.ndimage import binary_erosion, gaussian_filter

    raw = img.mean(-1).astype(float)
    lum = gaussian_filter(raw, 1.5)
    # Plateau: the raw mean over the bokeh eroded by the source's image radius plus the
    # smoothing (4 + 3·1.5 ≈ 9 px), where every pixel sees the whole source.
    region = lum > 0.5 * np.percentile(lum[lum > 0], 99)
    core = binary_erosion(region, iterations=9)
    plateau = raw[core].mean()
    area = raw.sum() / plateau
    vv, uu = np.nonzero(lum > 0.5 * plateau)
    cu, cv = np.average(uu, weights=lum[vv, uu]), np.average(vv, weights=lum[vv, uu])
    s = np.linspace(-60, 60, 4801)
    pu, pv = cu + s * radial_dir[0], cv + s * radial_dir[1]
    h, w = lum.shape
    iu = np.clip(np.floor(pu).astype(int), 0, w - 2)
    iv = np.clip(np.floor(pv).astype(int), 0, h - 2)
    fu, fv = pu - iu, pv - iv
    prof = (
        (1 - fu) * (1 - fv) * lum[iv, iu]
        + fu * (1 - fv) * lum[iv, iu + 1]
        + (1 - fu) * fv * lum[iv + 1, iu]
        + fu * fv * lum[iv + 1, iu + 1]
    )
    above = np.nonzero(prof > 0.5 * plateau)[0]
    width = s[above[-1]] - s[above[0]]
    return area, width


def cats_eye(render, quick, *, point_xyz):
    res = render(cats_eye_scene(point_xyz))
    g = res.geometry
    expected_area, expected_width = analytic_cats_eye(g, point_xyz)
    uv = g.project(np.array([point_xyz]))[0]
    radial = (uv - g.K[:2, 2]) / np.linalg.norm(uv - g.K[:2, 2])
    area, width = measure_bokeh(res.image, radial)
    circle = (
        math.pi
        * (
            g.aperture_radius_mm
            * abs(1 - g.image_distance_mm / float(analytic.image_distance_mm(FOCAL_MM, point_xyz[2])))
            / g.pixel_pitch_mm[0]
        )
        ** 2
    )
    say(
        f"cat's eye at {point_xyz}: area {area:.1f} px² vs {expected_area:.1f} "
        f"({100 * (area / expected_area - 1):+.2f} %; unclipped disc {circle:.0f}), radial width "
        f"{width:.2f} px vs {expected_width:.2f} ({100 * (width / expected_width - 1):+.2f} %)"
    )
    return [
        compare("cat's-eye area", area, analytic=expected_area, tolerance=0.03, unit="px²"),
        compare("cat's-eye radial width", width, analytic=expected_width, tolerance=0.03, unit="px"),
        compare(
            "predicted / unclipped disc area (the stop really cuts: < 0.9)",
            expected_area / circle,
            tolerance=0.9,
            kind="below",
        ),
    ]


def two_stops(render, quick):
    """A list of stops: a ray must pass every one, so the prediction integrates over the
    aperture ∩ both accepted discs (same block criterion as above, 1 % or 4σ)."""
    scene = barrel_scene(1.4, spp=128)
    scene["camera"]["vignetting"] = [STOP, {"stop_diameter_mm": 44.0, "stop_distance_mm": 60.0}]
    res = render(scene)
    img = res.image[..., 1].astype(float)
    pred = predicted(res.geometry)
    one = predicted(res.geometry.__class__(**{**res.geometry.__dict__, "stops": (res.geometry.stops[0],)}))
    m, p = block_means(img, BLOCK), block_means(pred, BLOCK)
    sigma = block_stderr(img / np.maximum(pred, 1e-30), BLOCK) * p
    dev = np.abs(m - p)
    extra = 1 - block_means(pred, BLOCK) / block_means(one, BLOCK)
    say(
        f"two stops: worst block {100 * (dev / p).max():.2f} %, the second stop removes up to "
        f"{100 * extra.max():.1f} % more"
    )
    tol = np.maximum(0.01 * p, 4 * sigma)
    worst = int(np.argmax(dev / tol))
    return [
        compare(
            "worst 8×8 block, two stops (of its tolerance 1 % or 4σ)",
            m.flat[worst],
            analytic=p.flat[worst],
            tolerance=tol.flat[worst],
            kind="abs",
            unit="W/m²",
        ),
        compare(
            "light the second stop removes (it matters: > 5 %)", extra.max(), tolerance=0.05, kind="above"
        ),
    ]


for _n in BARREL_F_NUMBERS:
    add(
        Check(
            name=f"optical_vignetting.blocks[f/{_n:g}]",
            area=AREA,
            quantity=f"uniform emitter through a front stop, 8×8 blocks, f/{_n:g}",
            formula="quadrature of cos⁴θ/v² over aperture ∩ stop's accepted disc",
            source=SOURCE,
            tolerance="1 % or 4σ of the block's noise (issue 3; σ from the render's own scatter)",
            test=TEST,
            fn=partial(block_irradiance, f_number=_n),
        )
    )
add(
    Check(
        name="optical_vignetting.grows-with-aperture",
        area=AREA,
        quantity="corner light removed by the barrel, f/1.4 vs f/4",
        formula="quadrature (as above)",
        source=SOURCE,
        tolerance="f/1.4 removes > 20 % more",
        test=TEST,
        fn=vignetting_grows,
    )
)
for _case, _xyz in CATS_EYE_POINTS.items():
    add(
        Check(
            name=f"optical_vignetting.cats-eye[{_case}]",
            area=AREA,
            quantity=f"cat's-eye bokeh at {_case.split('-')[1]} field",
            formula="circle–circle overlap for the point's own depth",
            source=SOURCE,
            tolerance="3 % (issue 3); ~50 hits per bokeh pixel at 2048 spp",
            test=TEST,
            fn=partial(cats_eye, point_xyz=_xyz),
            quick=(
                "full run only: a 360×240 render at 2048 spp (~20 s on 2 cores); fewer spp would leave "
                "under 3σ to the 3 % tolerance; --quick runs the 9.7° point"
                if _case == "field-17deg"
                else "same settings as the full run (2048 spp: the tolerance is 3σ-limited below that)"
            ),
            full_only=_case == "field-17deg",
        )
    )
add(
    Check(
        name="optical_vignetting.two-stops",
        area=AREA,
        quantity="two stops clip as their intersection, f/1.4",
        formula="quadrature over aperture ∩ both accepted discs",
        source=SOURCE,
        tolerance="1 % or 4σ per block",
        test=TEST,
        fn=two_stops,
        quick="full run only: three quadratures of the 96×64 field (~15 s); --quick runs the one-stop blocks",
        full_only=True,
    )
)
