"""Colour: camera RGB of spectra, the ColorChecker 3×3 fit, sRGB and ΔE2000.

The ColorChecker figures are deterministic (no rendering, no noise): colour-science's spectra,
integrated on the Nikon 5100's own 5 nm samples. Their tolerances only absorb last-digit changes
in colour-science's interpolation and ASTM E308 tables between releases.
"""

from __future__ import annotations

import colour
import numpy as np
import pytest

from lenssim.pipeline.colour_correction import (
    NEUTRAL_PATCHES,
    apply_colour_correction,
    camera_rgb,
    camera_sensitivities,
    chromatic_adaptation_record,
    colorchecker_reference,
    delta_e2000_from_xyz,
    fit_colorchecker_matrix,
    fit_colour_correction_matrix,
    illuminant_sd,
    load_sensitivities_csv,
    quantum_efficiency_curves,
    whitepoint_xy,
    xyz_to_linear_srgb,
    xyz_to_srgb_encoded,
)
from lenssim.pipeline.electrons import electrons_from_spectral_irradiance
from lenssim.pipeline.spectra import white_xyz

NIKON = "Nikon 5100 (NPL)"
#: Measured for Nikon 5100 (NPL), D65, white balance from the perfect white, per fit method.
NIKON_D65_DELTA_E = {
    "Finlayson 1997": {"mean": 0.885, "max": 3.318, "neutral_mean": 0.187, "neutral_max": 0.633},
    "Cheung 2004": {"mean": 0.988, "max": 2.767, "neutral_mean": 0.612, "neutral_max": 0.755},
}
#: Release-to-release drift of colour-science's tables and interpolators (not statistical).
DELTA_E_ABS_TOL = 0.01


@pytest.mark.parametrize("method", list(NIKON_D65_DELTA_E))
def test_nikon_d65_colorchecker_fit_reaches_the_measured_delta_e(method):
    fit = fit_colorchecker_matrix(NIKON, "D65", method=method)
    print(
        f"\n{method}: mean {fit.delta_e_mean:.3f}, max {fit.delta_e_max:.3f}, "
        f"neutral max {fit.delta_e_neutral_max:.3f}"
    )
    measured = {
        "mean": fit.delta_e_mean,
        "max": fit.delta_e_max,
        "neutral_mean": fit.delta_e_neutral_mean,
        "neutral_max": fit.delta_e_neutral_max,
    }
    assert measured == pytest.approx(NIKON_D65_DELTA_E[method], abs=DELTA_E_ABS_TOL)
    # The thresholds for the full chain hold with room to spare without rendering.
    assert fit.delta_e_mean <= 2.0 and fit.delta_e_max <= 5.0 and fit.delta_e_neutral_max <= 1.0
    assert colorchecker_reference().names[int(np.argmax(fit.delta_e2000))] == "cyan"


def test_the_fit_is_cached_by_name():
    assert fit_colorchecker_matrix(NIKON, "D65") is fit_colorchecker_matrix(NIKON, "D65")
    fit = fit_colorchecker_matrix(NIKON, "D65")
    with pytest.raises(ValueError, match="read-only"):
        fit.matrix[0, 0] = 1.0


def test_white_balance_makes_the_neutral_patches_neutral_before_the_matrix():
    fit = fit_colorchecker_matrix(NIKON, "D65")
    neutrals = fit.camera_rgb[NEUTRAL_PATCHES]
    # Ohta's greys are not perfectly flat spectra: R, G, B agree within 0.2–0.4 % for white to
    # neutral 5, 2.1 % for neutral 3.5 and 4.5 % for black 2.
    spread = np.ptp(neutrals, axis=1) / neutrals.mean(axis=1)
    assert np.all(spread[:4] < 0.005) and np.all(spread < 0.05)
    np.testing.assert_allclose(fit.gains[1], 1.0)


def test_white_balance_does_not_change_a_free_3x3_fit():
    # M absorbs any diagonal scaling: fitting raw camera RGB gives the same fitted XYZ.
    fit = fit_colorchecker_matrix(NIKON, "D65", method="Cheung 2004")
    raw = fit.camera_rgb / fit.gains
    m_raw = fit_colour_correction_matrix(raw, fit.xyz_reference)
    np.testing.assert_allclose(apply_colour_correction(raw, m_raw), fit.xyz_fitted, atol=1e-12)


def test_a_perfect_white_under_d65_is_y1_at_the_d65_whitepoint():
    ref = colorchecker_reference("D65")
    assert len(ref.names) == 24 and ref.xyz.shape == (24, 3)
    np.testing.assert_allclose(whitepoint_xy("D65"), [0.3127, 0.3290], atol=1e-4)
    # The white patch reflects about 87–90 %: Y just below 1.
    assert 0.85 < ref.xyz[18, 1] < 0.92


def test_fits_work_under_other_illuminants():
    for illuminant in ("A", "D50"):
        fit = fit_colorchecker_matrix(NIKON, illuminant)
        assert fit.delta_e_mean < 1.5 and fit.delta_e_neutral_max < 1.0


def test_camera_rgb_is_proportional_to_the_electron_chain_per_channel():
    # camera_rgb integrates power × sensitivity; the electron chain integrates photons × QE with
    # QE ∝ sensitivity/λ. The two must agree up to one constant per channel.
    ref = colorchecker_reference("D65")
    sens = camera_sensitivities(NIKON)
    wl = sens.wavelengths
    d65 = illuminant_sd("D65").copy().align(sens.shape).values
    reflect = ref.reflectances.copy().align(sens.shape).values.T  # (24, n_λ)
    qe = quantum_efficiency_curves(NIKON, wl, peak_quantum_efficiency=0.6)
    electrons = electrons_from_spectral_irradiance(1e-3 * reflect * d65, wl, 0.01, 4.0, qe)
    ratio = electrons / camera_rgb(ref.reflectances, "D65", NIKON)
    np.testing.assert_allclose(ratio / ratio[0], 1.0, rtol=1e-10)
    assert qe.max() == pytest.approx(0.6)


def test_csv_sensitivities_give_the_same_fit_as_the_dataset(tmp_path):
    sens = camera_sensitivities(NIKON)
    path = tmp_path / "nikon.csv"
    rows = [
        ",".join(repr(float(v)) for v in (w, *rgb))
        for w, rgb in zip(sens.wavelengths, sens.values, strict=True)
    ]
    path.write_text("wavelength_nm, r, g, b\n" + "\n".join(rows) + "\n")
    loaded = load_sensitivities_csv(path)
    np.testing.assert_array_equal(loaded.values, sens.values)
    fit = fit_colorchecker_matrix(path, "D65")
    np.testing.assert_allclose(fit.delta_e2000, fit_colorchecker_matrix(NIKON).delta_e2000, atol=1e-9)
    assert fit is fit_colorchecker_matrix(str(path), "D65")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("wavelength,r,g,b\n400,1,1,1\n500,1,1,1\n", "columns must be wavelength_nm, r, g, b"),
        ("wavelength_nm,r,g\n400,1,1\n500,1,1\n", "columns must be"),
        ("wavelength_nm,r,g,b\n400,1,x,1\n500,1,1,1\n", r":2: g 'x' is not a number"),
        ("wavelength_nm,r,g,b\n400,1,1,1\n400,1,1,1\n", r":3: wavelength_nm must be strictly increasing"),
        ("wavelength_nm,r,g,b\n500,1,1,1\n400,1,1,1\n", "strictly increasing"),
        ("wavelength_nm,r,g,b\n400,1,1,-1\n500,1,1,1\n", r":2: b must be non-negative"),
        ("wavelength_nm,r,g,b\n400,1,1\n500,1,1,1\n", r":2: expected 4 values"),
        ("wavelength_nm,r,g,b\n400,1,1,1\n", "at least two wavelengths"),
        ("wavelength_nm,r,g,b\n400,0,1,1\n500,0,1,1\n", "channel r is zero"),
        ("wavelength_nm,r,g,b\n400,1,nan,1\n500,1,1,1\n", "not finite"),
        ("", "empty"),
    ],
)
def test_bad_sensitivity_csv_is_rejected_naming_the_problem(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        load_sensitivities_csv(path)


def test_a_missing_csv_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        fit_colorchecker_matrix(tmp_path / "missing.csv")


def test_unknown_camera_lists_the_known_ones():
    with pytest.raises(ValueError) as error:
        fit_colorchecker_matrix("Canon 5D")
    for name in colour.MSDS_CAMERA_SENSITIVITIES:
        assert name in str(error.value)


def test_unknown_illuminant_and_method_are_rejected():
    with pytest.raises(ValueError, match="known illuminants: A, B, C, D50"):
        fit_colorchecker_matrix(NIKON, "D66")
    with pytest.raises(ValueError, match="Finlayson 1997, Cheung 2004, Finlayson 2015"):
        fit_colorchecker_matrix(NIKON, "D65", method="Vandermonde")
    with pytest.raises(ValueError, match="Finlayson 1997, Cheung 2004"):
        fit_colour_correction_matrix(np.eye(3), np.eye(3), method="Vandermonde")


@pytest.mark.parametrize("illuminant", ["A", "D50", "FL2", "D65"])
def test_the_default_fit_maps_the_perfect_white_exactly_to_the_illuminant_white(illuminant):
    """Finlayson & Drew 1997: M·(1, 1, 1) = the perfect white's XYZ, to rounding (1e-12)."""
    fit = fit_colorchecker_matrix(NIKON, illuminant)
    assert fit.method == "Finlayson 1997"
    np.testing.assert_allclose(fit.matrix @ np.ones(3), white_xyz(illuminant), atol=1e-12)
    # The constraint costs little: the mean over the 24 patches stays within 0.1 of Cheung's.
    free = fit_colorchecker_matrix(NIKON, illuminant, method="Cheung 2004")
    assert fit.delta_e_mean <= free.delta_e_mean + 0.1, (fit.delta_e_mean, free.delta_e_mean)
    with pytest.raises(ValueError, match="white_target_xyz"):
        fit_colour_correction_matrix(fit.camera_rgb, fit.xyz_reference, method="Finlayson 1997")


@pytest.mark.parametrize("illuminant", ["A", "D50", "FL2"])
def test_bradford_adapts_each_illuminant_white_to_srgb_white(illuminant):
    """The one XYZ → sRGB path: the illuminant's white → (1, 1, 1) (sRGB's rounded IEC matrix
    leaves 2e-4); without adaptation the white under A is orange (1.85, 0.83, 0.23)."""
    rgb = xyz_to_linear_srgb(white_xyz(illuminant), whitepoint_xy(illuminant))
    np.testing.assert_allclose(rgb, 1.0, atol=2e-4)
    record = chromatic_adaptation_record(whitepoint_xy(illuminant))
    assert record["transform"] == "Bradford" and record["to_white_xy"] == [0.3127, 0.329]
    # The matrix is colour-science's Bradford von Kries transform, composed with sRGB's.
    expected = colour.XYZ_to_RGB(
        white_xyz(illuminant) * 0.5,
        "sRGB",
        illuminant=whitepoint_xy(illuminant),
        chromatic_adaptation_transform="Bradford",
    )
    np.testing.assert_allclose(
        xyz_to_linear_srgb(white_xyz(illuminant) * 0.5, whitepoint_xy(illuminant)), expected, atol=1e-9
    )


def test_delta_e2000_matches_sharma_2005_test_data():
    # Sharma, Wu & Dalal (2005), Table 1, pair 1: ΔE00 = 2.0425 (CIELAB under the same white).
    wp = whitepoint_xy("D65")
    xyz_1 = colour.Lab_to_XYZ([50.0, 2.6772, -79.7751], wp)
    xyz_2 = colour.Lab_to_XYZ([50.0, 0.0, -82.7485], wp)
    assert float(delta_e2000_from_xyz(xyz_1, xyz_2, "D65")) == pytest.approx(2.0425, abs=1e-4)


def test_srgb_encoding_of_white_black_and_18_percent_grey():
    white = colour.xy_to_XYZ(whitepoint_xy("D65"))
    np.testing.assert_allclose(xyz_to_srgb_encoded(white), 1.0, atol=2e-4)
    np.testing.assert_allclose(xyz_to_srgb_encoded(np.zeros(3)), 0.0, atol=1e-12)
    # 1.055 × 0.18^(1/2.4) − 0.055 = 0.4614
    np.testing.assert_allclose(xyz_to_srgb_encoded(0.18 * white), 0.4614, atol=3e-4)
    assert xyz_to_srgb_encoded(3.0 * white, clip=True).max() == 1.0


def test_an_array_of_reflectances_needs_its_wavelengths():
    with pytest.raises(ValueError, match="wavelengths_nm"):
        camera_rgb(np.ones((2, 5)), "D65", NIKON)
    wl = np.linspace(400.0, 700.0, 5)
    rgb = camera_rgb(np.ones((2, 5)), "D65", NIKON, wavelengths_nm=wl)
    assert rgb.shape == (2, 3)
