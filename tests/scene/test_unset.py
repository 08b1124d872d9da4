"""``--unset KEY`` removes a key or a list entry (lenssim/scene/loader.py), for render, info and sweep;
its problems are one located line at the ``--unset``."""

from __future__ import annotations

import pytest

from lenssim.cli import main
from lenssim.scene.loader import SceneError, load_scene, unset_spec

SCENE = """\
name: u
render: {spp: 2}
camera:
  model: thin_lens
  sensor: {width_mm: 36.0, resolution: [16, 12]}
  focal_length_mm: 50.0
  f_number: 2.0
  focus_distance_m: 2.0
objects:
  - {type: sphere, center: [0, 0, 2], radius: 0.3}
lights:
  - {type: constant, radiance: 0.5}
  - {type: point, position: [1, -1, 0], intensity: [2.0, 2.0]}
"""


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "u.yaml"
    path.write_text(SCENE)
    return path


def test_unset_removes_a_list_entry_and_later_entries_keep_their_lines(scene_file):
    # lights[1] has a bad intensity (two values) on line 13; with lights[0] removed it is
    # lights[0], and the message must still point at line 13.
    with pytest.raises(SceneError) as err:
        load_scene(scene_file, [unset_spec("lights[0]")])
    print(err.value)
    assert str(err.value).startswith(f"{scene_file}:13: lights[0].intensity")
    ok = load_scene(scene_file, [unset_spec("lights[1]")])
    assert [light.type for light in ok.scene.lights] == ["constant"]


def test_unset_key_takes_the_schema_default_and_the_override_is_recorded(scene_file):
    from lenssim.scene.schema import RenderSettings

    loaded = load_scene(scene_file, [unset_spec("lights[1]"), unset_spec("render.spp"), "render.seed=4"])
    assert loaded.scene.render.spp == RenderSettings.model_fields["spp"].default != 2
    assert loaded.scene.render.seed == 4
    assert loaded.overrides[:2] == ["--unset lights[1]", "--unset render.spp"]


@pytest.mark.parametrize(
    ("key", "line"),
    [
        ("lights[5]", "lights[5]: nothing to remove (a list of 1 there)"),
        ("camera.nope", "camera.nope: nothing to remove (no such key there)"),
        ("camera.focal_length_mm", "camera.focal_length_mm: required key is missing for model thin_lens"),
    ],
)
def test_bad_unset_is_one_line_at_the_unset_and_exit_2(scene_file, capsys, key, line):
    assert main(["info", str(scene_file), "--unset", "lights[1]", "--unset", key]) == 2
    err = capsys.readouterr().err.strip()
    print(err)
    assert err == f"{scene_file}:--unset {key}: {line}"
