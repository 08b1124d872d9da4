"""Schema and loader fixes from the attack5 report: a linear AOV duplicate check, Literal values
stored as the Literal's own object, plain int/float storage, non-string key paths."""

from __future__ import annotations

import time
import typing

import pytest

from lenssim.scene.loader import MappingKey, SceneError, format_key, scene_from_data
from lenssim.scene.schema import RenderSettings, Sensor

BASE = {"camera": {"model": "pinhole", "focal_length_mm": 20.0}}


class _CountingStr(str):
    """A str whose comparisons are counted (each instance a separate object, as YAML makes)."""

    compared = 0

    def __eq__(self, other):
        type(self).compared += 1
        return str.__eq__(self, other)

    __hash__ = str.__hash__


def test_aov_duplicate_check_compares_linearly_often():
    """`v.count(a)` per item made N² comparisons (a 10⁵ list took 118 s); a Counter makes ~N."""
    n = 2000
    items = [_CountingStr("depth") for _ in range(n)]
    check = RenderSettings._validators["_aovs_once"].func
    _CountingStr.compared = 0
    with pytest.raises(ValueError, match="got depth twice"):
        check(RenderSettings, items)
    print(f"{_CountingStr.compared} comparisons for {n} entries")
    assert _CountingStr.compared <= 4 * n


def test_a_literal_is_stored_as_the_literals_own_object():
    """pydantic returned its canonical string; equal names then compare by identity."""
    path = typing.get_args(RenderSettings.model_fields["integrator"].annotation)[0]
    depth, normal = typing.get_args(typing.get_args(RenderSettings.model_fields["aovs"].annotation)[0])
    given = "".join(["pa", "th"])
    assert given == path and given is not path
    assert RenderSettings.model_validate({"integrator": given}).integrator is path
    aovs = RenderSettings.model_validate({"aovs": ["".join(["de", "pth"]), "".join(["nor", "mal"])]}).aovs
    assert aovs[0] is depth and aovs[1] is normal


def test_a_long_aov_list_of_separate_strings_is_refused_with_one_message():
    """10⁵ entries: ~0.1 s linear; the quadratic check took 118 s (attack5 #1). The bound, 10 s of
    CPU time, is 30× the linear time on this 2-core machine and 10× below the quadratic one."""
    aovs = ["".join(["de", "pth"]) for _ in range(10**5)]  # 10⁵ separate objects, as YAML gives
    start = time.process_time()
    with pytest.raises(SceneError, match=r"render\.aovs: expected each AOV at most once, got depth twice"):
        scene_from_data({**BASE, "render": {"aovs": aovs}})
    cpu_s = time.process_time() - start
    print(f"10^5 AOVs refused in {cpu_s:.3f} s CPU")
    assert cpu_s < 10.0


class _Int(int):
    pass


class _Float(float):
    pass


def test_int_and_float_subclasses_are_stored_as_plain_values():
    r = RenderSettings.model_validate({"spp": _Int(8), "seed": _Int(3)})
    assert type(r.spp) is int and r.spp == 8 and type(r.seed) is int
    s = Sensor.model_validate({"width_mm": _Float(24.0), "adc_bits": _Int(10), "read_noise_e": _Int(1)})
    assert type(s.width_mm) is float and type(s.adc_bits) is int and type(s.read_noise_e) is float
    loaded = scene_from_data({**BASE, "render": {"spp": _Int(4)}})
    assert type(loaded.scene.render.spp) is int


def test_non_string_keys_are_named_as_yaml_writes_them():
    assert format_key((MappingKey(None),)) == "null"
    assert format_key(("camera", MappingKey(True))) == "camera.true"
    assert format_key(("objects", 0, MappingKey(1.5))) == "objects[0].1.5"
    assert format_key(("x", MappingKey(3), 2)) == "x.3[2]"
    assert format_key((MappingKey(float("inf")),)) == ".inf"
    # it finds the key's line in the reader's map (keyed by the key itself)
    assert {("camera", None): 5}.get(("camera", MappingKey(None))) == 5


@pytest.mark.parametrize(
    "data, key",
    [
        ({**BASE, None: 1}, "null"),
        ({**BASE, 2.5: 1}, "2.5"),
        ({**BASE, True: 1}, "true"),
        ({"camera": {**BASE["camera"], None: 4}}, "camera.null"),
        ({**BASE, "mitsuba_scene": {"file": "x.xml", "parameters": {1: "a"}}}, "mitsuba_scene.parameters.1"),
    ],
)
def test_non_string_key_paths_through_the_api(data, key):
    with pytest.raises(SceneError) as exc:
        scene_from_data(data)
    print(exc.value)
    assert exc.value.key == key


HUGE = 10**400  # beyond float's range: math.isfinite(HUGE) and float(HUGE) raise OverflowError


@pytest.mark.parametrize(
    "camera, objects, key, words",
    [
        (
            {"model": "pinhole", "focal_length_mm": 20.0},
            [
                {
                    "type": "sphere",
                    "center": [0, 0, 3],
                    "radius": 0.5,
                    "bsdf": {"type": "roughconductor", "alpha": HUGE},
                }
            ],
            "objects[0].bsdf.alpha",
            "integer of 401 digits",
        ),
        (
            {"model": "pinhole", "focal_length_mm": 20.0},
            [
                {
                    "type": "sphere",
                    "center": [0, 0, 3],
                    "radius": 0.5,
                    "bsdf": {"type": "roughconductor", "eta": [1.5, HUGE, 1.5]},
                }
            ],
            "objects[0].bsdf.eta",
            "magnitude at most 1e+18",
        ),
        (
            {
                "model": "lens_system",
                "focus_distance_m": 2.0,
                "f_number": 8.0,
                "sensor": {"width_mm": 10.0, "resolution": [16, 12]},
                "lens": {
                    "surfaces": [
                        {"radius_mm": HUGE, "thickness_mm": 5, "semi_diameter_mm": 10, "material": "N-BK7"},
                        {
                            "radius_mm": -50,
                            "thickness_mm": 45,
                            "semi_diameter_mm": 10,
                            "material": "air",
                            "stop": True,
                        },
                    ]
                },
            },
            [],
            "camera.lens.surfaces[0].radius_mm",
            "integer of 401 digits",
        ),
    ],
    ids=["bsdf-number", "bsdf-rgb", "lens-surface"],
)
def test_a_huge_integer_in_a_bsdf_or_lens_surface_is_a_located_message(tmp_path, camera, objects, key, words):
    # Was an internal error (OverflowError from math.isfinite / float) with exit 1.
    data = {
        "render": {"spp": 1},
        "camera": camera,
        "objects": objects,
        "lights": [{"type": "constant", "radiance": 1}],
    }
    with pytest.raises(SceneError) as err:
        scene_from_data(data, source=str(tmp_path / "s.yaml"), base_dir=tmp_path)
    print(err.value)
    assert err.value.key == key and words in str(err.value)
