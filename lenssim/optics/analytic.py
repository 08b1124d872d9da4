"""Closed-form optics: thin lens, pinhole, radiometry, vignetting and edge profiles.

Every analytic model that lenssim's renders are validated against lives here, one function per
formula, with its source. Pure numpy: importable without mitsuba, drjit or scipy.

Units follow the argument names: lens-side lengths in millimetres (``*_mm``), object and focus
distances in metres (``*_m``), wavelengths in nanometres (``*_nm``), angles in radians unless the
name ends in ``_deg``. Distances along the optical axis are positive (object at S in front of the
lens, sensor at v behind it). Every function broadcasts over numpy arrays and accepts Python floats;
scalar inputs give numpy float64 scalars.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lenssim.optics.aperture import Aperture
from lenssim.units import MM_PER_M, MM_PER_NM

#: Wavelengths, in nm, at which the R, G and B channels of lenssim's RGB variants are diffracted:
#: representative centres of the red, green and blue bands of an sRGB-like camera. (Here, not in
#: :mod:`lenssim.optics.diffraction`, so that the sensor pipeline can use them without scipy.)
RGB_WAVELENGTHS_NM: tuple[float, float, float] = (610.0, 540.0, 465.0)

__all__ = [
    "vignetting_field_angles_deg",
    "polygon_contains",
    "vignetted_irradiance",
    "AIRY_FIRST_ZERO_FACTOR",
    "DISC_ESF_10_90_WIDTH",
    "RAYLEIGH_PINHOLE_FACTOR",
    "airy_first_zero_radius_mm",
    "aperture_diameter_mm",
    "circle_of_confusion_mm",
    "circle_overlap_area",
    "cos4_falloff",
    "cos4_irradiance",
    "DISTORTION_KEYS",
    "FISHEYE_NEWTON_ITERATIONS",
    "UNDISTORT_ITERATIONS",
    "UNDISTORT_TOLERANCE_PX",
    "distort_brown_conrady",
    "fisheye_distort_angle",
    "fisheye_distort_slope",
    "fisheye_relative_irradiance",
    "fisheye_undistort_angle",
    "project_brown_conrady",
    "project_fisheye",
    "project_orthographic",
    "project_weak_perspective",
    "radial_distortion_slope",
    "undistort_brown_conrady",
    "depth_of_field_m",
    "disc_edge_spread",
    "disc_edge_spread_box",
    "disc_irradiance",
    "edge_width_10_90",
    "field_angle_rad",
    "fit_cos_power",
    "fov_deg",
    "image_distance_for_fov_mm",
    "focal_length_from_conjugates_mm",
    "hyperfocal_distance_m",
    "image_distance_mm",
    "magnification",
    "on_axis_irradiance",
    "pinhole_blur_diameter_mm",
    "rayleigh_pinhole_diameter_mm",
    "stop_accepted_disc_mm",
    "unvignetted_fraction",
]

FloatArray = NDArray[np.float64] | np.float64

#: Radius of the Airy pattern's first dark ring in units of lambda * v / d. The exact value is the
#: first zero of J1 divided by pi, 3.8317 / pi = 1.21967; 1.22 is the customary rounding, kept
#: because callers compare against it (the difference is 0.03 %).
AIRY_FIRST_ZERO_FACTOR = 1.22

#: Rayleigh's optimum pinhole diameter in units of sqrt(v * lambda).
RAYLEIGH_PINHOLE_FACTOR = 1.9

#: 10-90 % width of the uniform-disc edge-spread function in units of the blur diameter c: the root
#: t of t * sqrt(1 - t**2) + asin(t) = 0.4 * pi (see `edge_width_10_90`).
DISC_ESF_10_90_WIDTH = 0.6870488261325404


def _f(x: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(x, dtype=np.float64)


def _out(x: NDArray[np.float64]) -> FloatArray:
    # 0-d arrays become numpy scalars so that float inputs give float outputs.
    return x[()] if np.ndim(x) == 0 else x


# --------------------------------------------------------------------------------------------
# Thin lens
# --------------------------------------------------------------------------------------------


def image_distance_mm(focal_length_mm: ArrayLike, object_distance_m: ArrayLike) -> FloatArray:
    """Image distance of a thin lens from the Gaussian lens equation.

    Parameters
    ----------
    focal_length_mm : array_like
        Focal length f in mm.
    object_distance_m : array_like
        Object distance S in front of the lens, in m; ``np.inf`` is allowed.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Image distance v behind the lens, in mm. ``f`` for S = inf, ``inf`` for S = f and negative
        (a virtual image) for S < f; no error is raised.

    Notes
    -----
    1/S + 1/v = 1/f, so v = f S / (S - f), evaluated as v = f / (1 - f/S) so that S = inf gives f.

    References
    ----------
    E. Hecht, *Optics*, 5th ed., chapter 5 (thin lenses, Gaussian lens formula).

    Examples
    --------
    >>> print(round(float(image_distance_mm(50.0, 2.0)), 4))
    51.2821
    """
    f = _f(focal_length_mm)
    s_mm = _f(object_distance_m) * MM_PER_M
    with np.errstate(divide="ignore", invalid="ignore"):
        v = f / (1.0 - f / s_mm)
    return _out(np.where(s_mm == f, np.inf, v))


def magnification(focal_length_mm: ArrayLike, object_distance_m: ArrayLike) -> FloatArray:
    """Lateral magnification of a thin lens, as a positive number.

    Parameters
    ----------
    focal_length_mm : array_like
        Focal length f in mm.
    object_distance_m : array_like
        Object distance S in m.

    Returns
    -------
    numpy.ndarray or numpy.float64
        m = v/S (dimensionless); 0 for S = inf. The image is inverted, which the sign convention
        here leaves out; m is negative only for virtual images (S < f).

    Notes
    -----
    m = v/S = f/(S - f), with v from `image_distance_mm`.

    References
    ----------
    E. Hecht, *Optics*, 5th ed., chapter 5.

    Examples
    --------
    >>> print(round(float(magnification(50.0, 2.0)), 6))
    0.025641
    """
    s_mm = _f(object_distance_m) * MM_PER_M
    with np.errstate(invalid="ignore"):
        m = _f(image_distance_mm(focal_length_mm, object_distance_m)) / s_mm
    return _out(m)


def fov_deg(sensor_size_mm: ArrayLike, image_distance_mm: ArrayLike) -> FloatArray:
    """Full field of view across a sensor dimension.

    Parameters
    ----------
    sensor_size_mm : array_like
        Sensor width (or height, or diagonal) in mm.
    image_distance_mm : array_like
        Lens-to-sensor distance v in mm (v1 for a lens focused at S1, not f).

    Returns
    -------
    numpy.ndarray or numpy.float64
        Field of view in degrees.

    Notes
    -----
    fov = 2 atan(w / (2 v)). Using v rather than f accounts for focus breathing; using f makes
    every blur 2-3 % too small at portrait distances.

    References
    ----------
    R. Szeliski, *Computer Vision: Algorithms and Applications*, 2nd ed., section 2.1.

    Examples
    --------
    >>> print(round(float(fov_deg(36.0, 50.0)), 4))
    39.5978
    """
    w = _f(sensor_size_mm)
    v = _f(image_distance_mm)
    return _out(np.degrees(2.0 * np.arctan(w / (2.0 * v))))


def image_distance_for_fov_mm(sensor_size_mm: ArrayLike, fov_deg: ArrayLike) -> FloatArray:
    """Lens-to-sensor distance that gives a field of view: the inverse of `fov_deg`.

    Parameters
    ----------
    sensor_size_mm : array_like
        Sensor width (or the size the fov spans) in mm.
    fov_deg : array_like
        Full field of view across it, in degrees (0 < fov < 180).

    Returns
    -------
    numpy.ndarray or numpy.float64
        v in mm; a pinhole's focal length, or a thin lens's v₁ (``docs/physics.md``, Thin lens).

    Notes
    -----
    v = w / (2 tan(fov/2)). This is how a Mitsuba ``perspective`` or ``thinlens`` sensor, which
    knows only its fov over the film width, becomes a lenssim camera (``camera.match_scene_sensor``).

    References
    ----------
    R. Szeliski, *Computer Vision: Algorithms and Applications*, 2nd ed., section 2.1.

    Examples
    --------
    >>> print(round(float(image_distance_for_fov_mm(36.0, 39.5978)), 3))
    50.0
    """
    w = _f(sensor_size_mm)
    return _out(w / (2.0 * np.tan(np.radians(_f(fov_deg)) / 2.0)))


def focal_length_from_conjugates_mm(image_distance_mm: ArrayLike, object_distance_m: ArrayLike) -> FloatArray:
    """Focal length of the thin lens that images an object distance onto an image distance.

    Parameters
    ----------
    image_distance_mm : array_like
        Image distance v behind the lens, in mm.
    object_distance_m : array_like
        Object distance S in front of the lens, in m.

    Returns
    -------
    numpy.ndarray or numpy.float64
        f in mm.

    Notes
    -----
    The Gaussian lens equation 1/S + 1/v = 1/f solved for f: f = v S / (S + v); the inverse of
    `image_distance_mm` in f.

    References
    ----------
    E. Hecht, *Optics*, 5th ed., chapter 5 (thin lenses, Gaussian lens formula).

    Examples
    --------
    >>> print(round(float(focal_length_from_conjugates_mm(51.282051, 2.0)), 4))
    50.0
    """
    v = _f(image_distance_mm)
    s_mm = _f(object_distance_m) * MM_PER_M
    return _out(v * s_mm / (s_mm + v))


def aperture_diameter_mm(focal_length_mm: ArrayLike, f_number: ArrayLike) -> FloatArray:
    """Entrance-pupil diameter from focal length and f-number.

    Parameters
    ----------
    focal_length_mm : array_like
        Focal length f in mm.
    f_number : array_like
        f-number N (dimensionless).

    Returns
    -------
    numpy.ndarray or numpy.float64
        Aperture diameter A in mm.

    Notes
    -----
    A = f / N.

    References
    ----------
    E. Hecht, *Optics*, 5th ed., chapter 5 (stops and relative aperture).

    Examples
    --------
    >>> print(round(float(aperture_diameter_mm(50.0, 2.0)), 4))
    25.0
    """
    return _out(_f(focal_length_mm) / _f(f_number))


def circle_of_confusion_mm(
    focal_length_mm: ArrayLike,
    f_number: ArrayLike,
    focus_distance_m: ArrayLike,
    object_distance_m: ArrayLike,
) -> FloatArray:
    """Diameter of the blur disc on the sensor for a point off the focus distance.

    Parameters
    ----------
    focal_length_mm : array_like
        Focal length f in mm.
    f_number : array_like
        f-number N.
    focus_distance_m : array_like
        Distance S1 the lens is focused at, in m.
    object_distance_m : array_like
        Depth S2 of the point, in m; ``np.inf`` is allowed (then c = A v1 / S1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        Blur-disc diameter c on the sensor, in mm (divide by the pixel pitch for pixels).

    Notes
    -----
    With A = f/N and v1 = f S1/(S1 - f) the sensor distance,

    c = A v1 |1/S1 - 1/S2| = A |S2 - S1| / S2 * f / (S1 - f).

    The blur is a uniform disc (circular aperture) centred on the pinhole projection of the point.

    References
    ----------
    Wikipedia, "Circle of confusion", section "Determining a circle of confusion diameter from the
    object field"; D. Jacobson, *Lens Tutorial* (photo.net, 1997).

    Examples
    --------
    >>> print(round(float(circle_of_confusion_mm(50.0, 2.0, 2.0, 4.0)), 4))
    0.3205
    """
    a = _f(aperture_diameter_mm(focal_length_mm, f_number))
    v1 = _f(image_distance_mm(focal_length_mm, focus_distance_m))
    s1 = _f(focus_distance_m) * MM_PER_M
    s2 = _f(object_distance_m) * MM_PER_M
    return _out(a * v1 * np.abs(1.0 / s1 - 1.0 / s2))


def hyperfocal_distance_m(focal_length_mm: ArrayLike, f_number: ArrayLike, coc_mm: ArrayLike) -> FloatArray:
    """Hyperfocal distance for an acceptable blur diameter.

    Parameters
    ----------
    focal_length_mm : array_like
        Focal length f in mm.
    f_number : array_like
        f-number N.
    coc_mm : array_like
        Acceptable circle of confusion c_max in mm.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Hyperfocal distance H in m: focused there, the far limit of depth of field is infinite.

    Notes
    -----
    H = f^2 / (N c_max) + f (exact thin-lens form; the common f^2/(N c) drops the + f).

    References
    ----------
    Wikipedia, "Hyperfocal distance"; D. Jacobson, *Lens Tutorial*.

    Examples
    --------
    >>> print(round(float(hyperfocal_distance_m(50.0, 2.0, 0.03)), 4))
    41.7167
    """
    f = _f(focal_length_mm)
    h_mm = f * f / (_f(f_number) * _f(coc_mm)) + f
    return _out(h_mm / MM_PER_M)


def depth_of_field_m(
    focal_length_mm: ArrayLike,
    f_number: ArrayLike,
    focus_distance_m: ArrayLike,
    coc_mm: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Near and far limits of the depth of field.

    Parameters
    ----------
    focal_length_mm : array_like
        Focal length f in mm.
    f_number : array_like
        f-number N.
    focus_distance_m : array_like
        Focus distance S1 in m; ``np.inf`` is allowed.
    coc_mm : array_like
        Acceptable circle of confusion c_max in mm.

    Returns
    -------
    near_m, far_m : numpy.ndarray or numpy.float64
        Nearest and farthest object distances in m whose blur (`circle_of_confusion_mm`) is at most
        c_max. ``far_m`` is ``np.inf`` when S1 >= H.

    Notes
    -----
    With H from `hyperfocal_distance_m`, the exact thin-lens forms are

    D_N = S1 (H - f) / (H + S1 - 2f),    D_F = S1 (H - f) / (H - S1)  (S1 < H).

    They follow from setting c = c_max in c = A v1 |1/S1 - 1/S2| and using
    A v1 = f^2 S1 / (N (S1 - f)) and H - f = f^2/(N c_max). (The usual H s/(H +- s) drops the
    f terms.)

    References
    ----------
    D. Jacobson, *Lens Tutorial*; Wikipedia, "Depth of field", section "DOF limits".

    Examples
    --------
    >>> near, far = depth_of_field_m(50.0, 2.0, 2.0, 0.03)
    >>> print(round(float(near), 4), round(float(far), 4))
    1.9106 2.0982
    """
    f = _f(focal_length_mm)
    h = _f(hyperfocal_distance_m(focal_length_mm, f_number, coc_mm)) * MM_PER_M
    s1 = _f(focus_distance_m) * MM_PER_M
    # Divided through by S1 so that S1 = inf gives D_N = H - f.
    near = (h - f) / ((h - 2.0 * f) / s1 + 1.0)
    beyond = s1 >= h
    with np.errstate(divide="ignore", invalid="ignore"):
        far = np.where(beyond, np.inf, s1 * (h - f) / np.where(beyond, 1.0, h - s1))
    return _out(near / MM_PER_M), _out(far / MM_PER_M)


# --------------------------------------------------------------------------------------------
# Pinhole with a finite hole
# --------------------------------------------------------------------------------------------


def pinhole_blur_diameter_mm(
    hole_diameter_mm: ArrayLike, image_distance_mm: ArrayLike, object_distance_m: ArrayLike
) -> FloatArray:
    """Geometric blur of a pinhole of finite size.

    Parameters
    ----------
    hole_diameter_mm : array_like
        Hole diameter d in mm.
    image_distance_mm : array_like
        Hole-to-film distance v in mm.
    object_distance_m : array_like
        Depth z of the point in front of the hole, in m; ``np.inf`` gives d.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Diameter of the point's image (the hole's shadow) on the film, in mm.

    Notes
    -----
    Similar triangles from the point through the rim of the hole: b = d (z + v) / z.

    References
    ----------
    M. Young, "Pinhole optics", *Applied Optics* 10(12), 2763-2767 (1971).

    Examples
    --------
    >>> print(round(float(pinhole_blur_diameter_mm(0.3, 50.0, 1.0)), 4))
    0.315
    """
    z_mm = _f(object_distance_m) * MM_PER_M
    return _out(_f(hole_diameter_mm) * (1.0 + _f(image_distance_mm) / z_mm))


def airy_first_zero_radius_mm(
    wavelength_nm: ArrayLike, image_distance_mm: ArrayLike, aperture_diameter_mm: ArrayLike
) -> FloatArray:
    """Radius of the first dark ring of the Airy pattern of a circular aperture.

    Parameters
    ----------
    wavelength_nm : array_like
        Wavelength lambda in nm.
    image_distance_mm : array_like
        Aperture-to-film distance v in mm.
    aperture_diameter_mm : array_like
        Aperture (hole) diameter d in mm.

    Returns
    -------
    numpy.ndarray or numpy.float64
        First-zero radius on the film, in mm.

    Notes
    -----
    r = 1.22 lambda v / d (Fraunhofer, small angles). The exact factor is j_{1,1}/pi = 1.21967;
    1.22 is kept, see `AIRY_FIRST_ZERO_FACTOR`.

    References
    ----------
    M. Born and E. Wolf, *Principles of Optics*, 7th ed., section 8.5.2.

    Examples
    --------
    >>> print(round(float(airy_first_zero_radius_mm(550.0, 50.0, 0.3)), 4))
    0.1118
    """
    lam_mm = _f(wavelength_nm) * MM_PER_NM
    return _out(AIRY_FIRST_ZERO_FACTOR * lam_mm * _f(image_distance_mm) / _f(aperture_diameter_mm))


def rayleigh_pinhole_diameter_mm(image_distance_mm: ArrayLike, wavelength_nm: ArrayLike) -> FloatArray:
    """Rayleigh's optimum pinhole diameter, balancing geometric blur and diffraction.

    Parameters
    ----------
    image_distance_mm : array_like
        Hole-to-film distance v in mm.
    wavelength_nm : array_like
        Wavelength lambda in nm.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Hole diameter in mm.

    Notes
    -----
    d = 1.9 sqrt(v lambda).

    References
    ----------
    Lord Rayleigh, "On pin-hole photography", *Phil. Mag.* 31, 87-99 (1891); M. Young, "Pinhole
    optics", *Applied Optics* 10(12) (1971).

    Examples
    --------
    >>> print(round(float(rayleigh_pinhole_diameter_mm(50.0, 550.0)), 4))
    0.3151
    """
    lam_mm = _f(wavelength_nm) * MM_PER_NM
    return _out(RAYLEIGH_PINHOLE_FACTOR * np.sqrt(_f(image_distance_mm) * lam_mm))


# --------------------------------------------------------------------------------------------
# Radiometry: exposure and natural vignetting
# --------------------------------------------------------------------------------------------


def field_angle_rad(film_radius_mm: ArrayLike, image_distance_mm: ArrayLike) -> FloatArray:
    """Angle between the optical axis and the chief ray of a film point.

    Parameters
    ----------
    film_radius_mm : array_like
        Distance rho of the film point from the axis, in mm.
    image_distance_mm : array_like
        Lens-to-film distance v in mm.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Field angle in radians.

    Notes
    -----
    theta = atan(rho / v).

    References
    ----------
    R. Szeliski, *Computer Vision*, 2nd ed., section 2.2.3.

    Examples
    --------
    >>> print(round(float(field_angle_rad(50.0, 50.0)), 4))
    0.7854
    """
    return _out(np.arctan2(_f(film_radius_mm), _f(image_distance_mm)))


def on_axis_irradiance(
    radiance: ArrayLike, aperture_radius_mm: ArrayLike, image_distance_mm: ArrayLike
) -> FloatArray:
    """Irradiance on the axis behind a uniformly bright disc.

    Parameters
    ----------
    radiance : array_like
        Radiance L seen through the lens (e.g. W m^-2 sr^-1).
    aperture_radius_mm : array_like
        Lens (exit-pupil) radius a in mm.
    image_distance_mm : array_like
        Lens-to-film distance v in mm.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Irradiance E in radiance units times sr (W m^-2 for L in W m^-2 sr^-1).

    Notes
    -----
    E = pi L sin^2(alpha) = pi L a^2 / (a^2 + v^2), alpha the half-angle of the cone to the rim.

    References
    ----------
    B. K. P. Horn, *Robot Vision* (1986), chapter 10; J. R. Howell, *A Catalog of Radiation
    Heat Transfer Configuration Factors*, section B (planar element to coaxial parallel disc).

    Examples
    --------
    >>> print(round(float(on_axis_irradiance(1.0, 12.5, 50.0)), 4))
    0.1848
    """
    a2 = _f(aperture_radius_mm) ** 2
    v = _f(image_distance_mm)
    return _out(np.pi * _f(radiance) * a2 / (a2 + v * v))


def disc_irradiance(
    radiance: ArrayLike,
    aperture_radius_mm: ArrayLike,
    image_distance_mm: ArrayLike,
    film_radius_mm: ArrayLike,
) -> FloatArray:
    """Exact irradiance at a film point behind a uniformly bright lens disc.

    Parameters
    ----------
    radiance : array_like
        Radiance L seen through the lens (e.g. W m^-2 sr^-1).
    aperture_radius_mm : array_like
        Lens (exit-pupil) radius a in mm.
    image_distance_mm : array_like
        Lens-to-film distance v in mm.
    film_radius_mm : array_like
        Distance rho of the film point from the axis, in mm.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Irradiance E (W m^-2 for L in W m^-2 sr^-1); equals `on_axis_irradiance` at rho = 0.

    Notes
    -----
    E = L * integral over the disc of cos^4(theta) / v^2 dA, theta the angle between the axis
    and the ray from the film point to the lens point (both planes are parallel, and the distance
    is v / cos(theta)). This is pi L times the configuration factor from a planar element to a
    parallel, coaxially offset disc:

    E = (pi L / 2) [1 - B / sqrt(D)],
    B = v^2 + rho^2 - a^2,  D = (v^2 + rho^2 + a^2)^2 - 4 a^2 rho^2.

    Since D - B^2 = 4 a^2 v^2, it is evaluated as E = 2 pi L a^2 v^2 / (sqrt(D) (sqrt(D) + B)) when
    B >= 0, free of the cancellation that the first form suffers for small apertures.

    References
    ----------
    J. R. Howell, *A Catalog of Radiation Heat Transfer Configuration Factors*, section B
    (differential planar element to a parallel disc, offset from its axis); M. Pharr, W. Jakob and
    G. Humphreys, *Physically Based Rendering*, 4th ed., section 5.4.1 (`RealisticCamera` weights
    its rays by cos^4 theta / v^2 in the same way).

    Examples
    --------
    >>> print(round(float(disc_irradiance(1.0, 12.5, 50.0, 0.0)), 4))
    0.1848
    >>> print(round(float(disc_irradiance(1.0, 12.5, 50.0, 20.0)), 4))
    0.1414
    """
    L = _f(radiance)
    a2 = _f(aperture_radius_mm) ** 2
    v2 = _f(image_distance_mm) ** 2
    r2 = _f(film_radius_mm) ** 2
    b = v2 + r2 - a2
    root_d = np.sqrt((v2 + r2 + a2) ** 2 - 4.0 * a2 * r2)
    with np.errstate(divide="ignore", invalid="ignore"):
        stable = 2.0 * np.pi * L * a2 * v2 / (root_d * (root_d + b))
    direct = 0.5 * np.pi * L * (1.0 - b / root_d)
    return _out(np.where(b >= 0.0, stable, direct))


def cos4_falloff(field_angle_rad: ArrayLike) -> FloatArray:
    """Relative irradiance of the cos^4 law.

    Parameters
    ----------
    field_angle_rad : array_like
        Field angle in radians.

    Returns
    -------
    numpy.ndarray or numpy.float64
        cos^4(angle), the irradiance relative to the axis for a small aperture.

    Notes
    -----
    E(alpha) / E(0) = cos^4(alpha); see `cos4_irradiance`.

    References
    ----------
    R. Szeliski, *Computer Vision*, 2nd ed., section 2.2.3; B. K. P. Horn, *Robot Vision* (1986).

    Examples
    --------
    >>> print(round(float(cos4_falloff(np.pi / 6)), 4))
    0.5625
    """
    return _out(np.cos(_f(field_angle_rad)) ** 4)


def cos4_irradiance(
    radiance: ArrayLike,
    aperture_diameter_mm: ArrayLike,
    image_distance_mm: ArrayLike,
    field_angle_rad: ArrayLike,
) -> FloatArray:
    """Textbook small-aperture irradiance with cos^4 falloff.

    Parameters
    ----------
    radiance : array_like
        Radiance L (e.g. W m^-2 sr^-1).
    aperture_diameter_mm : array_like
        Aperture diameter A in mm.
    image_distance_mm : array_like
        Lens-to-film distance v in mm.
    field_angle_rad : array_like
        Field angle alpha in radians.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Irradiance E (W m^-2 for L in W m^-2 sr^-1).

    Notes
    -----
    E = L (pi/4) (A/v)^2 cos^4(alpha). It is the A/v -> 0 limit of `disc_irradiance`; a cos^n fit
    to the exact formula over 1-30 deg (f = 50 mm focused at infinity) gives n = 3.30 at f/1.4,
    3.63 at f/2, 3.90 at f/4 and 3.98 at f/8.

    References
    ----------
    R. Szeliski, *Computer Vision*, 2nd ed., section 2.2.3, after B. K. P. Horn,
    *Robot Vision* (1986).

    Examples
    --------
    >>> print(round(float(cos4_irradiance(1.0, 25.0, 50.0, 0.0)), 4))
    0.1963
    """
    ratio = _f(aperture_diameter_mm) / _f(image_distance_mm)
    return _out(_f(radiance) * (np.pi / 4.0) * ratio**2 * np.cos(_f(field_angle_rad)) ** 4)


def fit_cos_power(field_angle_rad: ArrayLike, relative_irradiance: ArrayLike) -> np.float64:
    """Exponent n of the least-squares cos^n fit to a falloff profile.

    Parameters
    ----------
    field_angle_rad : array_like
        Field angles in radians (non-zero: the on-axis sample carries no information).
    relative_irradiance : array_like
        Irradiance divided by its on-axis value, same shape.

    Returns
    -------
    numpy.float64
        The exponent n.

    Notes
    -----
    Least squares through the origin in log space, log(E/E0) = n log(cos theta):
    n = sum(log(cos theta) log(E/E0)) / sum(log(cos theta)^2).

    References
    ----------
    Ordinary least squares without intercept (N. R. Draper and H. Smith, *Applied Regression
    Analysis*, 3rd ed.).

    Examples
    --------
    >>> theta = np.radians([5.0, 10.0, 20.0])
    >>> print(round(float(fit_cos_power(theta, np.cos(theta) ** 3.5)), 4))
    3.5
    """
    x = np.log(np.cos(_f(field_angle_rad)))
    y = np.log(_f(relative_irradiance))
    return np.float64(np.sum(x * y) / np.sum(x * x))


# --------------------------------------------------------------------------------------------
# Optical (mechanical) vignetting
# --------------------------------------------------------------------------------------------


def circle_overlap_area(r1: ArrayLike, r2: ArrayLike, d: ArrayLike) -> FloatArray:
    """Area of the intersection of two circles.

    Parameters
    ----------
    r1, r2 : array_like
        Radii (any length unit, both the same).
    d : array_like
        Distance between the centres, same unit.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Overlap area in that unit squared: 0 when disjoint (d >= r1 + r2), pi min(r1, r2)^2 when
        one contains the other (d <= |r1 - r2|).

    Notes
    -----
    Otherwise

    A = r1^2 acos((d^2 + r1^2 - r2^2) / (2 d r1)) + r2^2 acos((d^2 + r2^2 - r1^2) / (2 d r2))
        - 1/2 sqrt((-d + r1 + r2)(d + r1 - r2)(d - r1 + r2)(d + r1 + r2)).

    References
    ----------
    E. W. Weisstein, "Circle-Circle Intersection", MathWorld, eq. (14).

    Examples
    --------
    >>> print(round(float(circle_overlap_area(1.0, 1.0, 1.0)), 4))
    1.2284
    """
    r1, r2, d = np.broadcast_arrays(_f(r1), _f(r2), np.abs(_f(d)))
    disjoint = d >= r1 + r2
    contained = d <= np.abs(r1 - r2)
    partial = ~(disjoint | contained)
    # Placeholder values keep the masked-out lanes finite; np.where picks the right branch.
    dd = np.where(partial, d, 1.0)
    s1 = np.where(partial, r1, 1.0)
    s2 = np.where(partial, r2, 1.0)
    c1 = np.clip((dd * dd + s1 * s1 - s2 * s2) / (2.0 * dd * s1), -1.0, 1.0)
    c2 = np.clip((dd * dd + s2 * s2 - s1 * s1) / (2.0 * dd * s2), -1.0, 1.0)
    k = (-dd + s1 + s2) * (dd + s1 - s2) * (dd - s1 + s2) * (dd + s1 + s2)
    lens = s1 * s1 * np.arccos(c1) + s2 * s2 * np.arccos(c2) - 0.5 * np.sqrt(np.maximum(k, 0.0))
    area = np.where(contained, np.pi * np.minimum(r1, r2) ** 2, np.where(partial, lens, 0.0))
    return _out(area)


def stop_accepted_disc_mm(
    stop_radius_mm: ArrayLike,
    stop_distance_mm: ArrayLike,
    object_distance_mm: ArrayLike,
    field_angle_rad: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Lens points whose rays pass a circular front stop, as a disc in the lens plane.

    Parameters
    ----------
    stop_radius_mm : array_like
        Radius r_s of the front stop (lens barrel opening), in mm.
    stop_distance_mm : array_like
        Distance d_s of the stop in front of the lens, in mm.
    object_distance_mm : array_like
        Depth z, in mm, of the point the ray bundle converges to: the focus distance S1 for a
        film point (natural vignetting of a sharp image) or the point's own depth for a defocused
        highlight. Must exceed d_s; ``np.inf`` is allowed.
    field_angle_rad : array_like
        Field angle phi of the film point (its chief ray), in radians.

    Returns
    -------
    radius_mm, offset_mm : numpy.ndarray or numpy.float64
        Radius of the accepted disc and the distance of its centre from the axis, in mm, in the
        lens plane. The centre lies on the same side of the axis as the film point.

    Notes
    -----
    A ray from lens point p (lateral) to the conjugate point q = -z tan(phi) at depth z crosses
    the stop plane at p (1 - d_s/z) + q d_s/z; requiring |...| <= r_s gives the disc

    radius = r_s z / (z - d_s),    offset = z tan(phi) d_s / (z - d_s),

    evaluated with z/(z - d_s) = 1/(1 - d_s/z) so that z = inf gives (r_s, d_s tan(phi)).

    References
    ----------
    N. Asada, A. Amano and M. Baba, "Photometric calibration of zoom lens systems", ICPR 1996
    (two-stop vignetting model).

    Examples
    --------
    >>> r, off = stop_accepted_disc_mm(15.0, 20.0, 2000.0, np.radians(20.0))
    >>> print(round(float(r), 4), round(float(off), 4))
    15.1515 7.3529
    """
    d_s = _f(stop_distance_mm)
    scale = 1.0 / (1.0 - d_s / _f(object_distance_mm))
    radius = _f(stop_radius_mm) * scale
    offset = np.tan(_f(field_angle_rad)) * d_s * scale
    return _out(radius), _out(offset)


def unvignetted_fraction(
    aperture_radius_mm: ArrayLike,
    stop_radius_mm: ArrayLike,
    stop_distance_mm: ArrayLike,
    object_distance_mm: ArrayLike,
    field_angle_rad: ArrayLike,
) -> FloatArray:
    """Fraction of the aperture that a front stop leaves open, at one field angle.

    Parameters
    ----------
    aperture_radius_mm : array_like
        Radius a of the lens aperture, in mm.
    stop_radius_mm : array_like
        Radius r_s of the front stop, in mm.
    stop_distance_mm : array_like
        Distance d_s of the stop in front of the lens, in mm.
    object_distance_mm : array_like
        Depth z the ray bundle converges to, in mm (see `stop_accepted_disc_mm`).
    field_angle_rad : array_like
        Field angle phi in radians.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Overlap area of the aperture and the accepted disc divided by pi a^2, in [0, 1].

    Notes
    -----
    fraction = overlap(a, r_s z/(z - d_s), z tan(phi) d_s/(z - d_s)) / (pi a^2), with
    `circle_overlap_area` and `stop_accepted_disc_mm`. The overlap is also the "cat's eye" shape
    of out-of-focus highlights.

    References
    ----------
    N. Asada, A. Amano and M. Baba, ICPR 1996; E. W. Weisstein, "Circle-Circle Intersection",
    MathWorld.

    Examples
    --------
    >>> print(round(float(unvignetted_fraction(12.5, 15.0, 20.0, 2000.0, 0.0)), 4))
    1.0
    >>> print(round(float(unvignetted_fraction(12.5, 15.0, 20.0, 2000.0, np.radians(20.0))), 4))
    0.7972
    """
    a = _f(aperture_radius_mm)
    radius, offset = stop_accepted_disc_mm(
        stop_radius_mm, stop_distance_mm, object_distance_mm, field_angle_rad
    )
    return _out(_f(circle_overlap_area(a, radius, offset)) / (np.pi * a * a))


def vignetting_field_angles_deg(
    aperture_radius_mm: float,
    stop_radius_mm: float,
    stop_distance_mm: float,
    conjugate_distance_mm: float,
) -> tuple[float, float]:
    """Field angles where a front stop starts to vignette and where it blocks everything.

    Parameters
    ----------
    aperture_radius_mm : float
        Radius a of the aperture, in mm.
    stop_radius_mm, stop_distance_mm : float
        The front stop's radius r_s and its distance d_s in front of the lens, in mm.
    conjugate_distance_mm : float
        Depth the ray bundle of a film point converges to: the focus distance S₁ of a thin
        lens; for a pinhole (rays diverge from the film point through the hole) −v.

    Returns
    -------
    onset_deg, black_deg : float
        Chief-ray field angles φ where the accepted disc first clips the aperture and where the
        two no longer overlap (``np.inf`` if never within 90°).

    Notes
    -----
    With R = r_s / (1 − d_s/S) and offset δ = tanφ · d_s / (1 − d_s/S)
    (:func:`stop_accepted_disc_mm`): vignetting starts at δ = R − a (at once if R < a) and the
    image goes black at δ = R + a.

    Examples
    --------
    >>> [round(x, 3) for x in vignetting_field_angles_deg(17.857, 18.0, 30.0, 3000.0)]
    [0.614, 49.941]
    """
    scale = 1.0 / (1.0 - stop_distance_mm / conjugate_distance_mm)
    radius = stop_radius_mm * scale
    per_tan = stop_distance_mm * scale

    def angle(offset):
        return float(np.degrees(np.arctan(max(offset, 0.0) / per_tan)))

    return angle(radius - aperture_radius_mm), angle(radius + aperture_radius_mm)


def polygon_contains(
    x: ArrayLike, y: ArrayLike, radius: float, blades: int, rotation_deg: float
) -> NDArray[np.bool_]:
    """Whether points lie inside the regular ``blades``-gon inscribed in a circle of ``radius``.

    The first vertex is at ``rotation_deg`` from +x toward +y. ``blades = 0`` is the circle.
    This is ``Aperture(2 * radius, blades, rotation_deg).contains(x, y)``
    (:class:`~lenssim.optics.aperture.Aperture`, where the convention is written).

    Examples
    --------
    >>> polygon_contains([0.0, 0.99, 0.95], [0.0, 0.0, 0.3], 1.0, 4, 0.0).tolist()
    [True, True, False]
    """
    return Aperture(2.0 * float(radius), blades, rotation_deg).contains(x, y)


def vignetted_irradiance(
    radiance: float,
    aperture_radius_mm: float,
    image_distance_mm: float,
    normalized_xy: ArrayLike,
    stops: list[tuple[float, float]] = (),
    conjugate_distance_mm: float = np.inf,
    blades: int = 0,
    rotation_deg: float = 0.0,
    n_radial: int = 160,
    n_angular: int = 320,
    *,
    aperture: Aperture | None = None,
) -> FloatArray:
    """Sensor irradiance behind an aperture clipped by front stops, by quadrature over the lens.

    Parameters
    ----------
    radiance : float
        Scene radiance L (uniform), W·m⁻²·sr⁻¹.
    aperture_radius_mm, image_distance_mm : float
        Aperture radius a and film distance v, in mm.
    normalized_xy : array_like, shape (..., 2)
        Each film point's chief-ray direction (xₙ, yₙ) = K⁻¹(u, v, 1) (camera frame, z = 1).
    stops : list of (diameter_mm, distance_mm)
        Front stops; empty for natural vignetting only.
    conjugate_distance_mm : float
        See :func:`vignetting_field_angles_deg` (S₁ for a thin lens, −v for a pinhole).
    blades, rotation_deg : int, float
        Aperture polygon (0: circle), inscribed in the circle of radius a.
    n_radial, n_angular : int
        Quadrature points: midpoints in r² (equal-area rings) and in angle.
    aperture : Aperture, optional
        The aperture itself (a :class:`~lenssim.camera.geometry.CameraGeometry`'s
        ``geom.aperture``), in place of ``blades`` and ``rotation_deg``, which must then be left
        at their defaults; its radius must be ``aperture_radius_mm``. A mask aperture weighs each
        lens point by its transmission T (the quadrature then covers the mask's square).

    Returns
    -------
    numpy.ndarray
        E in W/m² at each film point.

    Notes
    -----
    E = L ∫_{accepted} T(p) v² / |p − p_f|⁴ dA(p), the integral of the irradiance weight
    cos⁴θ/v² (``docs/physics.md``) over the lens points p whose ray passes every stop, weighted
    by the aperture's transmission T (1 inside a circle or polygon, 0 outside; a mask's value): the ray
    from p toward the conjugate point S·(xₙ, yₙ, 1) crosses the plane z = d at
    p·(1 − d/S) + (xₙ, yₙ)·d, which must lie within the stop's radius. Film point
    p_f = −v·(xₙ, yₙ, 1). This is an independent check of the renderer's Monte Carlo estimate:
    a deterministic quadrature of the same integral, not a formula fitted to renders. Its
    error is dominated by the indicator's boundary, ≲ 1e-4 relative at the default resolution.

    Examples
    --------
    >>> e = vignetted_irradiance(1.0, 12.5, 51.282, [[0.0, 0.0]])
    >>> round(float(e[0] / on_axis_irradiance(1.0, 12.5, 51.282)), 4)
    1.0
    """
    a, v = float(aperture_radius_mm), float(image_distance_mm)
    if aperture is None:
        aperture = Aperture(2.0 * a, blades, rotation_deg)
    elif blades != 0 or rotation_deg != 0.0:
        raise ValueError("give either an aperture or blades and rotation_deg, not both")
    elif not np.isclose(aperture.radius_mm, a, rtol=1e-12, atol=0.0):
        raise ValueError(f"aperture radius {aperture.radius_mm} mm differs from aperture_radius_mm {a}")
    n_xy = _f(normalized_xy)
    shape = n_xy.shape[:-1]
    n_xy = n_xy.reshape(-1, 2)
    # Lens points: midpoints of equal-area rings and equal angles, weight = dA. A mask spans the
    # square around the circle: rings out to its corners, at √2 a.
    r_max = a * np.sqrt(2.0) if aperture.kind == "mask" else a
    r = r_max * np.sqrt((np.arange(n_radial) + 0.5) / n_radial)
    phi = (np.arange(n_angular) + 0.5) * 2 * np.pi / n_angular
    px = (r[:, None] * np.cos(phi)[None, :]).ravel()
    py = (r[:, None] * np.sin(phi)[None, :]).ravel()
    d_area = np.pi * r_max * r_max / px.size
    transmission = aperture.transmission(px, py)
    keep = transmission > 0.0
    px, py, transmission = px[keep], py[keep], transmission[keep]
    out = np.empty(n_xy.shape[0])
    chunk = max(1, 2_000_000 // max(px.size, 1))
    for start in range(0, n_xy.shape[0], chunk):
        xn = n_xy[start : start + chunk, 0:1]
        yn = n_xy[start : start + chunk, 1:2]
        wx, wy = px[None, :] + v * xn, py[None, :] + v * yn
        weight = transmission * (v * v) / (wx * wx + wy * wy + v * v) ** 2
        for diameter_mm, distance_mm in stops:
            k = 1.0 - distance_mm / conjugate_distance_mm
            sx, sy = px[None, :] * k + xn * distance_mm, py[None, :] * k + yn * distance_mm
            weight = np.where(sx * sx + sy * sy <= (0.5 * diameter_mm) ** 2, weight, 0.0)
        out[start : start + chunk] = radiance * weight.sum(axis=1) * d_area
    return out.reshape(shape)


# --------------------------------------------------------------------------------------------
# Edge profiles for measuring blur
# --------------------------------------------------------------------------------------------


def _esf_t(x: NDArray[np.float64], c: NDArray[np.float64]) -> NDArray[np.float64]:
    # t = 2x/c clipped to [-1, 1]; for c == 0 the limit is sign(x), a step with 0.5 at x = 0.
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(c > 0.0, 2.0 * x / np.where(c > 0.0, c, 1.0), np.sign(x))
    return np.clip(t, -1.0, 1.0)


def disc_edge_spread(x: ArrayLike, blur_diameter: ArrayLike) -> FloatArray:
    """Edge-spread function of a uniform blur disc.

    Parameters
    ----------
    x : array_like
        Signed distance from the edge (positive on the bright side), any length unit.
    blur_diameter : array_like
        Blur-disc diameter c, same unit; 0 gives a step (0.5 at x = 0).

    Returns
    -------
    numpy.ndarray or numpy.float64
        Fraction of full brightness, from 0 to 1.

    Notes
    -----
    The image of a half-plane x' > 0 blurred by a disc of diameter c is the integral of the disc's
    line-spread function 4 sqrt(1 - t^2) / (pi c):

    ESF(x) = 1/2 + [t sqrt(1 - t^2) + asin(t)] / pi,  t = clip(2x/c, -1, 1).

    References
    ----------
    The edge response is the integral of the line-spread function (J. W. Goodman, *Introduction
    to Fourier Optics*); the disc's line spread is its chord length, elementary geometry.

    Examples
    --------
    >>> print(round(float(disc_edge_spread(0.25, 1.0)), 4))
    0.8045
    """
    t = _esf_t(_f(x), _f(blur_diameter))
    return _out(0.5 + (t * np.sqrt(1.0 - t * t) + np.arcsin(t)) / np.pi)


def _esf_antiderivative(x: NDArray[np.float64], c: NDArray[np.float64]) -> NDArray[np.float64]:
    # F(x) = integral of ESF from -inf to x = max(x, 0) + K(x), with K the (even, compactly
    # supported) integral of the odd function ESF - step; see disc_edge_spread_box.
    t = _esf_t(x, c)
    g = t * np.arcsin(t) + np.sqrt(1.0 - t * t) - (1.0 - t * t) ** 1.5 / 3.0
    return np.maximum(x, 0.0) + c * (g / (2.0 * np.pi) - np.abs(t) / 4.0)


def disc_edge_spread_box(x_px: ArrayLike, blur_diameter_px: ArrayLike) -> FloatArray:
    """Disc edge-spread function as sampled by 1-px box pixels.

    Parameters
    ----------
    x_px : array_like
        Signed distance of the pixel centre from the edge, in pixels.
    blur_diameter_px : array_like
        Blur-disc diameter c in pixels; 0 gives the box-filtered step clip(x + 1/2, 0, 1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        Mean of `disc_edge_spread` over the pixel [x - 1/2, x + 1/2].

    Notes
    -----
    ESF_box(x) = F(x + 1/2) - F(x - 1/2), F the antiderivative of the ESF with F(-inf) = 0. With
    t = 2x/c, the integrals of t sqrt(1 - t^2) and asin t give, for |x| <= c/2,

    F(x) = x/2 + (c / 2 pi) G(t),  G(t) = t asin t + sqrt(1 - t^2) - (1 - t^2)^(3/2) / 3,

    which is 0 at x = -c/2 and c/2 at x = c/2 (G(+-1) = pi/2); F(x) = 0 below and x above. All
    three pieces are max(x, 0) + c [G(t) / (2 pi) - |t| / 4] with t clipped to [-1, 1].

    References
    ----------
    Box (pixel) filtering as in M. Pharr, W. Jakob and G. Humphreys, *Physically Based Rendering*,
    4th ed., section 8.8; the integrals of t sqrt(1 - t^2) and asin t are elementary.

    Examples
    --------
    >>> print(round(float(disc_edge_spread_box(0.0, 4.0)), 4))
    0.5
    >>> print(round(float(disc_edge_spread_box(1.0, 4.0)), 4))
    0.8006
    """
    x = _f(x_px)
    c = _f(blur_diameter_px)
    return _out(_esf_antiderivative(x + 0.5, c) - _esf_antiderivative(x - 0.5, c))


def edge_width_10_90(blur_diameter: ArrayLike) -> FloatArray:
    """10-90 % rise distance of the uniform-disc edge-spread function.

    Parameters
    ----------
    blur_diameter : array_like
        Blur-disc diameter c, any length unit.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Distance between the 10 % and 90 % points of `disc_edge_spread`, same unit.

    Notes
    -----
    ESF(x) - 1/2 is odd, so the 10 % and 90 % points sit at -x90 and x90 and the width is 2 x90
    = t90 c, where t90 = 2 x90 / c solves ESF = 0.9:

    t sqrt(1 - t^2) + asin(t) = 0.4 pi,  t90 = 0.687049 (`DISC_ESF_10_90_WIDTH`).

    Box-filtered pixels (`disc_edge_spread_box`) widen it; their width over c tends to this value
    as c grows (the excess falls as 1/c^2).

    References
    ----------
    Derived from `disc_edge_spread`; the 10-90 % criterion as in ISO 12233 edge measurements.

    Examples
    --------
    >>> print(round(float(edge_width_10_90(10.0)), 4))
    6.8705
    """
    return _out(DISC_ESF_10_90_WIDTH * _f(blur_diameter))


# --------------------------------------------------------------------------------------------
# Time during the exposure: motion blur, rolling shutter, reciprocity
# --------------------------------------------------------------------------------------------

__all__ += [
    "pan_box_width_px",
    "point_streak_px",
    "reciprocity_ratio",
    "rolling_shutter_row_start_s",
    "rolling_shutter_u_px",
]


def pan_box_width_px(
    fx: ArrayLike, theta0_rad: ArrayLike, omega_rad_s: ArrayLike, exposure_s: ArrayLike
) -> FloatArray:
    """Width of the box a panning camera smears a thin vertical line into (global shutter).

    Parameters
    ----------
    fx : array_like
        Focal length in pixels.
    theta0_rad : array_like
        The line's azimuth at the start of the exposure (positive toward image +u).
    omega_rad_s : array_like
        Yaw rate of the camera; positive turns the camera toward image +u, so the line moves
        toward −u.
    exposure_s : array_like
        Exposure time T.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Box width in pixels.

    Notes
    -----
    The line sits at u(t) = cx + fx·tan(θ₀ − ωt) (a pinhole, the camera turning about its centre);
    over [0, T] it sweeps fx·|tan θ₀ − tan(θ₀ − ωT)|. For a small field angle this is fx·ωT.
    ``docs/physics.md``, "Time during the exposure".

    References
    ----------
    Perspective projection under a rotation about the camera centre (Hartley & Zisserman,
    *Multiple View Geometry*, 2nd ed., §8.4: the image of a rotating camera is a homography).

    Examples
    --------
    >>> print(round(float(pan_box_width_px(100.0, 0.0, 0.2, 0.1)), 4))
    2.0003
    """
    th0, wt = _f(theta0_rad), _f(omega_rad_s) * _f(exposure_s)
    return _out(_f(fx) * np.abs(np.tan(th0) - np.tan(th0 - wt)))


def rolling_shutter_row_start_s(
    row: ArrayLike, readout_s: ArrayLike, height_px: ArrayLike, bottom_to_top: bool = False
) -> FloatArray:
    """Start of row v's exposure with a rolling shutter, t_v = v·readout/H.

    Parameters
    ----------
    row : array_like
        Row index v (0 at the top).
    readout_s : array_like
        Time the shutter takes to read the whole frame.
    height_px : array_like
        Image height H in rows.
    bottom_to_top : bool
        Read from the bottom row up (then t_v = (H − 1 − v)·readout/H).

    Returns
    -------
    numpy.ndarray or numpy.float64
        t_v in seconds; the row integrates over [t_v, t_v + exposure].

    Examples
    --------
    >>> print(float(rolling_shutter_row_start_s(240, 1 / 30, 480)))
    0.016666666666666666
    """
    v, h = _f(row), _f(height_px)
    if bottom_to_top:
        v = h - 1.0 - v
    return _out(v * (_f(readout_s) / h))


def rolling_shutter_u_px(
    time_s: ArrayLike, cx: ArrayLike, fx: ArrayLike, theta0_rad: ArrayLike, omega_rad_s: ArrayLike
) -> FloatArray:
    """Column of a vertical line seen by a camera panning at ω, at time t: u = cx + fx·tan(θ₀ − ωt).

    With a rolling shutter and an exposure short against the readout, row v images the line at
    t = t_v (``rolling_shutter_row_start_s``) plus half the exposure (the mean time of its
    interval); its slope is about −fx·ω·readout/H pixels per row.

    Parameters
    ----------
    time_s : array_like
        Time within the frame.
    cx, fx : array_like
        Principal point column and focal length in pixels.
    theta0_rad : array_like
        The line's azimuth at t = 0 (positive toward +u).
    omega_rad_s : array_like
        Yaw rate (positive turns the camera toward +u).

    Returns
    -------
    numpy.ndarray or numpy.float64
        Column u in pixels (pixel centres at integers).

    Notes
    -----
    ``docs/physics.md``, "Time during the exposure".

    Examples
    --------
    >>> print(round(float(rolling_shutter_u_px(0.01, 31.5, 100.0, 0.0, 1.0)), 4))
    30.5
    """
    return _out(_f(cx) + _f(fx) * np.tan(_f(theta0_rad) - _f(omega_rad_s) * _f(time_s)))


def point_streak_px(
    fx: ArrayLike, lateral_speed_m_s: ArrayLike, depth_m: ArrayLike, exposure_s: ArrayLike
) -> FloatArray:
    """Length of the streak a point at depth Z leaves when camera and point move apart laterally.

    Parameters
    ----------
    fx : array_like
        Focal length in pixels.
    lateral_speed_m_s : array_like
        Relative speed perpendicular to the optical axis (camera translation or object motion).
    depth_m : array_like
        Depth Z of the point along the axis (constant: no motion along the axis).
    exposure_s : array_like
        Exposure time T.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Streak length fx·|v|·T/Z in pixels: parallax, halving as the depth doubles.

    Examples
    --------
    >>> print(float(point_streak_px(500.0, 1.0, 2.0, 0.01)))
    2.5
    """
    return _out(_f(fx) * np.abs(_f(lateral_speed_m_s)) * _f(exposure_s) / _f(depth_m))


def reciprocity_ratio(
    focal_length_mm: ArrayLike,
    f_number_1: ArrayLike,
    exposure_1_s: ArrayLike,
    f_number_2: ArrayLike,
    exposure_2_s: ArrayLike,
    focus_distance_m: ArrayLike,
) -> FloatArray:
    """Ratio of the on-axis exposures H = E·T of two aperture–shutter pairs (1 over 2).

    Parameters
    ----------
    focal_length_mm : array_like
        Focal length f.
    f_number_1, f_number_2 : array_like
        The two f-numbers N (aperture diameter f/N).
    exposure_1_s, exposure_2_s : array_like
        The two exposure times.
    focus_distance_m : array_like
        Focus distance S₁ (sets the image distance v = f·S₁/(S₁ − f)).

    Returns
    -------
    numpy.ndarray or numpy.float64
        (sin²α₁·T₁)/(sin²α₂·T₂), sin²α = a²/(a² + v²), a = f/(2N): the exact on-axis irradiance
        (`on_axis_irradiance`) times the exposure time.

    Notes
    -----
    The textbook rule compares T/N²; the exact ratio differs by the a² in the denominator of
    sin²α. For f/2.8 at 1/500 s against f/11 at 1/30 s (f = 50 mm, focused at 5 m): T/N² gives
    0.926, the exact ratio 0.900 (the pair is "the same exposure" to within a third of a stop).
    ``docs/physics.md``, "Time during the exposure".

    Examples
    --------
    >>> print(round(float(reciprocity_ratio(50.0, 2.8, 1 / 500, 11.0, 1 / 30, 5.0)), 4))
    0.8998
    """
    v = image_distance_mm(focal_length_mm, focus_distance_m)
    e1 = on_axis_irradiance(1.0, _f(focal_length_mm) / (2.0 * _f(f_number_1)), v)
    e2 = on_axis_irradiance(1.0, _f(focal_length_mm) / (2.0 * _f(f_number_2)), v)
    return _out(e1 * _f(exposure_1_s) / (e2 * _f(exposure_2_s)))


# --------------------------------------------------------------------------------------------
# Geometric camera models: lens distortion, fisheye, parallel projections
# --------------------------------------------------------------------------------------------
#
# The distortion maps and their inverse iterations use arithmetic operators only, so that the
# camera plugin (lenssim/camera/plugin.py) runs these same functions on drjit arrays (with the
# coefficients as Python floats): one implementation for the renderer, `CameraGeometry.project`
# and the tests.

#: Fixed-point iterations of `undistort_brown_conrady` (as OpenCV's ``undistortPoints``). With the
#: coefficient sets of the tests and scenes (|k1| ≤ 0.3 at field corners r ≈ 0.55) the residual
#: after 20 iterations is below 1e-9 of the normalised radius (1e-6 px at f = 1000 px);
#: lenssim/scene/checks.py refuses coefficients for which it stays above
#: `UNDISTORT_TOLERANCE_PX` anywhere in the frame.
UNDISTORT_ITERATIONS = 20
#: Newton iterations of `fisheye_undistort_angle` (quadratic convergence from θ = θ_d).
FISHEYE_NEWTON_ITERATIONS = 8
#: Largest residual |distort(undistort(x_d)) − x_d|, in pixels, that the scene checks accept.
UNDISTORT_TOLERANCE_PX = 1e-6

#: OpenCV's order of the distortion coefficients.
DISTORTION_KEYS = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


def _coeffs8(coeffs) -> tuple[float, ...]:
    c = [float(x) for x in coeffs]
    if len(c) > 8:
        raise ValueError(
            f"expected at most 8 distortion coefficients (k1, k2, p1, p2, k3, k4, k5, k6), got {len(c)}"
        )
    return tuple(c + [0.0] * (8 - len(c)))


def distort_brown_conrady(xn, yn, coeffs):
    """Brown–Conrady distortion of normalised image coordinates, OpenCV's model.

    Parameters
    ----------
    xn, yn : array_like (numpy, Python float or drjit array)
        Undistorted normalised coordinates X/Z, Y/Z of the camera frame.
    coeffs : sequence of float
        ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])`` in OpenCV's order; missing ones are 0.

    Returns
    -------
    (xd, yd)
        Distorted normalised coordinates; pixels are ``K · (xd, yd, 1)``.

    Notes
    -----
    With r² = xn² + yn²,

    xd = xn·ρ(r) + 2 p1 xn yn + p2 (r² + 2 xn²),  yd = yn·ρ(r) + p1 (r² + 2 yn²) + 2 p2 xn yn,

    ρ(r) = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶). k1 < 0 is barrel distortion
    (points pulled toward the centre), k1 > 0 pincushion. Arithmetic only: it runs on drjit arrays.

    References
    ----------
    D. C. Brown, "Decentering distortion of lenses", Photogrammetric Engineering 32 (1966);
    the rational form as in OpenCV's ``projectPoints`` (documented in docs/physics.md, Lens
    distortion).

    Examples
    --------
    >>> xd, yd = distort_brown_conrady(0.5, 0.0, (-0.2, 0.0, 0.0, 0.0))
    >>> print(round(xd, 6), yd)
    0.475 0.0
    """
    k1, k2, p1, p2, k3, k4, k5, k6 = _coeffs8(coeffs)
    r2 = xn * xn + yn * yn
    num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))
    radial = num / den
    xy2 = 2.0 * xn * yn
    xd = xn * radial + p1 * xy2 + p2 * (r2 + 2.0 * xn * xn)
    yd = yn * radial + p1 * (r2 + 2.0 * yn * yn) + p2 * xy2
    return xd, yd


def brown_conrady_area_scale(xn, yn, coeffs):
    """Area scale det(∂(x_d, y_d)/∂(x_n, y_n)) of the Brown–Conrady map at undistorted (x_n, y_n).

    Parameters
    ----------
    xn, yn : array_like (numpy, Python float or drjit array)
        Undistorted normalised coordinates.
    coeffs : sequence of float
        As for `distort_brown_conrady`.

    Returns
    -------
    array_like
        J = ∂x_d/∂x·∂y_d/∂y − (∂x_d/∂y)². A film area dA_d images the undistorted area dA_d / J,
        so the irradiance on the distorted film is the undistorted one divided by J: barrel
        distortion (J < 1 off axis) squeezes the image and brightens the edge, pincushion dims it.

    Notes
    -----
    With s = r², ρ = N/D as in `distort_brown_conrady` and ρ' = dρ/ds = (N'D − ND')/D²
    (N' = k1 + 2k2 s + 3k3 s², D' = k4 + 2k5 s + 3k6 s²):

    ∂x_d/∂x = ρ + 2x²ρ' + 2p1 y + 6p2 x,  ∂y_d/∂y = ρ + 2y²ρ' + 6p1 y + 2p2 x,
    ∂x_d/∂y = ∂y_d/∂x = 2xyρ' + 2p1 x + 2p2 y.

    Arithmetic only: it runs on drjit arrays.

    Examples
    --------
    Pure radial barrel k1 = −0.2 on the x axis at x = 0.5: ρ = 0.95, ρ' = −0.2, so
    J = (ρ + 2x²ρ')·ρ = 0.85 × 0.95:

    >>> round(float(brown_conrady_area_scale(0.5, 0.0, (-0.2, 0.0, 0.0, 0.0))), 6)
    0.8075
    """
    k1, k2, p1, p2, k3, k4, k5, k6 = _coeffs8(coeffs)
    s = xn * xn + yn * yn
    num = 1.0 + s * (k1 + s * (k2 + s * k3))
    den = 1.0 + s * (k4 + s * (k5 + s * k6))
    dnum = k1 + s * (2.0 * k2 + s * 3.0 * k3)
    dden = k4 + s * (2.0 * k5 + s * 3.0 * k6)
    rho = num / den
    drho = (dnum * den - num * dden) / (den * den)
    a = rho + 2.0 * xn * xn * drho + 2.0 * p1 * yn + 6.0 * p2 * xn
    d = rho + 2.0 * yn * yn * drho + 6.0 * p1 * yn + 2.0 * p2 * xn
    b = 2.0 * xn * yn * drho + 2.0 * p1 * xn + 2.0 * p2 * yn
    return a * d - b * b


def undistort_brown_conrady(xd, yd, coeffs, iterations: int = UNDISTORT_ITERATIONS):
    """Invert `distort_brown_conrady` by OpenCV's fixed-point iteration.

    Parameters
    ----------
    xd, yd : array_like (numpy, Python float or drjit array)
        Distorted normalised coordinates, K⁻¹ (u, v, 1).
    coeffs : sequence of float
        As for `distort_brown_conrady`.
    iterations : int
        Number of iterations (a fixed count, so that it runs in one drjit kernel).

    Returns
    -------
    (xn, yn)
        Undistorted normalised coordinates: the ray direction (xn, yn, 1) in the camera frame.

    Notes
    -----
    Starting from x = x_d, repeat x ← (x_d − Δt(x)) / ρ(r(x)), Δt the tangential terms, as
    ``cv2.undistortPoints`` does. It converges where the map is a contraction about its
    fixed point, i.e. inside the radius where r·ρ(r) stops increasing (the fold). Beyond the fold
    a film point has no preimage; lenssim/scene/checks.py refuses coefficients that fold inside the
    frame or do not converge to `UNDISTORT_TOLERANCE_PX` there.

    Examples
    --------
    >>> c = (-0.2, 0.05, 0.001, -0.002, 0.0)
    >>> xd, yd = distort_brown_conrady(0.4, -0.3, c)
    >>> xn, yn = undistort_brown_conrady(xd, yd, c)
    >>> print(round(xn, 9), round(yn, 9))
    0.4 -0.3
    """
    k1, k2, p1, p2, k3, k4, k5, k6 = _coeffs8(coeffs)
    x, y = xd, yd
    for _ in range(int(iterations)):
        r2 = x * x + y * y
        inv_radial = (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))) / (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)))
        xy2 = 2.0 * x * y
        dx = p1 * xy2 + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + p2 * xy2
        x, y = (xd - dx) * inv_radial, (yd - dy) * inv_radial
    return x, y


def radial_distortion_slope(r: ArrayLike, coeffs) -> FloatArray:
    """d(r·ρ(r))/dr of the radial part of `distort_brown_conrady` (the fold is where it is 0).

    Notes
    -----
    With N = 1 + k1 r² + k2 r⁴ + k3 r⁶ and D = 1 + k4 r² + k5 r⁴ + k6 r⁶:
    d(rN/D)/dr = (N + r N')/D − r N D'/D².

    Examples
    --------
    >>> print(round(float(radial_distortion_slope(0.5, (-0.2, 0, 0, 0))), 6))  # 1 + 3 k1 r²
    0.85
    """
    k1, k2, _, _, k3, k4, k5, k6 = _coeffs8(coeffs)
    r = _f(r)
    r2 = r * r
    n = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    d = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
    dn = r * (2 * k1 + r2 * (4 * k2 + r2 * 6 * k3))
    dd = r * (2 * k4 + r2 * (4 * k5 + r2 * 6 * k6))
    return _out((n + r * dn) / d - r * n * dd / (d * d))


def fisheye_distort_angle(theta, k):
    """OpenCV's fisheye (equidistant) model: θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸).

    Parameters
    ----------
    theta : array_like (numpy, Python float or drjit array)
        Angle between the ray and the optical axis, radians.
    k : sequence of 4 float
        (k1, k2, k3, k4).

    Returns
    -------
    theta_d
        The distorted angle; the image point lies at radius θ_d in normalised units, so
        (u, v) = (fx·θ_d·cos φ + cx, fy·θ_d·sin φ + cy), φ the azimuth.

    Notes
    -----
    k = 0 is the ideal equidistant fisheye, r = f·θ. Arithmetic only: it runs on drjit arrays.

    References
    ----------
    J. Kannala and S. S. Brandt, "A generic camera model and calibration method for conventional,
    wide-angle, and fish-eye lenses", IEEE TPAMI 28 (2006); OpenCV's ``cv::fisheye`` module uses
    the same polynomial (docs/physics.md, Fisheye).

    Examples
    --------
    >>> print(round(fisheye_distort_angle(1.0, (0.1, 0.0, 0.0, 0.0)), 6))
    1.1
    """
    k1, k2, k3, k4 = (float(c) for c in k)
    t2 = theta * theta
    return theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))


def fisheye_distort_slope(theta, k):
    """dθ_d/dθ = 1 + 3 k1 θ² + 5 k2 θ⁴ + 7 k3 θ⁶ + 9 k4 θ⁸ (the model folds where it is 0).

    Arithmetic only: it runs on numpy and drjit arrays (the camera plugin and the inverse below
    use it).

    Examples
    --------
    >>> print(round(float(fisheye_distort_slope(1.0, (0.1, 0.0, 0.0, 0.0))), 6))
    1.3
    """
    k1, k2, k3, k4 = (float(c) for c in k)
    t2 = theta * theta
    return 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))


def fisheye_undistort_angle(theta_d, k, iterations: int = FISHEYE_NEWTON_ITERATIONS):
    """Invert `fisheye_distort_angle` by Newton's method from θ = θ_d (as OpenCV's fisheye
    ``undistortPoints``).

    Notes
    -----
    θ ← θ − (θ(1 + k1θ² + …) − θ_d) / (1 + 3k1θ² + 5k2θ⁴ + 7k3θ⁶ + 9k4θ⁸). Converges
    quadratically where θ_d(θ) is increasing; lenssim/scene/checks.py refuses coefficients
    that fold inside the frame. Arithmetic only: it runs on drjit arrays.

    Examples
    --------
    >>> k = (0.05, -0.01, 0.002, 0.0)
    >>> print(round(fisheye_undistort_angle(fisheye_distort_angle(1.2, k), k), 9))
    1.2
    """
    k1, k2, k3, k4 = (float(c) for c in k)
    theta = theta_d
    for _ in range(int(iterations)):
        t2 = theta * theta
        f = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - theta_d
        theta = theta - f / fisheye_distort_slope(theta, k)
    return theta


def fisheye_relative_irradiance(theta: ArrayLike, k=(0.0, 0.0, 0.0, 0.0)) -> FloatArray:
    """Relative irradiance E/E(0) of a fisheye with a small entrance pupil, at field angle θ.

    Notes
    -----
    A pupil of area A sees radiance L under cos θ, and the solid angle dω of a film element dA is
    set by the mapping r = f·θ_d(θ): dA = r dr dφ, dω = sin θ dθ dφ, so

    E/E(0) = cos θ · sin θ / (θ_d(θ) · θ_d'(θ)),

    which is cos⁴θ for r = f tan θ (the pinhole law, `cos4_falloff`) and cos θ·sin θ/θ for the
    equidistant fisheye (k = 0). Pupil aberration of real fisheye lenses (a pupil that grows
    off axis) is not modelled.

    References
    ----------
    Derived here from the measurement equation (docs/physics.md, Fisheye); compare the
    cos⁴ derivation in Horn, *Robot Vision* (1986), ch. 10.

    Examples
    --------
    >>> print(round(float(fisheye_relative_irradiance(np.pi / 3)), 6))  # cos·sin/θ
    0.413497
    """
    theta = _f(theta)
    with np.errstate(invalid="ignore", divide="ignore"):
        td = fisheye_distort_angle(theta, k)
        out = np.where(theta > 0, np.cos(theta) * np.sin(theta) / (td * fisheye_distort_slope(theta, k)), 1.0)
    return _out(out)


def project_brown_conrady(points_cam: ArrayLike, K: ArrayLike, coeffs=()) -> NDArray[np.float64]:
    """Perspective projection with Brown–Conrady distortion: u = K · distort(X/Z, Y/Z).

    Parameters
    ----------
    points_cam : array_like, N×3
        Points in the camera frame (metres), Z > 0.
    K : array_like, 3×3
        Intrinsics in pixels (skew K[0, 1] applied after the distortion, as OpenCV's
        ``projectPoints`` applies none).
    coeffs : sequence of float
        (k1, k2, p1, p2, k3, k4, k5, k6), OpenCV's order; empty for none.

    Returns
    -------
    ndarray, N×2
        Pixel coordinates (u, v).

    Examples
    --------
    >>> K = [[1000.0, 0, 320], [0, 1000.0, 240], [0, 0, 1]]
    >>> project_brown_conrady([[0.5, 0.0, 1.0]], K, (-0.2,)).round(3).tolist()
    [[795.0, 240.0]]
    """
    p = np.atleast_2d(_f(points_cam))
    K = _f(K)
    xn, yn = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    xd, yd = distort_brown_conrady(xn, yn, coeffs) if len(coeffs) else (xn, yn)
    return np.column_stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]])


def project_fisheye(points_cam: ArrayLike, K: ArrayLike, k=(0.0, 0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """OpenCV's fisheye projection of camera-frame points (N×3) to pixels (N×2).

    Notes
    -----
    θ = atan2(√(X² + Y²), Z) (valid up to 180°; equal to OpenCV's atan(r) for Z > 0),
    θ_d = `fisheye_distort_angle`, (x', y') = θ_d·(X, Y)/√(X² + Y²),
    u = fx (x' + α y') + cx, v = fy y' + cy with α = K[0, 1]/fx (``cv2.fisheye.projectPoints``).

    Examples
    --------
    >>> K = [[300.0, 0, 320], [0, 300.0, 240], [0, 0, 1]]
    >>> project_fisheye([[1.0, 0.0, 0.0]], K).round(4).tolist()  # 90°: r = f·π/2
    [[791.2389, 240.0]]
    """
    p = np.atleast_2d(_f(points_cam))
    K = _f(K)
    rho = np.hypot(p[:, 0], p[:, 1])
    theta = np.arctan2(rho, p[:, 2])
    td = fisheye_distort_angle(theta, k)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(rho > 0, td / np.where(rho > 0, rho, 1.0), 0.0)
    xd, yd = p[:, 0] * scale, p[:, 1] * scale
    return np.column_stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]])


def project_weak_perspective(
    points_cam: ArrayLike, K: ArrayLike, reference_depth_m: float
) -> NDArray[np.float64]:
    """Weak perspective (scaled orthographic): u = cx + fx·X/Z₀ (+ s·Y/Z₀), v = cy + fy·Y/Z₀.

    Every point is projected as if at the reference depth Z₀: perspective's 1/Z replaced by the
    constant 1/Z₀, so image size no longer depends on depth and parallel lines stay parallel.
    Orthographic projection is the case Z₀ = 1 m with fx = fy = W/view_width_m (pixels per metre).

    References
    ----------
    R. Hartley and A. Zisserman, *Multiple View Geometry*, 2nd ed., section 6.3 (affine cameras);
    docs/physics.md, Parallel projections.

    Examples
    --------
    >>> K = [[800.0, 0, 319.5], [0, 800.0, 239.5], [0, 0, 1]]
    >>> project_weak_perspective([[0.1, -0.05, 7.0]], K, 2.0).round(3).tolist()
    [[359.5, 219.5]]
    """
    p = np.atleast_2d(_f(points_cam))
    K = _f(K)
    x, y = p[:, 0] / reference_depth_m, p[:, 1] / reference_depth_m
    return np.column_stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]])


def project_orthographic(
    points_cam: ArrayLike, resolution: tuple[int, int], view_width_m: float
) -> NDArray[np.float64]:
    """Orthographic projection: u = cx + X·W/view_width_m, v = cy + Y·W/view_width_m.

    cx = (W − 1)/2, cy = (H − 1)/2; square pixels; depth Z plays no part.

    Examples
    --------
    >>> project_orthographic([[0.5, 0.25, 3.0]], (101, 51), 2.0).tolist()
    [[75.25, 37.625]]
    """
    p = np.atleast_2d(_f(points_cam))
    w, h = resolution
    s = w / view_width_m
    return np.column_stack([(w - 1) / 2 + p[:, 0] * s, (h - 1) / 2 + p[:, 1] * s])
