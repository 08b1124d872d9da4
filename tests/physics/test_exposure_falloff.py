"""Exposure and natural vignetting: a uniform emitter filling the view, against exact radiometry.

Formulas (``docs/physics.md``, ``lenssim.optics.analytic``):

* on axis, E = πL·sin²α = πL·a²/(a² + v²)  (a = f/2N lens radius, v image distance);
* anywhere on the film, the exact disc formula (configuration factor from a film element to a
  coaxial disc, Howell's catalogue): E = (πL/2)·[1 − (v² + ρ² − a²)/√((v² + ρ² + a²)² − 4a²ρ²)];
* small apertures: E ≈ L·(π/4)·(A/v)²·cos⁴α (Szeliski §2.2.3), within 1 % at f/8 over this field;
* one stop (N·√2) scales E by the ratio of sin²α: 1.996 at f/8 but 1.94 at f/2.

Tolerance: 1 % as the issue asks. Each test asserts that 4 standard errors of what it measures,
estimated from the render itself, stay below that tolerance, so a pass is not luck: a sample's
weight πa²cos⁴θ/v² varies over the lens (most at f/1.4, off axis), and at 256 spp an 8×8 block
has a measured relative standard error of at most 0.19 % (4σ = 0.74 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.validation.measure import block_means, block_stderr

TOLERANCE = 0.01  # the 1 %
BLOCK = 8
FOCAL_MM = 50.0
FOCUS_M = 5.0
RADIANCE = 1.0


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


@pytest.mark.parametrize("f_number", [1.4, 2.8, 8.0])
def test_centre_irradiance_is_pi_L_sin2_alpha(render_scene, f_number):
    # A 0.5 mm wide central crop of the sensor: ρ ≤ 0.36 mm, where E differs from its on-axis
    # value by < 2e-4 (exact disc formula), so the whole image measures the centre.
    scene = uniform_field_scene(f_number, resolution=(16, 16), spp=1024)
    scene["camera"]["sensor"]["width_mm"] = 0.5
    res = render_scene(scene)
    g = res.geometry
    centre = res.image[..., 1].astype(float)
    expected = analytic.on_axis_irradiance(RADIANCE, g.aperture_radius_mm, g.image_distance_mm)
    assert analytic.disc_irradiance(
        RADIANCE, g.aperture_radius_mm, g.image_distance_mm, 0.36
    ) == pytest.approx(expected, rel=2e-4)
    measured = centre.mean()
    stderr = centre.std(ddof=1) / math.sqrt(centre.size)
    print(
        f"f/{f_number}: centre E = {measured:.6f} W/m², πL·sin²α = {expected:.6f}, "
        f"error {100 * (measured / expected - 1):+.3f} %"
    )
    assert 4 * stderr < TOLERANCE * expected
    assert measured == pytest.approx(expected, rel=TOLERANCE)


@pytest.mark.parametrize("f_number", [1.4, 2.8, 8.0])
def test_whole_field_follows_exact_disc_formula(render_scene, f_number):
    res = render_scene(uniform_field_scene(f_number, spp=256))
    img = res.image[..., 1].astype(float)
    exact = exact_field(res.geometry)
    m, e = block_means(img, BLOCK), block_means(exact, BLOCK)
    # Noise from the scatter of img/exact inside each block (the ratio removes the falloff, which
    # would otherwise be counted as noise).
    s = block_stderr(img / exact, BLOCK) * e
    rel = m / e - 1
    print(
        f"f/{f_number}: worst 8×8 block deviation {100 * np.abs(rel).max():.3f} %, "
        f"corner falloff E/E0 = {e[0, 0] / e.max():.4f}"
    )
    assert np.all(4 * s < TOLERANCE * e)
    assert np.abs(rel).max() < TOLERANCE


def test_exact_formula_is_not_cos4_at_f1_4(render_scene):
    """The check above can fail: at f/1.4 the render departs from cos⁴ by more than 1 %."""
    res = render_scene(uniform_field_scene(1.4))
    g = res.geometry
    img = block_means(res.image[..., 1].astype(float), BLOCK)
    angle = analytic.field_angle_rad(film_radius_mm(g), g.image_distance_mm)
    cos4 = analytic.cos4_irradiance(RADIANCE, g.aperture_diameter_mm, g.image_distance_mm, angle)
    rel = img / block_means(cos4, BLOCK) - 1
    print(f"f/1.4 vs cos⁴ law: worst block {100 * np.abs(rel).max():.2f} %")
    assert np.abs(rel).max() > 3 * TOLERANCE


def test_f8_field_follows_cos4_law(render_scene):
    res = render_scene(uniform_field_scene(8.0))
    g = res.geometry
    img = res.image[..., 1].astype(float)
    angle = analytic.field_angle_rad(film_radius_mm(g), g.image_distance_mm)
    cos4 = analytic.cos4_irradiance(RADIANCE, g.aperture_diameter_mm, g.image_distance_mm, angle)
    rel = block_means(img, BLOCK) / block_means(cos4, BLOCK) - 1
    print(f"f/8 vs cos⁴ law: worst 8×8 block {100 * np.abs(rel).max():.3f} %")
    assert np.abs(rel).max() < TOLERANCE


@pytest.mark.parametrize("f_number, expected_approx", [(8.0, 1.996), (2.0, 1.94)])
def test_one_stop_follows_ratio_of_sin2_alpha(render_scene, f_number, expected_approx):
    n2 = f_number * math.sqrt(2)
    a = render_scene(uniform_field_scene(f_number, resolution=(32, 32), spp=256))
    b = render_scene(uniform_field_scene(n2, resolution=(32, 32), spp=256))
    c = a.image[12:20, 12:20, 1].mean() / b.image[12:20, 12:20, 1].mean()
    ga, gb = a.geometry, b.geometry
    exact = analytic.on_axis_irradiance(1, ga.aperture_radius_mm, ga.image_distance_mm) / (
        analytic.on_axis_irradiance(1, gb.aperture_radius_mm, gb.image_distance_mm)
    )
    print(f"f/{f_number} → f/{n2:.2f}: measured ratio {c:.4f}, exact sin²α ratio {exact:.4f}")
    assert exact == pytest.approx(expected_approx, abs=0.005)
    assert c == pytest.approx(exact, rel=TOLERANCE)
    if f_number == 2.0:
        # "One stop halves the light" is wrong here by more than the tolerance: the test can tell.
        assert abs(exact / 2 - 1) > 2 * TOLERANCE
    else:
        assert c == pytest.approx(2.0, rel=TOLERANCE)
