"""How a sensor pipeline's files are encoded (issue 11 §2; docs/outputs.md, "Compression"):
``raw.exr`` and ``demosaiced.exr`` uncompressed float32, ``raw.png`` stored (zlib level 0) with
the same pixels as the colour-mosaic preview, ``image.png`` stored where deflate saves little;
each file read back by OpenEXR, Pillow and imageio with exactly the pixels given; the marker's
digests are the SHA-256 of the files as read back; the same inputs give the same bytes."""

from __future__ import annotations

import hashlib
import io
import json
import subprocess
import sys
import zlib
from pathlib import Path
from types import SimpleNamespace

import imageio.v3 as iio
import numpy as np
import OpenEXR
import pytest
from PIL import Image

from lenssim.io import outputs, png
from lenssim.io.atomic import MARKER_NAME, atomic_output_dir
from lenssim.io.exr import read_exr
from lenssim.pipeline.cfa import cfa_colour_image

#: 128 rows: the smallest image whose PNG gets the compressibility probe (4 × 32 rows).
H, W = 128, 96
BLACK_DN = 64.0
RNG = np.random.default_rng(11)
SENSOR = SimpleNamespace(
    raw_dn=np.round(RNG.uniform(0.0, 4095.0, (H, W))),  # whole DN, some below the black level
    camera_rgb=RNG.random((H, W, 3)) * 1000.0,
    srgb8=RNG.integers(0, 256, (H, W, 3), dtype=np.uint8),  # noise: deflate saves nothing
)
RECORD = {
    "sensor": {
        "cfa": "GRBG",
        "noise": {"black_level_dn": BLACK_DN},
        "demosaic": "bilinear",
        "white_balance": {"gains": [2.0, 1.0, 1.5]},
    },
    "png_exposure": {"scale": 1.0, "png_rule": "explicit"},
}


def _write(out: Path) -> dict[str, bytes]:
    with atomic_output_dir(out) as staging, outputs._Writer(staging, out, 0) as write:
        outputs._write_sensor_outputs(write, SENSOR, RECORD, {"lenssim:spp": 4})
    return {p.name: p.read_bytes() for p in out.iterdir()}


def _idat(data: bytes) -> bytes:
    """The concatenated IDAT payload of a PNG file (the zlib stream)."""
    out, pos = b"", 8
    while pos < len(data):
        size = int.from_bytes(data[pos : pos + 4], "big")
        if data[pos + 4 : pos + 8] == b"IDAT":
            out += data[pos + 8 : pos + 8 + size]
        pos += 12 + size
    return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> tuple[Path, dict[str, bytes]]:
    out = tmp_path_factory.mktemp("enc") / "out"
    return out, _write(out)


def test_sensor_exrs_are_uncompressed_float32_and_read_back_exactly(folder):
    out, _ = folder
    for name, expected in (("raw.exr", SENSOR.raw_dn), ("demosaiced.exr", SENSOR.camera_rgb)):
        exr = OpenEXR.File(str(out / name), separate_channels=True)
        assert exr.header()["compression"] == OpenEXR.NO_COMPRESSION, name
        assert all(c.type() == OpenEXR.FLOAT for c in exr.channels().values()), name
        pixels, _ = read_exr(out / name)
        assert np.array_equal(pixels, expected.astype(np.float32)), name


def test_raw_png_is_stored_with_the_pixels_of_the_colour_mosaic_preview(folder):
    """The preview is to_srgb8 of the mosaic in its filter colours, exposed by preview_scale
    (the path write_png took before the H×W shortcut), kept whole by zlib level 0."""
    out, files = folder
    colour = np.maximum(cfa_colour_image(SENSOR.raw_dn - BLACK_DN, "GRBG"), 0.0)
    scale = png.preview_scale(colour)
    expected = png.to_srgb8(colour, scale)
    idat = _idat(files["raw.png"])
    print(f"raw.png IDAT {len(idat)} B for {H * (1 + 3 * W)} B of rows")
    assert len(idat) >= H * (1 + 3 * W)  # stored: nothing saved, nothing spent
    assert len(zlib.decompress(idat)) == H * (1 + 3 * W)
    with Image.open(out / "raw.png") as im:
        assert im.mode == "RGB" and np.array_equal(np.asarray(im), expected)
        assert im.text[png.EXPOSURE_SCALE_KEY] == repr(scale)
    assert np.array_equal(iio.imread(out / "raw.png"), expected)


def test_a_noisy_image_png_is_stored_and_reads_back_exactly(folder):
    out, files = folder
    assert len(_idat(files["image.png"])) >= H * (1 + 3 * W)
    with Image.open(out / "image.png") as im:
        assert np.array_equal(np.asarray(im), SENSOR.srgb8)
    assert np.array_equal(iio.imread(out / "image.png"), SENSOR.srgb8)


def test_a_smooth_preview_is_still_compressed():
    """The probe stores only what deflate cannot shrink below PNG_STORE_ABOVE: a gradient
    (every row the one above plus one) halves at least."""
    ramp = (np.arange(H)[:, None, None] + np.arange(W)[None, :, None] + np.zeros(3)).astype(np.uint8)
    data = png.encode_png(ramp)
    print(f"ramp: {len(_idat(data))} B of {ramp.nbytes} B")
    assert len(_idat(data)) < 0.5 * ramp.nbytes
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(data))), ramp)


def test_a_preview_noisy_only_in_its_middle_is_still_compressed():
    """The probe's rows are spread over the image: a render smooth at the top and bottom with a
    noisy band across the middle (a defocused background at few spp) is not judged by the band
    alone, as a probe of the 32 middle rows judged depth_of_field at 16 spp (stored, 1.18 MB,
    where zlib gives 0.80 MB)."""
    ramp = (np.arange(H)[:, None, None] + np.arange(W)[None, :, None] + np.zeros(3)).astype(np.uint8)
    band = ramp.copy()
    band[H // 2 - 24 : H // 2 + 24] = RNG.integers(0, 256, (48, W, 3), dtype=np.uint8)
    data = png.encode_png(band)
    print(f"band: {len(_idat(data))} B of {band.nbytes} B")
    assert len(_idat(data)) < png.PNG_STORE_ABOVE * band.nbytes


@pytest.mark.parametrize("level", [0, 1, 9, None])
def test_every_zlib_level_decodes_to_the_same_pixels(level):
    data = png.encode_png(SENSOR.srgb8, {"k": "v"}, level=level)
    with Image.open(io.BytesIO(data)) as im:
        assert np.array_equal(np.asarray(im), SENSOR.srgb8) and im.text["k"] == "v"


@pytest.mark.parametrize("level", [-1, 10, 1.5, True])
def test_a_zlib_level_outside_0_to_9_is_refused(level):
    with pytest.raises(ValueError, match="level"):
        png.encode_png(SENSOR.srgb8, level=level)


def test_the_markers_digests_are_the_sha256_of_each_file_read_back(folder):
    out, files = folder
    marker = json.loads(files[MARKER_NAME])
    hashed = {n: hashlib.sha256((out / n).read_bytes()).hexdigest() for n in files if n != MARKER_NAME}
    assert marker["sha256"] == hashed
    assert marker["files"] == {n: (out / n).stat().st_size for n in hashed}


def test_the_same_inputs_give_the_same_bytes(folder, tmp_path):
    _, first = folder
    again = _write(tmp_path / "again")
    assert set(again) == set(first)
    differ = [n for n in first if n != MARKER_NAME and first[n] != again[n]]
    assert differ == []


def test_importing_outputs_does_not_import_importlib_metadata():
    """importlib.metadata (~15 ms, more with its lookups) is not imported by outputs, nor by a
    record's versions where the modules and their .dist-info folders say them (tests/io/test_versions.py)."""
    code = (
        "import sys, lenssim.io.outputs as o; print('importlib.metadata' in sys.modules); "
        "v = o.versions(); print('importlib.metadata' in sys.modules, v['numpy'] != 'unknown')"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.split() == ["False", "False", "True"]
