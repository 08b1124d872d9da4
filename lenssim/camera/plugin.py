"""The lenssim camera: one Mitsuba sensor plugin for the pinhole, thin-lens, fisheye, orthographic
and weak-perspective models.

Mitsuba's built-in ``perspective`` and ``thinlens`` sensors cannot express a general K (fx ≠ fy,
skew, off-centre principal point), have no focal length (``thinlens`` sets its fov directly), and
return a ray weight of 1, i.e. radiance. This sensor generates rays from the film through an
aperture in the OpenCV camera frame and weighs each by the sensor's measurement equation, so a
pixel is the sensor irradiance in W/m².

Ray generation, per sample (camera frame, metres; film point p_f, aperture sample p_a):

* film position (u, v) in pixels from Mitsuba's [0, 1]² position sample (box filter: uniform over
  the pixel); normalised coordinates (xₙ, yₙ, 1) = K⁻¹ (u, v, 1); the film point sits behind the
  aperture at p_f = −v_img·(xₙ, yₙ, 1).
* p_a uniform over the aperture (a = 0: ideal pinhole): the disc of radius a, the polygon of
  blades inscribed in it, or the mask's square with density ∝ its transmission. The shape is an
  :class:`~lenssim.optics.aperture.Aperture` built once from the properties; the polygon's
  vertices and the area come from it (:func:`polygon_fan_m`), as they do for the analytic
  quadrature and the diffraction kernels.
* pinhole: straight ray from p_f through p_a, direction p_a − p_f.
* thin lens: the ray leaves p_a toward the point of the focus plane z = S₁ that the chief ray
  through the lens centre hits, S₁·(xₙ, yₙ, 1) (the thin lens sends every ray from p_f there).
* irradiance weight: E = ∫ L cos θ dω over the aperture; with dω = cos θ dA / (v/cos θ)², sampling
  dA uniformly gives the per-sample weight π a² cos⁴θ / v², θ the angle between the axis and
  p_a − p_f (pbrt-v4 ``RealisticCamera::GenerateRay``; ``docs/physics.md``). An ideal pinhole
  (a = 0) reports the relative irradiance cos⁴θ. Radiance mode: weight 1.

Time during the exposure (``lenssim/camera/motion.py``; ``docs/physics.md``): with ``timed``
set, Mitsuba's ``time`` argument is a uniform sample ξ ∈ [0, 1) (shutter_open 0, shutter_close 1).
A ray of row v maps it into its row's interval [t_v, t_v + T] (t_v = v·readout/H for a rolling
shutter, 0 for a global one) cut to the current time slice [a, b] (:meth:`set_time_slice`; the
whole frame by default), t = lo + ξ·(hi − lo), and carries the weight (hi − lo)/T, so the slices'
images add up to the full time integral. Camera motion then turns the ray's origin offset and
direction by Rot(ω t) about the camera centre and moves the centre by v·t. The slice bounds are
opaque drjit scalars: the next slice reuses the compiled kernel.

Geometric models (``docs/physics.md``: Lens distortion, Fisheye, Parallel projections):

* distortion (pinhole, thin lens): (xₙ, yₙ) above are the *distorted* coordinates; they are
  undistorted by :func:`lenssim.optics.analytic.undistort_brown_conrady` (the same function
  ``CameraGeometry.project`` inverts, run here on drjit arrays) before the ray is formed, and the
  irradiance weight uses the undistorted (real) ray.
* fisheye: θ from θ_d = |(xₙ, yₙ)| by :func:`~lenssim.optics.analytic.fisheye_undistort_angle`, a
  ray through the centre along (sin θ·cos φ, sin θ·sin φ, cos θ); weight
  cos θ·sin θ/(θ_d·θ_d′) in irradiance mode; outside the image circle θ_d(90°), weight 0.
* orthographic / weak perspective: a ray along +z from (xₙ·Z₀, yₙ·Z₀, 0), weight 1.

The continuous parameters (K, image distance, aperture radius, focus distance, irradiance area,
the stops' radii and distances: :func:`continuous_props`) are opaque drjit scalars, exposed through
``traverse``: a new value set with ``mi.traverse`` reuses the loaded scene and the compiled kernel
(``lenssim/sweep.py``, ``docs/sweeps.md``). The rest are Python floats: a numpy scalar multiplied
with a drjit array would pull the whole wavefront into numpy. (The Aperture's numpy results are
turned into Python floats.)
"""

from __future__ import annotations

import functools
import json
import math
from types import SimpleNamespace

import drjit as dr
import mitsuba as mi
import numpy as np

from lenssim.optics import analytic

# lenssim.optics.lens_trace (real lenses, camera.model lens_system) is imported by the methods
# that trace one: a thin-lens or pinhole render never loads it (tests/test_startup.py).
from lenssim.optics.aperture import Aperture, load_aperture_mask
from lenssim.units import MM2_PER_M2, MM_PER_M

PLUGIN_NAME = "lenssim_camera"
#: drjit's versions of the operations the real-ray step takes (lenssim/optics/lens_trace.py).
_DRJIT_OPS = SimpleNamespace(sqrt=dr.sqrt, select=dr.select, maximum=dr.maximum, copysign=dr.copysign)
#: Mitsuba's default ray length (the largest float32), as a Python float.
_RAY_MAXT = float(np.finfo(np.float32).max)
#: The length of a lens_system camera ray that the lens blocked (weight 0): none, so it hits
#: nothing and the integrator traces no path for it (a test sets it to _RAY_MAXT to show that
#: the image does not change).
_BLOCKED_RAY_MAXT = 0.0

#: Property names the plugin reads (all floats unless noted).
_FLOAT_PROPS = (
    "fx",
    "fy",
    "cx",
    "cy",
    "skew",
    "image_distance_m",
    "aperture_radius_m",
    "focus_distance_m",
    "reference_depth_m",
)
#: The camera models (``docs/physics.md``: Lens distortion, Fisheye, Parallel projections).
MODELS = ("pinhole", "thin_lens", "fisheye", "orthographic", "weak_perspective", "lens_system")
#: Property names of the Brown–Conrady and fisheye coefficients (``distortion_k1`` …).
DISTORTION_PROPS = tuple("distortion_" + k for k in analytic.DISTORTION_KEYS)
FISHEYE_PROPS = ("fisheye_k1", "fisheye_k2", "fisheye_k3", "fisheye_k4")


def continuous_props(stop_count: int) -> tuple[str, ...]:
    """The properties a loaded camera takes new values of through ``mi.traverse`` (no reload).

    Each is an opaque drjit scalar in the kernel, so a new value does not recompile either, except
    the distortion and fisheye coefficients (Python floats in the kernel: they recompile). Whether
    the aperture radius or the distortion is zero is structure: changing that needs a new scene.

    Examples
    --------
    >>> continuous_props(1)[-2:]
    ('stop0_radius_m', 'stop0_distance_m')
    """
    stops = tuple(f"stop{i}_{k}" for i in range(stop_count) for k in ("radius_m", "distance_m"))
    return (
        *_FLOAT_PROPS,
        "irradiance_area_m2",
        "blade_rotation_deg",
        *DISTORTION_PROPS,
        *FISHEYE_PROPS,
        *stops,
    )


def polygon_fan_m(aperture: Aperture) -> tuple[list[float], list[float]]:
    """The polygon's vertices in metres as Python floats, closed by repeating the first.

    The plugin samples the polygon as a fan of n triangles (centre, v_k, v_k+1), so it needs
    v_0 … v_n with v_n = v_0. Empty lists for a circle or a mask.

    Examples
    --------
    >>> xs, ys = polygon_fan_m(Aperture(2000.0, blades=4))  # a 1 m circumradius
    >>> [round(x, 9) + 0.0 for x in xs], [round(y, 9) + 0.0 for y in ys]
    ([1.0, 0.0, -1.0, 0.0, 1.0], [0.0, 1.0, 0.0, -1.0, 0.0])
    """
    v = aperture.vertices_mm / MM_PER_M
    if v.shape[0] == 0:
        return [], []
    closed = np.vstack([v, v[:1]])
    return [float(x) for x in closed[:, 0]], [float(y) for y in closed[:, 1]]


#: Film-radius intervals of the exit-pupil table traced per drjit call (8 × 4 film points × 64²
#: targets: 131 072 rays, a few MB of temporaries).
_BOUND_CHUNK = 8


@functools.lru_cache(maxsize=16)
def _exit_pupil_bounds_cached(surfaces, index_sets, sensor_z_mm, r_max, scalar):
    backend = None
    if not scalar:
        # The JIT variant's own arrays: a million rays traced in parallel in a fraction of a
        # second (numpy: seconds). The scalar variants keep numpy.
        backend = SimpleNamespace(
            ops=_DRJIT_OPS,
            arange=lambda n: dr.arange(mi.UInt32, n),
            to_float=mi.Float,
            scalar=lambda x: dr.opaque(mi.UInt32 if isinstance(x, int) else mi.Float, x),
            chunk=_BOUND_CHUNK,
        )
    from lenssim.optics import lens_trace

    return lens_trace.exit_pupil_bounds(
        surfaces, [list(x) for x in index_sets], sensor_z_mm, r_max, backend=backend
    )


def _exit_pupil_bounds(surfaces, index_sets, sensor_z_mm, r_max, scalar=False):
    """The exit-pupil bound table, traced once per lens, focus and film (a scene loaded again, a
    film crop, reuses it)."""
    key = tuple(tuple(float(n) for n in x) for x in index_sets)
    return _exit_pupil_bounds_cached(
        tuple(surfaces),
        key,
        float(sensor_z_mm),
        float(r_max),
        bool(scalar) or mi.variant().startswith("scalar"),
    )


def _lenssim_camera_class():
    """Build the sensor class against the current variant's ``mi.Sensor`` base."""

    class LenssimCamera(mi.Sensor):
        def __init__(self, props):
            super().__init__(props)
            # The continuous parameters, as Python floats; _derive() turns them into the opaque
            # drjit scalars that the kernel reads, and traverse() exposes them (docs/sweeps.md).
            stop_count = int(props.get("stop_count", 0))
            self._values = {name: float(props.get(name, 0.0)) for name in continuous_props(stop_count)}
            self._model = str(props.get("model", "pinhole"))
            self._radiometry = str(props.get("radiometry", "irradiance"))
            if self._model not in MODELS:
                raise ValueError(f"lenssim_camera: unknown model {self._model!r}")
            if self._radiometry not in ("irradiance", "radiance"):
                raise ValueError(f"lenssim_camera: unknown radiometry {self._radiometry!r}")
            # Camera-to-world as Python floats: rotation rows of Rᵀ and the centre C.
            # (Read once with numpy, then kept as Python floats for the hot path.)
            mat = np.asarray(self.m_to_world.matrix, dtype=float).reshape(4, 4).tolist()
            self._rot = [[mat[i][j] for j in range(3)] for i in range(3)]
            self._center = [mat[i][3] for i in range(3)]
            film = self.film()
            off = film.crop_offset()
            crop = film.crop_size()
            self._off = (float(off[0]), float(off[1]))
            self._crop = (float(crop[0]), float(crop[1]))
            scalar = mi.variant().startswith("scalar")
            self._scalar = scalar
            # Structure, fixed at load (a change reloads the scene; docs/sweeps.md): whether
            # there is an aperture to sample, distortion, the blades, the mask, the stops.
            a = self._values["aperture_radius_m"]
            self._has_aperture = a > 0.0
            self.m_needs_sample_3 = self._has_aperture
            self._distortion_used = any(self._values[name] for name in DISTORTION_PROPS)
            self._stop_count = stop_count
            self._blade_count = int(props.get("blades", 0))
            # Aperture shape: circle (blades = 0), regular polygon inscribed in the circle of
            # radius a, or a transmission mask spanning the square of side 2a; one Aperture
            # holds the convention, the plugin keeps its numbers as Python floats.
            mask_file = str(props.get("aperture_mask", ""))
            mask = load_aperture_mask(mask_file) if mask_file and a > 0.0 else None
            self._mask_array = mask
            self._mask = None
            if mask is not None:
                self._mask_shape = (int(mask.shape[1]), int(mask.shape[0]))  # (W, H)
                pmf = Aperture(2.0 * a * MM_PER_M, 0, 0.0, mask).mask.ravel().astype(np.float32)
                self._mask = mi.DiscreteDistribution(dr.scalar.ArrayXf(pmf) if scalar else mi.Float(pmf))
            # What traverse() exposes: mi.traverse writes into these very arrays. Float64, so that
            # the derived terms (and the image) of a scene updated in place equal a fresh one's.
            self._traversed = {} if scalar else {k: dr.opaque(mi.Float64, x) for k, x in self._values.items()}
            self._derive()
            # Time during the exposure: the frame's shutter and the camera's constant motion.
            self._timed = bool(props.get("timed", False))
            self._exposure_s = float(props.get("exposure_s", 0.0))
            self._readout_s = float(props.get("readout_s", 0.0))
            self._bottom_to_top = bool(props.get("readout_bottom_to_top", False))
            self._height = float(film.size()[1])
            omega = [float(props.get(f"camera_omega_{a}_rad_s", 0.0)) for a in "xyz"]
            self._cam_v = [float(props.get(f"camera_velocity_{a}_m_s", 0.0)) for a in "xyz"]
            self._cam_rate = math.sqrt(sum(w * w for w in omega))
            self._cam_axis = [w / self._cam_rate for w in omega] if self._cam_rate > 0.0 else [0.0] * 3
            if self._timed and not self._exposure_s > 0.0:
                raise ValueError("lenssim_camera: a timed camera needs exposure_s > 0")
            self.set_time_slice(0.0, 1e30)
            if self._model == "lens_system":
                self._lens_setup(props)

        def _opaque(self, x: float):
            return float(x) if self._scalar else dr.opaque(mi.Float, float(x))

        def _derive(self) -> None:
            """What the kernel reads, from the continuous parameters (``self._values``): opaque
            drjit scalars (Python floats in scalar variants), so a new value reuses the kernel."""
            val, o = self._values, self._opaque
            a, v = val["aperture_radius_m"], val["image_distance_m"]
            self.aperture = Aperture(
                2.0 * a * MM_PER_M, self._blade_count, val["blade_rotation_deg"], self._mask_array
            )
            self._blades = self.aperture.blades
            # Fan vertices v_0 … v_n (v_n = v_0), metres; drjit arrays to gather from per ray.
            self._fan_x, self._fan_y = polygon_fan_m(self.aperture)
            if self._blades and not self._scalar:
                self._fan_x_arr, self._fan_y_arr = mi.Float(self._fan_x), mi.Float(self._fan_y)
            area = float(self.aperture.area_mm2) / MM2_PER_M2
            self._aperture_area_m2 = area
            # area · v² / |p_a − p_f|⁴ = (area/v²) cos⁴θ; ideal pinhole: v⁴/|·|⁴ = cos⁴θ, or,
            # when a hole's area is given for a ray through its centre (Fresnel diffraction
            # applied afterwards), (area/v²) cos⁴θ again.
            ideal_area = val["irradiance_area_m2"]
            if a > 0.0:
                irr_k = area * v * v
            else:
                irr_k = ideal_area * v * v if ideal_area > 0.0 else v**4
            self._irr_k = o(irr_k)
            for name in _FLOAT_PROPS:
                setattr(self, "_" + name, o(val[name]))
            # Distortion and fisheye coefficients stay Python floats (the analytic functions
            # take floats): a new value recompiles, without reloading the scene.
            dist = tuple(val[name] for name in DISTORTION_PROPS)
            self._distortion = dist if self._distortion_used else ()
            self._fisheye = tuple(val[name] for name in FISHEYE_PROPS)
            # The fisheye's image circle: θ_d(90°) (θ_d increases up to there or beyond the
            # frame, lenssim/scene/checks.py); film points outside it see nothing.
            self._theta_d_max = o(analytic.fisheye_distort_angle(float(np.pi / 2), self._fisheye))
            # Front stops (lens barrel openings) at distance d in front of the lens: (r², d).
            self._stops = [
                (o(val[f"stop{i}_radius_m"] ** 2), o(val[f"stop{i}_distance_m"]))
                for i in range(self._stop_count)
            ]

        def traverse(self, callback):
            super().traverse(callback)
            for name, value in self._traversed.items():
                callback.put(name, value, mi.ParamFlags.NonDifferentiable)

        def parameters_changed(self, keys=()):
            changed = [k for k in keys if k in self._traversed]
            for name in changed:
                value = self._traversed[name]
                self._values[name] = float(value[0])
                dr.make_opaque(value)  # mi.traverse assigned a literal: keep it out of the kernel
            if changed:
                if self._model == "lens_system":
                    # The lens tables (pupil bounds per film radius, pitch) are built from K and
                    # the sensor at load time and are not re-derived: any change reloads.
                    raise ValueError("lenssim_camera: a lens_system camera is reloaded for any change")
                if (self._values["aperture_radius_m"] > 0.0) != self._has_aperture or (
                    any(self._values[name] for name in DISTORTION_PROPS) != self._distortion_used
                ):
                    raise ValueError(
                        "lenssim_camera: a zero aperture radius or zero distortion is structure; "
                        "reload the scene to change it"
                    )
                self._derive()
            super().parameters_changed(keys)

        def set_time_slice(self, start_s: float, end_s: float, row_offset: int | None = None) -> None:
            """Trace only the times in [start_s, end_s] (opaque: no recompilation per slice).

            ``row_offset`` (a rolling shutter): the renderer has cut the film to a band of the
            rows this slice exposes; its rays leave from the image rows row_offset onward (an
            opaque value too, so every band shares one kernel; the film's own crop stays at the
            top, since Mitsuba compiles a film block's offset into its kernels)."""
            if self._scalar:
                self._slice = (float(start_s), float(end_s))
            else:
                self._slice = (dr.opaque(mi.Float, float(start_s)), dr.opaque(mi.Float, float(end_s)))
            if row_offset is not None:
                crop = self.film().crop_size()
                off = float(row_offset) if self._scalar else dr.opaque(mi.Float, float(row_offset))
                self._off = (self._off[0], off)
                self._crop = (float(crop[0]), float(crop[1]))

        def _ray_time(self, xi, position_sample):
            """The ray's time (s) in its row's interval cut to the slice, and its weight overlap/T."""
            if self._readout_s > 0.0:
                # The pixel row, 0 at the top; t_v = v·readout/H counted from the first row read.
                h = self._height
                row = dr.clip(dr.floor(position_sample.y * self._crop[1] + self._off[1]), 0.0, h - 1.0)
                if self._bottom_to_top:
                    row = (h - 1.0) - row
                start = row * (self._readout_s / h)
            else:
                start = 0.0
            a, b = self._slice
            lo = dr.maximum(start, a)
            span = dr.maximum(dr.minimum(start + self._exposure_s, b) - lo, 0.0)
            return dr.fma(xi, span, lo), span * (1.0 / self._exposure_s)

        def _move(self, o, d, t):
            """Camera motion at time t: Rot(ω t) about the centre C (Rodrigues), then C + v·t."""
            c, v = self._center, self._cam_v
            if self._cam_rate > 0.0:
                k = mi.Vector3f(*self._cam_axis)
                sin_t, cos_t = dr.sincos(t * self._cam_rate)

                def turn(x):
                    return x * cos_t + dr.cross(k, x) * sin_t + k * (dr.dot(k, x) * (1.0 - cos_t))

                rel = turn(mi.Vector3f(o.x - c[0], o.y - c[1], o.z - c[2]))
                d = turn(d)
                o = mi.Point3f(rel.x + c[0], rel.y + c[1], rel.z + c[2])
            if any(v):
                o = mi.Point3f(dr.fma(t, v[0], o.x), dr.fma(t, v[1], o.y), dr.fma(t, v[2], o.z))
            return o, d

        def _camera_ray(self, position_sample, aperture_sample):
            # Film position in pixels (centre of the top-left pixel at (0, 0)).
            u = position_sample.x * self._crop[0] + (self._off[0] - 0.5)
            v = position_sample.y * self._crop[1] + (self._off[1] - 0.5)
            yn = (v - self._cy) * (1.0 / self._fy)
            xn = (u - self._cx - self._skew * yn) * (1.0 / self._fx)
            if self._model == "fisheye":
                return self._fisheye_ray(xn, yn)
            if self._model in ("orthographic", "weak_perspective"):
                # Parallel rays along the axis from the film point scaled to the reference depth.
                z0 = self._reference_depth_m
                one = mi.Float(1.0)
                return xn * z0, yn * z0, mi.Float(0.0), mi.Float(0.0), one, one
            if self._distortion:
                # The film holds the distorted image: (xn, yn) so far are distorted normalised
                # coordinates; the ray leaves along the undistorted direction.
                xn, yn = analytic.undistort_brown_conrady(xn, yn, self._distortion)
            vd = self._image_distance_m
            if self._has_aperture:
                px, py = self._aperture_point(aperture_sample)
            else:
                px, py = mi.Float(0.0), mi.Float(0.0)
            # p_a − p_f: the ray from the film point to the aperture point.
            wx, wy = px + xn * vd, py + yn * vd
            if self._model == "thin_lens":
                s1 = self._focus_distance_m
                dx, dy, dz = xn * s1 - px, yn * s1 - py, mi.Float(s1)
            else:
                dx, dy, dz = wx, wy, mi.Float(vd)
            if self._radiometry == "irradiance":
                r2 = dr.fma(wx, wx, dr.fma(wy, wy, vd * vd))
                weight = self._irr_k / dr.square(r2)
                if self._distortion:
                    # The distorted film spreads the undistorted image's light over J times the
                    # area (analytic.brown_conrady_area_scale): irradiance E_u / J.
                    weight = weight / analytic.brown_conrady_area_scale(xn, yn, self._distortion)
            else:
                weight = mi.Float(1.0)
            # Optical vignetting: a ray leaving the lens that misses a front stop carries nothing.
            for r2_stop, d_stop in self._stops:
                t = d_stop / dz
                sx, sy = dr.fma(dx, t, px), dr.fma(dy, t, py)
                weight = dr.select(dr.fma(sx, sx, sy * sy) <= r2_stop, weight, 0.0)
            return px, py, dx, dy, dz, weight

        def _fisheye_ray(self, xd, yd):
            """Ray through the centre along the field angle θ with θ_d(θ) = |(xd, yd)|."""
            theta_d = dr.sqrt(dr.fma(xd, xd, yd * yd))
            # Beyond the image circle θ_d(90°) (a field of view over 180°) the model has no
            # image: no light. Newton runs on the clamped θ_d so that it stays on its branch.
            valid = theta_d <= self._theta_d_max
            theta = analytic.fisheye_undistort_angle(dr.minimum(theta_d, self._theta_d_max), self._fisheye)
            sin_t, cos_t = dr.sincos(theta)
            s = dr.select(theta_d > 0.0, sin_t / theta_d, 1.0)
            zero = mi.Float(0.0)
            if self._radiometry == "irradiance":
                slope = analytic.fisheye_distort_slope(theta, self._fisheye)
                # E/E(0) = cos θ sin θ / (θ_d θ_d'(θ)) (analytic.fisheye_relative_irradiance).
                weight = dr.select(theta_d > 0.0, cos_t * sin_t / (theta_d * slope), 1.0)
            else:
                weight = mi.Float(1.0)
            weight = dr.select(valid, weight, 0.0)
            return zero, zero, xd * s, yd * s, cos_t, weight

        def _aperture_point(self, sample):
            """A point uniform over the aperture's area (or ∝ the mask's transmission)."""
            a = self._aperture_radius_m
            if self._mask is not None:
                idx, rx = self._mask.sample_reuse(sample.x)
                w, h = self._mask_shape
                col = mi.Float(idx % w)
                row = mi.Float(idx // w)
                return ((col + rx) * (2 * a / w) - a, (row + sample.y) * (2 * a / h) - a)
            if self._blades >= 3:
                # Fan of n equal triangles (centre, v_k, v_k+1): pick one, then a uniform point
                # in it, r = √ξ₁ along the segment between the two vertices at ξ₂.
                n = self._blades
                k_f = dr.minimum(dr.floor(sample.x * n), n - 1)
                frac = sample.x * n - k_f
                if self._scalar:
                    k = int(k_f)
                    x0, x1 = self._fan_x[k], self._fan_x[k + 1]
                    y0, y1 = self._fan_y[k], self._fan_y[k + 1]
                else:
                    k = mi.UInt32(k_f)
                    x0 = dr.gather(mi.Float, self._fan_x_arr, k)
                    x1 = dr.gather(mi.Float, self._fan_x_arr, k + 1)
                    y0 = dr.gather(mi.Float, self._fan_y_arr, k)
                    y1 = dr.gather(mi.Float, self._fan_y_arr, k + 1)
                r = dr.sqrt(frac)
                b = sample.y
                return (r * dr.lerp(x0, x1, b), r * dr.lerp(y0, y1, b))
            disk = mi.warp.square_to_uniform_disk_concentric(sample)
            return disk.x * a, disk.y * a

        def _lens_setup(self, props) -> None:
            """A real lens (``lens_json``, :meth:`lenssim.optics.lens_trace.LensCamera.plugin_data`):
            surfaces as Python floats, the index ratio μ of every surface per channel (RGB) or as a
            table over wavelength (spectral), and the exit-pupil bounds per film radius traced
            once (pbrt-v4 ``RealisticCamera``). Every variant, scalar ones included: in those the
            tables are Python lists and the per-ray values Python floats."""
            from lenssim.optics import lens_trace

            data = json.loads(str(props.get("lens_json")))
            surfaces = tuple(
                lens_trace.TraceSurface(
                    z_mm=float(s["z_mm"]),
                    curvature_per_mm=float(s["curvature_per_mm"]),
                    conic=float(s["conic"]),
                    aspheric=tuple(float(a) for a in s["aspheric"]),
                    semi_diameter_mm=float(s["semi_diameter_mm"]),
                    stop=bool(s["stop"]),
                )
                for s in data["surfaces"]
            )
            self._lens_surfaces = surfaces
            # bound once: _lens_ray runs per ray in the scalar variants (an import there costs
            # ~0.6 µs a call); lens_trace stays unloaded by thin-lens and pinhole renders
            self._trace_real = lens_trace.trace_real
            self._sensor_z_mm = float(data["sensor_z_mm"])
            self._ep_z_mm = float(data["entrance_pupil_z_mm"])
            self._rear_z_mm = surfaces[-1].z_mm
            self._coating_losses = bool(data.get("coating_losses", False))
            # One lens millimetre in world units (metres; a base scene's units scale every *_m key).
            self._lens_world_scale = float(props.get("lens_unit_m", 1.0 / MM_PER_M))
            # The film: K's principal point and the pitch (fx = v/pitch for the pinhole distance v).
            v_mm = float(props.get("image_distance_m")) * MM_PER_M
            self._pitch_mm = (v_mm / float(props.get("fx")), v_mm / float(props.get("fy")))
            self._lens_c = (float(props.get("cx")), float(props.get("cy")))
            rgb = [[float(n) for n in row] for row in data["rgb_indices"]]
            # μ = n₁/n₂ of each surface for a ray from the film (reverse), precomputed in Python
            # so that a ray pays no division for it: a Python float where it is the same for the
            # three channels (1 between air and air), else the three channel values (RGB) or a
            # table over wavelength (spectral), picked per ray.
            per_channel = [lens_trace.surface_ratios(row, reverse=True) for row in rgb]
            self._rgb_ratios = [
                per_channel[0][i]
                if per_channel[0][i] == per_channel[1][i] == per_channel[2][i]
                else tuple(per_channel[c][i] for c in range(3))
                for i in range(len(surfaces))
            ]
            lo, hi, step = (float(x) for x in data["spectral_grid_nm"])
            table = np.asarray(data["spectral_indices"], dtype=float)  # (surfaces, wavelengths)
            self._spectral_grid = (lo, step, int(table.shape[1]))
            ratio_table = np.asarray(lens_trace.surface_ratios(list(table), reverse=True))
            self._spectral_ratios = [
                float(row[0]) if row.min() == row.max() else self._lens_table(row.tolist())
                for row in ratio_table
            ]
            # Exit-pupil bounds for film radii up to the sensor's half diagonal (+1 pixel), traced
            # at the wavelengths the variant uses (their union).
            w, h = (float(x) for x in self.film().size())
            r_max = 0.5 * math.hypot(w * self._pitch_mm[0], h * self._pitch_mm[1])
            r_max += math.hypot(*self._pitch_mm)
            if mi.is_spectral:
                pick = np.linspace(0, table.shape[1] - 1, 5).round().astype(int)
                index_sets = [[float(x) for x in table[:, j]] for j in pick]
            else:
                index_sets = rgb
            bounds = _exit_pupil_bounds(surfaces, index_sets, self._sensor_z_mm, r_max, self._scalar)
            self._bound_count = int(bounds.shape[0])
            self._bound_scale = self._bound_count / float(r_max)
            self._bounds = [self._lens_table([float(x) for x in bounds[:, j]]) for j in range(4)]
            # Radiance mode: divide by the on-axis E/L so that a uniform scene reads L at the centre.
            self._lens_radiance_scale = 1.0
            if self._radiometry == "radiance":
                ref = rgb[1] if not mi.is_spectral else index_sets[len(index_sets) // 2]
                g0 = lens_trace.film_irradiance_factor(surfaces, ref, self._sensor_z_mm, 0.0)
                self._lens_radiance_scale = 1.0 / g0 if g0 > 0.0 else 0.0
            self.m_needs_sample_3 = True

        def _lens_table(self, values):
            """A per-ray lookup table: a drjit array (JIT variants) or a Python list (scalar)."""
            return list(values) if self._scalar else mi.Float(values)

        def _lens_gather(self, table, index):
            return table[int(index)] if self._scalar else dr.gather(mi.Float, table, index)

        def _lens_ratios(self, channel, wavelength):
            """μ of each surface for each ray's one wavelength (RGB: its channel k)."""
            if mi.is_spectral:
                lo, step, count = self._spectral_grid
                t = dr.clip((wavelength - lo) * (1.0 / step), 0.0, count - 1.001)
                i0 = mi.UInt32(dr.floor(t))
                f = t - mi.Float(i0)
                out = []
                for tab in self._spectral_ratios:
                    if isinstance(tab, float):
                        out.append(tab)
                    else:
                        out.append(dr.lerp(self._lens_gather(tab, i0), self._lens_gather(tab, i0 + 1), f))
                return out
            k = channel
            out = []
            for mu in self._rgb_ratios:
                if not isinstance(mu, float):
                    mu = dr.select(k == 0.0, mu[0], dr.select(k == 1.0, mu[1], mu[2]))
                out.append(mu)
            return out

        def _lens_ray(self, sample1, position_sample, aperture_sample, active):
            """A ray through the real lens: camera frame (world units), weight, wavelengths, channel.

            From the film point, a point uniform in the exit-pupil bound of its film radius
            (rotated to its azimuth) on the rear vertex plane; the ray is traced from the film
            through every surface to the object side; weight cos⁴θ·A_bound/d² (the measurement
            equation, pbrt-v4 ``RealisticCamera::GenerateRay``), times the Fresnel transmittance
            of every surface with ``coating_losses``; 0 for a blocked ray."""
            u = position_sample.x * self._crop[0] + (self._off[0] - 0.5)
            v = position_sample.y * self._crop[1] + (self._off[1] - 0.5)
            channel = None
            if not mi.is_spectral:
                # RGB variants draw no wavelength sample: the channel k comes from the sub-pixel
                # position, u's fraction f ↦ (k = ⌊3f⌋, 3f − k), both uniform and independent, so
                # the film position stays uniform over the pixel (box filter: the same pixel).
                cell = dr.floor(u + 0.5)
                f3 = (u + 0.5 - cell) * 3.0
                channel = dr.minimum(dr.floor(f3), 2.0)
                u = cell - 0.5 + (f3 - channel)
            # The film point in the lens frame: the image is inverted (as the pinhole's film).
            xf = (self._lens_c[0] - u) * self._pitch_mm[0]
            yf = (self._lens_c[1] - v) * self._pitch_mm[1]
            if mi.is_spectral:
                wavelengths, wav_weight = self.sample_wavelengths(
                    dr.zeros(mi.SurfaceInteraction3f), sample1, active
                )
                ratios = self._lens_ratios(None, wavelengths[0])
            else:
                wavelengths, wav_weight = [], None
                ratios = self._lens_ratios(channel, None)
            # The exit-pupil bound of this film radius, rotated to the film point's azimuth.
            r2 = dr.fma(xf, xf, yf * yf)
            inv_r = dr.rsqrt(dr.maximum(r2, 1e-30))
            r = r2 * inv_r
            nb = self._bound_count
            idx = mi.UInt32(dr.minimum(dr.floor(r * self._bound_scale), nb - 1))
            x0, x1, y0, y1 = (self._lens_gather(b, idx) for b in self._bounds)
            bx = dr.lerp(x0, x1, aperture_sample.x)
            by = dr.lerp(y0, y1, aperture_sample.y)
            area = (x1 - x0) * (y1 - y0)
            cos_p = dr.select(r2 > 0.0, xf * inv_r, 1.0)
            sin_p = dr.select(r2 > 0.0, yf * inv_r, 0.0)
            rx, ry = cos_p * bx - sin_p * by, sin_p * bx + cos_p * by
            wz = self._rear_z_mm - self._sensor_z_mm
            wx, wy = rx - xf, ry - yf
            inv = dr.rsqrt(dr.fma(wx, wx, dr.fma(wy, wy, wz * wz)))
            traced = self._trace_real(
                _DRJIT_OPS,
                self._lens_surfaces,
                None,
                xf,
                yf,
                self._sensor_z_mm,
                wx * inv,
                wy * inv,
                wz * inv,
                True,
                reverse=True,
                ratios=ratios,
                fresnel=self._coating_losses,
            )
            px, py, pz, dx, dy, dz, alive = traced[:7]
            # cos⁴θ·A/d² with cos θ = −d·inv (d = wz, the film-to-rear-plane distance): A·d²·inv⁴.
            weight = dr.square(dr.square(inv)) * (area * (wz * wz))
            if self._coating_losses:
                weight = weight * traced[7]
            if self._radiometry == "radiance":
                weight = weight * self._lens_radiance_scale
            weight = dr.select(alive, weight, 0.0)
            s = self._lens_world_scale
            # Lens frame to camera frame: z toward the object from the entrance pupil.
            dx, dy, dz = dr.select(alive, dx, 0.0), dr.select(alive, dy, 0.0), dr.select(alive, -dz, 1.0)
            pz = (self._ep_z_mm - pz) * s
            return px * s, py * s, pz, dx, dy, dz, weight, wavelengths, wav_weight, channel

        def _lens_spectrum(self, weight, wav_weight, channel):
            """One wavelength per ray: the first of the spectral samples (the others' weights 0,
            the first's × their count, as pbrt's dispersive dielectrics), or one RGB channel × 3."""
            if mi.is_spectral:
                m = dr.size_v(mi.Spectrum)
                first = wav_weight[0] * weight * float(m)
                return mi.Spectrum(first, *([0.0] * (m - 1)))
            w3 = weight * 3.0
            return mi.Spectrum(
                dr.select(channel == 0.0, w3, 0.0),
                dr.select(channel == 1.0, w3, 0.0),
                dr.select(channel == 2.0, w3, 0.0),
            )

        def sample_ray(self, time, sample1, sample2, sample3, active=True):
            if self._model == "lens_system":
                px, py, pz, dx, dy, dz, weight, wavelengths, wav_weight, channel = self._lens_ray(
                    sample1, sample2, sample3, active
                )
            else:
                px, py, dx, dy, dz, weight = self._camera_ray(sample2, sample3)
                pz = 0.0
            r, c = self._rot, self._center
            o = mi.Point3f(
                c[0] + r[0][0] * px + r[0][1] * py + r[0][2] * pz,
                c[1] + r[1][0] * px + r[1][1] * py + r[1][2] * pz,
                c[2] + r[2][0] * px + r[2][1] * py + r[2][2] * pz,
            )
            d = mi.Vector3f(
                r[0][0] * dx + r[0][1] * dy + r[0][2] * dz,
                r[1][0] * dx + r[1][1] * dy + r[1][2] * dz,
                r[2][0] * dx + r[2][1] * dy + r[2][2] * dz,
            )
            if self._timed:
                time, time_weight = self._ray_time(time, sample2)
                weight = weight * time_weight
                o, d = self._move(o, d, time)
            if self._model == "lens_system":
                spec = self._lens_spectrum(weight, wav_weight, channel)
            elif mi.is_spectral:
                wavelengths, wav_weight = self.sample_wavelengths(
                    dr.zeros(mi.SurfaceInteraction3f), sample1, active
                )
                spec = wav_weight * weight
            else:
                wavelengths = []
                spec = mi.Spectrum(weight)
            if self._model == "lens_system":
                # Snell's law keeps the traced direction a unit vector (no normalising). A ray the
                # lens blocked (weight 0) gets no length: it hits nothing, so the integrator does
                # not trace paths that carry nothing (pbrt skips such camera rays the same way);
                # the other rays draw the same samples as before, so the image is unchanged.
                maxt = dr.select(weight > 0.0, _RAY_MAXT, _BLOCKED_RAY_MAXT)
                return mi.Ray3f(o, d, maxt, time, wavelengths), spec
            ray = mi.Ray3f(o, dr.normalize(d), time, wavelengths)
            return ray, spec

        def sample_ray_differential(self, time, sample1, sample2, sample3, active=True):
            ray, weight = self.sample_ray(time, sample1, sample2, sample3, active)
            return mi.RayDifferential3f(ray), weight

        def bbox(self):
            return mi.ScalarBoundingBox3f(mi.ScalarPoint3f(*self._center))

        def to_string(self):
            return (
                f"LenssimCamera[model={self._model}, radiometry={self._radiometry}, "
                f"fx={self._fx}, fy={self._fy}, cx={self._cx}, cy={self._cy}, "
                f"skew={self._skew}, v={self._image_distance_m} m, "
                f"a={self._aperture_radius_m} m, focus={self._focus_distance_m} m, "
                f"aperture={self.aperture!r}]"
            )

    return LenssimCamera


def register() -> None:
    """Register ``lenssim_camera`` for the current variant (call after every ``mi.set_variant``)."""
    cls = _lenssim_camera_class()
    mi.register_sensor(PLUGIN_NAME, lambda props: cls(props))
