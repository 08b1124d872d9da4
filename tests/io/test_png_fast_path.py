"""The preview encoder's table path (whole-number images, a raw mosaic in DN) is bit-identical to
encoding every pixel, and lenssim's own PNG encoder (:func:`lenssim.io.png.encode_png`) writes
files that Pillow decodes to the same pixels and text, with every row filter it may choose.

The reference is the per-pixel rule of :func:`lenssim.io.png.to_srgb8` written out here:
round(255 · sRGB(clip(s · v, 0, 1))), IEC 61966-2-1 (the same oracle as tests/io/test_png.py).
"""

from __future__ import annotations

import io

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


def _idat_filters(data: bytes) -> set[int]:
    """The filter byte of every row of a PNG written by encode_png (one IDAT chunk)."""
    import zlib

    at = data.index(b"IDAT")
    length = int.from_bytes(data[at - 4 : at], "big")
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    bpp = 3 if data[25] == 2 else 1
    raw = zlib.decompress(data[at + 4 : at + 4 + length])
    assert len(raw) == height * (1 + width * bpp)
    return {raw[r * (1 + width * bpp)] for r in range(height)}


@pytest.mark.parametrize(
    ("name", "make", "expected_filter"),
    [
        # sparse noise (like a raw mosaic preview): neighbours only add residuals
        (
            "sparse noise",
            lambda y, x, rng: rng.integers(0, 256, size=y.shape) * (rng.random(y.shape) < 0.1),
            0,
        ),
        ("horizontal ramp", lambda y, x, rng: 3 * x + (y % 2) * 101, 1),  # each byte = the left one + 3
        ("vertical ramp", lambda y, x, rng: 2 * y + (x * 37) % 256, 2),  # each row = the one above + 2
    ],
)
@pytest.mark.parametrize("grey", [False, True])
def test_encode_png_each_filter_decodes_to_the_same_pixels(name, make, expected_filter, grey):
    rng = np.random.default_rng(3)
    h, w = 37, 53
    y, x = np.mgrid[0:h, 0:w]
    if grey:
        pixels = (make(y, x, rng) % 256).astype(np.uint8)
    else:  # three planes of the same kind (each drawn afresh for the noise)
        pixels = np.stack([make(y, x, rng) % 256 for _ in range(3)], axis=-1).astype(np.uint8)
    data = png.encode_png(pixels)
    assert _idat_filters(data) == {expected_filter}, name
    with Image.open(io.BytesIO(data)) as im:
        assert im.mode == ("L" if grey else "RGB")
        assert np.array_equal(np.asarray(im), pixels)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7, 3), (5, 1, 3), (7, 9), (8, 8, 3)])
def test_encode_png_small_images(shape):
    pixels = np.random.default_rng(4).integers(0, 256, size=shape, dtype=np.uint8)
    with Image.open(io.BytesIO(png.encode_png(pixels))) as im:
        assert np.array_equal(np.asarray(im), pixels)


def test_encode_png_text_reads_back_as_pillow_writes_it():
    from PIL import PngImagePlugin

    text = {
        "lenssim:exposure_scale": "0.5",
        "lenssim:exposure_rule": "XYZ → sRGB × 1/P99(Y)",
        "latin": "café",
    }
    pixels = np.zeros((4, 4, 3), dtype=np.uint8)
    info = PngImagePlugin.PngInfo()
    for k, v in text.items():
        info.add_text(k, v)
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG", pnginfo=info)
    with Image.open(io.BytesIO(png.encode_png(pixels, text))) as ours, Image.open(buffer) as pillows:
        assert dict(ours.text) == dict(pillows.text) == text


def test_encode_png_refuses_other_layouts():
    with pytest.raises(ValueError, match=r"\(H, W, 3\) or \(H, W\)"):
        png.encode_png(np.zeros((2, 2, 4), dtype=np.uint8))


def _colour_path(mosaic: np.ndarray, pattern: str, scale: float | None):
    """The preview as write_png made it from the colour image (cfa_colour_image), the oracle."""
    from lenssim.pipeline.cfa import cfa_colour_image

    colour = cfa_colour_image(mosaic, pattern)
    used = png.preview_scale(colour) if scale is None else scale
    return png.to_srgb8(colour, used), used


@pytest.mark.parametrize("pattern", ["RGGB", "BGGR", "GRBG", "GBRG"])
@pytest.mark.parametrize("kind", ["whole DN", "fractional", "with negatives"])
@pytest.mark.parametrize("scale", [None, 1 / 3000])
def test_mosaic_preview_equals_the_colour_image_path_bit_for_bit(pattern, kind, scale):
    """mosaic_to_srgb8 works on the H×W sites: the same codes and the same exposure factor
    (luminance = value × its channel's weight, the two zero channels adding exactly nothing),
    odd sizes included."""
    from lenssim.pipeline.cfa import pattern_channels

    rng = np.random.default_rng(len(pattern) + len(kind))
    mosaic = rng.uniform(0.0, 4095.0, size=(67, 91))
    if kind == "whole DN":
        mosaic = np.round(mosaic)
    elif kind == "with negatives":
        mosaic -= 300.0
    expected, expected_scale = _colour_path(mosaic, pattern, scale)
    got, got_scale = png.mosaic_to_srgb8(mosaic, pattern_channels(pattern), scale)
    print(f"{pattern} {kind}: scale {got_scale!r} vs {expected_scale!r}")
    assert got_scale == expected_scale
    assert got.dtype == np.uint8 and np.array_equal(got, expected)


def test_mosaic_preview_with_non_finite_values_goes_through_the_colour_image():
    mosaic = np.arange(48.0).reshape(6, 8)
    mosaic[2, 3], mosaic[4, 4] = np.nan, np.inf
    got, scale = png.mosaic_to_srgb8(mosaic, np.array([[0, 1], [1, 2]]))
    colour = png._colour_image(mosaic, np.array([[0, 1], [1, 2]]))
    assert scale == png.preview_scale(colour)
    assert np.array_equal(got, png.to_srgb8(colour, scale))


def test_write_mosaic_png_writes_what_write_png_writes_of_the_colour_image(tmp_path):
    from lenssim.pipeline.cfa import cfa_colour_image, pattern_channels

    mosaic = np.round(np.random.default_rng(5).uniform(0, 1023, size=(40, 30)))
    scale = png.write_mosaic_png(tmp_path / "m.png", mosaic, pattern_channels("RGGB"), level=1)
    used = png.write_png(tmp_path / "c.png", cfa_colour_image(mosaic, "RGGB"))
    assert scale == used
    with Image.open(tmp_path / "m.png") as m, Image.open(tmp_path / "c.png") as c:
        assert np.array_equal(np.asarray(m), np.asarray(c)) and dict(m.text) == dict(c.text)


@pytest.mark.parametrize(
    "mosaic, channels, message",
    [
        (np.zeros((4, 4, 3)), [[0, 1], [1, 2]], "mosaic"),
        (np.zeros((0, 4)), [[0, 1], [1, 2]], "mosaic"),
        (np.zeros((4, 4)), [[0, 1, 2]], "channels"),
        (np.zeros((4, 4)), [[0, 1], [1, 3]], "channels"),
    ],
)
def test_mosaic_preview_refuses_other_layouts(mosaic, channels, message):
    with pytest.raises(ValueError, match=message):
        png.mosaic_to_srgb8(mosaic, np.array(channels))
