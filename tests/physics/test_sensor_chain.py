"""The sensor chain on rendered images: CFA layout, electrons, photon transfer, exposure.

Electrons (``lenssim.pipeline.chain``, RGB stand-in): a channel's irradiance E_c is taken as
monochromatic at λ_c (610, 540, 465 nm) with the peak quantum efficiency η, so
μ_e = E_c · t · A_pixel · λ_c/(h·c) · η. Noise: EMVA 1288 release 4.0 linear model
(``docs/physics.md``), generator seeded by the scene seed.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.pipeline import chain
from lenssim.pipeline.cfa import mosaic as cfa_mosaic
from lenssim.pipeline.noise import snr_emva1288
from lenssim.scene.loader import scene_from_data
from lenssim.validation.photon_transfer import photon_transfer

H_J_S, C_M_S = 6.62607015e-34, 299792458.0  # CODATA 2018, exact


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


# These scenes saturate on purpose (bright primaries, a flat well above the full well at its
# sites): the chain's clipping warning is expected, not a problem of the test.
SATURATES = pytest.mark.filterwarnings(r"ignore:lenssim. .* clipped:UserWarning")


@SATURATES
@pytest.mark.parametrize("pattern", ["RGGB", "BGGR", "GRBG", "GBRG"])
def test_pure_primaries_light_only_their_own_sites(render_scene, pattern):
    """Pattern names read the top-left 2×2 block row by row (RGGB: R at (0, 0), B at (1, 1))."""
    for c, colour_name in enumerate("RGB"):
        radiance = [0.0, 0.0, 0.0]
        radiance[c] = 1.0
        res = render_scene(flat_scene(radiance, cfa=pattern, dark_current_e_per_s=0.0))
        signal = res.sensor.raw_dn - res.sensor.info["noise"]["black_level_dn"]
        block = np.array([[pattern[0], pattern[1]], [pattern[2], pattern[3]]])
        own = np.tile(block == colour_name, (8, 8))
        assert np.all(signal[own] > 0), (pattern, colour_name)
        assert np.all(signal[~own] == 0), (pattern, colour_name)


@SATURATES
def test_flat_field_gives_the_hand_computed_electrons(render_scene):
    """Hand computation (f = 50 mm, f/4, focus 5 m: a = 6.25 mm, v = 50.5051 mm;
    sin²α = a²/(a² + v²) = 0.0150831; E = πL·sin²α = 0.0473849 W/m² for L = 1;
    green at 540 nm: hc/λ = 3.67861e-19 J; pixel 6 µm: A = 3.6e-11 m²; t = 10 ms):
    photons = E·t·A/(hc/λ) = 0.0473849 × 0.01 × 3.6e-11 / 3.67861e-19 = 46 373,
    electrons = 0.6 × 46 373 = 27 824. Tolerance 0.5 % (issue 4); the render's own Monte Carlo
    error of the mean over 256 pixels × 16 spp is < 0.01 % at f/4."""
    res = render_scene(flat_scene(1.0, adc_bits=16))  # 16 bits: 27 824 e⁻ × 0.25 DN/e⁻ fits
    g = res.geometry
    e_w_m2 = analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)
    assert e_w_m2 == pytest.approx(0.0473849, rel=1e-5)
    photons = e_w_m2 * 0.01 * (6e-6) ** 2 / (H_J_S * C_M_S / 540e-9)
    expected = 0.6 * photons
    assert expected == pytest.approx(27824, rel=1e-4)
    measured = res.sensor.electrons[..., 1].mean()
    print(
        f"mean green electrons {measured:.1f}, hand-computed {expected:.1f} "
        f"({100 * (measured / expected - 1):+.3f} %)"
    )
    assert measured == pytest.approx(expected, rel=0.005)
    # Noise off: DN = black + K·(μ_e + dark·t), exactly.
    green = np.tile(np.array([[False, True], [True, False]]), (8, 8))
    expected_dn = 64 + 0.25 * (res.sensor.electrons[..., 1][green] + 1.0 * 0.01)
    assert np.allclose(res.sensor.raw_dn[green], expected_dn, rtol=1e-9)


def test_doubling_the_exposure_doubles_the_signal(render_scene):
    # 1 ms and 2 ms: ≈ 2 800 and 5 600 e⁻, 700 and 1 400 DN above black, far below saturation
    a = render_scene(flat_scene(1.0, noise=True, exposure_s=0.001, n=64))
    b = render_scene(flat_scene(1.0, noise=True, exposure_s=0.002, n=64))
    black = 64.0
    ratio = (b.sensor.raw_dn.mean() - black) / (a.sensor.raw_dn.mean() - black)
    print(f"signal ratio for 2× exposure: {ratio:.5f}")
    assert b.sensor.raw_dn.max() < 4095  # below saturation
    assert ratio == pytest.approx(2.0, rel=0.01)


def test_photon_transfer_of_rendered_flat_fields(render_scene):
    """EMVA 1288 photon transfer on frame pairs of a rendered flat field, 12 exposures from
    near dark to beyond saturation (the rendered expectation, drawn twice with different noise
    seeds per exposure; with ``cfa: none`` every pixel has a green channel, which is used).

    Tolerances (issue 4): K 2 %, read noise 5 %, saturation 1 %, SNR 3 %. Statistics: 128×128
    pixels per frame give a relative standard error of √(2/16384) ≈ 1.1 % per variance point and
    ≈ 0.3 % on the fitted K over the linear points; the read-noise estimate is biased −1.6 %
    at σ = 0.5 DN by the 1/12 DN² quantisation correction (see photon_transfer's Notes)."""
    n = 128
    with pytest.warns(UserWarning, match=r"100\.0 % of pixels clipped at full well"):
        res = render_scene(flat_scene(1.0, cfa="none", n=n, exposure_s=1.0, spp=4))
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
    k_err = ptc.gain_dn_per_e / params.gain_dn_per_e - 1
    rn_err = ptc.read_noise_e / params.read_noise_e - 1
    clip_expected = min(params.full_well_e * params.gain_dn_per_e, params.max_dn - params.black_level_dn)
    sat_err = ptc.clip_level_dn / clip_expected - 1
    mu_e = ptc.mean_electrons
    lin = ptc.fit_mask
    snr_model = snr_emva1288(mu_e[lin], params, exposures[lin])
    snr_err = np.abs(ptc.snr[lin] / snr_model - 1).max()
    print(
        f"photon transfer: K {ptc.gain_dn_per_e:.5f} ({100 * k_err:+.2f} %), read noise "
        f"{ptc.read_noise_e:.4f} e ({100 * rn_err:+.2f} %), clip level {ptc.clip_level_dn:.1f} DN "
        f"({100 * sat_err:+.2f} %), worst SNR error {100 * snr_err:.2f} % over {lin.sum()} points"
    )
    assert ptc.saturated
    assert abs(k_err) < 0.02
    assert abs(rn_err) < 0.05
    assert abs(sat_err) < 0.01
    assert snr_err < 0.03


def test_same_seed_same_raw_other_seed_other_noise(render_scene):
    a = render_scene(flat_scene(1.0, noise=True, exposure_s=0.001))
    b = render_scene(flat_scene(1.0, noise=True, exposure_s=0.001))
    c = render_scene(flat_scene(1.0, noise=True, exposure_s=0.001), "render.seed=4")
    assert np.array_equal(a.sensor.raw_dn, b.sensor.raw_dn)
    assert not np.array_equal(a.sensor.raw_dn, c.sensor.raw_dn)


def test_auto_exposure_of_a_rendered_flat_field_meets_its_rule(render_scene):
    """``exposure_s: auto`` (chain.auto_exposure_s): the 99th percentile of the expected charge
    per site, signal + dark, is half the saturation capacity. On this flat field (f/4, ρ ≤ 0.07 mm
    off axis: E flat to 1e-5, and the render's mean has < 0.01 % Monte Carlo error) the red
    sites are the brightest, so their charge is the target to the percentile's interpolation
    between near-equal values (1e-3 allows the 16 spp noise between pixels). Doubling the
    radiance halves the exposure, to the dark current's share (< 1e-6)."""
    a = render_scene(flat_scene(1.0, exposure_s="auto", noise=True))
    b = render_scene(flat_scene(2.0, exposure_s="auto", noise=True))
    info_a, info_b = a.sensor.info, b.sensor.info
    params = chain.sensor_noise(scene_from_data(flat_scene(1.0)).scene.camera.sensor)
    t_a, t_b = info_a["exposure"]["exposure_s"], info_b["exposure"]["exposure_s"]
    charge = np.percentile(cfa_mosaic(a.sensor.electrons, "RGGB"), 99) + params.dark_current_e_per_s * t_a
    target = 0.5 * params.saturation_e
    print(
        f"\nauto exposure {t_a:.6g} s (radiance 1), {t_b:.6g} s (radiance 2): ratio {t_a / t_b:.6f}; "
        f"99th-percentile charge {charge:.1f} e⁻, target {target:.1f} e⁻"
    )
    assert info_a["exposure"]["auto"] is True
    assert charge == pytest.approx(target, rel=1e-3)
    assert t_a / t_b == pytest.approx(2.0, rel=1e-3)
    assert info_a["saturation"]["full_well_px"] == 0 and info_a["saturation"]["adc_max_px"] == 0


#: RGB variants: Mitsuba turns a tabulated spectrum into linear sRGB with its own integration,
#: the white balance predicts it with colour-science's (ASTM E308 5 nm weights, then the sRGB
#: matrix). Not noise (noise off, a constant environment renders exactly): the two integrations
#: differ, measured 0.07 % for A and D50, 0.4 % for the peaked FL2; without the illuminant's own
#: white response the white under A read (2.23, 1, 0.28).
RGB_ILLUMINANT_TOL = 0.01


@pytest.mark.parametrize("illuminant", ["A", "D50", "FL2"])
def test_rgb_variant_white_under_an_illuminant_balanced_for_it_is_white(render_scene, illuminant):
    data = flat_scene(
        {"illuminant": illuminant, "scale": 1.0},
        cfa="none",
        exposure_s=0.002,
        spp=4,
        dark_current_e_per_s=0.0,
    )
    data["pipeline"] = {
        "demosaic": "bilinear",
        "white_balance": {"method": "illuminant", "illuminant": illuminant},
    }
    res = render_scene(data)
    srgb = res.sensor.srgb_linear.reshape(-1, 3).mean(0)
    rendered = res.image.reshape(-1, 3).mean(0)
    print(
        f"\n{illuminant}: rendered RGB {np.round(rendered / rendered[1], 4)}, "
        f"output {np.round(srgb / srgb[1], 4)}"
    )
    np.testing.assert_allclose(srgb / srgb[1], 1.0, atol=RGB_ILLUMINANT_TOL)
    assert np.abs(rendered / rendered[1] - 1).max() > 10 * RGB_ILLUMINANT_TOL  # the light is coloured
