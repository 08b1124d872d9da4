"""Perspective projection u ~ K [R|t] X, checked against OpenCV's ``cv2.projectPoints``.

The check itself (scene, measurement, 0.1 px tolerance and its derivation) is defined once, in
``lenssim/validation/registry/projection.py``, and run both here and by ``lenssim validate``;
these tests assert that every record it returns passed and print what it measured (``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.projection import CASES, TOLERANCE_PX

pytest.importorskip("cv2")


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_rendered_centroids_match_cv2_projectPoints(render_scene, case):
    result = run_check(f"projection[{case}]", render_scene)
    assert result.records[0].tolerance == TOLERANCE_PX
    assert_passed(result)


def test_projection_error_would_be_seen(render_scene):
    """A half-pixel principal-point mistake must fail the 0.1 px check: the test can fail."""
    assert_passed(run_check("projection[error-would-be-seen]", render_scene))
