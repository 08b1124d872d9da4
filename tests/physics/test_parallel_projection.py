"""Orthographic and weak-perspective projection, and parallel lines in parallel and perspective views.

The checks (sphere centroids within 0.1 px of u = cx + X·W/view_width_m (orthographic) and
u = cx + fx·X/Z₀ (weak perspective), more than 1 px from the perspective projection; the angle
between two parallel rails within 1 mrad of the formula's, 0 in the parallel models and > 50 mrad
under perspective) and the derivations of their tolerances are defined once, in
``lenssim/validation/registry/parallel_projection.py``, and run both here and by ``lenssim
validate``; these tests assert that every record passed and print what was measured
(``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.parallel_projection import ANGLE_TOLERANCE_RAD, TOLERANCE_PX


@pytest.mark.parametrize("model", ["orthographic", "weak_perspective"])
def test_sphere_centroids_follow_the_parallel_formula_at_several_depths(render_scene, model):
    result = run_check(f"parallel.centroids[{model}]", render_scene)
    assert [r.tolerance for r in result.records] == [TOLERANCE_PX, 1e-9, 10 * TOLERANCE_PX]
    assert_passed(result)


@pytest.mark.parametrize("model", ["orthographic", "weak_perspective", "pinhole"])
def test_parallel_lines_stay_parallel_only_in_the_parallel_models(render_scene, model):
    result = run_check(f"parallel.rails[{model}]", render_scene)
    assert result.records[0].tolerance == ANGLE_TOLERANCE_RAD
    assert result.records[1].kind == ("above" if model == "pinhole" else "abs")
    assert_passed(result)
