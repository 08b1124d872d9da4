"""Homography estimation and rectification on renders (docs/calibration.md, "Homographies").

The check (the 43° view of scenes/homography.yaml warped by the normalised-DLT homography of its
four measured corners matches the fronto-parallel render, PSNR ≥ 30 dB; the true-pose
plane-induced homography maps the corners within 0.25 px; unrectified the views differ, < 20 dB)
and the derivation of its tolerances are defined once, in
``lenssim/validation/registry/homography.py``, and run both here and by ``lenssim validate``;
this test asserts that every record passed and prints what was measured (``pytest -s``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from lenssim.validation.projective import smooth_target_texture
from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.homography import CORNER_TOL_PX, PSNR_MIN_DB, UNRECTIFIED_MAX_DB

ROOT = Path(__file__).resolve().parents[2]


def test_rectified_view_matches_the_fronto_parallel_render(render_scene):
    result = run_check("homography.rectification", render_scene)
    assert [(r.kind, r.tolerance) for r in result.records] == [
        ("above", PSNR_MIN_DB - 1e-12),
        ("abs", CORNER_TOL_PX),
        ("abs", CORNER_TOL_PX),
        ("below", UNRECTIFIED_MAX_DB),
    ]
    assert_passed(result)


def test_target_texture_is_the_generators_output():
    """scenes/textures/homography_target.png is smooth_target_texture(); regenerate it with
    ``Image.fromarray(smooth_target_texture()).save(...)`` if the generator changes."""
    stored = np.asarray(Image.open(ROOT / "scenes" / "textures" / "homography_target.png").convert("RGB"))
    assert np.array_equal(stored, smooth_target_texture())
