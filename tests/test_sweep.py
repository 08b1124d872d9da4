"""Sweeps (lenssim/sweep.py): the grid of --set values, one loaded scene and one compiled kernel
for every step, bit-identical to fresh renders, and the sweep folder as one atomic output."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lenssim import api, sweep
from lenssim.cli import main
from lenssim.scene.loader import SceneError

SCENE = """\
name: sw
render: {spp: 2, seed: 3}
camera:
  model: thin_lens
  sensor: {width_mm: 36.0, resolution: [32, 24]}
  focal_length_mm: 50.0
  f_number: 2.0
  focus_distance_m: 2.0
objects:
  - {type: sphere, center: [0, 0, 2], radius: 0.3, reflectance: [0.7, 0.5, 0.3]}
  - {type: rectangle, center: [0, 0, 4], size: [6, 6], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [8, 8], colors: [0.8, 0.1]}}}
lights:
  - {type: constant, radiance: 0.5}
  - {type: point, position: [1, -1, 0], intensity: 2.0}
"""


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "sw.yaml"
    path.write_text(SCENE)
    return path


def test_values_lists_linear_and_geometric_ranges():
    # Linear: a + (b − a)·i/(n − 1); geometric: a·(b/a)^(i/(n − 1)); the last value is b exactly.
    assert sweep.parse_axis("camera.f_number=1.4,2,2.8").values == [1.4, 2, 2.8]
    assert sweep.parse_axis("k=0.5:4:8").values == pytest.approx([0.5 + 0.5 * i for i in range(8)])
    log = sweep.parse_axis("k=log:1.4:16:7").values
    assert log[-1] == 16.0 and log == pytest.approx([1.4 * (16 / 1.4) ** (i / 6) for i in range(7)])
    # Commas inside brackets belong to one value (an RGB triple).
    assert sweep.parse_axis("k=[1,0,0],[0,1,0]").values == [[1, 0, 0], [0, 1, 0]]


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("camera.f_number=1:0:5", "START < STOP"),
        ("camera.f_number=log:-1:2:3", "0 < START"),
        ("camera.f_number=1:2:1", "2 <= COUNT"),
        ("camera.f_number=1,,2", "empty value"),
    ],
)
def test_bad_values_are_one_located_line(spec, words):
    with pytest.raises(SceneError) as err:
        sweep.parse_axis(spec, "s.yaml")
    text = str(err.value)
    print(text)
    assert text.startswith(f"s.yaml:--set {spec}: camera.f_number: ") and words in text
    assert "\n" not in text


def test_grid_over_max_steps_is_refused_before_rendering(scene_file):
    with pytest.raises(SceneError, match="expected at most 10000"):
        sweep.run(scene_file, ["camera.f_number=1:2:101", "camera.focus_distance_m=1:3:100"])


def test_sweep_step_is_bit_identical_to_a_fresh_render_and_compiles_nothing_new(scene_file, variant):
    # One loaded scene and one kernel for the whole f-number sweep: after the first step no new
    # kernel (by hash) is launched, and each step equals a fresh render of its parameters.
    result = sweep.run(scene_file, {"camera.f_number": [1.4, 2.8, 5.6]}, variant=variant)
    c = result.index["compiles"]
    print(c)
    assert c["scene_loads"] == 1 and c["new_kernels_per_step"][1:] == [0, 0]
    fresh = api.render(scene_file, ["camera.f_number=2.8"], variant=variant)
    assert np.array_equal(result.results[1].image, fresh.image)
    # Exposure differences stay visible: one preview scale for every step.
    assert result.png_scale is not None and result.index["png_exposure"]["mode"] == "shared"


def test_focus_and_light_value_sweeps_keep_the_scene(scene_file, variant):
    focus = sweep.run(scene_file, {"camera.focus_distance_m": [1.0, 3.0]}, variant=variant)
    light = sweep.run(scene_file, {"lights[1].intensity": [1.0, 4.0]}, variant=variant)
    assert focus.index["compiles"]["scene_loads"] == 1 and light.index["compiles"]["scene_loads"] == 1
    fresh = api.render(scene_file, ["lights[1].intensity=4.0"], variant=variant)
    assert np.array_equal(light.results[1].image, fresh.image)
    # A point light's image scales with its intensity, exactly up to float rounding.
    a, b = light.results[0].image, light.results[1].image
    assert not np.array_equal(a, b)


def test_structure_keys_reload_the_scene(scene_file, variant):
    result = sweep.run(scene_file, {"camera.sensor.resolution": [[32, 24], [16, 12]]}, variant=variant)
    assert result.index["compiles"]["scene_loads"] == 2
    assert result.results[1].image.shape == (12, 16, 3)


def test_cli_sweep_writes_steps_index_and_sheet_atomically(scene_file, tmp_path, capsys, variant):
    out = tmp_path / "out"
    argv = [
        "sweep",
        str(scene_file),
        "--set",
        "camera.f_number=2,4",
        "--set",
        "render.seed=1",
        "-o",
        str(out),
    ]
    assert main([*argv, "--variant", variant, "-q"]) == 0
    index = json.loads((out / "index.json").read_text())
    assert [s["name"] for s in index["steps"]] == ["000", "001"]
    assert [s["params"] for s in index["steps"]] == [{"camera.f_number": 2}, {"camera.f_number": 4}]
    assert (out / "sheet.png").is_file() and (out / "001" / "image.exr").is_file()
    metas = [json.loads((out / n / "meta.json").read_text()) for n in ("000", "001")]
    assert (
        metas[0]["png_exposure"]["scale"]
        == metas[1]["png_exposure"]["scale"]
        == index["png_exposure"]["scale"]
    )
    # A file of the user's inside a step folder: the sweep folder is not replaced, nothing deleted.
    (out / "001" / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main([*argv, "--variant", variant]) == 2
    err = capsys.readouterr().err.strip()
    print(err)
    assert "notes.txt" in err and len(err.splitlines()) == 1
    assert (out / "001" / "notes.txt").read_text() == "mine"


def test_cli_bad_range_is_one_line_and_exit_2(scene_file, tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["sweep", str(scene_file), "--set", "camera.f_number=log:-1:2:3", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{scene_file}:--set camera.f_number=log:-1:2:3: camera.f_number:")
    assert not out.exists()


def test_cli_same_key_twice_is_refused_at_the_second_set(scene_file, tmp_path, capsys):
    out = tmp_path / "never"
    argv = ["sweep", str(scene_file), "--set", "camera.f_number=2,4", "--set", "camera.f_number=8,16"]
    assert main([*argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{scene_file}:--set camera.f_number=8,16: camera.f_number: given twice")
    assert "\n" not in err
    assert not out.exists()


LENS_SCENE = """\
name: swl
render: {spp: 2, seed: 3}
camera:
  model: lens_system
  lens: {file: plano_convex_50mm}
  focus_distance_m: 2.0
  sensor: {width_mm: 12.0, resolution: [16, 12]}
objects:
  - {type: sphere, center: [0, 0, 2], radius: 0.1, emission: 1.0}
lights:
  - {type: constant, radiance: 0.2}
"""


def test_a_lens_system_step_equals_a_fresh_render(tmp_path, variant):
    """A lens_system camera precomputes its pupil table from K and the sensor at load time: a
    sweep of the sensor width must reload (it kept the old image while meta.json recorded the new
    field of view), and each step equals a fresh render."""
    if variant.startswith("scalar"):
        pytest.skip("lens_system renders in the vectorised variants only")
    path = tmp_path / "swl.yaml"
    path.write_text(LENS_SCENE)
    result = sweep.run(path, {"camera.sensor.width_mm": [12.0, 6.0]}, variant=variant)
    assert result.index["compiles"]["scene_loads"] == 2
    fresh = api.render(path, ["camera.sensor.width_mm=6.0"], variant=variant)
    assert np.array_equal(result.results[1].image, fresh.image)
    assert not np.array_equal(result.results[0].image, result.results[1].image)


# Review finding: sweep errors named the scene file sometimes as typed, sometimes absolute (a
# step's scene was loaded through its absolute path). Every message now names FILE as the user
# typed it, as `lenssim render` does; where both commands refuse the same value the lines match.
@pytest.mark.parametrize(
    "sweep_args, render_args, prefix",
    [
        (["--set", "camera.f_number=0,2"], ["--set", "camera.f_number=0"], "sw.yaml:--set camera.f_number=0"),
        (["--set", "camera.fnumber=1,2"], ["--set", "camera.fnumber=1"], "sw.yaml:--set camera.fnumber=1: "),
        # a later step: validated from the file's one read (loader.scene_from_read), the same line
        (["--set", "camera.f_number=2,0"], ["--set", "camera.f_number=0"], "sw.yaml:--set camera.f_number=0"),
        (["--set", "camera.f_number=log:-1:2:3"], None, "sw.yaml:--set camera.f_number=log:-1:2:3: "),
        (["--set", "camera.f_number=2,4", "--png-exposure", "x"], None, "sw.yaml:1: --png-exposure: "),
        (["--set", "camera.f_number=2,4", "--jobs", "0"], None, "sw.yaml:1: --jobs: "),
        (["--unset", "camera.f_number"], None, "sw.yaml:1: --set: "),
    ],
)
def test_sweep_errors_name_the_scene_file_as_typed_like_render(
    scene_file, tmp_path, monkeypatch, capsys, sweep_args, render_args, prefix
):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "sw.yaml", *sweep_args, "-o", "never"]) == 2
    err = capsys.readouterr().err.strip()
    print(err)
    assert err.startswith(prefix) and "\n" not in err and str(tmp_path) not in err, err
    if render_args is not None:
        assert main(["render", "sw.yaml", *render_args, "-o", "never"]) == 2
        assert capsys.readouterr().err.strip() == err
    assert not (tmp_path / "never").exists()


def test_a_step_loaded_from_another_working_directory_is_named_as_typed(scene_file, tmp_path, monkeypatch):
    """A Dask worker may run elsewhere: it loads through the absolute path, and its errors still
    name the scene file (and the files beside it) as the user typed them."""
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)
    arg = sweep._scene_arg("sw.yaml", [])
    assert arg[1] == "sw.yaml" and arg[3] == str(tmp_path)
    monkeypatch.chdir(tmp_path / "sub")
    with pytest.raises(SceneError) as err:
        sweep._load(arg, ["camera.f_number=0"])
    print(err.value)
    assert err.value.file == "sw.yaml" and err.value.key == "camera.f_number"
    with pytest.raises(SceneError) as err:
        sweep._load(arg, ["objects[1].reflectance={image: nope.png}"])
    print(err.value)
    assert err.value.file == "sw.yaml"
    assert sweep._load(arg, ["camera.f_number=4"]).scene.camera.f_number == 4.0


def test_a_step_rendering_nan_is_named_as_the_scene_s_problem_and_nothing_is_written(
    scene_file, tmp_path, monkeypatch, capsys
):
    """As `lenssim render`: NaN/inf pixels are reported with the step and its suspect values,
    not as a problem of the sweep folder (-o), and no folder is written."""
    import types

    from lenssim.rendering import renderer

    def nan_render(loaded, **kwargs):
        image = np.full((24, 32, 3), 0.25, dtype=np.float32)
        image[3, 4, 2] = np.nan
        return types.SimpleNamespace(image=image, sensor=None)

    monkeypatch.setattr(renderer, "render", nan_render)
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "sw.yaml", "--set", "lights[1].intensity=2e7,4e7", "-o", "never"]) == 2
    err = capsys.readouterr().err.strip()
    print(err)
    assert err.startswith("sw.yaml:--set lights[1].intensity=2e7: lights[1].intensity: step 000 (--set ")
    assert "the render produced NaN or infinite pixels (1 of 2304 values of the image)" in err
    assert "lights[1].intensity = 2e+07" in err and "nothing was written" in err and ": -o:" not in err
    assert not (tmp_path / "never").exists()


def test_a_worker_without_the_submitter_s_folder_gives_one_located_line(scene_file, tmp_path, monkeypatch):
    """A Dask worker on another machine may not have the folder the sweep was submitted from:
    the step fails with one SceneError naming the scene as typed and the missing folder (no
    FileNotFoundError traceback from comparing the folders), and the error survives pickling,
    as it must to come back from a worker."""
    import pickle

    monkeypatch.chdir(tmp_path)
    arg = sweep._scene_arg("sw.yaml", [])
    gone = str(tmp_path / "not-on-this-worker")
    arg = (*arg[:3], gone, *arg[4:])
    with pytest.raises(SceneError) as err:
        sweep._load(arg, ["camera.f_number=4"])
    print(err.value)
    assert err.value.file == "sw.yaml" and gone in err.value.message and "\n" not in str(err.value)
    back = pickle.loads(pickle.dumps(err.value))
    assert type(back) is SceneError and str(back) == str(err.value)


# Issue 11 §1: every continuous camera, light and material value a sweep can change keeps the one
# loaded Mitsuba scene and its compiled kernel: the kernels (by hash) of the first step are all the
# sweep launches (new_kernels_per_step [k, 0, 0, ...], one scene load), and every step equals a
# fresh render of its parameters bit for bit.
PINHOLE = ["camera.model=pinhole", "--unset camera.f_number", "--unset camera.focus_distance_m"]


@pytest.mark.parametrize(
    ("key", "values", "fixed"),
    [
        ("camera.f_number", [1.4, 4.0, 8.0], []),
        ("camera.focus_distance_m", [1.0, 3.0, 6.0], []),
        ("camera.focal_length_mm", [35.0, 50.0, 85.0], []),
        ("camera.sensor.width_mm", [24.0, 36.0], []),
        ("camera.aperture.rotation_deg", [0.0, 20.0], ["camera.aperture={blades: 5}"]),
        ("camera.aperture_diameter_mm", [1.0, 4.0], PINHOLE),
        ("lights[0].radiance", [0.2, 1.0], []),
        ("lights[1].intensity", [1.0, 4.0], []),
        ("objects[0].reflectance", [[0.7, 0.5, 0.3], [0.2, 0.4, 0.6]], []),
        ("objects[0].reflectance", [0.3, 0.6], []),
        ("objects[1].reflectance.checkerboard.colors", [[0.8, 0.1], [0.5, 0.2]], []),
        ("objects[0].emission", [0.5, 2.0], []),
    ],
)
def test_a_value_sweep_loads_once_compiles_for_its_first_step_only_and_equals_fresh_renders(
    scene_file, variant, key, values, fixed
):
    result = sweep.run(scene_file, {key: values}, overrides=fixed, variant=variant)
    c = result.index["compiles"]
    print(key, c)
    assert c["scene_loads"] == 1 and c["new_kernels_per_step"][0] > 0
    assert c["new_kernels_per_step"][1:] == [0] * (len(values) - 1)
    assert [s["scene_loaded"] for s in result.index["steps"]] == [True] + [False] * (len(values) - 1)
    for value, step in zip(values, result.results, strict=True):
        fresh = api.render(scene_file, [*fixed, f"{key}={json.dumps(value)}"], variant=variant)
        assert np.array_equal(step.image, fresh.image), value
    assert not np.array_equal(result.results[0].image, result.results[-1].image)


def test_cli_focus_sweep_steps_equal_lenssim_render_of_each_step(scene_file, tmp_path, variant):
    from lenssim.io.exr import read_exr

    values = ["1.0", "2.5", "6.0"]
    out = tmp_path / "sweep"
    spec = f"camera.focus_distance_m={','.join(values)}"
    assert main(["sweep", str(scene_file), "--set", spec, "-o", str(out), "--variant", variant, "-q"]) == 0
    index = json.loads((out / "index.json").read_text())
    print(index["compiles"])
    assert index["compiles"]["scene_loads"] == 1 and index["compiles"]["new_kernels_per_step"][1:] == [0, 0]
    for i, v in enumerate(values):
        single = tmp_path / f"render{i}"
        argv = ["render", str(scene_file), "--set", f"camera.focus_distance_m={v}", "-o", str(single)]
        assert main([*argv, "--variant", variant, "-q"]) == 0
        swept, _ = read_exr(out / f"{i:03d}" / "image.exr")
        rendered, _ = read_exr(single / "image.exr")
        assert np.array_equal(swept, rendered), v
        assert (out / f"{i:03d}" / "image.png").read_bytes() != b""


def test_the_sheet_and_shared_exposure_are_computed_when_read_or_written(
    scene_file, tmp_path, monkeypatch, variant
):
    """run() renders the steps; the shared preview exposure, the index and the contact sheet are
    derived from them once, when read or written (a sweep that is not written does not pay them)."""
    calls = {"sheet": 0, "scale": 0}
    real_sheet, real_scale = sweep.contact_sheet, sweep._shared_scale

    def sheet(*args):
        calls["sheet"] += 1
        return real_sheet(*args)

    def scale(*args):
        calls["scale"] += 1
        return real_scale(*args)

    monkeypatch.setattr(sweep, "contact_sheet", sheet)
    monkeypatch.setattr(sweep, "_shared_scale", scale)
    result = sweep.run(scene_file, {"camera.f_number": [2.0, 4.0]}, variant=variant)
    assert calls == {"sheet": 0, "scale": 0}
    assert result.sheet is result.sheet and result.index is result.index
    assert calls == {"sheet": 1, "scale": 1}
    assert result.sheet.dtype == np.uint8 and result.index["png_exposure"]["scale"] == result.png_scale
    written = sweep.run(scene_file, {"camera.f_number": [2.0, 4.0]}, tmp_path / "o", variant=variant)
    assert calls == {"sheet": 2, "scale": 2} and (tmp_path / "o" / "sheet.png").is_file()
    assert np.array_equal(written.sheet, result.sheet)


def test_png_exposure_auto_exposes_each_step_by_itself(scene_file, tmp_path, variant):
    """``--png-exposure auto`` (docs/sweeps.md): each step's preview scale is the single-render
    rule over its own pixels, 1 / P99(Y) (lenssim.io.png.preview_scale); it used to fail with
    float('auto')."""
    from lenssim.io.png import preview_scale

    out = tmp_path / "o"
    result = sweep.run(
        scene_file, {"lights[1].intensity": [1.0, 40.0]}, out, png_exposure="auto", variant=variant
    )
    assert result.png_scale is None and result.index["png_exposure"] == {"mode": "auto", "scale": None}
    metas = [json.loads((out / n / "meta.json").read_text()) for n in ("000", "001")]
    scales = [m["png_exposure"]["scale"] for m in metas]
    print(scales)
    assert scales == [preview_scale(r.image) for r in result.results] and scales[0] != scales[1]
    assert [s["figures"]["png_exposure_scale"] for s in result.index["steps"]] == scales


def test_an_exposure_sweep_runs_the_pipeline_on_one_scene_and_equals_fresh_renders(variant):
    """camera.exposure_s is the sensor pipeline's (numpy, after the render): the Mitsuba scene and
    its kernel are kept, and each step's raw mosaic equals a fresh render's (the noise seeded
    alike)."""
    from pathlib import Path

    scene = Path(__file__).resolve().parents[1] / "scenes" / "sensor_noise.yaml"
    fixed = ["camera.sensor.resolution=[32,24]", "render.spp=2"]
    values = [2e-6, 8e-6]  # well below the full well at 32×24 pixels (ISO 3200: 8 DN/e-)
    result = sweep.run(scene, {"camera.exposure_s": values}, overrides=fixed, variant=variant)
    c = result.index["compiles"]
    print(c)
    assert c["scene_loads"] == 1 and c["new_kernels_per_step"][1:] == [0]
    for value, step in zip(values, result.results, strict=True):
        fresh = api.render(scene, [*fixed, f"camera.exposure_s={value}"], variant=variant)
        assert np.array_equal(step.image, fresh.image) and np.array_equal(
            step.sensor.raw_dn, fresh.sensor.raw_dn
        )
    assert not np.array_equal(result.results[0].sensor.raw_dn, result.results[1].sensor.raw_dn)


@pytest.mark.parametrize(
    ("key", "values"), [("camera.focus_distance_m", [1.0, 3.0]), ("camera.f_number", [4.0, 8.0])]
)
def test_a_lens_system_focus_or_f_number_sweep_reloads_and_equals_fresh_renders(
    tmp_path, variant, key, values
):
    """docs/sweeps.md: a lens_system camera reloads for any change of its parameters (its
    prescription is one property, its exit-pupil table built at load); each step is still a fresh
    render's image."""
    path = tmp_path / "swl.yaml"
    path.write_text(LENS_SCENE)
    result = sweep.run(path, {key: values}, variant=variant)
    print(result.index["compiles"])
    assert result.index["compiles"]["scene_loads"] == 2
    for value, step in zip(values, result.results, strict=True):
        assert np.array_equal(step.image, api.render(path, [f"{key}={value}"], variant=variant).image)


def test_a_grey_to_coloured_value_reloads_once_and_equals_fresh_renders(scene_file, variant):
    """A grey colour is a `uniform` texture, a coloured one `rgb` (lenssim/scene/to_mitsuba.py):
    the switch is structure, the next coloured value is not."""
    values = [[0.5, 0.5, 0.5], [1.0, 0.2, 0.3], [0.2, 0.3, 1.0]]
    result = sweep.run(scene_file, {"lights[0].radiance": values}, variant=variant)
    print(result.index["compiles"])
    assert [s["scene_loaded"] for s in result.index["steps"]] == [True, True, False]
    for value, step in zip(values, result.results, strict=True):
        fresh = api.render(scene_file, [f"lights[0].radiance={json.dumps(value)}"], variant=variant)
        assert np.array_equal(step.image, fresh.image)


# Review 5 (sweep): one read of the scene file for every step; the cached outputs of a result.
def test_every_step_is_built_from_one_read_of_the_scene_file(scene_file, monkeypatch, variant):
    """The file is read and parsed once, before any step is validated: an edit of the file while
    the sweep validates its steps (here: during step 0's validation) reaches no step, so the
    steps never split between two versions of the file."""
    from lenssim.scene import loader

    real = loader.scene_from_data
    edited = SCENE.replace("name: sw", "name: edited").replace("radius: 0.3", "radius: 0.5")

    def edit_then_validate(*args, **kwargs):
        scene_file.write_text(edited)
        return real(*args, **kwargs)

    monkeypatch.setattr(loader, "scene_from_data", edit_then_validate)
    result = sweep.run(scene_file, {"camera.focus_distance_m": [1.0, 3.0, 6.0]}, variant=variant)
    seen = [(s.loaded.name, s.loaded.scene.objects[0].radius) for s in result.steps]
    print(seen)
    assert seen == [("sw", 0.3)] * 3


def test_a_step_is_loaded_from_the_submitter_s_read_not_the_file(scene_file, tmp_path, monkeypatch):
    """What a step loads from (`_load`: this process, a --jobs worker, a Dask worker) carries the
    one parse of the file: a step loads, and its errors read as before, with the file gone."""
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)
    arg = sweep._scene_arg("sw.yaml", [])
    scene_file.unlink()
    assert sweep._load(arg, ["camera.f_number=4"]).scene.camera.f_number == 4.0
    monkeypatch.chdir(tmp_path / "sub")  # a worker in another working directory
    assert sweep._load(arg, ["camera.f_number=8"]).scene.camera.f_number == 8.0
    with pytest.raises(SceneError) as err:
        sweep._load(arg, ["camera.f_number=0"])
    print(err.value)
    assert err.value.file == "sw.yaml" and err.value.key == "camera.f_number"


@pytest.fixture(scope="module")
def two_steps(tmp_path_factory, variant):
    path = tmp_path_factory.mktemp("two") / "sw.yaml"
    path.write_text(SCENE)
    return sweep.run(path, {"camera.f_number": [2.0, 4.0]}, variant=variant)


def test_setting_png_scale_recomputes_the_sheet_and_index(two_steps):
    import copy

    result = copy.copy(two_steps)  # the module's result stays as run() left it
    old_sheet, old_index = result.sheet, result.index
    scale = result.png_scale
    print("shared scale", scale)
    result.png_scale = 4.0 * scale
    assert result.index is not old_index and result.index["png_exposure"]["scale"] == 4.0 * scale
    assert np.array_equal(result.sheet, sweep.contact_sheet(result.steps, 4.0 * scale))
    assert not np.array_equal(result.sheet, old_sheet)


def test_the_cached_outputs_take_no_part_in_equality_or_repr(two_steps):
    import copy

    read = copy.copy(two_steps)
    fresh = copy.copy(two_steps)
    assert read.sheet.size and read.index and read.png_scale is not None
    assert read == fresh and repr(read) == repr(fresh)
    assert "_sheet" not in repr(read) and "_index" not in repr(read)


@pytest.mark.parametrize("filled", [False, True])
def test_a_sweep_result_and_step_pickle_with_and_without_their_caches(two_steps, filled):
    import copy
    import pickle

    result = copy.copy(two_steps)
    if filled:
        result.sheet, result.index  # noqa: B018 - fills the caches
    back = pickle.loads(pickle.dumps(result))
    if not filled:
        assert back._index is sweep._UNSET and back._sheet is sweep._UNSET
        assert back._png_scale is sweep._UNSET
    assert back.index == result.index and np.array_equal(back.sheet, result.sheet)
    assert back.png_scale == result.png_scale
    step = pickle.loads(pickle.dumps(result.steps[1]))
    assert step.name == "001" and step.params == {"camera.f_number": 4.0}
    assert np.array_equal(step.result.image, result.steps[1].result.image)


def test_sweep_applies_set_and_unset_in_command_line_order_as_render_refuses(
    scene_file, tmp_path, monkeypatch, capsys
):
    """attack5 #5: `--set camera.f_number=2 --unset camera.f_number` leaves the thin lens without
    its f-number; render refuses it, so every step of the sweep must be refused the same way
    (the sweep used to apply every --unset first, then the --set, and accepted it)."""
    monkeypatch.chdir(tmp_path)
    given = ["--set", "camera.f_number=2", "--unset", "camera.f_number"]
    assert main(["sweep", "sw.yaml", *given, "--set", "lights[0].radiance=1,2", "-o", "never"]) == 2
    err = capsys.readouterr().err.strip()
    print(err)
    for value in ("1", "2"):
        argv = ["render", "sw.yaml", *given, "--set", f"lights[0].radiance={value}", "-o", "never"]
        assert main(argv) == 2
        assert capsys.readouterr().err.strip() == err
    assert "\n" not in err and "f_number" in err
    assert not (tmp_path / "never").exists()


def test_sweep_step_with_an_axis_before_an_unset_equals_render_of_the_step(scene_file, tmp_path, variant):
    """attack5 #5, the other way round: `--set objects[0].radius=0.3,0.5 --unset objects[0]`
    sets the sphere's radius, then removes the sphere; render accepts that, and each sweep step
    must be that render (same image, same recorded overrides in order), not an error about
    `objects[0].radius` on the rectangle that moved up."""
    from lenssim.io.exr import read_exr

    out = tmp_path / "sweep"
    tail = ["--unset", "objects[0]", "--set", "camera.f_number=4", "--variant", variant, "-q"]
    argv = ["sweep", str(scene_file), "--set", "objects[0].radius=0.3,0.5", *tail, "-o", str(out)]
    assert main(argv) == 0
    index = json.loads((out / "index.json").read_text())
    assert index["fixed_overrides"] == ["--unset objects[0]", "camera.f_number=4"]
    for i, v in enumerate(["0.3", "0.5"]):
        single = tmp_path / f"render{i}"
        assert (
            main(["render", str(scene_file), "--set", f"objects[0].radius={v}", *tail, "-o", str(single)])
            == 0
        )
        step_meta = json.loads((out / f"{i:03d}" / "meta.json").read_text())
        single_meta = json.loads((single / "meta.json").read_text())
        print(step_meta["overrides"])
        assert (
            step_meta["overrides"]
            == single_meta["overrides"]
            == [
                f"objects[0].radius={v}",
                "--unset objects[0]",
                "camera.f_number=4",
            ]
        )
        assert len(step_meta["scene"]["objects"]) == 1
        swept, _ = read_exr(out / f"{i:03d}" / "image.exr")
        rendered, _ = read_exr(single / "image.exr")
        assert np.array_equal(swept, rendered), v


CLIPPING_SCENE = """\
name: clip
render: {spp: 2, seed: 1}
camera:
  model: thin_lens
  sensor: {width_mm: 36.0, resolution: [32, 24]}
  focal_length_mm: 50.0
  f_number: 2.0
  focus_distance_m: 2.0
objects:
  - {type: sphere, center: [0, 0, 3], radius: 0.4, reflectance: [0.8, 0.3, 0.2]}
lights:
  - {type: constant, radiance: 1.0}
pipeline: {}
"""


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_step_s_warning_is_render_s_one_line(tmp_path, jobs):
    """attack5 #7: a step whose sensor clips warns (lenssim/pipeline/chain.py, raised from the
    renderer's ``chain.run`` line): the sweep's stderr must be the `lenssim: ...` line `lenssim
    render` of that step prints, one per step in step order (the same text too), not Python's
    ``renderer.py:LINE: UserWarning: ...`` plus a source line; in this process and in workers
    (--jobs 2). -q keeps it, as render's -q does. Run as the command (a subprocess): pytest's own
    warning capture would swallow it in-process."""
    import os
    import subprocess
    import sys

    (tmp_path / "clip.yaml").write_text(CLIPPING_SCENE)
    env = {**os.environ, "LENSSIM_QUIET": "1"}

    def stderr(*args):
        proc = subprocess.run(
            [sys.executable, "-m", "lenssim", *args, "-q"],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        return proc.stderr.splitlines()

    values = ["0.002", "0.004"]  # the same line twice: once per step, as two renders print it
    rendered = [
        line
        for i, v in enumerate(values)
        for line in stderr("render", "clip.yaml", "--set", f"camera.exposure_s={v}", "-o", f"r{i}")
    ]
    swept = stderr(
        "sweep", "clip.yaml", "--set", f"camera.exposure_s={','.join(values)}", "-o", "s", "--jobs", jobs
    )
    print(swept)
    assert len(rendered) == 2 and all(line.startswith("lenssim: ") and "clipped" in line for line in rendered)
    assert swept == rendered
