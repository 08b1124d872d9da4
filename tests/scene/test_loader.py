"""Scene loading: YAML line numbers, ``--set`` overrides typed as YAML, defaults resolved."""

from __future__ import annotations

import pytest

from lenssim.scene.loader import SceneError, apply_override, format_key, load_scene, scene_from_data

BASE = {"camera": {"model": "pinhole", "focal_length_mm": 20.0}}


def test_override_values_are_typed_as_yaml():
    data = {"camera": {"model": "pinhole"}}
    apply_override(data, "render.spp=32", "x")
    apply_override(data, "camera.sensor.resolution=[64, 48]", "x")
    apply_override(data, "camera.radiometry=radiance", "x")
    assert data["render"]["spp"] == 32
    assert data["camera"]["sensor"]["resolution"] == [64, 48]
    assert data["camera"]["radiometry"] == "radiance"


def test_override_into_list_items():
    data = {"objects": [{"type": "sphere", "center": [0, 0, 1], "radius": 1}]}
    apply_override(data, "objects[0].radius=0.5", "x")
    apply_override(data, "objects.0.center=[1, 2, 3]", "x")
    assert data["objects"][0] == {"type": "sphere", "center": [1, 2, 3], "radius": 0.5}
    with pytest.raises(SceneError, match="no such list item"):
        apply_override(data, "objects[3].radius=1", "x")


def test_defaults_are_resolved():
    s = scene_from_data(BASE).scene
    assert s.render.spp == 64 and s.render.filter == "box" and s.render.variant == "auto"
    assert s.camera.pose.position == [0, 0, 0] and s.camera.pose.up == [0, -1, 0]
    assert s.camera.radiometry == "irradiance"


def test_name_defaults_to_file_stem(tmp_path):
    p = tmp_path / "my_scene.yaml"
    p.write_text("camera: {model: pinhole, focal_length_mm: 20}\n")
    assert load_scene(p).name == "my_scene"
    p.write_text("name: other\ncamera: {model: pinhole, focal_length_mm: 20}\n")
    assert load_scene(p).name == "other"


def test_format_key():
    assert format_key(("objects", 2, "size", 1)) == "objects[2].size[1]"
    assert format_key(()) == "(scene)"


def test_pinhole_needs_focal_length_or_intrinsics():
    with pytest.raises(SceneError, match="focal_length_mm or intrinsics"):
        scene_from_data({"camera": {"model": "pinhole"}})


def test_all_example_scenes_load():
    from pathlib import Path

    scenes = sorted(Path(__file__).parents[2].joinpath("scenes").glob("*.yaml"))
    assert len(scenes) >= 4
    for p in scenes:
        load_scene(p)


def test_checks_do_not_change_the_model(tmp_path):
    """Defaults come from the schema; the checks only read (issue 7 §5)."""
    from lenssim.scene import checks
    from lenssim.scene.loader import _Locator
    from lenssim.scene.schema import Scene

    scene = Scene.model_validate({"camera": {"model": "pinhole", "focal_length_mm": 20.0}})
    before = scene.model_dump()
    checks.check_scene(scene, _Locator("x", {}, {}), tmp_path)
    assert scene.model_dump() == before
    assert scene.camera.pose.model_fields_set == set()  # the defaults were not written in


def test_pose_extrinsics_refuse_an_explicit_look_at_form():
    data = {
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 20.0,
            "pose": {"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 0], "up": [0, -1, 0]},
        }
    }
    with pytest.raises(SceneError, match="camera.pose.up: cannot be combined with R, t"):
        scene_from_data(data)
    del data["camera"]["pose"]["up"]
    scene_from_data(data)


def test_type_lists_come_from_the_schema_unions():
    from lenssim.scene.schema import LIGHT_TYPES, OBJECT_TYPES

    assert OBJECT_TYPES == ("sphere", "rectangle", "disk", "cube", "mesh")
    assert LIGHT_TYPES == ("constant", "point", "directional", "spot")
    with pytest.raises(SceneError, match="missing `type`; expected one of .*directional"):
        scene_from_data({**BASE, "lights": [{"radiance": 1.0}]})


def test_sensitivity_csv_is_resolved_against_the_scene_file(tmp_path, monkeypatch):
    (tmp_path / "sens.csv").write_text(
        "wavelength_nm,r,g,b\n"
        + "".join(f"{w},{w >= 580:d},{500 <= w < 600:d},{w < 500:d}\n" for w in range(400, 701, 10))
    )
    p = tmp_path / "s.yaml"
    p.write_text(
        "render: {variant: spectral}\n"
        "camera: {model: pinhole, focal_length_mm: 20, sensor: {sensitivities: sens.csv}}\n"
    )
    monkeypatch.chdir("/")
    assert load_scene(p).scene.camera.sensor.sensitivities == str((tmp_path / "sens.csv").resolve())


def test_exposure_auto_passes_every_check():
    data = {"camera": {**BASE["camera"], "exposure_s": "auto"}, "pipeline": {}}
    assert scene_from_data(data).scene.camera.exposure_s == "auto"


def test_check_variant():
    from lenssim.scene.checks import check_variant

    assert check_variant("llvm_ad_rgb") is None and check_variant("spectral") is None
    assert "_mono" in check_variant("llvm_ad_mono")


def test_set_changes_only_the_aliased_place_it_names(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(
        "camera: {model: pinhole, focal_length_mm: 20}\n"
        "objects:\n  - &ball {type: sphere, center: [0, 0, 3], radius: 0.5}\n  - *ball\n"
    )
    objects = load_scene(p, ["objects[1].radius=2"]).scene.objects
    assert (objects[0].radius, objects[1].radius) == (0.5, 2.0)


def test_a_mapping_that_contains_itself_is_refused():
    data = {"camera": {"model": "pinhole", "focal_length_mm": 20.0}}
    data["camera"]["self"] = data
    with pytest.raises(SceneError, match="nested deeper than 100 levels"):
        scene_from_data(data)


def test_thousands_of_bad_entries_are_reported_in_linear_time():
    """Every one of 4000 spheres has a bad radius: the first is reported, and locating the
    errors no longer walks the whole scene once per error (44 s before; a few tenths of a second
    now). The bound is generous for a loaded 2-core machine, and 30× below the old time."""
    import time

    data = {
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 20.0,
            "sensor": {"width_mm": 8, "resolution": [8, 6]},
        },
        "objects": [{"type": "sphere", "center": [0, 0, i + 1], "radius": -1} for i in range(4000)],
    }
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match=r"objects\[0\]\.radius"):
        scene_from_data(data)
    assert time.perf_counter() - t0 < 1.5


@pytest.mark.parametrize(
    "path",
    sorted(str(p) for p in (__import__("pathlib").Path(__file__).parents[2] / "scenes").glob("*.yaml")),
)
def test_the_recorded_scene_loads_again_to_the_same_scene(path):
    """meta.json's ``scene`` (every default filled in) is a scene file of its own: it loads again
    and resolves to the same record, so any output can be re-rendered from what it recorded.
    (Broke for every thin-lens scene, whose recorded pinhole default was refused, and for an
    extrinsics pose, recorded with look-at defaults beside R and t.)"""
    loaded = load_scene(path)
    again = scene_from_data(loaded.resolved(), base_dir=loaded.base_dir)
    assert again.resolved() == loaded.resolved()


def _pinhole(**extra):
    data = {
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 20.0,
            "sensor": {"width_mm": 8, "resolution": [8, 6]},
        }
    }
    data.update(extra)
    return data


def test_a_spot_aimed_5_cm_away_far_from_the_origin_is_accepted():
    """np.allclose's absolute+relative tolerance refused a spot 5 cm from its target 10 km from
    the origin; only a direction too short for float32 is refused."""
    spot = {"type": "spot", "position": [1.0e4, 0.0, 0.0], "look_at": [1.0e4, 0.0, 0.05], "intensity": 1.0}
    scene_from_data(_pinhole(lights=[spot]))


def test_an_obj_written_with_tabs_and_indents_is_read(tmp_path):
    """OBJ separates its fields by any whitespace: tab-separated or indented lines count."""
    (tmp_path / "tri.obj").write_text("v\t0 0 0\n  v 1 0 0\nv 0\t1 0\nf\t1 2 3\n")
    mesh = {"type": "mesh", "file": "tri.obj", "emission": 1.0}
    scene_from_data(_pinhole(objects=[mesh]), base_dir=tmp_path)


@pytest.mark.parametrize("variant", ["llvm_rgb", "scalar_spectral_double", "cuda_ad_rgb_polarized"])
def test_custom_build_variant_names_pass_the_loader(variant):
    """Whether this Mitsuba build has a variant is asked when rendering; the loader refuses only
    what lenssim cannot render (monochrome) or what is no variant name at all."""
    scene_from_data(_pinhole(render={"variant": variant}))


def test_a_name_argument_is_made_a_safe_folder_name_like_a_file_stem():
    data = {"camera": {"model": "pinhole", "focal_length_mm": 20}}
    assert scene_from_data(data, name=".." + "/x").name == "_x"  # a parent-folder path
    assert scene_from_data(data, name=".lenssim").name == "lenssim"
    assert scene_from_data(data, name="..").name == "scene"
