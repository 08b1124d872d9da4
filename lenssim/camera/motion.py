"""Time during the exposure: camera and object poses at time t, shutters, and time slices.

Pure numpy (no mitsuba or drjit): the plugin and the renderer take their numbers from here.

* **Motion** is constant during the frame: a velocity v (m/s) and an angular velocity ω (rad/s,
  world frame, right-hand rule) about a centre c. A point X at t = 0 is at
  ``c + Rot(ω t)(X − c) + v t`` at time t, ``Rot`` Rodrigues' rotation by |ω|t about ω/|ω|.
  The camera turns about its own centre. A second pose reached at the end of the frame is turned
  into the same form: the geodesic between two rotations R₀, R₁ is a rotation about one fixed
  axis at a constant rate, ``ω = log(R₁ R₀ᵀ)/t_end`` (Shoemake 1985's slerp is the same curve),
  and the position moves linearly.
* **Shutters.** Global: every row integrates over [0, T]. Rolling: row v (0 at the top) over
  [t_v, t_v + T], ``t_v = v·readout/H`` (bottom_to_top: ``(H − 1 − v)·readout/H``). The frame
  spans [0, t_end], ``t_end = t_{last row} + T``.
* **Time slices** (object motion). The frame [0, t_end] is cut into n equal slices; in slice k
  the moving objects stand at their pose at the slice's middle, and the camera traces only the
  part of each row's interval that falls inside the slice: a ray of row v samples its time
  uniformly in ``[max(t_v, a_k), min(t_v + T, b_k)]`` and carries the weight
  ``len(that interval)/T``, so the slices' images add up to the full time integral. A row
  whose interval misses the slice gets weight 0 there (a rolling shutter's row is exposed in the
  slices that overlap its own interval only). The default n keeps the step between two slices
  below :data:`MAX_SLICE_STEP_PX`: ``n = ceil(path/0.5 px)``, path the longest image-plane path of
  any moving object's bounding points over the frame, at most :data:`MAX_DEFAULT_TIME_SLICES`.

``docs/physics.md``, "Time during the exposure".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lenssim.optics import analytic

#: Largest step (pixels) a moving object may jump between two consecutive slices by default.
MAX_SLICE_STEP_PX = 0.5
#: A second pose turned within this of 180° from the first is refused: a half turn has two
#: shortest paths (either way about its axis), and within rounding of one the way taken would be
#: decided by float noise in the poses. ``docs/scene-format.md``, camera.motion.
HALF_TURN_MARGIN_DEG = 1e-3
#: Most slices the default rule picks (a longer path warns in the scene check's terms instead of
#: rendering for minutes; ``render.time_slices`` may ask for more, up to the schema's bound).
MAX_DEFAULT_TIME_SLICES = 256


def rotation_from_vector(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues: the rotation by |r| radians about r/|r| (right-hand rule).

    Examples
    --------
    >>> np.round(rotation_from_vector(np.array([0.0, 0.0, np.pi / 2])) @ [1.0, 0.0, 0.0], 12) + 0.0
    array([0., 1., 0.])
    """
    r = np.asarray(rotvec, dtype=float)
    th = float(np.linalg.norm(r))
    if th == 0.0:
        return np.eye(3)
    k = r / th
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * (kx @ kx)


def vector_from_rotation(rot: np.ndarray) -> np.ndarray:
    """The rotation vector of R (inverse of :func:`rotation_from_vector`, angle in [0, π]).

    A half turn (angle π) is the same rotation about k and about −k; of the two rotation vectors
    ±π·k this returns the one whose first non-zero component (x, then y, then z; |k_i| > 1e-9)
    is positive: a deterministic choice, not a direction of motion
    (:func:`camera_motion_from_poses` refuses half turns).

    Examples
    --------
    >>> r = np.array([0.1, -0.2, 0.3])
    >>> bool(np.allclose(vector_from_rotation(rotation_from_vector(r)), r))
    True
    """
    rot = np.asarray(rot, dtype=float)
    cos_th = float(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0))
    th = math.acos(cos_th)
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    s = float(np.linalg.norm(axis))
    if th < 1e-12:
        return axis / 2.0
    if s < 1e-9:  # θ = π: the axis from R + I = 2 k kᵀ
        m = (rot + np.eye(3)) / 2.0
        k = m[:, int(np.argmax(np.diag(m)))]
        k = k / np.linalg.norm(k)
        first = next(c for c in k if abs(c) > 1e-9)  # |k| = 1: some component is ≥ 1/√3
        return th * (k if first > 0 else -k)
    return th * axis / s


@dataclass(frozen=True)
class Motion:
    """Constant velocity and angular velocity (world frame) about ``center_m``."""

    velocity_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    center_m: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def is_static(self) -> bool:
        return not (np.any(self.velocity_m_s) or np.any(self.angular_velocity_rad_s))

    def rotation_at(self, t_s: float) -> np.ndarray:
        """Rot(ω t), the rotation accumulated by time t."""
        return rotation_from_vector(np.asarray(self.angular_velocity_rad_s) * t_s)

    def world_from_start(self, t_s: float) -> np.ndarray:
        """4×4 map of a point's position at t = 0 to its position at t."""
        rot = self.rotation_at(t_s)
        c = np.asarray(self.center_m, dtype=float)
        m = np.eye(4)
        m[:3, :3] = rot
        m[:3, 3] = c - rot @ c + np.asarray(self.velocity_m_s) * t_s
        return m

    def apply(self, points_m: np.ndarray, t_s: float) -> np.ndarray:
        """Points (…, 3) at t = 0 moved to time t."""
        m = self.world_from_start(t_s)
        return np.asarray(points_m, dtype=float) @ m[:3, :3].T + m[:3, 3]


def turn_angle_deg(rot: np.ndarray) -> float:
    """The angle (degrees, in [0, 180]) a rotation turns by, from its trace (cos θ = (tr R − 1)/2)
    and its antisymmetric part (2 sin θ), so that it stays accurate near 0° and 180°.

    >>> round(turn_angle_deg(rotation_from_vector(np.array([0.0, 0.0, 2.0]))), 12)
    114.591559026165
    """
    rot = np.asarray(rot, dtype=float)
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    return math.degrees(math.atan2(float(np.linalg.norm(axis)) / 2.0, (float(np.trace(rot)) - 1.0) / 2.0))


def camera_motion_from_poses(
    world_from_camera_0: np.ndarray,
    center_0_m: np.ndarray,
    world_from_camera_1: np.ndarray,
    center_1_m: np.ndarray,
    t_end_s: float,
) -> Motion:
    """The constant motion that takes pose 0 (at t = 0) to pose 1 (at ``t_end_s``).

    Rotation along the geodesic (about the fixed axis of R₁R₀ᵀ, at a constant rate), position
    linearly; the centre of rotation is the camera centre.

    Raises
    ------
    ValueError
        If R₁R₀ᵀ turns by 180° (within :data:`HALF_TURN_MARGIN_DEG`): its two geodesics, turning
        either way about the axis, are equally short, so no motion is "the" one.

    Examples
    --------
    >>> r1 = rotation_from_vector(np.array([0.0, 0.2, 0.0]))
    >>> m = camera_motion_from_poses(np.eye(3), np.zeros(3), r1, np.array([1.0, 0, 0]), 0.5)
    >>> np.round(m.angular_velocity_rad_s, 12) + 0.0, m.velocity_m_s
    (array([0. , 0.4, 0. ]), array([2., 0., 0.]))
    """
    rel = np.asarray(world_from_camera_1) @ np.asarray(world_from_camera_0).T
    turn = turn_angle_deg(rel)
    if turn >= 180.0 - HALF_TURN_MARGIN_DEG:
        raise ValueError(
            f"the second pose is turned {turn:.7g}° from the first; a half turn has two equally short "
            "paths (either way about its axis), so the motion is ambiguous"
        )
    c0 = np.asarray(center_0_m, dtype=float)
    return Motion(
        velocity_m_s=(np.asarray(center_1_m, dtype=float) - c0) / t_end_s,
        angular_velocity_rad_s=vector_from_rotation(rel) / t_end_s,
        center_m=c0,
    )


def camera_pose_at(
    motion: Motion, world_from_camera_0: np.ndarray, center_0_m: np.ndarray, t_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """(world_from_camera rotation, camera centre) at time t; the camera turns about its centre.

    Examples
    --------
    >>> m = Motion(velocity_m_s=np.array([1.0, 0, 0]), angular_velocity_rad_s=np.array([0, 0.1, 0]))
    >>> rot, c = camera_pose_at(m, np.eye(3), np.zeros(3), 2.0)
    >>> c, bool(np.allclose(rot, rotation_from_vector(np.array([0, 0.2, 0]))))
    (array([2., 0., 0.]), True)
    """
    rot = motion.rotation_at(t_s) @ np.asarray(world_from_camera_0, dtype=float)
    return rot, np.asarray(center_0_m, dtype=float) + np.asarray(motion.velocity_m_s) * t_s


@dataclass(frozen=True)
class Shutter:
    """Global (readout 0) or rolling shutter over an image of ``height_px`` rows."""

    exposure_s: float
    height_px: int
    readout_s: float = 0.0
    bottom_to_top: bool = False

    def row_start_s(self, row) -> np.ndarray:
        """t_v of each row (0 for a global shutter): analytic.rolling_shutter_row_start_s."""
        return np.asarray(
            analytic.rolling_shutter_row_start_s(row, self.readout_s, self.height_px, self.bottom_to_top)
        )

    @property
    def frame_end_s(self) -> float:
        """End of the last row's exposure: (H − 1)/H · readout + T."""
        return (self.height_px - 1) / self.height_px * self.readout_s + self.exposure_s


def slice_bounds(frame_end_s: float, n: int) -> list[tuple[float, float]]:
    """The n equal slices [a_k, b_k] of [0, t_end].

    Examples
    --------
    >>> slice_bounds(1.0, 4)
    [(0.0, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 1.0)]
    """
    return [(frame_end_s * k / n, frame_end_s * (k + 1) / n) for k in range(n)]


def slice_weight(row_start_s, exposure_s: float, a_s: float, b_s: float) -> np.ndarray:
    """The weight a row's rays carry in slice [a, b]: the overlap of [t_v, t_v + T] with it, over T.

    Summed over the slices of a frame it is 1 for every row.

    Examples
    --------
    >>> [round(float(slice_weight(0.1, 0.2, a, b)), 12) for a, b in slice_bounds(0.4, 4)]
    [0.0, 0.5, 0.5, 0.0]
    """
    t0 = np.asarray(row_start_s, dtype=float)
    overlap = np.minimum(t0 + exposure_s, b_s) - np.maximum(t0, a_s)
    return np.maximum(overlap, 0.0) / exposure_s


def default_time_slices(path_px: float) -> int:
    """``ceil(path/0.5 px)`` slices (at least 1, at most :data:`MAX_DEFAULT_TIME_SLICES`).

    Examples
    --------
    >>> default_time_slices(0.0), default_time_slices(3.2), default_time_slices(1e6)
    (1, 7, 256)
    """
    n = math.ceil(path_px / MAX_SLICE_STEP_PX - 1e-9) if path_px > 0 else 1
    return int(min(max(n, 1), MAX_DEFAULT_TIME_SLICES))


def image_path_px(
    project, points_m: np.ndarray, motion: Motion, frame_end_s: float, probes: int = 65
) -> float:
    """Longest image-plane path (pixels) of any of ``points_m`` (k, 3) moving with ``motion``.

    ``project`` maps world points (m, 3) to pixels (m, 2); the path is summed over ``probes``
    times in [0, t_end], so a rotation's arc counts by its length, not its chord.
    """
    ts = np.linspace(0.0, frame_end_s, probes)
    uv = np.stack([project(motion.apply(points_m, t)) for t in ts])  # (probes, k, 2)
    steps = np.linalg.norm(np.diff(uv, axis=0), axis=-1)
    steps = np.where(np.isfinite(steps), steps, 0.0)
    return float(steps.sum(axis=0).max()) if steps.size else 0.0


@dataclass(frozen=True)
class TimePlan:
    """How a scene's frame is rendered in time: its shutter, the camera's and objects' motion."""

    shutter: Shutter
    readout_s: float
    """As given (a global shutter records it; only a rolling one reads rows at different times)."""
    camera: Motion
    objects: dict[int, Motion]
    """Index into ``scene.objects`` → its motion (moving objects only)."""
    time_slices: int
    path_px: float
    """Longest image path of a moving object over the frame (sets the default slice count)."""
    slices_rule: str

    @property
    def timed(self) -> bool:
        """Whether any ray's time matters (camera or object motion)."""
        return not self.camera.is_static or bool(self.objects)

    def record(self) -> dict:
        """The plan as plain data for ``meta.json``."""
        return {
            "exposure_interval_s": [0.0, self.shutter.exposure_s]
            if self.shutter.exposure_s > 0
            else "auto (chosen by the sensor pipeline; nothing moves)",
            "frame_interval_s": [0.0, self.shutter.frame_end_s],
            "shutter": {
                "type": "rolling" if self.shutter.readout_s > 0 else "global",
                "readout_s": self.readout_s,
                "direction": "bottom_to_top" if self.shutter.bottom_to_top else "top_to_bottom",
                "row_interval": "[t_v, t_v + exposure_s], t_v = v · readout_s / H"
                if self.shutter.readout_s > 0
                else "[0, exposure_s] for every row",
            },
            "camera_motion": None
            if self.camera.is_static
            else {
                "velocity_m_s": [float(x) for x in self.camera.velocity_m_s],
                "angular_velocity_deg_s": [float(np.degrees(x)) for x in self.camera.angular_velocity_rad_s],
            },
            "object_motion": {
                str(i): {
                    "velocity_m_s": [float(x) for x in m.velocity_m_s],
                    "angular_velocity_deg_s": [float(np.degrees(x)) for x in m.angular_velocity_rad_s],
                    "center": [float(x) for x in m.center_m],
                }
                for i, m in self.objects.items()
            },
            "time_slices": self.time_slices,
            "time_slices_rule": self.slices_rule,
            "max_object_path_px": self.path_px,
        }


def object_center(obj) -> list[float]:
    """An object's own centre (a mesh's ``transform.translate``), the default centre of rotation."""
    return list(obj.transform.translate) if obj.type == "mesh" else list(obj.center)


def plan_time(scene, geom, bounding_points=None) -> TimePlan:
    """The :class:`TimePlan` of a validated scene.

    Parameters
    ----------
    scene : lenssim.scene.schema.Scene
    geom : lenssim.camera.geometry.CameraGeometry
        Its camera (``R``, ``center_m``, ``project``, ``resolution``).
    bounding_points : dict, optional
        Object index → (k, 3) world points bounding it at t = 0 (the renderer passes the corners
        of Mitsuba's bounding boxes). Without them the path is measured on the object's centre.
    """
    cam = scene.camera
    exposure = float(cam.exposure_s) if cam.exposure_s != "auto" else 0.0
    sh = cam.shutter
    rolling = sh.type == "rolling"
    shutter = Shutter(
        exposure_s=exposure,
        height_px=int(geom.resolution[1]),
        readout_s=float(sh.readout_s) if rolling else 0.0,
        bottom_to_top=sh.direction == "bottom_to_top",
    )
    camera = Motion(center_m=np.asarray(geom.center_m, dtype=float))
    if cam.motion is not None:
        m = cam.motion
        if m.to is not None:
            from lenssim.camera.geometry import look_at_rotation

            r1 = look_at_rotation(m.to.position, m.to.look_at, m.to.up)
            camera = camera_motion_from_poses(
                geom.R.T, geom.center_m, np.asarray(r1).T, m.to.position, shutter.frame_end_s
            )
        else:
            camera = Motion(
                velocity_m_s=np.asarray(m.velocity_m_s or [0.0] * 3, dtype=float),
                angular_velocity_rad_s=np.radians(np.asarray(m.angular_velocity_deg_s or [0.0] * 3)),
                center_m=np.asarray(geom.center_m, dtype=float),
            )
    objects = {}
    for i, obj in enumerate(scene.objects):
        if obj.motion is None:
            continue
        mo = Motion(
            velocity_m_s=np.asarray(obj.motion.velocity_m_s, dtype=float),
            angular_velocity_rad_s=np.radians(np.asarray(obj.motion.angular_velocity_deg_s, dtype=float)),
            center_m=np.asarray(obj.motion.center or object_center(obj), dtype=float),
        )
        if not mo.is_static:
            objects[i] = mo
    path = 0.0
    for i, mo in objects.items():
        pts = (bounding_points or {}).get(i)
        if pts is None:
            pts = np.asarray([object_center(scene.objects[i])], dtype=float)
        path = max(path, image_path_px(geom.project, np.asarray(pts, dtype=float), mo, shutter.frame_end_s))
    given = scene.render.time_slices
    if not objects:
        n, rule = 1, "no moving objects: 1" + ("" if given == "auto" else " (render.time_slices unused)")
    elif given == "auto":
        n = default_time_slices(path)
        rule = (
            f"auto: ceil(path / {MAX_SLICE_STEP_PX} px) with path = {path:.3g} px, "
            f"at most {MAX_DEFAULT_TIME_SLICES}"
        )
    else:
        n, rule = int(given), "given"
    return TimePlan(shutter, float(sh.readout_s or 0.0), camera, objects, n, path, rule)
