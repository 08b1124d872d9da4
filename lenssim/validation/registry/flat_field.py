"""Vignetting correction: dividing a render of a uniform emitter by the analytic relative
illumination (natural + optical vignetting) gives a flat image within Monte Carlo noise, and
the pixels the barrel leaves dark are reported, not divided by zero.

Flatness criterion: every 8×8 block whose pixels all receive light has |mean − 1| < 4σ + 0.2 %,
σ its standard error from the within-block scatter of the corrected (flat) image; 0.2 % bounds the
quadrature error of the map and the pixel-centre evaluation (checked against the exact disc
formula where no stop clips). A map without the stop fails the same check. Quick runs keep these
settings (96×64 at 256 spp; σ is measured on the render itself).
"""

from __future__ import annotations

import numpy as np

from lenssim.optics import analytic
from lenssim.pipeline import flatfield
from lenssim.validation.measure import block_means, block_stderr
from lenssim.validation.registry import Check, add, compare, say
from lenssim.validation.registry._cache import PerRender

W, H, BLOCK = 96, 64, 8
TEST = "tests/physics/test_flat_field.py"
AREA = "Optical vignetting"
SOURCE = "lenssim/pipeline/flatfield.py; docs/physics.md (Optical vignetting); analytic.vignetted_irradiance"


def scene():
    return {
        "render": {"spp": 256, "seed": 21, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 36.0, "resolution": [W, H]},
            "focal_length_mm": 50.0,
            "f_number": 2.8,
            "focus_distance_m": 3.0,
            # clips from 1.4° on and is black beyond ≈ 20.6° of field: the corners of this
            # 36 × 24 mm sensor (21.9°) get no light
            "vignetting": {"stop_diameter_mm": 20.0, "stop_distance_mm": 50.0},
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


_RENDERS = PerRender()  # keyed by the render callable itself (see _cache)


def _render(render, seed_override: str | None = None):
    key = (render, seed_override)
    if key not in _RENDERS:
        _RENDERS[key] = render(scene(), *([seed_override] if seed_override else []))
    return _RENDERS[key]


def corrected_is_flat(render, quick):
    res = _render(render)
    g = res.geometry
    e0 = analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)
    rel = flatfield.relative_illumination(g)
    out = flatfield.correct(res.image[..., 1] / e0, rel)
    lit_blocks = block_means((~out.dark).astype(float), BLOCK) == 1.0
    m, s = block_means(out.image, BLOCK), block_stderr(out.image, BLOCK)
    dev = np.abs(m - 1)[lit_blocks]
    tol = 4 * s[lit_blocks] + 0.002
    say(
        f"flat-field corrected: worst lit block |mean − 1| = {100 * dev.max():.3f} % "
        f"({np.max(dev / tol):.2f} of its tolerance); "
        f"{out.n_dark} dark pixels reported"
    )
    worst = int(np.argmax(dev / tol))
    dark_ok = out.n_dark > 0 and out.dark[0, 0] and out.dark[-1, -1] and not out.dark[H // 2, W // 2]
    return [
        compare(
            "worst lit 8×8 block of the corrected image (of 4σ + 0.2 %)",
            m[lit_blocks][worst],
            analytic=1.0,
            tolerance=tol[worst],
            kind="abs",
        ),
        compare("fraction of lit blocks (> 0.5)", lit_blocks.mean(), tolerance=0.5, kind="above"),
        # Dark pixels are reported: they are the corners, and the render is black there too.
        compare(
            f"dark pixels reported at the corners ({out.n_dark})", float(dark_ok), tolerance=0.5, kind="above"
        ),
        compare(
            "dark pixels black in render and output, output finite",
            float(
                np.all(res.image[out.dark] == 0)
                and np.all(out.image[out.dark] == 0)
                and np.isfinite(out.image).all()
            ),
            tolerance=0.5,
            kind="above",
        ),
    ]


def natural_map_alone(render, quick):
    res = _render(render)
    g = res.geometry
    e0 = analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)
    natural = flatfield.relative_illumination(g.__class__(**{**g.__dict__, "stops": ()}))
    out = flatfield.correct(res.image[..., 1] / e0, natural)
    worst = np.abs(block_means(out.image, BLOCK) - 1).max()
    say(f"natural map alone: worst block |mean − 1| = {100 * worst:.1f} %")
    return [
        compare(
            "worst block with the natural map alone (must exceed 20 %)", worst, tolerance=0.2, kind="above"
        )
    ]


def rendered_flat(render, quick):
    """Divided by a second render of the same flat field (another seed), blocks that get at least
    a quarter of the axial light are flat within 4σ of the ratio's own scatter."""
    a = _render(render)
    b = _render(render, "render.seed=22")
    out = flatfield.correct(a.image[..., 1], b.image[..., 1])
    bright = block_means(flatfield.relative_illumination(a.geometry), BLOCK) > 0.25
    m, s = block_means(out.image, BLOCK)[bright], block_stderr(out.image, BLOCK)[bright]
    say(f"divided by a rendered flat: worst bright block |mean − 1| = {100 * np.abs(m - 1).max():.2f} %")
    worst = int(np.argmax(np.abs(m - 1) / s))
    return [
        compare(
            "worst bright block of render / rendered flat (of 4σ)",
            m[worst],
            analytic=1.0,
            tolerance=4 * s[worst],
            kind="abs",
        ),
        compare("fraction of bright blocks (> 0.5)", bright.mean(), tolerance=0.5, kind="above"),
    ]


add(
    Check(
        name="flat_field.corrected",
        area=AREA,
        quantity="flat-field correction of a barrel-vignetted uniform render (f/2.8)",
        formula="render / relative illumination = 1 within noise; dark pixels reported",
        source=SOURCE,
        tolerance="4σ + 0.2 % per lit block (0.2 %: quadrature and pixel-centre error of the map)",
        test=TEST,
        fn=corrected_is_flat,
    )
)
add(
    Check(
        name="flat_field.natural-map-fails",
        area=AREA,
        quantity="the natural map alone does not flatten it (the check can fail)",
        formula="disc formula without the stop",
        source=SOURCE,
        tolerance="must exceed 20 %",
        test=TEST,
        fn=natural_map_alone,
    )
)
add(
    Check(
        name="flat_field.rendered-flat",
        area=AREA,
        quantity="divided by a rendered flat field (another seed)",
        formula="ratio = 1 where E > E₀/4",
        source=SOURCE,
        tolerance="4σ of the ratio's own scatter",
        test=TEST,
        fn=rendered_flat,
    )
)
