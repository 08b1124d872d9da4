"""The one aperture definition, lenssim.optics.aperture.Aperture: shape, convention and light.

The polygon convention (inscribed in the nominal circle, first vertex at ``rotation_deg`` from
+x toward +y) is pinned here and by tests/physics/test_bokeh_blades.py, which renders it; the
functions that used to carry their own copy (analytic.polygon_contains,
diffraction.aperture_polygon_vertices, geometry.aperture_area_mm2) are checked to be this one.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from lenssim.camera import geometry
from lenssim.optics import analytic, diffraction
from lenssim.optics.aperture import Aperture

# Closed forms evaluated in float64: agreement to round-off, a few ulps of the inputs.
ROUNDOFF_RTOL = 1e-13

#: Points within this relative distance of the rim are left out of inside/outside comparisons:
#: two correct float64 evaluations of the rim can disagree on points ~1e-16 from it.
RIM_MARGIN = 1e-9


def _shoelace_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _inside_convex(v: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Point-in-polygon from the vertices alone: left of every edge v_k → v_k+1 (counter-clockwise
    in the (x, y) plane as the angles increase)."""
    inside = np.ones(x.shape, dtype=bool)
    for (x0, y0), (x1, y1) in zip(v, np.roll(v, -1, axis=0), strict=True):
        inside &= (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0) >= 0.0
    return inside


@pytest.mark.parametrize("blades", [3, 4, 5, 6, 7, 9, 12])
def test_polygon_area_is_the_closed_form_and_the_vertices_shoelace(blades):
    """Area of the inscribed n-gon: (n/2) r² sin(2π/n), for any rotation."""
    r = 1.7
    ap = Aperture(2 * r, blades, rotation_deg=13.0)
    expected = 0.5 * blades * r * r * math.sin(2 * math.pi / blades)
    assert ap.area_mm2 == pytest.approx(expected, rel=ROUNDOFF_RTOL)
    assert _shoelace_area(ap.vertices_mm) == pytest.approx(expected, rel=ROUNDOFF_RTOL)
    assert ap.light_fraction == pytest.approx(expected / (math.pi * r * r), rel=ROUNDOFF_RTOL)
    assert ap.nominal_area_mm2 == pytest.approx(math.pi * r * r, rel=ROUNDOFF_RTOL)


def test_vertices_start_at_rotation_and_turn_from_plus_x_toward_plus_y():
    """Vertex k at rotation + 360 k / n on the circle of radius D/2; +y is down in the camera
    frame, so the second vertex of an unrotated polygon lies below the first."""
    ap = Aperture(3.0, 6, 10.0)
    v = ap.vertices_mm
    assert v.shape == (6, 2)
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), 1.5, rtol=ROUNDOFF_RTOL)
    angles = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
    np.testing.assert_allclose((angles - 10.0) % 360.0, 60.0 * np.arange(6), atol=1e-12)
    v0 = Aperture(2.0, 5).vertices_mm
    np.testing.assert_allclose(v0[0], [1.0, 0.0], atol=1e-15)
    assert v0[1, 1] > 0.0
    assert Aperture(2.0).vertices_mm.shape == (0, 2)


@pytest.mark.parametrize("blades, rotation_deg", [(3, 0.0), (5, 10.0), (6, -20.0), (8, 33.0)])
def test_contains_is_the_polygon_of_the_vertices(blades, rotation_deg):
    """contains() (edge half-planes at the apothem) and the polygon spanned by vertices_mm
    select the same points of a random cloud around the aperture."""
    ap = Aperture(4.0, blades, rotation_deg)
    rng = np.random.default_rng(7)
    x, y = rng.uniform(-2.2, 2.2, (2, 200_000))
    off_rim = np.abs(ap.signed_distance_mm(x, y)) > RIM_MARGIN * ap.radius_mm
    got = ap.contains(x, y)
    assert np.array_equal(got[off_rim], _inside_convex(ap.vertices_mm, x, y)[off_rim])
    # The vertices are on the rim: just inside when pulled toward the centre, outside when pushed.
    vx, vy = ap.vertices_mm.T
    assert ap.contains(0.999 * vx, 0.999 * vy).all()
    assert not ap.contains(1.001 * vx, 1.001 * vy).any()


def test_grid_integral_of_contains_is_the_area():
    """∑ contains · cell area over a fine grid → area; the error is the rim's cells,
    ≲ perimeter · cell / area = 6 · 0.001 / 2.6 ≈ 0.2 %, so 0.5 %."""
    ap = Aperture(2.0, 6, 7.0)
    n = 2000
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    inside = ap.contains(c[None, :], c[:, None])
    assert inside.sum() * (2.0 / n) ** 2 == pytest.approx(ap.area_mm2, rel=5e-3)


def test_rotation_turns_the_polygon_and_one_sector_is_the_same_polygon():
    ap, turned = Aperture(2.0, 5, 0.0), Aperture(2.0, 5, 30.0)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-1.0, 1.0, (2, 50_000))
    t = math.radians(30.0)
    # A point inside the turned polygon is, turned back by 30°, inside the unturned one.
    xb, yb = x * math.cos(t) + y * math.sin(t), -x * math.sin(t) + y * math.cos(t)
    keep = np.abs(ap.signed_distance_mm(xb, yb)) > RIM_MARGIN
    assert np.array_equal(turned.contains(x, y)[keep], ap.contains(xb, yb)[keep])
    assert not np.array_equal(turned.contains(x, y), ap.contains(x, y))
    same = Aperture(2.0, 5, 72.0)
    keep = np.abs(ap.signed_distance_mm(x, y)) > RIM_MARGIN
    assert np.array_equal(same.contains(x, y)[keep], ap.contains(x, y)[keep])


def test_signed_distance_is_euclidean_inside():
    """Inside, the distance to the rim is the distance to the nearest edge line: the centre is
    the apothem (D/2) cos(π/n) away; a circle's centre is D/2 away."""
    ap = Aperture(2.0, 6)
    assert float(ap.signed_distance_mm(0.0, 0.0)) == pytest.approx(-math.cos(math.pi / 6))
    assert ap.apothem_mm == pytest.approx(math.cos(math.pi / 6))
    assert float(Aperture(2.0).signed_distance_mm(0.0, 0.0)) == -1.0
    with pytest.raises(ValueError, match="mask"):
        Aperture(2.0, mask=np.ones((2, 2))).signed_distance_mm(0.0, 0.0)


def test_circle_contains_its_disc_and_passes_all_the_light():
    ap = Aperture(2.0)
    assert ap.contains([0.0, 0.7, 0.75], [0.0, 0.7, 0.75]).tolist() == [True, True, False]
    assert ap.area_mm2 == pytest.approx(math.pi, rel=ROUNDOFF_RTOL)
    assert ap.light_fraction == 1.0
    assert ap.kind == "circle"
    # An ideal pinhole has no area and, by convention, loses nothing.
    pinhole = Aperture(0.0)
    assert pinhole.area_mm2 == 0.0 and pinhole.light_fraction == 1.0


def test_mask_area_is_the_mean_transmission_times_the_square():
    """A mask spans the square of side D: ∫ T dA = mean(T) D². Open on its +x half it passes
    (D²/2) / (π D²/4) = 2/π of the nominal circle's light."""
    mask = np.zeros((8, 8))
    mask[:, 4:] = 1.0
    ap = Aperture(2.0, mask=mask)
    assert ap.kind == "mask"
    assert ap.area_mm2 == pytest.approx(2.0, rel=ROUNDOFF_RTOL)
    assert ap.light_fraction == pytest.approx(2.0 / math.pi, rel=ROUNDOFF_RTOL)
    grey = Aperture(2.0, mask=np.full((4, 4), 0.25))
    assert grey.area_mm2 == pytest.approx(1.0, rel=ROUNDOFF_RTOL)


def test_mask_rows_run_along_plus_y_and_columns_along_plus_x():
    """mask[row, col]: row 0 is the y = −D/2 edge (top of the image, camera y down), column 0 the
    x = −D/2 edge. Outside the square nothing passes."""
    mask = np.zeros((4, 4))
    mask[0, 3] = 1.0  # top-right cell: x > 0, y < 0
    ap = Aperture(4.0, mask=mask)
    assert ap.mask_cell_mm == (1.0, 1.0)
    assert ap.transmission([1.5, -1.5, 1.5, 2.5], [-1.5, -1.5, 1.5, -1.5]).tolist() == [1.0, 0.0, 0.0, 0.0]
    assert ap.contains(1.5, -1.5) and not ap.contains(1.5, 1.5)
    grey = Aperture(4.0, mask=np.full((4, 4), 0.5))
    assert grey.transmission(0.0, 0.0) == 0.5


def test_aperture_rejects_bad_shapes():
    for bad in (1, 2, -3):
        with pytest.raises(ValueError, match="blades"):
            Aperture(1.0, bad)
    with pytest.raises(ValueError, match="diameter"):
        Aperture(-1.0)
    with pytest.raises(ValueError, match="diameter"):
        Aperture(float("nan"))
    with pytest.raises(ValueError, match="either"):
        Aperture(1.0, 6, mask=np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        Aperture(1.0, mask=np.full((2, 2), 2.0))
    with pytest.raises(ValueError, match="opaque"):
        Aperture(1.0, mask=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="2-D"):
        Aperture(1.0, mask=np.ones(4))


def test_aperture_is_an_immutable_value():
    mask = np.ones((2, 2))
    ap = Aperture(1.0, mask=mask)
    mask[0, 0] = 0.0  # the caller's array is copied
    assert ap.area_mm2 == 1.0
    with pytest.raises(ValueError):
        ap.mask[0, 0] = 0.0
    assert Aperture(1.0, 6, 5.0) == Aperture(1.0, 6, 5.0) != Aperture(1.0, 6, 6.0)
    assert Aperture(1.0, mask=np.ones((2, 2))) == ap
    assert len({Aperture(1.0, 6, 5.0), Aperture(1.0, 6, 5.0)}) == 1


# ---------------------------------------------------------------------------------------------
# The former copies are this definition
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("blades, rotation_deg", [(0, 0.0), (3, 0.0), (5, 10.0), (7, -20.0)])
def test_analytic_diffraction_and_geometry_read_the_same_aperture(blades, rotation_deg):
    ap = Aperture(2.5, blades, rotation_deg)
    rng = np.random.default_rng(11)
    x, y = rng.uniform(-1.3, 1.3, (2, 20_000))
    assert np.array_equal(analytic.polygon_contains(x, y, 1.25, blades, rotation_deg), ap.contains(x, y))
    if blades:
        assert np.array_equal(
            diffraction.aperture_polygon_vertices(2.5, blades, rotation_deg), ap.vertices_mm
        )
    assert geometry.aperture_area_mm2(2.5, blades) == ap.area_mm2


def test_psf_and_diffraction_of_an_aperture_equal_those_of_its_numbers():
    ap = Aperture(0.3, 6, 10.0)
    k = diffraction.aperture_psf(ap, 0.004, 50.0, 540.0, radius_px=12, oversample=3)
    k_numbers = diffraction.psf_aperture(
        0.004, 50.0, 540.0, 0.3, blades=6, rotation_deg=10.0, radius_px=12, oversample=3
    )
    assert np.array_equal(k, k_numbers)
    img = np.zeros((21, 21, 3))
    img[10, 10] = 1.0
    out = diffraction.diffract_image(img, ap, 0.01, 50.0)
    assert np.array_equal(out, diffraction.apply_diffraction(img, 0.01, 50.0, 0.3, 6, 10.0))


def test_vignetted_irradiance_of_an_aperture_equals_that_of_its_numbers():
    xy = [[0.0, 0.0], [0.2, 0.1]]
    stops = [(30.0, 18.0)]
    by_numbers = analytic.vignetted_irradiance(1.0, 12.5, 51.3, xy, stops, 2000.0, blades=6, rotation_deg=5.0)
    by_object = analytic.vignetted_irradiance(
        1.0, 12.5, 51.3, xy, stops, 2000.0, aperture=Aperture(25.0, 6, 5.0)
    )
    np.testing.assert_array_equal(by_object, by_numbers)
    with pytest.raises(ValueError, match="either"):
        analytic.vignetted_irradiance(1.0, 12.5, 51.3, xy, blades=6, aperture=Aperture(25.0, 6))


def test_vignetted_irradiance_weighs_a_mask_by_its_transmission():
    """On axis with no stops, a mask open on one half of its square passes half of the square's
    irradiance. Expected: the quadrature of the clear square (mask of ones) over 2, to the
    quadrature's resolution at the mask's edge (one ring of 160 across √2 a: 1 %)."""
    half = np.zeros((8, 8))
    half[:, 4:] = 1.0
    kw = {"n_radial": 160, "n_angular": 320}
    e_half = analytic.vignetted_irradiance(
        1.0, 1.0, 50.0, [[0.0, 0.0]], aperture=Aperture(2.0, mask=half), **kw
    )
    e_clear = analytic.vignetted_irradiance(
        1.0, 1.0, 50.0, [[0.0, 0.0]], aperture=Aperture(2.0, mask=np.ones((8, 8))), **kw
    )
    assert e_half[0] == pytest.approx(0.5 * e_clear[0], rel=0.01)
    # The clear square's on-axis irradiance ≈ L · (2a)² / v² (small aperture: cos⁴θ ≈ 1).
    assert e_clear[0] == pytest.approx(4.0 / 50.0**2, rel=0.01)


def test_aperture_and_units_import_without_mitsuba_drjit_or_scipy():
    """The one aperture definition is pure numpy, so every layer can use it (docs/contributing.md)."""
    code = (
        "import sys; import lenssim.optics.aperture, lenssim.units; "
        "bad = [m for m in ('mitsuba', 'drjit', 'scipy', 'PIL') if m in sys.modules]; "
        "print(bad); sys.exit(bool(bad))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
