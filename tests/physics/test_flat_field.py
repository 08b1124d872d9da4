"""Vignetting correction: dividing a render of a uniform emitter by the analytic relative
illumination (natural + optical vignetting) gives a flat image within Monte Carlo noise, and
the pixels the barrel leaves dark are reported, not divided by zero.

Flatness criterion: every 8×8 block whose pixels all receive light has |mean − 1| < 4σ + 0.2 %,
σ its standard error from the within-block scatter of the corrected (flat) image; 0.2 % bounds the
quadrature error of the map and the pixel-centre evaluation (checked against the exact disc
formula where no stop clips). A map without the stop fails the same check.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.pipeline import flatfield
from lenssim.validation.measure import block_means, block_stderr

W, H, BLOCK = 96, 64, 8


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


def test_correcting_a_uniform_render_gives_a_flat_image(render_scene):
    res = render_scene(scene())
    g = res.geometry
    e0 = analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)
    rel = flatfield.relative_illumination(g)
    out = flatfield.correct(res.image[..., 1] / e0, rel)
    lit_blocks = block_means((~out.dark).astype(float), BLOCK) == 1.0
    m, s = block_means(out.image, BLOCK), block_stderr(out.image, BLOCK)
    dev = np.abs(m - 1)[lit_blocks]
    print(
        f"flat-field corrected: worst lit block |mean − 1| = {100 * dev.max():.3f} % "
        f"({np.max(dev / (4 * s[lit_blocks] + 0.002)):.2f} of its tolerance); "
        f"{out.n_dark} dark pixels reported"
    )
    assert lit_blocks.sum() > 0.5 * lit_blocks.size
    assert np.all(dev < 4 * s[lit_blocks] + 0.002)
    # Dark pixels are reported: they are the corners, and the render is black there too.
    assert out.n_dark > 0 and out.dark[0, 0] and out.dark[-1, -1] and not out.dark[H // 2, W // 2]
    assert np.all(res.image[out.dark] == 0) and np.all(out.image[out.dark] == 0)
    assert np.isfinite(out.image).all()


def test_natural_map_alone_does_not_flatten_it(render_scene):
    res = render_scene(scene())
    g = res.geometry
    e0 = analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)
    natural = flatfield.relative_illumination(g.__class__(**{**g.__dict__, "stops": ()}))
    out = flatfield.correct(res.image[..., 1] / e0, natural)
    assert np.abs(block_means(out.image, BLOCK) - 1).max() > 0.2


def test_a_rendered_flat_field_works_too(render_scene):
    """Divided by a second render of the same flat field (another seed), blocks that get at least
    a quarter of the axial light are flat within 4σ of the ratio's own scatter (a ratio of two
    noisy estimates is biased where the light is faint, hence the restriction)."""
    a = render_scene(scene())
    b = render_scene(scene(), "render.seed=22")
    out = flatfield.correct(a.image[..., 1], b.image[..., 1])
    bright = block_means(flatfield.relative_illumination(a.geometry), BLOCK) > 0.25
    m, s = block_means(out.image, BLOCK)[bright], block_stderr(out.image, BLOCK)[bright]
    print(f"divided by a rendered flat: worst bright block |mean − 1| = {100 * np.abs(m - 1).max():.2f} %")
    assert bright.sum() > 0.5 * bright.size
    assert np.all(np.abs(m - 1) < 4 * s)


def test_relative_illumination_without_stops_is_the_exact_disc_formula():
    from lenssim.scene.loader import scene_from_data

    data = scene()
    del data["camera"]["vignetting"]
    g = scene_from_data(data).geometry()
    rel = flatfield.relative_illumination(g)
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    rho = np.hypot(u - g.K[0, 2], v - g.K[1, 2]) * g.pixel_pitch_mm[0]
    exact = analytic.disc_irradiance(
        1, g.aperture_radius_mm, g.image_distance_mm, rho
    ) / analytic.on_axis_irradiance(1, g.aperture_radius_mm, g.image_distance_mm)
    assert np.abs(rel / exact - 1).max() < 1e-3


def test_relative_illumination_follows_a_mask_aperture(tmp_path):
    """A mask spans the square of side D around the nominal circle (docs/physics.md "Aperture
    shapes"); one open on its +x half passes, on axis, E = L ∫∫ v²/(x² + y² + v²)² dx dy over
    x ∈ [0, a], y ∈ [−a, a] (the irradiance weight cos⁴θ/v² integrated over the open half), so
    the relative illumination there is that over πL·sin²α. Checked against scipy's adaptive
    dblquad, an integrator independent of the map's polar quadrature; tolerance 0.2 %, the map's
    quadrature error at its default resolution for a boundary through the lens centre. A map that
    ignored the mask (the full disc) gives 1, one that took the area ratio 2/π: both fail."""
    from PIL import Image
    from scipy.integrate import dblquad

    from lenssim.scene.loader import scene_from_data

    mask = np.zeros((64, 64), np.uint8)
    mask[:, 32:] = 255
    Image.fromarray(mask).save(tmp_path / "half.png")
    data = scene()
    data["camera"].pop("vignetting")
    data["camera"]["sensor"]["resolution"] = [9, 7]
    data["camera"]["aperture"] = {"mask": "half.png"}
    geom = scene_from_data(data, base_dir=tmp_path).geometry()
    a, v = geom.aperture_radius_mm, geom.image_distance_mm
    half_square, _ = dblquad(lambda y, x: v * v / (x * x + y * y + v * v) ** 2, 0.0, a, -a, a)
    expected = half_square / analytic.on_axis_irradiance(1.0, a, v)
    centre = flatfield.relative_illumination(geom)[3, 4]
    print(
        f"half mask, relative illumination on axis {centre:.5f} vs {expected:.5f} (dblquad); "
        f"area ratio {geom.light_fraction:.5f}"
    )
    assert centre == pytest.approx(expected, rel=0.002)
    assert abs(expected - geom.light_fraction) > 0.004  # the check tells the weight from the area
