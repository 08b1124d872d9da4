"""Exposure and natural vignetting: a uniform emitter filling the view, against exact radiometry.

Formulas (``docs/physics.md``, ``lenssim.optics.analytic``):

* on axis, E = πL·sin²α = πL·a²/(a² + v²)  (a = f/2N lens radius, v image distance);
* anywhere on the film, the exact disc formula (configuration factor from a film element to a
  coaxial disc, Howell's catalogue): E = (πL/2)·[1 − (v² + ρ² − a²)/√((v² + ρ² + a²)² − 4a²ρ²)];
* small apertures: E ≈ L·(π/4)·(A/v)²·cos⁴α (Szeliski §2.2.3), within 1 % at f/8 over this field;
* one stop (N·√2) scales E by the ratio of sin²α: 1.996 at f/8 but 1.94 at f/2.

Tolerance: 1 % as the issue asks. Each check records that 4 standard errors of what it measures,
estimated from the render itself, stay below that tolerance, so a pass is not luck: a sample's
weight πa²cos⁴θ/v² varies over the lens (most at f/1.4, off axis), and at 256 spp an 8×8 block
has a measured relative standard error of at most 0.19 % (4σ = 0.74 %). Quick runs keep these
settings: at 128 spp 4σ would reach 1.05 %, above the tolerance (and the renders are 96×64).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.measure import block_means, block_stderr
from lenssim.validation.registry import Check, add, compare, say

TOLERANCE = 0.01  # the 1 %
BLOCK = 8
FOCAL_MM = 50.0
FOCUS_M = 5.0
RADIANCE = 1.0
F_NUMBERS = (1.4, 2.8, 8.0)
ONE_STOP = {8.0: 1.996, 2.0: 1.94}
TEST = "tests/physics/test_exposure_falloff.py"
AREA = "Exposure and natural vignetting"
SOURCE = "docs/physics.md (Radiometry); Howell's catalogue of configuration factors; Szeliski §2.2.3"


def uniform_field_scene(f_number: float, resolution=(96, 64), spp: int = 64) -> dict:
    return {
        "name": "uniform_field",
        "render": {"spp": spp, "seed": 1, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 36.0, "resolution": list(resolution)},
            "focal_length_mm": FOCAL_MM,
            "f_number": f_number,
            "focus_distance_m": FOCUS_M,
        },
        "lights": [{"type": "constant", "radiance": RADIANCE}],
    }


def film_radius_mm(geom) -> np.ndarray:
    w, h = geom.resolution
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    pitch = geom.pixel_pitch_mm[0]
    return np.hypot((u - geom.K[0, 2]) * pitch, (v - geom.K[1, 2]) * pitch)


def exact_field(geom) -> np.ndarray:
    return analytic.disc_irradiance(
        RADIANCE, geom.aperture_radius_mm, geom.image_distance_mm, film_radius_mm(geom)
    )


def centre_irradiance(render, quick, *, f_number):
    # A 0.5 mm wide central crop of the sensor: ρ ≤ 0.36 mm, where E differs from its on-axis
    # value by < 2e-4 (exact disc formula), so the whole image measures the centre.
    scene = uniform_field_scene(f_number, resolution=(16, 16), spp=1024)
    scene["camera"]["sensor"]["width_mm"] = 0.5
    res = render(scene)
    g = res.geometry
    centre = res.image[..., 1].astype(float)
    expected = analytic.on_axis_irradiance(RADIANCE, g.aperture_radius_mm, g.image_distance_mm)
    edge = analytic.disc_irradiance(RADIANCE, g.aperture_radius_mm, g.image_distance_mm, 0.36)
    measured = centre.mean()
    stderr = centre.std(ddof=1) / math.sqrt(centre.size)
    say(
        f"f/{f_number}: centre E = {measured:.6f} W/m², πL·sin²α = {expected:.6f}, "
        f"error {100 * (measured / expected - 1):+.3f} %"
    )
    return [
        compare(
            f"centre irradiance at f/{f_number}",
            measured,
            analytic=expected,
            tolerance=TOLERANCE,
            unit="W/m²",
        ),
        compare(
            "4σ of the mean, relative (< tolerance)", 4 * stderr / expected, tolerance=TOLERANCE, kind="below"
        ),
        compare(
            "crop edge (ρ = 0.36 mm) vs centre, exact disc formula",
            edge,
            analytic=expected,
            tolerance=2e-4,
            unit="W/m²",
            formula="disc_irradiance(ρ) ≈ πL·sin²α",
        ),
    ]


def whole_field(render, quick, *, f_number):
    res = render(uniform_field_scene(f_number, spp=256))
    img = res.image[..., 1].astype(float)
    exact = exact_field(res.geometry)
    m, e = block_means(img, BLOCK), block_means(exact, BLOCK)
    # Noise from the scatter of img/exact inside each block (the ratio removes the falloff, which
    # would otherwise be counted as noise).
    s = block_stderr(img / exact, BLOCK) * e
    rel = m / e - 1
    say(
        f"f/{f_number}: worst 8×8 block deviation {100 * np.abs(rel).max():.3f} %, "
        f"corner falloff E/E0 = {e[0, 0] / e.max():.4f}"
    )
    worst = int(np.abs(rel).argmax())
    return [
        compare(
            f"worst 8×8 block at f/{f_number} (corner E/E0 = {e[0, 0] / e.max():.4f})",
            m.flat[worst],
            analytic=e.flat[worst],
            tolerance=TOLERANCE,
            unit="W/m²",
        ),
        compare(
            "largest 4σ of a block, relative (< tolerance)",
            (4 * s / e).max(),
            tolerance=TOLERANCE,
            kind="below",
        ),
    ]


def _cos4_blocks(res):
    g = res.geometry
    angle = analytic.field_angle_rad(film_radius_mm(g), g.image_distance_mm)
    cos4 = analytic.cos4_irradiance(RADIANCE, g.aperture_diameter_mm, g.image_distance_mm, angle)
    return block_means(cos4, BLOCK)


def not_cos4_at_f1_4(render, quick):
    """The check above can fail: at f/1.4 the render departs from cos⁴ by more than 1 %."""
    res = render(uniform_field_scene(1.4))
    img = block_means(res.image[..., 1].astype(float), BLOCK)
    rel = img / _cos4_blocks(res) - 1
    say(f"f/1.4 vs cos⁴ law: worst block {100 * np.abs(rel).max():.2f} %")
    return [
        compare(
            "worst block off the cos⁴ law at f/1.4", np.abs(rel).max(), tolerance=3 * TOLERANCE, kind="above"
        )
    ]


def cos4_at_f8(render, quick):
    res = render(uniform_field_scene(8.0))
    img = res.image[..., 1].astype(float)
    rel = block_means(img, BLOCK) / _cos4_blocks(res) - 1
    say(f"f/8 vs cos⁴ law: worst 8×8 block {100 * np.abs(rel).max():.3f} %")
    worst = int(np.abs(rel).argmax())
    return [
        compare(
            "worst 8×8 block at f/8 vs cos⁴",
            rel.flat[worst] + 1,
            analytic=1.0,
            tolerance=TOLERANCE,
            formula="E/E_cos⁴ = 1",
        )
    ]


def one_stop(render, quick, *, f_number, expected_approx):
    n2 = f_number * math.sqrt(2)
    a = render(uniform_field_scene(f_number, resolution=(32, 32), spp=256))
    b = render(uniform_field_scene(n2, resolution=(32, 32), spp=256))
    c = a.image[12:20, 12:20, 1].mean() / b.image[12:20, 12:20, 1].mean()
    ga, gb = a.geometry, b.geometry
    exact = analytic.on_axis_irradiance(1, ga.aperture_radius_mm, ga.image_distance_mm) / (
        analytic.on_axis_irradiance(1, gb.aperture_radius_mm, gb.image_distance_mm)
    )
    say(f"f/{f_number} → f/{n2:.2f}: measured ratio {c:.4f}, exact sin²α ratio {exact:.4f}")
    records = [
        compare(f"E(f/{f_number}) / E(f/{n2:.2f})", c, analytic=exact, tolerance=TOLERANCE),
        compare(
            f"exact sin²α ratio vs ≈{expected_approx}",
            exact,
            analytic=expected_approx,
            tolerance=0.005,
            kind="abs",
            formula="sin²α₁ / sin²α₂",
        ),
    ]
    if f_number == 2.0:
        # "One stop halves the light" is wrong here by more than the tolerance: the check can tell.
        records.append(
            compare(
                "|exact/2 − 1| (must exceed 2 × tolerance)",
                abs(exact / 2 - 1),
                tolerance=2 * TOLERANCE,
                kind="above",
            )
        )
    else:
        records.append(
            compare("measured ratio vs 2", c, analytic=2.0, tolerance=TOLERANCE, formula="one stop = ×2")
        )
    return records


for _n in F_NUMBERS:
    add(
        Check(
            name=f"exposure.centre[f/{_n:g}]",
            area=AREA,
            quantity=f"centre irradiance at f/{_n:g}",
            formula="E = πL·sin²α",
            source=SOURCE,
            tolerance="1 % (the issue's); 4σ of the 16×16 × 1024 spp mean asserted below it",
            test=TEST,
            fn=partial(centre_irradiance, f_number=_n),
        )
    )
for _n in F_NUMBERS:
    add(
        Check(
            name=f"exposure.field[f/{_n:g}]",
            area=AREA,
            quantity=f"whole field (8×8 blocks) at f/{_n:g}",
            formula="exact disc formula (Howell)",
            source=SOURCE,
            tolerance="1 % (the issue's); every block's 4σ asserted below it (≤ 0.74 % at 256 spp)",
            test=TEST,
            fn=partial(whole_field, f_number=_n),
        )
    )
add(
    Check(
        name="exposure.cos4[f/8]",
        area=AREA,
        quantity="f/8 field",
        formula="cos⁴ law L·(π/4)(A/v)²·cos⁴α",
        source=SOURCE,
        tolerance="1 % (the issue's)",
        test=TEST,
        fn=cos4_at_f8,
    )
)
add(
    Check(
        name="exposure.not-cos4[f/1.4]",
        area=AREA,
        quantity="f/1.4 field is not cos⁴ (the check can fail)",
        formula="cos⁴ law L·(π/4)(A/v)²·cos⁴α",
        source=SOURCE,
        tolerance="must exceed 3 %",
        test=TEST,
        fn=not_cos4_at_f1_4,
    )
)
for _n, _approx in ONE_STOP.items():
    add(
        Check(
            name=f"exposure.one-stop[f/{_n:g}]",
            area=AREA,
            quantity=f"one stop at f/{_n:g} (→ f/{_n * math.sqrt(2):.2f})",
            formula="ratio of sin²α" + (", ≈ 2" if _n == 8.0 else ", not 2"),
            source=SOURCE,
            tolerance="1 % (the issue's)",
            test=TEST,
            fn=partial(one_stop, f_number=_n, expected_approx=_approx),
        )
    )
