"""Optical (mechanical) vignetting: a front stop in front of the lens, against quadrature.

The checks (8×8 blocks of a uniform emitter within 1 % or 4σ of the quadrature of cos⁴θ/v² over
aperture ∩ the stop's accepted disc at f/1.4 and f/4, the cat's-eye bokeh within 3 % of the
circle–circle overlap, two stops as their intersection) are defined once, in
``lenssim/validation/registry/optical_vignetting.py``, and run both here and by
``lenssim validate``; these tests assert that every record passed and print what was measured
(``pytest -s``). The f/1.4 and f/4 renders are shared between their three checks.
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.optical_vignetting import BARREL_F_NUMBERS, CATS_EYE_POINTS


@pytest.mark.parametrize("f_number", list(BARREL_F_NUMBERS))
def test_block_irradiance_matches_aperture_stop_overlap_integral(render_scene, f_number):
    assert_passed(run_check(f"optical_vignetting.blocks[f/{f_number:g}]", render_scene))


def test_vignetting_grows_with_the_aperture(render_scene):
    """Fraction of the natural-vignetting light removed by the stop, f/1.4 vs f/4, at the corners."""
    assert_passed(run_check("optical_vignetting.grows-with-aperture", render_scene))


def test_the_check_sees_a_missing_stop(render_scene):
    """Against natural vignetting alone the f/1.4 render fails the same block check (a record of
    the f/1.4 block check)."""
    result = run_check("optical_vignetting.blocks[f/1.4]", render_scene)
    missing = [r for r in result.records if "natural vignetting alone" in r.quantity]
    assert len(missing) == 1 and missing[0].passed and missing[0].measured > 0.1


@pytest.mark.parametrize("case", list(CATS_EYE_POINTS), ids=list(CATS_EYE_POINTS))
def test_cats_eye_bokeh_is_the_aperture_stop_overlap(render_scene, case):
    assert_passed(run_check(f"optical_vignetting.cats-eye[{case}]", render_scene))


def test_two_stops_clip_as_their_intersection(render_scene):
    """A list of stops: a ray must pass every one (same block criterion, 1 % or 4σ)."""
    assert_passed(run_check("optical_vignetting.two-stops", render_scene))
