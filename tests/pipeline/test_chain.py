"""The sensor chain on synthetic irradiance images (no rendering): auto exposure, the saturation
report, extreme exposures, grey world on a black scene, the colour path's record.

Irradiance images in the RGB stand-in: channel c is E_c W/m², monochromatic at λ_c, so the
expected electrons are μ_e = E_c·t·A·λ_c/(h·c)·η exactly (``chain.electrons_from_render``).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from lenssim.pipeline import chain
from lenssim.pipeline.noise import SensorNoise, expose, poisson_cap_e
from lenssim.scene.loader import SceneError, scene_from_data

N = 32  # pixels per side: 1024 sites, enough for a percentile and a fraction of 0.1 %


def scene(white_balance="none", noise=True, exposure_s=0.01, **sensor) -> dict:
    return {
        "render": {"spp": 1, "seed": 5},
        "camera": {
            "model": "thin_lens",
            "sensor": {
                "width_mm": N * 0.006,
                "resolution": [N, N],
                "cfa": "RGGB",
                "noise": noise,
                "quantum_efficiency": 0.6,
                **sensor,
            },
            "focal_length_mm": 50.0,
            "f_number": 4.0,
            "focus_distance_m": 5.0,
            "exposure_s": exposure_s,
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
        "pipeline": {"demosaic": "bilinear", "white_balance": white_balance, "color_correction": "none"},
    }


def loaded_with_auto_exposure(data: dict):
    """A loaded scene whose camera has ``exposure_s: auto`` (set on the model: the schema's
    ``Literal["auto"]`` belongs to lenssim/scene/schema.py)."""
    loaded = scene_from_data(data)
    cam = loaded.scene.camera.model_copy(update={"exposure_s": "auto"})
    loaded.scene = loaded.scene.model_copy(update={"camera": cam})
    return loaded


def flat(irradiance_w_m2: float) -> np.ndarray:
    return np.full((N, N, 3), float(irradiance_w_m2))


def run(image, loaded):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = chain.run(image, loaded, loaded.geometry(), spectral_film=False)
    return out, [str(w.message) for w in caught]


def test_auto_exposure_puts_the_99th_percentile_at_half_the_saturation_capacity():
    """Rule (chain.auto_exposure_s): t = 0.5·N_sat / (P99(ṅ_e) + ṅ_d). On a flat field every site
    of a channel expects the same charge, so the percentile is the brightest channel's (red, at
    610 nm), and the noise-free expected charge there must be 0.5·N_sat to rounding (1e-9); the
    other channels lie below it in the ratio of their wavelengths."""
    loaded = loaded_with_auto_exposure(scene(noise=False, dark_current_e_per_s=0.0))
    out, messages = run(flat(0.05), loaded)
    params = chain.sensor_noise(loaded.scene.camera.sensor)
    exposure = out.info["exposure"]
    assert exposure["auto"] is True and "99th percentile" in exposure["rule"]
    red = out.electrons[..., 0].mean()
    print(
        f"\nauto exposure {exposure['exposure_s']:.6g} s: red {red:.1f} e⁻ per site, target "
        f"{0.5 * params.saturation_e:.1f} e⁻ (saturation {params.saturation_e:g} e⁻)"
    )
    assert red == pytest.approx(0.5 * params.saturation_e, rel=1e-9)
    assert out.info["saturation"]["full_well_px"] == 0 and not messages
    assert out.info["exposure_s"] == exposure["exposure_s"]


def test_doubling_the_radiance_halves_the_auto_exposure():
    """Electrons are linear in irradiance × time, so t(2E) = t(E)/2 (dark current included, the
    ratio is exact when it is zero; with the default 1 e⁻/s it moves by < 1e-6 here)."""
    loaded = loaded_with_auto_exposure(scene(noise=True))
    t1 = run(flat(0.05), loaded)[0].info["exposure"]["exposure_s"]
    t2 = run(flat(0.10), loaded)[0].info["exposure"]["exposure_s"]
    print(f"\nauto exposure {t1:.6g} s at E, {t2:.6g} s at 2E: ratio {t1 / t2:.7f}")
    assert t1 / t2 == pytest.approx(2.0, rel=1e-6)


def test_auto_exposure_of_a_black_scene_is_a_scene_error():
    loaded = loaded_with_auto_exposure(scene())
    with pytest.raises(SceneError, match="auto exposure needs light") as error:
        run(flat(0.0), loaded)
    assert error.value.key == "camera.exposure_s"


def test_saturation_is_counted_and_warned_in_one_line():
    """A flat field at twice the full well: every site clips at the full well (the ADC's 12 bits
    at 0.25 DN/e⁻ hold 16 380 e⁻ > 10 000 e⁻, so none at the ADC maximum); one line warns."""
    data = scene(noise=True, full_well_e=10000.0, gain_dn_per_e=0.25, adc_bits=12)
    loaded = scene_from_data(data)
    t_fill = 10000.0 / run(flat(0.05), loaded)[0].electrons.min() * 0.01
    data["camera"]["exposure_s"] = 2 * t_fill
    out, messages = run(flat(0.05), scene_from_data(data))
    saturation = out.info["saturation"]
    print(f"\nsaturation {saturation}; warning: {messages}")
    assert set(saturation) == {"full_well_px", "adc_max_px", "full_well_fraction", "adc_max_fraction"}
    assert saturation["full_well_px"] == N * N and saturation["full_well_fraction"] == 1.0
    assert saturation["adc_max_px"] == 0
    assert len(messages) == 1 and "\n" not in messages[0]
    assert messages[0].startswith("lenssim: 100.0 % of pixels clipped at full well")


def test_clipping_below_a_tenth_of_a_percent_is_reported_without_a_warning():
    """One hot pixel of 1024 (0.098 %) is counted but not warned about (the limit is 0.1 %)."""
    image = flat(1e-4)
    image[0, 0, :] = 1e6  # site (0, 0) is red in RGGB
    out, messages = run(image, scene_from_data(scene(noise=True)))
    assert out.info["saturation"]["full_well_px"] == 1
    assert out.info["saturation"]["adc_max_px"] == 1  # 30 000 e⁻ × 0.25 DN/e⁻ passes 4095 DN
    assert not messages


def test_any_finite_exposure_saturates_instead_of_crashing():
    """exposure_s 1e12 on a bright scene asks numpy for Poisson(μ ≈ 1e20), which it refuses
    (it raises above about 1e19). The mean is capped at N_fw + 12√N_fw + 144 (noise.poisson_cap_e:
    P(a capped pixel reads below the well) ≤ e^−72), so every site reads the clipped maximum."""
    with pytest.raises(ValueError):
        np.random.default_rng(0).poisson(1e20)
    # The schema may bound exposure_s; the chain must hold for any finite value (the API's too).
    loaded = scene_from_data(scene(noise=True))
    cam = loaded.scene.camera.model_copy(update={"exposure_s": 1e12})
    loaded.scene = loaded.scene.model_copy(update={"camera": cam})
    out, messages = run(flat(100.0), loaded)
    params = chain.sensor_noise(cam.sensor)
    assert out.electrons.min() > 1e19
    assert out.info["saturation"]["full_well_fraction"] == 1.0
    # The default sensor's ADC (12 bits, 0.25 DN/e⁻: 16 124 e⁻ above black) clips before its
    # 30 000 e⁻ well: every site reads the largest code.
    assert np.all(out.raw_dn == params.max_dn)
    assert out.info["saturation"]["adc_max_fraction"] == 1.0
    assert len(messages) == 1


def test_the_poisson_cap_leaves_a_pixel_below_saturation_untouched():
    """Below the cap the draws are numpy's own: the same generator gives the same frame."""
    params = SensorNoise(full_well_e=1000.0, dark_current_e_per_s=0.0, read_noise_e=0.0)
    mu = np.array([10.0, 500.0, 999.0])
    assert poisson_cap_e(params.full_well_e) > mu.max()
    a = expose(mu, 0.0, params, np.random.default_rng(3))
    expected = np.clip(
        np.round(
            params.gain_dn_per_e * np.minimum(np.random.default_rng(3).poisson(mu), 1000)
            + params.black_level_dn
        ),
        0,
        params.max_dn,
    )
    np.testing.assert_array_equal(a, expected)


def test_gray_world_on_a_black_scene_is_a_scene_error_at_the_method():
    loaded = scene_from_data(scene(white_balance="gray_world", noise=True))
    with pytest.raises(SceneError, match="the image is black; gray_world needs light") as error:
        run(flat(0.0), loaded)
    assert error.value.key == "pipeline.white_balance.method"
    # Noise-free, the black image reaches the gains themselves: the same error, not a division.
    loaded = scene_from_data(scene(white_balance="gray_world", noise=False, dark_current_e_per_s=0.0))
    image = flat(0.0)
    image[..., 1] = 1e-3  # green lit, red and blue black
    with pytest.raises(SceneError, match="gray_world needs light"):
        run(image, loaded)


def test_the_colour_path_is_recorded_with_its_source_white():
    """RGB variants: the white balance equalises the white in linear sRGB, so no adaptation."""
    out, _ = run(flat(0.01), scene_from_data(scene(white_balance="illuminant", noise=False)))
    record = out.info["chromatic_adaptation"]
    assert record["transform"] == "none"  # D65 to D65: no transform applied, none named
    assert record["from_white_xy"] == record["to_white_xy"] == [0.3127, 0.329]


def test_rgb_variant_white_balance_for_a_makes_a_white_under_a_neutral():
    """In RGB variants the renderer turns illuminant A into linear sRGB (its white's XYZ through
    the sRGB matrix, no adaptation): a white lit by A, balanced for A, reads R = G = B (noise
    off; to 1e-4: colour-science's two sRGB matrices are IEC 61966-2-1's, rounded to four
    decimals, and are each other's inverse only to 4e-5)."""
    import colour

    from lenssim.pipeline.spectra import white_xyz

    a_rgb = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB) @ white_xyz("A")
    data = scene(white_balance={"method": "illuminant", "illuminant": "A"}, noise=False)
    data["camera"]["sensor"].update(dark_current_e_per_s=0.0, cfa="none")
    out, _ = run(np.broadcast_to(0.01 * a_rgb, (N, N, 3)).copy(), scene_from_data(data))
    srgb = out.srgb_linear.reshape(-1, 3).mean(0)
    print(f"\nwhite under A, balanced for A: linear sRGB {srgb / srgb[1]}")
    np.testing.assert_allclose(srgb / srgb[1], 1.0, atol=1e-4)


def test_sensor_result_keeps_the_linear_srgb():
    assert "srgb_linear" in {f.name for f in dataclasses.fields(chain.SensorResult)}


@pytest.mark.parametrize(
    ("white_balance", "color_correction", "spectral", "source"),
    [
        ({"method": "illuminant", "illuminant": "A"}, "colorchecker", True, "A"),
        ({"method": "gray_world", "illuminant": "FL2"}, "colorchecker", True, "FL2"),
        ({"gains": [2.0, 1.0, 1.5], "illuminant": "D50"}, "colorchecker", True, "D50"),
        ({"method": "none", "illuminant": "A"}, "colorchecker", True, None),
        ({"method": "illuminant", "illuminant": "A"}, "none", True, None),
        ({"method": "illuminant", "illuminant": "A"}, "colorchecker", False, None),
        ({"method": "illuminant", "illuminant": "D65"}, "colorchecker", True, None),
    ],
)
def test_the_source_white_of_the_adaptation_follows_the_stated_rules(
    white_balance, color_correction, spectral, source
):
    """colour_correction's module notes: the white a balanced neutral maps to (None: D65, no
    adaptation)."""
    from lenssim.pipeline.colour_correction import SRGB_WHITE_XY
    from lenssim.pipeline.spectra import whitepoint_xy

    data = scene(white_balance=white_balance)
    data["pipeline"]["color_correction"] = color_correction
    xy, why = chain.adaptation_source(scene_from_data(data).scene.pipeline, spectral)
    expected = SRGB_WHITE_XY if source is None else tuple(whitepoint_xy(source))
    np.testing.assert_allclose(xy, expected, atol=1e-12)
    assert why


def test_the_demosaicer_receives_the_white_balanced_mosaic(monkeypatch):
    """Issue 12's order: the gains multiply the mosaic sites before interpolation. A spy in place
    of the demosaicer sees (raw − black) × the gain of each site's channel, and camera_rgb is what
    it returned."""
    from lenssim.pipeline import demosaic as demosaic_mod
    from lenssim.pipeline.cfa import pattern_channels

    seen = []
    real = demosaic_mod.demosaic

    def spy(raw2d, pattern, method):
        seen.append((np.array(raw2d), pattern, method))
        return real(raw2d, pattern, method)

    monkeypatch.setattr(demosaic_mod, "demosaic", spy)
    data = scene(white_balance={"gains": [2.0, 1.0, 1.5]}, noise=False, dark_current_e_per_s=0.0)
    data["pipeline"]["demosaic"] = "malvar2004"
    # Up to ≈ 300 DN above black in red: × 2 stays far below the clip at S·min(g) = 4031 DN, so
    # the comparison sees the gains alone.
    image = np.random.default_rng(3).uniform(0.0005, 0.002, (N, N, 3))
    out, _ = run(image, scene_from_data(data))
    assert out.info["white_balance"]["highlight_clip"]["sites_clipped"] == 0
    assert len(seen) == 1
    mosaic_in, pattern, method = seen[0]
    site_gain = np.array([2.0, 1.0, 1.5])[np.tile(pattern_channels("RGGB"), (N // 2, N // 2))]
    linear = out.raw_dn - chain.sensor_noise(scene_from_data(data).scene.camera.sensor).black_level_dn
    np.testing.assert_allclose(mosaic_in, linear * site_gain, rtol=1e-12)
    assert (pattern, method) == ("RGGB", "malvar2004")
    np.testing.assert_allclose(out.camera_rgb, real(mosaic_in, "RGGB", "malvar2004"), rtol=1e-12)
    assert out.info["demosaiced_white_balanced"] is True
    assert out.info["white_balance"]["gains"] == [2.0, 1.0, 1.5]


@pytest.mark.parametrize("flat_field", ["none", "analytic"])
def test_the_order_of_the_steps_is_recorded(flat_field):
    data = scene(white_balance="illuminant", noise=False)
    data["pipeline"]["flat_field"] = flat_field
    out, _ = run(flat(0.01), scene_from_data(data))
    expected = [s for s in chain.PIPELINE_ORDER if s != "flat_field" or flat_field == "analytic"]
    assert out.info["pipeline_order"] == expected
    order = out.info["pipeline_order"]
    assert order[0] == "black_level" and order.index("white_balance") + 1 == order.index("demosaic")


def test_blown_highlights_stay_neutral_after_the_gains():
    """A flat field far above saturation, balanced for D65 in the RGB stand-in (gains 540/610, 1,
    540/465): every site reads the ADC's largest code, S = 4095 − 64 DN above black; after the
    gains and dcraw's clip at S·min(g) the demosaiced image is S·g_R in all three channels (a
    neutral white), where the gains alone would give (S·g_R, S, S·g_B), a pink one."""
    data = scene(white_balance="illuminant", noise=False, exposure_s=1.0)
    loaded = scene_from_data(data)
    out, _ = run(flat(100.0), loaded)
    params = chain.sensor_noise(loaded.scene.camera.sensor)
    s_dn = params.max_dn - params.black_level_dn
    assert np.all(out.raw_dn == params.max_dn)
    gains = np.asarray(out.info["white_balance"]["gains"])
    np.testing.assert_allclose(gains, [540 / 610, 1.0, 540 / 465], rtol=1e-12)
    clip = out.info["white_balance"]["highlight_clip"]
    print(f"\nS = {s_dn} DN, gains {gains.round(4)}, clip {clip}")
    assert clip["level_dn"] == pytest.approx(s_dn * gains[0], rel=1e-12)
    assert clip["sites_clipped"] == 3 * N * N // 4  # green and blue sites; red has the smallest gain
    # Inside the 2 px border that colour-demosaicing's reflected padding gets wrong
    # (demosaic.CPSNR_BORDER_PX).
    np.testing.assert_allclose(out.camera_rgb[2:-2, 2:-2], s_dn * gains[0], rtol=1e-12)


def test_gray_world_gains_come_from_the_mosaic_site_means():
    """gray_world in the chain: the demosaiced image does not exist before the gains, so they are
    mean(G sites)/mean(c sites) of the mosaic above black (noise off: the expected signal)."""
    data = scene(white_balance="gray_world", noise=False, dark_current_e_per_s=0.0)
    loaded = scene_from_data(data)
    image = np.random.default_rng(8).uniform(0.002, 0.02, (N, N, 3)) * [1.0, 0.6, 0.3]
    out, _ = run(image, loaded)
    from lenssim.pipeline.cfa import cfa_masks

    linear = out.raw_dn - loaded.scene.camera.sensor.black_level_dn
    masks = cfa_masks(linear.shape, "RGGB")
    means = np.array([linear[masks[..., c]].mean() for c in range(3)])
    np.testing.assert_allclose(out.info["white_balance"]["gains"], means[1] / means, rtol=1e-12)


def test_with_a_flat_field_the_highlight_clip_is_divided_by_it_too(monkeypatch):
    """A saturated frame divided by the flat field f reads S/f; the clip after the gains is
    S·min(g)/f, so every site the demosaicer receives is S·min(g)/f exactly (neutral at each
    pixel's own level), not the on-axis S·min(g), which would flatten the corrected highlight."""
    from lenssim.pipeline import demosaic as demosaic_mod
    from lenssim.pipeline.flatfield import relative_illumination

    seen = []
    real = demosaic_mod.demosaic
    monkeypatch.setattr(demosaic_mod, "demosaic", lambda raw2d, *a: seen.append(raw2d) or real(raw2d, *a))
    # A 24 mm wide sensor behind the 50 mm lens: ±13.5° of field, relative illumination 0.82 in
    # the corners.
    data = scene(white_balance="illuminant", noise=False, exposure_s=1.0, width_mm=24.0)
    data["pipeline"]["flat_field"] = "analytic"
    loaded = scene_from_data(data)
    out, _ = run(flat(100.0), loaded)
    params = chain.sensor_noise(loaded.scene.camera.sensor)
    s_dn = params.max_dn - params.black_level_dn
    gains = np.asarray(out.info["white_balance"]["gains"])
    f = relative_illumination(loaded.geometry())
    print(f"\nflat field {f.min():.4f}–{f.max():.4f}; clip {out.info['white_balance']['highlight_clip']}")
    assert f.min() < 0.95  # the correction is not trivially 1
    np.testing.assert_allclose(seen[0], s_dn * gains.min() / f, rtol=1e-12)


def test_means_just_above_the_cap_still_read_the_full_well():
    """A capped pixel draws Poisson(cap) instead of Poisson(μ > cap); the cap sits 12 √N_fw + 144
    above the well, so such a pixel still reads exactly the full well (P(below) ≤ e⁻⁷² per pixel).
    20 000 pixels just above the cap, and just below it (uncapped), all read the full well; with
    a cap at the well itself about half of them would read below it, so the test can fail."""
    params = SensorNoise(full_well_e=1000.0, dark_current_e_per_s=0.0, read_noise_e=0.0, gain_dn_per_e=1.0)
    cap = poisson_cap_e(params.full_well_e)
    mu = np.concatenate([np.full(10_000, cap * (1 + 1e-6)), np.full(10_000, cap - 1.0), [1e30]])
    dn = expose(mu, 0.0, params, np.random.default_rng(11))
    full_well_dn = np.round(params.gain_dn_per_e * params.full_well_e + params.black_level_dn)
    assert np.all(dn == min(full_well_dn, params.max_dn))


def test_auto_exposure_of_a_dim_scene_stops_at_the_longest_exposure():
    """A scene so dim that the rule asks for more than an hour is exposed for the scene format's
    longest exposure (the same limit as exposure_s itself), and the record says it was clamped."""
    from lenssim.scene.schema import MAX_EXPOSURE_S

    assert chain.AUTO_EXPOSURE_MAX_S == MAX_EXPOSURE_S
    loaded = scene_from_data(scene(noise=False))
    cam = loaded.scene.camera.model_copy(update={"exposure_s": "auto"})
    loaded.scene = loaded.scene.model_copy(update={"camera": cam})
    out, _ = run(flat(1e-12), loaded)
    assert out.info["exposure"]["exposure_s"] == MAX_EXPOSURE_S
    assert out.info["exposure"]["clamped_to_max_s"] is True
