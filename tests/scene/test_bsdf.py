"""Mitsuba BSDFs on YAML objects (``objects[i].bsdf``; ``docs/scene-format.md``, Mitsuba scenes
and materials): the parameter table agrees with Mitsuba's plugins, problems are located, and a
perfect mirror shows what it reflects exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lenssim.scene.loader import SceneError, load_scene, scene_from_data
from lenssim.scene.mitsuba_xml import BSDF_PARAMETERS, bsdf_plugin_dict, mitsuba_bsdf_problem

SCENES = Path(__file__).resolve().parents[2] / "scenes"

#: A value of the right kind for each parameter name (others take a float); parameters that
#: Mitsuba reads only beside another get it too.
PROBE_VALUES = {
    "material": "Au",
    "distribution": "ggx",
    "int_ior": "bk7",
    "ext_ior": "air",
    "sample_visible": True,
    "nonlinear": True,
    "use_shadowing_function": True,
    "flip_invalid_normals": True,
}
PARTNERS = {"k": {"eta": 0.2}, "alpha_u": {"alpha_v": 0.2}, "alpha_v": {"alpha_u": 0.2}}
#: What each wrapping plugin needs nested in it.
NESTED = {
    "twosided": {"front": {"type": "diffuse"}},
    "mask": {"inner": {"type": "diffuse"}},
    "blendbsdf": {"a": {"type": "diffuse"}, "b": {"type": "conductor"}},
    "bumpmap": {"height": {"type": "checkerboard"}, "inner": {"type": "diffuse"}},
}
#: Plugins whose probe needs a file (a measured BSDF, a normal map image): not probed here.
NEEDS_A_FILE = {"measured", "normalmap"}


def _probes():
    for plugin, names in BSDF_PARAMETERS.items():
        if plugin in NEEDS_A_FILE:
            continue
        for name in names or (None,):
            yield plugin, name


@pytest.mark.parametrize("plugin, name", list(_probes()))
def test_every_listed_parameter_is_read_by_mitsubas_plugin(plugin, name):
    spec = {"type": plugin, **NESTED.get(plugin, {})}
    if name is not None:
        spec |= {name: PROBE_VALUES.get(name, 0.3), **PARTNERS.get(name, {})}
    assert mitsuba_bsdf_problem(spec) is None, mitsuba_bsdf_problem(spec)


@pytest.mark.parametrize("plugin", ["conductor", "dielectric", "plastic", "principled"])
def test_mitsuba_refuses_a_name_the_table_does_not_list(plugin):
    # The check by name is the table's; this shows Mitsuba itself agrees that a stray name is wrong.
    problem = mitsuba_bsdf_problem({"type": plugin, "not_a_parameter": 0.5})
    print(problem)
    assert problem is not None and "not_a_parameter" in problem


def test_yaml_values_become_mitsuba_values():
    d = bsdf_plugin_dict(
        {
            "type": "twosided",
            "inner": {"type": "roughplastic", "diffuse_reflectance": [0.2, 0.3, 0.4], "alpha": 1},
        }
    )
    assert d == {
        "type": "twosided",
        "inner": {
            "type": "roughplastic",
            "diffuse_reflectance": {"type": "rgb", "value": [0.2, 0.3, 0.4]},
            "alpha": 1.0,
        },
    }


def test_bsdf_with_reflectance_is_refused(tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "camera: {model: pinhole, focal_length_mm: 20}\n"
        "objects:\n"
        "  - type: sphere\n    center: [0, 0, 3]\n    radius: 1\n    reflectance: 0.5\n"
        "    bsdf: {type: conductor}\n"
    )
    with pytest.raises(SceneError, match=r"s.yaml:6: objects\[0\].reflectance: give either reflectance"):
        load_scene(scene)


def test_nested_bsdf_names_are_checked_at_their_key():
    with pytest.raises(
        SceneError, match=r"objects\[0\].bsdf.front.alpha: unknown parameter of Mitsuba's 'dielectric'"
    ):
        scene_from_data(
            {
                "camera": {"model": "pinhole", "focal_length_mm": 20},
                "objects": [
                    {
                        "type": "sphere",
                        "center": [0, 0, 3],
                        "radius": 1,
                        "bsdf": {"type": "twosided", "front": {"type": "dielectric", "alpha": 0.1}},
                    }
                ],
            }
        )


#: A perfect mirror reflects radiance unchanged: float32 rounding of a sum of spp equal values.
MIRROR_TOL = 1e-5


def test_a_perfect_mirror_shows_the_emitter_it_reflects_exactly(render_scene):
    """Mitsuba's conductor with ``material: none`` reflects everything (Fresnel factor 1): a
    camera looking into it sees the uniform emitter behind the camera at its radiance L = 2."""
    scene = {
        "render": {"spp": 4, "integrator": "path", "max_depth": 3},
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 20.0,
            "radiometry": "radiance",
            "sensor": {"width_mm": 8.0, "resolution": [16, 12]},
        },
        "objects": [
            {
                "type": "rectangle",
                "center": [0, 0, 2],
                "size": [20, 20],
                "normal": [0, 0, -1],
                "bsdf": {"type": "conductor", "material": "none"},
            },
            {
                "type": "rectangle",
                "center": [0, 0, -1],
                "size": [40, 40],
                "normal": [0, 0, 1],
                "emission": 2.0,
            },
        ],
    }
    image = render_scene(scene).image
    print(f"mirror: min {image.min():.7f}, max {image.max():.7f} (expected 2)")
    np.testing.assert_allclose(image, 2.0, rtol=MIRROR_TOL)
    # The same scene with a grey diffuse wall instead is not 2: the test can fail.
    scene["objects"][0] = {**scene["objects"][0], "bsdf": {"type": "diffuse", "reflectance": 0.5}}
    assert abs(float(render_scene(scene).image.mean()) - 2.0) > 0.5


def test_materials_scene_loads_and_renders(render_scene):
    loaded = load_scene(SCENES / "materials.yaml")
    kinds = {o.name: o.bsdf["type"] for o in loaded.scene.objects if o.bsdf is not None}
    assert kinds == {"mirror": "conductor", "glass": "dielectric", "brushed_aluminium": "roughconductor"}
    from lenssim.api import render

    result = render(
        load_scene(SCENES / "materials.yaml", ["render.spp=2", "camera.sensor.resolution=[48, 24]"])
    )
    assert np.isfinite(result.image).all() and result.image.mean() > 0
