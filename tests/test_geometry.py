"""lenssim.geometry on the lectures' worked examples (docs/calibration.md, "Homogeneous coordinates")."""

from __future__ import annotations

import numpy as np
import pytest

from lenssim import geometry as g

EXACT = 1e-12  # double-precision round-off on numbers of order one


def test_lines_y2_and_x1_meet_at_1_2():
    """Slide example: [0, 1, −2] × [1, 0, −1] ∝ (1, 2, 1), the point (1, 2)."""
    p = g.intersect([0, 1, -2], [1, 0, -1])
    print("[0,1,-2] x [1,0,-1] =", p)
    assert np.allclose(p / p[2], [1, 2, 1], atol=EXACT)
    assert np.allclose(g.from_homogeneous(p), [1, 2], atol=EXACT)


def test_parallel_lines_meet_at_infinity_in_their_direction():
    """x = 1 and x = 2 meet at (0, 1, 0): w = 0, the direction of the lines (along y)."""
    p = g.intersect([1, 0, -1], [1, 0, -2])
    print("x=1 and x=2 meet at", p)
    assert p[2] == 0 and g.is_at_infinity(p)
    assert abs(p[0]) < EXACT and abs(p[1]) > 0
    # Two parallel lines y = 2x + c share their point at infinity with point_at_infinity([1, 2]).
    q = g.intersect(g.line_through([0, 0], [1, 2]), g.line_through([0, 3], [1, 5]))
    assert q[2] == 0
    assert np.allclose(np.cross(q, g.point_at_infinity([1, 2])), 0, atol=EXACT)


def test_line_through_two_points_contains_both():
    """l = p × q; lᵀp = lᵀq = 0. (1, 2), (3, 4): x − y + 1 = 0."""
    line = g.line_through([1, 2], [3, 4])
    assert np.allclose(line / line[0], [1, -1, 1], atol=EXACT)
    assert abs(line @ [1, 2, 1]) < EXACT and abs(line @ [3, 4, 1]) < EXACT
    assert np.allclose(abs(g.line_distance_px(line, [[0, 0]])), [1 / np.sqrt(2)], atol=EXACT)


def test_point_at_infinity_lies_on_every_line_of_its_direction():
    d = [3.0, -1.0]
    for c in (-5.0, 0.0, 2.5):
        line = g.line_through([0, c], [3, c - 1])
        assert abs(line @ g.point_at_infinity(d)) < EXACT


def test_least_squares_intersection_of_three_concurrent_lines():
    p = [2.0, -1.0]
    lines = [g.line_through(p, q) for q in ([5, 5], [-3, 0], [2, 7])]
    assert np.allclose(g.from_homogeneous(g.intersect_lines(lines)), p, atol=1e-9)


def test_2d_rigid_motion_composition_and_inverse():
    """Rotate by 90° about the origin, then translate by (1, 0): (1, 0) ↦ (0, 1) ↦ (1, 1)."""
    T = g.compose(g.rigid_2d(0.0, [1, 0]), g.rigid_2d(np.pi / 2, [0, 0]))
    assert np.allclose(T @ [1, 0, 1], [1, 1, 1], atol=EXACT)
    assert np.allclose(T, g.rigid_2d(np.pi / 2, [1, 0]), atol=EXACT)
    assert np.allclose(g.invert_rigid(T) @ T, np.eye(3), atol=EXACT)
    assert np.allclose(g.invert_rigid(T), np.linalg.inv(T), atol=EXACT)


def test_3d_rigid_inverse_gives_the_camera_centre():
    """world_from_camera = invert(camera_from_world); its translation is C = −Rᵀ t."""
    R = g.rotation_from_euler(0.3, -0.2, 0.9)
    t = np.array([0.5, -1.0, 4.0])
    world_from_camera = g.invert_rigid(g.rigid_3d(R, t))
    assert np.allclose(world_from_camera[:3, 3], -R.T @ t, atol=EXACT)
    assert np.allclose(g.compose(world_from_camera, g.rigid_3d(R, t)), np.eye(4), atol=EXACT)


@pytest.mark.parametrize("axis,fn", [(0, g.rot_x), (1, g.rot_y), (2, g.rot_z)])
def test_elementary_rotations_turn_counterclockwise_about_their_axis(axis, fn):
    """A right-handed rotation by 90° about axis i maps e_{i+1} to e_{i+2}."""
    e = np.eye(3)
    assert np.allclose(fn(np.pi / 2) @ e[(axis + 1) % 3], e[(axis + 2) % 3], atol=EXACT)


def test_euler_angles_apply_x_then_y_then_z():
    """R = Rz(γ)Ry(β)Rx(α): with α = β = 90°, e_y ↦ (Rx) e_z ↦ (Ry) e_x ↦ (Rz, γ = 0) e_x."""
    R = g.rotation_from_euler(np.pi / 2, np.pi / 2, 0.0)
    assert np.allclose(R @ [0, 1, 0], [1, 0, 0], atol=EXACT)
    assert np.allclose(R, g.rot_z(0) @ g.rot_y(np.pi / 2) @ g.rot_x(np.pi / 2), atol=EXACT)


def test_euler_angles_round_trip():
    rng = np.random.default_rng(8)
    for _ in range(20):
        a, b, c = rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 1.5), rng.uniform(-np.pi, np.pi)
        R = g.rotation_from_euler(a, b, c)
        assert np.allclose(g.rotation_from_euler(*g.euler_from_rotation(R)), R, atol=1e-12)
    for beta in (np.pi / 2, -np.pi / 2):  # gimbal lock, both signs: still the same rotation
        R = g.rotation_from_euler(0.4, beta, 0.0)
        assert np.allclose(g.rotation_from_euler(*g.euler_from_rotation(R)), R, atol=1e-9)


def test_vanishing_point_of_the_optical_axis_is_the_principal_point_and_lies_on_the_horizon():
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    assert np.allclose(g.from_homogeneous(g.vanishing_point(K, np.eye(3), [0, 0, 1])), [320, 240])
    R = g.rotation_from_euler(0.2, 0.4, 0.1)
    n = np.array([0.0, -1.0, 0.0])
    horizon = g.horizon_line(K, R, n)
    for d in ([1, 0, 0], [0, 0, 1], [1, 0, 1]):
        v = g.vanishing_point(K, R, d)
        assert abs(horizon @ v) < 1e-9 * np.linalg.norm(horizon) * np.linalg.norm(v)
