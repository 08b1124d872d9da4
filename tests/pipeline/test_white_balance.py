"""White balance gains: a neutral reads R = G = B afterwards, and green keeps gain 1."""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.pipeline.cfa import PATTERNS, mosaic, pattern_channels
from lenssim.pipeline.demosaic import cpsnr, demosaic
from lenssim.pipeline.white_balance import (
    NoLightError,
    apply_gains,
    apply_gains_mosaic,
    gains_from_illuminant,
    gains_gray_world,
    gains_gray_world_mosaic,
    highlight_clip_level,
)

#: A white's electrons in the RGB stand-in are ∝ λ_c (610, 540, 465 nm): the raw's colour cast.
STAND_IN_CAST = np.array([610.0, 540.0, 465.0]) / 540.0


def test_illuminant_gains_make_the_white_neutral_with_green_unchanged():
    white = np.array([0.31, 0.62, 0.45])
    gains = gains_from_illuminant(white)
    assert gains[1] == 1.0
    np.testing.assert_allclose(apply_gains(white, gains), 0.62)


def test_gray_world_undoes_a_colour_cast_of_a_grey_scene():
    rng = np.random.default_rng(0)
    grey = rng.uniform(0.1, 0.9, size=(32, 32, 1)) * np.ones(3)
    cast = np.array([1.6, 1.0, 0.7])
    gains = gains_gray_world(grey * cast)
    np.testing.assert_allclose(gains, 1.0 / cast)
    np.testing.assert_allclose(apply_gains(grey * cast, gains), grey)


def test_gray_world_ignores_non_finite_pixels():
    img = np.ones((4, 4, 3)) * [0.2, 0.4, 0.8]
    img[0, 0] = np.nan
    np.testing.assert_allclose(gains_gray_world(img), [2.0, 1.0, 0.5])


def test_gains_broadcast_over_any_leading_shape():
    assert apply_gains(np.ones((2, 3, 4, 3)), [1.0, 2.0, 3.0]).shape == (2, 3, 4, 3)


@pytest.mark.parametrize(
    ("gains", "message"),
    [([1.0, 1.0], "three components"), ([1.0, 0.0, 1.0], "positive"), ([1.0, np.inf, 1.0], "finite")],
)
def test_bad_gains_are_rejected(gains, message):
    with pytest.raises(ValueError, match=message):
        apply_gains(np.ones((2, 2, 3)), gains)


def test_a_white_with_a_dead_channel_has_no_gains():
    with pytest.raises(ValueError, match="positive in every channel"):
        gains_from_illuminant([0.5, 1.0, 0.0])
    with pytest.raises(ValueError, match="three channels"):
        gains_gray_world(np.ones((4, 4)))


def test_gray_world_on_a_black_image_names_the_dark_channels_instead_of_dividing_by_zero():
    with pytest.raises(NoLightError, match=r"the image is black \(mean R, G, B ≤ 0\)"):
        gains_gray_world(np.zeros((4, 4, 3)))
    img = np.zeros((4, 4, 3))
    img[..., 1] = 0.5
    with pytest.raises(NoLightError, match=r"mean R, B ≤ 0"):
        gains_gray_world(img)
    assert issubclass(NoLightError, ValueError)


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("shape", [(4, 6), (5, 7)])
def test_mosaic_gains_multiply_each_site_by_its_own_channel(pattern, shape):
    gains = np.array([2.0, 1.0, 3.0])
    out, n_clipped = apply_gains_mosaic(np.ones(shape), pattern, gains)
    block = pattern_channels(pattern)
    expected = gains[np.tile(block, (3, 4))[: shape[0], : shape[1]]]
    np.testing.assert_array_equal(out, expected)
    assert n_clipped == 0
    # The same as balancing the full-colour image and then taking the mosaic.
    rgb = np.random.default_rng(4).uniform(0.1, 1.0, shape + (3,))
    np.testing.assert_allclose(
        apply_gains_mosaic(mosaic(rgb, pattern), pattern, gains)[0], mosaic(apply_gains(rgb, gains), pattern)
    )


def test_mosaic_gains_without_a_cfa_are_the_rgb_gains():
    rgb = np.random.default_rng(2).uniform(0.0, 1.0, (3, 4, 3))
    np.testing.assert_array_equal(
        apply_gains_mosaic(rgb, "none", [2.0, 1.0, 0.5])[0], apply_gains(rgb, [2.0, 1.0, 0.5])
    )


def test_gray_world_on_the_mosaic_is_gray_world_on_the_image_it_samples():
    """With each 2×2 block of one colour the sites of a channel sample the image's channel
    exactly, so the mosaic's site means are the image's means: the gains agree to rounding. A
    grey scene under a cast gets 1/cast back (green = 1), for every pattern."""
    rng = np.random.default_rng(7)
    blocks = rng.uniform(0.1, 1.0, (8, 8, 3))
    img = np.repeat(np.repeat(blocks, 2, axis=0), 2, axis=1) * STAND_IN_CAST
    for pattern in PATTERNS:
        np.testing.assert_allclose(
            gains_gray_world_mosaic(mosaic(img, pattern), pattern), gains_gray_world(img)
        )
    grey = np.full((6, 6, 3), 0.3) * STAND_IN_CAST
    np.testing.assert_allclose(gains_gray_world_mosaic(mosaic(grey, "GBRG"), "GBRG"), 1.0 / STAND_IN_CAST)
    np.testing.assert_allclose(gains_gray_world_mosaic(grey, "none"), 1.0 / STAND_IN_CAST)


def test_gray_world_on_a_black_mosaic_names_the_dark_channels():
    raw = mosaic(np.dstack([np.zeros((4, 4)), np.ones((4, 4)), np.zeros((4, 4))]), "RGGB")
    with pytest.raises(NoLightError, match=r"mean R, B ≤ 0"):
        gains_gray_world_mosaic(raw, "RGGB")
    raw[0, 0] = np.nan  # the only finite red sites are black; NaN ones are ignored
    with pytest.raises(NoLightError, match="mean R, B"):
        gains_gray_world_mosaic(raw, "RGGB")


def test_saturated_sites_of_every_channel_clip_to_one_level_so_highlights_stay_neutral():
    """dcraw's scale_colors: after the gains every site is clipped at S·min(g). A mosaic
    saturated everywhere (S = 4000 DN) reads S·min(g) at every site; without the clip it would
    read S·g_c, a pink highlight (R and B above G)."""
    gains = 1.0 / STAND_IN_CAST  # (0.885, 1, 1.161): red has the smallest gain
    level = highlight_clip_level(4000.0, gains)
    out, n_clipped = apply_gains_mosaic(np.full((6, 6), 4000.0), "RGGB", gains, level)
    np.testing.assert_allclose(out, 4000.0 * gains.min())
    assert n_clipped == 27  # the green and blue sites, 3 of 4
    rgb = demosaic(out, "RGGB", "malvar2004")
    np.testing.assert_allclose(rgb, 4000.0 * gains.min())
    # Below the level nothing moves, and read noise under black (negative) is kept.
    low = np.array([[-3.0, 10.0], [10.0, 100.0]])
    assert (
        apply_gains_mosaic(low, "RGGB", gains, level)[0].tolist()
        == (low * [[gains[0], 1], [1, gains[2]]]).tolist()
    )


def test_balancing_before_demosaicing_commutes_with_bilinear_and_helps_malvar_and_menon(natural_image):
    """Bilinear interpolates each channel from its own sites, so diagonal gains commute with it
    (equal to rounding). Malvar 2004 and Menon 2007 borrow the other channels' detail on the
    assumption that the channels are on one scale; under the stand-in's cast balancing first
    scores higher against the balanced truth (measured on the fixture's astronaut, sRGB-encoded
    values: Malvar 34.24 vs 34.03 dB, Menon 35.87 vs 35.51 dB; on dead leaves 30.37 vs 29.97 and
    31.58 vs 31.01 dB)."""
    name, img = natural_image
    raw = mosaic(img * STAND_IN_CAST, "RGGB")
    gains = 1.0 / STAND_IN_CAST
    scores = {}
    for method in ("bilinear", "malvar2004", "menon2007"):
        first = demosaic(apply_gains_mosaic(raw, "RGGB", gains)[0], "RGGB", method)
        after = apply_gains(demosaic(raw, "RGGB", method), gains)
        scores[method] = (cpsnr(img, first), cpsnr(img, after))
        if method == "bilinear":
            np.testing.assert_allclose(first, after, rtol=1e-12, atol=1e-15)
    print(f"\n{name}: CPSNR (balance first, balance after) {scores}")
    for method in ("malvar2004", "menon2007"):
        assert scores[method][0] > scores[method][1], (method, scores[method])
