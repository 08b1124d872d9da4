"""Bladed apertures: the bokeh of a defocused point is the aperture polygon.

Model: an n-bladed aperture is the regular n-gon inscribed in the circle of diameter f/N, first
vertex at ``rotation_deg`` from camera +x toward +y, sampled uniformly over its area. A point at
depth z images, on a sensor at v₁, as the aperture scaled by k = |1 − v₁/v_z| / pitch: upright
for a point beyond the focus (the rays cross before the sensor, and the camera's image is
itself inverted) and rotated by 180° for a nearer point. Irradiance uses the polygon's true area
(n/2)·R²·sin(2π/n), so a bladed lens passes that fraction of the nominal circle's light.

Measurements (radiance mode, flat bokeh): area = Σ I / plateau (exact: the source's own image
only blurs the edge); corner orientation from the n-th angular harmonic of the bokeh,
arg Σ I·r^n·e^{inθ} / n, which for a regular n-gon points at a vertex.
Tolerances (issue 3): area 2 %, orientation 2°, light ratio 1 %, edge widths 2 % or 0.3 px.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import binary_erosion, gaussian_filter

from lenssim.optics import analytic
from lenssim.optics.aperture import Aperture

FOCAL_MM, F_NUMBER, FOCUS_M = 50.0, 2.0, 2.0
PITCH_MM = 0.01
N_PX = 120
SOURCE_IMAGE_RADIUS_PX = 3.0


def bokeh_scene(depth_m: float, blades: int, rotation_deg: float, spp: int = 2048) -> dict:
    v1 = float(analytic.image_distance_mm(FOCAL_MM, FOCUS_M))
    return {
        "render": {"spp": spp, "seed": 4, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": N_PX * PITCH_MM, "resolution": [N_PX, N_PX]},
            "focal_length_mm": FOCAL_MM,
            "f_number": F_NUMBER,
            "focus_distance_m": FOCUS_M,
            "aperture": {"blades": blades, "rotation_deg": rotation_deg},
            "radiometry": "radiance",
        },
        "objects": [
            {
                "type": "sphere",
                "center": [0.0, 0.0, depth_m],
                "emission": 1.0,
                "radius": SOURCE_IMAGE_RADIUS_PX * PITCH_MM * depth_m / v1,
            }
        ],
    }


def defocus_px_per_mm(depth_m: float) -> float:
    v1 = float(analytic.image_distance_mm(FOCAL_MM, FOCUS_M))
    vz = float(analytic.image_distance_mm(FOCAL_MM, depth_m))
    return abs(1 - v1 / vz) / PITCH_MM


def bokeh_area_and_orientation(img, n):
    raw = img.mean(-1).astype(float)
    lum = gaussian_filter(raw, 1.0)
    region = lum > 0.5 * np.percentile(lum[lum > 0], 99)
    plateau = raw[binary_erosion(region, iterations=6)].mean()
    v, u = np.indices(raw.shape)
    cu, cv = (raw * u).sum() / raw.sum(), (raw * v).sum() / raw.sum()
    du, dv = u - cu, v - cv
    m = (raw * np.hypot(du, dv) ** n * np.exp(1j * n * np.arctan2(dv, du))).sum()
    return raw.sum() / plateau, math.degrees(np.angle(m)) / n


def angle_diff_deg(a, b, period):
    return (a - b + period / 2) % period - period / 2


@pytest.mark.parametrize(
    "depth_m, blades, rotation_deg, flipped",
    [(6.0, 5, 10.0, False), (1.2, 5, 10.0, True), (6.0, 6, 0.0, False), (6.0, 7, -20.0, False)],
    ids=["pentagon-far", "pentagon-near", "hexagon-far", "heptagon-far"],
)
def test_bokeh_of_defocused_point_is_the_aperture_polygon(
    render_scene, depth_m, blades, rotation_deg, flipped
):
    res = render_scene(bokeh_scene(depth_m, blades, rotation_deg))
    k = defocus_px_per_mm(depth_m)
    expected_area = res.geometry.aperture_area_mm2 * k * k
    expected_angle = rotation_deg + (180.0 if flipped else 0.0)
    area, angle = bokeh_area_and_orientation(res.image, blades)
    period = 360.0 / blades
    err = angle_diff_deg(angle, expected_angle, period)
    print(
        f"{blades} blades at {depth_m} m: area {area:.1f} px² vs {expected_area:.1f} "
        f"({100 * (area / expected_area - 1):+.2f} %), corner at {angle:.2f}° vs "
        f"{expected_angle % period:.2f}° (mod {period:.1f}°), error {err:+.2f}°"
    )
    assert area == pytest.approx(expected_area, rel=0.02)
    assert abs(err) < 2.0
    if blades % 2 == 1:  # an odd polygon turned by 180° is a different orientation: testable
        assert abs(angle_diff_deg(angle, expected_angle + 180.0, period)) > 10.0


def uniform_centre(blades: int, f_number: float) -> dict:
    return {
        "render": {"spp": 512, "seed": 9, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 0.5, "resolution": [16, 16]},
            "focal_length_mm": FOCAL_MM,
            "f_number": f_number,
            "focus_distance_m": FOCUS_M,
            "aperture": {"blades": blades},
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


@pytest.mark.parametrize("blades", [5, 6, 9])
@pytest.mark.parametrize("f_number", [2.0, 5.6])
def test_bladed_aperture_passes_its_area_ratio_of_light(render_scene, blades, f_number):
    """On axis the ratio is that of ∫ cos⁴θ dA over polygon and circle (quadrature); it equals
    the area ratio only as the aperture shrinks: at f/2 the polygon drops the lens rim, where
    cos⁴θ ≈ 0.89, so it passes up to 1.3 % more than its area says; at f/5.6 < 0.2 %."""
    bladed = render_scene(uniform_centre(blades, f_number))
    circular = render_scene(uniform_centre(0, f_number))
    ratio = bladed.image.mean() / circular.image.mean()
    g = bladed.geometry
    area_ratio = g.aperture_area_mm2 / circular.geometry.aperture_area_mm2

    def axis(b):
        return analytic.vignetted_irradiance(
            1.0,
            g.aperture_radius_mm,
            g.image_distance_mm,
            [[0.0, 0.0]],
            blades=b,
            n_radial=400,
            n_angular=800,
        )[0]

    exact = axis(blades) / axis(0)
    print(
        f"f/{f_number}, {blades} blades: irradiance ratio {ratio:.5f}, ∫cos⁴ ratio {exact:.5f}, "
        f"area ratio {area_ratio:.5f} (light fraction in meta {g.light_fraction:.5f})"
    )
    assert g.light_fraction == pytest.approx(area_ratio)
    assert ratio == pytest.approx(exact, rel=0.01)
    if f_number >= 5.6:
        assert ratio == pytest.approx(area_ratio, rel=0.01)
    assert abs(area_ratio - 1) > 0.02  # the bladed loss is visible at this tolerance


def polygon_esf(blades, rotation_deg, normal_angle_deg, scale_px):
    """(x_px, ESF) of the scaled polygon across an edge whose normal is at ``normal_angle_deg``:
    the cumulative projection of the polygon onto that normal, convolved with the 1-px box,
    computed on a fine grid."""
    r = 0.5 * F_NUMBER**-1 * FOCAL_MM * scale_px  # polygon circumradius in px
    g = np.linspace(-r, r, 2001)
    x, y = np.meshgrid(g, g)
    inside = Aperture(2 * r, blades, rotation_deg).contains(x, y)
    t = np.radians(normal_angle_deg)
    proj = x * np.cos(t) + y * np.sin(t)
    s = np.linspace(-r - 1, r + 1, 4001)
    hist, _ = np.histogram(proj[inside], bins=s)
    esf = np.concatenate([[0], np.cumsum(hist)]) / inside.sum()
    per_px = int(round((s.size - 1) / (s[-1] - s[0])))
    padded = np.pad(esf, per_px, mode="edge")
    box = np.convolve(padded, np.ones(per_px) / per_px, mode="same")[per_px:-per_px]
    return s, box


def width_between(x, esf, lo, hi):
    return np.interp(hi, esf, x) - np.interp(lo, esf, x)


def edge_scene(blades, rotation_deg, vertical: bool, depth_m=6.0) -> dict:
    size = [4.0, 4.0]
    center = [2.0, 0.0, depth_m] if vertical else [0.0, 2.0, depth_m]
    return {
        "render": {"spp": 512, "seed": 6, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": N_PX * PITCH_MM, "resolution": [N_PX, N_PX]},
            "focal_length_mm": FOCAL_MM,
            "f_number": F_NUMBER,
            "focus_distance_m": FOCUS_M,
            "aperture": {"blades": blades, "rotation_deg": rotation_deg},
            "radiometry": "radiance",
        },
        "objects": [
            {"type": "rectangle", "center": center, "size": size, "normal": [0, 0, -1], "emission": 1.0}
        ],
    }


def measured_esf(img, vertical: bool, centre: float):
    lum = img.mean(-1).astype(float)
    prof = lum.mean(axis=0) if vertical else lum.mean(axis=1)
    lo, hi = prof[:10].mean(), prof[-10:].mean()
    return np.arange(prof.size, dtype=float) - centre, (prof - lo) / (hi - lo)


def test_edge_blur_scales_with_polygon_width_in_that_direction(render_scene):
    """An edge blurs over the polygon's projection onto the edge normal (× the defocus k):
    the whole measured edge profile is the box-filtered cumulative projection. A triangle with a
    vertex on +x spans 1.5·R along x but √3·R along y, so the edges' blur widths differ; the
    1–99 % widths follow the projections in both directions.

    Tolerances: the profile averages 120 rows × 512 spp, σ ≤ 0.5/√61440 = 0.002 per point, so
    |ESF_measured − ESF_model| < 0.01 everywhere (5σ); widths 2 % (issue 3)."""
    blades, rot = 3, 0.0
    k = defocus_px_per_mm(6.0)
    widths = {}
    for vertical, normal in ((True, 0.0), (False, 90.0)):
        res = render_scene(edge_scene(blades, rot, vertical))
        x_model, esf_model = polygon_esf(blades, rot, normal, k)
        x, esf = measured_esf(res.image, vertical, res.geometry.K[0, 2])
        dev = np.abs(esf - np.interp(x, x_model, esf_model, left=0.0, right=1.0)).max()
        measured = width_between(x, esf, 0.01, 0.99)
        expected = width_between(x_model, esf_model, 0.01, 0.99)
        widths[normal] = (measured, expected)
        print(
            f"triangle, edge normal at {normal:.0f}°: 1–99 % width {measured:.2f} px vs {expected:.2f} px, "
            f"max profile deviation {dev:.4f}"
        )
        assert dev < 0.01
        assert measured == pytest.approx(expected, rel=0.02)
    ratio = widths[0.0][0] / widths[90.0][0]
    expected_ratio = widths[0.0][1] / widths[90.0][1]
    print(
        f"width ratio x/y {ratio:.4f} vs {expected_ratio:.4f} "
        f"(polygon extents 1.5 R / √3 R = {1.5 / 3**0.5:.4f})"
    )
    assert ratio == pytest.approx(expected_ratio, rel=0.02)
    assert abs(expected_ratio - 1) > 0.05


def test_aperture_mask_is_sampled_in_proportion_to_its_transmission(render_scene, tmp_path):
    """A mask open only on the camera's +x half (transmission 1 there, 0 elsewhere) over the
    square of side f/N: a far point's bokeh is that half-square, upright (area 2a²·k², centroid
    +a/2·k right of the chief ray), and the light is (2a²/πa²) of the circle's at f/5.6 (where
    ∫cos⁴ ratios equal area ratios to < 0.2 %). Tolerances as for the blades: 2 %, 1 %."""
    from PIL import Image

    mask = np.zeros((64, 64), np.uint8)
    mask[:, 32:] = 255
    path = tmp_path / "half.png"
    Image.fromarray(mask).save(path)
    scene = bokeh_scene(6.0, 0, 0.0)
    scene["camera"]["aperture"] = {"mask": str(path)}
    res = render_scene(scene)
    k = defocus_px_per_mm(6.0)
    a = res.geometry.aperture_radius_mm
    raw = res.image.mean(-1).astype(float)
    area, _ = bokeh_area_and_orientation(res.image, 1)
    v, u = np.indices(raw.shape)
    cu = (raw * u).sum() / raw.sum()
    shift = cu - res.geometry.K[0, 2]
    print(
        f"half mask: area {area:.1f} px² vs {2 * a * a * k * k:.1f}, centroid shift {shift:.2f} px "
        f"vs {a / 2 * k:.2f} px"
    )
    assert area == pytest.approx(2 * a * a * k * k, rel=0.02)
    assert shift == pytest.approx(a / 2 * k, rel=0.02)

    def light(aperture):
        d = uniform_centre(0, 5.6)
        d["camera"]["aperture"] = aperture
        return render_scene(d)

    masked, circle = light({"mask": str(path)}), light({"blades": 0})
    ratio = masked.image.mean() / circle.image.mean()
    print(
        f"half mask light ratio {ratio:.5f} vs {2 / np.pi:.5f}; geometry {masked.geometry.light_fraction:.5f}"
    )
    assert masked.geometry.light_fraction == pytest.approx(2 / np.pi)
    assert ratio == pytest.approx(2 / np.pi, rel=0.01)
