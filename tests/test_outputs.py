"""The output folder contract (image.exr, image.png, meta.json) and reproducibility."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest

from lenssim.cli import main
from lenssim.io import read_exr
from lenssim.io.atomic import atomic_output_dir
from lenssim.io.outputs import EXR_HEADER_FROM_RECORD, exr_header

SCENE = """\
name: tiny
render: {spp: 16, seed: 7}
camera:
  model: thin_lens
  sensor: {width_mm: 36.0, resolution: [48, 32]}
  focal_length_mm: 50.0
  f_number: 2.8
  focus_distance_m: 2.0
objects:
  - {type: sphere, center: [0.1, 0, 2.5], radius: 0.3, reflectance: [0.7, 0.3, 0.2]}
  - {type: rectangle, center: [0, 0, 4], size: [4, 3], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [8, 6], colors: [0.9, 0.1]}}}
lights:
  - {type: constant, radiance: 1.0}
"""

META_KEYS = {
    "K",
    "resolution",
    "pixel_pitch_mm",
    "image_distance_mm",
    "fov_deg",
    "aperture_diameter_mm",
    "spp",
    "seed",
    "variant",
    "versions",
    "render_seconds",
    "scene",
}
EXR_KEYS = {
    "lenssim:K",
    "lenssim:pixel_pitch_mm",
    "lenssim:focal_length_mm",
    "lenssim:f_number",
    "lenssim:focus_distance_m",
    "lenssim:spp",
    "lenssim:seed",
    "lenssim:versions",
}


@pytest.fixture()
def scene_file(tmp_path, variant):
    p = tmp_path / "tiny.yaml"
    p.write_text(SCENE)
    return p


def _render(scene_file, out, *extra):
    assert main(["render", str(scene_file), "-o", str(out), "--variant", "llvm_ad_rgb", "-q", *extra]) == 0


def test_output_folder_holds_exr_png_and_meta(scene_file, tmp_path):
    out = tmp_path / "out"
    _render(scene_file, out)
    assert sorted(p.name for p in out.iterdir()) == [".lenssim", "image.exr", "image.png", "meta.json"]
    marker = json.loads((out / ".lenssim").read_text())
    assert marker["files"] == {n: (out / n).stat().st_size for n in ("image.exr", "image.png", "meta.json")}
    img, header = read_exr(out / "image.exr")
    assert img.dtype == np.float32 and img.shape == (32, 48, 3)
    assert EXR_KEYS <= set(header)
    assert header["lenssim:K"].shape == (3, 3)
    assert header["lenssim:spp"] == 16 and header["lenssim:seed"] == 7
    meta = json.loads((out / "meta.json").read_text())
    assert META_KEYS <= set(meta)
    assert np.allclose(meta["K"], header["lenssim:K"])
    assert meta["fov_deg"]["x"] > meta["fov_deg"]["y"] > 0
    assert meta["scene"]["render"]["max_depth"] == 8  # defaults are resolved
    assert meta["scene"]["camera"]["pose"]["up"] == [0.0, -1.0, 0.0]
    assert meta["image_distance_mm"] == pytest.approx(50 * 2000 / 1950)


def test_same_scene_and_seed_give_bit_identical_exr(scene_file, tmp_path):
    _render(scene_file, tmp_path / "a")
    _render(scene_file, tmp_path / "b")
    _render(scene_file, tmp_path / "c", "--set", "render.seed=8")
    a = (tmp_path / "a" / "image.exr").read_bytes()
    assert a == (tmp_path / "b" / "image.exr").read_bytes()
    ia, _ = read_exr(tmp_path / "a" / "image.exr")
    ic, _ = read_exr(tmp_path / "c" / "image.exr")
    assert not np.array_equal(ia, ic)  # a different seed gives different noise


def test_rerender_replaces_folder_atomically(scene_file, tmp_path):
    """A previous render's folder is replaced whole (a stale raw.exr of an earlier pipeline
    render goes); a folder holding anything lenssim did not write is refused, untouched."""
    out = tmp_path / "out"
    with atomic_output_dir(out) as staging:  # an earlier (pipeline) render's outputs
        (staging / "raw.exr").write_text("old")
    _render(scene_file, out)
    assert not (out / "raw.exr").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]

    mine = tmp_path / "project"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    assert main(["render", str(scene_file), "-o", str(mine), "-q"]) == 2
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["render", str(scene_file), "-o", str(afile), "-q"]) == 2
    assert afile.read_text() == "x"


def test_folder_with_output_names_but_no_marker_is_refused(scene_file, tmp_path, capsys):
    """image.exr/precious.txt: lenssim's file names alone do not make a folder lenssim's."""
    out = tmp_path / "v"
    (out / "image.exr").mkdir(parents=True)
    (out / "image.exr" / "precious.txt").write_text("x")
    (out / "meta.json").write_text("{}")
    assert main(["render", str(scene_file), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{scene_file}:1: -o: ") and "no .lenssim marker" in err[0]
    assert (out / "image.exr" / "precious.txt").read_text() == "x"
    assert (out / "meta.json").read_text() == "{}"


@pytest.mark.parametrize("where", ["afile/out", "/proc/lenssim-nonexistent/out"])
def test_impossible_output_folder_is_refused_before_rendering(
    scene_file, tmp_path, capsys, monkeypatch, where
):
    from lenssim import api

    monkeypatch.setattr(api, "render", lambda *a, **k: pytest.fail("rendered although -o is impossible"))
    (tmp_path / "afile").write_text("x")
    out = where if where.startswith("/") else str(tmp_path / where)
    assert main(["render", str(scene_file), "-o", out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{scene_file}:1: -o: {out} cannot be ")
    assert (tmp_path / "afile").read_text() == "x"


def test_meta_json_and_exr_header_come_from_one_record(scene_file, tmp_path):
    """Every EXR attribute equals its field of meta.json. The expected pairs are written out here
    from the contract (README, docs/outputs.md), not read from the code's own mapping, so a wrong
    entry in EXR_HEADER_FROM_RECORD fails; the mapping must also cover every one of them."""
    out = tmp_path / "out"
    _render(scene_file, out)
    _, header = read_exr(out / "image.exr")
    meta = json.loads((out / "meta.json").read_text())
    zero_if_none = lambda v: 0.0 if v is None else float(v)  # noqa: E731 - the documented rule
    expected = {
        "lenssim:K": np.asarray(meta["K"], dtype=np.float64),
        "lenssim:pixel_pitch_mm": float(meta["pixel_pitch_mm"]),
        "lenssim:focal_length_mm": float(meta["focal_length_mm"]),
        "lenssim:image_distance_mm": float(meta["image_distance_mm"]),
        "lenssim:f_number": zero_if_none(meta["f_number"]),
        "lenssim:focus_distance_m": zero_if_none(meta["focus_distance_m"]),
        "lenssim:aperture_diameter_mm": float(meta["aperture_diameter_mm"]),
        "lenssim:model": meta["camera"]["model"],
        "lenssim:radiometry": meta["camera"]["radiometry"],
        "lenssim:units": meta["units"],
        "lenssim:spp": meta["spp"],
        "lenssim:seed": meta["seed"],
        "lenssim:variant": meta["variant"],
        "lenssim:scene_name": meta["scene_name"],
        "lenssim:versions": meta["versions"],
    }
    assert set(expected) <= set(EXR_HEADER_FROM_RECORD) <= set(header)
    assert {k: v for k, v in exr_header(meta).items() if k in expected}.keys() == expected.keys()
    for attr, value in expected.items():
        if isinstance(value, np.ndarray):
            assert np.array_equal(header[attr], value), attr
        else:
            assert header[attr] == value, attr
    assert meta["scene_name"] == "tiny" and header["lenssim:scene_name"] == "tiny"


def test_full_disk_names_the_file_and_the_space_needed(scene_file, tmp_path, capsys, monkeypatch):
    """ENOSPC while writing: one line naming the file and the size, exit 2, old outputs intact."""
    import errno

    from lenssim.io import outputs

    out = tmp_path / "out"
    _render(scene_file, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()

    def full(path, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(outputs, "write_meta_json", full)
    assert main(["render", str(scene_file), "-o", str(out), "--set", "render.seed=9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert f"{out / 'meta.json'}: could not be written: no space left" in err[0]
    assert re.search(r"the outputs need about \d+\.\d MB, [\d.]+ MB free", err[0])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "tiny.yaml"]


def test_output_into_the_working_directory_is_refused_before_rendering(
    scene_file, tmp_path, capsys, monkeypatch
):
    """``-o .`` swapped the shell's working directory away (the shell was left in a deleted one)."""
    here = tmp_path / "d4"
    here.mkdir()
    monkeypatch.chdir(here)
    assert main(["render", str(scene_file), "-o", "."]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    print(err)
    assert len(err) == 1 and ": -o: . is the current folder" in err[0]
    assert here.is_dir() and list(here.iterdir()) == [] and os.getcwd() == str(here)


def test_full_disk_with_kilobytes_free_says_kb_not_zero_mb(scene_file, tmp_path, capsys, monkeypatch):
    """A nearly full disk said "0.0 MB free": below 1 MB the free space is given in kB."""
    import collections
    import errno

    from lenssim.io import outputs

    def full(path, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    usage = collections.namedtuple("usage", "total used free")
    monkeypatch.setattr(outputs, "write_meta_json", full)
    monkeypatch.setattr(outputs.shutil, "disk_usage", lambda path: usage(10**9, 10**9 - 12_288, 12_288))
    assert main(["render", str(scene_file), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    print(err)
    assert re.search(r"the outputs need about \d+\.\d MB, 12 kB free\)", err)


def test_scene_error_raised_while_rendering_is_one_line_and_writes_nothing(
    scene_file, tmp_path, capsys, monkeypatch
):
    """A check only the render can make (e.g. gray_world on a black image) exits 2, no output."""
    from lenssim import api
    from lenssim.scene.loader import SceneError

    def black(*a, **k):
        raise SceneError(str(scene_file), 1, "pipeline.white_balance", "the image is black")

    monkeypatch.setattr(api, "render", black)
    out = tmp_path / "out"
    assert main(["render", str(scene_file), "-o", str(out)]) == 2
    assert capsys.readouterr().err.strip() == f"{scene_file}:1: pipeline.white_balance: the image is black"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.yaml"]


def test_passes_average_to_the_same_expectation(render_scene):
    """Splitting spp into passes (bounded memory) leaves the estimate unbiased."""
    data = {
        "render": {"spp": 64, "seed": 0, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"resolution": [16, 16], "width_mm": 2.0},
            "focal_length_mm": 50.0,
            "f_number": 2.0,
            "focus_distance_m": 5.0,
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }
    one = render_scene(data)
    many = render_scene(data, f"render.max_samples_per_pass={16 * 16 * 8}")
    assert one.passes == [64] and many.passes == [8] * 8
    assert many.image.mean() == pytest.approx(one.image.mean(), rel=2e-3)


# Outputs tests with a sensor use a bright flat field (radiance 1 at 1 ms): it saturates on purpose,
# so the chain's clipping warning is expected there, not a problem of the test.
SATURATES = pytest.mark.filterwarnings(r"ignore:lenssim. .* clipped:UserWarning")


@SATURATES
def test_relative_sensitivity_csv_resolves_against_the_scene_file(tmp_path, monkeypatch, variant):
    """A CSV named relative to the scene file is found wherever the command runs from."""
    import colour

    sens = colour.MSDS_CAMERA_SENSITIVITIES["Nikon 5100 (NPL)"]
    rows = ["wavelength_nm,r,g,b"] + [
        f"{w:g},{r:.6g},{g:.6g},{b:.6g}" for w, (r, g, b) in zip(sens.wavelengths, sens.values, strict=True)
    ]
    scene_dir = tmp_path / "scene"
    scene_dir.mkdir()
    (scene_dir / "cam.csv").write_text("\n".join(rows) + "\n")
    (scene_dir / "s.yaml").write_text(
        "render: {spp: 4, variant: spectral}\n"
        "camera: {model: pinhole, focal_length_mm: 20, exposure_s: 0.001,\n"
        "         sensor: {resolution: [16, 12], sensitivities: cam.csv}}\n"
        "lights: [{type: constant, radiance: {illuminant: D65, scale: 0.01}}]\n"
        "pipeline: {demosaic: bilinear}\n"
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["render", str(scene_dir / "s.yaml"), "-o", str(tmp_path / "out"), "-q"]) == 0
    assert (tmp_path / "out" / "raw.exr").exists()


@SATURATES
def test_sensor_render_prints_its_saturation_counts(tmp_path, capsys, variant):
    """After a render with a sensor, one line gives the pixels clipped at full well and at the ADC."""
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "render: {spp: 4}\n"
        "camera: {model: pinhole, focal_length_mm: 20, exposure_s: 0.001, sensor: {resolution: [16, 12]}}\n"
        "lights: [{type: constant, radiance: 1.0}]\n"
        "pipeline: {demosaic: bilinear}\n"
    )
    out = tmp_path / "out"
    assert main(["render", str(scene), "-o", str(out), "--variant", variant]) == 0
    sat = json.loads((out / "meta.json").read_text())["sensor"]["saturation"]
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("saturation: ")]
    assert lines == [
        f"saturation: {sat['full_well_px']} px at full well ({100 * sat['full_well_fraction']:.3g} %), "
        f"{sat['adc_max_px']} px at the ADC maximum ({100 * sat['adc_max_fraction']:.3g} %)"
    ]
    assert main(["render", str(scene), "-o", str(out), "--variant", variant, "-q"]) == 0
    assert capsys.readouterr().out == ""


@SATURATES
def test_demosaiced_exr_says_the_white_balance_was_applied(tmp_path, variant):
    """demosaiced.exr is white-balanced camera RGB (gains applied to the mosaic before
    demosaicing): its header says so and carries the gains meta.json records."""
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "render: {spp: 4}\n"
        "camera: {model: pinhole, focal_length_mm: 20, exposure_s: 0.001, sensor: {resolution: [16, 12]}}\n"
        "lights: [{type: constant, radiance: 1.0}]\n"
        "pipeline: {demosaic: bilinear}\n"
    )
    out = tmp_path / "out"
    assert main(["render", str(scene), "-o", str(out), "--variant", variant, "-q"]) == 0
    _, header = read_exr(out / "demosaiced.exr")
    sensor = json.loads((out / "meta.json").read_text())["sensor"]
    assert header["lenssim:white_balance_applied"] == 1 and sensor["demosaiced_white_balanced"] is True
    assert np.allclose(header["lenssim:white_balance_gains"], sensor["white_balance"]["gains"])
