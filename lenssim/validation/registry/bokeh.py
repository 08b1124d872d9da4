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
Tolerances (issue 3): area 2 %, orientation 2°, light ratio 1 %, edge widths 2 % or 0.3 px;
the edge profile averages 120 rows × 512 spp, σ ≤ 0.5/√61440 = 0.002 per point, so the whole
profile must stay within 0.01 (5σ) of the model. Quick runs keep these settings.
"""

from __future__ import annotations

import math
import tempfile
from functools import partial
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_erosion, gaussian_filter

from lenssim.optics import analytic
from lenssim.optics.aperture import Aperture
from lenssim.validation.registry import Check, add, compare, say

TEST = "tests/physics/test_bokeh_blades.py"
AREA = "Apertures and bokeh"
SOURCE = "docs/physics.md (Apertures); lenssim/optics/aperture.py; analytic.vignetted_irradiance"
POLYGON_CASES = {
    "pentagon-far": (6.0, 5, 10.0, False),
    "pentagon-near": (1.2, 5, 10.0, True),
    "hexagon-far": (6.0, 6, 0.0, False),
    "heptagon-far": (6.0, 7, -20.0, False),
}
LIGHT_BLADES = (5, 6, 9)
LIGHT_F_NUMBERS = (2.0, 5.6)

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


def polygon_bokeh(render, quick, *, depth_m, blades, rotation_deg, flipped):
    res = render(bokeh_scene(depth_m, blades, rotation_deg))
    k = defocus_px_per_mm(depth_m)
    expected_area = res.geometry.aperture_area_mm2 * k * k
    expected_angle = rotation_deg + (180.0 if flipped else 0.0)
    area, angle = bokeh_area_and_orientation(res.image, blades)
    period = 360.0 / blades
    err = angle_diff_deg(angle, expected_angle, period)
    say(
        f"{blades} blades at {depth_m} m: area {area:.1f} px² vs {expected_area:.1f} "
        f"({100 * (area / expected_area - 1):+.2f} %), corner at {angle:.2f}° vs "
        f"{expected_angle % period:.2f}° (mod {period:.1f}°), error {err:+.2f}°"
    )
    records = [
        compare(
            f"bokeh area, {blades} blades at {depth_m} m",
            area,
            analytic=expected_area,
            tolerance=0.02,
            unit="px²",
        ),
        compare(
            "corner orientation error",
            err,
            analytic=0.0,
            tolerance=2.0,
            kind="abs",
            unit="°",
            formula="vertex at rotation" + (" + 180°" if flipped else ""),
        ),
    ]
    if blades % 2 == 1:  # an odd polygon turned by 180° is a different orientation: testable
        records.append(
            compare(
                "|error| against the orientation turned by 180° (must exceed 10°)",
                abs(angle_diff_deg(angle, expected_angle + 180.0, period)),
                tolerance=10.0,
                kind="above",
                unit="°",
            )
        )
    return records


def bladed_light(render, quick, *, blades, f_number):
    """On axis the ratio is that of ∫ cos⁴θ dA over polygon and circle (quadrature); it equals
    the area ratio only as the aperture shrinks: at f/2 the polygon drops the lens rim, where
    cos⁴θ ≈ 0.89, so it passes up to 1.3 % more than its area says; at f/5.6 < 0.2 %."""
    bladed = render(uniform_centre(blades, f_number))
    circular = render(uniform_centre(0, f_number))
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
    say(
        f"f/{f_number}, {blades} blades: irradiance ratio {ratio:.5f}, ∫cos⁴ ratio {exact:.5f}, "
        f"area ratio {area_ratio:.5f} (light fraction in meta {g.light_fraction:.5f})"
    )
    records = [
        compare(
            f"bladed / circular light, {blades} blades, f/{f_number}", ratio, analytic=exact, tolerance=0.01
        ),
        compare(
            "light fraction recorded vs area ratio",
            g.light_fraction,
            analytic=area_ratio,
            tolerance=1e-6,
            formula="(n/2)·R²·sin(2π/n) / πR²",
        ),
        compare(
            "|area ratio − 1| (the loss is visible: > 2 %)", abs(area_ratio - 1), tolerance=0.02, kind="above"
        ),
    ]
    if f_number >= 5.6:
        records.append(
            compare(
                "bladed / circular light vs area ratio",
                ratio,
                analytic=area_ratio,
                tolerance=0.01,
                formula="area ratio",
            )
        )
    return records


def triangle_edge_blur(render, quick):
    """An edge blurs over the polygon's projection onto the edge normal (× the defocus k): the
    whole measured edge profile is the box-filtered cumulative projection. A triangle with a
    vertex on +x spans 1.5·R along x but √3·R along y, so the edges' blur widths differ."""
    blades, rot = 3, 0.0
    k = defocus_px_per_mm(6.0)
    widths = {}
    records = []
    for vertical, normal in ((True, 0.0), (False, 90.0)):
        res = render(edge_scene(blades, rot, vertical))
        x_model, esf_model = polygon_esf(blades, rot, normal, k)
        x, esf = measured_esf(res.image, vertical, res.geometry.K[0, 2])
        dev = np.abs(esf - np.interp(x, x_model, esf_model, left=0.0, right=1.0)).max()
        measured = width_between(x, esf, 0.01, 0.99)
        expected = width_between(x_model, esf_model, 0.01, 0.99)
        widths[normal] = (measured, expected)
        say(
            f"triangle, edge normal at {normal:.0f}°: 1–99 % width {measured:.2f} px vs {expected:.2f} px, "
            f"max profile deviation {dev:.4f}"
        )
        records += [
            compare(
                f"1–99 % edge width, normal at {normal:.0f}°",
                measured,
                analytic=expected,
                tolerance=0.02,
                unit="px",
            ),
            compare("max profile deviation from the model (5σ)", dev, tolerance=0.01, kind="below"),
        ]
    ratio = widths[0.0][0] / widths[90.0][0]
    expected_ratio = widths[0.0][1] / widths[90.0][1]
    say(
        f"width ratio x/y {ratio:.4f} vs {expected_ratio:.4f} "
        f"(polygon extents 1.5 R / √3 R = {1.5 / 3**0.5:.4f})"
    )
    records += [
        compare("width ratio x/y", ratio, analytic=expected_ratio, tolerance=0.02),
        compare(
            "|expected ratio − 1| (> 5 %: the directions differ)",
            abs(expected_ratio - 1),
            tolerance=0.05,
            kind="above",
        ),
    ]
    return records


def half_mask(render, quick):
    """A mask open only on the camera's +x half over the square of side f/N: a far point's bokeh
    is that half-square, upright (area 2a²·k², centroid +a/2·k right of the chief ray), and the
    light is (2a²/πa²) of the circle's at f/5.6. Tolerances as for the blades: 2 %, 1 %."""
    from PIL import Image

    with tempfile.TemporaryDirectory() as tmp:
        mask = np.zeros((64, 64), np.uint8)
        mask[:, 32:] = 255
        path = Path(tmp) / "half.png"
        Image.fromarray(mask).save(path)
        scene = bokeh_scene(6.0, 0, 0.0)
        scene["camera"]["aperture"] = {"mask": str(path)}
        res = render(scene)
        k = defocus_px_per_mm(6.0)
        a = res.geometry.aperture_radius_mm
        raw = res.image.mean(-1).astype(float)
        area, _ = bokeh_area_and_orientation(res.image, 1)
        v, u = np.indices(raw.shape)
        cu = (raw * u).sum() / raw.sum()
        shift = cu - res.geometry.K[0, 2]
        say(
            f"half mask: area {area:.1f} px² vs {2 * a * a * k * k:.1f}, centroid shift {shift:.2f} px "
            f"vs {a / 2 * k:.2f} px"
        )

        def light(aperture):
            d = uniform_centre(0, 5.6)
            d["camera"]["aperture"] = aperture
            return render(d)

        masked, circle = light({"mask": str(path)}), light({"blades": 0})
    ratio = masked.image.mean() / circle.image.mean()
    say(
        f"half mask light ratio {ratio:.5f} vs {2 / np.pi:.5f}; geometry {masked.geometry.light_fraction:.5f}"
    )
    return [
        compare(
            "half-mask bokeh area",
            area,
            analytic=2 * a * a * k * k,
            tolerance=0.02,
            unit="px²",
            formula="2a²·k²",
        ),
        compare(
            "half-mask centroid shift", shift, analytic=a / 2 * k, tolerance=0.02, unit="px", formula="a/2·k"
        ),
        compare(
            "light fraction recorded", masked.geometry.light_fraction, analytic=2 / np.pi, tolerance=1e-6
        ),
        compare("half-mask / circular light", ratio, analytic=2 / np.pi, tolerance=0.01, formula="2a²/πa²"),
    ]


for _case, (_z, _n, _rot, _flip) in POLYGON_CASES.items():
    add(
        Check(
            name=f"bokeh.polygon[{_case}]",
            area=AREA,
            quantity=f"bokeh of a {_n}-bladed aperture, point at {_z} m "
            f"({'nearer' if _flip else 'farther'} than focus)",
            formula="polygon area × defocus², vertex at rotation" + (" + 180°" if _flip else ""),
            source=SOURCE,
            tolerance="area 2 %, corner 2° (issue 3)",
            test=TEST,
            fn=partial(polygon_bokeh, depth_m=_z, blades=_n, rotation_deg=_rot, flipped=_flip),
        )
    )
for _f in LIGHT_F_NUMBERS:
    for _n in LIGHT_BLADES:
        add(
            Check(
                name=f"bokeh.light[{_n}-blades,f/{_f:g}]",
                area=AREA,
                quantity=f"bladed / circular light, {_n} blades, f/{_f:g}",
                formula="∫cos⁴ over polygon / circle (→ area ratio for small apertures)",
                source=SOURCE,
                tolerance="1 % (issue 3); 16×16 × 512 spp on axis",
                test=TEST,
                fn=partial(bladed_light, blades=_n, f_number=_f),
            )
        )
add(
    Check(
        name="bokeh.edge-blur[triangle]",
        area=AREA,
        quantity="edge blur across a triangle aperture, two directions",
        formula="cumulative projection of the polygon onto the edge normal",
        source=SOURCE,
        tolerance="widths 2 % (issue 3); profile within 0.01 = 5σ",
        test=TEST,
        fn=triangle_edge_blur,
    )
)
add(
    Check(
        name="bokeh.mask[half]",
        area=AREA,
        quantity="aperture mask open on one half: bokeh and light",
        formula="half-square 2a²·k², centroid a/2·k, light 2/π",
        source=SOURCE,
        tolerance="2 %, 1 % (as for the blades)",
        test=TEST,
        fn=half_mask,
    )
)
