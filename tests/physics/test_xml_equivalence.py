"""An existing Mitsuba scene through lenssim's camera (``docs/scene-format.md``, Mitsuba scenes).

The checks (radiance mode with ``camera.match_scene_sensor`` equals Mitsuba's own render of
``scenes/xml/cornell_box.xml`` within Monte Carlo noise, for its ``perspective`` sensor and for a
``thinlens``; irradiance mode scales by the exact disc law per pixel; each with its can-fail
counter-check) and their noise-derived tolerances are defined once, in
``lenssim/validation/registry/xml_equivalence.py``, and run both here and by ``lenssim
validate``; these tests assert that every record passed and print what was measured
(``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.xml_equivalence import MAX_Z


def _z_tolerances(result):
    assert [(r.kind, r.tolerance) for r in result.records[:4]] == [
        ("below", MAX_Z),
        ("above", 0.6),
        ("below", 1.6),
        ("above", MAX_Z),
    ]


@pytest.mark.parametrize("sensor", ["perspective", "thinlens"])
def test_radiance_mode_equals_mitsubas_render_of_the_xml(render_scene, sensor):
    result = run_check(f"xml.radiance[{sensor}]", render_scene)
    _z_tolerances(result)
    assert_passed(result)


def test_irradiance_mode_scales_by_the_exact_disc_law(render_scene):
    result = run_check("xml.irradiance-disc-law", render_scene)
    _z_tolerances(result)
    assert_passed(result)
