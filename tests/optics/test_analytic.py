"""Closed-form optics in lenssim.optics.analytic, checked against docs/physics.md and brute force."""

import math

import numpy as np
import pytest

from lenssim.optics import analytic as an
from lenssim.units import MM_PER_M

# The worked check of docs/physics.md is quoted to the digits given there, so compare to half a unit
# of the last printed digit.
F_MM, N, S1_M, S2_M, CMAX_MM = 50.0, 2.0, 2.0, 4.0, 0.03

# Gauss-Legendre quadrature of a smooth integrand is exact to rounding long before these sizes;
# 1e-10 leaves room for the summation error.
QUADRATURE_RTOL = 1e-10


def half_unit(digits: int) -> float:
    return 0.5 * 10.0**-digits


# ---------------------------------------------------------------------------------------------
# Thin lens
# ---------------------------------------------------------------------------------------------


def test_image_distance_matches_worked_check():
    assert an.image_distance_mm(F_MM, S1_M) == pytest.approx(51.282, abs=half_unit(3))


def test_image_distance_solves_gaussian_lens_equation():
    s_m = np.array([0.1, 0.5, 2.0, 100.0])
    v = an.image_distance_mm(F_MM, s_m)
    np.testing.assert_allclose(1.0 / (s_m * MM_PER_M) + 1.0 / v, 1.0 / F_MM, rtol=1e-14)


def test_image_distance_is_focal_length_at_infinity_and_infinite_at_focal_plane():
    assert an.image_distance_mm(F_MM, np.inf) == F_MM
    assert an.image_distance_mm(F_MM, F_MM / MM_PER_M) == np.inf


def test_image_distance_is_virtual_inside_focal_length():
    assert an.image_distance_mm(F_MM, 0.025) == pytest.approx(-50.0)


def test_magnification_is_image_over_object_distance():
    m = an.magnification(F_MM, S1_M)
    assert m == pytest.approx(an.image_distance_mm(F_MM, S1_M) / 2000.0, rel=1e-15)
    assert m == pytest.approx(F_MM / (2000.0 - F_MM), rel=1e-14)
    assert an.magnification(F_MM, np.inf) == 0.0


def test_fov_breathes_with_focus():
    # Focusing closer moves the sensor back and narrows the view.
    v1 = an.image_distance_mm(F_MM, S1_M)
    assert an.fov_deg(36.0, v1) < an.fov_deg(36.0, F_MM)
    assert an.fov_deg(36.0, v1) == pytest.approx(math.degrees(2 * math.atan(18.0 / v1)))


def test_aperture_diameter_is_focal_length_over_f_number():
    assert an.aperture_diameter_mm(F_MM, N) == 25.0


def test_coc_matches_worked_check():
    c = an.circle_of_confusion_mm(F_MM, N, S1_M, S2_M)
    assert c == pytest.approx(0.3205, abs=half_unit(4))


def test_coc_is_zero_at_focus_distance():
    assert an.circle_of_confusion_mm(F_MM, N, S1_M, S1_M) == 0.0


def test_coc_two_forms_agree():
    # A |S2 - S1| / S2 * f / (S1 - f) is the other form in docs/physics.md.
    s1, s2 = 2000.0, np.array([500.0, 1500.0, 4000.0, 1e6])
    expected = 25.0 * np.abs(s2 - s1) / s2 * F_MM / (s1 - F_MM)
    got = an.circle_of_confusion_mm(F_MM, N, s1 / MM_PER_M, s2 / MM_PER_M)
    np.testing.assert_allclose(got, expected, rtol=1e-13)


def test_coc_for_object_at_infinity_is_aperture_times_v1_over_s1():
    v1 = an.image_distance_mm(F_MM, S1_M)
    assert an.circle_of_confusion_mm(F_MM, N, S1_M, np.inf) == pytest.approx(25.0 * v1 / 2000.0)


def test_coc_equals_mitsuba_thinlens_blur_with_matched_parameters():
    # docs/physics.md: thinlens blur in px is R |z - d_f| W / (z d_f tan(fov_x/2)); equal to c / pitch
    # when R = f/(2N), d_f = S1 and fov_x comes from v1.
    width_px, sensor_mm = 640, 36.0
    z, d_f, radius = 4.0, S1_M, F_MM / (2 * N) / MM_PER_M
    half_fov = math.radians(an.fov_deg(sensor_mm, an.image_distance_mm(F_MM, S1_M))) / 2
    mitsuba_px = radius * abs(z - d_f) * width_px / (z * d_f * math.tan(half_fov))
    lens_px = an.circle_of_confusion_mm(F_MM, N, S1_M, z) / (sensor_mm / width_px)
    assert mitsuba_px == pytest.approx(lens_px, rel=1e-12)


def test_hyperfocal_matches_worked_check():
    assert an.hyperfocal_distance_m(F_MM, N, CMAX_MM) == pytest.approx(41.717, abs=half_unit(3))


def test_depth_of_field_matches_worked_check():
    near, far = an.depth_of_field_m(F_MM, N, S1_M, CMAX_MM)
    assert near == pytest.approx(1.9106, abs=half_unit(4))
    assert far == pytest.approx(2.0982, abs=half_unit(4))


def test_depth_of_field_limits_have_exactly_the_acceptable_blur():
    s1 = np.array([0.5, 2.0, 10.0, 30.0])
    near, far = an.depth_of_field_m(F_MM, N, s1, CMAX_MM)
    np.testing.assert_allclose(an.circle_of_confusion_mm(F_MM, N, s1, near), CMAX_MM, rtol=1e-12)
    np.testing.assert_allclose(an.circle_of_confusion_mm(F_MM, N, s1, far), CMAX_MM, rtol=1e-12)


def test_depth_of_field_is_unbounded_from_the_hyperfocal_distance_on():
    h = an.hyperfocal_distance_m(F_MM, N, CMAX_MM)
    near, far = an.depth_of_field_m(F_MM, N, np.array([h, 2 * h, np.inf]), CMAX_MM)
    assert np.all(np.isinf(far))
    # Focused at H the near limit is H/2; focused at infinity it is H - f.
    assert near[0] == pytest.approx(h / 2, rel=1e-14)
    assert near[2] == pytest.approx(h - F_MM / MM_PER_M, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# Pinhole
# ---------------------------------------------------------------------------------------------


def test_pinhole_blur_is_hole_shadow():
    assert an.pinhole_blur_diameter_mm(0.3, 50.0, 1.0) == pytest.approx(0.3 * 1050.0 / 1000.0)
    assert an.pinhole_blur_diameter_mm(0.3, 50.0, np.inf) == 0.3


def test_airy_first_zero_radius():
    assert an.airy_first_zero_radius_mm(550.0, 50.0, 0.3) == pytest.approx(
        1.22 * 550e-6 * 50.0 / 0.3, rel=1e-14
    )


def test_rayleigh_pinhole_diameter():
    assert an.rayleigh_pinhole_diameter_mm(50.0, 550.0) == pytest.approx(
        1.9 * math.sqrt(50.0 * 550e-6), rel=1e-14
    )


# ---------------------------------------------------------------------------------------------
# Radiometry
# ---------------------------------------------------------------------------------------------


def numerical_disc_irradiance(radiance, a_mm, v_mm, rho_mm, n_r=400, n_psi=400):
    """L * integral over the lens disc of cos^4(theta) / v^2 dA, by polar quadrature.

    Gauss-Legendre in the radius and the (spectrally accurate) periodic trapezoid rule in the
    azimuth; the film point sits at (rho, 0, -v).
    """
    nodes, weights = np.polynomial.legendre.leggauss(n_r)
    r = 0.5 * a_mm * (nodes + 1.0)
    w_r = 0.5 * a_mm * weights
    psi = 2 * np.pi * np.arange(n_psi) / n_psi
    rr, pp = np.meshgrid(r, psi, indexing="ij")
    dist2 = v_mm**2 + (rr * np.cos(pp) - rho_mm) ** 2 + (rr * np.sin(pp)) ** 2
    cos4 = v_mm**4 / dist2**2
    integrand = radiance * cos4 / v_mm**2 * rr
    return float(np.sum(integrand * w_r[:, None]) * (2 * np.pi / n_psi))


@pytest.mark.parametrize(
    ("a_mm", "rho_mm"),
    [(17.857, 0.0), (17.857, 10.0), (17.857, 40.0), (12.5, 28.87), (3.125, 5.0), (60.0, 30.0)],
)
def test_disc_irradiance_equals_numerical_cos4_integral(a_mm, rho_mm):
    v_mm, radiance = 50.0, 3.0
    expected = numerical_disc_irradiance(radiance, a_mm, v_mm, rho_mm)
    got = an.disc_irradiance(radiance, a_mm, v_mm, rho_mm)
    assert got == pytest.approx(expected, rel=QUADRATURE_RTOL)


def test_disc_irradiance_on_axis_is_pi_l_sin2_alpha():
    a, v = np.array([1.0, 12.5, 50.0, 200.0]), 50.0
    sin2_alpha = np.sin(np.arctan(a / v)) ** 2
    np.testing.assert_allclose(an.disc_irradiance(2.0, a, v, 0.0), np.pi * 2.0 * sin2_alpha)
    np.testing.assert_allclose(an.on_axis_irradiance(2.0, a, v), np.pi * 2.0 * sin2_alpha)


def test_disc_irradiance_agrees_with_the_textbook_form_of_the_formula():
    # The stable rewrite must equal (pi L / 2) [1 - B / sqrt(D)] where that form is accurate.
    a, v = 17.857, 50.0
    rho = np.linspace(0.0, 80.0, 33)
    b = v**2 + rho**2 - a**2
    d = (v**2 + rho**2 + a**2) ** 2 - 4 * a**2 * rho**2
    np.testing.assert_allclose(
        an.disc_irradiance(1.0, a, v, rho), 0.5 * np.pi * (1 - b / np.sqrt(d)), rtol=1e-12
    )


def test_disc_irradiance_tends_to_cos4_law_for_small_apertures():
    # The relative deviation from cos^4 is (a/v)^2 to leading order (on axis exactly
    # 1/(1 + (a/v)^2)), so bound it by twice that.
    v = 50.0
    theta = np.radians(np.linspace(0.0, 30.0, 31))
    for f_number in (16.0, 64.0, 256.0):
        a = v / (2 * f_number)
        exact = an.disc_irradiance(1.0, a, v, v * np.tan(theta))
        textbook = an.cos4_irradiance(1.0, 2 * a, v, theta)
        np.testing.assert_allclose(exact / textbook, 1.0, rtol=0, atol=2 * (a / v) ** 2)
        np.testing.assert_allclose(exact / exact[0], an.cos4_falloff(theta), atol=2 * (a / v) ** 2)


def test_field_angle_is_atan_of_film_radius_over_image_distance():
    assert an.field_angle_rad(50.0 * math.tan(0.3), 50.0) == pytest.approx(0.3, rel=1e-15)


def test_fit_cos_power_recovers_the_exponent_of_an_exact_power():
    theta = np.radians(np.linspace(1.0, 30.0, 30))
    assert an.fit_cos_power(theta, np.cos(theta) ** 3.7) == pytest.approx(3.7, rel=1e-13)


# docs/physics.md table: cos^n fit to the exact disc formula over 1-30 deg, f = 50 mm, two decimals.
COS_POWER_TABLE = {1.4: 3.30, 2.0: 3.63, 4.0: 3.90, 8.0: 3.98}
# The table's two decimals hold for a dense (continuous) sampling of the field angle; a 0.01 deg
# grid is dense (whole-degree steps give 3.64 at f/2).
FIT_ANGLES_RAD = np.radians(np.linspace(1.0, 30.0, 2901))


def fitted_cos_power(f_number, image_distance_mm):
    a = F_MM / (2 * f_number)
    rho = image_distance_mm * np.tan(FIT_ANGLES_RAD)
    rel = an.disc_irradiance(1.0, a, image_distance_mm, rho) / an.on_axis_irradiance(
        1.0, a, image_distance_mm
    )
    return an.fit_cos_power(FIT_ANGLES_RAD, rel)


@pytest.mark.parametrize(("f_number", "table_n"), sorted(COS_POWER_TABLE.items()))
def test_cos_power_fit_reproduces_table_when_focused_at_infinity(f_number, table_n):
    # The table is for focus at infinity (v = f = 50 mm): 3.299, 3.634, 3.904, 3.976.
    v = an.image_distance_mm(F_MM, np.inf)
    assert fitted_cos_power(f_number, v) == pytest.approx(table_n, abs=half_unit(2))


def test_cos_power_table_is_not_for_focus_at_5_m():
    # Focused at 5 m (v = 50.505 mm) the fit gives 3.311, 3.641, 3.906, 3.976: all but f/8 miss.
    v = an.image_distance_mm(F_MM, 5.0)
    misses = [f for f, n in COS_POWER_TABLE.items() if abs(fitted_cos_power(f, v) - n) > half_unit(2)]
    assert sorted(misses) == [1.4, 2.0, 4.0]


@pytest.mark.parametrize(("f_number", "ratio"), [(8.0, 1.996), (2.0, 1.94)])
def test_one_stop_halves_light_only_approximately(f_number, ratio):
    # E is proportional to sin^2(alpha); one stop multiplies N by sqrt(2) (f/11.3, f/2.83).
    v = an.image_distance_mm(F_MM, 5.0)
    e_open = an.on_axis_irradiance(1.0, F_MM / (2 * f_number), v)
    e_stopped = an.on_axis_irradiance(1.0, F_MM / (2 * f_number * math.sqrt(2)), v)
    digits = len(str(ratio).split(".")[1])
    assert e_open / e_stopped == pytest.approx(ratio, abs=half_unit(digits))


def test_functions_broadcast_and_accept_floats():
    e = an.disc_irradiance(1.0, np.array([[5.0], [10.0]]), 50.0, np.array([0.0, 10.0, 20.0]))
    assert e.shape == (2, 3)
    assert isinstance(an.disc_irradiance(1.0, 5.0, 50.0, 10.0), float)
    near, far = an.depth_of_field_m(F_MM, np.array([2.0, 8.0]), np.array([[1.0], [50.0]]), 0.03)
    assert near.shape == far.shape == (2, 2)
    assert isinstance(near[0, 0], float)


# ---------------------------------------------------------------------------------------------
# Edge profiles
# ---------------------------------------------------------------------------------------------


GAUSS_NODES, GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(64)


def gauss_in_arcsine(fn, lo, hi, c):
    """Integral of fn(s) over [lo, hi] inside [-c/2, c/2], with s = (c/2) sin u.

    The substitution removes the square-root behaviour of the disc profiles at s = +-c/2, so
    Gauss-Legendre converges to rounding.
    """
    u_lo, u_hi = np.arcsin(2 * lo / c), np.arcsin(2 * hi / c)
    u = 0.5 * (u_hi - u_lo) * GAUSS_NODES + 0.5 * (u_hi + u_lo)
    s = 0.5 * c * np.sin(u)
    return 0.5 * (u_hi - u_lo) * np.sum(GAUSS_WEIGHTS * fn(s) * 0.5 * c * np.cos(u))


def numerical_disc_esf(x, c):
    """Fraction of a disc of diameter c lying left of x: the integral of its chord lengths."""

    def chord(s):
        return 2 * np.sqrt(np.maximum((c / 2) ** 2 - s**2, 0.0))

    area = np.pi * c**2 / 4
    return np.array([gauss_in_arcsine(chord, -c / 2, np.clip(xi, -c / 2, c / 2), c) / area for xi in x])


def test_disc_esf_is_the_integral_of_the_disc_line_spread():
    c = 3.0
    x = np.linspace(-1.4, 1.4, 15)
    np.testing.assert_allclose(an.disc_edge_spread(x, c), numerical_disc_esf(x, c), atol=1e-13)


def test_disc_esf_is_half_at_the_edge_and_saturates_outside_the_disc():
    assert an.disc_edge_spread(0.0, 2.0) == 0.5
    np.testing.assert_array_equal(an.disc_edge_spread([-5.0, -1.0, 1.0, 5.0], 2.0), [0, 0, 1, 1])


def test_disc_esf_of_zero_blur_is_a_step():
    np.testing.assert_array_equal(an.disc_edge_spread([-1.0, 0.0, 1.0], 0.0), [0.0, 0.5, 1.0])


def bisect(fn, target, lo, hi, iterations=200):
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fn(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


def test_disc_esf_10_90_width_is_0687049_times_blur_diameter():
    c = 7.0
    x10 = bisect(lambda x: an.disc_edge_spread(x, c), 0.1, -c, c)
    x90 = bisect(lambda x: an.disc_edge_spread(x, c), 0.9, -c, c)
    assert (x90 - x10) / c == pytest.approx(0.687049, abs=half_unit(6))
    assert an.edge_width_10_90(c) == pytest.approx(x90 - x10, rel=1e-12)


@pytest.mark.parametrize("c_px", [0.3, 1.0, 2.5, 8.0])
def test_box_esf_is_the_pixel_average_of_the_disc_esf(c_px):
    # Average over [x - 1/2, x + 1/2]: the part beyond the disc is 1 on the bright side and 0 on
    # the dark side; the part inside it is integrated numerically.
    x = np.linspace(-6.0, 6.0, 49)
    expected = np.zeros_like(x)
    for i, xi in enumerate(x):
        lo, hi = xi - 0.5, xi + 0.5
        expected[i] = max(hi - max(lo, c_px / 2), 0.0)
        in_lo, in_hi = np.clip([lo, hi], -c_px / 2, c_px / 2)
        if in_hi > in_lo:
            expected[i] += gauss_in_arcsine(lambda s: an.disc_edge_spread(s, c_px), in_lo, in_hi, c_px)
    np.testing.assert_allclose(an.disc_edge_spread_box(x, c_px), expected, atol=1e-13)


def test_box_esf_of_zero_blur_is_the_pixel_ramp():
    x = np.linspace(-2.0, 2.0, 17)
    np.testing.assert_allclose(an.disc_edge_spread_box(x, 0.0), np.clip(x + 0.5, 0.0, 1.0))


def test_box_esf_10_90_width_tends_to_the_plain_disc_value_for_large_blur():
    # The box adds a variance of 1/12 px^2, so the relative excess width falls as 1/c^2.
    for c in (5.0, 20.0, 200.0):
        x10 = bisect(lambda x, c=c: an.disc_edge_spread_box(x, c), 0.1, -c, c)
        x90 = bisect(lambda x, c=c: an.disc_edge_spread_box(x, c), 0.9, -c, c)
        excess = (x90 - x10) / c - an.DISC_ESF_10_90_WIDTH
        assert 0.0 < excess < 1.0 / c**2


# ---------------------------------------------------------------------------------------------
# Optical vignetting
# ---------------------------------------------------------------------------------------------


def test_circle_overlap_of_disjoint_circles_is_zero():
    assert an.circle_overlap_area(1.0, 2.0, 3.0) == 0.0
    assert an.circle_overlap_area(1.0, 2.0, 10.0) == 0.0


def test_circle_overlap_of_contained_circle_is_its_area():
    assert an.circle_overlap_area(1.0, 3.0, 1.5) == pytest.approx(np.pi)
    assert an.circle_overlap_area(3.0, 1.0, 0.0) == pytest.approx(np.pi)
    assert an.circle_overlap_area(2.0, 2.0, 0.0) == pytest.approx(4 * np.pi)


def test_circle_overlap_of_equal_circles_through_each_others_centre():
    # Two unit circles a radius apart overlap in 2 pi/3 - sqrt(3)/2.
    r = 1.7
    expected = r**2 * (2 * np.pi / 3 - np.sqrt(3) / 2)
    assert an.circle_overlap_area(r, r, r) == pytest.approx(expected, rel=1e-14)


def test_circle_overlap_is_continuous_at_tangency_and_symmetric():
    eps = 1e-9
    assert an.circle_overlap_area(1.0, 2.0, 3.0 - eps) == pytest.approx(0.0, abs=1e-12)
    assert an.circle_overlap_area(1.0, 2.0, 1.0 + eps) == pytest.approx(np.pi, rel=1e-6)
    d = np.linspace(0.0, 3.5, 36)
    np.testing.assert_allclose(
        an.circle_overlap_area(1.0, 2.0, d), an.circle_overlap_area(2.0, 1.0, d), rtol=1e-13
    )


def test_circle_overlap_matches_a_grid_count():
    r1, r2, d = 1.0, 1.5, 1.2
    n = 2001
    h = 2 * r1 / n
    xs = -r1 + (np.arange(n) + 0.5) * h
    x, y = np.meshgrid(xs, xs)
    inside = (x**2 + y**2 <= r1**2) & ((x - d) ** 2 + y**2 <= r2**2)
    # Cells cut by the two boundaries: error ~ perimeter * h / n_independent, well under 1e-3.
    assert an.circle_overlap_area(r1, r2, d) == pytest.approx(inside.sum() * h * h, rel=1e-3)


def test_accepted_disc_is_the_stop_seen_from_the_lens_through_the_conjugate_point():
    r_s, d_s, z, phi = 15.0, 20.0, 2000.0, math.radians(20.0)
    radius, offset = an.stop_accepted_disc_mm(r_s, d_s, z, phi)
    # Trace rays from lens points p (lateral, on the film point's side) to the conjugate point at
    # depth z, which lies at -z tan(phi); a ray passes if it crosses the stop plane inside r_s.
    q = -z * math.tan(phi)
    p = np.linspace(-40.0, 40.0, 80001)
    passes = np.abs(p + (q - p) * d_s / z) <= r_s
    assert p[passes].min() == pytest.approx(offset - radius, abs=1e-3)
    assert p[passes].max() == pytest.approx(offset + radius, abs=1e-3)


def test_accepted_disc_for_distant_points_is_the_stop_shifted_by_its_parallax():
    radius, offset = an.stop_accepted_disc_mm(15.0, 20.0, np.inf, 0.3)
    assert radius == 15.0
    assert offset == pytest.approx(20.0 * math.tan(0.3))


def test_unvignetted_fraction_is_one_on_axis_and_falls_with_field_angle():
    phi = np.radians(np.linspace(0.0, 40.0, 41))
    frac = an.unvignetted_fraction(12.5, 15.0, 20.0, 2000.0, phi)
    assert frac[0] == 1.0
    assert np.all(np.diff(frac) <= 0.0)
    assert frac[-1] < 1.0


def test_vignetting_grows_with_the_aperture():
    a = np.array([3.125, 6.25, 12.5, 17.857])
    frac = an.unvignetted_fraction(a, 15.0, 20.0, 2000.0, math.radians(25.0))
    assert np.all(np.diff(frac) < 0.0)


def test_unvignetted_fraction_matches_ray_counting_over_the_aperture():
    a, r_s, d_s, z, phi = 12.5, 15.0, 20.0, 2000.0, math.radians(20.0)
    n = 1601
    xs = np.linspace(-a, a, n)
    px, py = np.meshgrid(xs, xs)
    on_lens = px**2 + py**2 <= a**2
    qx = -z * math.tan(phi)
    sx, sy = px + (qx - px) * d_s / z, py * (1 - d_s / z)
    passes = on_lens & (sx**2 + sy**2 <= r_s**2)
    counted = passes.sum() / on_lens.sum()
    expected = an.unvignetted_fraction(a, r_s, d_s, z, phi)
    # Boundary cells: relative error ~ a few / n.
    assert expected == pytest.approx(counted, abs=5.0 / n)
