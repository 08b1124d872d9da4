"""Vignetting correction: dividing a render of a uniform emitter by the analytic relative
illumination (natural + optical vignetting) gives a flat image within Monte Carlo noise, and
the pixels the barrel leaves dark are reported, not divided by zero.

The rendered checks (|mean − 1| < 4σ + 0.2 % per lit block, the natural map alone fails, a
rendered flat works too) are defined once, in ``lenssim/validation/registry/flat_field.py``, and
run both here and by ``lenssim validate``; these tests assert that every record passed and print
what was measured (``pytest -s``). The two checks of the map itself (no render) stay here.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.pipeline import flatfield
from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.flat_field import H, W, scene


def test_correcting_a_uniform_render_gives_a_flat_image(render_scene):
    assert_passed(run_check("flat_field.corrected", render_scene))


def test_natural_map_alone_does_not_flatten_it(render_scene):
    assert_passed(run_check("flat_field.natural-map-fails", render_scene))


def test_a_rendered_flat_field_works_too(render_scene):
    """Divided by a second render of the same flat field (another seed), blocks that get at least
    a quarter of the axial light are flat within 4σ of the ratio's own scatter (a ratio of two
    noisy estimates is biased where the light is faint, hence the restriction)."""
    assert_passed(run_check("flat_field.rendered-flat", render_scene))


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
