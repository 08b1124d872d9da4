"""Renders through a real lens (camera model lens_system) against exact ray traces and oracles.

docs/physics.md, "Real lens systems". Each test renders small crops of the film (Mitsuba's film
crop: the camera traces only the rays of those pixels) around where the traced optics says the
light lands, and compares a measurement with lenssim's numpy tracer (the same real-ray step the
plugin runs in drjit) or with rayoptics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lenssim.optics import lens_trace as lt
from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM
from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.lens_system import SA_ORIENTATIONS

W, H = 720, 480
SENSOR_MM = 36.0
PITCH_MM = SENSOR_MM / W
#: A far point source: a sphere of radius 0.5 m at 1 km, 5e-4 rad, half a pixel of 50 µm at
#: f = 50 mm. Its disc blurs the spot symmetrically and moves the centroid only by the curvature
#: of the spot centroid across 0.5 px (distortion: below 1e-3 px).
FAR_M = 1000.0
SOURCE_RADIUS_M = 0.5
#: Samples per pixel of the crops: at 8192 spp (a third per channel) a channel's centroid over a
#: 16-px window scatters by ≲ 0.03 px (two seeds), well inside CENTROID_PX.
CENTROID_SPP = 8192
#: The issue's bound for rendered spot centroids against the traced spot diagram.
CENTROID_PX = 0.1


def _scene(lens_file: str, objects, **camera) -> dict:
    cam = {
        "model": "lens_system",
        "lens": {"file": lens_file},
        "sensor": {"width_mm": SENSOR_MM, "resolution": [W, H]},
        "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
    }
    cam.update(camera)
    return {
        "name": "lens_test",
        "render": {"spp": 16, "seed": 0, "integrator": "direct"},
        "camera": cam,
        "objects": objects,
        "lights": [],
    }


def _render_crops(data: dict, crops, spp: int, variant: str, seed: int = 1) -> list[np.ndarray]:
    """Render film crops (u0, v0, w, h) of a scene; each an (h, w, 3) irradiance array."""
    import mitsuba as mi

    from lenssim.camera import plugin
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import scene_from_data

    mi.set_variant(variant)
    plugin.register()
    loaded = scene_from_data(data)
    geom = loaded.geometry()
    out = []
    for u0, v0, w, h in crops:
        d = to_mitsuba.scene_dict(geom, loaded, spp)
        d["sensor"]["film"].update(
            {"crop_offset_x": int(u0), "crop_offset_y": int(v0), "crop_width": int(w), "crop_height": int(h)}
        )
        img = np.asarray(mi.render(mi.load_dict(d), seed=seed), dtype=np.float64)
        out.append(img)
    return out, geom


def _centroid(img: np.ndarray, u0: int, v0: int) -> tuple[float, float]:
    vs, us = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    s = img.sum()
    return float((img * us).sum() / s + u0), float((img * vs).sum() / s + v0)


def _lens_camera(geom):
    return geom.lens


def _spot_px(cam: lt.LensCamera, source_cam_m, wavelength_nm: float, grid: int = 301):
    """The exact spot diagram in pixels (u, v) for a source at a camera-frame position (m)."""
    x, y, z = (1000.0 * v for v in source_cam_m)
    source_lens = (x, y, cam.entrance_pupil_z_mm - z)
    sx, sy = lt.spot_diagram_mm(cam, source_lens, cam.indices_at(wavelength_nm), grid=grid)
    return (W - 1) / 2 - sx / PITCH_MM, (H - 1) / 2 - sy / PITCH_MM


def _windowed_centroid(u, v, u0, v0, box):
    """Centroid of the spot's rays that land in the crop [u0 − ½, u0 + box − ½) × … (as rendered)."""
    keep = (u >= u0 - 0.5) & (u < u0 + box - 0.5) & (v >= v0 - 0.5) & (v < v0 + box - 0.5)
    return float(u[keep].mean()), float(v[keep].mean())


@pytest.mark.parametrize("field", [0.0, 0.45, 0.9])
def test_far_point_centroids_match_the_traced_spot_diagram(variant, field):
    """Double Gauss at full aperture (f/2), focused at infinity: the rendered centroid of a far
    point, per colour channel (each channel's rays carry its stand-in wavelength), lies within
    0.1 px of the centroid of the exact spot diagram (301² rays, every clear aperture)."""
    angle = math.radians(field * 19.0)  # half the horizontal field is 19.8°
    src = [FAR_M * math.sin(angle), 0.0, FAR_M * math.cos(angle)]
    data = _scene(
        "double_gauss_50mm", [{"type": "sphere", "center": src, "radius": SOURCE_RADIUS_M, "emission": 1e3}]
    )
    from lenssim.scene.loader import scene_from_data

    cam = scene_from_data(data).geometry().lens
    spots = [_spot_px(cam, src, wl) for wl in RGB_WAVELENGTHS_NM]
    u_c, v_c = float(spots[1][0].mean()), float(spots[1][1].mean())
    box = 16
    u0, v0 = int(round(u_c)) - box // 2, int(round(v_c)) - box // 2
    expected = [_windowed_centroid(u, v, u0, v0, box) for u, v in spots]
    (img,), _ = _render_crops(data, [(u0, v0, box, box)], CENTROID_SPP, variant)
    worst = 0.0
    for ch, (eu, ev) in enumerate(expected):
        mu, mv = _centroid(img[..., ch], u0, v0)
        err = math.hypot(mu - eu, mv - ev)
        worst = max(worst, err)
        print(
            f"field {field:.2f} ch {ch}: rendered ({mu:.3f}, {mv:.3f}) "
            f"traced ({eu:.3f}, {ev:.3f}) err {err:.3f} px"
        )
    assert worst < CENTROID_PX


#: Distortion: rendered centroids vs rayoptics' real chief ray, in percentage points of the image
#: height (the issue's 0.05 %). At f/11 coma is small, so a spot's centroid is its chief ray's
#: point to ≲ 0.002 % (lenssim's spot diagrams against rayoptics). The source is a disc of
#: 3 px radius (a point much smaller than a pixel has a pixel-quantised centroid): the oracle
#: averages rayoptics' chief-ray heights r(θ) over the same disc of directions (the lens is
#: rotationally symmetric; r(θ) interpolated quadratically from θ₀ and θ₀ ± α). The
#: illumination gradient across the disc moves the centroid by ≲ 0.01 px (cos⁴ over ±3 px).
DISTORTION_PERCENT = 0.05
DISTORTION_SOURCE_PX = 3.0


def _rayoptics_chief_height_mm(cam, field_deg: float, wavelength_nm: float) -> float:
    """The real chief ray's height on the camera's sensor plane (rayoptics aims it through the
    stop's centre) for a far point at field angle θ."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[1] / "optics"))
    from rayoptics.raytr.trace import trace_base
    from rayoptics_oracle import _in_tmpdir, build_model

    oracle = build_model(
        cam.prescription,
        wavelength_nm=wavelength_nm,
        field_deg=field_deg,
        image_distance_mm=cam.sensor_distance_mm,
    )
    with _in_tmpdir():
        fld = oracle.opm["optical_spec"]["fov"].fields[1]
        ray = trace_base(oracle.opm, [0.0, 0.0], fld, wavelength_nm)[0]
    return abs(float(ray[-1][0][1]))


def _rayoptics_disc_centroid_mm(cam, theta0: float, alpha: float, wavelength_nm: float) -> float:
    """x of the mean chief-ray image point over a uniform disc of directions (half-angle α, rad)
    around the field angle θ₀ (rad) in the x–z plane."""
    thetas = np.array([theta0 - alpha, theta0, theta0 + alpha])
    heights = [_rayoptics_chief_height_mm(cam, math.degrees(t), wavelength_nm) for t in thetas]
    poly = np.polyfit(thetas, heights, 2)
    rng = np.random.default_rng(0)
    n = 20000
    rho, phi = np.tan(alpha) * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
    a, b = rho * np.cos(phi), rho * np.sin(phi)
    d = np.stack(
        [math.sin(theta0) + a * math.cos(theta0), b, math.cos(theta0) - a * math.sin(theta0)], axis=1
    )
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    theta = np.arccos(d[:, 2])
    azimuth = np.arctan2(d[:, 1], d[:, 0])
    return float(np.mean(np.polyval(poly, theta) * np.cos(azimuth)))


def test_wide_angle_distortion_matches_rayoptics_chief_ray(variant):
    """Wide-angle 22 mm at f/11 focused at infinity: percent distortion of far sources at 10°,
    20° and 30° (rendered centroids against the paraxial height f·tan θ) within 0.05 percentage
    points of rayoptics' real chief-ray distortion. (The pbrt-format lens has no dispersion: one
    index per glass, so the three channels agree; the sum is measured.)"""
    pytest.importorskip("rayoptics")
    from lenssim.scene.loader import scene_from_data

    angles = (10.0, 20.0, 30.0)
    probe = scene_from_data(_scene("wide_angle_22mm", [], f_number=11.0)).geometry().lens
    f = probe.first_order.efl_mm
    alpha = DISTORTION_SOURCE_PX * PITCH_MM / f
    objects = [
        {
            "type": "sphere",
            "center": [FAR_M * math.sin(math.radians(a)), 0.0, FAR_M * math.cos(math.radians(a))],
            "radius": FAR_M * math.sin(alpha),
            "emission": 10.0,
        }
        for a in angles
    ]
    data = _scene("wide_angle_22mm", objects, f_number=11.0)
    cam = scene_from_data(data).geometry().lens
    box = 16
    crops = []
    for a in angles:
        u = (W - 1) / 2 + f * math.tan(math.radians(a)) / PITCH_MM
        crops.append((int(round(u)) - box // 2, int(round((H - 1) / 2)) - box // 2, box, box))
    images, _ = _render_crops(data, crops, 1024, variant)
    worst = 0.0
    for a, (u0, v0, _, _), img in zip(angles, crops, images, strict=True):
        mu, _mv = _centroid(img.sum(axis=2), u0, v0)
        r_parax = f * math.tan(math.radians(a)) / PITCH_MM
        rendered = 100.0 * ((mu - (W - 1) / 2) - r_parax) / r_parax
        x_mm = _rayoptics_disc_centroid_mm(cam, math.radians(a), alpha, cam.reference_wavelength_nm)
        oracle = 100.0 * (x_mm / PITCH_MM - r_parax) / r_parax
        worst = max(worst, abs(rendered - oracle))
        print(f"{a:4.0f}°: rendered {rendered:+.4f} %, rayoptics {oracle:+.4f} %")
    assert worst < DISTORTION_PERCENT


@pytest.mark.parametrize("orientation", list(SA_ORIENTATIONS))
def test_spherical_aberration_marginal_vs_paraxial_focus_on_renders(render_scene, orientation):
    """The plano-convex singlet both ways round: the paraxial − marginal-zone best-focus shift,
    found by a best-focus search on renders (lenssim/validation/registry/lens_system.py:
    spherical_focus_shift), within 2 % of the traced zones'; the flat-first case also asserts
    that convex side first has the smaller aberration (Hecht, Optics §6.3.1)."""
    assert_passed(run_check(f"lens_system.spherical[{orientation}]", render_scene))


def _rms_radius_px(img: np.ndarray, cu: float, cv: float) -> float:
    vs, us = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    r2 = (us - cu) ** 2 + (vs - cv) ** 2
    return float(np.sqrt((img * r2).sum() / img.sum()))


def test_double_gauss_relative_illumination_matches_rayoptics(render_scene):
    """Double Gauss at f/2 under a uniform sky: rendered E(r)/E(0) at 0, 6, 12 and 16.5 mm (and
    E(0) itself) within 2 % of rayoptics' real-ray pupil data, E/L = A⊥(θ)·sin θ/(y·dy/dθ)
    (lenssim/validation/registry/lens_system.py: relative_illumination)."""
    assert_passed(run_check("lens_system.relative-illumination", render_scene))


#: A very thin, weak lens against the thin_lens camera: blur RMS radius and total flux of a
#: defocused point within the issue's 2 %. Noise at 1024 spp over the 48² crop: ≲ 0.5 % in the
#: RMS radius and the flux (two seeds). Systematic differences: the 2 mm thick lens's principal
#: planes sit ≈ 1 mm behind its stop (the thin lens has both at its centre), 0.03 % of S; its
#: spherical aberration (marginal focus ≈ 0.16 mm short at f/32) against the 55 mm defocus of the
#: image of the 2 m point: ≲ 0.3 % of the blur. (At f/16 and 3 m it is 2.7 %: the lens is real.)
THIN_REL = 0.02


def test_thin_weak_lens_reproduces_the_thin_lens_camera(variant):
    """A biconvex n = 1.5 lens (R = ±400 mm, 2 mm thick, f ≈ 400 mm) with its stop at the lens,
    at f/32 focused at 4 m: a small sphere at 2 m blurs as through the thin_lens camera with the
    same EFL, f-number and focus (c = A·v·|1/S₁ − 1/S₂| ≈ 28 px), and delivers the same flux."""
    from lenssim.scene.loader import scene_from_data

    surfaces = [
        {"radius_mm": 0.0, "thickness_mm": 0.0, "semi_diameter_mm": 30.0, "stop": True},
        {"radius_mm": 400.0, "thickness_mm": 2.0, "material": 1.5, "semi_diameter_mm": 30.0},
        {"radius_mm": -400.0, "semi_diameter_mm": 30.0},
    ]
    source = [{"type": "sphere", "center": [0.0, 0.0, 2.0], "radius": 0.001, "emission": 1e4}]
    lens_data = _scene("x", source, lens={"surfaces": surfaces}, f_number=32.0, focus_distance_m=4.0)
    cam = scene_from_data(lens_data).geometry().lens
    thin_data = _scene("x", source)
    thin_data["camera"] = {
        "model": "thin_lens",
        "focal_length_mm": cam.first_order.efl_mm,
        "f_number": cam.first_order.f_number,
        "focus_distance_m": 4.0,
        "sensor": {"width_mm": SENSOR_MM, "resolution": [W, H]},
        "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
    }
    box = 48
    crop = [((W - box) // 2, (H - box) // 2, box, box)]
    c = (W - 1) / 2 - crop[0][0], (H - 1) / 2 - crop[0][1]
    (lens_img,), _ = _render_crops(lens_data, crop, 1024, variant)
    (thin_img,), _ = _render_crops(thin_data, crop, 1024, variant)
    lens_g, thin_g = lens_img.sum(axis=2), thin_img.sum(axis=2)
    r_lens, r_thin = _rms_radius_px(lens_g, *c), _rms_radius_px(thin_g, *c)
    flux_lens, flux_thin = float(lens_g.sum()), float(thin_g.sum())
    print(
        f"EFL {cam.first_order.efl_mm:.3f} mm, f/{cam.first_order.f_number:.3f}: blur RMS radius "
        f"{r_lens:.3f} px vs thin lens {r_thin:.3f} px; flux ratio {flux_lens / flux_thin:.4f}"
    )
    assert abs(r_lens / r_thin - 1.0) < THIN_REL
    assert abs(flux_lens / flux_thin - 1.0) < THIN_REL


def _band(wavelength_nm: float, half_nm: float = 3.0) -> dict:
    w = wavelength_nm
    return {
        "spectrum": [
            [w - half_nm - 0.01, 0.0],
            [w - half_nm, 1.0],
            [w + half_nm, 1.0],
            [w + half_nm + 0.01, 0.0],
        ],
        "scale": 2e5,
    }


def test_longitudinal_colour_singlet_and_achromat_best_focus_on_renders(render_scene):
    """Spectral renders of a far point emitting narrow F, d and C bands (f/8): the singlet's
    rendered best-focus differences v_F − v_d, v_C − v_d within 2 % of its paraxial longitudinal
    colour; the achromat's v_F − v_C equal to its traced residual and under a tenth of f/V_d
    (lenssim/validation/registry/lens_system.py: longitudinal_colour)."""
    assert_passed(run_check("lens_system.longitudinal-colour", render_scene))


def _axis_ratio(img: np.ndarray) -> float:
    """√(λ_min/λ_max) of the image's second-moment matrix: 1 for a round spot."""
    vs, us = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    s = img.sum()
    mu, mv = (img * us).sum() / s, (img * vs).sum() / s
    cuu = (img * (us - mu) ** 2).sum() / s
    cvv = (img * (vs - mv) ** 2).sum() / s
    cuv = (img * (us - mu) * (vs - mv)).sum() / s
    ev = np.linalg.eigvalsh(np.array([[cuu, cuv], [cuv, cvv]]))
    return float(math.sqrt(ev[0] / ev[1]))


#: Cat's eye: the traced spot of a far point at 17° through the Double Gauss focused at 1 m has
#: an axis ratio 0.63 at f/2 (its barrel clips the oblique beam) and 0.97 at f/5.6. The rendered
#: ratios must show it (< 0.75, > 0.93) and agree with the trace within 0.05 (the 1 px source disc
#: and pixel sampling round the spot slightly).
CATS_EYE_TOL = 0.05


def test_cats_eye_bokeh_at_full_aperture_vanishes_stopped_down(variant):
    """Defocused far point near the frame's edge (17°), Double Gauss focused at 1 m: elongated
    across the radius at f/2 (cat's eye), round at f/5.6."""
    from lenssim.scene.loader import scene_from_data

    a = math.radians(17.0)
    src = [FAR_M * math.sin(a), 0.0, FAR_M * math.cos(a)]
    obj = [{"type": "sphere", "center": src, "radius": FAR_M * 1e-3, "emission": 1e3}]
    ratios = {}
    for n_stop in (None, 5.6):
        extra = {"focus_distance_m": 1.0} | ({"f_number": n_stop} if n_stop else {})
        data = _scene("double_gauss_50mm", obj, **extra)
        cam = scene_from_data(data).geometry().lens
        x, y, z = (1000.0 * v for v in src)
        sx, sy = lt.spot_diagram_mm(cam, (x, y, cam.entrance_pupil_z_mm - z), grid=151)
        ev = np.linalg.eigvalsh(np.cov(np.stack([sx, sy])))
        traced = float(np.sqrt(ev[0] / ev[1]))
        u = (W - 1) / 2 - float(sx.mean()) / PITCH_MM
        box = 48
        crop = (int(round(u)) - box // 2, (H - box) // 2, box, box)
        (img,), _ = _render_crops(data, [crop], 1024, variant)
        rendered = _axis_ratio(img.sum(axis=2))
        ratios[n_stop] = rendered
        print(f"f/{cam.first_order.f_number:.2f}: axis ratio rendered {rendered:.3f}, traced {traced:.3f}")
        assert abs(rendered - traced) < CATS_EYE_TOL
    assert ratios[None] < 0.75
    assert ratios[5.6] > 0.93


#: Lateral colour: the F − C centroid separation of an off-axis far point against the trace,
#: within the issue's 0.15 px (10 µm pixels here, so 1.5 µm). The source is a disc of 3 px radius
#: (more camera rays hit it; its size moves the F and C centroids alike); the narrow-band
#: renders' F − C shift scatters by ≈ 0.04 px at 8192 spp (seeds 1–3: −0.304, −0.330, −0.247 px).
LATERAL_COLOUR_PX = 0.15


def test_lateral_colour_of_the_double_gauss_matches_the_trace(variant):
    """Double Gauss at f/2, a far point at 15° rendered twice (spectral variant) as a narrow F
    band and as a narrow C band: the shift between the two centroids matches the difference of
    the traced spot diagrams' centroids within 0.15 px (10 µm pixels)."""
    from lenssim.scene.loader import scene_from_data

    spectral = variant.replace("_rgb", "_spectral")
    w_px, h_px = 3600, 2400
    pitch = SENSOR_MM / w_px
    a = math.radians(15.0)
    src = [FAR_M * math.sin(a), 0.0, FAR_M * math.cos(a)]
    centroids = {}
    for name, wl in (("F", lt.WAVELENGTH_F_NM), ("C", lt.WAVELENGTH_C_NM)):
        obj = [{"type": "sphere", "center": src, "radius": FAR_M * 6e-4, "emission": _band(wl)}]
        data = _scene("double_gauss_50mm", obj)
        data["camera"]["sensor"]["resolution"] = [w_px, h_px]
        cam = scene_from_data(data).geometry().lens
        x, y, z = (1000.0 * v for v in src)
        sx, sy = lt.spot_diagram_mm(cam, (x, y, cam.entrance_pupil_z_mm - z), cam.indices_at(wl), grid=301)
        u_t = (w_px - 1) / 2 - float(sx.mean()) / pitch
        if "u0" not in centroids:
            centroids["u0"] = int(round(u_t)) - 24
        u0, v0, box = centroids["u0"], h_px // 2 - 24, 48
        (img,), _ = _render_crops(data, [(u0, v0, box, box)], 8192, spectral)
        mu, _mv = _centroid(img.sum(axis=2), u0, v0)
        keep = (np.abs(((w_px - 1) / 2 - sx / pitch) - (u0 + box / 2 - 0.5)) < box / 2) & (
            np.abs(sy / pitch) < box / 2
        )
        centroids[name] = (mu, (w_px - 1) / 2 - float(sx[keep].mean()) / pitch)
    rendered = centroids["F"][0] - centroids["C"][0]
    traced = centroids["F"][1] - centroids["C"][1]
    print(f"F − C centroid shift at 15°: rendered {rendered:+.3f} px, traced {traced:+.3f} px (10 µm pixels)")
    assert abs(rendered - traced) < LATERAL_COLOUR_PX
