"""Reciprocity: f/2.8 at 1/500 s and f/11 at 1/30 s give (nearly) the same exposure, different blur.

The check (the electron ratio within 0.5 % of the exact sin²α·T ratio of
:func:`lenssim.optics.analytic.reciprocity_ratio` and more than 2 % from the naive T/N²; the ball's
streak fx·v·T/Z within 2 % at 1/30 s, under a fifth of it at 1/500 s) and the derivation of its
tolerances are defined once, in ``lenssim/validation/registry/reciprocity.py``, and run both here
and by ``lenssim validate``; this test asserts that every record passed and prints what was
measured (``pytest -s``).
"""

from __future__ import annotations

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.reciprocity import RATIO_TOLERANCE, STREAK_TOLERANCE


def test_f2_8_at_1_500_and_f11_at_1_30_give_the_exact_exposure_ratio_and_different_blur(render_scene):
    result = run_check("reciprocity", render_scene)
    assert [r.tolerance for r in result.records] == [
        RATIO_TOLERANCE,
        4 * RATIO_TOLERANCE,
        STREAK_TOLERANCE,
        0.2,
    ]
    assert_passed(result)
