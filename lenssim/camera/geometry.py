"""Camera geometry: intrinsics K, extrinsics [R|t], image distance and aperture, in plain numpy.

This is the one place where the scene's camera keys become numbers. The Mitsuba plugin
(:mod:`lenssim.camera.plugin`), ``lenssim info`` and the metadata all read a
:class:`CameraGeometry`, so they cannot disagree.

Conventions (pinned in ``tests/test_conventions.py``): the camera frame is OpenCV's, x right,
y down, z forward; ``X_cam = R @ X_world + t``; pixel (u, v) = (column, row) with the centre of the
top-left pixel at (0, 0); a physical camera's optical axis meets the sensor centre,
``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lenssim.optics import analytic
from lenssim.optics.aperture import Aperture, load_aperture_mask

__all__ = [
    "CameraGeometry",
    "aperture_area_mm2",
    "geometry_from_scene",
    "intrinsics_matrix",
    "load_aperture_mask",
    "look_at_rotation",
]


@dataclass(frozen=True)
class CameraGeometry:
    """Everything needed to generate rays and to predict where and how sharply points image.

    Attributes
    ----------
    model : str
        ``"pinhole"``, ``"thin_lens"``, ``"fisheye"``, ``"orthographic"`` or
        ``"weak_perspective"``.
    resolution : tuple of int
        (W, H) in pixels.
    K : ndarray, shape (3, 3)
        Intrinsics in pixels, ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``.
    R, t : ndarray
        World-to-camera rotation (3×3) and translation (3,), metres.
    image_distance_mm : float
        Lens (or hole) to film distance v.
    pixel_pitch_mm : tuple of float
        (x, y) pixel pitch; equal for a physical sensor (square pixels).
    aperture : Aperture
        The aperture's shape (:mod:`lenssim.optics.aperture`): its nominal diameter, f/N for a
        thin lens or the hole's for a pinhole (0 = ideal), and its blades or mask. The properties
        ``aperture_diameter_mm``, ``blades``, ``blade_rotation_deg``, ``aperture_area_mm2``,
        ``nominal_area_mm2`` and ``light_fraction`` read it.
    focal_length_mm : float
        Thin lens focal length; for the pinhole the hole-to-film distance.
    f_number : float or None
        Thin lens only.
    focus_distance_m : float or None
        Thin lens only: the object distance S₁ conjugate to the film.
    radiometry : str
        ``"irradiance"`` or ``"radiance"``.
    aperture_mask : str or None
        The file ``aperture.mask`` was read from (the plugin reads it again), or None.
    stops : tuple of (diameter_mm, distance_mm)
        Front stops (optical vignetting).
    distortion : tuple of float
        Brown–Conrady (k1, k2, p1, p2, k3, k4, k5, k6), OpenCV's order; () for none (pinhole and
        thin lens only).
    fisheye : tuple of 4 float or None
        Fisheye only: (k1, k2, k3, k4) of θ_d = θ(1 + k1θ² + …).
    reference_depth_m : float or None
        Parallel models: Z₀ of u = cx + fx·X/Z₀ (weak perspective); orthographic keeps 1 m with
        fx = fy = W/view_width_m in pixels per metre.
    view_width_m : float or None
        Orthographic only: the width of the viewed region.
    lens : LensCamera or None
        Model lens_system only (:class:`lenssim.optics.lens_trace.LensCamera`): the prescription,
        focused, with its first-order data. K is its paraxial projection from the entrance pupil
        (the camera centre), ``image_distance_mm`` the equivalent pinhole's distance, and the
        aperture the entrance pupil.
    """

    model: str
    resolution: tuple[int, int]
    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    image_distance_mm: float
    pixel_pitch_mm: tuple[float, float]
    aperture: Aperture
    focal_length_mm: float
    f_number: float | None
    focus_distance_m: float | None
    radiometry: str
    aperture_mask: str | None = None
    stops: tuple[tuple[float, float], ...] = ()
    distortion: tuple[float, ...] = ()
    fisheye: tuple[float, float, float, float] | None = None
    reference_depth_m: float | None = None
    view_width_m: float | None = None
    lens: object | None = None

    @property
    def parallel(self) -> bool:
        """True for the parallel (affine) projections: orthographic and weak perspective."""
        return self.model in ("orthographic", "weak_perspective")

    # The aperture's numbers, read from the one Aperture (kept for the callers of these names).

    @property
    def aperture_diameter_mm(self) -> float:
        """Nominal aperture diameter: f/N (thin lens) or the hole's (pinhole; 0 = ideal)."""
        return self.aperture.diameter_mm

    @property
    def aperture_radius_mm(self) -> float:
        return self.aperture.radius_mm

    @property
    def blades(self) -> int:
        """0 for a circle (or a mask), n ≥ 3 for the regular polygon inscribed in the circle."""
        return self.aperture.blades

    @property
    def blade_rotation_deg(self) -> float:
        """Angle of the polygon's first vertex from camera +x toward +y."""
        return self.aperture.rotation_deg

    @property
    def aperture_area_mm2(self) -> float:
        """The aperture's true (transmission-weighted) area: π a², the polygon's, or ∫T dA."""
        return self.aperture.area_mm2

    @property
    def nominal_area_mm2(self) -> float:
        """Area of the circular aperture of the nominal diameter, π a²."""
        return self.aperture.nominal_area_mm2

    @property
    def light_fraction(self) -> float:
        """Fraction of the nominal circular aperture's light that the actual aperture passes."""
        return self.aperture.light_fraction

    @property
    def center_m(self) -> np.ndarray:
        """Camera centre (lens or hole centre) in world coordinates, ``C = -Rᵀ t``."""
        return -self.R.T @ self.t

    @property
    def fov_deg(self) -> tuple[float, float]:
        """Full field of view (x, y) in degrees, from the sensor extent and the image distance.

        Fisheye: twice the field angle of the image's edge midpoints (θ with θ_d = W/(2 fx)),
        at most 180° (the image circle); parallel projections: 0 (no angular field). Distortion
        is not included (the fov of the undistorted pinhole)."""
        w, h = self.resolution
        fx, fy = self.K[0, 0], self.K[1, 1]
        if self.parallel:
            return (0.0, 0.0)
        if self.model == "fisheye":
            # The model images up to 90° (its image circle); a frame wider than it sees 180°.
            circle = analytic.fisheye_distort_angle(np.pi / 2, self.fisheye)
            th = [
                analytic.fisheye_undistort_angle(min(n / (2 * f), circle), self.fisheye)
                for n, f in ((w, fx), (h, fy))
            ]
            return (float(np.degrees(2 * th[0])), float(np.degrees(2 * th[1])))
        return (
            float(np.degrees(2 * np.arctan(w / (2 * fx)))),
            float(np.degrees(2 * np.arctan(h / (2 * fy)))),
        )

    @property
    def sensor_size_mm(self) -> tuple[float, float]:
        return (
            self.resolution[0] * self.pixel_pitch_mm[0],
            self.resolution[1] * self.pixel_pitch_mm[1],
        )

    def world_to_camera(self, points_world: np.ndarray) -> np.ndarray:
        """Map world points (N×3, metres) to the camera frame."""
        p = np.atleast_2d(np.asarray(points_world, dtype=float))
        return p @ self.R.T + self.t

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """The model's projection of world points (N×3) to pixels (N×2), what the render shows.

        Pinhole and thin lens: ``u ~ K [R|t] X`` through the Brown–Conrady distortion if any
        (`lenssim.optics.analytic.project_brown_conrady`, OpenCV's ``projectPoints``); fisheye:
        `~lenssim.optics.analytic.project_fisheye`; orthographic and weak perspective:
        `~lenssim.optics.analytic.project_weak_perspective`.
        """
        pc = self.world_to_camera(points_world)
        if self.model == "fisheye":
            return analytic.project_fisheye(pc, self.K, self.fisheye)
        if self.parallel:
            return analytic.project_weak_perspective(pc, self.K, self.reference_depth_m)
        if self.distortion:
            return analytic.project_brown_conrady(pc, self.K, self.distortion)
        uvw = pc @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]

    def depth_m(self, points_world: np.ndarray) -> np.ndarray:
        """Depth along the optical axis (camera z) of world points, metres."""
        return self.world_to_camera(points_world)[:, 2]

    def coc_px(self, depth_m: np.ndarray | float) -> np.ndarray:
        """Blur-disc diameter in pixels of a point at ``depth_m`` (thin lens, finite pinhole, or a
        real lens's paraxial blur)."""
        depth_m = np.asarray(depth_m, dtype=float)
        if self.model == "lens_system":
            from lenssim.optics.lens_trace import paraxial_blur_diameter_mm

            c_mm = paraxial_blur_diameter_mm(self.lens, depth_m * 1000.0)
        elif self.model == "thin_lens":
            c_mm = analytic.circle_of_confusion_mm(
                self.focal_length_mm, self.f_number, self.focus_distance_m, depth_m
            )
        else:
            c_mm = analytic.pinhole_blur_diameter_mm(
                self.aperture_diameter_mm, self.image_distance_mm, depth_m
            )
        return c_mm / self.pixel_pitch_mm[0]


def look_at_rotation(position, look_at, up) -> np.ndarray:
    """World-to-camera rotation for a camera at ``position`` looking at ``look_at``.

    ``up`` is the world direction that appears up in the image. Since the image y axis points
    down, the camera's y axis is −up made orthogonal to the view direction.

    Examples
    --------
    >>> (look_at_rotation([0, 0, 0], [0, 0, 1], [0, -1, 0]).round(6) + 0.0).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    position = np.asarray(position, dtype=float)
    z = np.asarray(look_at, dtype=float) - position
    z /= np.linalg.norm(z)
    x = np.cross(-np.asarray(up, dtype=float), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z])


def intrinsics_matrix(fx: float, fy: float, cx: float, cy: float, skew: float = 0.0) -> np.ndarray:
    """``K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` (pixels)."""
    return np.array([[fx, skew, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def aperture_area_mm2(diameter_mm: float, blades: int = 0, mask: np.ndarray | None = None) -> float:
    """True area of the aperture: circle, inscribed regular polygon, or ∫T dA of a mask.

    Kept for its callers; it is ``Aperture(diameter_mm, blades, mask=mask).area_mm2``.

    Examples
    --------
    >>> round(aperture_area_mm2(2.0, blades=6), 6)  # hexagon in a unit circle: 3√3/2
    2.598076
    """
    return Aperture(diameter_mm, blades, mask=mask).area_mm2


def _aperture_fields(camera, diameter_mm: float, resolve) -> dict:
    ap = camera.aperture
    mask_path = str(resolve(ap.mask)) if ap.mask else None
    mask = load_aperture_mask(mask_path) if mask_path else None
    return {
        "aperture": Aperture(float(diameter_mm), ap.blades, ap.rotation_deg, mask),
        "aperture_mask": mask_path,
        "stops": tuple((s.stop_diameter_mm, s.stop_distance_mm) for s in camera.vignetting),
    }


def geometry_from_scene(camera, resolve=lambda p: p) -> CameraGeometry:
    """Build the :class:`CameraGeometry` of a validated ``camera`` section (scene schema).

    ``resolve`` turns a relative file name (an aperture mask) into a path.
    """
    w, h = camera.sensor.resolution
    pose = camera.pose
    if pose.R is not None:
        R = np.asarray(pose.R, dtype=float)
        t = np.asarray(pose.t, dtype=float)
    else:
        R = look_at_rotation(pose.position, pose.look_at, pose.up)
        t = -R @ np.asarray(pose.position, dtype=float)

    if camera.model == "thin_lens":
        v_mm = float(analytic.image_distance_mm(camera.focal_length_mm, camera.focus_distance_m))
        pitch = camera.sensor.width_mm / w
        f_px = v_mm / pitch
        K = intrinsics_matrix(f_px, f_px, (w - 1) / 2, (h - 1) / 2)
        diameter = float(analytic.aperture_diameter_mm(camera.focal_length_mm, camera.f_number))
        return CameraGeometry(
            model="thin_lens",
            resolution=(w, h),
            K=K,
            R=R,
            t=t,
            image_distance_mm=v_mm,
            pixel_pitch_mm=(pitch, pitch),
            focal_length_mm=camera.focal_length_mm,
            f_number=camera.f_number,
            focus_distance_m=camera.focus_distance_m,
            radiometry=camera.radiometry,
            distortion=_distortion(camera),
            **_aperture_fields(camera, diameter, resolve),
        )

    if camera.model == "lens_system":
        lens = lens_camera_from_scene(camera, resolve)
        pitch = camera.sensor.width_mm / w
        v_mm = float(lens.pinhole_distance_mm)
        f_px = v_mm / pitch
        focus = lens.focus_distance_m
        return CameraGeometry(
            model="lens_system",
            resolution=(w, h),
            K=intrinsics_matrix(f_px, f_px, (w - 1) / 2, (h - 1) / 2),
            R=R,
            t=t,
            image_distance_mm=v_mm,
            pixel_pitch_mm=(pitch, pitch),
            aperture=Aperture(float(lens.first_order.entrance_pupil_diameter_mm)),
            focal_length_mm=float(lens.first_order.efl_mm),
            f_number=float(lens.first_order.f_number),
            focus_distance_m=None if focus is None or np.isinf(focus) else float(focus),
            radiometry=camera.radiometry,
            lens=lens,
        )

    if camera.model == "orthographic":
        # u = cx + X·W/view_width_m: K in pixels per metre with Z₀ = 1 m; no lens, no image
        # distance (0), the sensor's width only sets the pixel pitch.
        s = w / camera.view_width_m
        return CameraGeometry(
            model="orthographic",
            resolution=(w, h),
            K=intrinsics_matrix(s, s, (w - 1) / 2, (h - 1) / 2),
            R=R,
            t=t,
            image_distance_mm=0.0,
            pixel_pitch_mm=(camera.sensor.width_mm / w,) * 2,
            focal_length_mm=0.0,
            f_number=None,
            focus_distance_m=None,
            radiometry=camera.radiometry,
            reference_depth_m=1.0,
            view_width_m=float(camera.view_width_m),
            **_aperture_fields(camera, 0.0, resolve),
        )

    # Pinhole, fisheye and weak perspective: either physical (focal_length_mm + sensor width) or
    # intrinsics in pixels. In the intrinsics form the sensor width still fixes the physical
    # scale: pitch_x = width / W, v = fx · pitch_x, pitch_y = v / fy.
    pitch_x = camera.sensor.width_mm / w
    if camera.intrinsics is not None:
        k = camera.intrinsics
        K = intrinsics_matrix(k.fx, k.fy, k.cx, k.cy, k.skew)
        v_mm = k.fx * pitch_x
        pitch_y = v_mm / k.fy
    else:
        v_mm = camera.focal_length_mm
        f_px = v_mm / pitch_x
        K = intrinsics_matrix(f_px, f_px, (w - 1) / 2, (h - 1) / 2)
        pitch_y = pitch_x
    return CameraGeometry(
        model=camera.model,
        resolution=(w, h),
        K=K,
        R=R,
        t=t,
        image_distance_mm=float(v_mm),
        pixel_pitch_mm=(pitch_x, pitch_y),
        focal_length_mm=float(v_mm),
        f_number=None,
        focus_distance_m=None,
        radiometry=camera.radiometry,
        distortion=_distortion(camera),
        fisheye=_fisheye(camera),
        reference_depth_m=camera.reference_depth_m if camera.model == "weak_perspective" else None,
        **_aperture_fields(camera, camera.aperture_diameter_mm, resolve),
    )


def lens_spec(camera, resolve=lambda p: p) -> dict:
    """The ``camera.lens`` value for :func:`lenssim.optics.prescription.load_lens`, with a lens
    file's path resolved against the scene's folder (a bare shipped-lens name is kept)."""
    spec = camera.lens
    if spec.file is not None:
        path = resolve(spec.file)
        return {"file": str(path) if Path(path).exists() else spec.file}
    return {"surfaces": [dict(s) for s in spec.surfaces or []]}


def lens_camera_from_scene(camera, resolve=lambda p: p):
    """The focused :class:`~lenssim.optics.lens_trace.LensCamera` of a lens_system camera.

    Raises ``LensError`` (a ValueError) for a bad prescription."""
    from lenssim.optics.lens_trace import lens_camera
    from lenssim.optics.prescription import load_lens

    return lens_camera(
        load_lens(lens_spec(camera, resolve)),
        f_number=camera.f_number,
        focus_distance_m=camera.focus_distance_m,
        sensor_distance_mm=camera.sensor_distance_mm,
        reference_wavelength_nm=camera.lens.reference_wavelength_nm,
        coating_losses=camera.lens.coating_losses,
    )


def _fisheye(camera) -> tuple[float, float, float, float] | None:
    """Fisheye coefficients; without ``camera.fisheye`` the equidistant model (all 0)."""
    if camera.model != "fisheye":
        return None
    return camera.fisheye.coefficients() if camera.fisheye is not None else (0.0, 0.0, 0.0, 0.0)


def _distortion(camera) -> tuple[float, ...]:
    """The 8 Brown–Conrady coefficients, or () when none is given or all are 0."""
    d = camera.distortion
    if d is None or not any(d.coefficients()):
        return ()
    return tuple(float(c) for c in d.coefficients())
