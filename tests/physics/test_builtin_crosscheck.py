"""Independent cross-check: in radiance mode the lenssim camera renders what Mitsuba's own
``perspective`` and ``thinlens`` sensors render (same fov, aperture radius, focus distance, pose).

The check (8×8 block z-scores with σ from two seeds, max |z| < 5, rms 0.6–1.6, and a one-pixel
shift that must fail) is defined once, in ``lenssim/validation/registry/crosscheck.py``, and run
both here and by ``lenssim validate``; these tests assert that every record passed and print what
was measured (``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.crosscheck import CASES, MAX_Z

assert MAX_Z == 5.0


@pytest.mark.parametrize("model, builtin", list(CASES.items()))
def test_lenssim_camera_matches_mitsuba_builtin(render_scene, model, builtin):
    assert_passed(run_check(f"crosscheck[{model}-{builtin}]", render_scene))
