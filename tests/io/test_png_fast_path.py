"""The preview encoder's table path (whole-number images, a raw mosaic in DN) is bit-identical to
encoding every pixel, and the PNG settings keep files lossless.

The reference is the per-pixel rule of :func:`lenssim.io.png.to_srgb8` written out here:
round(255 · sRGB(clip(s · v, 0, 1))), IEC 61966-2-1 (the same oracle as tests/io/test_png.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from lenssim.io import png


def _per_pixel(image: np.ndarray, scale: float) -> np.ndarray:
    x = np.clip(
        np.nan_to_num(np.asarray(image, dtype=np.float64) * scale, nan=0.0, posinf=1.0, neginf=0.0), 0, 1
    )
    v = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0031308), 1 / 2.4) - 0.055)
    return np.round(255.0 * v).astype(np.uint8)


@pytest.mark.parametrize("top", [1, 255, 4095, 65535])
def test_whole_number_image_uses_the_table_and_matches_every_pixel(top):
    rng = np.random.default_rng(top)
    image = rng.integers(0, top + 1, size=(96, 128, 3)).astype(np.float64)
    image[0, 0, 0] = top  # the brightest level is present
    assert png._whole_number_levels(image) == (top + 1 if 4 * (top + 1) <= image.size else None)
    scale = 1.0 / (0.9 * top)
    got = png.to_srgb8(image, scale)
    print(f"levels up to {top}: {np.count_nonzero(got != _per_pixel(image, scale))} pixels differ")
    assert np.array_equal(got, _per_pixel(image, scale))


def test_every_code_boundary_is_reproduced_by_the_table():
    # All 65536 levels at a scale that puts code boundaries between neighbouring levels.
    image = np.tile(np.arange(2**16, dtype=np.float64), 6).reshape(512, 256, 3)
    assert png._whole_number_levels(image) == 2**16
    for scale in (1 / 65535, 1 / 4000, 3.7e-5):
        assert np.array_equal(png.to_srgb8(image, scale), _per_pixel(image, scale))


@pytest.mark.parametrize(
    "make",
    [
        lambda a: a + 0.5,  # not whole numbers
        lambda a: a - 1.0,  # negative values
        lambda a: a * 1e6,  # beyond the table
        lambda a: np.where(a == 3, np.nan, a),  # NaN inside
        lambda a: np.where(a == 3, np.inf, a),  # infinity inside
    ],
)
def test_other_images_take_the_per_pixel_path_with_the_same_codes(make):
    base = np.random.default_rng(1).integers(0, 200, size=(64, 64, 3)).astype(np.float64)
    image = make(base)
    assert png._whole_number_levels(image) is None
    assert np.array_equal(png.to_srgb8(image, 1 / 150), _per_pixel(image, 1 / 150))


def test_png_settings_round_trip_pixels_and_text(tmp_path):
    rng = np.random.default_rng(2)
    pixels = rng.integers(0, 256, size=(48, 64, 3), dtype=np.uint8)
    png.write_png_pixels(tmp_path / "p.png", pixels, {"lenssim:exposure_rule": "scale × 2 → white"})
    with Image.open(tmp_path / "p.png") as im:
        assert np.array_equal(np.asarray(im), pixels)
        assert im.text["lenssim:exposure_rule"] == "scale × 2 → white"
