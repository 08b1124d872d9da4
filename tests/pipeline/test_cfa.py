"""Bayer layout: the pattern name reads the top-left 2×2 block row by row (docs/contributing.md)."""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.pipeline.cfa import (
    NO_CFA,
    PATTERNS,
    cfa_colour_image,
    cfa_masks,
    mosaic,
    pattern_channels,
    validate_pattern,
)

CHANNELS = "RGB"
SHAPE = (6, 8)


def _pure(channel: int, shape=SHAPE) -> np.ndarray:
    rgb = np.zeros((*shape, 3))
    rgb[..., channel] = 1.0
    return rgb


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("channel", range(3))
def test_pure_colour_lights_only_its_own_sites(pattern, channel):
    raw = mosaic(_pure(channel), pattern)
    rows, cols = np.indices(SHAPE)
    # The filter at (row, col) is the letter at 2·(row mod 2) + (col mod 2) of the name.
    letter = np.array(list(pattern))[2 * (rows % 2) + cols % 2]
    np.testing.assert_array_equal(raw == 1.0, letter == CHANNELS[channel])
    np.testing.assert_array_equal(raw[letter != CHANNELS[channel]], 0.0)


def test_rggb_has_red_top_left_and_blue_at_one_one():
    masks = cfa_masks((2, 2), "RGGB")
    assert masks[0, 0, 0] and masks[1, 1, 2] and masks[0, 1, 1] and masks[1, 0, 1]


@pytest.mark.parametrize("pattern", PATTERNS)
def test_masks_give_each_pixel_exactly_one_filter_half_of_them_green(pattern):
    masks = cfa_masks(SHAPE, pattern)
    assert masks.shape == (*SHAPE, 3)
    np.testing.assert_array_equal(masks.sum(axis=-1), 1)
    n = SHAPE[0] * SHAPE[1]
    assert masks.sum(axis=(0, 1)).tolist() == [n // 4, n // 2, n // 4]
    block = pattern_channels(pattern)
    np.testing.assert_array_equal(np.argmax(masks[:2, :2], axis=-1), block)


@pytest.mark.parametrize("pattern", PATTERNS)
def test_colour_view_puts_each_value_in_its_filter_colour(pattern):
    raw = np.arange(1.0, 1.0 + SHAPE[0] * SHAPE[1]).reshape(SHAPE)
    view = cfa_colour_image(raw, pattern)
    masks = cfa_masks(SHAPE, pattern)
    np.testing.assert_array_equal(view.sum(axis=-1), raw)
    np.testing.assert_array_equal(view > 0, masks)


def test_no_cfa_passes_the_full_colour_image_through():
    rgb = np.random.default_rng(0).random((*SHAPE, 3))
    np.testing.assert_array_equal(mosaic(rgb, NO_CFA), rgb)
    np.testing.assert_array_equal(cfa_colour_image(rgb, "none"), rgb)
    with pytest.raises(ValueError, match="H×W×3"):
        cfa_colour_image(rgb[..., 0], "none")


def test_unknown_pattern_is_rejected_with_the_known_ones_listed():
    with pytest.raises(ValueError) as error:
        mosaic(np.zeros((*SHAPE, 3)), "RGBW")
    for name in (*PATTERNS, "none"):
        assert name in str(error.value)
    with pytest.raises(ValueError, match="RGGB, BGGR, GRBG, GBRG$"):
        cfa_masks(SHAPE, "none")
    assert validate_pattern("gbrg") == "GBRG"


def test_mosaic_rejects_images_that_are_not_rgb():
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        mosaic(np.zeros(SHAPE), "RGGB")
    with pytest.raises(ValueError, match="2-D mosaic"):
        cfa_colour_image(np.zeros((*SHAPE, 3)), "RGGB")
