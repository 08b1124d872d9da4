"""The sensor chain on rendered images: CFA layout, electrons, photon transfer, exposure.

Electrons (``lenssim.pipeline.chain``, RGB stand-in): a channel's irradiance E_c is taken as
monochromatic at λ_c (610, 540, 465 nm) with the peak quantum efficiency η, so
μ_e = E_c · t · A_pixel · λ_c/(h·c) · η. Noise: EMVA 1288 release 4.0 linear model
(``docs/physics.md``), generator seeded by the scene seed. The renders are 16×16 to 128×128 at
4–16 spp of a constant environment (on axis at f/4 the Monte Carlo error of the mean is
< 0.01 %); quick runs keep them.
"""

from __future__ import annotations

import warnings
from functools import partial

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.registry import Check, add, compare, say

H_J_S, C_M_S = 6.62607015e-34, 299792458.0  # CODATA 2018, exact
TEST = "tests/physics/test_sensor_chain.py"
AREA = "Sensor"
SOURCE = "EMVA 1288 release 4.0; docs/physics.md (Sensor); lenssim/pipeline/chain.py"
CFA_PATTERNS = ("RGGB", "BGGR", "GRBG", "GBRG")


def flat_scene(
    radiance, *, cfa="RGGB", noise=False, pitch_um=6.0, n=16, exposure_s=0.01, spp=16, **sensor
) -> dict:
    return {
        "render": {"spp": spp, "seed": 3, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            # a small central crop: ρ ≤ 0.07 mm, where E differs from πL·sin²α by < 1e-5
            "sensor": {
                "width_mm": n * pitch_um / 1000.0,
                "resolution": [n, n],
                "cfa": cfa,
                "noise": noise,
                "quantum_efficiency": 0.6,
                **sensor,
            },
            "focal_length_mm": 50.0,
            "f_number": 4.0,
            "focus_distance_m": 5.0,
            "exposure_s": exposure_s,
        },
        "lights": [{"type": "constant", "radiance": radiance}],
        "pipeline": {"demosaic": "bilinear", "white_balance": "none", "color_correction": "none"},
    }


def _quiet(render, *args):
    """Render a scene that saturates on purpose (the chain's clipping warning is expected)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r"lenssim. .* clipped", UserWarning)
        return render(*args)


def cfa_layout(render, quick, *, pattern):
    """Pattern names read the top-left 2×2 block row by row (RGGB: R at (0, 0), B at (1, 1))."""
    wrong_dark = wrong_lit = 0
    for c, colour_name in enumerate("RGB"):
        radiance = [0.0, 0.0, 0.0]
        radiance[c] = 1.0
        res = _quiet(render, flat_scene(radiance, cfa=pattern, dark_current_e_per_s=0.0))
        signal = res.sensor.raw_dn - res.sensor.info["noise"]["black_level_dn"]
        block = np.array([[pattern[0], pattern[1]], [pattern[2], pattern[3]]])
        own = np.tile(block == colour_name, (8, 8))
        wrong_dark += int(np.sum(signal[own] <= 0))
        wrong_lit += int(np.sum(signal[~own] != 0))
    say(f"{pattern}: {wrong_dark} own sites dark, {wrong_lit} other sites lit")
    return [
        compare(f"{pattern}: own sites without signal", wrong_dark, analytic=0, tolerance=0.5, kind="abs"),
        compare(f"{pattern}: other sites with signal", wrong_lit, analytic=0, tolerance=0.5, kind="abs"),
    ]


def flat_field_electrons(render, quick):
    """Hand computation (f = 50 mm, f/4, focus 5 m: a = 6.25 mm, v = 50.5051 mm;
    sin²α = 0.0150831; E = πL·sin²α = 0.0473849 W/m² for L = 1; green at 540 nm; pixel 6 µm;
    t = 10 ms): photons 46 373, electrons = 0.6 × 46 373 = 27 824. Tolerance 0.5 % (issue 4)."""
    res = _quiet(render, flat_scene(1.0, adc_bits=16))  # 16 bits: 27 824 e⁻ × 0.25 DN/e⁻ fits
    g = res.geometry
    e_w_m2 = analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)
    photons = e_w_m2 * 0.01 * (6e-6) ** 2 / (H_J_S * C_M_S / 540e-9)
    expected = 0.6 * photons
    measured = res.sensor.electrons[..., 1].mean()
    say(
        f"mean green electrons {measured:.1f}, hand-computed {expected:.1f} "
        f"({100 * (measured / expected - 1):+.3f} %)"
    )
    # Noise off: DN = black + K·(μ_e + dark·t), exactly.
    green = np.tile(np.array([[False, True], [True, False]]), (8, 8))
    expected_dn = 64 + 0.25 * (res.sensor.electrons[..., 1][green] + 1.0 * 0.01)
    dn_err = float(np.max(np.abs(res.sensor.raw_dn[green] / expected_dn - 1)))
    return [
        compare(
            "mean green electrons of a flat field", measured, analytic=expected, tolerance=0.005, unit="e⁻"
        ),
        compare("πL·sin²α vs the hand value", e_w_m2, analytic=0.0473849, tolerance=1e-5, unit="W/m²"),
        compare("electrons vs the hand value 27 824", expected, analytic=27824, tolerance=1e-4, unit="e⁻"),
        compare("DN = black + K·(μ_e + dark·t), worst relative error", dn_err, tolerance=1e-9, kind="below"),
    ]


def doubling_exposure(render, quick):
    # 1 ms and 2 ms: ≈ 2 800 and 5 600 e⁻, 700 and 1 400 DN above black, far below saturation
    a = render(flat_scene(1.0, noise=True, exposure_s=0.001, n=64))
    b = render(flat_scene(1.0, noise=True, exposure_s=0.002, n=64))
    black = 64.0
    ratio = (b.sensor.raw_dn.mean() - black) / (a.sensor.raw_dn.mean() - black)
    say(f"signal ratio for 2× exposure: {ratio:.5f}")
    return [
        compare("signal ratio for 2× exposure", ratio, analytic=2.0, tolerance=0.01),
        compare(
            "brightest DN (below saturation, 4095)",
            b.sensor.raw_dn.max(),
            tolerance=4095,
            kind="below",
            unit="DN",
        ),
    ]


def photon_transfer_check(render, quick):
    """EMVA 1288 photon transfer on frame pairs of a rendered flat field, 12 exposures from near
    dark to beyond saturation. Tolerances (issue 4): K 2 %, read noise 5 %, saturation 1 %,
    SNR 3 %. 128×128 pixels per frame give ≈ 1.1 % per variance point and ≈ 0.3 % on K."""
    from lenssim.pipeline import chain
    from lenssim.pipeline.noise import snr_emva1288
    from lenssim.scene.loader import scene_from_data
    from lenssim.validation.photon_transfer import photon_transfer

    n = 128
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = render(flat_scene(1.0, cfa="none", n=n, exposure_s=1.0, spp=4))
    clipped_warned = any("100.0 % of pixels clipped at full well" in str(w.message) for w in caught)
    camera = res.sensor  # expected electrons for a 1 s exposure
    rate_e_per_s = camera.electrons[..., 1]  # green channel everywhere (cfa none, take green)

    cam = scene_from_data(flat_scene(1.0, cfa="none", n=n, noise=True)).scene.camera
    params = chain.sensor_noise(cam.sensor)
    t_sat = params.saturation_e / rate_e_per_s.mean()
    exposures = np.linspace(0.02, 1.3, 12) * t_sat
    flats, darks = [], []
    for i, t in enumerate(exposures):
        cam_t = cam.model_copy(update={"exposure_s": float(t)})
        frames = []
        for j in range(2):
            mean_e = np.repeat((rate_e_per_s * t)[..., None], 3, axis=-1)
            frames.append(chain.capture(mean_e, cam_t, seed=1000 + 2 * i + j)[..., 1])
        flats.append(tuple(frames))
        dark = [chain.capture(np.zeros((n, n, 3)), cam_t, seed=5000 + 2 * i + j)[..., 1] for j in range(2)]
        darks.append(tuple(dark))
    ptc = photon_transfer(flats, darks, exposures)
    clip_expected = min(params.full_well_e * params.gain_dn_per_e, params.max_dn - params.black_level_dn)
    mu_e = ptc.mean_electrons
    lin = ptc.fit_mask
    snr_model = snr_emva1288(mu_e[lin], params, exposures[lin])
    snr_err = np.abs(ptc.snr[lin] / snr_model - 1).max()
    k_err = ptc.gain_dn_per_e / params.gain_dn_per_e - 1
    rn_err = ptc.read_noise_e / params.read_noise_e - 1
    sat_err = ptc.clip_level_dn / clip_expected - 1
    say(
        f"photon transfer: K {ptc.gain_dn_per_e:.5f} ({100 * k_err:+.2f} %), read noise "
        f"{ptc.read_noise_e:.4f} e ({100 * rn_err:+.2f} %), clip level {ptc.clip_level_dn:.1f} DN "
        f"({100 * sat_err:+.2f} %), worst SNR error {100 * snr_err:.2f} % over {lin.sum()} points"
    )
    return [
        compare(
            "system gain K", ptc.gain_dn_per_e, analytic=params.gain_dn_per_e, tolerance=0.02, unit="DN/e⁻"
        ),
        compare("read noise", ptc.read_noise_e, analytic=params.read_noise_e, tolerance=0.05, unit="e⁻"),
        compare(
            "saturation (clip level)", ptc.clip_level_dn, analytic=clip_expected, tolerance=0.01, unit="DN"
        ),
        compare(f"worst SNR error over {lin.sum()} points", snr_err, tolerance=0.03, kind="below"),
        compare("the curve reaches saturation", float(ptc.saturated), tolerance=0.5, kind="above"),
        compare(
            "the 1 s flat warns of full-well clipping", float(clipped_warned), tolerance=0.5, kind="above"
        ),
    ]


def auto_exposure(render, quick):
    """``exposure_s: auto``: the 99th percentile of the expected charge per site, signal + dark,
    is half the saturation capacity (1e-3 allows the 16 spp noise between pixels); doubling the
    radiance halves the exposure, to the dark current's share (< 1e-6)."""
    from lenssim.pipeline import chain
    from lenssim.pipeline.cfa import mosaic as cfa_mosaic
    from lenssim.scene.loader import scene_from_data

    a = render(flat_scene(1.0, exposure_s="auto", noise=True))
    b = render(flat_scene(2.0, exposure_s="auto", noise=True))
    info_a, info_b = a.sensor.info, b.sensor.info
    params = chain.sensor_noise(scene_from_data(flat_scene(1.0)).scene.camera.sensor)
    t_a, t_b = info_a["exposure"]["exposure_s"], info_b["exposure"]["exposure_s"]
    charge = np.percentile(cfa_mosaic(a.sensor.electrons, "RGGB"), 99) + params.dark_current_e_per_s * t_a
    target = 0.5 * params.saturation_e
    say(
        f"\nauto exposure {t_a:.6g} s (radiance 1), {t_b:.6g} s (radiance 2): ratio {t_a / t_b:.6f}; "
        f"99th-percentile charge {charge:.1f} e⁻, target {target:.1f} e⁻"
    )
    clipped = info_a["saturation"]["full_well_px"] + info_a["saturation"]["adc_max_px"]
    return [
        compare(
            "99th-percentile charge vs half the saturation",
            charge,
            analytic=target,
            tolerance=1e-3,
            unit="e⁻",
        ),
        compare("exposure ratio for twice the radiance", t_a / t_b, analytic=2.0, tolerance=1e-3),
        compare("recorded as auto", float(info_a["exposure"]["auto"] is True), tolerance=0.5, kind="above"),
        compare("clipped pixels", clipped, analytic=0, tolerance=0.5, kind="abs", unit="px"),
    ]


for _p in CFA_PATTERNS:
    add(
        Check(
            name=f"sensor.cfa[{_p}]",
            area=AREA,
            quantity=f"CFA layout {_p}",
            formula="pure R, G, B emitters light only their own sites",
            source=SOURCE,
            tolerance="exact",
            test=TEST,
            fn=partial(cfa_layout, pattern=_p),
        )
    )
add(
    Check(
        name="sensor.electrons",
        area=AREA,
        quantity="electrons of a flat field",
        formula="μ_e = E·t·A·λ/(hc)·η, hand-computed 27 824 e⁻",
        source=SOURCE,
        tolerance="0.5 % (issue 4); Monte Carlo error of the mean < 0.01 %",
        test=TEST,
        fn=flat_field_electrons,
    )
)
add(
    Check(
        name="sensor.doubling-exposure",
        area=AREA,
        quantity="doubling the exposure",
        formula="signal × 2",
        source=SOURCE,
        tolerance="1 %",
        test=TEST,
        fn=doubling_exposure,
    )
)
add(
    Check(
        name="sensor.photon-transfer",
        area=AREA,
        quantity="photon transfer on rendered flats (12 exposures)",
        formula="EMVA 1288 (K, read noise, saturation, SNR)",
        source=SOURCE,
        tolerance="K 2 %, read noise 5 %, saturation 1 %, SNR 3 % (issue 4); K ≈ 0.3 % σ",
        test=TEST,
        fn=photon_transfer_check,
    )
)
add(
    Check(
        name="sensor.auto-exposure",
        area=AREA,
        quantity="`exposure_s: auto` on a rendered flat",
        formula="99th-percentile charge at 50 % of saturation; twice the radiance, half the exposure",
        source=SOURCE,
        tolerance="1e-3 (percentile interpolation between near-equal values at 16 spp)",
        test=TEST,
        fn=auto_exposure,
    )
)
