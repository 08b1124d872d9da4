"""Perspective projection u ~ K [R|t] X, checked against OpenCV's ``cv2.projectPoints``.

Small emissive spheres at known world points are rendered through an ideal pinhole with a general
K (fx ≠ fy, off-centre principal point, and in one case skew) under a rotated and translated pose
given as OpenCV extrinsics. The intensity-weighted centroid of each sphere's image is compared
with OpenCV's projection of its centre (an independent implementation of the same model).

Tolerance: 0.1 px (the issue's). Two effects sit far below it and are bounded here:
* a sphere of angular radius ρ at field angle θ images as an ellipse whose centre lies
  f·tanθ·sin²ρ/(cos²θ − sin²ρ) outward of the projected centre (the image of a sphere is a conic);
  with r = 1 cm at ≥ 1.8 m (ρ ≤ 0.0056) and tanθ ≤ 0.5 that is ≤ 0.013 px;
* Monte Carlo noise: only the ~25 edge pixels of a ~3.5 px-radius disc are noisy, each with
  σ = √(p(1 − p)/spp) ≤ 0.5/√spp; at 256 spp the centroid's σ is ≈ √25·0.031·3.5/40 ≈ 0.014 px.
  Quick runs keep 256 spp: at 64 spp σ ≈ 0.028 px would leave under 4σ to the tolerance.
Radiance mode is used so that the cos⁴ falloff does not tilt the weights across a blob.

OpenCV's ``projectPoints`` ignores K[0, 1] (its model has no skew), so for the skewed case it
projects to normalised coordinates (K = I) and the skewed K is applied to those by hand.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from lenssim.validation.measure import blob_centroids
from lenssim.validation.registry import Check, add, compare, say
from lenssim.validation.registry._cache import PerRender

TOLERANCE_PX = 0.1
RADIUS_M = 0.01
W, H = 640, 480
TEST = "tests/physics/test_projection.py"
SOURCE = "OpenCV cv2.projectPoints; Hartley & Zisserman §6.1; docs/physics.md (Conventions)"

POINTS = np.array(
    [
        [0.0, 0.0, 3.0],
        [0.45, 0.2, 2.6],
        [-0.5, -0.3, 3.4],
        [0.3, -0.4, 2.2],
        [-0.35, 0.35, 2.8],
        [0.6, -0.1, 3.8],
        [-0.2, 0.1, 1.9],
    ]
)

CASES = {
    "fx!=fy,off-centre": (820.0, 760.0, 337.3, 251.8, 0.0),
    "with-skew": (800.0, 830.0, 301.6, 229.4, 35.0),
}


def _cv2():
    import cv2

    return cv2


def pose():
    rvec = np.array([0.08, -0.15, 0.05])
    R, _ = _cv2().Rodrigues(rvec)
    t = np.array([0.05, -0.03, 0.12])
    return rvec, R, t


def projection_scene(fx, fy, cx, cy, skew):
    _, R, t = pose()
    # Place the spheres so they sit in front of the rotated camera: points given in camera-ish
    # coordinates are mapped to the world with the inverse pose.
    world = (POINTS - t) @ R
    return world, {
        "name": "projection",
        "render": {"spp": 256, "seed": 3, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 6.4, "resolution": [W, H]},
            "intrinsics": {"fx": fx, "fy": fy, "cx": cx, "cy": cy, "skew": skew},
            "pose": {"R": R.tolist(), "t": t.tolist()},
            "radiometry": "radiance",
        },
        "objects": [
            {"type": "sphere", "center": p.tolist(), "radius": RADIUS_M, "emission": 1.0} for p in world
        ],
    }


def cv2_project(world, rvec, t, K):
    """OpenCV's projection; with skew, through normalised coordinates (projectPoints has none)."""
    cv2 = _cv2()
    if K[0, 1] == 0:
        uv, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, K, None)
        return uv.reshape(-1, 2)
    xy, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, t, np.eye(3), None)
    xy = xy.reshape(-1, 2)
    return np.column_stack([K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2], K[1, 1] * xy[:, 1] + K[1, 2]])


_RENDERS = PerRender()  # keyed by the render callable itself (see _cache)


def _rendered(render, case):
    """The render of ``CASES[case]`` (once per ``render`` callable: the error-would-be-seen check
    measures the same image against a wrong K)."""
    key = (render, case)
    if key not in _RENDERS:
        _RENDERS[key] = render(projection_scene(*CASES[case])[1])
    return _RENDERS[key]


def centroids_vs_cv2(render, quick, *, fx, fy, cx, cy, skew):
    world, _ = projection_scene(fx, fy, cx, cy, skew)
    res = _rendered(render, next(k for k, v in CASES.items() if v == (fx, fy, cx, cy, skew)))
    rvec, _, t = pose()
    K = np.array([[fx, skew, cx], [0, fy, cy], [0, 0, 1]])
    expected = cv2_project(world, rvec, t, K)
    in_view = np.all((expected > 10) & (expected < [W - 10, H - 10]))
    measured = blob_centroids(res.image, expected, window_px=8)
    err = np.hypot(*(measured - expected).T)
    say(f"skew={skew}: centroid − cv2.projectPoints: max {err.max():.4f} px, mean {err.mean():.4f} px")
    own = float(np.abs(res.geometry.project(world) - expected).max())
    return [
        compare(
            f"max centroid error, {len(world)} spheres (skew {skew:g} px)",
            err.max(),
            analytic=0.0,
            tolerance=TOLERANCE_PX,
            kind="abs",
            unit="px",
        ),
        compare("points in view (10 px margin)", float(in_view), tolerance=0.5, kind="above"),
        # Our own K[R|t] (used by `lenssim info`) agrees with OpenCV to rounding.
        compare(
            "lenssim's K[R|t] vs cv2.projectPoints",
            own,
            analytic=0.0,
            tolerance=1e-9,
            kind="abs",
            unit="px",
            formula="u ~ K[R|t]X",
        ),
    ]


def error_would_be_seen(render, quick):
    """A half-pixel principal-point mistake must fail the 0.1 px check: the test can fail."""
    world, _ = projection_scene(*CASES["fx!=fy,off-centre"])
    res = _rendered(render, "fx!=fy,off-centre")
    rvec, _, t = pose()
    K_wrong = np.array([[820.0, 0, 337.8], [0, 760.0, 251.8], [0, 0, 1]])
    wrong = cv2_project(world, rvec, t, K_wrong)
    measured = blob_centroids(res.image, wrong, window_px=8)
    return [
        compare(
            "max centroid error against a K with cx 0.5 px off (must exceed the tolerance)",
            np.hypot(*(measured - wrong).T).max(),
            tolerance=TOLERANCE_PX,
            kind="above",
            unit="px",
        )
    ]


for _case, (_fx, _fy, _cx, _cy, _skew) in CASES.items():
    add(
        Check(
            name=f"projection[{_case}]",
            area="Projection",
            quantity=(
                "sphere centroids, fx ≠ fy, off-centre (cx, cy), rotated + translated pose"
                if _skew == 0
                else f"sphere centroids with skew s = {_skew:g} px"
            ),
            formula="cv2.projectPoints" if _skew == 0 else "K applied to OpenCV's normalised projection",
            source=SOURCE,
            tolerance="0.1 px (the issue's); conic-centre bias ≤ 0.013 px, centroid σ ≈ 0.014 px at 256 spp",
            test=TEST,
            fn=partial(centroids_vs_cv2, fx=_fx, fy=_fy, cx=_cx, cy=_cy, skew=_skew),
        )
    )

add(
    Check(
        name="projection[error-would-be-seen]",
        area="Projection",
        quantity="a half-pixel principal-point error is detected",
        formula="cv2.projectPoints with cx + 0.5 px",
        source=SOURCE,
        tolerance="must exceed 0.1 px (the check can fail)",
        test=TEST,
        fn=error_would_be_seen,
    )
)
