"""Real lens systems (camera model lens_system): renders against exact ray traces and rayoptics.

``docs/physics.md``, "Real lens systems"; issue 9, section 3. Every check renders through the
registry's ``render`` callable. Where the light lands on a few pixels of a large film (far points
across the field), the lenssim camera's own sensor dictionary is built with a film crop window
(``to_mitsuba.sensor_dict`` + Mitsuba's ``crop_offset``/``crop_size``; the camera traces the rays
of those pixels only) and handed to ``render`` as ``sensor``; on-axis checks render a small film
centred on the axis. Measurements are compared with lenssim's numpy tracer (``lens_trace``, the
real-ray step the plugin runs in drjit) or with rayoptics (an independent lens-design package in
the ``test`` extra, through :mod:`lenssim.validation.oracles.rayoptics_oracle`; without rayoptics
the first-order, Seidel, distortion and relative-illumination checks report "not run").

Best focus on renders (spherical aberration, longitudinal colour). Every ray's transverse position
on a plane z is linear in z, x(z) = a + b·z, so the flux-weighted second moment about the axis,
S(z) = Σ E·r², of *any* bundle is exactly a quadratic in z whose vertex is the bundle's RMS best
focus z* = −Σ(a·b)/Σ b². The rendered S(z) at four sensor distances is fitted with a parabola; its
vertex is compared with z* of the traced rays of the same bundle (same pupil zone, same disc of
source directions, every clear aperture enforced). Pixels add a constant (pitch²/6 per ray) to
S/Φ and do not move the vertex. An annular zone of the pupil (the marginal rays) is the difference
of two renders whose stops differ (irradiance is linear in the light: S_zone = S(f/N₁) − S(f/N₂)).
The vertex's standard error is a record of its own (< tolerance / 4): each plane's S carries the
Monte Carlo error estimated from the scatter of its eight octants (an on-axis source through a
rotationally symmetric lens fills them alike; 7 degrees of freedom per plane), propagated through
the weighted parabola fit.
"""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

import numpy as np

from lenssim.optics import lens_trace as lt
from lenssim.validation.oracles import load_rayoptics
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


def octant_moments(img: np.ndarray, pitch_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """(S_g, Φ_g) of the eight octants of a film centred on the axis (see
    :func:`second_moment_sum`): S_g = Σ E·r², Φ_g = Σ E over octant g."""
    h, w = img.shape
    if h % 2 or w % 2 or h != w:
        raise ValueError("second_moment_sum: the film needs equal, even sides (octants about the axis)")
    vs, us = np.mgrid[0:h, 0:w]
    x, y = us - (w - 1) / 2, vs - (h - 1) / 2
    r2 = (x * x + y * y) * pitch_mm**2
    er2 = img * r2
    x_major = np.where(np.abs(x) > np.abs(y), 1.0, np.where(np.abs(x) == np.abs(y), 0.5, 0.0))
    s_g, f_g = [], []
    for quadrant in ((x < 0) & (y < 0), (x > 0) & (y < 0), (x < 0) & (y > 0), (x > 0) & (y > 0)):
        for part in (x_major, 1.0 - x_major):
            wgt = quadrant * part
            s_g.append(float((er2 * wgt).sum()))
            f_g.append(float((img * wgt).sum()))
    return np.array(s_g), np.array(f_g)


def second_moment_sum(img: np.ndarray, pitch_mm: float) -> tuple[float, float, float, float]:
    """(S, Φ, σ_S, σ_S/Φ) of a film centred on the optical axis: S = Σ E·r², Φ = Σ E, r from pixel
    centres in mm. The noise comes from the image itself: an on-axis source through a rotationally
    symmetric lens, on a square film with even sides, puts equal expected shares in the eight
    octants the axes and diagonals cut the film into (the film's symmetry group maps each onto the
    others; a pixel centred on a diagonal counts half in each of its two octants). The scatter of
    the octants' sums (and of their S/Φ) estimates the Monte Carlo standard error, with 7 degrees
    of freedom per film."""
    s_g, f_g = octant_moments(img, pitch_mm)
    n = len(s_g)
    sigma_s = math.sqrt(n) * float(np.std(s_g, ddof=1))  # var(Σ of n) = n var(one)
    sigma_ratio = float(np.std(s_g / f_g, ddof=1)) / math.sqrt(n)  # mean of n ratios
    return float(s_g.sum()), float(f_g.sum()), sigma_s, sigma_ratio


def vertex_gradient(z, s, sigma) -> np.ndarray:
    """∂(vertex)/∂s_j of the weighted parabola fit of :func:`parabola_vertex` (weights 1/σ_j): to
    first order the vertex's error is this vector · the planes' errors, which lets a difference
    of two vertices be propagated with the correlation of their planes' errors."""
    z = np.asarray(z, dtype=np.float64)
    t = z - float(z.mean())
    A = np.stack([t * t, t, np.ones_like(t)], axis=1)
    w2 = 1.0 / np.asarray(sigma, dtype=np.float64) ** 2
    M = np.linalg.solve((A * w2[:, None]).T @ A, (A * w2[:, None]).T)  # coef = M s
    a, b, _c = M @ np.asarray(s, dtype=np.float64)
    return np.array([b / (2 * a * a), -1.0 / (2 * a), 0.0]) @ M


def parabola_vertex(z, s, sigma=None) -> tuple[float, float]:
    """Vertex of the (weighted) least-squares parabola s(z) and its standard error: from the
    points' standard errors ``sigma`` when given, else from the residuals."""
    z = np.asarray(z, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    z0 = float(z.mean())
    t = z - z0
    A = np.stack([t * t, t, np.ones_like(t)], axis=1)
    wts = np.ones_like(t) if sigma is None else 1.0 / np.asarray(sigma, dtype=np.float64)
    coef, *_ = np.linalg.lstsq(A * wts[:, None], s * wts, rcond=None)
    a, b, _c = coef
    if sigma is None:
        resid = s - A @ coef
        cov = np.linalg.inv(A.T @ A) * float(resid @ resid) / max(len(z) - 3, 1)
    else:
        cov = np.linalg.inv((A * wts[:, None] ** 2).T @ A)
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
#: The marginal zone's source is larger (4× the camera rays that hit it; its disc of directions is
#: traced too): the zone's S(z) is a difference of two renders.
SA_ALPHA_ZONE = 2e-3
#: Samples per pixel: each RGB channel's camera rays are about a third of them. At 1024 spp the
#: largest channel's vertex standard error was 0.18–0.22 (convex first) and 0.12–0.17 (flat first)
#: of its tolerance over seeds 1–3 (octant scatter), too close to the 1/4 bound.
SA_SPP = {"convex-first": 2048, "flat-first": 2048}
#: Defocus steps (FOCUS_STEPS × step around the mean of the three channels' traced foci), as
#: fractions of the real f/2.8 marginal ray's LA: the marginal zone's step, and the paraxial
#: bundle's (+ 0.5 mm). Convex first, the channels' zone foci spread over 0.73 mm (0.41 LA), so
#: the planes span ±0.45 LA to keep every channel's vertex inside; flat first the spread is 0.06 LA
#: and the zone's own blur large, so narrower planes fit its vertex better (at 1024 spp, seed 1,
#: quadrant scatter: the largest channel's vertex standard error 0.17 (convex) and 0.19 (flat) of
#: its 2 % tolerance; 0.31 and 0.26 with the single-channel check's steps, 0.3 and 0.15 LA).
SA_STEPS = {"convex-first": (0.45, 0.25), "flat-first": (0.2, 0.25)}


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
    wavelengths_nm,
    step_mm,
    objects,
    *,
    spp,
    variant,
    alpha,
    n_px=FOCUS_FILM_PX,
):
    """Render the on-axis source at the planes ``FOCUS_STEPS`` × ``step_mm`` around the mean of the
    traced best foci of a bundle (``f_numbers``: one stop, or two whose difference is an annular
    zone) at ``wavelengths_nm`` (one per RGB channel: each channel's camera rays carry its stand-in
    wavelength) and fit the vertex of S(z) in every channel. The film (``n_px`` square, centred on
    the axis) is sized from the traces so that every ray of the widest stop at every wavelength
    lands inside it at every plane (S(z) is then exactly quadratic in each channel).

    Returns ([(rendered vertex, its standard error, traced vertex) per channel], pitch), sensor
    distances in mm.
    """
    cams = [lens_of(lens_scene(lens, [], f_number=n)) for n in f_numbers]
    cam = cams[0]
    h = 0.5 * cam.first_order.entrance_pupil_diameter_mm * 1.02
    rear = cam.surfaces[-1].z_mm
    traced, rays = [], []
    for wl in wavelengths_nm:
        ray, others = trace_bundle(cam, wl, h, alpha, cams=cams[1:])
        keep = ray[6] & ~others[0] if len(cams) == 2 else ray[6]
        traced.append(rms_focus_mm(ray, keep) - rear)
        rays.append(ray)
    centre = float(np.mean(traced))
    planes = [centre + k * step_mm for k in FOCUS_STEPS]
    r_max = max(_plane_radius_mm(ray, ray[6], rear + v) for ray in rays for v in planes)
    pitch = 2.0 * r_max * FOCUS_FILM_MARGIN / n_px
    n_ch = len(wavelengths_nm)
    ss, sig = [[] for _ in range(n_ch)], [[] for _ in range(n_ch)]
    for v in planes:
        sums, sigmas = [[] for _ in range(n_ch)], [[] for _ in range(n_ch)]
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
            for ch in range(n_ch):
                s_sum, _phi, s_sigma, _ = second_moment_sum(img[..., ch], pitch)
                sums[ch].append(s_sum)
                sigmas[ch].append(s_sigma)
        for ch in range(n_ch):
            ss[ch].append(sums[ch][0] - sums[ch][1] if len(f_numbers) == 2 else sums[ch][0])
            sig[ch].append(math.hypot(*sigmas[ch]) if len(f_numbers) == 2 else sigmas[ch][0])
    out = []
    for ch in range(n_ch):
        vertex, stderr = parabola_vertex(planes, ss[ch], sig[ch])
        out.append((vertex, stderr, traced[ch]))
    return out, pitch


def zone_focus_shifts(render, orientation: str):
    """Rendered and traced paraxial (f/16) − marginal-zone (f/2.8–f/4) best focus of the singlet
    in each RGB channel: [(rendered, its standard error, traced)], the real f/2.8 marginal ray's
    longitudinal aberration at 540 nm, and the two film pitches (mm)."""
    from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM

    lens = plano_convex(orientation)

    def source(alpha):
        return [{"type": "sphere", "center": [0.0, 0.0, FAR_M], "radius": FAR_M * alpha, "emission": 1e3}]

    wls = [float(w) for w in RGB_WAVELENGTHS_NM]
    cam = lens_of(lens_scene(lens, [], f_number=SA_F_MARGINAL[0]))
    h1 = 0.5 * cam.first_order.entrance_pupil_diameter_mm
    la = marginal_focus_shift_mm(cam, h1, wls[1])
    # Defocus steps: a few tenths of the zone's focus shift (SA_STEPS; the spots stay much larger
    # than a pixel at the outer planes, and inside the film).
    common = {"spp": SA_SPP[orientation], "variant": VARIANT_RGB}
    k_marg, k_par = SA_STEPS[orientation]
    marg, p_m = focus_search(
        render, lens, SA_F_MARGINAL, wls, k_marg * la, source(SA_ALPHA_ZONE), alpha=SA_ALPHA_ZONE, **common
    )
    par, p_p = focus_search(
        render, lens, (SA_F_PARAXIAL,), wls, k_par * la + 0.5, source(SA_ALPHA), alpha=SA_ALPHA, **common
    )
    shifts = []
    for wl, (m, m_se, m_t), (q, q_se, q_t) in zip(wls, marg, par, strict=True):
        shift_r, shift_t, se = q - m, q_t - m_t, math.hypot(m_se, q_se)
        say(
            f"{orientation}, {wl:.0f} nm: best focus of the f/2.8–f/4 zone {m:.4f} mm "
            f"(traced {m_t:.4f}), of the f/16 bundle {q:.4f} mm (traced {q_t:.4f}); "
            f"paraxial − marginal focus rendered {shift_r:.4f} mm, traced {shift_t:.4f} mm "
            f"({100 * (shift_r / shift_t - 1):+.2f} %, σ {se:.4f} mm)"
        )
        shifts.append((shift_r, se, shift_t))
    say(
        f"{orientation}: real f/2.8 marginal-ray LA {la:.4f} mm at 540 nm "
        f"(pitch {1000 * p_m:.1f} / {1000 * p_p:.1f} µm)"
    )
    return shifts


def spherical_aberration(render, quick):
    """The plano-convex singlet both ways round, per RGB channel: the rendered paraxial −
    marginal-zone best-focus shift within 2 % of the traced one (its vertex standard error under a
    quarter of that), and convex side first the smaller aberration on the renders (Hecht, Optics
    §6.3.1): rendered shift convex first / flat first < 0.5 in every channel (traced ≈ 0.24)."""
    from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM

    shifts = {o: zone_focus_shifts(render, o) for o in SA_ORIENTATIONS}
    records = []
    for o in SA_ORIENTATIONS:
        for wl, (shift_r, _se, shift_t) in zip(RGB_WAVELENGTHS_NM, shifts[o], strict=True):
            records.append(
                compare(
                    f"paraxial − marginal-zone focus ({o}, {wl:.0f} nm channel)",
                    shift_r,
                    analytic=shift_t,
                    tolerance=SA_REL,
                    unit="mm",
                )
            )
        records.append(
            compare(
                f"{o}: largest vertex standard error / (2 % of the traced shift) over the channels (< 1/4)",
                max(se / (SA_REL * abs(t)) for _r, se, t in shifts[o]),
                tolerance=0.25,
                kind="below",
            )
        )
    for ch, wl in enumerate(RGB_WAVELENGTHS_NM):
        (c_r, _c_se, c_t), (f_r, _f_se, f_t) = shifts["convex-first"][ch], shifts["flat-first"][ch]
        say(
            f"{wl:.0f} nm: zone shift convex first / flat first rendered {c_r / f_r:.4f}, "
            f"traced {c_t / f_t:.4f}"
        )
        records.append(
            compare(
                f"rendered zone shift convex first / flat first ({wl:.0f} nm; < 0.5: convex side first "
                "is better; analytic = traced ratio)",
                c_r / f_r,
                analytic=c_t / f_t,
                tolerance=0.5,
                kind="below",
                formula="ratio of the two rendered paraxial − marginal-zone focus shifts",
                source=SOURCE + "; Hecht, Optics §6.3.1",
            )
        )
    return records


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


add(
    Check(
        name="lens_system.spherical",
        area=AREA,
        quantity=(
            "plano-convex singlet, convex and flat side first: paraxial − marginal-zone best focus on "
            "renders, per RGB channel; convex side first the smaller"
        ),
        formula=(
            "vertex of the parabola S(z) = Σ E·r² fitted to renders at 4 planes vs −Σab/Σb² of the traced "
            "zone; ratio of the two rendered shifts"
        ),
        source=SOURCE + "; Hecht, Optics §6.3.1",
        tolerance=(
            "2 % (issue 9) per channel; vertex standard error (weighted fit, each plane's σ from the "
            "scatter of its eight octants) < 0.5 %; rendered convex-first / flat-first shift < 0.5"
        ),
        test=TEST,
        fn=spherical_aberration,
        quick=(
            "full run only: 24 renders at new sensor distances (a kernel each, ~16 s on 2 cores); "
            "--quick keeps the Seidel checks of the same singlet"
        ),
        full_only=True,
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
#: Samples per pixel per lens. The standard errors of the compared differences (octant scatter,
#: the three lines' renders sharing a seed) at 512 spp, seeds 1 and 2: singlet v_C − v_d 0.0007 mm
#: (its bound, a quarter of 2 % of 0.234 mm, is 0.0012 mm), v_F − v_d 0.0004 mm; achromat
#: v_F − v_C 0.0006 and 0.0004 mm (bound 0.0078 mm). 768 spp for the singlet keeps its σ near
#: half its bound (measured 0.0006 mm, seed 1); the achromat at 256 spp (0.0004 mm, seed 1).
CHROMA_SPP = {"plano_convex_50mm": 768, "achromat_100mm": 256}
#: Planes: from the first paraxial focus − margin to the last + margin (five, shared by the lines).
CHROMA_PLANES = 5
CHROMA_MARGIN_MM = 0.6
#: The issue's 2 %: each singlet bound is 2 % of the paraxial quantity compared (v_F − v_d, and
#: v_C − v_d). The achromat's rendered v_F − v_C is compared with its design residual (the traced
#: f/8 bundles, −0.094 mm) within 2 % of the longitudinal colour the achromat corrects, that of a
#: thin singlet of its focal length in its crown, f/V_d = 1.56 mm (Hecht §6.3.2): 0.031 mm, a
#: third of the residual itself (2 % of the residual, 0.0019 mm, is below what 256–1024 spp
#: resolve: σ ≈ 0.0004–0.0006 mm). The residual is the difference of the two elements' own
#: colour, ≈ f²φ/V ≈ +3.05 and −2.94 mm (thin lens), so the bound is 1 % of either.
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
    """Rendered RMS best focus (sensor distance, mm) per line and its standard error, each
    octant's linearised vertex term (8 per line, :func:`vertex_gradient` · the octant's S/Φ at
    the planes: the scatter over the octants of a difference of two lines' terms, / √8, is the
    standard error of the difference of their vertices, the correlation of the three renders,
    which share one seed, included), the traced foci, the paraxial image distances, the EFL and
    the pitch."""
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
    sigmas = {k: [] for k in CHROMA_LINES_NM}
    octants = {k: [] for k in CHROMA_LINES_NM}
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
            s_sum, phi, _s_sigma, ratio_sigma = second_moment_sum(img.sum(axis=2), pitch)
            sums[k].append(s_sum / phi)
            sigmas[k].append(ratio_sigma)
            s_g, f_g = octant_moments(img.sum(axis=2), pitch)
            octants[k].append(s_g / f_g)
    rendered, stderr, octant_terms = {}, {}, {}
    for k in CHROMA_LINES_NM:
        rendered[k], stderr[k] = parabola_vertex(planes, sums[k], sigmas[k])
        # each octant's S/Φ (planes × 8) through the fit's linearisation: its scatter over the
        # octants is the vertex's (√8 × its standard error)
        octant_terms[k] = vertex_gradient(planes, sums[k], sigmas[k]) @ np.array(octants[k])
    return rendered, stderr, octant_terms, traced, parax, cam.first_order.efl_mm, pitch


def longitudinal_colour(render, quick):
    """Singlet: rendered v_F − v_d and v_C − v_d each within 2 % of its paraxial value (the f/8
    bundles' spherical aberration shifts the three foci almost alike: the traced f/8 differences
    are within 0.34 % of the paraxial ones); achromat: rendered v_F − v_C against its traced f/8
    bundles (its residual with real rays: the paraxial residual plus spherochromatism) within 2 %
    of f/V_d, and under a tenth of f/V_d (a common focus). Every compared difference's standard
    error (octant scatter of the linearised vertices) is under a quarter of its bound."""
    from lenssim.optics import glass

    out = {name: chroma_foci(render, name, CHROMA_SPP[name]) for name in CHROMA_LENSES}

    def diff_se(terms, a: str, b: str) -> float:
        return float(np.std(terms[a] - terms[b], ddof=1)) / math.sqrt(len(terms[a]))

    for name, (r, e, _terms, t, p, _f, pitch) in out.items():
        for k in CHROMA_LINES_NM:
            say(
                f"{name} {k}: best focus rendered {r[k]:.4f} ± {e[k]:.4f} mm, "
                f"traced f/8 bundle {t[k]:.4f} mm, "
                f"paraxial {p[k]:.4f} mm (pitch {1000 * pitch:.1f} µm, {CHROMA_SPP[name]} spp)"
            )
    rendered, _se, terms, traced, parax, _f, _pitch = out["plano_convex_50mm"]
    records = []
    for k in ("F", "C"):
        value, expected = rendered[k] - rendered["d"], parax[k] - parax["d"]
        tol = CHROMA_REL * abs(expected)
        se = diff_se(terms, k, "d")
        say(
            f"singlet v_{k} − v_d rendered {value:+.4f} ± {se:.4f} mm, paraxial {expected:+.4f} mm "
            f"({100 * (value / expected - 1):+.2f} %), traced f/8 {traced[k] - traced['d']:+.4f} mm; "
            f"bound ± {tol:.4f} mm"
        )
        records += [
            compare(
                f"singlet v_{k} − v_d (rendered best focus vs paraxial; bound 2 % of it)",
                value,
                analytic=expected,
                tolerance=CHROMA_REL,
                unit="mm",
            ),
            compare(
                f"singlet: standard error of v_{k} − v_d (< 1/4 of its bound, {tol:.4f} mm)",
                se,
                tolerance=tol / 4,
                kind="below",
                unit="mm",
            ),
        ]
    r, _e, terms_a, t, p, f, _pitch = out["achromat_100mm"]
    v_d = glass.abbe_number(glass.material({"catalog": "Schott", "glass": "N-BK7"}))
    singlet_like = f / v_d
    tol_a = CHROMA_REL * singlet_like
    fc, fc_t = r["F"] - r["C"], t["F"] - t["C"]
    se_a = diff_se(terms_a, "F", "C")
    say(
        f"achromat v_F − v_C rendered {fc:+.4f} ± {se_a:.4f} mm, traced f/8 {fc_t:+.4f} mm "
        f"({100 * (fc / fc_t - 1):+.2f} %), paraxial {p['F'] - p['C']:+.4f} mm (the difference: "
        f"spherochromatism); f/V_d(N-BK7) at {f:.1f} mm {singlet_like:.4f} mm, bound ± {tol_a:.4f} mm; "
        f"singlet v_F − v_C rendered {rendered['F'] - rendered['C']:+.4f} mm, "
        f"paraxial {parax['F'] - parax['C']:+.4f} mm"
    )
    records += [
        compare(
            "achromat v_F − v_C (rendered vs its traced f/8 design residual; bound 2 % of f/V_d)",
            fc,
            analytic=fc_t,
            tolerance=tol_a,
            kind="abs",
            unit="mm",
        ),
        compare(
            f"achromat: standard error of v_F − v_C (< 1/4 of its bound, {tol_a:.4f} mm)",
            se_a,
            tolerance=tol_a / 4,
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
            "singlet: 2 % of each quantity compared, v_F − v_d and v_C − v_d (issue 9); achromat v_F − v_C "
            "against its traced f/8 design residual within 2 % of f/V_d (the colour it corrects; a third "
            "of the residual), and |v_F − v_C| < f/(10 V_d); standard errors of the compared "
            "differences (octant scatter) < bound / 4"
        ),
        test=TEST,
        fn=longitudinal_colour,
        quick=("full run only: 30 spectral renders at 10 sensor distances (~16 s on 2 cores)"),
        full_only=True,
    )
)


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

    ro = load_rayoptics()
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
        quick=("full run only: rayoptics traces 4 × 64² rays one by one (~5 s on 2 cores)"),
        full_only=True,
    )
)


# --------------------------------------------------------------------------------------------
# First-order data and third-order spherical aberration against rayoptics (no render)

#: Every lens file shipped in ``lenssim/lenses/`` (by name, as a scene names it), so that a lens
#: added there is checked too.
SHIPPED_LENSES = tuple(
    sorted(
        p.stem
        for p in (Path(__file__).resolve().parents[2] / "lenses").iterdir()
        if p.suffix in (".zmx", ".dat", ".yaml")
    )
)
#: The issue's bound for first-order data (0.05 %). Both codes trace the same paraxial equations in
#: float64; rayoptics puts an object "at infinity" at 1e10 mm (pupil positions move ~1e-6 mm).
FIRST_ORDER_REL = 5e-4
#: rayoptics' own test file, a Zemax lens nobody here wrote, read by both readers.
OUTSIDE_ZMX = "US00583336-2-scaled.zmx"


def _first_order_records(fo, o, keys) -> list:
    f = abs(o.efl_mm)
    pairs = {
        "efl_mm": (fo.efl_mm, o.efl_mm, abs(o.efl_mm)),
        "bfl_mm": (fo.bfl_mm, o.bfl_mm, abs(o.bfl_mm)),
        "entrance pupil position (÷ EFL)": (fo.entrance_pupil_position_mm, o.enp_dist_mm, f),
        "entrance pupil diameter": (fo.entrance_pupil_diameter_mm, o.enp_diameter_mm, o.enp_diameter_mm),
        "exit pupil position (÷ EFL)": (fo.exit_pupil_position_mm, o.exp_dist_mm, f),
        "exit pupil diameter": (fo.exit_pupil_diameter_mm, o.exp_diameter_mm, o.exp_diameter_mm),
    }
    out = []
    for k in keys:
        ours, theirs, scale = pairs[k]
        out.append(
            compare(
                f"{k}: (lenssim − rayoptics) / scale",
                (ours - theirs) / scale,
                analytic=0.0,
                tolerance=FIRST_ORDER_REL,
                kind="abs",
                formula="paraxial first-order data (lens_trace.first_order) vs rayoptics' parax_data.fod",
            )
        )
    return out


def first_order_vs_rayoptics(render, quick, *, lens_name):
    from lenssim.optics.prescription import load_lens

    ro = load_rayoptics()
    if lens_name == "outside-zmx":
        import rayoptics

        path = Path(rayoptics.__file__).parent / "zemax" / "tests" / OUTSIDE_ZMX
        if not path.exists():
            raise RuntimeError(f"rayoptics' {OUTSIDE_ZMX} is not installed ({path})")
        fo = lt.lens_camera(load_lens({"file": str(path)})).first_order
        o = ro.open_file_model(path).first_order()
        keys = ("efl_mm", "bfl_mm", "entrance pupil position (÷ EFL)")
    else:
        lens = load_lens(lens_name)
        fo = lt.lens_camera(lens).first_order
        o = ro.build_model(lens).first_order()
        keys = (
            "efl_mm",
            "bfl_mm",
            "entrance pupil position (÷ EFL)",
            "entrance pupil diameter",
            "exit pupil position (÷ EFL)",
            "exit pupil diameter",
        )
    records = _first_order_records(fo, o, keys)
    say(
        f"{lens_name}: EFL {fo.efl_mm:.4f} mm (rayoptics {o.efl_mm:.4f}); worst relative error "
        f"{max(abs(r.measured) for r in records):.2e}"
    )
    return records


for _name in (*SHIPPED_LENSES, "outside-zmx"):
    add(
        Check(
            name=f"lens_system.first-order[{_name}]",
            area=AREA,
            quantity=f"{_name}: EFL, BFL and pupils vs rayoptics"
            + (f" (rayoptics' own {OUTSIDE_ZMX}, read by both)" if _name == "outside-zmx" else ""),
            formula="paraxial trace (lens_trace.first_order) vs rayoptics' first-order data",
            source=SOURCE + "; rayoptics (M. J. Hayford)",
            tolerance="0.05 % (issue 9); both are float64 paraxial traces",
            test=TEST,
            fn=partial(first_order_vs_rayoptics, lens_name=_name),
        )
    )

#: The issue's bound for the third-order spherical aberration against rayoptics' Seidel S_I.
SEIDEL_REL = 0.10


def seidel_spherical(render, quick, *, orientation):
    """Plano-convex singlet at f/2.8: the h² term of the traced longitudinal aberration
    LA(h) = a h² + b h⁴ (least squares over h = 0.1 … 0.5 h_max), extrapolated to the marginal ray,
    equals the third-order LA = S_I/(2 n′ u′²) from rayoptics' Seidel sum (Welford, *Aberrations of
    Optical Systems*, §7.3; u′ = h_max/f), within 10 %."""
    ro = load_rayoptics()
    cam = lens_of(lens_scene(plano_convex(orientation), [], f_number=2.8))
    h_max = 0.5 * cam.first_order.entrance_pupil_diameter_mm
    hs = np.linspace(0.1, 0.5, 5) * h_max
    la = np.array([marginal_focus_shift_mm(cam, h) for h in hs])
    a, _b = np.linalg.lstsq(np.stack([hs**2, hs**4], axis=1), la, rcond=None)[0]
    third_traced = a * h_max**2
    s_i = float(ro.build_model(cam.prescription).seidel().loc["sum", "S-I"])
    u = h_max / cam.first_order.efl_mm
    third_seidel = s_i / (2.0 * u * u)
    say(
        f"{orientation}: LA third-order traced {third_traced:.4f} mm, from S_I {third_seidel:.4f} mm, "
        f"real marginal {marginal_focus_shift_mm(cam, h_max):.4f} mm"
    )
    return [
        compare(
            f"third-order LA ({orientation}) vs S_I/(2n′u′²)",
            third_traced,
            analytic=third_seidel,
            tolerance=SEIDEL_REL,
            unit="mm",
        )
    ]


for _o in SA_ORIENTATIONS:
    add(
        Check(
            name=f"lens_system.seidel[{_o}]",
            area=AREA,
            quantity=f"plano-convex singlet {_o}, f/2.8: third-order spherical aberration vs rayoptics' S_I",
            formula="h² term of the traced LA(h) vs S_I/(2 n′ u′²)",
            source=SOURCE + "; Welford, Aberrations of Optical Systems §7.3; rayoptics compute_third_order",
            tolerance="10 % (issue 9): the traced fit's h⁴ term and the Seidel sum differ at fifth order",
            test=TEST,
            fn=partial(seidel_spherical, orientation=_o),
        )
    )


# --------------------------------------------------------------------------------------------
# Far-point centroids, distortion, cat's eye, lateral colour, thin-lens consistency (crops)

W_PX, H_PX, SENSOR_MM = 720, 480, 36.0
PITCH_MM = SENSOR_MM / W_PX
#: A far point source of radius 0.5 m at 1 km: 5e-4 rad, half a pixel of 50 µm at f = 50 mm. Its
#: disc blurs the spot symmetrically and moves the centroid only by the curvature of the spot
#: centroid across 0.5 px (distortion: below 1e-3 px).
SOURCE_RADIUS_M = 0.5
#: At 8192 spp (a third per channel) a channel's centroid over a 16-px window scatters by
#: ≲ 0.03 px (two seeds), well inside CENTROID_PX.
CENTROID_SPP = 8192
#: The issue's bound for rendered spot centroids against the traced spot diagram.
CENTROID_PX = 0.1
CENTROID_FIELDS = (0.0, 0.45, 0.9)


def image_centroid(img: np.ndarray, u0: float = 0.0, v0: float = 0.0) -> tuple[float, float]:
    vs, us = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    s = img.sum()
    return float((img * us).sum() / s + u0), float((img * vs).sum() / s + v0)


def spot_px(cam, source_cam_m, wavelength_nm: float, grid: int = 301, w_px=W_PX, h_px=H_PX, pitch=PITCH_MM):
    """The exact spot diagram in pixels (u, v) for a source at a camera-frame position (m)."""
    x, y, z = (1000.0 * v for v in source_cam_m)
    sx, sy = lt.spot_diagram_mm(
        cam, (x, y, cam.entrance_pupil_z_mm - z), cam.indices_at(wavelength_nm), grid=grid
    )
    return (w_px - 1) / 2 - sx / pitch, (h_px - 1) / 2 - sy / pitch


def windowed_centroid(u, v, u0, v0, box):
    """Centroid of the spot's rays that land in the crop [u0 − ½, u0 + box − ½) × … (as rendered)."""
    keep = (u >= u0 - 0.5) & (u < u0 + box - 0.5) & (v >= v0 - 0.5) & (v < v0 + box - 0.5)
    return float(u[keep].mean()), float(v[keep].mean())


def far_point_centroid(render, quick, *, field):
    """Double Gauss at full aperture (f/2), focused at infinity: the rendered centroid of a far
    point, per colour channel (each channel's rays carry its stand-in wavelength), within 0.1 px
    of the centroid of the exact spot diagram (301² rays, every clear aperture)."""
    from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM

    angle = math.radians(field * 19.0)  # half the horizontal field is 19.8°
    src = [FAR_M * math.sin(angle), 0.0, FAR_M * math.cos(angle)]
    data = lens_scene(
        "double_gauss_50mm", [{"type": "sphere", "center": src, "radius": SOURCE_RADIUS_M, "emission": 1e3}]
    )
    cam = lens_of(data)
    spots = [spot_px(cam, src, wl) for wl in RGB_WAVELENGTHS_NM]
    u_c, v_c = float(spots[1][0].mean()), float(spots[1][1].mean())
    box = 16
    u0, v0 = int(round(u_c)) - box // 2, int(round(v_c)) - box // 2
    expected = [windowed_centroid(u, v, u0, v0, box) for u, v in spots]
    (img,), _ = render_crops(render, data, [(u0, v0, box, box)], CENTROID_SPP)
    records = []
    for ch, (eu, ev) in enumerate(expected):
        mu, mv = image_centroid(img[..., ch], u0, v0)
        err = math.hypot(mu - eu, mv - ev)
        say(
            f"field {field:.2f} ch {ch}: rendered ({mu:.3f}, {mv:.3f}) "
            f"traced ({eu:.3f}, {ev:.3f}) err {err:.3f} px"
        )
        records.append(
            compare(
                f"channel {ch} centroid offset from the traced spot's",
                err,
                tolerance=CENTROID_PX,
                kind="below",
                unit="px",
            )
        )
    return records


for _field in CENTROID_FIELDS:
    add(
        Check(
            name=f"lens_system.centroid[{_field}]",
            area=AREA,
            quantity=f"Double Gauss f/2: far-point centroid at {_field:.2f} of the half field, per channel",
            formula="centroid of the exact spot diagram (lens_trace.spot_diagram_mm, 301² rays) in the crop",
            source=SOURCE,
            tolerance="0.1 px (issue 9); centroid scatter ≲ 0.03 px at 8192 spp",
            test=TEST,
            fn=partial(far_point_centroid, field=_field),
        )
    )

#: Distortion: rendered centroids vs rayoptics' real chief ray, in percentage points of the image
#: height (the issue's 0.05 %). At f/11 coma is small, so a spot's centroid is its chief ray's
#: point to ≲ 0.002 %. The source is a disc of 3 px radius (a point much smaller than a pixel has a
#: pixel-quantised centroid): the oracle averages rayoptics' chief-ray heights r(θ) over the same
#: disc of directions (r(θ) interpolated quadratically from θ₀ and θ₀ ± α). The illumination
#: gradient across the disc moves the centroid by ≲ 0.01 px (cos⁴ over ±3 px).
DISTORTION_PERCENT = 0.05
DISTORTION_SOURCE_PX = 3.0
DISTORTION_ANGLES_DEG = (10.0, 20.0, 30.0)


def _rayoptics_chief_height_mm(cam, field_deg: float, wavelength_nm: float) -> float:
    """The real chief ray's height on the camera's sensor plane (aimed through the stop's centre)."""
    ro = load_rayoptics()
    oracle = ro.build_model(
        cam.prescription,
        wavelength_nm=wavelength_nm,
        field_deg=field_deg,
        image_distance_mm=cam.sensor_distance_mm,
    )
    return abs(oracle.chief_ray_image_height_mm(field_deg))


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


def wide_angle_distortion(render, quick):
    """Wide-angle 22 mm at f/11 focused at infinity: percent distortion of far sources at 10°, 20°
    and 30° (rendered centroids against the paraxial height f·tan θ) within 0.05 percentage points
    of rayoptics' real chief-ray distortion. (The pbrt-format lens has no dispersion: the three
    channels agree; their sum is measured.)"""
    load_rayoptics()  # before rendering: "not run" without rayoptics
    probe = lens_of(lens_scene("wide_angle_22mm", [], f_number=11.0))
    f = probe.first_order.efl_mm
    alpha = DISTORTION_SOURCE_PX * PITCH_MM / f
    objects = [
        {
            "type": "sphere",
            "center": [FAR_M * math.sin(math.radians(a)), 0.0, FAR_M * math.cos(math.radians(a))],
            "radius": FAR_M * math.sin(alpha),
            "emission": 10.0,
        }
        for a in DISTORTION_ANGLES_DEG
    ]
    data = lens_scene("wide_angle_22mm", objects, f_number=11.0)
    cam = lens_of(data)
    box = 16
    crops = []
    for a in DISTORTION_ANGLES_DEG:
        u = (W_PX - 1) / 2 + f * math.tan(math.radians(a)) / PITCH_MM
        crops.append((int(round(u)) - box // 2, int(round((H_PX - 1) / 2)) - box // 2, box, box))
    images, _ = render_crops(render, data, crops, 1024)
    records = []
    for a, (u0, v0, _, _), img in zip(DISTORTION_ANGLES_DEG, crops, images, strict=True):
        mu, _mv = image_centroid(img.sum(axis=2), u0, v0)
        r_parax = f * math.tan(math.radians(a)) / PITCH_MM
        rendered = 100.0 * ((mu - (W_PX - 1) / 2) - r_parax) / r_parax
        x_mm = _rayoptics_disc_centroid_mm(cam, math.radians(a), alpha, cam.reference_wavelength_nm)
        oracle = 100.0 * (x_mm / PITCH_MM - r_parax) / r_parax
        say(f"{a:4.0f}°: rendered {rendered:+.4f} %, rayoptics {oracle:+.4f} %")
        records.append(
            compare(
                f"distortion at {a:g}° (percentage points)",
                rendered,
                analytic=oracle,
                tolerance=DISTORTION_PERCENT,
                kind="abs",
                unit="%",
            )
        )
    return records


add(
    Check(
        name="lens_system.distortion",
        area=AREA,
        quantity="wide-angle 22 mm f/11: percent distortion at 10°, 20°, 30° vs rayoptics' real chief ray",
        formula="100 (u − cx − f tan θ/pitch)/(f tan θ/pitch); rayoptics chief ray averaged over the disc",
        source=SOURCE + "; rayoptics trace_chief_ray (aim_chief_ray)",
        tolerance="0.05 percentage points (issue 9); centroid noise ≲ 0.01 px at 1024 spp",
        test=TEST,
        fn=wide_angle_distortion,
    )
)

#: A very thin, weak lens against the thin_lens camera: blur RMS radius and total flux of a
#: defocused point within the issue's 2 %. Noise at 1024 spp over the 48² crop: ≲ 0.5 % in the
#: RMS radius and the flux (two seeds). Systematic differences: the 2 mm thick lens's principal
#: planes sit ≈ 1 mm behind its stop, 0.03 % of S; its spherical aberration (marginal focus
#: ≈ 0.16 mm short at f/32) against the 55 mm defocus of the 2 m point's image: ≲ 0.3 %.
THIN_REL = 0.02


def rms_radius_px(img: np.ndarray, cu: float, cv: float) -> float:
    vs, us = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    r2 = (us - cu) ** 2 + (vs - cv) ** 2
    return float(np.sqrt((img * r2).sum() / img.sum()))


def thin_lens_consistency(render, quick):
    """A biconvex n = 1.5 lens (R = ±400 mm, 2 mm thick, f ≈ 400 mm) with its stop at the lens, at
    f/32 focused at 4 m: a small sphere at 2 m blurs as through the thin_lens camera with the same
    EFL, f-number and focus (c = A·v·|1/S₁ − 1/S₂| ≈ 28 px), and delivers the same flux."""
    surfaces = [
        {"radius_mm": 0.0, "thickness_mm": 0.0, "semi_diameter_mm": 30.0, "stop": True},
        {"radius_mm": 400.0, "thickness_mm": 2.0, "material": 1.5, "semi_diameter_mm": 30.0},
        {"radius_mm": -400.0, "semi_diameter_mm": 30.0},
    ]
    source = [{"type": "sphere", "center": [0.0, 0.0, 2.0], "radius": 0.001, "emission": 1e4}]
    lens_data = lens_scene({"surfaces": surfaces}, source, f_number=32.0, focus_distance_m=4.0)
    cam = lens_of(lens_data)
    thin_data = lens_scene("x", source)
    thin_data["camera"] = {
        "model": "thin_lens",
        "focal_length_mm": cam.first_order.efl_mm,
        "f_number": cam.first_order.f_number,
        "focus_distance_m": 4.0,
        "sensor": {"width_mm": SENSOR_MM, "resolution": [W_PX, H_PX]},
        "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
    }
    box = 48
    crop = [((W_PX - box) // 2, (H_PX - box) // 2, box, box)]
    c = (W_PX - 1) / 2 - crop[0][0], (H_PX - 1) / 2 - crop[0][1]
    (lens_img,), _ = render_crops(render, lens_data, crop, 1024)
    (thin_img,), _ = render_crops(render, thin_data, crop, 1024)
    lens_g, thin_g = lens_img.sum(axis=2), thin_img.sum(axis=2)
    r_lens, r_thin = rms_radius_px(lens_g, *c), rms_radius_px(thin_g, *c)
    flux_lens, flux_thin = float(lens_g.sum()), float(thin_g.sum())
    say(
        f"EFL {cam.first_order.efl_mm:.3f} mm, f/{cam.first_order.f_number:.3f}: blur RMS radius "
        f"{r_lens:.3f} px vs thin lens {r_thin:.3f} px; flux ratio {flux_lens / flux_thin:.4f}"
    )
    return [
        compare(
            "blur RMS radius, lens_system vs thin_lens",
            r_lens,
            analytic=r_thin,
            tolerance=THIN_REL,
            unit="px",
        ),
        compare("flux, lens_system vs thin_lens", flux_lens, analytic=flux_thin, tolerance=THIN_REL),
    ]


add(
    Check(
        name="lens_system.thin-lens",
        area=AREA,
        quantity="a thin weak biconvex lens (f ≈ 400 mm, f/32) vs the thin_lens camera: blur and flux",
        formula="c = A·v·|1/S₁ − 1/S₂| (the thin_lens camera renders it); same EFL, f-number, focus",
        source=SOURCE + "; docs/physics.md (Thin lens)",
        tolerance="2 % (issue 9); noise ≲ 0.5 % at 1024 spp; thickness and spherical aberration ≲ 0.3 %",
        test=TEST,
        fn=thin_lens_consistency,
    )
)


def axis_ratio(img: np.ndarray) -> float:
    """√(λ_min/λ_max) of the image's second-moment matrix: 1 for a round spot."""
    vs, us = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    s = img.sum()
    mu, mv = (img * us).sum() / s, (img * vs).sum() / s
    cuu = (img * (us - mu) ** 2).sum() / s
    cvv = (img * (vs - mv) ** 2).sum() / s
    cuv = (img * (us - mu) * (vs - mv)).sum() / s
    ev = np.linalg.eigvalsh(np.array([[cuu, cuv], [cuv, cvv]]))
    return float(math.sqrt(ev[0] / ev[1]))


#: Cat's eye: the traced spot of a far point at 17° through the Double Gauss focused at 1 m has an
#: axis ratio 0.63 at f/2 (its barrel clips the oblique beam) and 0.97 at f/5.6. The rendered
#: ratios must show it (< 0.75, > 0.93) and agree with the trace within 0.05 (the 1 px source disc
#: and pixel sampling round the spot slightly).
CATS_EYE_TOL = 0.05


def cats_eye(render, quick):
    """Defocused far point near the frame's edge (17°), Double Gauss focused at 1 m: elongated
    across the radius at f/2 (cat's eye), round at f/5.6."""
    a = math.radians(17.0)
    src = [FAR_M * math.sin(a), 0.0, FAR_M * math.cos(a)]
    obj = [{"type": "sphere", "center": src, "radius": FAR_M * 1e-3, "emission": 1e3}]
    records = []
    for n_stop in (None, 5.6):
        extra = {"focus_distance_m": 1.0} | ({"f_number": n_stop} if n_stop else {})
        data = lens_scene("double_gauss_50mm", obj, **extra)
        cam = lens_of(data)
        x, y, z = (1000.0 * v for v in src)
        sx, sy = lt.spot_diagram_mm(cam, (x, y, cam.entrance_pupil_z_mm - z), grid=151)
        ev = np.linalg.eigvalsh(np.cov(np.stack([sx, sy])))
        traced = float(np.sqrt(ev[0] / ev[1]))
        u = (W_PX - 1) / 2 - float(sx.mean()) / PITCH_MM
        box = 48
        crop = (int(round(u)) - box // 2, (H_PX - box) // 2, box, box)
        (img,), _ = render_crops(render, data, [crop], 1024)
        rendered = axis_ratio(img.sum(axis=2))
        label = f"f/{cam.first_order.f_number:.2f}"
        say(f"{label}: axis ratio rendered {rendered:.3f}, traced {traced:.3f}")
        records.append(
            compare(
                f"{label}: spot axis ratio vs the traced spot's",
                rendered,
                analytic=traced,
                tolerance=CATS_EYE_TOL,
                kind="abs",
            )
        )
        if n_stop is None:
            records.append(
                compare(
                    "full aperture: a cat's eye (axis ratio < 0.75)", rendered, tolerance=0.75, kind="below"
                )
            )
        else:
            records.append(
                compare("f/5.6: round (axis ratio > 0.93)", rendered, tolerance=0.93, kind="above")
            )
    return records


add(
    Check(
        name="lens_system.cats-eye",
        area=AREA,
        quantity="Double Gauss focused at 1 m, far point at 17°: cat's-eye bokeh at f/2, round at f/5.6",
        formula="√(λ_min/λ_max) of the spot's second-moment matrix vs the traced spot diagram's",
        source=SOURCE,
        tolerance="0.05 of the axis ratio (source disc, pixels); < 0.75 at f/2, > 0.93 at f/5.6",
        test=TEST,
        fn=cats_eye,
    )
)

#: Lateral colour: the F − C centroid separation of an off-axis far point against the trace, within
#: the issue's 0.15 px (10 µm pixels, so 1.5 µm). The source is a disc of 3 px radius; the
#: narrow-band renders' F − C shift scatters by ≈ 0.04 px at 8192 spp (seeds 1–3: −0.304, −0.330,
#: −0.247 px).
LATERAL_COLOUR_PX = 0.15


def narrow_band(wavelength_nm: float, half_nm: float = 3.0) -> dict:
    return {"spectrum": _band_spectrum([wavelength_nm], half_nm), "scale": 2e5}


def lateral_colour(render, quick):
    """Double Gauss at f/2, a far point at 15° rendered twice (spectral variant) as a narrow F band
    and as a narrow C band: the shift between the two centroids matches the difference of the
    traced spot diagrams' centroids within 0.15 px (10 µm pixels)."""
    w_px, h_px = 3600, 2400
    pitch = SENSOR_MM / w_px
    a = math.radians(15.0)
    src = [FAR_M * math.sin(a), 0.0, FAR_M * math.cos(a)]
    centroids = {}
    for name, wl in (("F", lt.WAVELENGTH_F_NM), ("C", lt.WAVELENGTH_C_NM)):
        obj = [{"type": "sphere", "center": src, "radius": FAR_M * 6e-4, "emission": narrow_band(wl)}]
        data = lens_scene("double_gauss_50mm", obj, resolution=(w_px, h_px))
        cam = lens_of(data)
        x, y, z = (1000.0 * v for v in src)
        sx, sy = lt.spot_diagram_mm(cam, (x, y, cam.entrance_pupil_z_mm - z), cam.indices_at(wl), grid=301)
        u_t = (w_px - 1) / 2 - float(sx.mean()) / pitch
        if "u0" not in centroids:
            centroids["u0"] = int(round(u_t)) - 24
        u0, v0, box = centroids["u0"], h_px // 2 - 24, 48
        (img,), _ = render_crops(render, data, [(u0, v0, box, box)], 8192, variant=VARIANT_SPECTRAL)
        mu, _mv = image_centroid(img.sum(axis=2), u0, v0)
        keep = (np.abs(((w_px - 1) / 2 - sx / pitch) - (u0 + box / 2 - 0.5)) < box / 2) & (
            np.abs(sy / pitch) < box / 2
        )
        centroids[name] = (mu, (w_px - 1) / 2 - float(sx[keep].mean()) / pitch)
    rendered = centroids["F"][0] - centroids["C"][0]
    traced = centroids["F"][1] - centroids["C"][1]
    say(f"F − C centroid shift at 15°: rendered {rendered:+.3f} px, traced {traced:+.3f} px (10 µm pixels)")
    return [
        compare(
            "F − C centroid shift at 15°",
            rendered,
            analytic=traced,
            tolerance=LATERAL_COLOUR_PX,
            kind="abs",
            unit="px",
        )
    ]


add(
    Check(
        name="lens_system.lateral-colour",
        area=AREA,
        quantity="Double Gauss f/2, far point at 15°: F − C centroid shift (spectral, narrow bands)",
        formula="difference of the traced F and C spot diagrams' centroids (in the crop)",
        source=SOURCE,
        tolerance="0.15 px of 10 µm (issue 9); scatter ≈ 0.04 px at 8192 spp",
        test=TEST,
        fn=lateral_colour,
        quick=(
            "full run only: two 8192-spp spectral crops (~9 s on 2 cores); "
            "--quick keeps the per-channel centroids"
        ),
        full_only=True,
    )
)
