"""Motion blur with a global shutter: a panning camera, a translating camera, a moving sphere, and
the energy of the time integral (``docs/physics.md``, "Time during the exposure").

The checks (the pan box fx·(tan θ₀ − tan(θ₀ − ωT)), the parallax streaks fx·v·T/Z, the moving
sphere's streak with either shutter, all within the issue's 2 %; the frame's Σ E·T unchanged
within 4σ by four motions), the streak measurement and the derivations of their tolerances are
defined once, in ``lenssim/validation/registry/motion_blur.py``, and run both here and by
``lenssim validate``; these tests assert that every record passed and print what was measured
(``pytest -s``).
"""

from __future__ import annotations

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.motion_blur import ENERGY_SIGMAS, STREAK_TOLERANCE


def _streak_check(name, render_scene, n_streaks):
    result = run_check(name, render_scene)
    assert [r.tolerance for r in result.records[:n_streaks]] == [STREAK_TOLERANCE] * n_streaks
    assert all(r.kind == "rel" for r in result.records[:n_streaks])
    assert_passed(result)
    return result


def test_panning_camera_smears_a_bar_into_a_box_of_fx_tan_difference(render_scene):
    _streak_check("motion_blur.pan", render_scene, 1)


def test_translating_camera_streaks_points_by_parallax(render_scene):
    _streak_check("motion_blur.translation", render_scene, 2)


def test_moving_sphere_streak_is_its_projected_displacement_global_and_rolling(render_scene):
    result = _streak_check("motion_blur.moving-sphere", render_scene, 2)
    assert result.records[2].tolerance == 39.5  # ≥ 40 slices


def test_motion_leaves_the_total_irradiance_time_of_an_in_frame_emitter_unchanged(render_scene):
    result = run_check("motion_blur.energy", render_scene)
    assert len(result.records) == 8
    for r in result.records[::2]:
        assert f"± {ENERGY_SIGMAS:g} σ" in r.quantity
    assert_passed(result)
