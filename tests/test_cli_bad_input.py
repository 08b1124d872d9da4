"""Bad input: one message ``FILE:LINE: key.path: what was wrong and what is expected``, exit
status 2, no traceback, and no output folder created or changed."""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from lenssim.cli import main

GOOD = """\
name: bad
render: {spp: 4}
camera:
  model: thin_lens
  sensor: {width_mm: 36.0, resolution: [32, 24]}
  focal_length_mm: 50.0
  f_number: 2.0
  focus_distance_m: 2.0
objects:
  - {type: sphere, center: [0, 0, 3], radius: 0.2, emission: 1.0}
"""

# (id, scene text, expected line, expected key, words the message must contain)
CASES = [
    (
        "unknown-key",
        GOOD.replace("  f_number: 2.0", "  fnumber: 2.0"),
        7,
        "camera.fnumber",
        ["unknown key", "did you mean `f_number`"],
    ),
    ("unknown-top-key", GOOD + "light: []\n", 11, "light", ["did you mean `lights`"]),
    ("wrong-type", GOOD.replace("{spp: 4}", "{spp: many}"), 2, "render.spp", ["'many'", "integer"]),
    ("wrong-type-list", GOOD.replace("center: [0, 0, 3]", "center: here"), 10, "objects[0].center", ["list"]),
    ("missing-required", GOOD.replace("  f_number: 2.0\n", ""), 3, "camera.f_number", ["missing"]),
    ("missing-object-key", GOOD.replace(", radius: 0.2", ""), 10, "objects[0].radius", ["missing"]),
    ("missing-camera", "render: {spp: 4}\n", 1, "camera", ["missing"]),
    ("f-number-zero", GOOD.replace("f_number: 2.0", "f_number: 0"), 7, "camera.f_number", ["greater than 0"]),
    (
        "f-number-negative",
        GOOD.replace("f_number: 2.0", "f_number: -1.4"),
        7,
        "camera.f_number",
        ["greater than 0"],
    ),
    (
        "focus-inside-focal-length",
        GOOD.replace("focus_distance_m: 2.0", "focus_distance_m: 0.05"),
        8,
        "camera.focus_distance_m",
        ["beyond the focal length"],
    ),
    (
        "resolution-zero",
        GOOD.replace("[32, 24]", "[32, 0]"),
        5,
        "camera.sensor.resolution[1]",
        ["greater than 0"],
    ),
    (
        "sensor-width-negative",
        GOOD.replace("width_mm: 36.0", "width_mm: -36.0"),
        5,
        "camera.sensor.width_mm",
        ["greater than 0"],
    ),
    ("R-not-orthonormal", GOOD + "", None, None, None),  # replaced below
    (
        "look-at-equals-position",
        GOOD.replace(
            "  focus_distance_m: 2.0\n",
            "  focus_distance_m: 2.0\n  pose: {position: [1, 2, 3], look_at: [1, 2, 3]}\n",
        ),
        9,
        "camera.pose.look_at",
        ["equals position"],
    ),
    (
        "up-parallel",
        GOOD.replace(
            "  focus_distance_m: 2.0\n",
            "  focus_distance_m: 2.0\n  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, 0, 2]}\n",
        ),
        9,
        "camera.pose.up",
        ["parallel"],
    ),
    (
        "negative-radius",
        GOOD.replace("radius: 0.2", "radius: -0.2"),
        10,
        "objects[0].radius",
        ["greater than 0"],
    ),
    (
        "negative-size",
        GOOD + "  - {type: rectangle, center: [0, 0, 4], size: [1, -2], normal: [0, 0, -1]}\n",
        11,
        "objects[1].size[1]",
        ["greater than 0"],
    ),
    (
        "zero-normal",
        GOOD + "  - {type: disk, center: [0, 0, 4], radius: 1, normal: [0, 0, 0]}\n",
        11,
        "objects[1].normal",
        ["non-zero"],
    ),
    (
        "unknown-model",
        GOOD.replace("model: thin_lens", "model: stereographic"),
        4,
        "camera.model",
        ["'stereographic'", "pinhole", "thin_lens", "fisheye", "orthographic", "weak_perspective"],
    ),
    (
        "unknown-object-type",
        GOOD.replace("type: sphere", "type: torus"),
        10,
        "objects[0]",
        ["unknown type 'torus'", "sphere"],
    ),
    (
        "missing-mesh-file",
        GOOD + "  - {type: mesh, file: nowhere.obj}\n",
        11,
        "objects[1].file",
        ["not found"],
    ),
    (
        "missing-texture",
        GOOD + "  - {type: rectangle, center: [0, 0, 4], size: [1, 1], normal: [0, 0, -1],\n"
        "     reflectance: {image: nowhere.png}}\n",
        12,
        "objects[1].reflectance.image",
        ["not found"],
    ),
    ("yaml-syntax", GOOD.replace("  f_number: 2.0", "  f_number: [2.0"), 8, "(yaml)", ["YAML syntax error"]),
    ("empty-file", "", 1, "(scene)", ["empty"]),
    ("comments-only", "# nothing here\n", 1, "(scene)", ["empty"]),
    ("not-a-mapping", "- camera\n- objects\n", 1, "(scene)", ["expected a mapping", "list"]),
    (
        "pinhole-key-on-thin-lens",
        GOOD.replace("  f_number: 2.0", "  f_number: 2.0\n  aperture_diameter_mm: 1"),
        8,
        "camera.aperture_diameter_mm",
        ["pinhole only"],
    ),
    (
        "bad-variant",
        GOOD.replace("{spp: 4}", "{spp: 4, variant: fast}"),
        2,
        "render.variant",
        ["llvm_ad_rgb"],
    ),
]
R_BAD = GOOD.replace(
    "  focus_distance_m: 2.0\n",
    "  focus_distance_m: 2.0\n  pose:\n    R: [[1, 0, 0], [0, 1, 0.1], [0, 0, 1]]\n    t: [0, 0, 0]\n",
)
CASES[12] = ("R-not-orthonormal", R_BAD, 10, "camera.pose.R", ["not a rotation", "orthonormal"])
# Time during the exposure (issue 10): appended, so the indices above stay.
CASES += [
    (
        "negative-readout",
        GOOD.replace("  f_number: 2.0", "  f_number: 2.0\n  shutter: {type: rolling, readout_s: -0.03}"),
        8,
        "camera.shutter.readout_s",
        ["-0.03", "greater than 0"],
    ),
    (
        "rolling-without-readout",
        GOOD.replace("  f_number: 2.0", "  f_number: 2.0\n  shutter: {type: rolling}"),
        8,
        "camera.shutter.readout_s",
        ["missing"],
    ),
    (
        "nan-velocity",
        GOOD.replace("  f_number: 2.0", "  f_number: 2.0\n  motion: {velocity_m_s: [.nan, 0, 0]}"),
        8,
        "camera.motion.velocity_m_s[0]",
        ["finite"],
    ),
    (
        "time-slices-zero",
        GOOD.replace("{spp: 4}", "{spp: 4, time_slices: 0}"),
        2,
        "render.time_slices",
        ["greater than or equal to 1"],
    ),
    (
        "time-slices-huge",
        GOOD.replace("{spp: 4}", "{spp: 4, time_slices: 1000000}"),
        2,
        "render.time_slices",
        ["4096"],
    ),
    (
        "motion-on-unknown-object-type",
        GOOD.replace("type: sphere,", "type: torus, motion: {velocity_m_s: [1, 0, 0]},"),
        10,
        "objects[0]",
        ["unknown type 'torus'"],
    ),
    (
        "motion-to-and-velocity",
        GOOD.replace(
            "  f_number: 2.0",
            "  f_number: 2.0\n  motion: {velocity_m_s: [1, 0, 0],\n"
            "    to: {position: [0, 0, 0], look_at: [0, 0, 1]}}",
        ),
        8,
        "camera.motion.velocity_m_s",
        ["cannot be combined with to"],
    ),
]

# Geometric camera models (docs/scene-format.md, camera models and distortion).
_CAMERA = GOOD.split("camera:\n")[0] + "camera:\n"
_OBJECTS = "objects:\n" + GOOD.split("objects:\n")[1]


def _camera(*lines: str) -> str:
    """GOOD with its camera section replaced by ``lines`` (line 4 is the first)."""
    return _CAMERA + "".join(f"  {x}\n" for x in lines) + _OBJECTS


_SENSOR = "sensor: {width_mm: 6.4, resolution: [32, 24]}"
CASES += [
    (
        "distortion-on-orthographic",
        _camera("model: orthographic", _SENSOR, "view_width_m: 1.0", "distortion: {k1: -0.1}"),
        7,
        "camera.distortion",
        ["pinhole and thin_lens only"],
    ),
    (
        "fisheye-without-intrinsics",
        _camera("model: fisheye", _SENSOR, "focal_length_mm: 2.0"),
        6,
        "camera.focal_length_mm",
        ["expected intrinsics"],
    ),
    (
        "view-width-not-positive",
        _camera("model: orthographic", _SENSOR, "view_width_m: 0"),
        6,
        "camera.view_width_m",
        ["greater than 0"],
    ),
    (
        "orthographic-without-view-width",
        _camera("model: orthographic", _SENSOR),
        3,
        "camera.view_width_m",
        ["required key is missing"],
    ),
    (
        "reference-depth-on-pinhole",
        _camera("model: pinhole", _SENSOR, "focal_length_mm: 4.0", "reference_depth_m: 2.0"),
        7,
        "camera.reference_depth_m",
        ["weak_perspective only"],
    ),
    (
        "distortion-nan",
        _camera("model: pinhole", _SENSOR, "focal_length_mm: 4.0", "distortion: {k1: .nan}"),
        7,
        "camera.distortion.k1",
        ["finite"],
    ),
    (
        "distortion-folds-in-frame",
        _camera("model: pinhole", _SENSOR, "focal_length_mm: 2.0", "distortion: {k1: -1.5}"),
        7,
        "camera.distortion",
        ["folds over"],
    ),
    (
        "fisheye-folds-in-frame",
        _camera(
            "model: fisheye",
            _SENSOR,
            "intrinsics: {fx: 10.0, fy: 10.0, cx: 15.5, cy: 11.5}",
            "fisheye: {k1: -0.5}",
        ),
        7,
        "camera.fisheye",
        ["folds over"],
    ),
    (
        "reference-depth-subnormal",
        _camera(
            "model: weak_perspective",
            _SENSOR,
            "intrinsics: {fx: 30.0, fy: 30.0, cx: 15.5, cy: 11.5}",
            "reference_depth_m: 1e-308",
        ),
        7,
        "camera.reference_depth_m",
        ["not a positive finite 32-bit float", "expected a value of physically sensible size"],
    ),
]

MESSAGE = re.compile(r"^(?P<file>.+?):(?P<line>\d+|--set [^:]+): (?P<key>[^:]+): (?P<msg>.+)$")


def _run(tmp_path: Path, text: str, capsys, extra=()):
    scene = tmp_path / "scene.yaml"
    scene.write_text(text)
    out = tmp_path / "out"
    code = main(["render", str(scene), "-o", str(out), *extra])
    err = capsys.readouterr().err
    return code, err, scene, out


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_gives_one_located_message_and_exit_2(tmp_path, capsys, case):
    _, text, line, key, words = case
    code, err, scene, out = _run(tmp_path, text, capsys)
    lines = err.strip().splitlines()
    print(err.strip())
    assert code == 2
    assert len(lines) == 1, err
    m = MESSAGE.match(lines[0])
    assert m, lines[0]
    assert m["file"] == str(scene)
    assert int(m["line"]) == line
    assert m["key"] == key
    for w in words:
        assert w in m["msg"], (w, m["msg"])
    assert not out.exists()


def test_missing_scene_file(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    code = main(["info", str(missing)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err == f"{missing}:1: (file): no such file; expected a path to a scene .yaml file"


@pytest.mark.parametrize(
    "make, what",
    [
        (Path.mkdir, "is a directory"),
        (os.mkfifo, "is a FIFO, not a regular file"),
        (lambda p: p.symlink_to(p), "is a symbolic link loop"),
        (lambda p: p.symlink_to("/dev/zero"), "is a device, not a regular file"),
    ],
    ids=["directory", "fifo", "symlink-loop", "device"],
)
def test_scene_path_that_is_not_a_regular_file_says_what_it_is(tmp_path, capsys, make, what):
    path = tmp_path / "s.yaml"
    make(path)
    code = main(["render", str(path), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err == f"{path}:1: (file): {what}; expected a path to a scene .yaml file"
    assert not (tmp_path / "out").exists()


def test_bad_override_names_the_set_option(tmp_path, capsys):
    code, err, scene, out = _run(tmp_path, GOOD, capsys, ["--set", "camera.f_number=-2"])
    assert code == 2
    assert err.strip().startswith(f"{scene}:--set camera.f_number=-2: camera.f_number: ")
    assert not out.exists()


def test_existing_output_folder_is_left_unchanged(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "image.exr").write_bytes(b"previous render")
    bad = GOOD.replace("f_number: 2.0", "f_number: -1")
    scene = tmp_path / "scene.yaml"
    scene.write_text(bad)
    assert main(["render", str(scene), "-o", str(out)]) == 2
    assert sorted(p.name for p in out.iterdir()) == ["image.exr"]
    assert (out / "image.exr").read_bytes() == b"previous render"


@pytest.mark.parametrize("case", [CASES[0], CASES[22], CASES[23]], ids=["unknown-key", "yaml", "empty"])
def test_cli_process_exits_2_without_traceback(tmp_path, case):
    scene = tmp_path / "scene.yaml"
    scene.write_text(case[1])
    proc = subprocess.run(
        [sys.executable, "-m", "lenssim", "render", str(scene), "-o", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert proc.stdout == ""
    assert not (tmp_path / "out").exists()


def test_good_scene_is_accepted(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text(textwrap.dedent(GOOD))
    assert main(["info", str(scene)]) == 0


# --- the sensor pipeline (issue 4) -------------------------------------------------------------

SENSOR = (
    GOOD.replace("render: {spp: 4}", "render: {spp: 4, variant: spectral}")
    + "pipeline: {demosaic: bilinear}\n"
)
SENSOR_CASES = [
    (
        "unknown-pattern",
        SENSOR.replace("resolution: [32, 24]}", "resolution: [32, 24], cfa: RGBG}"),
        5,
        "camera.sensor.cfa",
        ["'RGBG'", "RGGB"],
    ),
    (
        "unknown-camera",
        SENSOR.replace("resolution: [32, 24]}", "resolution: [32, 24], sensitivities: Nikon 9000}"),
        5,
        "camera.sensor.sensitivities",
        ["unknown camera 'Nikon 9000'", "Nikon 5100 (NPL)"],
    ),
    (
        "negative-read-noise",
        SENSOR.replace("resolution: [32, 24]}", "resolution: [32, 24], read_noise_e: -1}"),
        5,
        "camera.sensor.read_noise_e",
        ["greater than or equal to 0"],
    ),
    (
        "negative-full-well",
        SENSOR.replace("resolution: [32, 24]}", "resolution: [32, 24], full_well_e: -5}"),
        5,
        "camera.sensor.full_well_e",
        ["greater than 0"],
    ),
    (
        "adc-bits-0",
        SENSOR.replace("resolution: [32, 24]}", "resolution: [32, 24], adc_bits: 0}"),
        5,
        "camera.sensor.adc_bits",
        ["greater than or equal to 1"],
    ),
    (
        "adc-bits-33",
        SENSOR.replace("resolution: [32, 24]}", "resolution: [32, 24], adc_bits: 33}"),
        5,
        "camera.sensor.adc_bits",
        ["less than or equal to 32"],
    ),
    (
        "sensitivities-need-spectral",
        GOOD.replace("resolution: [32, 24]}", "resolution: [32, 24], sensitivities: Nikon 5100 (NPL)}")
        + "pipeline: {}\n",
        5,
        "camera.sensor.sensitivities",
        ["spectral variant"],
    ),
    (
        "unknown-demosaic",
        SENSOR.replace("{demosaic: bilinear}", "{demosaic: ahd}"),
        11,
        "pipeline.demosaic",
        ["'ahd'", "menon2007"],
    ),
]


@pytest.mark.parametrize("case", SENSOR_CASES, ids=[c[0] for c in SENSOR_CASES])
def test_bad_sensor_input(tmp_path, capsys, case):
    test_bad_input_gives_one_located_message_and_exit_2(tmp_path, capsys, case)


@pytest.mark.parametrize(
    "csv_text, words",
    [
        ("wavelength_nm,r,g\n400,0.1,0.2\n", ["b"]),
        ("wavelength_nm,r,g,b\n400,0.1,0.2,x\n", ["sens.csv:2", "is not a number"]),
        ("wavelength_nm,r,g,b\n500,0.1,0.2,0.3\n400,0.1,0.2,0.3\n", ["increasing"]),
    ],
    ids=["missing-column", "not-a-number", "decreasing-wavelengths"],
)
def test_bad_sensitivity_csv(tmp_path, capsys, csv_text, words):
    (tmp_path / "sens.csv").write_text(csv_text)
    text = SENSOR.replace("resolution: [32, 24]}", "resolution: [32, 24], sensitivities: sens.csv}")
    code, err, scene, out = _run(tmp_path, text, capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "camera.sensor.sensitivities: bad sensitivity CSV" in err
    for w in words:
        assert w in err
    assert not out.exists()


REVIEW_CASES = [
    ("infinite-f-number", GOOD.replace("f_number: 2.0", "f_number: .inf"), 7, "camera.f_number", ["finite"]),
    (
        "nan-center",
        GOOD.replace("center: [0, 0, 3]", "center: [0, .nan, 3]"),
        10,
        "objects[0].center[1]",
        ["finite"],
    ),
    (
        "unknown-illuminant",
        GOOD.replace("emission: 1.0}", "emission: {illuminant: Z42}}"),
        10,
        "objects[0].emission.illuminant",
        ["unknown illuminant 'Z42'", "D65"],
    ),
    (
        "unknown-patch",
        GOOD.replace("emission: 1.0}", "reflectance: {colorchecker: no such patch}}"),
        10,
        "objects[0].reflectance.colorchecker",
        ["unknown ColorChecker patch", "dark skin"],
    ),
    (
        "patch-index",
        GOOD.replace("emission: 1.0}", "reflectance: {colorchecker: 99}}"),
        10,
        "objects[0].reflectance.colorchecker",
        ["index 0–23"],
    ),
    (
        "mono-variant",
        GOOD.replace("{spp: 4}", "{spp: 4, variant: llvm_ad_mono}"),
        2,
        "render.variant",
        ["llvm_ad_rgb"],
    ),
    ("missing-type", GOOD.replace("type: sphere, ", ""), 10, "objects[0]", ["missing `type`", "sphere"]),
    (
        "matrix-shape",
        GOOD + "pipeline: {color_correction: {matrix: [[1, 0, 0], [0, 1, 0]]}}\n",
        11,
        "pipeline.color_correction.matrix",
        ["at least 3"],
    ),
]


@pytest.mark.parametrize("case", REVIEW_CASES, ids=[c[0] for c in REVIEW_CASES])
def test_more_bad_input(tmp_path, capsys, case):
    test_bad_input_gives_one_located_message_and_exit_2(tmp_path, capsys, case)


def test_set_with_invalid_yaml_is_one_line(tmp_path, capsys):
    code, err, scene, out = _run(tmp_path, GOOD, capsys, ["--set", "camera.f_number=[1"])
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "not valid YAML" in err


@pytest.mark.parametrize(
    "spec, key",
    [("render.spp=4\nseed: 3", "render.spp"), ("render.spp\r\nx=4", "render.spp\\r\\nx")],
    ids=["newline-in-value", "crlf-in-key"],
)
def test_set_with_a_newline_is_one_line_with_it_escaped(tmp_path, capsys, spec, key):
    code, err, scene, out = _run(tmp_path, GOOD, capsys, ["--set", spec])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    shown = spec.replace("\r", "\\r").replace("\n", "\\n")
    assert lines[0].startswith(f"{scene}:--set {shown}: {key}: "), lines[0]
    assert not out.exists()


def test_yaml_12_ints(tmp_path):
    from lenssim.scene.yaml_reader import read_yaml

    values = {
        "010": 10,
        "0o17": 15,
        "0x1F": 31,
        "-3": -3,
        "+3": 3,
        "1:30": "1:30",
        "1_0": "1_0",
        "0b1": "0b1",
    }
    for text, expected in values.items():
        assert read_yaml(f"a: {text}")[0]["a"] == expected, text
    assert read_yaml("a: yes\nb: Off")[0] == {"a": True, "b": False}  # YAML 1.1 bools stay


# --- issue 7 §3: every input checked before rendering ------------------------------------------

LIGHT = "lights:\n  - {type: constant, radiance: 1.0}\n"
STOP = "  focus_distance_m: 2.0\n  vignetting: {stop_diameter_mm: 10, stop_distance_mm: 20}\n"
PINHOLE = GOOD.replace("model: thin_lens", "model: pinhole").replace(
    "  focal_length_mm: 50.0\n  f_number: 2.0\n  focus_distance_m: 2.0\n",
    "  intrinsics: {fx: 40.0, fy: 40.0, cx: 15.5, cy: 11.5}\n",
)
ALIAS_BOMB = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n' + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 9) + "]\n" for i in range(9)
)

NUMBER_CASES = [
    # NaN and inf through colours, which the schema takes as Any
    ("emission-nan", GOOD.replace("emission: 1.0", "emission: .nan"), 10, "objects[0].emission", ["finite"]),
    ("emission-inf", GOOD.replace("emission: 1.0", "emission: .inf"), 10, "objects[0].emission", ["finite"]),
    (
        "reflectance-nan",
        GOOD.replace("emission: 1.0", "reflectance: .nan"),
        10,
        "objects[0].reflectance",
        ["finite"],
    ),
    ("radiance-nan", GOOD + LIGHT.replace("1.0", ".nan"), 12, "lights[0].radiance", ["finite"]),
    (
        "checkerboard-nan",
        GOOD.replace("emission: 1.0", "reflectance: {checkerboard: {squares: [2, 2], colors: [.nan, 1]}}"),
        10,
        "objects[0].reflectance.checkerboard.colors",
        ["finite"],
    ),
    (
        "spectrum-nan",
        GOOD.replace("emission: 1.0", "emission: {spectrum: [[400, .nan], [700, 1]]}"),
        10,
        "objects[0].emission.spectrum[0][1]",
        ["finite"],
    ),
    # finite in YAML, too large for Mitsuba's float32 or the geometry
    (
        "emission-1e300",
        GOOD.replace("emission: 1.0", "emission: 1.0e+300"),
        10,
        "objects[0].emission",
        ["1e+18"],
    ),
    (
        "emission-rgb-1e300",
        GOOD.replace("emission: 1.0", "emission: [1, 1, 1e300]"),
        10,
        "objects[0].emission",
        ["1e+18"],
    ),
    (
        "focal-1e300",
        GOOD.replace("focal_length_mm: 50.0", "focal_length_mm: 1.0e+300"),
        6,
        "camera.focal_length_mm",
        ["at most 1e+18"],
    ),
    (
        "focal-1e-300",
        GOOD.replace("focal_length_mm: 50.0", "focal_length_mm: 1.0e-300"),
        6,
        "camera.focal_length_mm",
        ["32-bit float"],
    ),
    (
        "f-number-1e-300",
        GOOD.replace("f_number: 2.0", "f_number: 1.0e-300"),
        7,
        "camera.f_number",
        ["aperture diameter", "32-bit floats"],
    ),
    (
        "pinhole-fx-1e-300",
        PINHOLE.replace("fx: 40.0", "fx: 1.0e-300"),
        6,
        "camera.intrinsics.fx",
        ["32-bit float"],
    ),
    (
        "stop-1e308",
        GOOD.replace("  focus_distance_m: 2.0\n", STOP.replace("20}", "1e308}")),
        9,
        "camera.vignetting[0].stop_distance_mm",
        ["at most 1e+18"],
    ),
    (
        "sensor-width-1e17",
        GOOD.replace("width_mm: 36.0", "width_mm: 1e17"),
        6,
        "camera.focal_length_mm",
        ["irradiance weight"],
    ),
    (
        "f-number-5e-324",
        GOOD.replace("f_number: 2.0", "f_number: 5e-324"),
        7,
        "camera.f_number",
        ["aperture diameter"],
    ),
    (
        "pixel-pitch-zero",
        GOOD.replace("width_mm: 36.0", "width_mm: 5e-324"),
        5,
        "camera.sensor.width_mm",
        ["pixel pitch"],
    ),
    (
        "focus-next-to-focal-length",
        GOOD.replace("focus_distance_m: 2.0", "focus_distance_m: 0.05000000000001"),
        6,
        "camera.focal_length_mm",
        ["irradiance weight"],
    ),
    (
        "sphere-radius-1e-300",
        GOOD.replace("radius: 0.2", "radius: 1e-300"),
        10,
        "objects[0].radius",
        ["cannot invert"],
    ),
    (
        "mesh-scale-1e-20",
        GOOD + "  - {type: mesh, file: m.obj, transform: {scale: 1e-20}}\n",
        11,
        "objects[1].transform.scale",
        ["cannot invert"],
    ),
    (
        "direction-1e-30",
        GOOD + "lights:\n  - {type: directional, direction: [1e-30, 0, 0], irradiance: 1}\n",
        12,
        "lights[0].direction",
        ["non-zero"],
    ),
    (
        "negative-wavelength",
        GOOD.replace("emission: 1.0", "emission: {spectrum: [[-5, 1], [0, 1]]}"),
        10,
        "objects[0].emission",
        ["positive wavelengths"],
    ),
    ("long-name", GOOD.replace("name: bad", "name: " + "a" * 201), 1, "name", ["at most 200"]),
    (
        "pinhole-aperture-1e18",
        PINHOLE.replace("  intrinsics:", "  aperture_diameter_mm: 1e18\n  intrinsics:"),
        6,
        "camera.aperture_diameter_mm",
        ["irradiance weight", "aperture radius 5e+14 m"],
    ),
    (
        "spot-beam-wider-than-cutoff",
        GOOD + "lights:\n  - {type: spot, position: [0, 0, 0], look_at: [0, 0, 1], intensity: 1,\n"
        "     beam_width_deg: 30}\n",
        13,
        "lights[0].beam_width_deg",
        ["wider than cutoff_angle_deg 20"],
    ),
    (
        "f-number-0.01",
        GOOD.replace("f_number: 2.0", "f_number: 0.01"),
        7,
        "camera.f_number",
        ["irradiance weight", "1000"],
    ),
    # integers beyond what the renderer holds
    (
        "max-depth-2**40",
        GOOD.replace("{spp: 4}", "{spp: 4, max_depth: 1099511627776}"),
        2,
        "render.max_depth",
        ["less than or equal to 1024"],
    ),
    (
        "spp-2**100",
        GOOD.replace("{spp: 4}", f"{{spp: {2**100}}}"),
        2,
        "render.spp",
        ["less than or equal to 16777216"],
    ),
    (
        "5000-digit-integer",
        GOOD.replace("{spp: 4}", "{spp: " + "1" * 5000 + "}"),
        2,
        "render.spp",
        ["4300 digits", "sensible size"],
    ),
    (
        "resolution-100000",
        GOOD.replace("[32, 24]", "[100000, 100000]"),
        5,
        "camera.sensor.resolution[0]",
        ["less than or equal to 16384"],
    ),
    (
        "pixels-2**28",
        GOOD.replace("[32, 24]", "[16384, 16384]"),
        5,
        "camera.sensor.resolution",
        ["at most 67,108,864"],
    ),
    (
        "blades-2**40",
        GOOD.replace("  f_number: 2.0", "  f_number: 2.0\n  aperture: {blades: 1099511627776}"),
        8,
        "camera.aperture.blades",
        ["less than or equal to 1024"],
    ),
    # combinations that only the render revealed
    (
        "adc-4-bits-default-black",
        SENSOR.replace("[32, 24]}", "[32, 24], adc_bits: 4}"),
        5,
        "camera.sensor.adc_bits",
        ["black level 64 DN", "ADC maximum 15"],
    ),
    (
        "black-level-at-max",
        SENSOR.replace("[32, 24]}", "[32, 24], adc_bits: 8, black_level_dn: 255}"),
        5,
        "camera.sensor.black_level_dn",
        ["below the ADC maximum"],
    ),
    (
        "exposure-1e12",
        GOOD.replace("  f_number: 2.0", "  f_number: 2.0\n  exposure_s: 1.0e+12"),
        8,
        "camera.exposure_s",
        ["less than or equal to 3600"],
    ),
    (
        "mono-variant-explicit",
        GOOD.replace("{spp: 4}", "{spp: 4, variant: scalar_mono}"),
        2,
        "render.variant",
        ["_mono"],
    ),
]

YAML_CASES = [
    # YAML 1.2 core numbers: YAML 1.1's sexagesimal and underscore forms are strings, refused.
    ("sexagesimal-int", GOOD.replace("{spp: 4}", "{spp: 1:30}"), 2, "render.spp", ["'1:30'", "integer"]),
    ("underscore-int", GOOD.replace("{spp: 4}", "{spp: 1_0}"), 2, "render.spp", ["'1_0'", "integer"]),
    ("underscore-float", GOOD.replace("f_number: 2.0", "f_number: 1_0.5"), 7, "camera.f_number", ["'1_0.5'"]),
    (
        "sexagesimal-float",
        GOOD.replace("f_number: 2.0", "f_number: 1:30.5"),
        7,
        "camera.f_number",
        ["'1:30.5'"],
    ),
    (
        "name-hidden",
        GOOD.replace("name: bad", "name: .lenssim"),
        1,
        "name",
        ["'.lenssim'", "not starting with '.'"],
    ),
    (
        "unknown-key-separator",
        GOOD.replace("  f_number: 2.0", "  fnumber: 2.0"),
        7,
        "camera.fnumber",
        ["unknown key (did you mean `f_number`?); expected one of: "],
    ),
    ("recursive-alias", GOOD + "extra: &a [1, *a]\n", 11, "extra[1]", ["recursive alias", "expected"]),
    ("recursive-alias-mapping", GOOD + "extra: &a {b: *a}\n", 11, "extra.b", ["recursive alias"]),
    ("nesting-3000", GOOD + "x: " + "[" * 3000 + "]" * 3000 + "\n", 11, "(yaml)", ["nested deeper", "100"]),
    ("nesting-150", GOOD + "x: " + "[" * 150 + "]" * 150 + "\n", 11, "x[0]", ["nested deeper than 100"]),
    ("alias-bomb", GOOD + ALIAS_BOMB, 17, "g[0]", ["aliases expand the scene to more than 1,000,000", "*f"]),
    (
        "duplicate-key",
        GOOD.replace("{spp: 4}", "{spp: 4,\n  spp: 8}"),
        3,
        "render.spp",
        ["duplicate key", "line 2", "line 3"],
    ),
    ("duplicate-section", GOOD + "render: {spp: 2}\n", 11, "render", ["duplicate key", "line 2", "line 11"]),
    ("second-document", GOOD + "---\nname: x\n", 11, "(yaml)", ["second YAML document"]),
    ("python-tag", GOOD + "x: !!python/object/apply:os.system [ls]\n", 11, "x", ["unsupported YAML tag"]),
    ("undefined-alias", GOOD + "x: *nowhere\n", 11, "x", ["undefined alias"]),
    (
        "explicit-bad-name",
        GOOD.replace("name: bad", "name: my scene"),
        1,
        "name",
        ["'my scene'", "folder name"],
    ),
]


@pytest.mark.parametrize("case", NUMBER_CASES + YAML_CASES, ids=[c[0] for c in NUMBER_CASES + YAML_CASES])
def test_issue7_bad_input(tmp_path, capsys, case):
    test_bad_input_gives_one_located_message_and_exit_2(tmp_path, capsys, case)


def _tiff_with_nan(path):
    import numpy as np
    from PIL import Image

    a = np.ones((16, 16), np.float32)
    a[3, 3] = np.nan
    Image.fromarray(a, mode="F").save(path)


def _exr(path, truncate=False):
    import numpy as np
    import OpenEXR

    rgb = np.full((8, 8, 3), 0.5, np.float32)
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, {"RGB": rgb}).write(str(path))
    if truncate:
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])


def _pfm(w: int, h: int, floats: int) -> bytes:
    import struct as st

    return f"PF\n{w} {h}\n-1.0\n".encode() + st.pack(f"<{floats}f", *([0.5] * floats))


def _hdr(resolution: bytes, body: bytes) -> bytes:
    return b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + resolution + body


PLY_SHORT = (
    b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\n"
    b"property float z\nelement face 10\nproperty list uchar int vertex_indices\nend_header\n"
)
MESH = "  - {type: mesh, file: FILE}\n"
OBJ_TRI = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"
PLY_TRI = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)


def _ply(fmt: str, faces: int) -> bytes:
    return (
        f"ply\nformat {fmt} 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {faces}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()


TEXTURE = (
    "  - {type: rectangle, center: [0, 0, 4], size: [1, 1], normal: [0, 0, -1], reflectance: {image: FILE}}\n"
)
MASK = GOOD.replace("  f_number: 2.0", "  f_number: 2.0\n  aperture: {mask: FILE}")
CSV = SENSOR.replace("[32, 24]}", "[32, 24], sensitivities: FILE}")
# (id, scene text, file name, file content (bytes or a function of the path), line, key, words)
FILE_CASES = [
    (
        "obj-garbage",
        GOOD + MESH,
        "m.obj",
        bytes(range(256)) * 8,
        11,
        "objects[1].file",
        ["'m.obj'", "0 faces", "OBJ"],
    ),
    ("obj-empty", GOOD + MESH, "m.obj", b"", 11, "objects[1].file", ["0 vertices", "OBJ"]),
    (
        "obj-nan-vertex",
        GOOD + MESH,
        "m.obj",
        b"v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n",
        11,
        "objects[1].file",
        ["line 2", "finite"],
    ),
    (
        "obj-face-beyond",
        GOOD + MESH,
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
        11,
        "objects[1].file",
        ["vertex 9 of 3"],
    ),
    ("ply-garbage", GOOD + MESH, "m.ply", bytes(range(256)) * 8, 11, "objects[1].file", ["'ply'", "PLY"]),
    ("ply-empty", GOOD + MESH, "m.ply", b"", 11, "objects[1].file", ["PLY"]),
    ("ply-truncated", GOOD + MESH, "m.ply", PLY_SHORT, 11, "objects[1].file", ["100 vertices", "PLY"]),
    (
        "texture-is-text",
        GOOD + TEXTURE,
        "t.png",
        b"just some text\n",
        11,
        "objects[1].reflectance.image",
        ["'t.png'", "PNG"],
    ),
    (
        "texture-exr-is-text",
        GOOD + TEXTURE,
        "t.exr",
        b"just some text\n",
        11,
        "objects[1].reflectance.image",
        ["not a EXR"],
    ),
    (
        "texture-unknown-suffix",
        GOOD + TEXTURE,
        "t.txt",
        b"x",
        11,
        "objects[1].reflectance.image",
        ["suffix '.txt'"],
    ),
    ("mask-is-text", MASK, "m.png", b"just some text\n", 8, "camera.aperture.mask", ["'m.png'", "grey PNG"]),
    ("mask-float-tiff-nan", MASK, "m.tif", _tiff_with_nan, 8, "camera.aperture.mask", ["1 NaN"]),
    (
        "sensitivities-100-200-nm",
        CSV,
        "s.csv",
        ("wavelength_nm,r,g,b\n" + "".join(f"{w},1,1,1\n" for w in range(100, 201, 10))).encode(),
        5,
        "camera.sensor.sensitivities",
        ["100–200 nm", "visible"],
    ),
    (
        "sensitivities-blue-blind",
        CSV,
        "s.csv",
        ("wavelength_nm,r,g,b\n" + "".join(f"{w},1,1,0\n" for w in range(400, 701, 10))).encode(),
        5,
        "camera.sensor.sensitivities",
        ["channel b is zero"],
    ),
    (
        "sensitivities-equal-channels",
        CSV,
        "s.csv",
        ("wavelength_nm,r,g,b\n" + "".join(f"{w},1,1,1\n" for w in range(380, 781, 10))).encode(),
        5,
        "camera.sensor.sensitivities",
        ["linearly dependent", "three independent responses", "colour-correction fit"],
    ),
    (
        "sensitivities-r-one-spike-g-equals-b",
        CSV,
        "s.csv",
        (
            "wavelength_nm,r,g,b\n" + "".join(f"{w},{int(w == 500)},1,1\n" for w in range(380, 781, 10))
        ).encode(),
        5,
        "camera.sensor.sensitivities",
        ["linearly dependent"],
    ),
    (
        "sensitivities-1e300",
        CSV,
        "s.csv",
        (
            "wavelength_nm,r,g,b\n" + "".join(f"{w},1e300,{w % 7},{w % 11}\n" for w in range(380, 781, 10))
        ).encode(),
        5,
        "camera.sensor.sensitivities",
        ["r = 1e+300 at 380 nm", "at most 1e+18"],
    ),
    (
        "sensitivities-1e-300",
        CSV,
        "s.csv",
        (
            "wavelength_nm,r,g,b\n" + "".join(f"{w},1e-300,{w % 7},{w % 11}\n" for w in range(380, 781, 10))
        ).encode(),
        5,
        "camera.sensor.sensitivities",
        ["channel r peaks at 1e-300", "within a factor 1e+06"],
    ),
    (
        "sensitivities-qe-1e-40",
        CSV.replace("sensitivities: FILE}", "sensitivities: FILE, quantum_efficiency: 1e-40}"),
        "s.csv",
        (
            "wavelength_nm,r,g,b\n"
            + "".join(f"{w},{w % 5 + 1},{w % 7 + 1},{w % 11 + 1}\n" for w in range(380, 781, 10))
        ).encode(),
        5,
        "camera.sensor.quantum_efficiency",
        ["1e-40", "32-bit floats", "at least 1e-30"],
    ),
    # Meshes that pass a looser check but crash Mitsuba's OBJ and PLY loaders.
    (
        "obj-negative-index",
        GOOD + MESH,
        "m.obj",
        OBJ_TRI + b"f -1 -2 -3\n",
        11,
        "objects[1].file",
        ["line 4", "negative (relative) index", "positive"],
    ),
    (
        "obj-cr-only",
        GOOD + MESH,
        "m.obj",
        OBJ_TRI.replace(b"\n", b"\r") + b"f 1 2 3\r",
        11,
        "objects[1].file",
        ["CR-only", "LF only"],
    ),
    (
        "obj-texcoord-beyond",
        GOOD + MESH,
        "m.obj",
        OBJ_TRI + b"vt 0 0\nf 1/5 2/1 3/1\n",
        11,
        "objects[1].file",
        ["texture coordinate 5 of 1"],
    ),
    (
        "obj-normal-beyond",
        GOOD + MESH,
        "m.obj",
        OBJ_TRI + b"vn 0 0 1\nf 1//7 2//1 3//1\n",
        11,
        "objects[1].file",
        ["normal 7 of 1"],
    ),
    (
        "ply-face-of-2",
        GOOD + MESH,
        "m.ply",
        _ply("ascii", 1) + b"0 0 0\n1 0 0\n0 1 0\n2 0 1\n",
        11,
        "objects[1].file",
        ["face 0 has 2 vertices", "triangles only"],
    ),
    (
        "ply-quad",
        GOOD + MESH,
        "m.ply",
        _ply("ascii", 1) + b"0 0 0\n1 0 0\n0 1 0\n4 0 1 2 0\n",
        11,
        "objects[1].file",
        ["face 0 has 4 vertices"],
    ),
    (
        "ply-nan-vertex",
        GOOD + MESH,
        "m.ply",
        _ply("ascii", 1) + b"0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
        11,
        "objects[1].file",
        ["vertex 1", "finite"],
    ),
    (
        "ply-index-beyond",
        GOOD + MESH,
        "m.ply",
        _ply("binary_little_endian", 1) + PLY_TRI + struct.pack("<B3i", 3, 0, 1, 9),
        11,
        "objects[1].file",
        ["vertex 9 of 3"],
    ),
    (
        "ply-binary-truncated-faces",
        GOOD + MESH,
        "m.ply",
        _ply("binary_little_endian", 2) + PLY_TRI + struct.pack("<B3i", 3, 0, 1, 2) + b"\x03",
        11,
        "objects[1].file",
        ["bytes of data", "ends in element face"],
    ),
    (
        "ply-no-vertex-indices",
        GOOD + MESH,
        "m.ply",
        _ply("ascii", 1).replace(b"vertex_indices", b"corners") + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        11,
        "objects[1].file",
        ["vertex_indices"],
    ),
    # Float textures are opened (OpenEXR) or parsed (HDR, PFM) while loading, not by Mitsuba.
    (
        "texture-exr-signature-garbage-body",
        GOOD + TEXTURE,
        "t.exr",
        b"\x76\x2f\x31\x01" + b"\0" * 100,
        11,
        "objects[1].reflectance.image",
        ["cannot read texture file 't.exr'", "valid EXR"],
    ),
    (
        "texture-exr-truncated",
        GOOD + TEXTURE,
        "t.exr",
        lambda p: _exr(p, truncate=True),
        11,
        "objects[1].reflectance.image",
        ["cannot read texture file 't.exr'", "valid EXR"],
    ),
    (
        "texture-pfm-short-body",
        GOOD + TEXTURE,
        "t.pfm",
        _pfm(8, 8, 100),
        11,
        "objects[1].reflectance.image",
        ["400 bytes of pixel data", "8×8 RGB needs 768"],
    ),
    (
        "texture-pfm-nan",
        GOOD + TEXTURE,
        "t.pfm",
        _pfm(1, 1, 3)[:-4] + struct.pack("<f", float("nan")),
        11,
        "objects[1].reflectance.image",
        ["1 NaN or infinite"],
    ),
    (
        "texture-hdr-no-resolution",
        GOOD + TEXTURE,
        "t.hdr",
        _hdr(b"hello\n", b"\x80" * 256),
        11,
        "objects[1].reflectance.image",
        ["no resolution line", "valid HDR"],
    ),
    (
        "texture-hdr-huge",
        GOOD + TEXTURE,
        "t.hdr",
        _hdr(b"-Y 100000 +X 100000\n", b"\x80" * 256),
        11,
        "objects[1].reflectance.image",
        ["100000×100000 pixels", "2**26"],
    ),
    (
        "texture-hdr-truncated",
        GOOD + TEXTURE,
        "t.hdr",
        _hdr(b"-Y 8 +X 8\n", b"\x80" * 10),
        11,
        "objects[1].reflectance.image",
        ["10 bytes of pixel data", "8×8"],
    ),
    # Not a regular file: said as what it is, never "not found", and a FIFO is never opened.
    (
        "mesh-is-directory",
        GOOD + MESH,
        "d.obj",
        Path.mkdir,
        11,
        "objects[1].file",
        ["'d.obj' is a directory"],
    ),
    (
        "mesh-is-fifo",
        GOOD + MESH,
        "f.obj",
        os.mkfifo,
        11,
        "objects[1].file",
        ["is a FIFO, not a regular file"],
    ),
    (
        "texture-symlink-loop",
        GOOD + TEXTURE,
        "l.png",
        lambda p: p.symlink_to(p),
        11,
        "objects[1].reflectance.image",
        ["'l.png' is a symbolic link loop"],
    ),
    (
        "texture-is-device",
        GOOD + TEXTURE,
        "/dev/zero",
        lambda p: None,
        11,
        "objects[1].reflectance.image",
        ["is a device, not a regular file"],
    ),
    ("mask-is-fifo", MASK, "m.png", os.mkfifo, 8, "camera.aperture.mask", ["'m.png' is a FIFO"]),
    (
        "sensitivities-is-directory",
        CSV,
        "s.csv",
        Path.mkdir,
        5,
        "camera.sensor.sensitivities",
        ["is a directory"],
    ),
]


@pytest.mark.parametrize("case", FILE_CASES, ids=[c[0] for c in FILE_CASES])
def test_referenced_files_are_opened_and_validated(tmp_path, capsys, case):
    name, text, fname, content, line, key, words = case
    if callable(content):
        content(tmp_path / fname)
    else:
        (tmp_path / fname).write_bytes(content)
    test_bad_input_gives_one_located_message_and_exit_2(
        tmp_path, capsys, (name, text.replace("FILE", fname), line, key, words)
    )


@pytest.mark.parametrize(
    "fname, make",
    [
        ("t.exr", _exr),
        ("t.pfm", lambda p: p.write_bytes(_pfm(8, 8, 192))),
        ("t.hdr", lambda p: p.write_bytes(_hdr(b"-Y 8 +X 8\n", bytes([128, 128, 128, 129]) * 64))),
    ],
    ids=["exr", "pfm", "hdr"],
)
def test_valid_float_textures_are_accepted(tmp_path, capsys, fname, make):
    make(tmp_path / fname)
    scene = tmp_path / "scene.yaml"
    scene.write_text(GOOD + TEXTURE.replace("FILE", fname))
    assert main(["info", str(scene)]) == 0, capsys.readouterr().err


# (id, --set, key, words): the message is located at the --set, not at a scene line
SET_CASES = [
    ("empty-component", "camera..f_number=2", "camera..f_number", ["non-empty key path"]),
    ("empty-key", "=3", "(--set)", ["non-empty key path"]),
    ("trailing-dot", "camera.=3", "camera.", ["non-empty key path"]),
    ("unknown-nested", "camera.foo.bar=1", "camera.foo", ["unknown key"]),
    ("nan-value", "camera.f_number=.nan", "camera.f_number", ["finite"]),
    ("inf-value", "objects[0].emission=.inf", "objects[0].emission", ["finite"]),
    ("over-file-value", "camera.sensor.resolution=[100000, 24]", "camera.sensor.resolution[0]", ["16384"]),
    ("huge-integer", "render.spp=" + "9" * 5000, "render.spp", ["4300 digits", "sensible size"]),
]


@pytest.mark.parametrize("case", SET_CASES, ids=[c[0] for c in SET_CASES])
def test_bad_set_is_located_at_the_set(tmp_path, capsys, case):
    _, spec, key, words = case
    code, err, scene, out = _run(tmp_path, GOOD, capsys, ["--set", spec])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    where = spec if len(spec) <= 80 else spec[:79] + "…"  # a long --set is cut short
    prefix = f"{scene}:--set {where}: {key}: "
    assert lines[0].startswith(prefix), lines[0][:300]
    for w in words:
        assert w in lines[0], (w, lines[0][:300])
    assert not out.exists()


def test_file_over_the_size_limit_is_refused_at_once(tmp_path, capsys):
    import time

    from lenssim.scene.yaml_reader import MAX_FILE_BYTES

    scene = tmp_path / "big.yaml"
    with open(scene, "w") as fh:
        fh.write(GOOD)
        fh.write(("# " + "x" * 98 + "\n") * 500_000)  # 50 MB of comments
    start = time.perf_counter()
    code = main(["info", str(scene)])
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err == f"{scene}:1: (file): the file is 48.2 MiB; expected a scene file of at most 16 MiB"
    assert MAX_FILE_BYTES == 16 * 2**20
    assert elapsed < 0.5  # it is refused on its size, before reading


@pytest.mark.parametrize("case", [YAML_CASES[4], NUMBER_CASES[16]], ids=["alias-bomb", "5000-digits"])
def test_hostile_yaml_process_exits_2_quickly_without_traceback(tmp_path, case):
    test_cli_process_exits_2_without_traceback(tmp_path, case)


@pytest.mark.parametrize("stem", ["my scene", "szène", "a+b (2)"])
def test_file_name_with_spaces_or_accents_gives_a_safe_folder_name(tmp_path, capsys, stem):
    scene = tmp_path / f"{stem}.yaml"
    scene.write_text(GOOD.replace("name: bad\n", ""))
    assert main(["info", str(scene)]) == 0
    from lenssim.scene.loader import load_scene

    name = load_scene(scene).name
    assert name == {"my scene": "my_scene", "szène": "szene", "a+b (2)": "a_b__2_"}[stem]


def test_yaml_12_numbers_are_floats(tmp_path):
    from lenssim.scene.loader import load_scene

    text = (
        GOOD.replace("f_number: 2.0", "f_number: 2e0")
        .replace("focal_length_mm: 50.0", "focal_length_mm: 5E1")
        .replace("emission: 1.0", "emission: [.5, +1e0, -.5e-2]")
        .replace("width_mm: 36.0", "width_mm: +3.6e1")
    )
    scene = tmp_path / "scene.yaml"
    scene.write_text(text)
    with pytest.raises(Exception, match=r"objects\[0\]\.emission: .*-0\.005"):  # a float, so negative
        load_scene(scene)
    scene.write_text(text.replace("-.5e-2", "5e-1"))
    loaded = load_scene(scene, ["camera.focus_distance_m=2E0"])
    cam = loaded.scene.camera
    assert (cam.f_number, cam.focal_length_mm, cam.sensor.width_mm, cam.focus_distance_m) == (
        2.0,
        50.0,
        36.0,
        2.0,
    )
    assert loaded.scene.objects[0].emission == [0.5, 1.0, 0.5]


def test_exposure_auto_is_accepted(tmp_path):
    from lenssim.scene.loader import load_scene

    scene = tmp_path / "scene.yaml"
    scene.write_text(SENSOR.replace("  f_number: 2.0", "  f_number: 2.0\n  exposure_s: auto"))
    assert load_scene(scene).scene.camera.exposure_s == "auto"
    assert load_scene(scene, ["camera.exposure_s=0.02"]).scene.camera.exposure_s == 0.02


def test_mono_variant_on_the_command_line_is_refused_before_rendering(tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "camera: {model: pinhole, focal_length_mm: 20, sensor: {width_mm: 8, resolution: [8, 6]}}\n"
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "lenssim", "render", str(scene), "-o", str(out), "--variant", "llvm_ad_mono"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert ":1: --variant:" in proc.stderr and "mono" in proc.stderr
    assert not out.exists()


# Mitsuba BSDFs on objects (docs/scene-format.md, Mitsuba scenes and materials).
BSDF_CASES = [
    (
        "bsdf-unknown-parameter",
        GOOD.replace("emission: 1.0}", "emission: 1.0,\n     bsdf: {type: conductor, materail: Au}}"),
        11,
        "objects[0].bsdf.materail",
        ["unknown parameter of Mitsuba's 'conductor' BSDF; expected one of material, eta, k"],
    ),
    (
        "bsdf-unknown-plugin",
        GOOD.replace("emission: 1.0}", "emission: 1.0,\n     bsdf: {type: metal}}"),
        11,
        "objects[0].bsdf.type",
        ["expected a Mitsuba BSDF plugin, one of", "roughconductor"],
    ),
    (
        "bsdf-refused-by-mitsuba",
        GOOD.replace(
            "emission: 1.0}", "emission: 1.0,\n     bsdf: {type: conductor, material: Unobtainium}}"
        ),
        11,
        "objects[0].bsdf",
        ["Mitsuba refuses it", "Unobtainium"],
    ),
    # Values Mitsuba accepts but that have no physical meaning (it renders negative or unbounded
    # pixels from them): albedos and weights outside [0, 1], negative roughness, an IOR of 0.
    (
        "bsdf-negative-reflectance",
        GOOD.replace("emission: 1.0}", "emission: 1.0,\n     bsdf: {type: diffuse, reflectance: -5}}"),
        11,
        "objects[0].bsdf.reflectance",
        ["got -5", "in [0, 1]"],
    ),
    (
        "bsdf-reflectance-above-one",
        GOOD.replace(
            "emission: 1.0}",
            "emission: 1.0,\n     bsdf: {type: plastic, diffuse_reflectance: [0.5, 1.0e+30, 0]}}",
        ),
        11,
        "objects[0].bsdf.diffuse_reflectance",
        ["in [0, 1]"],
    ),
    (
        "bsdf-negative-roughness",
        GOOD.replace("emission: 1.0}", "emission: 1.0,\n     bsdf: {type: roughconductor, alpha: -1}}"),
        11,
        "objects[0].bsdf.alpha",
        ["≥ 0"],
    ),
    (
        "bsdf-metallic-above-one",
        GOOD.replace("emission: 1.0}", "emission: 1.0,\n     bsdf: {type: principled, metallic: 2.0}}"),
        11,
        "objects[0].bsdf.metallic",
        ["in [0, 1]"],
    ),
    (
        "bsdf-zero-ior",
        GOOD.replace("emission: 1.0}", "emission: 1.0,\n     bsdf: {type: dielectric, int_ior: 0}}"),
        11,
        "objects[0].bsdf.int_ior",
        ["index of refraction"],
    ),
]


@pytest.mark.parametrize("case", BSDF_CASES, ids=[c[0] for c in BSDF_CASES])
def test_bad_bsdf_gives_one_located_message_and_exit_2(tmp_path, capsys, case):
    _, text, line, key, words = case
    code, err, scene, out = _run(tmp_path, text, capsys)
    print(err.strip())
    m = MESSAGE.match(err.strip())
    assert code == 2 and m and err.strip().count("\n") == 0, err
    assert (m["file"], int(m["line"]), m["key"]) == (str(scene), line, key)
    assert all(w in m["msg"] for w in words), m["msg"]
    assert not out.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["figure", "coc-vs-depth", "--format", "jpg"],
        ["rendr", "x.yaml"],
        ["render"],
        ["sweep", "--jobs", "x"],
    ],
)
def test_command_line_mistakes_are_one_line_and_exit_2(argv, capsys):
    """argparse's own errors (a bad choice, a missing argument) are one line too, not a usage block."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err and "--help" in err


# --- a base XML's scene unit: float32 extents checked before rendering --------------------------
# Review finding: `unit_m: 1e-15` rendered an image of NaN (the camera's area·v², in scene units,
# overflowed float32) and was refused only after rendering, as an `-o` problem. The checks now move
# the camera and the YAML world into scene units as the renderer does and refuse what 32-bit floats
# cannot hold, at mitsuba_scene.unit_m (lenssim/scene/checks.py, check_scene_units).
UNIT_XML = """<scene version="3.0.0">
 <shape type="sphere"><float name="radius" value="100"/></shape>
</scene>
"""
UNIT_SCENE = """\
name: unit
mitsuba_scene: {{file: s.xml, unit_m: {unit}}}
render: {{spp: 4}}
camera:
  model: pinhole
  focal_length_mm: 50.0
  radiometry: {radiometry}
  sensor: {{width_mm: 36.0, resolution: [8, 6]}}
  pose: {{position: [0, 0, -1], look_at: [0, 0, 0]}}
"""
UNIT_CASES = [
    # (id, unit_m, radiometry, extra YAML, words)
    ("irradiance-weight-overflows", "1e-15", "irradiance", "", ["irradiance weight", "1e-15 m per scene"]),
    ("image-distance-beyond-float32-squares", "1e-30", "radiance", "", ["the camera's image distance 5e+28"]),
    ("camera-position-too-far", "1e-19", "radiance", "", ["the camera's position 1e+19"]),
    (
        "point-intensity-over-unit-squared",
        "1e-6",
        "radiance",
        "lights:\n  - {type: point, position: [0, 0, -0.5], intensity: 1e10}\n",
        ["lights[0]'s intensity 1e+22"],
    ),
    (
        "yaml-sphere-scale-cannot-be-inverted",
        "1e-13",
        "radiance",
        "objects:\n  - {type: sphere, center: [0, 0, 0], radius: 1.0}\n",
        ["objects[0] a to_world scale of 1e+13", "cannot invert"],
    ),
]


@pytest.mark.parametrize("case", UNIT_CASES, ids=[c[0] for c in UNIT_CASES])
def test_scene_unit_that_overflows_float32_is_refused_before_rendering(tmp_path, capsys, monkeypatch, case):
    import lenssim.api

    _, unit, radiometry, extra, words = case
    (tmp_path / "s.xml").write_text(UNIT_XML)
    monkeypatch.setattr(lenssim.api, "render", lambda *a, **k: pytest.fail("rendered"))
    text = UNIT_SCENE.format(unit=unit, radiometry=radiometry) + extra
    code, err, scene, out = _run(tmp_path, text, capsys)
    print(err.strip())
    m = MESSAGE.match(err.strip())
    assert code == 2 and m and err.strip().count("\n") == 0, err
    assert (m["file"], int(m["line"]), m["key"]) == (str(scene), 2, "mitsuba_scene.unit_m")
    assert all(w in m["msg"] for w in words), m["msg"]
    assert not out.exists()


def test_ordinary_scene_units_are_accepted(tmp_path):
    """The check refuses only what float32 cannot hold: millimetres and kilometres load."""
    from lenssim.scene.loader import load_scene

    (tmp_path / "s.xml").write_text(UNIT_XML)
    for unit in ("0.001", "1000"):
        scene = tmp_path / "scene.yaml"
        scene.write_text(UNIT_SCENE.format(unit=unit, radiometry="irradiance"))
        assert load_scene(scene).scene.mitsuba_scene.unit_m == float(unit)


def test_a_render_with_nan_pixels_says_so_names_suspects_and_writes_nothing(tmp_path, capsys, monkeypatch):
    """If a render still holds NaN or inf (a combination no check foresaw), the message says that
    the render produced them, which given values are the most extreme, and that nothing was
    written; it is located at the first suspect, not reported as an `-o` problem."""
    import types

    import numpy as np

    import lenssim.api

    def nan_render(*args, **kwargs):  # what the renderer returns, with one NaN and one inf
        image = np.full((24, 32, 3), 0.5, dtype=np.float32)
        image[0, 0, 1], image[1, 2, 0] = np.nan, np.inf
        return types.SimpleNamespace(image=image, sensor=None)

    monkeypatch.setattr(lenssim.api, "render", nan_render)
    text = GOOD.replace("emission: 1.0}", "emission: 3e8}")
    code, err, scene, out = _run(tmp_path, text, capsys)
    print(err.strip())
    m = MESSAGE.match(err.strip())
    assert code == 2 and m and err.strip().count("\n") == 0, err
    assert (m["file"], int(m["line"]), m["key"]) == (str(scene), 10, "objects[0].emission")
    assert "the render produced NaN or infinite pixels (2 of 2304 values of the image)" in m["msg"]
    assert "suspect values (the scene's most extreme): objects[0].emission = 3e+08;" in m["msg"]
    assert "nothing was written" in m["msg"] and ": -o:" not in err
    assert not out.exists()


# --- a bad unit_m with camera.match_scene_sensor ------------------------------------------------
# Hostile-test finding (round 3, #3): `--set mitsuba_scene.unit_m=0` on a scene that matches the
# XML's sensor said `camera.model: required key is missing` (the sensor's keys were not read, and
# the schema's camera error sorted before the --set's); in the file it was reported right only
# because line 9 comes before the camera. Now the mitsuba_scene section is checked first, at its key.
MATCH_XML = """<scene version="3.0.0">
 <sensor type="perspective"><float name="fov" value="40"/>
  <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film>
 </sensor>
 <shape type="sphere"><float name="radius" value="100"/></shape>
</scene>
"""
MATCH_SCENE = """\
name: match
render: {spp: 4}
camera:
  match_scene_sensor: true
mitsuba_scene: {file: s.xml, unit_m: 0.001}
"""
MATCH_CASES = [
    # (id, --set value or None with the value written in the file, words)
    ("zero-by-set", "0", ["got 0", "greater than 0"]),
    ("negative-by-set", "-1", ["got -1", "greater than 0"]),
    ("nan-by-set", ".nan", ["got nan", "finite"]),
    ("text-by-set", "abc", ["got 'abc'", "valid number"]),
    ("zero-in-file-after-camera", None, ["got 0", "greater than 0"]),
]


@pytest.mark.parametrize("case", MATCH_CASES, ids=[c[0] for c in MATCH_CASES])
@pytest.mark.parametrize("command", ["render", "info", "sweep"])
def test_bad_unit_m_with_match_scene_sensor_names_unit_m(tmp_path, capsys, monkeypatch, case, command):
    import lenssim.api

    _, value, words = case
    (tmp_path / "s.xml").write_text(MATCH_XML)
    scene = tmp_path / "scene.yaml"
    scene.write_text(MATCH_SCENE if value is not None else MATCH_SCENE.replace("unit_m: 0.001", "unit_m: 0"))
    monkeypatch.setattr(lenssim.api, "render", lambda *a, **k: pytest.fail("rendered"))
    extra = ["--set", f"mitsuba_scene.unit_m={value}"] if value is not None else []
    if command == "sweep" and value is None:
        extra = ["--set", "render.seed=0,1"]  # a sweep needs an axis
    out = ["-o", str(tmp_path / "out")] if command != "info" else []
    code = main([command, str(scene), *out, *extra])
    err = capsys.readouterr().err.strip()
    print(err)
    m = MESSAGE.match(err)
    assert code == 2 and m and err.count("\n") == 0, err
    where = f"--set mitsuba_scene.unit_m={value}" if value is not None else "5"
    assert (m["file"], m["line"], m["key"]) == (str(scene), where, "mitsuba_scene.unit_m"), err
    assert all(w in m["msg"] for w in words), m["msg"]
    assert not (tmp_path / "out").exists()


def test_bad_unit_m_in_a_sweep_axis_names_the_step(tmp_path, capsys):
    """A sweep axis `unit_m=0.001,0` is refused at its bad step, before anything renders."""
    (tmp_path / "s.xml").write_text(MATCH_XML)
    scene = tmp_path / "scene.yaml"
    scene.write_text(MATCH_SCENE)
    code = main(["sweep", str(scene), "-o", str(tmp_path / "out"), "--set", "mitsuba_scene.unit_m=0.001,0"])
    err = capsys.readouterr().err.strip()
    print(err)
    m = MESSAGE.match(err)
    assert code == 2 and m and err.count("\n") == 0, err
    assert (m["line"], m["key"]) == ("--set mitsuba_scene.unit_m=0", "mitsuba_scene.unit_m"), err
    assert "greater than 0" in m["msg"] and not (tmp_path / "out").exists()


# --- attack5: huge integers in colours, hints for the indexed item, non-string keys ---------------

BIG = "1" + "0" * 400  # an int beyond a double's range: math.isfinite(int) raised OverflowError

BIG_INT_CASES = [
    ("reflectance", GOOD.replace("emission: 1.0}", f"reflectance: {BIG}}}"), 10, "objects[0].reflectance"),
    ("emission-rgb", GOOD.replace("emission: 1.0}", f"emission: [1, {BIG}, 1]}}"), 10, "objects[0].emission"),
    (
        "checkerboard-colour",
        GOOD.replace(
            "emission: 1.0}", f"reflectance: {{checkerboard: {{squares: [2, 2], colors: [{BIG}, 0]}}}}}}"
        ),
        10,
        "objects[0].reflectance.checkerboard.colors",
    ),
    ("radiance", GOOD + f"lights:\n  - {{type: constant, radiance: {BIG}}}\n", 12, "lights[0].radiance"),
    (
        "intensity",
        GOOD + f"lights:\n  - {{type: point, position: [0, 0, 0], intensity: {BIG}}}\n",
        12,
        "lights[0].intensity",
    ),
    (
        "irradiance",
        GOOD + f"lights:\n  - {{type: directional, direction: [0, 0, 1], irradiance: -{BIG}}}\n",
        12,
        "lights[0].irradiance",
    ),
]


@pytest.mark.parametrize("case", BIG_INT_CASES, ids=[c[0] for c in BIG_INT_CASES])
def test_a_huge_integer_colour_is_one_located_line_and_exit_2(tmp_path, capsys, case):
    """A 401-digit integer colour was an internal error (OverflowError, exit 1)."""
    _, text, line, key = case
    scene = tmp_path / "scene.yaml"
    scene.write_text(text)
    code = main(["info", str(scene)])
    err = capsys.readouterr().err.strip()
    print(err)
    m = MESSAGE.match(err)
    assert code == 2 and m and err.count("\n") == 0, err
    assert (m["file"], int(m["line"]), m["key"]) == (str(scene), line, key), err
    assert "of finite numbers at most 1e+18" in m["msg"], m["msg"]


def test_a_huge_integer_colour_by_set_and_through_the_api_is_a_scene_error(tmp_path, capsys):
    from lenssim import api
    from lenssim.scene.loader import SceneError

    scene = tmp_path / "scene.yaml"
    scene.write_text(GOOD)
    code = main(["info", str(scene), "--set", f"objects[0].emission=[1, 1, {BIG}]"])
    err = capsys.readouterr().err.strip()
    m = MESSAGE.match(err)
    assert code == 2 and m and err.count("\n") == 0, err
    assert m["line"].startswith("--set objects[0].emission=") and m["key"] == "objects[0].emission", err
    scene.write_text(GOOD.replace("emission: 1.0}", f"reflectance: {BIG}}}"))
    with pytest.raises(SceneError, match=r"objects\[0\]\.reflectance: .*finite numbers at most 1e\+18"):
        api.load_scene(scene)


def test_unknown_key_hint_uses_the_indexed_item_type(tmp_path, capsys):
    """objects[1] is a rectangle: the keys offered are the rectangle's, not objects[0]'s sphere's."""
    text = GOOD + "  - {type: rectangle, center: [0, 0, 5], size: [6, 6], normal: [0, 0, -1], radius: 1}\n"
    scene = tmp_path / "scene.yaml"
    scene.write_text(text)
    code = main(["info", str(scene)])
    err = capsys.readouterr().err.strip()
    print(err)
    m = MESSAGE.match(err)
    assert code == 2 and m and (int(m["line"]), m["key"]) == (11, "objects[1].radius"), err
    offered = m["msg"].split("expected one of: ")[1].split(", ")
    assert "size" in offered and "normal" in offered and "radius" not in offered, m["msg"]
    assert "did you mean" not in m["msg"], m["msg"]


@pytest.mark.parametrize(
    "text, line, key",
    [
        (GOOD + "\nnull: x\n", 12, "null"),
        (GOOD + "\n1.5: x\n", 12, "1.5"),
        (GOOD + "\ntrue: x\n", 12, "true"),
        (GOOD + "\n3: x\n", 12, "3"),
        (GOOD.replace("  f_number: 2.0\n", "  f_number: 2.0\n  ~: 4\n"), 8, "camera.null"),
        (GOOD.replace("  f_number: 2.0\n", "  f_number: 2.0\n  7: 4\n"), 8, "camera.7"),
        (GOOD.replace("radius: 0.2,", "radius: 0.2, true: 1,"), 10, "objects[0].true"),
    ],
    ids=["top-null", "top-float", "top-true", "top-int", "camera-null", "camera-int", "object-true"],
)
def test_a_key_that_is_not_a_string_is_named_as_written_at_its_line(tmp_path, capsys, text, line, key):
    """Was `(scene)` at line 1 (null, 1.5), `camera` (camera: {~: 4}), `[True]` / `[3]` (read as
    list indexes)."""
    scene = tmp_path / "scene.yaml"
    scene.write_text(text)
    code = main(["info", str(scene)])
    err = capsys.readouterr().err.strip()
    print(err)
    m = MESSAGE.match(err)
    assert code == 2 and m and err.count("\n") == 0, err
    assert (int(m["line"]), m["key"]) == (line, key), err
    assert "expected a string key" in m["msg"], m["msg"]


def test_a_reflectance_spectrum_above_1_is_refused_like_an_rgb_one(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    cases = [
        ("{spectrum: [[400, 5], [500, 0.5]]}", "reach 5"),
        ("{spectrum: [[400, 0.5], [500, 0.6]], scale: 2}", "reach 1.2"),
        ("{illuminant: D65}", "reach 1.178"),  # D65 / D65(560 nm) peaks at 117.8/100 (460 nm)
        ("{colorchecker: 18, scale: 2}", "reach 1.78"),  # the white patch peaks near 0.89
        ("{checkerboard: {squares: [2, 2], colors: [{spectrum: [[400, 2], [500, 1]]}, 0]}}", "reach 2"),
        # just above 1: the value is shown unrounded (":g" printed "reach 1")
        ("{spectrum: [[400, 1.0], [500, 1.0]], scale: 1.0000000001}", "reach 1.0000000001"),
        ("{colorchecker: 18, scale: 1.1249}", "reach 1.00"),
    ]
    for value, words in cases:
        scene.write_text(GOOD.replace("emission: 1.0}", f"reflectance: {value}}}"))
        code = main(["info", str(scene)])
        err = capsys.readouterr().err.strip()
        print(err)
        m = MESSAGE.match(err)
        assert code == 2 and m and err.count("\n") == 0, err
        assert m["key"].startswith("objects[0].reflectance"), err
        assert "expected a reflectance in [0, 1]" in m["msg"] and words in m["msg"], m["msg"]
    # at 1, and any emission or light spectrum, accepted
    for value in (
        "{spectrum: [[400, 1], [500, 0.5]]}",
        "{colorchecker: 18}",
        "{illuminant: D65, scale: 0.8}",
    ):
        scene.write_text(GOOD.replace("emission: 1.0}", f"emission: 1.0, reflectance: {value}}}"))
        assert main(["info", str(scene)]) == 0, capsys.readouterr().err
    scene.write_text(GOOD.replace("emission: 1.0}", "emission: {spectrum: [[400, 50], [500, 5]]}}"))
    assert main(["info", str(scene)]) == 0, capsys.readouterr().err
    capsys.readouterr()
