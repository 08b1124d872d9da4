"""Bladed apertures: the bokeh of a defocused point is the aperture polygon.

The checks (bokeh area and corner orientation of 5-, 6-, 7-bladed apertures, the light of bladed
vs circular apertures against ∫cos⁴, the edge blur across a triangle aperture, a half-open mask;
tolerances of issue 3: area 2 %, orientation 2°, light 1 %, widths 2 %) are defined once, in
``lenssim/validation/registry/bokeh.py``, and run both here and by ``lenssim validate``; these
tests assert that every record passed and print what was measured (``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.bokeh import LIGHT_BLADES, LIGHT_F_NUMBERS, POLYGON_CASES


@pytest.mark.parametrize("case", list(POLYGON_CASES), ids=list(POLYGON_CASES))
def test_bokeh_of_defocused_point_is_the_aperture_polygon(render_scene, case):
    assert_passed(run_check(f"bokeh.polygon[{case}]", render_scene))


@pytest.mark.parametrize("blades", list(LIGHT_BLADES))
@pytest.mark.parametrize("f_number", list(LIGHT_F_NUMBERS))
def test_bladed_aperture_passes_its_area_ratio_of_light(render_scene, blades, f_number):
    """On axis the ratio is that of ∫ cos⁴θ dA over polygon and circle; it equals the area ratio
    only as the aperture shrinks (at f/5.6 within 0.2 %)."""
    assert_passed(run_check(f"bokeh.light[{blades}-blades,f/{f_number:g}]", render_scene))


def test_edge_blur_scales_with_polygon_width_in_that_direction(render_scene):
    """An edge blurs over the polygon's projection onto the edge normal (× the defocus k)."""
    assert_passed(run_check("bokeh.edge-blur[triangle]", render_scene))


def test_aperture_mask_is_sampled_in_proportion_to_its_transmission(render_scene):
    """A mask open only on the camera's +x half: a half-square bokeh and 2/π of the light."""
    assert_passed(run_check("bokeh.mask[half]", render_scene))
