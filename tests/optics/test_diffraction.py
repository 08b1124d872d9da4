"""Diffraction kernels and convolution in lenssim.optics.diffraction, against Fraunhofer theory.

Each test states the analytic expectation, the quantity measured, and where its tolerance comes
from. Figures measured when these tests were written are quoted in the docstrings.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage, special

from lenssim.optics import analytic as an
from lenssim.optics import diffraction as dif
from lenssim.units import MM_PER_NM

V_MM = 50.0  # aperture-to-sensor distance
LAM_NM = 540.0  # green
LAM_MM = LAM_NM * MM_PER_NM
J11 = special.jn_zeros(1, 1)[0]  # first zero of J1, 3.8317

# Float64 FFT convolution of kernels summing to 1 keeps sums and constants to ~1e-15 relative
# (round-off grows as eps * log2(N)); 1e-9 leaves five orders of margin and is far inside the
# issue's 0.5 % energy budget and the 1e-6 asked of uniform images.
ROUNDOFF_RTOL = 1e-9


def _parabola_vertex(x: np.ndarray, y: np.ndarray, i: int) -> float:
    """Vertex of the parabola through the 3 samples around index i (the classic 3-point fit).

    Near a dark ring I ~ A u^2 (1 - alpha u) with u the distance to the zero; the 3-point vertex
    is then biased by alpha h^2 / 2, about 1.5 px / r0_px for the Airy envelope r^-3 (0.05 % of
    r0 at r0 = 55 px) and 1 px / x0_px for sinc^2 (0.16 % at x0 = 25 px): far inside 2 %.
    """
    c = np.polyfit(x[i - 1 : i + 2], y[i - 1 : i + 2], 2)
    return -c[1] / (2.0 * c[0])


def _azimuthal_profile(kernel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # Mean value in 1-px rings, placed at the mean radius of the pixels in each ring.
    r_c = kernel.shape[0] // 2
    y, x = np.indices(kernel.shape) - r_c
    r = np.hypot(x, y)
    ring = np.rint(r).astype(int).ravel()
    count = np.bincount(ring)
    return np.bincount(ring, r.ravel()) / count, np.bincount(ring, kernel.ravel()) / count


# ---------------------------------------------------------------------------------------------
# Polygon vertices
# ---------------------------------------------------------------------------------------------


def test_polygon_vertices_lie_on_the_circle_starting_at_rotation_toward_plus_y():
    # Vertex k at angle rotation + 360 k / n on the circle of radius D/2; angles run from +x
    # toward +y (y down in the camera frame).
    v = dif.aperture_polygon_vertices(3.0, 6, 10.0)
    assert v.shape == (6, 2)
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), 1.5, rtol=1e-14)
    angles = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
    np.testing.assert_allclose((angles - 10.0) % 360.0, 60.0 * np.arange(6), atol=1e-12)
    assert v[1, 1] > v[0, 1]  # the second vertex is further toward +y (down)


def test_polygon_area_is_the_regular_polygon_formula():
    # Shoelace area = (n/2) R^2 sin(2 pi / n).
    for n in (3, 5, 6, 9):
        x, y = dif.aperture_polygon_vertices(2.0, n, 17.0).T
        area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        assert area == pytest.approx(0.5 * n * np.sin(2.0 * np.pi / n), rel=1e-13)


def test_polygon_vertices_reject_one_two_or_negative_blades_and_circle_has_none():
    for bad in (1, 2, -3):
        with pytest.raises(ValueError, match="blades"):
            dif.aperture_polygon_vertices(1.0, bad, 0.0)
    assert dif.aperture_polygon_vertices(1.0, 0, 0.0).shape == (0, 2)


# ---------------------------------------------------------------------------------------------
# Airy kernel
# ---------------------------------------------------------------------------------------------


def test_rgb_wavelengths_are_the_documented_ones():
    assert dif.RGB_WAVELENGTHS_NM == (610.0, 540.0, 465.0)


def test_airy_kernel_is_odd_centred_normalised_and_radius_defaults_to_eight_rings():
    # Default R = ceil(8 r0 / p) clamped to [3, 256] px, r0 = 1.22 lambda v / d.
    p_mm, d_mm = 0.01, 0.3
    r0_px = float(an.airy_first_zero_radius_mm(LAM_NM, V_MM, d_mm)) / p_mm
    k = dif.psf_airy(p_mm, V_MM, d_mm, LAM_NM)
    r = int(np.ceil(8.0 * r0_px))
    assert k.shape == (2 * r + 1, 2 * r + 1)
    assert k.sum() == pytest.approx(1.0, rel=1e-14)
    assert np.unravel_index(k.argmax(), k.shape) == (r, r)
    np.testing.assert_allclose(k, k.T, rtol=1e-12)
    np.testing.assert_allclose(k, k[::-1, ::-1], rtol=1e-12)
    assert dif.default_psf_radius_px(0.01, V_MM, 25.0, LAM_NM) == dif.MIN_RADIUS_PX
    assert dif.default_psf_radius_px(0.0005, V_MM, 0.3, LAM_NM) == dif.MAX_RADIUS_PX


def test_airy_first_dark_ring_is_at_1p22_lambda_v_over_d():
    """Expect the first minimum at r0 = 1.22 lambda v / d (exactly j_{1,1}/pi = 1.2197).

    p = 2 um and d = 0.3 mm put r0 = 109.8 um = 54.9 px. Measured: the azimuthally averaged
    profile's minimum, refined by a 3-point parabola, at 0.10985 mm, +0.04 % from 1.22 lambda v/d
    (+0.07 % from the exact factor, the size of the 3-point vertex bias). The issue asks 2 %.
    """
    tol = 0.02  # issue 3, section 3
    p_mm, d_mm = 0.002, 0.3
    r0_mm = float(an.airy_first_zero_radius_mm(LAM_NM, V_MM, d_mm))
    k = dif.psf_airy(p_mm, V_MM, d_mm, LAM_NM, radius_px=80)
    r_px, prof = _azimuthal_profile(k)
    window = (r_px > 0.8 * r0_mm / p_mm) & (r_px < 1.2 * r0_mm / p_mm)
    i = int(np.flatnonzero(window)[np.argmin(prof[window])])
    ring_mm = _parabola_vertex(r_px, prof, i) * p_mm
    assert ring_mm == pytest.approx(r0_mm, rel=tol)
    # Against the exact zero, tighter: the 3-point vertex bias is ~0.05 % (see _parabola_vertex).
    exact_mm = J11 / np.pi * LAM_MM * V_MM / d_mm
    assert ring_mm == pytest.approx(exact_mm, rel=0.005)


# ---------------------------------------------------------------------------------------------
# General apertures
# ---------------------------------------------------------------------------------------------


def test_aperture_psf_of_a_circle_matches_the_airy_kernel():
    """|FT(disc)|^2 evaluated on the pupil grid must reproduce [2 J1(x)/x]^2.

    The pupil is 128 coverage-weighted cells across; the grey rim differs from the sharp circle
    in a band one cell wide, whose far field grows as (pi f delta)^2 with the pupil frequency f,
    about 3e-3 of the local value at this kernel's edge (f delta = 0.017). After normalisation
    the peak moves by that times the tail's share of energy, a few 1e-4: measured max |diff| =
    1.4e-4 of the peak. Tolerance 1e-3 of the peak.
    """
    tol_of_peak = 1e-3
    p_mm, d_mm = 0.002, 0.3
    a = dif.psf_airy(p_mm, V_MM, d_mm, LAM_NM, radius_px=100)
    b = dif.psf_aperture(p_mm, V_MM, LAM_NM, d_mm, radius_px=100)
    assert np.abs(a - b).max() < tol_of_peak * a.max()


def test_hexagon_psf_has_sixfold_symmetry():
    """A regular hexagon's |FT|^2 is invariant under 60 deg rotations; 30 deg is not a symmetry.

    The kernel is rotated by cubic-spline resampling (scipy.ndimage.rotate, order 3) and
    compared inside r < R - 10 px (the corners leave the array). Spline error scales as
    (h / L)^4 with L ~ r0 / 3.8 = 7 px the core's length scale: ~1e-5 of the peak; the pupil
    grid, square rather than hexagonal, adds a similar asymmetry. Measured: 1.6e-5 of the peak
    for 60 deg, 1.1e-2 for 30 deg. Tolerance 1e-3 of the peak, and 30 deg must exceed it 5-fold
    so that the test can fail.
    """
    tol_of_peak = 1e-3
    p_mm, d_mm, r = 0.002, 0.3, 100
    k = dif.psf_aperture(p_mm, V_MM, LAM_NM, d_mm, blades=6, radius_px=r, oversample=3)
    y, x = np.indices(k.shape) - r
    inside = np.hypot(x, y) < r - 10

    def rotation_error(angle_deg: float) -> float:
        rotated = ndimage.rotate(k, angle_deg, reshape=False, order=3)
        return float(np.abs(rotated - k)[inside].max() / k.max())

    assert rotation_error(60.0) < tol_of_peak
    assert rotation_error(-120.0) < tol_of_peak
    assert rotation_error(30.0) > 5.0 * tol_of_peak


def test_hexagon_spikes_point_along_edge_normals():
    """Spikes run perpendicular to the edges: for a vertex at r, at r + 30 deg + k 60 deg.

    Energy beyond 2 r0 in a +-5 deg wedge around the edge normal versus around the vertex
    direction: measured 10.9x for rotation 0 (a circle gives 1x). This pins the orientation: with
    rotation 0 the spikes are along y, not x. Threshold 5x.
    """
    p_mm, d_mm, r = 0.004, 0.3, 150
    r0_px = float(an.airy_first_zero_radius_mm(LAM_NM, V_MM, d_mm)) / p_mm
    y, x = np.indices((2 * r + 1, 2 * r + 1)) - r
    radius, angle = np.hypot(x, y), np.degrees(np.arctan2(y, x))
    ring = (radius > 2.0 * r0_px) & (radius < r)

    for rotation_deg in (0.0, 10.0):
        k = dif.psf_aperture(
            p_mm,
            V_MM,
            LAM_NM,
            d_mm,
            blades=6,
            rotation_deg=rotation_deg,
            radius_px=r,
            oversample=3,
        )

        def wedge(direction_deg: float, k=k) -> float:
            off = (angle - direction_deg + 180.0) % 360.0 - 180.0
            return float(k[ring & (np.abs(off) < 5.0)].sum())

        assert wedge(rotation_deg + 30.0) > 5.0 * wedge(rotation_deg)
        if rotation_deg == 0.0:
            assert wedge(90.0) > 5.0 * wedge(0.0)


def test_square_psf_zeros_are_at_lambda_v_over_side():
    """A square of side s gives sinc^2(s x / (lambda v)) sinc^2(s y / (lambda v)): zeros at
    x = lambda v / s along both axes.

    blades=4 with rotation 45 deg has axis-parallel edges, s = D / sqrt(2); D is chosen so that
    lambda v / s = 25 px. The PSF is separable, so the pixel rows through the centre keep the
    zero's position. Measured: 25.05 px along x and along y (+0.19 %, the 3-point vertex bias
    of `_parabola_vertex`). Tolerance 2 %.
    """
    tol = 0.02
    p_mm, r = 0.002, 60
    zero_px = 25.0
    side_mm = LAM_MM * V_MM / (zero_px * p_mm)
    k = dif.psf_aperture(p_mm, V_MM, LAM_NM, side_mm * np.sqrt(2.0), blades=4, rotation_deg=45.0, radius_px=r)
    offsets = np.arange(r + 1, dtype=float)
    for profile in (k[r, r:], k[r:, r]):
        i = 15 + int(np.argmin(profile[15:35]))
        assert _parabola_vertex(offsets, profile, i) == pytest.approx(zero_px, rel=tol)


def _rectangle_psf(p_mm: float, width_mm: float, height_mm: float, r: int, oversample: int):
    # Pixel-integrated sinc^2(w x / (lambda v)) sinc^2(h y / (lambda v)), the same sub-samples
    # as the module, sum 1.
    s_mm = ((np.arange((2 * r + 1) * oversample) + 0.5) / oversample - r - 0.5) * p_mm
    fx = np.sinc(width_mm * s_mm / (LAM_MM * V_MM)) ** 2
    fy = np.sinc(height_mm * s_mm / (LAM_MM * V_MM)) ** 2
    n = 2 * r + 1
    k = np.outer(fy, fx).reshape(n, oversample, n, oversample).sum(axis=(1, 3))
    return k / k.sum()


def test_rectangular_masks_give_separable_sinc_squared_with_rows_along_y():
    """A clear rectangle w x h gives sinc^2(w x / (lambda v)) sinc^2(h y / (lambda v)).

    A mask's cells are transformed exactly (each one a uniform square, hence the sinc factor of
    one cell), so a rectangle made of whole cells must match the closed form to round-off: the
    clear mask (w = h = D) and a slit of 16 of the 64 rows (h = D / 4), which must spread light
    along y, not x: mask rows run along y. Tolerance: 1e-9 of the peak (float64 matrix products).
    """
    p_mm, side_mm, r, oversample = 0.005, 0.4, 70, 3
    clear = dif.psf_aperture(
        p_mm, V_MM, LAM_NM, side_mm, mask=np.ones((64, 64)), radius_px=r, oversample=oversample
    )
    expected = _rectangle_psf(p_mm, side_mm, side_mm, r, oversample)
    np.testing.assert_allclose(clear, expected, rtol=0, atol=ROUNDOFF_RTOL * expected.max())

    slit = np.zeros((64, 64))
    slit[24:40, :] = 1.0
    k = dif.psf_aperture(p_mm, V_MM, LAM_NM, side_mm, mask=slit, radius_px=r, oversample=oversample)
    expected = _rectangle_psf(p_mm, side_mm, side_mm / 4.0, r, oversample)
    np.testing.assert_allclose(k, expected, rtol=0, atol=ROUNDOFF_RTOL * expected.max())
    assert np.abs(k - expected.T).max() > 0.1 * expected.max()


def test_aperture_rejects_blades_with_mask_and_bad_masks():
    with pytest.raises(ValueError, match="either"):
        dif.psf_aperture(0.002, V_MM, LAM_NM, 0.3, blades=6, mask=np.ones((8, 8)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        dif.psf_aperture(0.002, V_MM, LAM_NM, 0.3, mask=np.full((8, 8), 2.0))
    with pytest.raises(ValueError, match="opaque"):
        dif.psf_aperture(0.002, V_MM, LAM_NM, 0.3, mask=np.zeros((8, 8)))


# ---------------------------------------------------------------------------------------------
# Convolution
# ---------------------------------------------------------------------------------------------


def test_convolution_moves_light_by_the_kernel_offset():
    # psf[R + dy, R + dx] sends light dx columns right and dy rows down.
    k = np.zeros((5, 5))
    k[2 + 1, 2 + 2] = 1.0  # dy = 1, dx = 2
    img = np.zeros((9, 9))
    img[4, 3] = 1.0
    out = dif.convolve_image(img, k)
    assert np.unravel_index(out.argmax(), out.shape) == (5, 5)


def test_uniform_image_stays_uniform_up_to_the_border():
    """A constant image convolved with any kernel summing to 1 is the same constant.

    Mirror extension of a constant is constant, so this holds at the border too, for a circle
    and for a 10-deg hexagon (not mirror-symmetric), even with a kernel wider than the image.
    Tolerance: `ROUNDOFF_RTOL`.
    """
    img = np.full((48, 64, 3), 3.5)
    out = dif.apply_diffraction(img, 0.01, V_MM, 0.3)  # r0 = 11-12 px, R capped at 64 px
    np.testing.assert_allclose(out, 3.5, rtol=ROUNDOFF_RTOL)
    hexagon = dif.psf_aperture(0.01, V_MM, LAM_NM, 0.3, blades=6, rotation_deg=10.0, radius_px=70)
    np.testing.assert_allclose(dif.convolve_image(img[..., 0], hexagon), 3.5, rtol=ROUNDOFF_RTOL)


def test_convolution_conserves_energy_of_interior_content():
    """Sum of the image is kept when the content is farther than the kernel radius from the border.

    A point source and a synthetic scene (discs and a bar) 40 px inside a 160 x 160 image, R = 30.
    Tolerance: `ROUNDOFF_RTOL` (issue 3 asks 0.5 %).
    """
    rng = np.random.default_rng(3)
    y, x = np.indices((160, 160))
    scene = np.zeros((160, 160))
    for cy, cx, rad in ((60, 60, 12), (100, 90, 8), (70, 110, 5)):
        scene += 2.0 * (np.hypot(y - cy, x - cx) < rad)
    scene[45:115, 75:80] += 1.0
    scene[40:120, 40:120] += rng.uniform(0.0, 0.5, (80, 80))
    point = np.zeros((160, 160))
    point[80, 80] = 1.0

    hexagon = dif.psf_aperture(0.004, V_MM, LAM_NM, 0.3, blades=6, rotation_deg=7.0, radius_px=30)
    for img in (scene, point):
        out = dif.convolve_image(img, hexagon)
        assert out.sum() == pytest.approx(img.sum(), rel=ROUNDOFF_RTOL)

    rgb = np.stack([scene, 0.5 * scene, point], axis=-1)
    for kw in ({}, {"blades": 5, "rotation_deg": 12.0}):
        out = dif.apply_diffraction(rgb, 0.01, V_MM, 0.5, **kw)  # r0 = 6-7 px, R = 46-60 px
        # The kernels are wider than the 40-px margin: the Airy kernel's light that crosses the
        # border is reflected back exactly (it is mirror-symmetric about x and y); the pentagon's
        # mirror axis is at 12 deg, so its reflection returns slightly different amounts:
        # measured 2.6e-6, bound 1e-4.
        rtol = ROUNDOFF_RTOL if not kw else 1e-4
        np.testing.assert_allclose(out.sum(axis=(0, 1)), rgb.sum(axis=(0, 1)), rtol=rtol)


def test_reflection_conserves_energy_at_the_border_for_mirror_symmetric_kernels():
    # The mirror extension is a reflecting boundary: for a kernel symmetric about x and y and
    # smaller than the image, what leaves through the border comes back. A point in the corner.
    img = np.zeros((50, 40))
    img[0, 0] = 1.0
    img[49, 20] = 2.0
    out = dif.convolve_image(img, dif.psf_airy(0.002, V_MM, 0.3, LAM_NM, radius_px=30))
    assert out.sum() == pytest.approx(3.0, rel=ROUNDOFF_RTOL)
    assert out.min() > -ROUNDOFF_RTOL


def test_apply_diffraction_uses_each_channels_wavelength():
    # Channel c of a diffracted point is the Airy kernel at lambda_c; red spreads most.
    # Kernels of R = 75, 66, 57 px fit around the centre of a 161-px image. float32 in, float32
    # out: compare to 1e-7 of the peak.
    img = np.zeros((161, 161, 3), dtype=np.float32)
    img[80, 80] = 1.0
    out = dif.apply_diffraction(img, 0.01, V_MM, 0.4)
    assert out.dtype == np.float32
    for c, lam in enumerate(dif.RGB_WAVELENGTHS_NM):
        k = dif.psf_airy(0.01, V_MM, 0.4, lam)
        r = k.shape[0] // 2
        window = out[80 - r : 81 + r, 80 - r : 81 + r, c]
        np.testing.assert_allclose(window, k, rtol=0, atol=1e-7 * k.max())
    assert out[80, 80, 0] < out[80, 80, 1] < out[80, 80, 2]
    with pytest.raises(ValueError, match="wavelengths"):
        dif.apply_diffraction(img[..., :2], 0.01, V_MM, 0.4)


# ---------------------------------------------------------------------------------------------
# Pinhole size: geometric blur + diffraction
# ---------------------------------------------------------------------------------------------


def _disc_kernel(diameter_px: float, oversample: int = 4) -> np.ndarray:
    # Uniform disc integrated over pixels by oversample^2 point samples per pixel, sum 1.
    r = int(np.ceil(diameter_px / 2.0))
    s = (np.arange((2 * r + 1) * oversample) + 0.5) / oversample - r - 0.5
    inside = (s[:, None] ** 2 + s[None, :] ** 2) <= (diameter_px / 2.0) ** 2
    k = inside.reshape(2 * r + 1, oversample, 2 * r + 1, oversample).sum(axis=(1, 3))
    return k / k.sum()


def _edge_width_10_90_px(lsf: np.ndarray) -> float:
    esf = np.cumsum(lsf) / lsf.sum()  # value at the right edge of each pixel
    edges = np.arange(lsf.size) + 0.5
    return float(np.interp(0.9, esf, edges) - np.interp(0.1, esf, edges))


def _second_moment_px2(k: np.ndarray) -> float:
    r = k.shape[0] // 2
    y, x = np.indices(k.shape) - r
    return float(np.sum(k * (x * x + y * y)) / k.sum())


def test_pinhole_sweep_optimum_follows_the_fraunhofer_model():
    """Sweep the hole diameter d at v = 50 mm, lambda = 540 nm, object at infinity, p = 1 um.

    The blur of a point is the hole's shadow, a uniform disc of diameter d
    (`analytic.pinhole_blur_diameter_mm`), convolved with the Airy pattern of the hole. Both
    sharpness measures use exact identities of the convolution, so no 2-D convolution is
    needed: the line spread is the convolution of the line spreads (projections), and second
    moments add. Rayleigh: d_R = 1.9 sqrt(v lambda) = 0.3122 mm. Sweep d = 0.55 ... 1.45 d_R in
    steps of 0.1 d_R, optimum by a 3-point parabola.

    RMS radius: the Airy pattern's second moment diverges (I ~ r^-3), so it is taken over the
    module's kernel of m = 8 first-zero radii; sigma^2 = d^2/8 + (2 m j11 / pi^3) (lambda v / d)^2
    asymptotically for a circular window, minimal at d = (16 m j11 / pi^3)^(1/4) sqrt(lambda v)
    = 1.99 sqrt(lambda v) (the square kernel's corners add about 3 %). Measured 1.089 d_R =
    2.07 sqrt(lambda v), asserted within 5 % of that formula. It is NOT evidence for Rayleigh's
    optimum: it scales as m^(1/4) (1.74, 2.06, 2.45 sqrt(lambda v) for m = 4, 8, 16), so its
    closeness to 1.9 is an accident of the window.

    10-90 % edge width: measured optimum 0.7173 d_R = 1.363 sqrt(lambda v), 28 % below Rayleigh
    (the 50 %/80 % encircled-energy diameters, FWHM, MTF50 and the peak irradiance give
    1.1-1.45 sqrt(lambda v) as well). It is the quadrature rule w^2 = (0.687 d)^2 +
    (c_A lambda v / d)^2, optimal at d = sqrt(c_A / 0.687) sqrt(lambda v) = 0.7172 d_R, with
    c_A = 1.2756 the Airy edge width in lambda v / d (measured here from `psf_airy`): they agree
    to 0.02 %, asserted within 3 % (the sweep's grid step and parabola). Rayleigh's 1.9 comes
    from Fresnel diffraction (a hole of about the first Fresnel zone, (d/2)^2 = 0.9 lambda v),
    which this Fraunhofer model does not contain.
    """
    rms_tol = 0.05  # the asymptotic formula vs the square kernel (corners ≈ 3 %)
    quadrature_tol = 0.03
    p_mm = 0.001
    d_rayleigh_mm = float(an.rayleigh_pinhole_diameter_mm(V_MM, LAM_NM))
    fractions = np.arange(0.55, 1.46, 0.1)
    width_px, rms_px = [], []
    for fraction in fractions:
        d_mm = fraction * d_rayleigh_mm
        blur_mm = float(an.pinhole_blur_diameter_mm(d_mm, V_MM, np.inf))
        r0_mm = float(an.airy_first_zero_radius_mm(LAM_NM, V_MM, d_mm))
        # r0 >= 66 px: 1 sub-sample per pixel resolves the pattern (5x5 changes it by < 1e-4).
        airy = dif.psf_airy(
            p_mm,
            V_MM,
            d_mm,
            LAM_NM,
            radius_px=int(np.ceil(dif.RADIUS_FIRST_ZEROS * r0_mm / p_mm)),
            oversample=1,
        )
        disc = _disc_kernel(blur_mm / p_mm)
        width_px.append(_edge_width_10_90_px(np.convolve(disc.sum(axis=0), airy.sum(axis=0))))
        rms_px.append(np.sqrt(_second_moment_px2(disc) + _second_moment_px2(airy)))

    def optimum(metric: list[float]) -> float:
        i = int(np.argmin(metric))
        assert 0 < i < len(metric) - 1, "the optimum must lie inside the sweep"
        return _parabola_vertex(fractions, np.asarray(metric), i) * d_rayleigh_mm

    j11 = 3.8317059702075125
    d_rms_formula_mm = (16 * dif.RADIUS_FIRST_ZEROS * j11 / np.pi**3) ** 0.25 * np.sqrt(LAM_MM * V_MM)
    assert optimum(rms_px) == pytest.approx(d_rms_formula_mm, rel=rms_tol)

    # The Airy edge width, scale-free in lambda v / d: measure it on one well-resolved kernel with
    # the sweep's 8-ring window (r0 = 55 px here).
    p_mm, d_mm = 0.002, 0.3
    r0_px = float(an.airy_first_zero_radius_mm(LAM_NM, V_MM, d_mm)) / p_mm
    radius_px = int(np.ceil(dif.RADIUS_FIRST_ZEROS * r0_px))
    airy = dif.psf_airy(p_mm, V_MM, d_mm, LAM_NM, radius_px=radius_px, oversample=1)
    c_airy = _edge_width_10_90_px(airy.sum(axis=0)) * p_mm * d_mm / (LAM_MM * V_MM)
    d_quadrature_mm = np.sqrt(c_airy / an.DISC_ESF_10_90_WIDTH * LAM_MM * V_MM)
    assert optimum(width_px) == pytest.approx(d_quadrature_mm, rel=quadrature_tol)


# ---- the pinhole sweep's image cache (lenssim/validation/registry/diffraction.py) -------------


def _counting_renderer(value: float):
    """A stand-in ``render`` callable: a constant image, and a count of its calls."""
    from types import SimpleNamespace

    calls = []

    def render(data):
        calls.append(data["camera"]["aperture_diameter_mm"])
        return SimpleNamespace(image=np.full((2, 2, 3), value))

    return render, calls


def test_the_sweep_cache_is_per_renderer_and_dies_with_it():
    """The pinhole sweep renders each diameter once per ``render`` callable; a renderer that is
    collected leaves no entry, and another renderer never receives its images (the cache was
    keyed by ``id(render)``, which a new callable may reuse after collection)."""
    import gc

    from lenssim.validation.registry import diffraction as reg

    first, first_calls = _counting_renderer(1.0)
    assert reg._sweep_image(first, 0.3)[0, 0] == 1.0
    assert reg._sweep_image(first, 0.3)[0, 0] == 1.0 and first_calls == [0.3]  # once
    assert first in reg._SWEEP
    del first
    gc.collect()
    assert len(reg._SWEEP) == 0, "a collected renderer's images are kept"
    for value in (2.0, 3.0):  # new renderers, possibly at the old one's address
        other, calls = _counting_renderer(value)
        assert reg._sweep_image(other, 0.3)[0, 0] == value and calls == [0.3]
        del other
        gc.collect()


def test_the_sweep_renders_with_a_callable_that_cannot_be_weakly_referenced():
    """A renderer without weak references (a callable object with ``__slots__``) is not cached
    but still renders."""
    from types import SimpleNamespace

    from lenssim.validation.registry import diffraction as reg

    class Render:
        __slots__ = ("calls",)

        def __init__(self):
            self.calls = 0

        def __call__(self, data):
            self.calls += 1
            return SimpleNamespace(image=np.full((2, 2, 3), 4.0))

    render = Render()
    assert reg._sweep_image(render, 0.3)[0, 0] == 4.0 and reg._sweep_image(render, 0.3)[0, 0] == 4.0
    assert render.calls == 2
