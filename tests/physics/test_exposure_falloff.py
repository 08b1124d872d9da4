"""Exposure and natural vignetting: a uniform emitter filling the view, against exact radiometry.

The checks (E = πL·sin²α on axis, the exact disc formula over the field, the cos⁴ law at f/8 and
not at f/1.4, one stop as the ratio of sin²α; the 1 % tolerance and the 4σ noise bound each
asserts) are defined once, in ``lenssim/validation/registry/exposure.py``, and run both here and
by ``lenssim validate``; these tests assert that every record passed and print what was measured
(``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.exposure import F_NUMBERS, ONE_STOP, TOLERANCE

assert TOLERANCE == 0.01  # the 1 %


@pytest.mark.parametrize("f_number", list(F_NUMBERS))
def test_centre_irradiance_is_pi_L_sin2_alpha(render_scene, f_number):
    assert_passed(run_check(f"exposure.centre[f/{f_number:g}]", render_scene))


@pytest.mark.parametrize("f_number", list(F_NUMBERS))
def test_whole_field_follows_exact_disc_formula(render_scene, f_number):
    assert_passed(run_check(f"exposure.field[f/{f_number:g}]", render_scene))


def test_exact_formula_is_not_cos4_at_f1_4(render_scene):
    """The check above can fail: at f/1.4 the render departs from cos⁴ by more than 1 %."""
    assert_passed(run_check("exposure.not-cos4[f/1.4]", render_scene))


def test_f8_field_follows_cos4_law(render_scene):
    assert_passed(run_check("exposure.cos4[f/8]", render_scene))


@pytest.mark.parametrize("f_number, expected_approx", list(ONE_STOP.items()))
def test_one_stop_follows_ratio_of_sin2_alpha(render_scene, f_number, expected_approx):
    assert_passed(run_check(f"exposure.one-stop[f/{f_number:g}]", render_scene))
