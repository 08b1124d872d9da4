"""The notebook API: load a scene, override parameters, render to numpy, no CLI."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import lenssim


def test_load_override_render_to_numpy(variant):
    scene = lenssim.load_scene(
        "scenes/depth_of_field.yaml",
        overrides=["camera.sensor.resolution=[48, 32]", "render.spp=4", "camera.f_number=8"],
    )
    assert scene.scene.camera.f_number == 8
    result = lenssim.render(scene, variant=variant)
    assert isinstance(result.image, np.ndarray)
    assert result.image.shape == (32, 48, 3) and result.image.dtype == np.float32
    assert np.isfinite(result.image).all() and result.image.max() > 0


def test_render_accepts_a_mapping_and_overrides(variant):
    data = {
        "render": {"spp": 4},
        "camera": {"model": "pinhole", "focal_length_mm": 20.0, "sensor": {"resolution": [16, 8]}},
        "lights": [{"type": "constant", "radiance": 2.0}],
    }
    result = lenssim.render(data, overrides=["camera.radiometry=radiance"], variant=variant)
    assert np.allclose(result.image, 2.0)


def test_scene_info_matches_worked_example():
    """docs/physics.md: f = 50 mm, N = 2, S1 = 2 m → v1 = 51.282 mm; a point at 4 m blurs 0.3205 mm."""
    scene = lenssim.scene_from_data(
        {
            "camera": {
                "model": "thin_lens",
                "focal_length_mm": 50.0,
                "f_number": 2.0,
                "focus_distance_m": 2.0,
                "sensor": {"width_mm": 36.0, "resolution": [1200, 800]},
            },
            "objects": [{"type": "sphere", "center": [0, 0, 4.0], "radius": 0.1}],
        }
    )
    info = lenssim.scene_info(scene)
    assert info["image_distance_mm"] == pytest.approx(51.282, abs=1e-3)
    assert info["objects"][0]["coc_px"] == pytest.approx(0.3205 / 0.03, rel=1e-3)
    pitch = 0.03
    assert info["hyperfocal_distance_m"] == pytest.approx((50**2 / (2 * pitch) + 50) / 1000)
    assert info["depth_of_field_m"]["near"] == pytest.approx(1.9106, abs=1e-4)
    assert info["depth_of_field_m"]["far"] == pytest.approx(2.0982, abs=1e-4)


TINY = {
    "render": {"spp": 2},
    "camera": {"model": "pinhole", "focal_length_mm": 20.0, "sensor": {"resolution": [16, 8]}},
    "lights": [{"type": "constant", "radiance": 2.0}],
}


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: lenssim.render(123), r"render: scene must be a LoadedScene .* not int"),
        (lambda: lenssim.render(None), r"render: scene must be .* not NoneType"),
        (lambda: lenssim.scene_info(3.5), r"scene_info: scene must be .* not float"),
        (lambda: lenssim.render(TINY, overrides=5), r"render: overrides must be .* not int"),
        (lambda: lenssim.render(TINY, overrides=[b"a=1"]), r"overrides must be 'key.path=value' strings"),
        (
            lambda: lenssim.render(TINY, sensor="bad"),
            r"render: sensor must be a Mitsuba sensor dict .* not str",
        ),
        (lambda: lenssim.render(TINY, sensor={"fov": 40}), r"render: sensor must be .* with a 'type'"),
        (lambda: lenssim.render(TINY, variant=1), r"render: variant must be .* not int"),
        (lambda: lenssim.load_scene(None), r"load_scene: path must be .* not NoneType"),
        (
            lambda: lenssim.scene_from_data("render: {}"),
            r"scene_from_data: data must be a mapping .* not str",
        ),
        (lambda: lenssim.write_outputs(None, None, "x"), r"write_outputs: result must be a RenderResult"),
    ],
    ids=[
        "render-int",
        "render-None",
        "scene_info-float",
        "overrides-int",
        "overrides-bytes",
        "sensor-str",
        "sensor-no-type",
        "variant-int",
        "load_scene-None",
        "scene_from_data-str",
        "write_outputs-None",
    ],
)
def test_wrong_argument_kinds_raise_type_error_naming_the_argument(call, match):
    with pytest.raises(TypeError, match=match):
        call()


def test_write_outputs_checks_the_scene_and_folder_arguments(render_scene, tmp_path):
    result = render_scene(TINY)
    loaded = lenssim.scene_from_data(TINY)
    with pytest.raises(TypeError, match=r"write_outputs: loaded must be the LoadedScene"):
        lenssim.write_outputs(result, None, tmp_path / "out")
    with pytest.raises(TypeError, match=r"write_outputs: out_dir must be a path"):
        lenssim.write_outputs(result, loaded, 42)
    assert list(tmp_path.iterdir()) == []


def test_write_outputs_refuses_a_users_folder_with_output_error(render_scene, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    result = render_scene(TINY)
    with pytest.raises(lenssim.OutputError, match="notes.txt"):
        lenssim.write_outputs(result, lenssim.scene_from_data(TINY), mine)
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def test_a_single_override_string_is_one_override(tmp_path):
    loaded = lenssim.scene_from_data(TINY, overrides="render.spp=7")
    assert loaded.scene.render.spp == 7
    scene_file = tmp_path / "s.yaml"
    scene_file.write_text("camera: {model: pinhole, focal_length_mm: 20.0}\n")
    assert lenssim.load_scene(scene_file, "render.spp=5").scene.render.spp == 5
    info = lenssim.scene_info(scene_file, "camera.focal_length_mm=40")
    assert info["focal_length_mm"] == 40.0


def test_scene_info_takes_a_path_or_a_mapping_like_render(tmp_path):
    scene_file = tmp_path / "s.yaml"
    scene_file.write_text("camera: {model: pinhole, focal_length_mm: 20.0, sensor: {resolution: [16, 8]}}\n")
    from_path = lenssim.scene_info(str(scene_file))
    assert from_path == lenssim.scene_info(scene_file) == lenssim.scene_info(lenssim.load_scene(scene_file))
    assert lenssim.scene_info(TINY)["resolution"] == [16, 8]
    with pytest.raises(lenssim.SceneError, match="missing.yaml"):
        lenssim.scene_info(tmp_path / "missing.yaml")


def test_writing_helpers_moved_to_io_stay_importable_from_api():
    from lenssim import api
    from lenssim.io import outputs

    for name in ("write_outputs", "check_output_dir", "camera_record", "vignetting_record", "versions"):
        assert getattr(api, name) is getattr(outputs, name)


def test_dir_and_help_list_the_public_api():
    import pydoc

    public = {"load_scene", "scene_from_data", "render", "scene_info", "write_outputs", "versions"}
    public |= {"SceneError", "OutputError", "VariantError"}
    assert public <= set(lenssim.__all__)
    assert public <= set(dir(lenssim))
    text = pydoc.render_doc(lenssim, renderer=pydoc.plaintext)
    for name in public:
        assert f"\n    {name}" in text or f" {name}(" in text, name


def test_import_lenssim_loads_neither_the_api_nor_mitsuba():
    """The public names are lazy: ``import lenssim`` pays for none of them."""
    code = (
        "import sys, lenssim; dir(lenssim); "
        "heavy = ('lenssim.', 'mitsuba', 'drjit', 'numpy', 'colour'); "
        "print(sorted(m for m in sys.modules if m.startswith(heavy)))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"


def test_render_refuses_a_mono_variant_before_rendering():
    scene = {
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 20.0,
            "sensor": {"width_mm": 8.0, "resolution": [8, 6]},
        }
    }
    with pytest.raises(lenssim.SceneError, match=r"variant: .*mono"):
        lenssim.render(scene, variant="llvm_ad_mono")


def test_write_outputs_refuses_images_it_cannot_write_before_writing_anything(render_scene, tmp_path):
    """NaN or inf in an output would break "every output is finite"; a 2-channel image has no
    PNG or RGB EXR; a NUL in the path is no path; on_installed must be callable. All are refused
    with one line and nothing is created."""
    import copy

    result = render_scene(TINY)
    loaded = lenssim.scene_from_data(TINY)
    nan = copy.copy(result)
    nan.image = result.image * np.float32("nan")
    one_inf = copy.copy(result)
    one_inf.image = result.image.copy()
    one_inf.image[0, 0, 1] = np.inf
    two = copy.copy(result)
    two.image = result.image[:, :, :2]
    cases = [
        (nan, "o6", {}, lenssim.OutputError, rf"result.image holds {result.image.size} non-finite values"),
        (one_inf, "o7", {}, lenssim.OutputError, r"result.image holds 1 non-finite values"),
        (two, "o8", {}, ValueError, r"result.image has shape \(8, 16, 2\); expected \(H, W, 3\)"),
        (result, "a\x00b", {}, lenssim.OutputError, r"out_dir '.*a\\x00b' holds a NUL character"),
        (result, "o9", {"on_installed": 5}, TypeError, r"on_installed must be callable or None, not int"),
    ]
    for res, name, kw, kind, match in cases:
        with pytest.raises(kind, match=match) as caught:
            lenssim.write_outputs(res, loaded, tmp_path / name, **kw)
        print(caught.value)
        assert "\n" not in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def test_variant_error_is_exported_and_a_value_error(variant):
    from lenssim.rendering.variant import VariantError

    assert lenssim.VariantError is VariantError and issubclass(VariantError, ValueError)
    assert "VariantError" in lenssim.__all__
    with pytest.raises(lenssim.VariantError):
        lenssim.render(TINY, variant="cuda_ad_rgb")


@pytest.mark.parametrize(
    "sensor, match",
    [
        ({"type": "bogus"}, r"render: sensor 'bogus' was refused by Mitsuba: .*Plugin \"bogus\" not found"),
        ({"type": "perspective", "fov": "x"}, r"render: sensor 'perspective' .*\"fov\" has the wrong type"),
    ],
    ids=["unknown-type", "wrong-parameter-type"],
)
def test_a_sensor_dict_mitsuba_refuses_is_a_value_error_naming_the_argument(variant, sensor, match):
    with pytest.raises(ValueError, match=match) as caught:
        lenssim.render(TINY, variant=variant, sensor=sensor)
    print(caught.value)
    assert "\n" not in str(caught.value)
