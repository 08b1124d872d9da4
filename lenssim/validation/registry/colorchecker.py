"""Colour through the whole sensor chain: a rendered ColorChecker against CIE colorimetry.

Rendered (``llvm_ad_spectral``): colour-science's 24 "ColorChecker N Ohta" spectral reflectances
ρ_i(λ) as Lambertian 40 mm squares on a 46 mm grid (6 × 4, facing the camera, on a dark board),
lit along the optical axis by a D65 directional light of irradiance E(λ) = π·L₀(λ), L₀ = D65
normalised to 0.5 W·m⁻²·sr⁻¹·nm⁻¹ at 560 nm (about a sunlit chart). The film's channels are the
Nikon 5100 (NPL) quantum-efficiency curves × λ; then the whole chain: electrons, RGGB mosaic,
EMVA 1288 noise (seeded), black level, white balance from the D65 white on the mosaic, Menon 2007, the
white-point preserving ColorChecker matrix to XYZ (Finlayson 1997, the default; the design notes
below were measured with the unconstrained Cheung 2004 fit used before). Each patch's centre
(60 × 60 px of its 70 × 70) is averaged.

Expected: a Lambertian patch under a light at normal incidence has radiance ρ_i(λ)·E(λ)/π =
ρ_i(λ)·L₀(λ) exactly (as it would under a constant environment L₀), so the reference is each
patch's XYZ under D65, CIE 1931 2°, from colour-science (ASTM E308, perfect white Y = 1;
:func:`~lenssim.pipeline.colour_correction.colorchecker_reference`), and the score is CIE ΔE2000
(Sharma, Wu & Dalal 2005) with the perfect diffuser as CIELAB white.

Exposure scale, derived, not fitted: the chain's XYZ are white-balanced camera DN through a matrix
fitted with the perfect white at (1, 1, 1), so they are divided by the green DN of a perfect white
diffuser, K·μ_e with μ_e = t·p²/(hc)·∫ π·sin²α·L₀(λ)·η_G(λ)·λ dλ
(:func:`~lenssim.pipeline.electrons.electrons_from_spectral_irradiance` of
:func:`~lenssim.optics.analytic.on_axis_irradiance`). The other honest choice, scaling the measured
white patch's Y to its reference Y, is printed beside it with the ratio of the two scales
(1.004: the 3 × 3 fit itself reads the white patch 0.5 % dark).

Geometry: a 200 mm lens at f/8 sees the chart 11.7 m away on a 480 × 320 crop of 10 µm pixels, so
no averaged pixel is more than 0.8° off axis and the uncorrected natural vignetting there
(:func:`~lenssim.pipeline.flatfield.relative_illumination`) is below 0.1 % (printed; asserted
below 0.5 %). The white patch collects ≈ 38 400 e⁻ in green at 1/2000 s, 38 % of the 100 000 e⁻
full well of a 10 µm pixel (printed; asserted below half).

Why this design: the tightest limit is the neutral patches', where the fit alone already reaches
0.76 of the 1.0 allowed (Cheung 2004; 0.63 with Finlayson 1997), and a 0.1 % error in one
channel moves a neutral's ΔE2000 by up to 0.17.
Two noises must therefore stay near 0.03 % per channel and patch: the sensor's shot noise (hence
large pixels, large windows: 900 red sites at ≈ 22 000 e⁻) and the Monte Carlo noise of the
spectral render, whose wavelength sampling is the main part. The directional light removes the
variance of sampling the lighting (under a constant D65 environment, same render, the neutral
maximum is 1.15), and the test uses Mitsuba's ``multijitter`` sampler through
:func:`lenssim.scene.to_mitsuba.sensor_dict` (lenssim renders with ``independent``, 2–5 × noisier
per pixel at equal cost, measured at 16–64 spp; with it the neutral maximum ranged 0.74–0.92 over
seeds 1–6); the chain then runs on the image as :func:`lenssim.rendering.renderer.render` runs
it. Over seeds 1–10 with ``multijitter`` the neutral maximum ranged 0.73–0.85 with noise,
0.72–0.80 without.

Tolerances: the issue's (#4 §3 "Colour"), mean ΔE2000 ≤ 2.0, max ≤ 5.0, every neutral ≤ 1.0, for
the chain with noise and (same render) without. Baseline, the fit with no rendering
(Finlayson 1997): mean 0.88, max 3.32 (cyan), neutral max 0.63 (Cheung 2004: 0.99, 2.77, 0.76).
Measured (seed 7, 42 spp; 2 cores, render 0.8–2.2 s): noise on mean 0.88, max 3.29, neutral max
0.58; noise off 0.88, 3.30, 0.63. The render and the sensor move no patch more than 0.11 from the
fit's own colours.

Any illuminant (issue #7 §4): the same chart lit by A, D50, FL2 and D65, white-balanced for its
illuminant; the chain adapts the output from the illuminant's white to sRGB's D65 (Bradford). The
white patch is neutral in CIELAB against D65 (|a*|, |b*| ≤ 1), and the chart under A is within
mean ΔE2000 2.5 of its XYZ under A adapted to D65 by colour-science's own Bradford transform.
Measured (seed 7): white patch a*, b* = A (0.11, 0.17), D50 (0.02, 0.30), FL2 (−0.20, 0.51),
D65 (−0.10, 0.37); without the adaptation A (23.9, 60.0), D50 (2.3, 17.2), FL2 (6.7, 28.9).
Chart under A: mean 0.97, max 3.22, neutral max 0.43; without adaptation mean 19.4.
"""

from __future__ import annotations

import copy
from functools import partial

import numpy as np

from lenssim.optics import analytic
from lenssim.pipeline import chain
from lenssim.pipeline.colour_correction import (
    NEUTRAL_PATCHES,
    SRGB_WHITE_XY,
    colorchecker_reference,
    delta_e2000_from_xyz,
    fit_colorchecker_matrix,
    illuminant_sd,
    quantum_efficiency_curves,
    whitepoint_xy,
)
from lenssim.pipeline.electrons import electrons_from_spectral_irradiance
from lenssim.pipeline.flatfield import relative_illumination
from lenssim.pipeline.spectra import WHITE_PATCH, white_xyz
from lenssim.scene.loader import scene_from_data
from lenssim.validation.registry import Check, add, compare, say
from lenssim.validation.registry._cache import PerRender

TEST = "tests/physics/test_colorchecker.py"
AREA = "Colour"
SOURCE = "colour-science (ASTM E308, CIE 1931 2°); Sharma, Wu & Dalal 2005 (ΔE2000); Finlayson 1997"
ILLUMINANTS = ("A", "D50", "FL2", "D65")

#: The issue's limits (#4 §3 "Colour"), CIE ΔE2000.
MEAN_LIMIT, MAX_LIMIT, NEUTRAL_LIMIT = 2.0, 5.0, 1.0
#: Largest uncorrected fall-off of the relative illumination over the averaged pixels.
MAX_FALLOFF = 0.005
#: "Well below saturation": the brightest patch's electrons, as a fraction of the full well.
MAX_WELL_FRACTION = 0.5

VARIANT = "llvm_ad_spectral"
CAMERA = "Nikon 5100 (NPL)"
ILLUMINANT = "D65"
WHITE = WHITE_PATCH  # white 9.5, the brightest patch
L0_AT_560NM = 0.5  # W·m⁻²·sr⁻¹·nm⁻¹: the perfect white's radiance under the light
W, H = 480, 320
PIXEL_PITCH_UM = 10.0
QUANTUM_EFFICIENCY = 0.6
FOCAL_LENGTH_MM, F_NUMBER = 200.0, 8.0
EXPOSURE_S = 1 / 2000
PATCH_M, CELL_M = 0.040, 0.046  # patch side and grid pitch
WINDOW_PX = 60  # side of the averaged square; the patch is ≈ 70 px, Menon's fringes ≤ 4 px
SPP, SEED = 42, 7  # multijitter takes m·n samples, m and n within 1: 6 × 7
SAMPLER = "multijitter"


def chart_distance_m() -> float:
    """Object distance at which the 6-cell grid spans the sensor's width."""
    magnification = W * PIXEL_PITCH_UM * 1e-3 / (6 * CELL_M * 1e3)
    return FOCAL_LENGTH_MM * (1 + 1 / magnification) / 1e3


def patch_centres_m() -> np.ndarray:
    """World centres (24 × 3), in chart order, row by row from the top left (dark skin)."""
    z = chart_distance_m()
    return np.array([[(c - 2.5) * CELL_M, (r - 1.5) * CELL_M, z] for r in range(4) for c in range(6)])


def chart_scene(noise: bool = True, illuminant: str = ILLUMINANT) -> dict:
    z = chart_distance_m()
    board = {
        "type": "rectangle",
        "center": [0.0, 0.0, z + 0.002],
        "size": [0.4, 0.3],
        "normal": [0, 0, -1],
        "reflectance": 0.03,
    }
    patches = [
        {
            "type": "rectangle",
            "center": centre.tolist(),
            "size": [PATCH_M, PATCH_M],
            "normal": [0, 0, -1],
            "reflectance": {"colorchecker": i},
        }
        for i, centre in enumerate(patch_centres_m())
    ]
    return {
        "name": "colorchecker_test",
        "render": {"spp": SPP, "seed": SEED, "integrator": "direct", "variant": "spectral"},
        "camera": {
            "model": "thin_lens",
            "exposure_s": EXPOSURE_S,
            "sensor": {
                "width_mm": W * PIXEL_PITCH_UM * 1e-3,
                "resolution": [W, H],
                "cfa": "RGGB",
                "sensitivities": CAMERA,
                "quantum_efficiency": QUANTUM_EFFICIENCY,
                "full_well_e": 100000.0,
                "read_noise_e": 3.0,
                "dark_current_e_per_s": 1.0,
                "gain_dn_per_e": 0.16,  # the full well fits the 14-bit ADC
                "adc_bits": 14,
                "black_level_dn": 64.0,
                "noise": noise,
            },
            "focal_length_mm": FOCAL_LENGTH_MM,
            "f_number": F_NUMBER,
            "focus_distance_m": z,
        },
        "objects": [board, *patches],
        "lights": [
            {
                "type": "directional",
                "direction": [0.0, 0.0, 1.0],
                "irradiance": {"illuminant": illuminant, "scale": np.pi * L0_AT_560NM},
            }
        ],
        "pipeline": {
            "demosaic": "menon2007",
            "white_balance": {"method": "illuminant", "illuminant": illuminant},
            "color_correction": "colorchecker",
        },
    }


def project_px(geom, points_m: np.ndarray) -> np.ndarray:
    """Pixel (u, v) of world points along their chief rays (through the lens centre)."""
    cam = points_m @ geom.R.T + geom.t
    uvw = cam @ geom.K.T
    return uvw[:, :2] / uvw[:, 2:]


def patch_means(img: np.ndarray, centres_uv: np.ndarray) -> np.ndarray:
    """Per-channel mean over the WINDOW_PX × WINDOW_PX pixels centred on each patch."""
    out = []
    for u, v in centres_uv:
        u0, v0 = round(u - (WINDOW_PX - 1) / 2), round(v - (WINDOW_PX - 1) / 2)
        out.append(img[v0 : v0 + WINDOW_PX, u0 : u0 + WINDOW_PX].reshape(-1, img.shape[-1]).mean(0))
    return np.array(out)


def white_green_electrons(geom, camera, illuminant: str = ILLUMINANT) -> float:
    """Green photoelectrons of a perfect white on axis: t·p²/(hc)·∫ π·sin²α·L₀·η_G·λ dλ."""
    wl = np.arange(380.0, 780.0 + 0.25, 0.5)  # the Nikon curves' range, finer than their 5 nm
    sd = illuminant_sd(illuminant)
    radiance = np.interp(wl, sd.wavelengths, sd.values) / sd[560.0] * L0_AT_560NM
    irradiance = analytic.on_axis_irradiance(radiance, geom.aperture_radius_mm, geom.image_distance_mm)
    eta = quantum_efficiency_curves(CAMERA, wl, camera.sensor.quantum_efficiency)
    return float(
        electrons_from_spectral_irradiance(
            irradiance, wl, camera.exposure_s, geom.pixel_pitch_mm[0] * 1e3, eta[:, 1]
        )
    )


def summary(de: np.ndarray) -> str:
    return (
        f"mean {de.mean():.2f}, max {de.max():.2f} (patch {int(de.argmax())}), "
        f"neutral max {de[NEUTRAL_PATCHES].max():.2f}"
    )


# --- any illuminant: the output is adapted to sRGB's D65 white ----------------------------------

#: The issue's limits (#7 §4): the white patch neutral, |a*| and |b*| ≤ 1 in CIELAB against D65
#: (about one just-noticeable difference), and the chart under A within mean ΔE2000 2.5 of its
#: colours adapted to D65.
NEUTRAL_AB_LIMIT = 1.0
MEAN_LIMIT_ADAPTED = 2.5
#: The render and the sensor move the white patch's a*, b* from the fit's own prediction by less
#: than this: 3σ of the seed-to-seed spread of the noisiest illuminant, FL2 (its peaked spectrum
#: makes the wavelength sampling noisier): over seeds 1–3 and 7–11 its b* had mean 0.28 (the
#: prediction 0.26: no bias) and σ = 0.13, its a* σ = 0.06; A, D50 and D65 σ ≤ 0.05 (5 seeds).
RENDER_AB_TOL = 0.4


def _lab_d65(xyz: np.ndarray) -> np.ndarray:
    """CIELAB against sRGB's D65 white (the output's white), perfect white Y = 1."""
    import colour

    return colour.XYZ_to_Lab(xyz, np.asarray(SRGB_WHITE_XY))


def _output_xyz(srgb_linear: np.ndarray) -> np.ndarray:
    """The output's XYZ (D65 white) from linear sRGB: IEC 61966-2-1's matrix."""
    import colour

    return srgb_linear @ np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ).T


def _adapted_to_d65(xyz: np.ndarray, illuminant: str) -> np.ndarray:
    """The oracle: colour-science's own Bradford von Kries adaptation to sRGB's white."""
    import colour

    return colour.chromatic_adaptation(
        xyz,
        white_xyz(illuminant),
        colour.xy_to_XYZ(np.asarray(SRGB_WHITE_XY)),
        method="Von Kries",
        transform="Bradford",
    )


_RENDERS = PerRender()  # keyed by the render callable itself (see _cache)


def rendered_chart(render, illuminant: str = ILLUMINANT):
    """(scene data, render, geometry) of the chart under ``illuminant``, rendered once per
    ``render`` callable (the checks of this module share it)."""
    key = (render, illuminant)
    if key in _RENDERS:
        return _RENDERS[key]
    from lenssim.rendering.renderer import set_variant
    from lenssim.scene import to_mitsuba

    data = chart_scene(noise=True, illuminant=illuminant)
    loaded = scene_from_data(data)
    geom = loaded.geometry()
    # The lenssim camera with its spectral film, as the renderer builds it, but stratified samples.
    set_variant(VARIANT)
    film_curves = chain.film_channel_curves(CAMERA, QUANTUM_EFFICIENCY)
    sensor = to_mitsuba.sensor_dict(geom, loaded, SPP, film_curves)
    sensor["sampler"] = {"type": SAMPLER, "sample_count": SPP, "seed": SEED}
    res = render(data, variant_override=VARIANT, sensor=sensor)
    if not res.spectral_film:
        raise RuntimeError("the film must be the camera's spectral sensitivities")
    _RENDERS[key] = (data, res, geom)
    return _RENDERS[key]


def delta_e2000_chart(render, quick):
    data, res, geom = rendered_chart(render, ILLUMINANT)
    camera = scene_from_data(data).scene.camera
    uv = project_px(geom, patch_centres_m())
    records = []

    # The windows lie inside the patches, clear of their edges and of the demosaicing fringes.
    patch_px = PATCH_M / chart_distance_m() * geom.image_distance_mm / geom.pixel_pitch_mm[0]
    falloff = 1 - patch_means(relative_illumination(geom, step_px=16)[..., None], uv).min()
    say(
        f"\nchart at {chart_distance_m():.2f} m, patch {patch_px:.1f} px, window {WINDOW_PX} px; "
        f"relative illumination ≥ 1 − {falloff:.1e} over the windows; "
        f"render {res.render_seconds:.2f} s ({SPP} spp, {SAMPLER})"
    )

    ref = colorchecker_reference(ILLUMINANT)
    fit = fit_colorchecker_matrix(CAMERA, ILLUMINANT)
    white_dn = camera.sensor.gain * white_green_electrons(geom, camera)
    figures = {}
    for noise in (True, False):
        scene = copy.deepcopy(data)
        scene["camera"]["sensor"]["noise"] = noise
        out = chain.run(res.image, scene_from_data(scene), geom, spectral_film=True)
        if noise:
            # Exposure: the brightest patch is well below saturation, and so is every pixel.
            electrons = patch_means(out.electrons, uv)
            full_well = camera.sensor.full_well_e
            say(
                f"white 9.5 collects (R, G, B) = {np.round(electrons[WHITE]).tolist()} e⁻, "
                f"{electrons.max() / full_well:.1%} of the {full_well:.0f} e⁻ well; a perfect white "
                f"{white_dn / camera.sensor.gain:.0f} e⁻ in G (analytic)"
            )
            well = (electrons.max() / full_well, out.electrons.max() / full_well)
            adc = out.raw_dn.max() / (2**camera.sensor.adc_bits - 1)
        xyz_dn = patch_means(out.xyz, uv)
        de = delta_e2000_from_xyz(xyz_dn / white_dn, ref.xyz, ILLUMINANT)
        white_scale = ref.xyz[WHITE, 1] / xyz_dn[WHITE, 1]
        de_white = delta_e2000_from_xyz(xyz_dn * white_scale, ref.xyz, ILLUMINANT)
        added = delta_e2000_from_xyz(xyz_dn / white_dn, fit.xyz_fitted, ILLUMINANT)
        label = "noise on " if noise else "noise off"
        say(
            f"{label}: ΔE2000 {summary(de)}; white-patch Y scale: {summary(de_white)} "
            f"(scale ratio {white_scale * white_dn:.4f}); ΔE2000 to the fit's own colours ≤ {added.max():.2f}"
        )
        figures[label] = de
    say(f"baseline : ΔE2000 {summary(fit.delta_e2000)} (the 3 × 3 fit, no render)")
    say("patch                    on    off   baseline")
    for i, name in enumerate(ref.names):
        say(
            f"{i:2d} {name:21s} {figures['noise on '][i]:.2f}  {figures['noise off'][i]:.2f}  "
            f"{fit.delta_e2000[i]:.2f}"
        )
    for label, de in figures.items():
        records += [
            compare(f"mean ΔE2000, {label.strip()}", de.mean(), tolerance=MEAN_LIMIT + 1e-12, kind="below"),
            compare(f"max ΔE2000, {label.strip()}", de.max(), tolerance=MAX_LIMIT + 1e-12, kind="below"),
            compare(
                f"neutral max ΔE2000, {label.strip()}",
                de[NEUTRAL_PATCHES].max(),
                tolerance=NEUTRAL_LIMIT + 1e-12,
                kind="below",
            ),
        ]
    records += [
        compare(
            "window inside the patch (window + 8 px ≤ patch)",
            WINDOW_PX + 8,
            tolerance=patch_px + 1e-9,
            kind="below",
            unit="px",
        ),
        compare("uncorrected fall-off over the windows", falloff, tolerance=MAX_FALLOFF, kind="below"),
        compare(
            "brightest patch, fraction of the full well", well[0], tolerance=MAX_WELL_FRACTION, kind="below"
        ),
        compare("brightest pixel, fraction of the full well", well[1], tolerance=1.0, kind="below"),
        compare("brightest DN, fraction of the ADC range", adc, tolerance=1.0, kind="below"),
    ]
    return records


def _chart_output(render, illuminant):
    """The chain's output on the rendered chart: per-patch linear sRGB, old-path XYZ, and the
    exposure records (well below saturation, nothing clipped)."""
    data, res, geom = rendered_chart(render, illuminant)
    loaded = scene_from_data(data)
    camera = loaded.scene.camera
    out = chain.run(res.image, loaded, geom, spectral_film=True)
    uv = project_px(geom, patch_centres_m())
    electrons = patch_means(out.electrons, uv)
    sat = out.info["saturation"]
    records = [
        compare(
            "brightest patch, fraction of the full well",
            electrons.max() / camera.sensor.full_well_e,
            tolerance=MAX_WELL_FRACTION,
            kind="below",
        ),
        compare(
            "clipped pixels", sat["full_well_px"] + sat["adc_max_px"], analytic=0, tolerance=0.5, kind="abs"
        ),
    ]
    # The exposure scale, derived (see the module notes): the green DN of a perfect white.
    white_dn = camera.sensor.gain * white_green_electrons(geom, camera, illuminant)
    return out, patch_means(out.srgb_linear, uv) / white_dn, patch_means(out.xyz, uv) / white_dn, records


def white_patch_neutral(render, quick, *, illuminant):
    """White-balanced for its illuminant and adapted (Bradford) to D65, the white patch reads
    |a*|, |b*| ≤ 1. Expected without rendering: the fit's own white-patch colour through the same
    adaptation (printed); the reference patch itself is not perfectly flat (printed too)."""
    out, srgb, xyz_unadapted, records = _chart_output(render, illuminant)
    record = out.info["chromatic_adaptation"]
    expected_transform = "none" if illuminant == "D65" else "Bradford"
    white_err = float(
        np.abs(np.asarray(record["from_white_xy"]) - np.asarray(whitepoint_xy(illuminant))).max()
    )
    measured = _lab_d65(_output_xyz(srgb[WHITE]))
    fit = fit_colorchecker_matrix(CAMERA, illuminant)
    predicted = _lab_d65(_adapted_to_d65(fit.xyz_fitted[WHITE], illuminant))
    reference = _lab_d65(_adapted_to_d65(colorchecker_reference(illuminant).xyz[WHITE], illuminant))
    say(
        f"\n{illuminant}: white patch L*a*b* {np.round(measured, 3).tolist()}; fit alone "
        f"{np.round(predicted, 3).tolist()}; reference adapted {np.round(reference, 3).tolist()}"
    )
    before = _lab_d65(xyz_unadapted[WHITE])  # the old path: XYZ under the illuminant shown as D65
    say(f"{illuminant}: without adaptation a*, b* = {np.round(before[1:], 2).tolist()}")
    records += [
        compare(
            f"white patch a* under {illuminant}",
            measured[1],
            analytic=0.0,
            tolerance=NEUTRAL_AB_LIMIT + 1e-12,
            kind="abs",
        ),
        compare(
            f"white patch b* under {illuminant}",
            measured[2],
            analytic=0.0,
            tolerance=NEUTRAL_AB_LIMIT + 1e-12,
            kind="abs",
        ),
        compare(
            "a* vs the fit's own prediction",
            measured[1],
            analytic=predicted[1],
            tolerance=RENDER_AB_TOL + 1e-12,
            kind="abs",
        ),
        compare(
            "b* vs the fit's own prediction",
            measured[2],
            analytic=predicted[2],
            tolerance=RENDER_AB_TOL + 1e-12,
            kind="abs",
        ),
        compare(
            f"adaptation recorded as {expected_transform} to sRGB's white",
            float(record["transform"] == expected_transform and record["to_white_xy"] == list(SRGB_WHITE_XY)),
            tolerance=0.5,
            kind="above",
        ),
        compare(
            "recorded source white xy",
            white_err,
            tolerance=(1e-6 if illuminant != "D65" else 1e-4) + 1e-12,
            kind="below",
        ),
    ]
    if illuminant != "D65":  # the check can fail: without the adaptation it does
        records.append(
            compare(
                "max |a*|, |b*| without the adaptation (must exceed 1)",
                np.abs(before[1:]).max(),
                tolerance=NEUTRAL_AB_LIMIT,
                kind="above",
            )
        )
    return records


def chart_under_a(render, quick):
    """Illuminant A: mean ΔE2000 of the 24 patches against their XYZ under A adapted to D65 by
    colour-science's Bradford transform (CIELAB against D65)."""
    import colour

    out, srgb, xyz_unadapted, records = _chart_output(render, "A")
    reference = _lab_d65(_adapted_to_d65(colorchecker_reference("A").xyz, "A"))
    de = colour.delta_E(_lab_d65(_output_xyz(srgb)), reference, method="CIE 2000")
    de_before = colour.delta_E(_lab_d65(xyz_unadapted), reference, method="CIE 2000")
    say(f"\nA, adapted to D65: ΔE2000 {summary(de)}; before (no adaptation): {summary(de_before)}")
    return records + [
        compare(
            "mean ΔE2000 under A, adapted to D65",
            de.mean(),
            tolerance=MEAN_LIMIT_ADAPTED + 1e-12,
            kind="below",
        ),
        compare(
            "mean ΔE2000 without the adaptation (must exceed 2.5)",
            de_before.mean(),
            tolerance=MEAN_LIMIT_ADAPTED,
            kind="above",
        ),
    ]


add(
    Check(
        name="colour.colorchecker[D65]",
        area=AREA,
        quantity="rendered ColorChecker, Nikon 5100, D65, noise on and off",
        formula="ΔE2000 vs colour-science XYZ",
        source=SOURCE,
        tolerance="mean 2.0, max 5.0, neutrals 1.0 (issue 4 §3); render + sensor noise ≈ 0.03 % per channel",
        test=TEST,
        fn=delta_e2000_chart,
    )
)
for _ill in ILLUMINANTS:
    add(
        Check(
            name=f"colour.white-neutral[{_ill}]",
            area=AREA,
            quantity=f"white patch under {_ill}, balanced for it, adapted (Bradford) to D65",
            formula="neutral: a* = b* = 0 (CIELAB, D65)",
            source=SOURCE,
            tolerance="|a*|, |b*| ≤ 1 (issue 7 §4); within 0.4 (3σ over seeds) of the fit's own prediction",
            test=TEST,
            fn=partial(white_patch_neutral, illuminant=_ill),
        )
    )
add(
    Check(
        name="colour.chart-under-A",
        area=AREA,
        quantity="whole chart under A vs its colours adapted to D65",
        formula="ΔE2000 against colour-science's Bradford adaptation",
        source=SOURCE,
        tolerance="mean ≤ 2.5 (issue 7 §4)",
        test=TEST,
        fn=chart_under_a,
    )
)
