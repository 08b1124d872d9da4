"""Reading an existing Mitsuba XML scene: the camera keys of ``camera.match_scene_sensor``, XML
errors at the XML's own FILE:LINE, and the move of lenssim's metric camera and YAML world into
the XML's units (``lenssim/scene/mitsuba_xml.py``; ``docs/scene-format.md``, Mitsuba scenes)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lenssim.scene.loader import SceneError, load_scene, scene_from_data

XML = Path(__file__).resolve().parents[2] / "scenes" / "xml" / "cornell_box.xml"
#: The line of the <sensor> element in scenes/xml/cornell_box.xml.
SENSOR_LINE = next(i for i, s in enumerate(XML.read_text().splitlines(), 1) if "<sensor" in s)

THINLENS_XML = """<scene version="3.0.0">
    <sensor type="thinlens">
        <float name="fov" value="30"/>
        <float name="aperture_radius" value="12.5"/>
        <float name="focus_distance" value="2000"/>
        <transform name="to_world">
            <lookat origin="100, 200, -3000" target="100, 200, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="32"/></film>
    </sensor>
    <shape type="sphere"><float name="radius" value="100"/></shape>
</scene>
"""


def cornell(**camera) -> dict:
    return {
        "mitsuba_scene": {"file": str(XML), "unit_m": 0.001, "parameters": {"res": 40}},
        "camera": {"match_scene_sensor": True, **camera},
    }


def test_perspective_sensor_becomes_a_pinhole_of_the_same_fov_pose_and_resolution():
    loaded = scene_from_data(cornell())
    cam = loaded.scene.camera
    geom = loaded.geometry()
    # fov_x = 39.3° over the film's width W: fx = (W/2)/tan(fov_x/2) pixels.
    fx_expected = 20.0 / math.tan(math.radians(39.3) / 2.0)
    print(f"fx = {geom.K[0, 0]:.6f} px, expected {fx_expected:.6f}")
    assert cam.model == "pinhole" and cam.sensor.resolution == [40, 40]
    assert geom.K[0, 0] == pytest.approx(fx_expected, rel=1e-9)
    # The camera at (277.5, 277.5, −800) mm looks along +z with +y up; Mitsuba's camera +x (world
    # +x here) is the image's left, so OpenCV's x (right) is world −x and its y (down) world −y.
    np.testing.assert_allclose(geom.center_m, [0.2775, 0.2775, -0.8], atol=1e-12)
    np.testing.assert_allclose(geom.R, np.diag([-1.0, -1.0, 1.0]), atol=1e-12)
    assert loaded.derived["camera.model"] == f"{XML}:{SENSOR_LINE}"
    assert "camera.sensor.resolution" in loaded.derived


def test_explicit_camera_keys_override_the_xml_sensor():
    loaded = scene_from_data(cornell(sensor={"resolution": [32, 24]}, focal_length_mm=35.0))
    cam = loaded.scene.camera
    assert cam.sensor.resolution == [32, 24] and cam.focal_length_mm == 35.0
    assert "camera.sensor.resolution" not in loaded.derived
    assert "camera.focal_length_mm" not in loaded.derived


def test_thinlens_sensor_becomes_the_thin_lens_with_its_blur(tmp_path):
    xml = tmp_path / "lens.xml"
    xml.write_text(THINLENS_XML)
    loaded = scene_from_data(
        {"mitsuba_scene": {"file": "lens.xml", "unit_m": 0.001}, "camera": {"match_scene_sensor": True}},
        base_dir=tmp_path,
    )
    cam, geom = loaded.scene.camera, loaded.geometry()
    # The thin lens reproduces Mitsuba's rays: S₁ = focus distance, the aperture radius f/2N =
    # R, and the fov taken from the image distance v₁ (docs/physics.md, Thin lens).
    fov_x = 2 * math.degrees(math.atan(cam.sensor.width_mm / (2 * geom.image_distance_mm)))
    print(f"f = {cam.focal_length_mm:.4f} mm, N = {cam.f_number:.4f}, fov_x = {fov_x:.9f}°")
    assert cam.model == "thin_lens" and cam.sensor.resolution == [48, 32]
    assert cam.focus_distance_m == pytest.approx(2.0, rel=1e-12)
    assert geom.aperture_radius_mm == pytest.approx(12.5, rel=1e-9)
    assert fov_x == pytest.approx(30.0, rel=1e-9)
    np.testing.assert_allclose(geom.center_m, [0.1, 0.2, -3.0], atol=1e-12)


def test_mirrored_sensor_is_refused_at_its_xml_line(tmp_path):
    xml = tmp_path / "mirror.xml"
    xml.write_text(
        THINLENS_XML.replace('<transform name="to_world">', '<transform name="to_world"><scale x="-1"/>')
    )
    with pytest.raises(SceneError) as err:
        scene_from_data(
            {"mitsuba_scene": {"file": str(xml)}, "camera": {"match_scene_sensor": True}}, base_dir=tmp_path
        )
    print(err.value)
    assert str(err.value).startswith(f"{xml}:2: camera.match_scene_sensor: ")
    assert "mirrors" in str(err.value)


@pytest.mark.parametrize(
    "broken, line, words",
    [
        ('<shape type="sphere"><float name="radius" value="abc"/></shape>', 12, "floating point"),
        ('<shape type="sphere"><float name="radiuss" value="1"/></shape>', 12, "unreferenced property"),
        ("<shape type='sphere'>", 13, "not valid XML"),
    ],
)
def test_xml_errors_are_reported_at_the_xml_file_and_line(tmp_path, broken, line, words):
    xml = tmp_path / "broken.xml"
    xml.write_text(THINLENS_XML.replace("</scene>", broken + "\n</scene>"))
    scene = tmp_path / "scene.yaml"
    scene.write_text("mitsuba_scene: {file: broken.xml}\ncamera: {model: pinhole, focal_length_mm: 50}\n")
    with pytest.raises(SceneError) as err:
        load_scene(scene)
    print(err.value)
    assert err.value.file == str(xml) and err.value.line == line
    assert words in str(err.value)


def test_match_scene_sensor_needs_a_mitsuba_scene(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("camera:\n  model: pinhole\n  focal_length_mm: 50\n  match_scene_sensor: true\n")
    with pytest.raises(
        SceneError, match=r"scene.yaml:4: camera.match_scene_sensor: there is no mitsuba_scene"
    ):
        load_scene(scene)


def test_a_missing_xml_file_is_named_at_its_key(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("mitsuba_scene:\n  file: nowhere.xml\ncamera: {model: pinhole, focal_length_mm: 50}\n")
    with pytest.raises(SceneError, match=r"scene.yaml:2: mitsuba_scene.file: no such file"):
        load_scene(scene)


def test_camera_and_yaml_world_move_into_scene_units(variant):
    """Lengths ÷ unit_m; a point intensity ÷ unit_m² keeps I/r² at r metres; radiance and the
    pixel quantities stay (the irradiance weight area·v²/|p|⁴ is a ratio of lengths)."""
    import mitsuba as mi

    from lenssim.rendering.renderer import set_variant
    from lenssim.scene.mitsuba_xml import sensor_in_scene_units, world_in_scene_units

    set_variant(variant)
    s = 1000.0
    sensor = {
        "type": "lenssim_camera",
        "fx": 100.0,
        "image_distance_m": 0.05,
        "irradiance_area_m2": 2e-6,
        "to_world": mi.ScalarTransform4f().translate([0.1, 0.2, 0.3]),
    }
    out = sensor_in_scene_units(sensor, s)
    assert out["fx"] == 100.0 and out["image_distance_m"] == pytest.approx(50.0)
    assert out["irradiance_area_m2"] == pytest.approx(2.0)
    np.testing.assert_allclose(np.array(out["to_world"].matrix)[:3, 3], [100, 200, 300], rtol=1e-6)
    world = world_in_scene_units(
        {
            "a": {"type": "sphere", "center": [0.1, 0.0, 1.0], "radius": 0.05, "emitter": {"type": "area"}},
            "b": {
                "type": "point",
                "position": [0.0, 1.0, 0.0],
                "intensity": {"type": "uniform", "value": 3.0},
            },
            "c": {"type": "constant", "radiance": {"type": "uniform", "value": 0.5}},
        },
        s,
    )
    assert world["a"]["center"] == pytest.approx([100.0, 0.0, 1000.0]) and world["a"]["radius"] == 50.0
    assert world["b"]["position"] == [0.0, 1000.0, 0.0]
    assert world["b"]["intensity"]["value"] == pytest.approx(3.0e6)
    assert world["c"]["radiance"]["value"] == 0.5


FLOOR_XML = """<scene version="3.0.0">
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="2000"/>
            <rotate y="1" angle="180"/>
            <translate z="2000"/>
        </transform>
        <bsdf type="diffuse"><float name="reflectance" value="0.5"/></bsdf>
    </shape>
</scene>
"""
#: Relative spread of E over the centre pixel (it spans 0.02 mm at 2 m: r² varies by 1e-8) and
#: float32 rounding; the unit errors this guards against are factors of 10³ and 10⁶.
POINT_LIGHT_TOL = 1e-4


def test_yaml_point_light_in_a_millimetre_xml_gives_i_over_r_squared_in_metres(tmp_path, render_scene):
    """A wall of albedo ρ = 0.5 at 2 m (written in mm) lit by a YAML point light of I = 3 W/sr
    1 m in front of it: the wall's radiance is ρ·E/π with E = I/r² = 3 W/m² at r = 1 m
    (Lambert; the light's intensity becomes I/unit_m² in scene units, the camera and light
    positions are ÷ unit_m)."""
    xml = tmp_path / "floor.xml"
    xml.write_text(FLOOR_XML)
    scene = {
        "mitsuba_scene": {"file": str(xml), "unit_m": 0.001},
        "render": {"spp": 4, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 2000.0,
            "radiometry": "radiance",
            "sensor": {"width_mm": 3.6, "resolution": [3, 3]},
        },
        "lights": [{"type": "point", "position": [0.0, 0.0, 1.0], "intensity": 3.0}],
    }
    image = render_scene(scene).image
    expected = 0.5 * 3.0 / 1.0**2 / math.pi
    print(f"centre radiance {image[1, 1, 0]:.6f}, expected ρI/(πr²) = {expected:.6f}")
    np.testing.assert_allclose(image[1, 1], expected, rtol=POINT_LIGHT_TOL)


#: The attack's x/sph.xml: a sensor, a sphere and an emitter, no <integrator>.
NO_INTEGRATOR_XML = """<scene version="3.0.0">
 <sensor type="perspective"><float name="fov" value="40"/>
  <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film>
 </sensor>
 <shape type="sphere"><transform name="to_world"><translate z="3"/></transform></shape>
 <emitter type="constant"/>
</scene>
"""


@pytest.mark.parametrize("render", [{"spp": 4, "seed": 0}, {"spp": 4, "integrator": "direct"}])
def test_an_xml_without_an_integrator_renders_with_the_yaml_or_default_integrator(
    tmp_path, variant, render_scene, render
):
    """Attack C1: Mitsuba gives a null integrator for such an XML, and rendering it segfaulted;
    lenssim's render.integrator (default or the YAML's) is used instead."""
    from lenssim.rendering.renderer import set_variant
    from lenssim.scene.to_mitsuba import integrator_dict, scene_dict

    xml = tmp_path / "sph.xml"
    xml.write_text(NO_INTEGRATOR_XML)
    data = {"mitsuba_scene": {"file": str(xml)}, "render": render, "camera": {"match_scene_sensor": True}}
    loaded = scene_from_data(data)
    set_variant(variant)
    d = scene_dict(loaded.geometry(), loaded, 4)
    assert d["integrator"] == integrator_dict(loaded)
    image = render_scene(data).image
    assert image.shape[:2] == (6, 8) and np.isfinite(image).all() and image.max() > 0


@pytest.mark.parametrize(
    "section, key, words",
    [
        ("mitsuba_scene: {file: nope.xml}\n", "2: mitsuba_scene.file", "no such file"),
        ("mitsuba_scene: {file: adir}\n", "2: mitsuba_scene.file", "is a directory"),
        ("", "4: camera.match_scene_sensor", "there is no mitsuba_scene to match"),
    ],
)
def test_match_scene_sensor_problems_name_their_keys_not_camera_model(tmp_path, section, key, words):
    """Attack §4.1-2: with match_scene_sensor and no camera.model, a missing XML file (or a
    folder) or a missing mitsuba_scene was reported as 'camera.model: required key is missing'."""
    (tmp_path / "adir").mkdir()
    scene = tmp_path / "scene.yaml"
    scene.write_text("name: t\n" + section + "render: {spp: 4}\ncamera:\n  match_scene_sensor: true\n")
    with pytest.raises(SceneError, match=rf"scene.yaml:{key}: {words}"):
        load_scene(scene)


#: (id, how THINLENS_XML is broken, match_scene_sensor, file that is at fault, line, key, words).
#: Review finding: every fault of the XML was keyed camera.match_scene_sensor when that feature was
#: on, and Mitsuba's "At FILE (line N, col M)" messages (a plugin it cannot instantiate) sat at
#: line 1. A fault of the file is at mitsuba_scene.file and its own line; camera.match_scene_sensor
#: only when that feature cannot use a sensor Mitsuba accepts.
_SHAPE = '<shape type="sphere"><float name="radius" value="abc"/></shape>\n</scene>'
XML_FAULTS = [
    ("bad-float-matching", ("</scene>", _SHAPE), True, "broken.xml", 12, "mitsuba_scene.file",
     'could not parse floating point value "abc"'),
    ("unknown-shape-plugin", ("</scene>", '<shape type="spheer"/>\n</scene>'), False, "broken.xml", 12,
     "mitsuba_scene.file", 'Plugin "spheer" not found'),
    ("unknown-shape-plugin-matching", ("</scene>", '<shape type="spheer"/>\n</scene>'), True, "broken.xml",
     12, "mitsuba_scene.file", 'Plugin "spheer" not found'),
    ("missing-mesh", ("</scene>", '<shape type="obj"><string name="filename" value="no.obj"/></shape>\n'
     "</scene>"), False, "broken.xml", 12, "mitsuba_scene.file", '"no.obj": file not found'),
    ("unknown-sensor-plugin-matching", ('type="thinlens"', 'type="thinlenz"'), True, "broken.xml", 2,
     "mitsuba_scene.file", 'Plugin "thinlenz" not found'),
    ("unclosed-tag-matching", ("</scene>", "<shape type='sphere'>\n</scene>"), True, "broken.xml", 13,
     "mitsuba_scene.file", "not valid XML: Start-end tags mismatch"),
    ("no-version-after-a-header", ('<scene version="3.0.0">', '<?xml version="1.0"?>\n<!-- c -->\n<scene>'),
     True, "broken.xml", 3, "mitsuba_scene.file", "missing version attribute in root element"),
    ("fault-in-an-included-file", ("</scene>", '<include filename="part.xml"/>\n</scene>'), False,
     "part.xml", 3, "mitsuba_scene.file", "(in the file included at {xml}:12)"),
    ("orthographic-sensor-matching", ('type="thinlens">', 'type="orthographic"><!--'), True, "broken.xml", 2,
     "camera.match_scene_sensor", "reads a perspective or thinlens sensor; got 'orthographic'"),
]  # fmt: skip


@pytest.mark.parametrize("case", XML_FAULTS, ids=[c[0] for c in XML_FAULTS])
def test_xml_faults_name_the_xml_file_its_line_and_the_key_at_fault(tmp_path, capsys, case):
    """`lenssim render`: one line FILE:LINE: key: message, exit 2, nothing written."""
    from lenssim.cli import main

    _, (old, new), matching, at_fault, line, key, words = case
    xml = tmp_path / "broken.xml"
    text = THINLENS_XML.replace(old, new)
    if new.endswith("<!--"):  # its fov, aperture and focus distance commented out
        text = text.replace('value="2000"/>', 'value="2000"/>-->')
    xml.write_text(text)
    (tmp_path / "part.xml").write_text(f'<scene version="3.0.0">\n\n{_SHAPE}\n')
    camera = "{match_scene_sensor: true}" if matching else "{model: pinhole, focal_length_mm: 50}"
    scene = tmp_path / "scene.yaml"
    scene.write_text(f"mitsuba_scene: {{file: broken.xml, unit_m: 0.001}}\ncamera: {camera}\n")
    out = tmp_path / "out"
    code = main(["render", str(scene), "-o", str(out)])
    err = capsys.readouterr().err.strip()
    print(err)
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"{tmp_path / at_fault}:{line}: {key}: "), err
    assert words.format(xml=xml) in err
    assert not out.exists()


#: Hostile-test finding (round 3, #4): Mitsuba reads `nan`, `inf` and `1e39` (float32 overflow) as
#: numbers, so `value="0.73, nan, 0.73"` rendered NaN pixels, caught only after the render and
#: blamed on unit_m. The XML's numeric attributes are now checked before rendering, at their own
#: file and line. (id, what replaces `</scene>` in THINLENS_XML (line 12 on), YAML parameters,
#: file at fault, line, words.)
_NUMBER_FAULTS = [
    ("rgb-nan", '<bsdf type="diffuse" id="w">\n<rgb name="reflectance" value="0.73, nan, 0.73"/></bsdf>',
     {}, "broken.xml", 13, ['<rgb name="reflectance"> value=\'0.73, nan, 0.73\'', "'nan' is not finite"]),
    ("float-inf", '<bsdf type="dielectric"><float name="int_ior" value="inf"/></bsdf>', {}, "broken.xml",
     12, ['<float name="int_ior">', "'inf' is not finite"]),
    ("float32-overflow", '<shape type="sphere"><float name="radius" value="1e39"/></shape>', {},
     "broken.xml", 12, ["'1e39' is beyond float32"]),
    ("spectrum-nan", '<bsdf type="diffuse"><spectrum name="reflectance" value="400:0.5, 500:NaN"/></bsdf>',
     {}, "broken.xml", 12, ["'NaN' is not finite"]),
    ("translate-nan", '<shape type="sphere">\n<transform name="to_world">\n<translate x="1" y="nan"/>'
     "</transform></shape>", {}, "broken.xml", 14, ["<translate> y='nan'"]),
    ("point-inf", '<emitter type="point"><point name="position" value="0, -inf, 0"/></emitter>', {},
     "broken.xml", 12, ["<point name=\"position\">", "'-inf' is not finite"]),
    ("nan-from-a-parameter", '<bsdf type="diffuse"><rgb name="reflectance" value="$r"/></bsdf>',
     {"r": "nan"}, "broken.xml", 12, ["value='nan' (from '$r')"]),
    ("nan-in-an-included-file", '<include filename="part.xml"/>', {}, "part.xml", 3,
     ['<float name="radius"> value=\'nan\'']),
]  # fmt: skip


@pytest.mark.parametrize("matching", [False, True], ids=["pinhole", "matching"])
@pytest.mark.parametrize("case", _NUMBER_FAULTS, ids=[c[0] for c in _NUMBER_FAULTS])
def test_non_finite_xml_numbers_are_refused_at_their_line_before_rendering(
    tmp_path, capsys, monkeypatch, case, matching
):
    import lenssim.api
    from lenssim.cli import main

    _, body, params, at_fault, line, words = case
    (tmp_path / "broken.xml").write_text(THINLENS_XML.replace("</scene>", body + "\n</scene>"))
    (tmp_path / "part.xml").write_text(
        '<scene version="3.0.0">\n\n<shape type="sphere"><float name="radius" value="nan"/></shape>\n'
        "</scene>\n"
    )
    monkeypatch.setattr(lenssim.api, "render", lambda *a, **k: pytest.fail("rendered"))
    camera = "{match_scene_sensor: true}" if matching else "{model: pinhole, focal_length_mm: 50}"
    scene = tmp_path / "scene.yaml"
    scene.write_text(
        f"mitsuba_scene: {{file: broken.xml, unit_m: 0.001, parameters: {params}}}\ncamera: {camera}\n"
    )
    out = tmp_path / "out"
    code = main(["render", str(scene), "-o", str(out)])
    err = capsys.readouterr().err.strip()
    print(err)
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"{tmp_path / at_fault}:{line}: mitsuba_scene.file: "), err
    assert all(w in err for w in words) and "expected finite numbers" in err, err
    assert not out.exists()


def test_finite_xml_numbers_pass_the_check():
    """The shipped Cornell box (every kind of numeric attribute, $parameters) has no problem."""
    from lenssim.scene.mitsuba_xml import xml_number_problem, xml_ref_problem

    assert xml_number_problem(XML, {"res": 40}) is None and xml_ref_problem(XML, {}) is None


@pytest.mark.parametrize("matching", [False, True], ids=["pinhole", "matching"])
def test_an_unresolved_ref_is_reported_at_the_ref_naming_its_id(tmp_path, capsys, matching):
    """Mitsuba says `unresolved reference to "whyte" in property "_arg_0"` at the shape's line;
    the message is now at the <ref>'s own line (14 here) and suggests the id meant."""
    from lenssim.cli import main

    body = '<bsdf type="diffuse" id="white"/>\n<shape type="sphere">\n<ref id="whyte"/>\n</shape>'
    (tmp_path / "broken.xml").write_text(THINLENS_XML.replace("</scene>", body + "\n</scene>"))
    camera = "{match_scene_sensor: true}" if matching else "{model: pinhole, focal_length_mm: 50}"
    scene = tmp_path / "scene.yaml"
    scene.write_text(f"mitsuba_scene: {{file: broken.xml, unit_m: 0.001}}\ncamera: {camera}\n")
    code = main(["render", str(scene), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    print(err)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f'{tmp_path / "broken.xml"}:14: mitsuba_scene.file: <ref id="whyte">: '), err
    assert "did you mean 'white'?" in err and "_arg_0" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("unit", ["1", "0.001"])
def test_nan_pixels_of_an_xml_scene_name_the_xml_as_a_suspect(tmp_path, capsys, monkeypatch, unit):
    """The NaN check after the render (a value no check foresaw) names the base XML too: its own
    values reach Mitsuba as written. With unit_m 1 and no extreme value, it is the suspect; with
    unit_m 0.001 it comes after unit_m."""
    import types

    import lenssim.api
    from lenssim.cli import main

    def nan_render(*args, **kwargs):
        image = np.full((6, 8, 3), 0.5, dtype=np.float32)
        image[0, 0, 0] = np.nan
        return types.SimpleNamespace(image=image, sensor=None)

    (tmp_path / "s.xml").write_text(THINLENS_XML)
    monkeypatch.setattr(lenssim.api, "render", nan_render)
    scene = tmp_path / "scene.yaml"
    scene.write_text(
        f"mitsuba_scene: {{file: s.xml, unit_m: {unit}}}\n"
        "camera: {model: pinhole, focal_length_mm: 50, sensor: {resolution: [8, 6]}}\n"
    )
    code = main(["render", str(scene), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    print(err)
    assert code == 2 and len(err.splitlines()) == 1, err
    if unit == "1":
        assert err.startswith(f"{scene}:1: mitsuba_scene.file: the render produced NaN"), err
        assert f"; suspect a value of the base XML {tmp_path / 's.xml'}" in err
    else:
        assert err.startswith(f"{scene}:1: mitsuba_scene.unit_m: the render produced NaN"), err
        assert f"unit_m = 0.001; or a value of the base XML {tmp_path / 's.xml'}" in err
    assert not (tmp_path / "out").exists()
