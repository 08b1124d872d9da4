"""The camera plugin's aperture is the Aperture of lenssim.optics.aperture, not a copy.

The plugin builds one Aperture from its properties and samples the polygon as a fan of the
Aperture's own vertices; these tests check the plugin's constants against that object and that
the lens points it generates lie in ``Aperture.contains`` and reach its vertices.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.optics.aperture import Aperture
from lenssim.units import MM2_PER_M2, MM_PER_M

RADIUS_M = 0.0125
BLADES, ROTATION_DEG = 5, 10.0

#: Lens points are float32 metres: |p| ≈ 1e-2 m carries ~1e-9 m of round-off; 1e-6 mm = 1e-9 m
#: is that, with margin for the fan's interpolation.
FLOAT32_MM = 1e-5

#: On a 64 × 64 grid of aperture samples the outermost lens point of each fan triangle has
#: r = √ξ ≥ 0.98 R and sits within 1/128 of the edge from a vertex: ≲ 4 % of R away from it.
VERTEX_REACH = 0.05


def _props(plugin_name: str, blades: int = BLADES) -> dict:
    return {
        "type": plugin_name,
        "model": "thin_lens",
        "fx": 100.0,
        "fy": 100.0,
        "cx": 3.5,
        "cy": 3.5,
        "image_distance_m": 0.05,
        "aperture_radius_m": RADIUS_M,
        "focus_distance_m": 2.0,
        "blades": blades,
        "blade_rotation_deg": ROTATION_DEG,
        "film": {"type": "hdrfilm", "width": 8, "height": 8},
    }


def _lens_points_mm(sensor, mi, scalar: bool, n: int = 64) -> np.ndarray:
    """Ray origins (camera frame = world: identity pose) for an n × n grid of aperture samples."""
    g = (np.arange(n) + 0.5) / n
    u, w = (a.ravel() for a in np.meshgrid(g, g))
    centre = mi.Point2f(0.5, 0.5)
    if scalar:
        pts = [
            list(sensor.sample_ray(0.0, 0.5, centre, mi.Point2f(float(a), float(b)))[0].o)
            for a, b in zip(u, w, strict=True)
        ]
        o = np.array(pts).T
    else:
        ray, _ = sensor.sample_ray(0.0, 0.5, centre, mi.Point2f(mi.Float(u), mi.Float(w)))
        o = np.array(ray.o)
    return MM_PER_M * o[:2].astype(np.float64)


@pytest.fixture(params=["llvm", "scalar_rgb"])
def plugin_variant(request):
    """The test variant (vectorised, drjit gathers) and scalar_rgb (Python indexing)."""
    name = request.getfixturevalue("variant") if request.param == "llvm" else "scalar_rgb"
    import mitsuba as mi

    from lenssim.rendering.renderer import set_variant

    previous = mi.variant()
    set_variant(name)
    yield mi, name.startswith("scalar")
    if previous is not None:
        set_variant(previous)


def test_plugin_polygon_is_the_aperture_of_its_properties(plugin_variant):
    mi, scalar = plugin_variant
    from lenssim.camera.plugin import PLUGIN_NAME, polygon_fan_m

    sensor = mi.load_dict(_props(PLUGIN_NAME))
    expected = Aperture(2 * MM_PER_M * RADIUS_M, BLADES, ROTATION_DEG)
    assert sensor.aperture == expected
    # The fan's vertices and the area are the Aperture's, not recomputed.
    xs, ys = polygon_fan_m(expected)
    assert (sensor._fan_x, sensor._fan_y) == (xs, ys)
    np.testing.assert_allclose(np.c_[xs[:-1], ys[:-1]] * MM_PER_M, expected.vertices_mm, rtol=1e-15)
    assert sensor._aperture_area_m2 == pytest.approx(expected.area_mm2 / MM2_PER_M2, rel=1e-15)
    assert all(type(v) is float for v in xs + ys)  # no numpy scalars in the ray path

    # The lens points it generates lie in the analytic polygon and reach its vertices.
    p = _lens_points_mm(sensor, mi, scalar, n=64 if not scalar else 24)
    assert (expected.signed_distance_mm(p[0], p[1]) <= FLOAT32_MM).all()
    assert analytic.polygon_contains(
        p[0] * (1 - 1e-6), p[1] * (1 - 1e-6), expected.radius_mm, BLADES, ROTATION_DEG
    ).all()
    if not scalar:
        for vx, vy in expected.vertices_mm:
            nearest = np.hypot(p[0] - vx, p[1] - vy).min()
            assert nearest < VERTEX_REACH * expected.radius_mm


def test_plugin_circle_has_no_fan_and_the_circle_area(plugin_variant):
    mi, _ = plugin_variant
    from lenssim.camera.plugin import PLUGIN_NAME

    sensor = mi.load_dict(_props(PLUGIN_NAME, blades=0))
    assert sensor.aperture == Aperture(2 * MM_PER_M * RADIUS_M, 0, ROTATION_DEG)
    assert sensor._fan_x == [] and sensor._fan_y == []
    assert sensor._aperture_area_m2 == pytest.approx(np.pi * RADIUS_M**2, rel=1e-15)
