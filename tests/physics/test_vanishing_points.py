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
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lenssim import geometry
from lenssim.scene.loader import load_scene
from lenssim.validation.projective import strip_lines

SCENE = str(Path(__file__).resolve().parents[2] / "scenes" / "vanishing_points.yaml")
TOLERANCE_PX = 1.0
FAMILIES = {"z-rail": [0.0, 0.0, 1.0], "x-rail": [1.0, 0.0, 0.0], "post": [0.0, 1.0, 0.0]}
GROUND_NORMAL = [0.0, -1.0, 0.0]  # world y points down


def family_render(render_scene, loaded, name):
    data = loaded.scene.model_dump(mode="python", exclude_unset=True)
    data["objects"] = [o for o in data["objects"] if o.get("name") == name]
    return render_scene(data).image, len(data["objects"])


def test_parallel_lines_meet_at_K_R_d_and_the_horizon_is_K_invT_R_n(render_scene):
    loaded = load_scene(SCENE)
    geom = loaded.geometry()
    K, R = geom.K, geom.R
    W, H = geom.resolution
    measured = {}
    for name, d in FAMILIES.items():
        image, n_strips = family_render(render_scene, loaded, name)
        lines = strip_lines(image)
        assert len(lines) == n_strips, f"{name}: {len(lines)} strips found, {n_strips} in the scene"
        vp = geometry.intersect_lines(lines)
        true = geometry.from_homogeneous(geometry.vanishing_point(K, R, d))
        err = np.linalg.norm(geometry.from_homogeneous(vp) - true)
        print(
            f"{name:7s} d={d}: vanishing point {geometry.from_homogeneous(vp).round(3)} px, "
            f"K R d = {true.round(3)} px, error {err:.3f} px ({n_strips} lines)"
        )
        measured[name] = vp
        assert err < TOLERANCE_PX

    horizon = geometry.intersect(measured["z-rail"], measured["x-rail"])  # the line through both
    true_h = geometry.horizon_line(K, R, GROUND_NORMAL)
    # Where the true horizon crosses the image's left and right borders, and the measured
    # line's distance from those two points (the largest separation of the lines in the frame).
    ends = [geometry.from_homogeneous(geometry.intersect(true_h, [1.0, 0.0, -u])) for u in (0.0, W - 1.0)]
    sep = np.abs(geometry.line_distance_px(horizon, np.array(ends)))
    assert all(0 <= e[1] <= H - 1 for e in ends), "the horizon should cross the frame"
    print(f"horizon: distance from K^-T R n at the left and right borders {sep.round(4)} px")
    assert sep.max() < TOLERANCE_PX
    # The vertical vanishing point and the horizon are pole and polar for ω = (K Kᵀ)⁻¹.
    assert np.allclose(np.cross(geometry.horizon_line(K, R, [0, 1, 0]), true_h), 0, atol=1e-9)
