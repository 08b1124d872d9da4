"""Colour through the whole sensor chain: a rendered ColorChecker against CIE colorimetry.

The checks (the rendered chart through Nikon 5100 sensitivities, D65, noise on and off: ΔE2000
mean ≤ 2.0, max ≤ 5.0, neutrals ≤ 1.0; the white patch neutral under A, D50, FL2 and D65 after
Bradford adaptation, |a*|, |b*| ≤ 1; the chart under A within mean ΔE2000 2.5 of its adapted
colours), their design notes and the derivation of their tolerances are defined once, in
``lenssim/validation/registry/colorchecker.py``, and run both here and by ``lenssim validate``;
these tests assert that every record passed and print what was measured (``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.colorchecker import ILLUMINANTS, MAX_LIMIT, MEAN_LIMIT, NEUTRAL_LIMIT

assert (MEAN_LIMIT, MAX_LIMIT, NEUTRAL_LIMIT) == (2.0, 5.0, 1.0)  # the limits (#4 §3)


def test_rendered_colorchecker_meets_the_delta_e2000_limits(render_scene):
    assert_passed(run_check("colour.colorchecker[D65]", render_scene))


@pytest.mark.parametrize("illuminant", list(ILLUMINANTS))
def test_white_patch_is_neutral_in_the_output_under_each_illuminant(render_scene, illuminant):
    """White-balanced for its illuminant and adapted (Bradford) to D65, the white patch reads
    |a*|, |b*| ≤ 1, within 0.4 of the fit's own prediction."""
    assert_passed(run_check(f"colour.white-neutral[{illuminant}]", render_scene))


def test_chart_under_a_matches_its_colours_adapted_to_d65(render_scene):
    """Illuminant A: mean ΔE2000 of the 24 patches against their XYZ under A adapted to D65."""
    assert_passed(run_check("colour.chart-under-A", render_scene))
