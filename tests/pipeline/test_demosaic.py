"""Demosaicing quality: CPSNR of each method against the full-colour original.

docs/physics.md: on natural images Menon 2007 > Malvar 2004 > bilinear by about 1–2 dB and 3–4 dB
(astronaut: 36.1 / 34.5 / 30.4 dB). Measured here on the fixture's dead-leaves texture (256×256,
seed 1, 10 % chroma, 0.5 px blur), over the four patterns: bilinear 25.80–25.84, Malvar
30.32–30.36, Menon 31.53–31.58 dB. Over seeds 0–5 and the four patterns the gaps range over
0.84–1.53 dB (Menon − Malvar) and 4.42–4.64 dB (Malvar − bilinear); the thresholds below sit
under those ranges. Blurring the texture more lets Malvar overtake Menon (σ = 0.8 px: 32.2 /
38.0 / 37.1 dB; σ = 1.2 px: 37.1 / 42.1 / 40.0 dB): rendering, which smooths a texture, narrows
the gaps in the issue's table the same way.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.pipeline.cfa import PATTERNS, mosaic
from lenssim.pipeline.demosaic import CPSNR_BORDER_PX, DEMOSAICING_METHODS, cpsnr, demosaic

#: Menon 2007 must beat Malvar 2004 by this much on the natural image (measured 0.84–1.53 dB on
#: dead leaves over seeds and patterns, 1.6 dB on the astronaut).
MENON_OVER_MALVAR_DB = 0.5
#: Malvar 2004 over bilinear: the issue's "at least 3 dB" (measured 4.4–4.6 dB, 4.1 dB astronaut).
MALVAR_OVER_BILINEAR_DB = 3.0
#: On a smooth 128×128 image every method is nearly exact (measured bilinear 57.1, Malvar 51.4,
#: Menon 43.6 dB). The ranking reverses there: the test image's channels are uncorrelated
#: sinusoids, and Malvar's and Menon's inter-channel corrections assume correlated channels.
SMOOTH_MIN_CPSNR_DB = 40.0


@pytest.fixture(scope="module")
def natural_scores(natural_image):
    name, rgb = natural_image
    raw = mosaic(rgb, "RGGB")
    return name, {m: cpsnr(rgb, demosaic(raw, "RGGB", m)) for m in DEMOSAICING_METHODS}


def test_menon_beats_malvar_which_beats_bilinear_by_3db_on_a_natural_image(natural_scores):
    name, db = natural_scores
    assert db["menon2007"] > db["malvar2004"] + MENON_OVER_MALVAR_DB, (name, db)
    assert db["malvar2004"] > db["bilinear"] + MALVAR_OVER_BILINEAR_DB, (name, db)


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("method", DEMOSAICING_METHODS)
def test_every_method_reconstructs_a_smooth_image(pattern, method, smooth_image):
    rgb = smooth_image((128, 128))
    assert cpsnr(rgb, demosaic(mosaic(rgb, pattern), pattern, method)) > SMOOTH_MIN_CPSNR_DB


@pytest.mark.parametrize("method", DEMOSAICING_METHODS)
def test_a_flat_field_stays_flat_inside_the_border(method):
    # colour-demosaicing convolves with reflected borders, which double-count the edge sites:
    # the outer pixels are wrong even on a flat field, hence the border that cpsnr excludes.
    out = demosaic(np.full((24, 24), 0.3), "GRBG", method)
    b = CPSNR_BORDER_PX
    np.testing.assert_allclose(out[b:-b, b:-b], 0.3)


@pytest.mark.parametrize("method", ["bilinear", "malvar2004"])
def test_linear_methods_keep_the_measured_value_at_each_interior_site(method, smooth_image):
    rgb = smooth_image((32, 32))
    raw = mosaic(rgb, "BGGR")
    out = demosaic(raw, "BGGR", method)
    b = CPSNR_BORDER_PX
    np.testing.assert_allclose(mosaic(out, "BGGR")[b:-b, b:-b], raw[b:-b, b:-b], atol=1e-12)


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("method", DEMOSAICING_METHODS)
def test_a_pure_colour_field_demosaics_to_that_colour(pattern, method):
    # A wrong site layout would put the red field's signal into green or blue.
    for channel in range(3):
        rgb = np.zeros((24, 24, 3))
        rgb[..., channel] = 0.7
        out = demosaic(mosaic(rgb, pattern), pattern, method)
        b = CPSNR_BORDER_PX
        np.testing.assert_allclose(out[b:-b, b:-b], rgb[b:-b, b:-b], atol=1e-9)


def test_no_cfa_is_passed_through(smooth_image):
    rgb = smooth_image((8, 8))
    np.testing.assert_array_equal(demosaic(rgb, "none"), rgb)


def test_unknown_method_is_rejected_with_the_known_ones_listed():
    with pytest.raises(ValueError, match="bilinear, malvar2004, menon2007"):
        demosaic(np.zeros((8, 8)), "RGGB", method="ahd")
    with pytest.raises(ValueError, match="known patterns"):
        demosaic(np.zeros((8, 8)), "XYZW")
    with pytest.raises(ValueError, match="2-D mosaic"):
        demosaic(np.zeros((8, 8, 3)), "RGGB")


def test_method_names_are_case_insensitive(smooth_image):
    raw = mosaic(smooth_image((16, 16)), "RGGB")
    np.testing.assert_array_equal(demosaic(raw, "RGGB", "Malvar2004"), demosaic(raw, "RGGB", "malvar2004"))


def test_cpsnr_is_40_db_for_an_error_of_one_percent_of_peak():
    ref = np.zeros((32, 32, 3))
    assert cpsnr(ref, ref + 0.01) == pytest.approx(40.0)
    assert cpsnr(ref * 255, ref * 255 + 2.55, peak=255.0) == pytest.approx(40.0)
    assert cpsnr(ref, ref) == float("inf")


def test_cpsnr_ignores_the_border():
    ref = np.zeros((32, 32, 3))
    test = ref.copy()
    test[:CPSNR_BORDER_PX] = 1.0  # errors only inside the excluded border
    assert cpsnr(ref, test) == float("inf")
    assert cpsnr(ref, test, border_px=0) < 10.0


def test_cpsnr_rejects_mismatched_images():
    with pytest.raises(ValueError, match="same H×W×3"):
        cpsnr(np.zeros((8, 8, 3)), np.zeros((8, 9, 3)))
    with pytest.raises(ValueError, match="border_px"):
        cpsnr(np.zeros((8, 8, 3)), np.zeros((8, 8, 3)), border_px=4)
