"""Vanishing points and the horizon on a render: v ~ K·R·d, l ~ K⁻ᵀ·R·n (docs/calibration.md).

scenes/vanishing_points.yaml holds three families of parallel 3D lines (rails along world z and
x on the ground, posts along world y), drawn as 3 cm emissive strips. Each family is rendered on
its own (so that no two strips of the image touch), a line is fitted to every strip's centre
(lenssim.validation.projective.strip_lines), and the family's vanishing point is the
least-squares intersection of its lines. The horizon is the line through the two ground
families' vanishing points.

Tolerance: 1 px (the issue's). The strips' centre lines are fitted from ~100–300 cross-section
centroids, each good to a few hundredths of a pixel (antialiasing at 16 stratified spp), so a
line's offset is known to ~0.005 px and its direction to ~0.05 mrad; extrapolated over the
≤ 450 px from the strips to their vanishing point that is ≲ 0.1 px, and intersecting four or five
lines averages further.

Quick runs keep these settings (three 640×480 renders at 16 spp, about half a second).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lenssim import geometry
from lenssim.validation.projective import strip_lines
from lenssim.validation.registry import Check, add, compare, say

SCENE = Path(__file__).resolve().parents[3] / "scenes" / "vanishing_points.yaml"
TOLERANCE_PX = 1.0
FAMILIES = {"z-rail": [0.0, 0.0, 1.0], "x-rail": [1.0, 0.0, 0.0], "post": [0.0, 1.0, 0.0]}
GROUND_NORMAL = [0.0, -1.0, 0.0]  # world y points down
TEST = "tests/physics/test_vanishing_points.py"
SOURCE = "Hartley & Zisserman §8.6 (vanishing points and lines); docs/calibration.md"


def family_data(loaded, name: str) -> dict:
    """The scene with only the strips of family ``name``."""
    data = loaded.scene.model_dump(mode="python", exclude_unset=True)
    data["objects"] = [o for o in data["objects"] if o.get("name") == name]
    return data


def vanishing_points_and_horizon(render, quick):
    from lenssim.scene.loader import load_scene

    loaded = load_scene(SCENE)
    geom = loaded.geometry()
    K, R = geom.K, geom.R
    W, H = geom.resolution
    measured = {}
    records = []
    for name, d in FAMILIES.items():
        data = family_data(loaded, name)
        n_strips = len(data["objects"])
        lines = strip_lines(render(data).image)
        vp = geometry.intersect_lines(lines)
        true = geometry.from_homogeneous(geometry.vanishing_point(K, R, d))
        err = float(np.linalg.norm(geometry.from_homogeneous(vp) - true))
        say(
            f"{name:7s} d={d}: vanishing point {geometry.from_homogeneous(vp).round(3)} px, "
            f"K R d = {true.round(3)} px, error {err:.3f} px ({n_strips} lines)"
        )
        measured[name] = vp
        records += [
            compare(
                f"{name} vanishing point (d = {d}), distance from K·R·d",
                err,
                analytic=0.0,
                tolerance=TOLERANCE_PX,
                kind="abs",
                unit="px",
            ),
            compare(
                f"{name}: strips found in the render ({n_strips} in the scene)",
                len(lines),
                analytic=n_strips,
                tolerance=0.5,
                kind="abs",
                formula="one fitted line per strip",
            ),
        ]

    horizon = geometry.intersect(measured["z-rail"], measured["x-rail"])  # the line through both
    true_h = geometry.horizon_line(K, R, GROUND_NORMAL)
    # Where the true horizon crosses the image's left and right borders, and the measured
    # line's distance from those two points (the largest separation of the lines in the frame).
    ends = [geometry.from_homogeneous(geometry.intersect(true_h, [1.0, 0.0, -u])) for u in (0.0, W - 1.0)]
    sep = np.abs(geometry.line_distance_px(horizon, np.array(ends)))
    crosses = all(0 <= e[1] <= H - 1 for e in ends)
    say(f"horizon: distance from K^-T R n at the left and right borders {sep.round(4)} px")
    # The vertical vanishing point and the horizon are pole and polar for ω = (K Kᵀ)⁻¹.
    pole_polar = float(np.abs(np.cross(geometry.horizon_line(K, R, [0, 1, 0]), true_h)).max())
    records += [
        compare(
            "horizon: max distance from K⁻ᵀ·R·n at the frame's borders",
            float(sep.max()),
            analytic=0.0,
            tolerance=TOLERANCE_PX,
            kind="abs",
            unit="px",
            formula="l ~ K⁻ᵀ·R·n, n = (0, −1, 0)",
        ),
        compare("the true horizon crosses the frame", float(crosses), tolerance=0.5, kind="above"),
        compare(
            "pole–polar identity of the vertical vanishing point and the horizon",
            pole_polar,
            tolerance=1e-9,
            kind="below",
            formula="l × K⁻ᵀ·R·(0, 1, 0) = 0",
        ),
    ]
    return records


add(
    Check(
        name="vanishing_points",
        area="Vanishing points and homographies",
        quantity="vanishing points of three families of parallel lines and the horizon",
        formula="v ~ K·R·d, l ~ K⁻ᵀ·R·n",
        source=SOURCE,
        tolerance="1 px (the issue's): line offsets ~0.005 px, directions ~0.05 mrad, "
        "≲ 0.1 px at the vanishing point",
        test=TEST,
        fn=vanishing_points_and_horizon,
    )
)
