"""EXR files: pixels and header attributes survive a write/read round trip exactly."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from lenssim.io.exr import JSON_ATTRIBUTES_KEY, ZIP_WORTH_IT, read_exr, write_exr


@pytest.fixture
def rgb() -> np.ndarray:
    """A float32 image with awkward values: tiny, huge, negative, inf, nan, non-square."""
    image = np.random.default_rng(seed=7).normal(size=(5, 7, 3)).astype(np.float32)
    image[0, 0] = [np.finfo(np.float32).tiny, np.finfo(np.float32).max, -0.0]
    image[1, 1] = [np.inf, -np.inf, np.nan]
    return image


@pytest.fixture
def K() -> np.ndarray:
    """Intrinsics whose entries are not representable in float32."""
    return np.array([[812.3456789012345, 0.1, 319.5], [0.0, 812.3456789012346, 239.5], [0, 0, 1.0]])


def test_pixels_round_trip_bit_exact_float32(tmp_path, rgb):
    path = tmp_path / "image.exr"
    write_exr(path, rgb)
    back, _ = read_exr(path)
    assert back.dtype == np.float32
    assert back.shape == rgb.shape
    # Compare bit patterns so that nan, -0.0 and inf count too.
    assert np.array_equal(back.view(np.uint32), rgb.view(np.uint32))


def test_float64_input_is_stored_as_float32(tmp_path):
    image = np.linspace(0.0, 1.0, 2 * 3 * 3).reshape(2, 3, 3)  # float64
    write_exr(tmp_path / "a.exr", image)
    back, _ = read_exr(tmp_path / "a.exr")
    assert np.array_equal(back, image.astype(np.float32))


def test_non_contiguous_input_is_written_correctly(tmp_path, rgb):
    view = rgb[::-1, ::2]  # negative and non-unit strides
    write_exr(tmp_path / "a.exr", view)
    back, _ = read_exr(tmp_path / "a.exr")
    assert np.array_equal(back.view(np.uint32), np.ascontiguousarray(view).view(np.uint32))


def test_file_layout_is_float_rgb_zip_scanline(tmp_path, rgb):
    path = tmp_path / "image.exr"
    write_exr(path, rgb)
    exr = OpenEXR.File(str(path), separate_channels=True)
    channels = exr.channels()
    assert sorted(channels) == ["B", "G", "R"]
    assert all(channel.type() == OpenEXR.FLOAT for channel in channels.values())
    header = exr.header()
    assert header["compression"] == OpenEXR.ZIP_COMPRESSION
    assert header["type"] == OpenEXR.scanlineimage

    _, decoded = read_exr(path)
    assert decoded["compression"] == "ZIP_COMPRESSION"
    assert decoded["channels"] == ["B", "G", "R"]
    assert decoded["dataWindow"] == ((0, 0), (rgb.shape[1] - 1, rgb.shape[0] - 1))


def test_attributes_round_trip(tmp_path, rgb, K):
    attributes = {
        "lenssim:K": K,
        "lenssim:pixel_pitch_mm": 0.00345,
        "lenssim:focal_length_mm": 50.0,
        "lenssim:spp": 64,
        "lenssim:seed": -3,
        "lenssim:scene": "scenes/thin_lens_focus.yaml",
        "lenssim:units": "µm ✓",
        "lenssim:camera": {"model": "thinlens", "f_number": 2.8, "stops": [1, 2]},
        "lenssim:principal_point_px": [319.5, 239.5],
        "lenssim:resolution_px": (640, 480),
        "lenssim:position_m": np.array([0.1, -0.2, 3.0]),
        "lenssim:channels_order": ["R", "G", "B"],
    }
    path = tmp_path / "image.exr"
    write_exr(path, rgb, attributes)
    _, header = read_exr(path)

    K_back = header["lenssim:K"]
    assert isinstance(K_back, np.ndarray) and K_back.shape == (3, 3)
    assert K_back.dtype == np.float64
    assert np.array_equal(K_back, K)  # double precision: exact

    # Python floats come back exactly (OpenEXR's own float attribute would give 0.0034500000...).
    assert header["lenssim:pixel_pitch_mm"] == 0.00345
    assert type(header["lenssim:pixel_pitch_mm"]) is float
    assert header["lenssim:focal_length_mm"] == 50.0
    assert header["lenssim:spp"] == 64 and type(header["lenssim:spp"]) is int
    assert header["lenssim:seed"] == -3
    assert header["lenssim:scene"] == "scenes/thin_lens_focus.yaml"
    assert header["lenssim:units"] == "µm ✓"
    assert header["lenssim:camera"] == {"model": "thinlens", "f_number": 2.8, "stops": [1, 2]}
    assert header["lenssim:principal_point_px"] == [319.5, 239.5]
    assert header["lenssim:resolution_px"] == [640, 480]
    assert all(type(v) is int for v in header["lenssim:resolution_px"])
    assert header["lenssim:position_m"] == [0.1, -0.2, 3.0]
    assert header["lenssim:channels_order"] == ["R", "G", "B"]
    assert JSON_ATTRIBUTES_KEY not in header


def test_attributes_use_typed_exr_attributes(tmp_path, rgb, K):
    # The attribute type names are written in the file as text: check the ones a viewer shows.
    path = tmp_path / "image.exr"
    write_exr(
        path,
        rgb,
        {
            "lenssim:K": K,
            "lenssim:pitch_mm": 0.1,
            "lenssim:n": 3,
            "lenssim:s": "x",
            "lenssim:v": [1.0, 2.0, 3.0],
            "lenssim:d": {"a": 1},
        },
    )
    data = path.read_bytes()
    expected = {
        "lenssim:K": b"m33d",
        "lenssim:pitch_mm": b"double",
        "lenssim:n": b"int",
        "lenssim:s": b"string",
        "lenssim:v": b"v3d",
        "lenssim:d": b"string",
    }
    for name, type_name in expected.items():
        assert name.encode() + b"\x00" + type_name + b"\x00" in data, name


def test_transposed_matrix_is_stored_in_its_logical_order(tmp_path, rgb, K):
    write_exr(tmp_path / "a.exr", rgb, {"lenssim:R": K.T, "lenssim:nested": K.tolist()})
    _, header = read_exr(tmp_path / "a.exr")
    assert np.array_equal(header["lenssim:R"], K.T)
    assert np.array_equal(header["lenssim:nested"], K)


def test_values_without_an_exr_type_round_trip_through_json(tmp_path, rgb):
    attributes = {
        "lenssim:big_seed": 2**40,  # beyond OpenEXR's 32-bit int attribute
        "lenssim:none": None,
        "lenssim:coeffs": [0.1, -0.02, 0.003, 0.0],
        "lenssim:one": [0.5],
        "lenssim:empty": [],
        "lenssim:ragged": [[1, 2], [3]],
        "lenssim:flag": True,
    }
    write_exr(tmp_path / "a.exr", rgb, attributes)
    _, header = read_exr(tmp_path / "a.exr")
    assert header["lenssim:big_seed"] == 2**40
    assert header["lenssim:none"] is None
    assert header["lenssim:coeffs"] == [0.1, -0.02, 0.003, 0.0]
    assert header["lenssim:one"] == [0.5]
    assert header["lenssim:empty"] == []
    assert header["lenssim:ragged"] == [[1, 2], [3]]
    assert header["lenssim:flag"] == 1


def test_string_that_looks_like_json_stays_a_string(tmp_path, rgb):
    write_exr(tmp_path / "a.exr", rgb, {"lenssim:note": '{"a": 1}', "lenssim:d": {"a": 1}})
    _, header = read_exr(tmp_path / "a.exr")
    assert header["lenssim:note"] == '{"a": 1}'
    assert header["lenssim:d"] == {"a": 1}


def test_nan_and_inf_inside_dicts_follow_meta_json_rules(tmp_path, rgb):
    write_exr(tmp_path / "a.exr", rgb, {"lenssim:d": {"z_m": math.inf, "bad": math.nan}})
    _, header = read_exr(tmp_path / "a.exr")
    assert header["lenssim:d"] == {"z_m": "inf", "bad": None}


def test_scalar_inf_and_nan_round_trip_as_doubles(tmp_path, rgb):
    write_exr(tmp_path / "a.exr", rgb, {"lenssim:focus_m": math.inf, "lenssim:x": math.nan})
    _, header = read_exr(tmp_path / "a.exr")
    assert header["lenssim:focus_m"] == math.inf
    assert math.isnan(header["lenssim:x"])


@pytest.mark.parametrize("name", ["compression", "channels", "dataWindow", JSON_ATTRIBUTES_KEY])
def test_layout_attributes_cannot_be_overridden(tmp_path, rgb, name):
    with pytest.raises(ValueError, match=name):
        write_exr(tmp_path / "a.exr", rgb, {name: 1})
    assert not (tmp_path / "a.exr").exists()


def test_unsupported_attribute_value_is_a_type_error_naming_it(tmp_path, rgb):
    with pytest.raises(TypeError, match="lenssim:blob"):
        write_exr(tmp_path / "a.exr", rgb, {"lenssim:blob": b"\x00\x01"})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("shape", [(4, 4, 4), (0, 4, 3), (4, 4, 1), (0, 4), (4,)])
def test_wrong_image_shape_is_refused(tmp_path, shape):
    with pytest.raises(ValueError, match="shape"):
        write_exr(tmp_path / "a.exr", np.zeros(shape, dtype=np.float32))


def test_write_replaces_existing_file_and_leaves_no_temp_file(tmp_path, rgb):
    path = tmp_path / "image.exr"
    path.write_bytes(b"old")
    write_exr(path, rgb)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["image.exr"]
    back, _ = read_exr(path)
    assert back.shape == rgb.shape


def test_read_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_exr(tmp_path / "nope.exr")


def test_read_file_without_rgb_channels_names_what_it_found(tmp_path):
    path = tmp_path / "depth.exr"
    OpenEXR.File({}, {"Z": np.zeros((2, 2), dtype=np.float32)}).write(str(path))
    with pytest.raises(ValueError, match="Z"):
        read_exr(path)


def test_half_channels_are_read_as_float32(tmp_path):
    path = tmp_path / "half.exr"
    half = np.arange(12, dtype=np.float16).reshape(2, 2, 3)
    OpenEXR.File({}, {c: np.ascontiguousarray(half[..., i]) for i, c in enumerate("RGB")}).write(str(path))
    back, _ = read_exr(path)
    assert back.dtype == np.float32
    assert np.array_equal(back, half.astype(np.float32))


def test_single_channel_image_round_trips_as_Y(tmp_path):
    """A 2-D image (a raw mosaic) is stored as one channel Y and read back 2-D, bit for bit."""
    raw = np.arange(12, dtype=np.float32).reshape(3, 4) * 1.5
    write_exr(tmp_path / "raw.exr", raw, {"lenssim:cfa": "RGGB"})
    back, header = read_exr(tmp_path / "raw.exr")
    assert back.shape == (3, 4) and np.array_equal(back, raw)
    assert header["channels"] == ["Y"] and header["lenssim:cfa"] == "RGGB"


@pytest.mark.parametrize(
    "name, method",
    [
        ("none", "NO_COMPRESSION"),
        ("rle", "RLE_COMPRESSION"),
        ("zips", "ZIPS_COMPRESSION"),
        ("zip", "ZIP_COMPRESSION"),
        ("piz", "PIZ_COMPRESSION"),
    ],
)
def test_a_chosen_compression_is_written_and_lossless(tmp_path, rgb, name, method):
    """compression= overrides the probe (the sensor's own files are stored uncompressed)."""
    path = tmp_path / f"{name}.exr"
    write_exr(path, rgb, compression=name)
    assert OpenEXR.File(str(path)).header()["compression"] == getattr(OpenEXR, method)
    back, header = read_exr(path)
    assert header["compression"] == method
    assert np.array_equal(back.view(np.uint32), rgb.view(np.uint32))


def test_auto_compression_zips_a_smooth_image_and_stores_noise(tmp_path):
    """The probe (four spread 16-row blocks under ZIP, kept below ZIP_WORTH_IT = 90 % of their size)."""
    y, x = np.mgrid[0:128, 0:96].astype(np.float32)
    smooth = np.dstack([x / 96, y / 128, (x + y) / 224])
    noise = np.random.default_rng(2).random((128, 96, 3)).astype(np.float32)
    write_exr(tmp_path / "smooth.exr", smooth)
    write_exr(tmp_path / "noise.exr", noise)
    assert read_exr(tmp_path / "smooth.exr")[1]["compression"] == "ZIP_COMPRESSION"
    assert read_exr(tmp_path / "noise.exr")[1]["compression"] == "NO_COMPRESSION"


def _zip_ratio(tmp_path: Path, image: np.ndarray) -> float:
    """The whole file's size under ZIP over its size stored: what the probe predicts."""
    write_exr(tmp_path / "zip.exr", image, compression="zip")
    write_exr(tmp_path / "none.exr", image, compression="none")
    return (tmp_path / "zip.exr").stat().st_size / (tmp_path / "none.exr").stat().st_size


@pytest.mark.parametrize("middle", ["noisy", "flat"])
def test_auto_compression_judges_the_whole_image_not_its_middle(tmp_path, middle):
    """An image whose middle is unlike the rest (a render noisy across its middle only, or flat
    there alone) gets the compression the whole file calls for: ZIP where the whole file under
    ZIP is below ZIP_WORTH_IT of its stored size, else none. One middle block decided the
    opposite for both images."""
    height, width = 1024, 128
    rng = np.random.default_rng(5)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    if middle == "noisy":  # smooth, with a noisy band (6 %) across the middle
        image = np.dstack([x / width, y / height, (x + y) / (width + height)])
        image[height // 2 - 32 : height // 2 + 32] = rng.random((64, width, 3))
    else:  # noise, with one flat 16-row block (1.6 %) in the middle
        image = rng.random((height, width, 3)).astype(np.float32)
        image[height // 2 : height // 2 + 16] = 0.25
    ratio = _zip_ratio(tmp_path, image)
    write_exr(tmp_path / "auto.exr", image)
    chosen = read_exr(tmp_path / "auto.exr")[1]["compression"]
    print(f"{middle} middle: whole file under ZIP {ratio:.3f} of stored; chosen {chosen}")
    assert abs(ratio - ZIP_WORTH_IT) > 0.03  # the image is not a borderline case
    assert chosen == ("ZIP_COMPRESSION" if ratio < ZIP_WORTH_IT else "NO_COMPRESSION")


@pytest.mark.parametrize("name", ["ZIP", "pxr24", "dwaa", "", None])
def test_an_unknown_or_lossy_compression_is_refused(tmp_path, rgb, name):
    with pytest.raises(ValueError, match="compression must be one of"):
        write_exr(tmp_path / "a.exr", rgb, compression=name)
    assert not (tmp_path / "a.exr").exists()
