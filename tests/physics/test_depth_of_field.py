"""Depth of field: the blur of a defocused edge against the thin-lens circle of confusion.

The check (c = A·v₁·|1/S₁ − 1/S₂|, the edge fit, the tolerance of 2 % or 0.3 px and its noise
derivation) is defined once, in ``lenssim/validation/registry/depth_of_field.py``, and run both
here and by ``lenssim validate``; these tests assert that every record it returns passed and print
what it measured (``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.depth_of_field import DEPTHS_M


@pytest.mark.parametrize("depth_m", list(DEPTHS_M))
def test_edge_blur_matches_circle_of_confusion(render_scene, depth_m):
    result = run_check(f"depth_of_field[{depth_m}]", render_scene)
    expected_px = result.records[0].analytic
    assert result.records[0].tolerance == max(0.02 * expected_px, 0.3)
    assert_passed(result)


def test_in_focus_edge_is_sharp(render_scene):
    assert_passed(run_check("depth_of_field[in-focus]", render_scene))
