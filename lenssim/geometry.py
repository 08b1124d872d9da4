"""Homogeneous coordinates and rigid motions, as the lectures write them; pure numpy.

Points of the image plane are 3-vectors ``(x, y, w)`` (the pixel ``(x/w, y/w)``; ``w = 0`` is a
point at infinity, a direction), lines are 3-vectors ``l`` with ``l · x = 0`` for the points on
them. The line through two points and the point where two lines meet are both cross products;
parallel lines meet at a point with ``w = 0``. Rigid motions are 3×3 (2D) or 4×4 (3D) matrices
acting on homogeneous points, composed by matrix products; names say what they map
(``world_from_camera``). Euler angles follow R = Rz(γ)·Ry(β)·Rx(α) (rotate about x first).
The camera's own K, R, t are in :mod:`lenssim.camera.geometry`; see ``docs/calibration.md``.

Examples
--------
>>> line_through([1, 2], [3, 4]).tolist()         # x − y + 1 = 0, up to scale
[-2.0, 2.0, -2.0]
>>> intersect([0, 1, -2], [1, 0, -1]).tolist()    # y = 2 meets x = 1 at (1, 2), up to scale
[-1.0, -2.0, -1.0]
>>> intersect([1, 0, -1], [1, 0, -2]).tolist()    # x = 1 and x = 2 meet at infinity along y
[0.0, 1.0, 0.0]
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "compose",
    "euler_from_rotation",
    "from_homogeneous",
    "horizon_line",
    "intersect",
    "intersect_lines",
    "invert_rigid",
    "is_at_infinity",
    "line_distance_px",
    "line_through",
    "point_at_infinity",
    "rigid_2d",
    "rigid_3d",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotation_2d",
    "rotation_angle_deg",
    "rotation_from_euler",
    "to_homogeneous",
    "vanishing_point",
]

#: Relative size of w below which a homogeneous point counts as at infinity.
INFINITY_TOL = 1e-12


def to_homogeneous(points) -> np.ndarray:
    """Append w = 1: (…, n) Euclidean points to (…, n + 1) homogeneous ones.

    >>> to_homogeneous([[1, 2], [3, 4]]).tolist()
    [[1.0, 2.0, 1.0], [3.0, 4.0, 1.0]]
    """
    p = np.asarray(points, dtype=float)
    return np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1)


def from_homogeneous(points) -> np.ndarray:
    """Divide by the last coordinate: (…, n + 1) to (…, n); points at infinity give inf.

    >>> from_homogeneous([2, 4, 2]).tolist()
    [1.0, 2.0]
    """
    p = np.asarray(points, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return p[..., :-1] / p[..., -1:]


def _h(p) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    return to_homogeneous(p) if p.shape[-1] == 2 else p


def line_through(p, q) -> np.ndarray:
    """The line ``l = p × q`` through two image points (Euclidean 2-vectors or homogeneous 3-vectors).

    >>> line_through([0, 0], [1, 0]).tolist()  # the x axis, y = 0
    [0.0, 1.0, 0.0]
    """
    return np.cross(_h(p), _h(q))


def intersect(l, m) -> np.ndarray:
    """The point ``x = l × m`` where two lines meet (homogeneous; w = 0 for parallel lines).

    >>> from_homogeneous(intersect([1, 0, -3], [0, 1, -5])).tolist()  # x = 3 and y = 5
    [3.0, 5.0]
    """
    return np.cross(np.asarray(l, dtype=float), np.asarray(m, dtype=float))


def point_at_infinity(direction) -> np.ndarray:
    """The point at infinity ``(dx, dy, 0)`` of the image direction ``(dx, dy)``.

    Every line of that direction passes through it: ``[a, b, c] · (−b, a, 0) = 0``.

    >>> point_at_infinity([1, 2]).tolist()
    [1.0, 2.0, 0.0]
    """
    d = np.asarray(direction, dtype=float)
    return np.append(d, 0.0)


def is_at_infinity(point, tol: float = INFINITY_TOL) -> bool:
    """Whether a homogeneous point has ``|w| ≤ tol·|(x, y)|`` (a direction rather than a point).

    >>> is_at_infinity(intersect([1, 0, -1], [1, 0, -2]))
    True
    """
    p = np.asarray(point, dtype=float)
    return bool(abs(p[-1]) <= tol * np.linalg.norm(p[:-1]))


def intersect_lines(lines) -> np.ndarray:
    """The least-squares common point of N ≥ 2 lines (homogeneous 3-vector, unit norm).

    Each line is scaled to unit normal ``(a, b)`` so that ``l · x`` is the distance of the
    Euclidean point x from it; the point minimising the sum of squared algebraic residuals is the
    right singular vector of the stacked lines with the smallest singular value. For two lines it
    is their cross product.

    >>> from_homogeneous(intersect_lines([[1, 0, -1], [0, 1, -2], [1, -1, 1]])).round(9).tolist()
    [1.0, 2.0]
    """
    L = np.asarray(lines, dtype=float)
    L = L / np.linalg.norm(L[:, :2], axis=1, keepdims=True)
    _, _, vt = np.linalg.svd(L)
    return vt[-1]


def line_distance_px(line, points) -> np.ndarray:
    """Signed distance in pixels of Euclidean points (N×2) from a homogeneous line.

    >>> line_distance_px([0, 1, -2], [[5, 3], [0, 0]]).tolist()  # from y = 2
    [1.0, -2.0]
    """
    line = np.asarray(line, dtype=float)
    return (to_homogeneous(np.atleast_2d(points)) @ line) / np.linalg.norm(line[:2])


def vanishing_point(K, R, direction) -> np.ndarray:
    """The image ``v ~ K·R·d`` of the point at infinity of world direction d (homogeneous).

    All 3D lines of direction d image to lines through v (``docs/calibration.md``).

    >>> vanishing_point(np.diag([100.0, 100.0, 1.0]), np.eye(3), [1, 0, 1]).tolist()
    [100.0, 0.0, 1.0]
    """
    return np.asarray(K, dtype=float) @ np.asarray(R, dtype=float) @ np.asarray(direction, dtype=float)


def horizon_line(K, R, normal) -> np.ndarray:
    """The vanishing line ``l ~ K⁻ᵀ·R·n`` of world planes with normal n (the horizon for the ground).

    It holds the vanishing point of every direction d ⊥ n: ``lᵀ K R d = nᵀ d = 0``.

    >>> horizon_line(np.eye(3), np.eye(3), [0, 1, 0]).tolist()  # y = 0
    [0.0, 1.0, 0.0]
    """
    K = np.asarray(K, dtype=float)
    return np.linalg.inv(K).T @ np.asarray(R, dtype=float) @ np.asarray(normal, dtype=float)


def rotation_2d(theta_rad: float) -> np.ndarray:
    """The 2×2 rotation by θ (counter-clockwise for x right, y up).

    >>> rotation_2d(np.pi / 2).round(12).tolist()
    [[0.0, -1.0], [1.0, 0.0]]
    """
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s], [s, c]]) + 0.0


def rigid_2d(theta_rad: float, t) -> np.ndarray:
    """The 3×3 homogeneous rigid motion ``x ↦ R(θ)·x + t`` of the plane.

    >>> (rigid_2d(np.pi / 2, [1, 0]) @ [1, 0, 1]).round(12).tolist()
    [1.0, 1.0, 1.0]
    """
    T = np.eye(3)
    T[:2, :2] = rotation_2d(theta_rad)
    T[:2, 2] = np.asarray(t, dtype=float)
    return T


def rigid_3d(R, t) -> np.ndarray:
    """The 4×4 homogeneous rigid motion ``X ↦ R·X + t`` (e.g. ``camera_from_world`` from the pose).

    >>> rigid_3d(np.eye(3), [1, 2, 3])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    n = np.asarray(R).shape[0]
    T = np.eye(n + 1)
    T[:n, :n] = np.asarray(R, dtype=float)
    T[:n, n] = np.asarray(t, dtype=float)
    return T


def compose(*transforms) -> np.ndarray:
    """The product ``T1 @ T2 @ …``: apply the last one first (``a_from_c = a_from_b @ b_from_c``).

    >>> compose(rigid_2d(0, [1, 0]), rigid_2d(0, [0, 2]))[:2, 2].tolist()
    [1.0, 2.0]
    """
    out = np.eye(np.asarray(transforms[0]).shape[0])
    for T in transforms:
        out = out @ np.asarray(T, dtype=float)
    return out


def invert_rigid(T) -> np.ndarray:
    """The inverse of a homogeneous rigid motion, ``[Rᵀ, −Rᵀ t]``, without a general inverse.

    For the pose ``camera_from_world = [R | t]`` it gives ``world_from_camera``, whose
    translation is the camera centre ``C = −Rᵀ t``.

    >>> (invert_rigid(rigid_2d(np.pi / 2, [1, 0])).round(12)[:2] + 0.0).tolist()
    [[0.0, 1.0, 0.0], [-1.0, 0.0, 1.0]]
    """
    T = np.asarray(T, dtype=float)
    n = T.shape[0] - 1
    R, t = T[:n, :n], T[:n, n]
    return rigid_3d(R.T, -R.T @ t) + 0.0


def rot_x(alpha_rad: float) -> np.ndarray:
    """Rotation by α about the x axis."""
    c, s = np.cos(alpha_rad), np.sin(alpha_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(beta_rad: float) -> np.ndarray:
    """Rotation by β about the y axis."""
    c, s = np.cos(beta_rad), np.sin(beta_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(gamma_rad: float) -> np.ndarray:
    """Rotation by γ about the z axis."""
    c, s = np.cos(gamma_rad), np.sin(gamma_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_euler(alpha_rad: float, beta_rad: float, gamma_rad: float) -> np.ndarray:
    """``R = Rz(γ)·Ry(β)·Rx(α)``: roll α about x, then pitch β about y, then yaw γ about z.

    >>> rotation_from_euler(0, 0, np.pi / 2).round(12).tolist()[0]  # yaw 90°: x ↦ y
    [0.0, -1.0, 0.0]
    """
    return rot_z(gamma_rad) @ rot_y(beta_rad) @ rot_x(alpha_rad)


def euler_from_rotation(R) -> tuple[float, float, float]:
    """(α, β, γ) in radians with ``R = Rz(γ)·Ry(β)·Rx(α)``, β in [−π/2, π/2].

    From ``R[2, 0] = −sin β``, ``R[2, 1]/R[2, 2] = tan α``, ``R[1, 0]/R[0, 0] = tan γ``; at the
    gimbal lock (cos β = 0) only α ∓ γ is defined and γ = 0 is returned.

    >>> [round(a, 12) for a in euler_from_rotation(rotation_from_euler(0.1, -0.2, 0.3))]
    [0.1, -0.2, 0.3]
    """
    R = np.asarray(R, dtype=float)
    beta = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    if np.hypot(R[0, 0], R[1, 0]) < 1e-12:  # gimbal lock
        # Row 1 of Ry(±π/2)·Rx(α) is (0, cos α, −sin α), whichever the sign of β.
        return float(np.arctan2(-R[1, 2], R[1, 1])), beta, 0.0
    return float(np.arctan2(R[2, 1], R[2, 2])), beta, float(np.arctan2(R[1, 0], R[0, 0]))


def rotation_angle_deg(R_a, R_b) -> float:
    """The angle of the rotation ``R_aᵀ·R_b`` taking one orientation to the other, degrees.

    From ``trace(R) = 1 + 2 cos θ``.

    >>> round(rotation_angle_deg(np.eye(3), rot_z(np.radians(30))), 9)
    30.0
    """
    M = np.asarray(R_a, dtype=float).T @ np.asarray(R_b, dtype=float)
    return float(np.degrees(np.arccos(np.clip((np.trace(M) - 1) / 2, -1.0, 1.0))))
