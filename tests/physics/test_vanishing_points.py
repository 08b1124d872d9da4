"""Vanishing points and the horizon on a render: v ~ K·R·d, l ~ K⁻ᵀ·R·n (docs/calibration.md).

The check (each family's vanishing point, from lines fitted to its rendered strips, within 1 px
of K·R·d; the horizon through the ground families' vanishing points within 1 px of K⁻ᵀ·R·n at
the frame's borders) and the derivation of its tolerance are defined once, in
``lenssim/validation/registry/vanishing_points.py``, and run both here and by ``lenssim
validate``; this test asserts that every record passed and prints what was measured
(``pytest -s``).
"""

from __future__ import annotations

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.vanishing_points import FAMILIES, TOLERANCE_PX


def test_parallel_lines_meet_at_K_R_d_and_the_horizon_is_K_invT_R_n(render_scene):
    result = run_check("vanishing_points", render_scene)
    assert len(result.records) == 2 * len(FAMILIES) + 3
    assert [r.tolerance for r in result.records[: 2 * len(FAMILIES) : 2]] == [TOLERANCE_PX] * len(FAMILIES)
    assert result.records[2 * len(FAMILIES)].tolerance == TOLERANCE_PX
    assert_passed(result)
