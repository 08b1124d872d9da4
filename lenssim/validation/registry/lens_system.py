"""Real lens systems (camera model lens_system): renders against exact ray traces and rayoptics.

``docs/physics.md``, "Real lens systems"; issue 9, section 3. Every check renders through the
registry's ``render`` callable. Where the light lands on a few pixels of a large film (far points
across the field), the lenssim camera's own sensor dictionary is built with a film crop window
(``to_mitsuba.sensor_dict`` + Mitsuba's ``crop_offset``/``crop_size``; the camera traces the rays
of those pixels only) and handed to ``render`` as ``sensor``; on-axis checks render a small film
centred on the axis. Measurements are compared with lenssim's numpy tracer (``lens_trace``, the
real-ray step the plugin runs in drjit) or with rayoptics (an independent lens-design package; a
test extra, reached through ``tests/optics/rayoptics_oracle.py`` of a source checkout).

Best focus on renders (spherical aberration, longitudinal colour). Every ray's transverse position
on a plane z is linear in z, x(z) = a + b·z, so the flux-weighted second moment about the axis,
S(z) = Σ E·r², of *any* bundle is exactly a quadratic in z whose vertex is the bundle's RMS best
focus z* = −Σ(a·b)/Σ b². The rendered S(z) at four sensor distances is fitted with a parabola; its
vertex is compared with z* of the traced rays of the same bundle (same pupil zone, same disc of
source directions, every clear aperture enforced). Pixels add a constant (pitch²/6 per ray) to
S/Φ and do not move the vertex. An annular zone of the pupil (the marginal rays) is the difference
of two renders whose stops differ (irradiance is linear in the light: S_zone = S(f/N₁) − S(f/N₂)).
The vertex's standard error from the fit residuals is a record of its own (< tolerance / 4).
"""

from __future__ import annotations

import math
import sys
from functools import partial
from pathlib import Path

import numpy as np

from lenssim.optics import lens_trace as lt
from lenssim.validation.registry import Check, add, compare, say

TEST = "tests/physics/test_lens_system.py"
AREA = "Real lens systems"
SOURCE = "docs/physics.md (Real lens systems); issue 9 §3; lenssim.optics.lens_trace"
VARIANT_RGB = "llvm_ad_rgb"
VARIANT_SPECTRAL = "llvm_ad_spectral"
#: A far point source: a sphere at 1 km (its angular radius is set per check).
FAR_M = 1000.0
#: One pass for any spp (a crop's spp is not split by the full film's pass plan).
ONE_PASS = 2**32 - 1


# --------------------------------------------------------------------------------------------
# scenes, renders and traces shared by the checks


def lens_scene(
    lens, objects, *, width_mm: float = 36.0, resolution=(720, 480), spp: int = 16, **camera
) -> dict:
    """A lens_system camera at the origin looking down +z (image upright, +x right)."""
    lens = {"file": lens} if isinstance(lens, str) else lens
    cam = {
        "model": "lens_system",
        "lens": lens,
        "sensor": {"width_mm": float(width_mm), "resolution": [int(resolution[0]), int(resolution[1])]},
        "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
    }
    cam.update(camera)
    return {
        "name": "lens_check",
        "render": {"spp": int(spp), "seed": 1, "integrator": "direct", "max_samples_per_pass": ONE_PASS},
        "camera": cam,
        "objects": objects,
        "lights": [],
    }


def lens_of(data: dict):
    """The scene's ``LensCamera`` (stop scaled, focused), without rendering."""
    from lenssim.scene.loader import scene_from_data

    return scene_from_data(data).geometry().lens


def render_image(render, data: dict, spp: int, *, variant: str = VARIANT_RGB, seed: int = 1) -> np.ndarray:
    """The whole (small) film, (H, W, 3) irradiance in float64."""
    data = {**data, "render": {**data["render"], "spp": int(spp), "seed": int(seed)}}
    return np.asarray(render(data, variant_override=variant).image, dtype=np.float64)


def render_crops(render, data: dict, crops, spp: int, *, variant: str = VARIANT_RGB, seed: int = 1):
    """Film crops (u0, v0, w, h) of a scene, each an (h, w, 3) irradiance array, and the geometry.

    The camera is the lenssim sensor as the renderer builds it, with Mitsuba's film crop window.
    """
    from lenssim.rendering.renderer import set_variant
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import scene_from_data

    data = {**data, "render": {**data["render"], "spp": int(spp), "seed": int(seed)}}
    loaded = scene_from_data(data)
    geom = loaded.geometry()
    set_variant(variant)
    out = []
    for u0, v0, w, h in crops:
        sensor = to_mitsuba.sensor_dict(geom, loaded, int(spp))
        sensor["film"].update(
            {"crop_offset_x": int(u0), "crop_offset_y": int(v0), "crop_width": int(w), "crop_height": int(h)}
        )
        res = render(data, sensor=sensor, variant_override=variant)
        out.append(np.asarray(res.image, dtype=np.float64))
    return out, geom


def disc_directions(n: int, alpha: float, rng: np.random.Generator, field_rad: float = 0.0):
    """Unit directions toward the lens (lens frame, +z) of light from a far disc source of angular
    radius ``alpha`` (uniform in solid angle, small-angle) centred ``field_rad`` off axis toward the
    camera's +x. The lens frame's x is the camera's x; light from +x travels toward −x."""
    tr = alpha * np.sqrt(rng.uniform(size=n))
    tphi = rng.uniform(0.0, 2.0 * np.pi, n)
    tx = -math.tan(field_rad) + tr * np.cos(tphi)
    ty = tr * np.sin(tphi)
    norm = np.sqrt(1.0 + tx * tx + ty * ty)
    return tx / norm, ty / norm, 1.0 / norm


def trace_bundle(
    cam,
    wavelength_nm: float,
    r_max_mm: float,
    alpha: float,
    *,
    n: int = 200000,
    seed: int = 11,
    field_rad: float = 0.0,
    cams=(),
):
    """Rays from a far disc source through a disc of radius ``r_max_mm`` of the entrance pupil
    (uniform in area: a far source's flux per pupil area is uniform), traced through ``cam``.

    Returns ``(x, y, z, dx, dy, dz, alive)`` after the last surface (lens frame) and, for every
    lens of ``cams`` (the same surfaces with other stops), its ``alive`` mask for the same rays.
    """
    rng = np.random.default_rng(seed)
    r = r_max_mm * np.sqrt(rng.uniform(size=n))
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    dx0, dy0, dz0 = disc_directions(n, alpha, rng, field_rad)
    z0 = -10.0
    zp = cam.first_order.entrance_pupil_position_mm
    px = r * np.cos(phi) - dx0 / dz0 * (zp - z0)
    py = r * np.sin(phi) - dy0 / dz0 * (zp - z0)
    args = (px, py, np.full(n, z0), dx0, dy0, dz0, np.ones(n, bool))
    out = lt.trace_real(lt.NUMPY_OPS, cam.surfaces, cam.indices_at(wavelength_nm), *args)
    others = [lt.trace_real(lt.NUMPY_OPS, c.surfaces, c.indices_at(wavelength_nm), *args)[6] for c in cams]
    return out, others


def rms_focus_mm(ray, keep) -> float:
    """The bundle's RMS best focus as a sensor distance (behind the last vertex is added by the
    caller): the vertex z* = −Σ(a·b)/Σ b² of Σ r²(z), r(z) = a + b z per ray (about the axis)."""
    x, y, z, dx, dy, dz, _alive = ray
    bx, by = (dx / dz)[keep], (dy / dz)[keep]
    ax, ay = x[keep] - z[keep] * bx, y[keep] - z[keep] * by
    return float(-(ax * bx + ay * by).sum() / (bx * bx + by * by).sum())


def second_moment_sum(img: np.ndarray, pitch_mm: float) -> tuple[float, float]:
    """(Σ E·r², Σ E) of a film centred on the optical axis, r from pixel centres in mm."""
    h, w = img.shape
    vs, us = np.mgrid[0:h, 0:w]
    r2 = ((us - (w - 1) / 2) ** 2 + (vs - (h - 1) / 2) ** 2) * pitch_mm**2
    return float((img * r2).sum()), float(img.sum())


def parabola_vertex(z, s) -> tuple[float, float]:
    """Vertex of the least-squares parabola s(z) and its standard error (from the residuals)."""
    z = np.asarray(z, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    z0 = float(z.mean())
    t = z - z0
    A = np.stack([t * t, t, np.ones_like(t)], axis=1)
    coef, *_ = np.linalg.lstsq(A, s, rcond=None)
    a, b, _c = coef
    dof = max(len(z) - 3, 1)
    resid = s - A @ coef
    cov = np.linalg.inv(A.T @ A) * float(resid @ resid) / dof
    vertex = -b / (2 * a)
    # δv = −δb/(2a) + b δa/(2a²)
    g = np.array([b / (2 * a * a), -1.0 / (2 * a), 0.0])
    return z0 + float(vertex), float(math.sqrt(max(g @ cov @ g, 0.0)))


# --------------------------------------------------------------------------------------------
# Spherical aberration of a plano-convex singlet: marginal vs paraxial focus on renders

#: The plano-convex singlet (Thorlabs LA1131) both ways round.
SA_ORIENTATIONS = ("convex-first", "flat-first")
#: The marginal zone: the annulus between the f/2.8 and f/4 stops (0.7 … 1 of the f/2.8 pupil
#: radius); the paraxial bundle: the f/16 stop (its zone aberration is 0.03 of the marginal one).
SA_F_MARGINAL = (2.8, 4.0)
SA_F_PARAXIAL = 16.0
#: The issue's bound on the marginal − paraxial focus shift, renders against the trace.
SA_REL = 0.02
#: Source disc (angular radius, rad); the traced rays come from the same disc.
SA_ALPHA = 1e-3
SA_SPP = {"convex-first": 512, "flat-first": 1024}


def plano_convex(orientation: str) -> dict:
    """The shipped singlet (convex side first) or the same glass turned round (flat side first)."""
    if orientation == "convex-first":
        return {"file": "plano_convex_50mm"}
    from lenssim.optics.prescription import load_lens

    s0, s1 = load_lens("plano_convex_50mm").surfaces
    return {
        "surfaces": [
            {
                "radius_mm": 0.0,
                "thickness_mm": s0.thickness_mm,
                "material": {"catalog": "Schott", "glass": "N-BK7"},
                "semi_diameter_mm": s1.semi_diameter_mm,
                "stop": True,
            },
            {"radius_mm": -s0.radius_mm, "semi_diameter_mm": s0.semi_diameter_mm},
        ]
    }


#: Sampled planes: the traced best focus + these multiples of a bundle's defocus step.
FOCUS_STEPS = (-1.0, -1.0 / 3.0, 1.0 / 3.0, 1.0)
#: Film side in pixels, and how much wider than the widest traced ray at any sampled plane.
FOCUS_FILM_PX = 96
FOCUS_FILM_MARGIN = 1.15


def _plane_radius_mm(ray, keep, z_mm: float) -> float:
    """Largest distance from the axis of the kept rays on the plane z (lens frame)."""
    x, y, z, dx, dy, dz, _alive = ray
    t = (z_mm - z[keep]) / dz[keep]
    return float(np.sqrt((x[keep] + t * dx[keep]) ** 2 + (y[keep] + t * dy[keep]) ** 2).max())


def focus_search(
    render,
    lens,
    f_numbers,
    wavelength_nm,
    step_mm,
    objects,
    *,
    spp,
    variant,
    channel,
    alpha,
    n_px=FOCUS_FILM_PX,
):
    """Render the on-axis source at the planes ``FOCUS_STEPS`` × ``step_mm`` around the traced
    best focus of a bundle (``f_numbers``: one stop, or two whose difference is an annular zone)
    and fit the vertex of S(z). The film (``n_px`` square, centred on the axis) is sized from the
    trace so that every ray of the widest stop lands inside it at every plane.

    Returns (rendered vertex, its standard error, traced vertex, pitch), sensor distances in mm.
    """
    cams = [lens_of(lens_scene(lens, [], f_number=n)) for n in f_numbers]
    cam = cams[0]
    h = 0.5 * cam.first_order.entrance_pupil_diameter_mm * 1.02
    ray, others = trace_bundle(cam, wavelength_nm, h, alpha, cams=cams[1:])
    keep = ray[6] & ~others[0] if len(cams) == 2 else ray[6]
    rear = cam.surfaces[-1].z_mm
    traced = rms_focus_mm(ray, keep) - rear
    planes = [traced + k * step_mm for k in FOCUS_STEPS]
    r_max = max(_plane_radius_mm(ray, ray[6], rear + v) for v in planes)
    pitch = 2.0 * r_max * FOCUS_FILM_MARGIN / n_px
    ss = []
    for v in planes:
        sums = []
        for n in f_numbers:
            data = lens_scene(
                lens,
                objects,
                width_mm=pitch * n_px,
                resolution=(n_px, n_px),
                f_number=n,
                sensor_distance_mm=v,
            )
            img = render_image(render, data, spp, variant=variant)
            img = img[..., channel] if channel is not None else img.sum(axis=2)
            sums.append(second_moment_sum(img, pitch)[0])
        ss.append(sums[0] - sums[1] if len(sums) == 2 else sums[0])
    vertex, stderr = parabola_vertex(planes, ss)
    return vertex, stderr, traced, pitch


def spherical_focus_shift(render, quick, *, orientation):
    lens = plano_convex(orientation)
    src = [{"type": "sphere", "center": [0.0, 0.0, FAR_M], "radius": FAR_M * SA_ALPHA, "emission": 1e3}]
    # RGB variant: the green channel carries 540 nm rays only; its focus is compared with the
    # trace at 540 nm (the stand-in wavelength of that channel).
    from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM

    wl = float(RGB_WAVELENGTHS_NM[1])
    cam = lens_of(lens_scene(lens, [], f_number=SA_F_MARGINAL[0]))
    h1 = 0.5 * cam.first_order.entrance_pupil_diameter_mm
    la = marginal_focus_shift_mm(cam, h1, wl)
    # Defocus steps: the zone's spot at ±step is ~15–25 px in radius.
    common = {"spp": SA_SPP[orientation], "variant": VARIANT_RGB, "channel": 1, "alpha": SA_ALPHA}
    marg, marg_se, marg_t, p_m = focus_search(render, lens, SA_F_MARGINAL, wl, 0.3 * la, src, **common)
    par, par_se, par_t, p_p = focus_search(render, lens, (SA_F_PARAXIAL,), wl, 0.15 * la + 0.5, src, **common)
    shift_r, shift_t = par - marg, par_t - marg_t
    se = math.hypot(marg_se, par_se)
    say(
        f"{orientation}, {wl:.0f} nm: best focus of the f/2.8–f/4 zone {marg:.4f} mm "
        f"(traced {marg_t:.4f}), of the f/16 bundle {par:.4f} mm (traced {par_t:.4f}); "
        f"paraxial − marginal focus rendered {shift_r:.4f} mm, traced {shift_t:.4f} mm "
        f"({100 * (shift_r / shift_t - 1):+.2f} %, σ {se:.4f} mm); real f/2.8 marginal-ray LA {la:.4f} mm "
        f"(pitch {1000 * p_m:.1f} / {1000 * p_p:.1f} µm)"
    )
    records = [
        compare(
            f"paraxial − marginal-zone focus ({orientation})",
            shift_r,
            analytic=shift_t,
            tolerance=SA_REL,
            unit="mm",
        ),
        compare(
            "vertex standard error (< tolerance / 4)",
            se,
            tolerance=0.25 * SA_REL * abs(shift_t),
            kind="below",
            unit="mm",
        ),
    ]
    if orientation == "flat-first":
        convex = zone_focus_shift_traced_mm("convex-first")
        say(f"traced zone shift convex first {convex:.4f} mm vs flat first {shift_t:.4f} mm")
        records.append(
            compare(
                "convex-first / flat-first traced zone shift (< 0.5: convex side first is better)",
                convex / shift_t,
                tolerance=0.5,
                kind="below",
                formula="Hecht, Optics §6.3.1",
            )
        )
    return records


def zone_focus_shift_traced_mm(orientation: str, wavelength_nm: float = 540.0) -> float:
    """Traced paraxial (f/16) − marginal-zone (f/2.8–f/4) RMS best focus of the singlet."""
    lens = plano_convex(orientation)
    foci = []
    for stops in (SA_F_MARGINAL, (SA_F_PARAXIAL,)):
        cams = [lens_of(lens_scene(lens, [], f_number=n)) for n in stops]
        h = 0.5 * cams[0].first_order.entrance_pupil_diameter_mm * 1.02
        ray, others = trace_bundle(cams[0], wavelength_nm, h, SA_ALPHA, cams=cams[1:])
        keep = ray[6] & ~others[0] if others else ray[6]
        foci.append(rms_focus_mm(ray, keep))
    return foci[1] - foci[0]


def marginal_focus_shift_mm(cam, h: float, wavelength_nm: float | None = None) -> float:
    """Paraxial focus minus where the real ray entering parallel at height h crosses the axis."""
    idx = cam.indices if wavelength_nm is None else cam.indices_at(wavelength_nm)
    x, _y, z, dx, _dy, dz, alive = lt.trace_real(
        lt.NUMPY_OPS,
        cam.surfaces,
        idx,
        np.array([h]),
        np.zeros(1),
        np.array([-10.0]),
        np.zeros(1),
        np.zeros(1),
        np.ones(1),
        np.ones(1, bool),
    )
    if not alive[0]:
        raise RuntimeError(f"the marginal ray at h = {h:.3f} mm does not pass the lens")
    z_cross = float(z[0] - x[0] * dz[0] / dx[0])
    v = lt.image_distance_mm(cam.surfaces, idx, math.inf)
    return cam.surfaces[-1].z_mm + v - z_cross


for _o in SA_ORIENTATIONS:
    add(
        Check(
            name=f"lens_system.spherical[{_o}]",
            area=AREA,
            quantity=f"plano-convex singlet {_o}: paraxial − marginal-zone best focus on renders",
            formula=(
                "vertex of the parabola S(z) = Σ E·r² fitted to renders at 4 planes "
                "vs −Σab/Σb² of the traced zone"
            ),
            source=SOURCE + "; Hecht, Optics §6.3.1",
            tolerance="2 % (issue 9); vertex standard error from the fit residuals < 0.5 %",
            test=TEST,
            fn=partial(spherical_focus_shift, orientation=_o),
        )
    )


# --------------------------------------------------------------------------------------------
# Longitudinal colour: F, d and C best focus on spectral renders of a narrow-band far point

CHROMA_LENSES = ("plano_convex_50mm", "achromat_100mm")
CHROMA_LINES_NM = {"F": lt.WAVELENGTH_F_NM, "d": lt.WAVELENGTH_D_NM, "C": lt.WAVELENGTH_C_NM}
#: Half-width of the narrow bands (nm): the source emits three 6 nm boxes; each render's sensor
#: response (Mitsuba's ``srf``, which importance-samples the wavelengths) is one of them, so every
#: camera ray carries a wavelength of that band. The trace samples the same box (7 wavelengths).
CHROMA_HALF_BAND_NM = 3.0
CHROMA_F_NUMBER = 8.0
CHROMA_ALPHA = 1e-3
CHROMA_SPP = 128
#: Planes: from the first paraxial focus − margin to the last + margin (five, shared by the lines).
CHROMA_PLANES = 5
CHROMA_MARGIN_MM = 0.6
#: The issue's 2 %, of the singlet's paraxial F − C focus difference (its longitudinal colour).
CHROMA_REL = 0.02
#: The achromat "brings F and C to a common focus": its |v_F − v_C| under a tenth of the
#: longitudinal colour of a singlet of the same focal length in its crown (f/V_d, Hecht §6.3.2).
ACHROMAT_FRACTION = 0.1


def _band_spectrum(centres_nm, half_nm: float, value: float = 1.0) -> list:
    pts = []
    for w in sorted(centres_nm):
        pts += [
            [w - half_nm - 0.01, 0.0],
            [w - half_nm, value],
            [w + half_nm, value],
            [w + half_nm + 0.01, 0.0],
        ]
    return pts


def chroma_foci(render, lens_name: str, spp: int):
    """Rendered and traced RMS best focus (sensor distance, mm) per line, their standard errors,
    the paraxial image distances, and the EFL."""
    from lenssim.rendering.renderer import set_variant
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import scene_from_data

    cam = lens_of(lens_scene(lens_name, [], f_number=CHROMA_F_NUMBER))
    rear = cam.surfaces[-1].z_mm
    parax = {
        k: lt.image_distance_mm(cam.surfaces, cam.indices_at(w), math.inf) for k, w in CHROMA_LINES_NM.items()
    }
    h = 0.5 * cam.first_order.entrance_pupil_diameter_mm * 1.02
    traced, rays = {}, {}
    for k, w in CHROMA_LINES_NM.items():
        parts = [
            trace_bundle(cam, wl, h, CHROMA_ALPHA, n=40000, seed=20 + i)[0]
            for i, wl in enumerate(np.linspace(w - CHROMA_HALF_BAND_NM, w + CHROMA_HALF_BAND_NM, 7))
        ]
        ray = tuple(np.concatenate([p[j] for p in parts]) for j in range(7))
        rays[k] = ray
        traced[k] = rms_focus_mm(ray, ray[6]) - rear
    margin = CHROMA_MARGIN_MM
    lo, hi = min(traced.values()) - margin, max(traced.values()) + margin
    planes = list(np.linspace(lo, hi, CHROMA_PLANES))
    r_max = max(_plane_radius_mm(rays[k], rays[k][6], rear + v) for k in rays for v in planes)
    n_px = FOCUS_FILM_PX
    pitch = 2.0 * r_max * FOCUS_FILM_MARGIN / n_px
    src = [
        {
            "type": "sphere",
            "center": [0.0, 0.0, FAR_M],
            "radius": FAR_M * CHROMA_ALPHA,
            "emission": {
                "spectrum": _band_spectrum(CHROMA_LINES_NM.values(), CHROMA_HALF_BAND_NM),
                "scale": 1e3,
            },
        }
    ]
    sums = {k: [] for k in CHROMA_LINES_NM}
    for v in planes:
        data = lens_scene(
            lens_name,
            src,
            width_mm=pitch * n_px,
            resolution=(n_px, n_px),
            spp=spp,
            f_number=CHROMA_F_NUMBER,
            sensor_distance_mm=float(v),
        )
        loaded = scene_from_data(data)
        geom = loaded.geometry()
        set_variant(VARIANT_SPECTRAL)
        for k, w in CHROMA_LINES_NM.items():
            sensor = to_mitsuba.sensor_dict(geom, loaded, spp)
            sensor["srf"] = {
                "type": "spectrum",
                "value": [tuple(p) for p in _band_spectrum([w], CHROMA_HALF_BAND_NM)],
            }
            img = np.asarray(
                render(data, sensor=sensor, variant_override=VARIANT_SPECTRAL).image, dtype=np.float64
            )
            s, phi = second_moment_sum(img.sum(axis=2), pitch)
            sums[k].append(s / phi)
    rendered, stderr = {}, {}
    for k in CHROMA_LINES_NM:
        rendered[k], stderr[k] = parabola_vertex(planes, sums[k])
    return rendered, stderr, traced, parax, cam.first_order.efl_mm, pitch


def longitudinal_colour(render, quick):
    """Singlet: rendered v_F − v_d and v_C − v_d against the paraxial values (the f/8 bundles'
    spherical aberration shifts the three foci alike); achromat: rendered v_F − v_C against the
    traced f/8 bundles (its residual with real rays: the paraxial residual plus spherochromatism),
    and under a tenth of f/V_d."""
    from lenssim.optics import glass

    out = {}
    for name in CHROMA_LENSES:
        out[name] = chroma_foci(render, name, CHROMA_SPP)
    rendered, se, traced, parax, _f, pitch = out["plano_convex_50mm"]
    lc = abs(parax["F"] - parax["C"])
    tol = CHROMA_REL * lc
    records = []
    for name, (r, e, t, p, _f, pitch) in out.items():
        for k in CHROMA_LINES_NM:
            say(
                f"{name} {k}: best focus rendered {r[k]:.4f} ± {e[k]:.4f} mm, "
                f"traced f/8 bundle {t[k]:.4f} mm, "
                f"paraxial {p[k]:.4f} mm (pitch {1000 * pitch:.1f} µm)"
            )
    for k in ("F", "C"):
        records.append(
            compare(
                f"singlet v_{k} − v_d (rendered best focus vs paraxial)",
                rendered[k] - rendered["d"],
                analytic=parax[k] - parax["d"],
                tolerance=tol,
                kind="abs",
                unit="mm",
            )
        )
    worst_se = max(math.hypot(se[k], se["d"]) for k in ("F", "C"))
    records.append(
        compare(
            "singlet: standard error of v_F − v_d, v_C − v_d (< tolerance / 4)",
            worst_se,
            tolerance=tol / 4,
            kind="below",
            unit="mm",
        )
    )
    r, e, t, p, f, _pitch = out["achromat_100mm"]
    v_d = glass.abbe_number(glass.material({"catalog": "Schott", "glass": "N-BK7"}))
    singlet_like = f / v_d
    fc = r["F"] - r["C"]
    say(
        f"achromat v_F − v_C rendered {fc:+.4f} ± {math.hypot(e['F'], e['C']):.4f} mm, traced f/8 "
        f"{t['F'] - t['C']:+.4f} mm, paraxial {p['F'] - p['C']:+.4f} mm (the difference: spherochromatism); "
        f"singlet v_F − v_C rendered {rendered['F'] - rendered['C']:+.4f} mm, "
        f"paraxial {parax['F'] - parax['C']:+.4f} mm; f/V_d(N-BK7) at 100 mm {singlet_like:.4f} mm"
    )
    records += [
        compare(
            "achromat v_F − v_C (rendered vs the traced f/8 bundles: its design residual with real rays)",
            fc,
            analytic=t["F"] - t["C"],
            tolerance=tol,
            kind="abs",
            unit="mm",
        ),
        compare(
            "achromat: standard error of v_F − v_C (< tolerance / 4)",
            math.hypot(e["F"], e["C"]),
            tolerance=tol / 4,
            kind="below",
            unit="mm",
        ),
        compare(
            "achromat |v_F − v_C| / (f/V_d) (rendered, < 0.1: a common F and C focus)",
            abs(fc) / singlet_like,
            tolerance=ACHROMAT_FRACTION,
            kind="below",
            formula="thin achromat: f_F = f_C (Hecht §6.3.2)",
        ),
    ]
    return records


add(
    Check(
        name="lens_system.longitudinal-colour",
        area=AREA,
        quantity="F, d, C best focus of a far narrow-band point (spectral): singlet, achromat",
        formula="parabola vertex of S(z)/Φ on renders at 5 planes vs the paraxial image distances",
        source=SOURCE + "; Hecht, Optics §6.3.2",
        tolerance=(
            "2 % of the singlet's paraxial |v_F − v_C| (issue 9), for the singlet against the paraxial foci "
            "and for the achromat against its traced f/8 bundles; achromat |v_F − v_C| < f/(10 V_d); "
            "vertex standard errors < tolerance / 4"
        ),
        test=TEST,
        fn=longitudinal_colour,
    )
)


# --------------------------------------------------------------------------------------------
# rayoptics (the independent oracle), from tests/optics of a source checkout


def rayoptics_oracle():
    """The module ``tests/optics/rayoptics_oracle.py`` (rayoptics is a test extra: ``pip install
    lenssim[test]`` in a source checkout)."""
    here = Path(__file__).resolve().parents[3] / "tests" / "optics"
    try:
        import rayoptics  # noqa: F401
    except ImportError as exc:
        raise RuntimeError("this check needs rayoptics (the test extra: pip install -e '.[test]')") from exc
    if not (here / "rayoptics_oracle.py").exists():
        raise RuntimeError(f"this check needs a source checkout: {here / 'rayoptics_oracle.py'} is missing")
    if str(here) not in sys.path:
        sys.path.insert(0, str(here))
    import rayoptics_oracle

    return rayoptics_oracle


# --------------------------------------------------------------------------------------------
# Relative illumination of the Double Gauss against rayoptics' real-ray pupil data

#: Film radii of the crops (mm from the axis, along +x); the crops are RI_BOX px square.
RI_RADII_MM = (0.0, 6.0, 12.0, 16.5)
RI_BOX = 16
RI_SPP = 2048
#: The issue's bound on E(r)/E(0) (and on E(0) itself) against the oracle.
RI_REL = 0.02
#: rayoptics' ray grid across the beam (per field): 64² rays, of which ~1900 inside the pupil; the
#: area's quantisation error ≈ √(edge cells)·0.3/cells ≈ 0.2 %.
RI_GRID = 64
#: The render's green channel carries only 540 nm rays: the oracle is traced at 540 nm.
RI_CHANNEL = 1


def relative_illumination(render, quick):
    """Double Gauss at f/2 focused at infinity under a uniform sky (L = 1): rendered E(r) against
    E(y)/L = A⊥(θ)·sin θ / (y·dy/dθ), flux conservation between the sky's directions and the film
    (a uniform sky's flux from the ring of directions [θ, θ + dθ] lands in the ring [y, y + dy]),
    with A⊥(θ) the cross-section of the parallel beam that passes every clear aperture (rayoptics'
    own real-ray trace of a 64² grid) and y(θ) rayoptics' real chief ray on the sensor plane; on
    the axis E/L = A⊥(0)/(dy/dθ)². Independent of lenssim's tracer and of its film-side quadrature."""
    from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM
    from lenssim.validation.measure import block_stderr

    ro = rayoptics_oracle()
    wl = float(RGB_WAVELENGTHS_NM[RI_CHANNEL])
    w_px, h_px, width_mm = 720, 480, 36.0
    pitch = width_mm / w_px
    data = lens_scene("double_gauss_50mm", [], width_mm=width_mm, resolution=(w_px, h_px))
    data["lights"] = [{"type": "constant", "radiance": 1.0}]
    crops = []
    for r in RI_RADII_MM:
        u = (w_px - 1) / 2 + r / pitch
        crops.append((int(round(u - RI_BOX / 2 + 0.5)), h_px // 2 - RI_BOX // 2, RI_BOX, RI_BOX))
    images, geom = render_crops(render, data, crops, RI_SPP)
    cam = geom.lens
    oracle = ro.build_model(
        cam.prescription, wavelength_nm=wl, field_deg=25.0, image_distance_mm=cam.sensor_distance_mm
    )
    oracle.set_clear_apertures(cam.prescription)

    sign = math.copysign(1.0, oracle.chief_ray_image_height_mm(1.0))

    def height(theta_deg: float) -> float:
        return sign * oracle.chief_ray_image_height_mm(theta_deg)

    d_deg = 0.25
    slope0 = (height(d_deg) - height(-d_deg)) / (2.0 * math.radians(d_deg))
    # Chief rays first: rayoptics' update_model (run by each chief-ray aim) resets the apertures.
    fields, rendered, sigmas = [], [], []
    for (u0, _v0, w, _h), img in zip(crops, images, strict=True):
        r_mm = (u0 + (w - 1) / 2 - (w_px - 1) / 2) * pitch
        g = img[..., RI_CHANNEL]
        rendered.append(float(g.mean()))
        sigmas.append(float(block_stderr(g, RI_BOX)[0, 0]) / float(g.mean()))
        if r_mm < 0.5 * pitch:
            fields.append((0.0, 0.0, slope0))
            continue
        # θ with y(θ) = r: secant steps from the paraxial guess
        t0 = math.degrees(math.atan(r_mm / slope0))
        t1 = 1.01 * t0
        y0, y1 = height(t0) - r_mm, height(t1) - r_mm
        for _ in range(8):
            if abs(y1) < 1e-9 or y1 == y0:
                break
            t0, t1, y0 = t1, t1 - y1 * (t1 - t0) / (y1 - y0), y1
            y1 = height(t1) - r_mm
        dy = (height(t1 + d_deg) - height(t1 - d_deg)) / (2.0 * math.radians(d_deg))
        fields.append((t1, r_mm, dy))
    oracle.set_clear_apertures(cam.prescription)
    expected = []
    for t_deg, r_mm, dy in fields:
        area = oracle.transmitted_beam_area_mm2(t_deg, RI_GRID, wl)
        expected.append(area / dy**2 if r_mm == 0.0 else area * math.sin(math.radians(t_deg)) / (r_mm * dy))
    records = []
    for r, e, q, s in zip(RI_RADII_MM, rendered, expected, sigmas, strict=True):
        say(
            f"r = {r:5.1f} mm: E/L rendered {e:.5f} (σ {100 * s:.2f} %), rayoptics {q:.5f}; "
            f"relative {e / rendered[0]:.4f} vs {q / expected[0]:.4f}"
        )
    records.append(
        compare(
            "E(0)/L on the axis (rendered vs A⊥(0)/(dy/dθ)²)",
            rendered[0],
            analytic=expected[0],
            tolerance=RI_REL,
        )
    )
    for r, e, q in zip(RI_RADII_MM[1:], rendered[1:], expected[1:], strict=True):
        records.append(
            compare(
                f"relative illumination E(r)/E(0) at r = {r} mm",
                e / rendered[0],
                analytic=q / expected[0],
                tolerance=RI_REL,
            )
        )
    records.append(
        compare(
            "noise of a crop's mean (relative, < tolerance / 4)",
            max(sigmas),
            tolerance=RI_REL / 4,
            kind="below",
        )
    )
    return records


add(
    Check(
        name="lens_system.relative-illumination",
        area=AREA,
        quantity="Double Gauss f/2: E(r)/E(0) across the field under a uniform sky, vs rayoptics",
        formula="E/L = A⊥(θ)·sin θ/(y·dy/dθ), A⊥ from rayoptics' real-ray grid, y(θ) its real chief ray",
        source=SOURCE + "; rayoptics (M. J. Hayford) trace_raw with check_apertures",
        tolerance="2 % (issue 9); crop noise (pixel scatter / √256) < 0.5 %; grid quantisation ≈ 0.2 %",
        test=TEST,
        fn=relative_illumination,
    )
)
