"""Existing Mitsuba 3 scenes and materials: a base XML scene, its sensor, and BSDF plugins.

Three things a scene can take from Mitsuba (``docs/scene-format.md``, Mitsuba scenes and materials):

- ``mitsuba_scene: {file, unit_m, parameters}``: an XML scene whose shapes, materials, emitters,
  media and integrator are kept; lenssim's camera replaces its sensor and the YAML ``objects`` and
  ``lights`` are added (:func:`with_base_scene`).
- ``camera.match_scene_sensor``: the camera keys that reproduce the XML's first sensor
  (:func:`sensor_camera_keys`).
- ``objects[i].bsdf: {type: <plugin>, ...}``: a Mitsuba BSDF, its parameter names checked against
  :data:`BSDF_PARAMETERS` and then by Mitsuba itself (:func:`bsdf_problem`).

Units. The XML is rendered in its own units, exactly as Mitsuba renders the file: lenssim moves its
camera and its YAML additions into scene units (every length ÷ ``unit_m``) instead of rescaling
the XML. Radiometry is unchanged by this: the irradiance weight ``area·v²/|p|⁴`` is a ratio of
lengths, radiance (W·m⁻²·sr⁻¹, area emitters, environment) and irradiance (directional lights) do
not depend on the length unit of the geometry, and a YAML point or spot intensity I (W·sr⁻¹, giving
I/r² at r metres) becomes I/unit_m² in scene units, so that it gives the same irradiance. XML point
lights and media keep their meaning per scene unit, which is what Mitsuba's own render of the file
shows.

Mitsuba is imported only inside the functions that parse or instantiate (the loader stays
importable without it, ``tests/test_import_boundaries.py``), in the scalar RGB variant for checks
(the caller's variant is restored).
"""

from __future__ import annotations

import math
import re
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from lenssim.optics import analytic

#: Parameters of Mitsuba 3's BSDF plugins (the names each plugin reads from its properties, as the
#: plugin documentation lists them; ``tests/scene/test_bsdf.py`` has Mitsuba accept each one).
BSDF_PARAMETERS: dict[str, tuple[str, ...]] = {
    "diffuse": ("reflectance",),
    "conductor": ("material", "eta", "k", "specular_reflectance"),
    "roughconductor": (
        "material",
        "eta",
        "k",
        "specular_reflectance",
        "distribution",
        "alpha",
        "alpha_u",
        "alpha_v",
        "sample_visible",
    ),
    "dielectric": ("int_ior", "ext_ior", "specular_reflectance", "specular_transmittance"),
    "thindielectric": ("int_ior", "ext_ior", "specular_reflectance", "specular_transmittance"),
    "roughdielectric": (
        "int_ior",
        "ext_ior",
        "specular_reflectance",
        "specular_transmittance",
        "distribution",
        "alpha",
        "alpha_u",
        "alpha_v",
        "sample_visible",
    ),
    "plastic": ("diffuse_reflectance", "specular_reflectance", "int_ior", "ext_ior", "nonlinear"),
    "roughplastic": (
        "diffuse_reflectance",
        "specular_reflectance",
        "int_ior",
        "ext_ior",
        "nonlinear",
        "distribution",
        "alpha",
        "sample_visible",
    ),
    "principled": (
        "base_color",
        "roughness",
        "anisotropic",
        "metallic",
        "spec_trans",
        "eta",
        "specular",
        "spec_tint",
        "sheen",
        "sheen_tint",
        "flatness",
        "clearcoat",
        "clearcoat_gloss",
        "main_specular_sampling_rate",
        "clearcoat_sampling_rate",
        "diffuse_reflectance_sampling_rate",
    ),
    "principledthin": (
        "base_color",
        "roughness",
        "anisotropic",
        "spec_trans",
        "eta",
        "spec_tint",
        "sheen",
        "sheen_tint",
        "flatness",
        "diff_trans",
        "diffuse_reflectance_sampling_rate",
        "specular_reflectance_sampling_rate",
        "specular_transmittance_sampling_rate",
        "diffuse_transmittance_sampling_rate",
    ),
    "twosided": (),
    "mask": ("opacity",),
    "blendbsdf": ("weight",),
    "bumpmap": ("scale", "use_shadowing_function", "flip_invalid_normals"),
    "normalmap": ("normalmap", "use_shadowing_function", "flip_invalid_normals"),
    "null": (),
    "measured": ("filename",),
}
#: Plugins that wrap other BSDFs (or a texture): any mapping with a ``type`` nests under any name.
NESTING_BSDFS = frozenset({"twosided", "mask", "blendbsdf", "bumpmap", "normalmap"})
#: The variant checks instantiate in (cheapest; parameter names do not depend on the variant).
CHECK_VARIANT = "scalar_rgb"
#: A camera transform must be a rotation and translation to this tolerance (float32 XML input).
ROTATION_TOL = 1e-4

Key = tuple[str | int, ...]


#: The scene key that names the base XML file: a fault inside the XML is reported at this key (at
#: the XML's own FILE:LINE); ``camera.match_scene_sensor`` only when that feature cannot use a
#: sensor Mitsuba accepts.
FILE_KEY = "mitsuba_scene.file"


class XmlProblem(ValueError):
    """A problem inside a Mitsuba XML file, at ``file:line`` where Mitsuba's parser says."""

    def __init__(self, file: str, line: int, message: str):
        self.file, self.line, self.message = file, line, message
        super().__init__(f"{file}:{line}: {message}")


def _file_error(problem: XmlProblem):
    """A fault in the XML file itself as the scene error at :data:`FILE_KEY` (its FILE:LINE)."""
    from lenssim.scene.loader import SceneError

    return SceneError(problem.file, problem.line, FILE_KEY, problem.message)


# --- Mitsuba, imported where needed -------------------------------------------------------------


@contextmanager
def _mitsuba_for_checks():
    """Mitsuba in :data:`CHECK_VARIANT`, the caller's variant restored afterwards."""
    from lenssim.rendering.variant import configure_libllvm

    configure_libllvm()  # before drjit is first imported, as the renderer does
    import mitsuba as mi

    previous = mi.variant()
    if previous != CHECK_VARIANT:
        mi.set_variant(CHECK_VARIANT)
    # A check load is silent: its warnings come again from the load that renders (if the scene is
    # accepted), and a refused scene is reported in exactly one line.
    logger = mi.logger() if hasattr(mi, "logger") else mi.Thread.thread().logger()
    level = logger.log_level()
    logger.set_log_level(mi.LogLevel.Error)
    try:
        yield mi
    finally:
        logger.set_log_level(level)
        if previous is not None and mi.variant() != previous:
            mi.set_variant(previous)


#: Where Mitsuba's parser locates a problem: "[Error while|While] loading FILE (line N, col M): ..."
#: (its XML reader), "At FILE (line N, col M): ..." (instantiating a plugin), pugixml's syntax errors
#: "Parsing of XML file "FILE" failed: MESSAGE (line N, col M)". A problem inside an <include>d
#: file is a chain of these, outermost first. "(previous was at FILE (line ...))" is no location.
_LOCATION_RE = re.compile(
    r"(?:(?:Error while|While) loading|\bAt) \"?(?P<file>[^\"\n]+?)\"? \(line (?P<line>\d+), col \d+\):?"
    r"|Parsing of XML file \"(?P<pfile>[^\"]+)\" failed: (?P<pmsg>[^\n]*?) \(line (?P<pline>\d+), col \d+\)"
)
#: A problem with the whole document: "Error while loading XML file "FILE": MESSAGE" (no line).
_DOCUMENT_RE = re.compile(r"Error while loading XML file \"(?P<file>[^\"]+)\":\s*")
_SOURCE_TAG_RE = re.compile(r"\[[\w.]+:\d+\] ")  # Mitsuba's own source location, [parser.cpp:451]


def _root_line(path: str) -> int:
    """The line of the XML document's root element (xml.parsers.expat counts lines); 1 if the file
    cannot be read or has none."""
    from xml.parsers import expat

    lines: list[int] = []
    parser = expat.ParserCreate()

    def start(name, attrs):
        if not lines:
            lines.append(parser.CurrentLineNumber)

    parser.StartElementHandler = start
    try:
        with open(path, "rb") as fh:
            parser.ParseFile(fh)
    except (OSError, expat.ExpatError):
        pass
    return lines[0] if lines else 1


def _reported_file(file: str, top: str) -> str:
    """A file Mitsuba names, as the user can open it: the top XML file as the caller gave it (Mitsuba
    may name it absolute), an included file relative to the top file's folder."""
    p = Path(file)
    if file == top or (p.is_absolute() and p == Path(top).resolve()):
        return top
    if not p.is_absolute() and (Path(top).parent / p).exists():
        return str(Path(top).parent / p)
    return file


def _xml_problem(exc: Exception, default_file: str) -> XmlProblem:
    """Mitsuba's parser message as an :class:`XmlProblem` at the file and line it names.

    The innermost location of the message is used (a problem inside an ``<include>``d file is
    reported in that file, with the including element's place added); a problem with the whole
    document (no version attribute, a bad version) is at the root element's line; a message
    without any location at the root element of ``default_file``.
    """
    text = _SOURCE_TAG_RE.sub("", str(exc))
    found = list(_LOCATION_RE.finditer(text))
    if found:
        last = found[-1]
        if last["pfile"] is not None:
            file, line = last["pfile"], int(last["pline"])
            message = f"not valid XML: {last['pmsg']}"
        else:
            file, line = last["file"], int(last["line"])
            message = text[last.end() :]
        message = " ".join(message.split()).strip(" :")
        file = _reported_file(file, default_file)
        if len(found) > 1 and found[0]["file"] is not None:
            outer = _reported_file(found[0]["file"], default_file)
            if (outer, int(found[0]["line"])) != (file, line):
                message += f" (in the file included at {outer}:{found[0]['line']})"
        return XmlProblem(file, line, message)
    m = _DOCUMENT_RE.search(text)
    if m:
        file = _reported_file(m["file"], default_file)
        message = " ".join(text[m.end() :].split())
        return XmlProblem(file, _root_line(file), message)
    return XmlProblem(default_file, _root_line(default_file), " ".join(text.split()))


def _parser_problem(exc: Exception, path: str, parameters: dict) -> XmlProblem:
    """:func:`_xml_problem`, with an unresolved ``<ref id>`` (which Mitsuba locates at the object
    holding it, as property ``_arg_0``) located at the ``<ref>`` itself."""
    problem = _xml_problem(exc, path)
    if "unresolved reference" in problem.message:
        problem = xml_ref_problem(path, parameters) or problem
    return problem


def _load_kwargs(parameters: dict) -> dict[str, str]:
    return {str(k): str(v).lower() if isinstance(v, bool) else str(v) for k, v in parameters.items()}


# --- the base scene -------------------------------------------------------------------------------


def check_base_scene(path: str | Path, parameters: dict) -> None:
    """Load the XML with Mitsuba once (scalar variant): any error becomes an :class:`XmlProblem`.

    Run while the scene is loaded, so that a broken XML file is refused before anything renders.
    Mitsuba accepts ``nan``, ``inf`` and float32 overflow (``1e39``) as numbers and renders NaN
    pixels from them, so the numbers of the XML are then checked (:func:`xml_number_problem`);
    an unresolved ``<ref id>``, which Mitsuba reports at the shape that holds it, is reported at
    the ``<ref>``'s own line (:func:`xml_ref_problem`).
    """
    path = str(path)
    with _mitsuba_for_checks() as mi:
        try:
            mi.load_file(path, **_load_kwargs(parameters))
        except Exception as exc:  # Mitsuba raises RuntimeError for every parser problem
            raise _parser_problem(exc, path, parameters) from None
    problem = xml_number_problem(path, parameters)
    if problem is not None:
        raise problem


# --- numbers and references of the XML, with their lines (xml.parsers.expat) ------------------

#: The attributes that hold numbers, by element (Mitsuba's XML format: ``<float value>``, ``<rgb
#: value>``, ``<spectrum value="λ:v, ...">``, ``<point>``/``<vector>`` and the transform
#: operations, by ``value`` or by ``x``, ``y``, ``z``).
NUMERIC_ATTRIBUTES: dict[str, tuple[str, ...]] = {
    "float": ("value",),
    "rgb": ("value",),
    "spectrum": ("value",),
    "point": ("value", "x", "y", "z"),
    "vector": ("value", "x", "y", "z"),
    "translate": ("value", "x", "y", "z"),
    "scale": ("value", "x", "y", "z"),
    "rotate": ("value", "x", "y", "z", "angle"),
    "matrix": ("value",),
    "lookat": ("origin", "target", "up"),
}
#: The largest finite float32: Mitsuba reads a larger number as infinity.
FLOAT32_MAX = float(np.finfo(np.float32).max)
_PARAM_RE = re.compile(r"\$(\w+)")
#: At most this many included files are followed (an include cycle Mitsuba would refuse first).
MAX_INCLUDES = 256


def _elements(path: str) -> list[tuple[int, str, dict[str, str]]]:
    """(line, tag, attributes) of every element of the XML file, in document order; [] if the file
    cannot be read or parsed (Mitsuba, which has loaded it, reports that)."""
    from xml.parsers import expat

    out: list[tuple[int, str, dict[str, str]]] = []
    parser = expat.ParserCreate()
    parser.StartElementHandler = lambda tag, attrs: out.append((parser.CurrentLineNumber, tag, attrs))
    try:
        with open(path, "rb") as fh:
            parser.ParseFile(fh)
    except (OSError, expat.ExpatError):
        return []
    return out


def _walk(path: str, parameters: dict, top: str, seen: list[str] | None = None):
    """(file, line, tag, attributes with ``$name`` substituted, raw attributes) of the XML and of
    the files it includes, in document order. ``<default>`` values apply where a parameter is not
    given, as in Mitsuba."""
    seen = [] if seen is None else seen
    seen.append(path)
    params = parameters
    for line, tag, attrs in _elements(path):
        if tag == "default" and "name" in attrs and "value" in attrs and attrs["name"] not in params:
            params = {**params, attrs["name"]: attrs["value"]}

        def sub(text: str, params: dict = params) -> str:
            return _PARAM_RE.sub(lambda m: str(params.get(m[1], m[0])), text)

        resolved = {k: sub(v) for k, v in attrs.items()}
        yield path, line, tag, resolved, attrs
        if tag == "include" and "filename" in resolved and len(seen) < MAX_INCLUDES:
            for folder in (Path(path).parent, Path(top).parent):
                child = folder / resolved["filename"]
                if child.is_file():
                    if str(child) not in seen:
                        yield from _walk(str(child), params, top, seen)
                    break


def _number_problem(text: str) -> str | None:
    """Why the numbers of an attribute would not be finite float32 values, or None."""
    for token in re.split(r"[\s,:]+", text.strip()):
        if not token:
            continue
        try:
            value = float(token)
        except ValueError:
            continue  # not a number (Mitsuba, which accepted it, reads it otherwise)
        if not math.isfinite(value):
            return f"{token!r} is not finite"
        if abs(value) > FLOAT32_MAX:
            return f"{token!r} is beyond float32 (±{FLOAT32_MAX:.3g}), which Mitsuba reads as infinite"
    return None


def xml_number_problem(path: str | Path, parameters: dict) -> XmlProblem | None:
    """The first numeric attribute of the XML (or of a file it includes) that is NaN, infinite or
    beyond float32, at its own file and line; None if all are finite.

    Mitsuba parses ``nan`` and ``inf`` (and overflows ``1e39`` to inf) without a word, and the
    render is NaN where they reach; found here, before rendering, instead of as NaN pixels."""
    path = str(path)
    for file, line, tag, attrs, raw in _walk(path, _load_kwargs(parameters), path):
        for name in NUMERIC_ATTRIBUTES.get(tag, ()):
            if name not in attrs:
                continue
            why = _number_problem(attrs[name])
            if why is not None:
                what = f'<{tag} name="{attrs["name"]}">' if "name" in attrs else f"<{tag}>"
                given = f"{attrs[name]!r}" + (f" (from {raw[name]!r})" if raw[name] != attrs[name] else "")
                return XmlProblem(
                    file,
                    line,
                    f"{what} {name}={given}: {why}; expected finite numbers (a NaN or infinite "
                    "value renders NaN pixels)",
                )
    return None


def xml_ref_problem(path: str | Path, parameters: dict) -> XmlProblem | None:
    """The first ``<ref id="...">`` whose id no element of the XML (or its includes) defines, at
    the ``<ref>``'s own line, with the ids it could have meant; None if every ref resolves."""
    import difflib

    path = str(path)
    elements = list(_walk(path, _load_kwargs(parameters), path))
    ids = {attrs["id"] for _, _, tag, attrs, _ in elements if "id" in attrs and tag != "ref"}
    for file, line, tag, attrs, _ in elements:
        if tag == "ref" and "id" in attrs and attrs["id"] not in ids:
            close = difflib.get_close_matches(attrs["id"], sorted(ids), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            known = ", ".join(sorted(ids)[:20]) + (", ..." if len(ids) > 20 else "")
            return XmlProblem(
                file,
                line,
                f'<ref id="{attrs["id"]}">: no element has id="{attrs["id"]}"{hint}; expected the id '
                f"of an object defined in the XML ({known or 'it defines none'})",
            )
    return None


def _first_sensor(path: str, parameters: dict):
    """(plugin name, properties as Python values, film (W, H), line) of the XML's first sensor."""
    with _mitsuba_for_checks() as mi:
        import mitsuba.parser as mp

        config = mp.ParserConfig(CHECK_VARIANT)
        try:
            state = mp.parse_file(config, path, **_load_kwargs(parameters))
            mp.transform_upgrade(config, state)
            mp.transform_resolve(config, state)
        except Exception as exc:
            # a fault of the XML file, not of match_scene_sensor: at the key naming the file
            raise _file_error(_parser_problem(exc, path, parameters)) from None
        sensors = [n for n in state.nodes if n.type == mi.ObjectType.Sensor]
        if not sensors:
            raise XmlProblem(path, _root_line(path), "has no <sensor> for camera.match_scene_sensor to match")
        node = sensors[0]
        where = mp.file_location(state, node)
        m = re.search(r"\(line (\d+)", where)
        line = int(m.group(1)) if m else 1
        file = where.split(" (line")[0] if m else path
        props = node.props
        film = (768, 576)  # Mitsuba's hdrfilm defaults
        values: dict[str, Any] = {}
        for key in props.keys():
            value = props[key]
            if isinstance(value, mi.Properties.ResolvedReference):
                child = state.nodes[value.index()]
                if child.type == mi.ObjectType.Film:
                    cp = child.props
                    film = (
                        int(cp["width"]) if "width" in cp else 768,
                        int(cp["height"]) if "height" in cp else 576,
                    )
            elif key == "to_world":
                values[key] = np.array(value.matrix, dtype=float)
            elif isinstance(value, int | float | str | bool):
                values[key] = value
        values["fov_x_deg"] = float(mi.parse_fov(props, film[0] / film[1]))
        return props.plugin_name(), values, film, file, line


def sensor_camera_keys(
    path: str | Path, unit_m: float, parameters: dict, camera_data: dict, default_width_mm: float
) -> tuple[dict[Key, Any], tuple[str, int]]:
    """Camera keys (scene key paths → values) that reproduce the XML's first sensor.

    Parameters
    ----------
    path : str or Path
        The XML file.
    unit_m : float
        Metres per scene unit.
    parameters : dict
        Values of the XML's ``<default>`` parameters.
    camera_data : dict
        The scene's ``camera`` mapping as written: a key given there is not derived.
    default_width_mm : float
        The sensor width used when ``camera.sensor.width_mm`` is not given (the schema default).

    Returns
    -------
    keys : dict
        ``("camera", "model")`` → ``"pinhole"`` and so on, only for keys the scene does not give.
    where : (str, int)
        The XML file and the line of its ``<sensor>``, for messages and ``meta.json``.

    Raises
    ------
    XmlProblem
        A sensor match_scene_sensor cannot reproduce (the caller reports it at
        ``camera.match_scene_sensor``), at the XML's FILE:LINE.
    SceneError
        A fault of the XML file itself (Mitsuba cannot parse or load it), at :data:`FILE_KEY` and
        the XML's FILE:LINE.

    Notes
    -----
    Mitsuba's ``perspective`` maps the film's full width W to ``fov_x`` (``mi.parse_fov`` turns
    ``fov_axis`` and ``focal_length`` into it), so a pinhole of sensor width w gets
    ``f = w / (2·tan(fov_x/2))``. Its ``thinlens`` has an aperture radius R and a focus distance
    d_f but no focal length; lenssim's thin lens reproduces its rays exactly with
    ``S₁ = d_f``, ``v₁ = w / (2·tan(fov_x/2))``, ``f = v₁·S₁/(S₁ + v₁)`` (the Gaussian lens
    equation) and ``N = f/(2R)`` (``docs/physics.md``, Thin lens). Mitsuba's camera space has +x on
    the image's left and +y up; its ``to_world`` columns give the pose's forward (+z) and up (+y)
    directions in world, and the position is its translation × ``unit_m``. Tested in
    ``tests/scene/test_mitsuba_xml.py`` (it needs an XML file).
    """
    path = str(path)
    plugin, values, (width, height), file, line = _first_sensor(path, parameters)
    if plugin not in ("perspective", "thinlens"):
        try:  # a plugin Mitsuba does not have, or any other fault of the file, first
            check_base_scene(path, parameters)
        except XmlProblem as exc:
            raise _file_error(exc) from None
        raise XmlProblem(
            file, line, f"camera.match_scene_sensor reads a perspective or thinlens sensor; got {plugin!r}"
        )
    for key in ("principal_point_offset_x", "principal_point_offset_y"):
        if float(values.get(key, 0.0)) != 0.0:
            raise XmlProblem(
                file,
                line,
                f"{key} is not matched by camera.match_scene_sensor; expected 0 (give camera.intrinsics)",
            )
    to_world = values.get("to_world", np.eye(4))
    linear = to_world[:3, :3]
    gram = linear.T @ linear
    if not (np.allclose(gram, np.eye(3), atol=ROTATION_TOL) and np.linalg.det(linear) > 0):
        raise XmlProblem(
            file,
            line,
            "the sensor's to_world scales, shears or mirrors (det "
            f"{np.linalg.det(linear):.4g}); camera.match_scene_sensor expects a rotation and a translation",
        )
    sensor_data = camera_data.get("sensor") if isinstance(camera_data.get("sensor"), dict) else {}
    width_mm = sensor_data.get("width_mm", default_width_mm)
    if not isinstance(width_mm, int | float) or isinstance(width_mm, bool) or not width_mm > 0:
        width_mm = default_width_mm  # the schema reports a bad width_mm
    out: dict[Key, Any] = {}

    def put(key: Key, value: Any) -> None:
        node: Any = camera_data
        for part in key[1:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if not (isinstance(node, dict) and key[-1] in node):
            out[key] = value

    model = {"perspective": "pinhole", "thinlens": "thin_lens"}[plugin]
    put(("camera", "model"), model)
    final_model = camera_data.get("model", model)
    if "pose" not in camera_data:
        centre = to_world[:3, 3] * unit_m
        forward, up = to_world[:3, 2], to_world[:3, 1]
        out[("camera", "pose")] = {
            "position": [float(c) for c in centre],
            "look_at": [float(c) for c in centre + forward / np.linalg.norm(forward)],
            "up": [float(c) for c in up / np.linalg.norm(up)],
        }
    put(("camera", "sensor", "resolution"), [int(width), int(height)])
    v1_mm = float(analytic.image_distance_for_fov_mm(width_mm, values["fov_x_deg"]))
    if final_model == "pinhole" and "intrinsics" not in camera_data:
        put(("camera", "focal_length_mm"), float(v1_mm))
    elif final_model == "thin_lens":
        from lenssim.units import MM_PER_M

        focus = camera_data.get("focus_distance_m")
        if plugin == "thinlens":
            focus_m = float(values.get("focus_distance", 1.0)) * unit_m
            radius_mm = float(values.get("aperture_radius", 1.0)) * unit_m * MM_PER_M
            put(("camera", "focus_distance_m"), focus_m)
            focus = focus if isinstance(focus, int | float) and not isinstance(focus, bool) else focus_m
        if isinstance(focus, int | float) and not isinstance(focus, bool) and focus > 0:
            f_mm = float(analytic.focal_length_from_conjugates_mm(v1_mm, float(focus)))
            put(("camera", "focal_length_mm"), f_mm)
            if plugin == "thinlens" and radius_mm > 0:
                focal = camera_data.get("focal_length_mm", f_mm)
                if isinstance(focal, int | float) and not isinstance(focal, bool):
                    put(("camera", "f_number"), float(focal) / (2.0 * radius_mm))
    return out, (file, line)


def _scaled_translation(transform, s: float):
    import mitsuba as mi

    m = np.array(transform.matrix, dtype=float)
    m[:3, 3] *= s
    return mi.ScalarTransform4f(m.tolist())


def _scaled_spectrum(spec: dict, factor: float) -> dict:
    out = dict(spec)
    if spec.get("type") == "spectrum" and isinstance(spec.get("value"), list):
        out["value"] = [(w, v * factor) for w, v in spec["value"]]
    elif isinstance(spec.get("value"), list):
        out["value"] = [c * factor for c in spec["value"]]
    else:
        out["value"] = spec["value"] * factor
    return out


#: Lengths of Mitsuba's own sensors (the cross-checks' ``sensor=``), in scene units like the rest.
BUILTIN_SENSOR_LENGTHS = ("aperture_radius", "focus_distance", "near_clip", "far_clip")


def sensor_in_scene_units(sensor: dict, s: float) -> dict:
    """A sensor dict moved into scene units (``s`` = scene units per metre).

    lenssim's camera names every length with ``_m`` (and speeds ``_m_s``) and areas with ``_m2``:
    they scale by s and s²; the pose's translation scales by s and its rotation stays. Pixel
    quantities (fx, cx, ...) and ratios do not change, so the image, and its irradiance weight
    area·v²/|p|⁴, are the same.
    A built-in sensor (cross-checks) scales its thinlens aperture and focus distance.
    """
    out = dict(sensor)
    for key, value in sensor.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if key.endswith(("_m", "_m_s")) or key in BUILTIN_SENSOR_LENGTHS:
            out[key] = float(value) * s
        elif key.endswith("_m2"):
            out[key] = float(value) * s * s
    if "to_world" in sensor:
        out["to_world"] = _scaled_translation(sensor["to_world"], s)
    return out


def world_in_scene_units(world: dict, s: float) -> dict:
    """YAML objects and lights (:func:`lenssim.scene.to_mitsuba.world_dict`) in scene units."""
    import mitsuba as mi

    scale = mi.ScalarTransform4f().scale([s, s, s])
    out = {}
    for name, item in world.items():
        d = dict(item)
        kind = d.get("type")
        if kind in ("point", "spot"):
            d["intensity"] = _scaled_spectrum(d["intensity"], s * s)  # same I/r² at r metres
            if "position" in d:
                d["position"] = [c * s for c in d["position"]]
            if "to_world" in d:
                d["to_world"] = _scaled_translation(d["to_world"], s)
        elif kind in ("constant", "directional"):
            pass  # radiance and irradiance do not depend on the length unit
        else:
            if "to_world" in d:
                d["to_world"] = scale @ d["to_world"]
            if kind == "sphere":
                d["center"] = [c * s for c in d["center"]]
                d["radius"] = d["radius"] * s
        out[name] = d
    return out


def with_base_scene(scene: dict, loaded) -> dict:
    """The final scene dict: the XML's shapes, emitters and integrator, plus lenssim's sensor and
    YAML world (``scene``, in metres), all in the XML's units. Uses the current variant."""
    import mitsuba as mi

    from lenssim.rendering.variant import load_file

    base = loaded.scene.mitsuba_scene
    path = str(loaded.resolve_path(base.file))
    try:
        # shapes in file order, not Mitsuba's mesh-merging order (lenssim/rendering/variant.py)
        xml = load_file(path, **_load_kwargs(base.parameters))
    except Exception as exc:
        raise _file_error(_parser_problem(exc, path, base.parameters)) from None
    s = 1.0 / base.unit_m
    out: dict = {"type": "scene"}
    explicit_integrator = "integrator" in loaded.scene.render.model_fields_set
    # An XML without <integrator> gives None (a null plugin that crashes the render): use
    # lenssim's render.integrator then, as Mitsuba itself falls back to its path integrator.
    xml_integrator = None if explicit_integrator else xml.integrator()
    out["integrator"] = scene["integrator"] if xml_integrator is None else xml_integrator
    if "sensor" in scene:
        out["sensor"] = sensor_in_scene_units(scene["sensor"], s)
    for i, shape in enumerate(xml.shapes()):
        out[f"xml_shape_{i:03d}"] = shape  # area emitters travel with their shapes
    surface = mi.EmitterFlags.Surface
    for i, emitter in enumerate(xml.emitters()):
        if not mi.has_flag(emitter.flags(), surface):
            out[f"xml_emitter_{i:03d}"] = emitter
    world = {k: v for k, v in scene.items() if k not in ("type", "integrator", "sensor")}
    out.update(world_in_scene_units(world, s))
    return out


# --- BSDFs --------------------------------------------------------------------------------------


def bsdf_plugin_dict(spec: dict) -> dict:
    """A YAML ``bsdf`` mapping as a Mitsuba plugin dict: numbers become floats, [r, g, b] an
    ``rgb`` spectrum, mappings with a ``type`` nested plugins; strings and booleans stay.

    >>> bsdf_plugin_dict({"type": "plastic", "diffuse_reflectance": [0.1, 0.2, 0.3], "nonlinear": True})
    {'type': 'plastic', 'diffuse_reflectance': {'type': 'rgb', 'value': [0.1, 0.2, 0.3]}, 'nonlinear': True}
    """
    out: dict[str, Any] = {}
    for key, value in spec.items():
        if key == "type" or isinstance(value, bool | str):
            out[key] = value
        elif isinstance(value, int | float):
            out[key] = float(value)
        elif isinstance(value, list):
            out[key] = {"type": "rgb", "value": [float(c) for c in value]}
        elif isinstance(value, dict):
            out[key] = bsdf_plugin_dict(value)
        else:
            out[key] = value
    return out


def _finite(value: int | float) -> bool:
    """Not NaN or infinite (an int of any size is finite: ``math.isfinite`` overflows on a
    401-digit integer, so ints are not passed to it)."""
    return isinstance(value, int) or math.isfinite(value)


def _value_problem(value: Any) -> str | None:
    if isinstance(value, bool | str | dict):
        return None
    if isinstance(value, int | float):
        return None if _finite(value) else f"got {value!r}; expected a finite number"
    if isinstance(value, list):
        if len(value) == 3 and all(
            isinstance(c, int | float) and not isinstance(c, bool) and _finite(c) for c in value
        ):
            return None
        return f"got a list of {len(value)}; expected [r, g, b] (3 finite numbers)"
    return f"got {type(value).__name__}; expected a number, [r, g, b], a string, a boolean or {{type: ...}}"


#: Physical ranges of BSDF parameters, by name (numbers and each [r, g, b] component): albedos
#: and weights in [0, 1], roughness and extinction non-negative, indices of refraction positive.
#: Mitsuba itself accepts values outside them and renders negative or unbounded pixels.
_UNIT_RANGE = (
    "metallic", "specular", "spec_tint", "anisotropic", "sheen", "sheen_tint", "clearcoat",
    "clearcoat_gloss", "spec_trans", "flatness", "opacity", "weight", "base_color",
)  # fmt: skip


def _magnitude_problem(value: Any) -> str | None:
    """A number (or an RGB entry) beyond the scene's MAX_MAGNITUDE, checked after the range (whose
    message, e.g. "in [0, 1]", says more where a parameter has one)."""
    from lenssim.scene.schema import MAX_MAGNITUDE

    numbers = value if isinstance(value, list) else [value]
    big = [
        c
        for c in numbers
        if isinstance(c, int | float) and not isinstance(c, bool) and abs(c) > MAX_MAGNITUDE
    ]
    if not big:
        return None
    shown_value = f"an integer of {len(str(abs(big[0])))} digits" if isinstance(big[0], int) else repr(big[0])
    return f"got {shown_value}; expected a number of magnitude at most {MAX_MAGNITUDE:g}"


def _range_problem(name: str, value: Any) -> str | None:
    numbers = value if isinstance(value, list) else [value]
    if not all(isinstance(c, int | float) and not isinstance(c, bool) for c in numbers):
        return None  # a named material or IOR, a boolean, a nested plugin
    if name.endswith(("reflectance", "transmittance")) or name in _UNIT_RANGE:
        lo, hi, what = 0.0, 1.0, "in [0, 1] (an albedo or a weight)"
    elif name in ("alpha", "alpha_u", "alpha_v", "roughness", "k"):
        lo, hi, what = 0.0, math.inf, "≥ 0"
    elif name in ("int_ior", "ext_ior", "eta"):
        lo, hi, what = 1e-6, math.inf, "> 0 (an index of refraction)"
    else:
        return None
    if all(lo <= c <= hi for c in numbers):
        return None
    return f"got {value!r}; expected {what}"


def bsdf_names_problem(spec: dict, key: Key = ()) -> tuple[Key, str] | None:
    """The first parameter of ``spec`` (and of the BSDFs nested in it) that its Mitsuba plugin
    does not take, as (key path, message); None if every name is one of :data:`BSDF_PARAMETERS`.

    >>> bsdf_names_problem({"type": "conductor", "materail": "Au"}, ("bsdf",))[0]
    ('bsdf', 'materail')
    """
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in BSDF_PARAMETERS:
        return key + ("type",), (
            f"got {kind!r}; expected a Mitsuba BSDF plugin, one of {', '.join(sorted(BSDF_PARAMETERS))}"
        )
    accepted = BSDF_PARAMETERS[kind]
    for name, value in spec.items():
        if name == "type":
            continue
        nested = isinstance(value, dict)
        if name not in accepted and not (nested and kind in NESTING_BSDFS):
            expected = ", ".join(accepted) if accepted else f"no parameters but nested BSDFs ({kind})"
            return key + (name,), f"unknown parameter of Mitsuba's {kind!r} BSDF; expected one of {expected}"
        if nested:
            if not isinstance(value.get("type"), str):
                return key + (name,), "expected a nested Mitsuba plugin as a mapping with a `type`"
            if value["type"] in BSDF_PARAMETERS:
                problem = bsdf_names_problem(value, key + (name,))
                if problem:
                    return problem
            continue
        problem = _value_problem(value) or _range_problem(name, value) or _magnitude_problem(value)
        if problem:
            return key + (name,), problem
    return None


def mitsuba_bsdf_problem(spec: dict, resolve=None) -> str | None:
    """What Mitsuba says when it instantiates the BSDF (scalar variant), or None if it accepts it.

    ``resolve`` turns a relative ``filename`` (a bitmap's, a measured BSDF's) into a path."""
    d = bsdf_plugin_dict(spec)
    if resolve is not None:
        d = _resolved_filenames(d, resolve)
    with _mitsuba_for_checks() as mi:
        try:
            mi.load_dict(d)
        except Exception as exc:
            text = re.sub(r"\[[\w.]+:\d+\] ", "", str(exc))
            text = re.sub(r'(While loading|At) dictionary node "root":\s*', "", text)
            return "Mitsuba refuses it: " + " ".join(text.split())
    return None


def _resolved_filenames(d: dict, resolve) -> dict:
    out = {}
    for k, v in d.items():
        if k == "filename" and isinstance(v, str):
            out[k] = str(resolve(v))
        elif isinstance(v, dict):
            out[k] = _resolved_filenames(v, resolve)
        else:
            out[k] = v
    return out
