"""Loading a scene: YAML with line numbers → ``--set`` overrides → typed, checked :class:`Scene`.

Every problem becomes one :class:`SceneError` that reads ``FILE:LINE: key.path: what was wrong and
what is expected``; the CLI prints it and exits with status 2 before anything is rendered.
"""

from __future__ import annotations

import difflib
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from lenssim.scene.schema import Scene

#: Tolerance for checking that a given R is a rotation: |RᵀR − I| and |det R − 1|.
ORTHONORMAL_TOL = 1e-6

_VARIANT_RE = re.compile(r"^(auto|rgb|spectral|(scalar|llvm_ad|cuda_ad)_(rgb|spectral)(_polarized)?)$")

Path_ = tuple[str | int, ...]


class SceneError(ValueError):
    """A scene problem located at ``file:line`` and a dotted key path."""

    def __init__(self, file: str, line: int | str, key: str, message: str):
        self.file, self.line, self.key, self.message = file, line, key, message
        super().__init__(f"{file}:{line}: {key}: {message}")


@dataclass
class LoadedScene:
    """A validated scene with where it came from.

    Attributes
    ----------
    scene : Scene
        The typed scene, with every default filled in.
    source : str
        The scene file's path as given (or ``"<dict>"``).
    base_dir : Path
        Directory that relative mesh and texture paths are resolved against.
    name : str
        Output folder name (``scene.name`` or the file stem).
    """

    scene: Scene
    source: str
    base_dir: Path
    name: str
    overrides: list[str] = field(default_factory=list)
    locator: _Locator | None = field(default=None, repr=False, compare=False)

    def error(self, path: Path_, message: str) -> SceneError:
        """A :class:`SceneError` for key ``path`` (a tuple such as ``("pipeline", "white_balance")``)
        located at its line in the scene file, or at the ``--set`` that gave it.

        For problems only the render can reveal (a black scene under ``gray_world``): raise it.
        """
        if self.locator is None:
            return SceneError(self.source, 1, format_key(path), message)
        return self.locator.error(path, message)

    def resolve_path(self, relative: str) -> Path:
        return _resolve(self.base_dir, relative)

    def geometry(self):
        """The scene camera's :class:`~lenssim.camera.geometry.CameraGeometry`."""
        from lenssim.camera.geometry import geometry_from_scene

        return geometry_from_scene(self.scene.camera, self.resolve_path)

    def resolved(self) -> dict:
        """The fully resolved scene (all defaults) as plain data, for ``meta.json``."""
        return self.scene.model_dump(mode="json")


# --- YAML with line numbers -------------------------------------------------------------------


def _line_map(node: yaml.Node, path: Path_ = (), lines: dict | None = None) -> dict[Path_, int]:
    """Map each key path to the 1-based line where its key (or list item) starts."""
    if lines is None:
        lines = {(): node.start_mark.line + 1}
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            p = path + (key_node.value,)
            lines[p] = key_node.start_mark.line + 1
            _line_map(value_node, p, lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            p = path + (i,)
            lines[p] = item.start_mark.line + 1
            _line_map(item, p, lines)
    return lines


def format_key(path: Path_) -> str:
    """``("objects", 0, "radius")`` → ``objects[0].radius``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(scene)"


class _Locator:
    """Turns a key path into ``file:line`` (the nearest enclosing key that has a line)."""

    def __init__(self, file: str, lines: dict[Path_, int], overridden: dict[Path_, str]):
        self.file, self.lines, self.overridden = file, lines, overridden

    def error(self, path: Path_, message: str) -> SceneError:
        for n in range(len(path), -1, -1):
            if path[:n] in self.overridden:
                return SceneError(self.file, f"--set {self.overridden[path[:n]]}", format_key(path), message)
            if path[:n] in self.lines:
                return SceneError(self.file, self.lines[path[:n]], format_key(path), message)
        return SceneError(self.file, 1, format_key(path), message)


def _parse_yaml(text: str, file: str) -> tuple[Any, dict[Path_, int]]:
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line = mark.line + 1 if mark is not None else 1
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SceneError(file, line, "(yaml)", f"YAML syntax error: {problem}; expected valid YAML") from None
    if node is None or data is None:
        raise SceneError(
            file, 1, "(scene)", "the file is empty; expected a mapping with at least a `camera` section"
        )
    if not isinstance(data, dict):
        raise SceneError(
            file,
            node.start_mark.line + 1,
            "(scene)",
            "expected a mapping of scene keys (name, render, camera, objects, lights), "
            f"got a {type(data).__name__}",
        )
    return data, _line_map(node)


# --- overrides --------------------------------------------------------------------------------


def _split_key(key: str) -> Path_:
    parts: list[str | int] = []
    for token in re.split(r"\.(?![^\[]*\])", key.replace("[", ".[")):
        if not token:
            continue
        m = re.fullmatch(r"\[(\d+)\]", token)
        parts.append(int(m.group(1)) if m else (int(token) if token.isdigit() else token))
    return tuple(parts)


def apply_override(data: dict, spec: str, file: str) -> Path_:
    """Apply one ``key.path=value`` (value parsed as YAML) to ``data`` in place; return the path."""
    if "=" not in spec:
        raise SceneError(file, f"--set {spec}", spec, "expected key.path=value")
    key, _, raw = spec.partition("=")
    path = _split_key(key.strip())
    if not path:
        raise SceneError(file, f"--set {spec}", key, "expected a non-empty key path")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or "unreadable"
        raise SceneError(file, f"--set {spec}", key, f"value is not valid YAML ({problem})") from None
    node: Any = data
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(node, dict):
            if part not in node or node[part] is None:
                node[part] = [] if isinstance(nxt, int) else {}
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            raise SceneError(
                file, f"--set {spec}", format_key(path[: i + 1]), "no such list item or mapping to set into"
            )
    last = path[-1]
    if isinstance(node, dict):
        node[last] = value
    elif isinstance(node, list) and isinstance(last, int) and last < len(node):
        node[last] = value
    else:
        raise SceneError(file, f"--set {spec}", format_key(path), "no such list item or mapping to set into")
    return path


# --- pydantic errors → SceneError -------------------------------------------------------------


def _model_types(annotation: Any) -> list[type[BaseModel]]:
    """All BaseModel classes inside an annotation (through Optional, list, Annotated, unions)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        out.extend(_model_types(arg))
    return out


_OBJECT_AND_LIGHT_TYPES = (
    "sphere",
    "rectangle",
    "disk",
    "cube",
    "mesh",
    "constant",
    "point",
    "directional",
    "spot",
)


def _schema_field_names(model: type[BaseModel] = Scene, seen: set | None = None) -> set[str]:
    seen = set() if seen is None else seen
    names: set[str] = set()
    if model in seen:
        return names
    seen.add(model)
    for name, fld in model.model_fields.items():
        names.add(name)
        for sub in _model_types(fld.annotation):
            names |= _schema_field_names(sub, seen)
    return names


def _data_keys(node: Any) -> set[str]:
    if isinstance(node, dict):
        return {str(k) for k in node} | {k for v in node.values() for k in _data_keys(v)}
    if isinstance(node, list):
        return {k for v in node for k in _data_keys(v)}
    return set()


def _clean_loc(loc: tuple, data: Any) -> Path_:
    """Turn a pydantic error location into the scene's key path."""
    # pydantic names union branches in loc ('literal[...]', 'constrained-float', 'str', a
    # model's class name): keep only parts that are keys of the schema or of the data.
    known = _schema_field_names() | _data_keys(data) | set(_OBJECT_AND_LIGHT_TYPES)
    path: list[str | int] = []
    node = data
    for part in loc:
        if not (isinstance(part, int) or part in known):
            continue
        if isinstance(node, dict) and part not in node and node.get("type") == part:
            continue  # discriminated-union tag, not a key
        path.append(part)
        if isinstance(node, list) and isinstance(part, int):
            node = node[part] if part < len(node) else None
        elif isinstance(node, dict):
            node = node.get(part)
        else:
            node = None
    return tuple(path)


def _describe(err: dict, valid_keys: list[str]) -> str:
    kind, msg, value = err["type"], err["msg"], err.get("input")
    if kind == "extra_forbidden":
        key = str(err["loc"][-1])
        close = difflib.get_close_matches(key, valid_keys, n=1, cutoff=0.6)
        hint = f"; did you mean `{close[0]}`?" if close else ""
        return f"unknown key{hint} Expected one of: {', '.join(valid_keys)}"
    if kind == "missing":
        return "required key is missing"
    if kind == "union_tag_invalid":
        ctx = err.get("ctx", {})
        return f"unknown type {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    if kind == "union_tag_not_found":
        kinds = _OBJECT_AND_LIGHT_TYPES[:5] if err["loc"][:1] == ("objects",) else _OBJECT_AND_LIGHT_TYPES[5:]
        tags = err.get("ctx", {}).get("expected_tags") or ", ".join(kinds)
        return f"missing `type`; expected one of {tags}"
    if kind == "literal_error":
        return f"got {value!r}; {msg[0].lower() + msg[1:]}"
    if kind == "value_error":
        return msg.removeprefix("Value error, ")
    text = msg[0].lower() + msg[1:]
    return f"got {value!r}; expected: {text}" if not isinstance(value, dict | list) else text


def _validate(data: dict, loc: _Locator) -> Scene:
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        located = []
        for err in errors:
            path = _clean_loc(err["loc"], data)
            valid = _valid_keys_at(path[:-1], data) if err["type"] == "extra_forbidden" else []
            located.append(loc.error(path, _describe(err, valid)))
        # The deepest path first: of a union's branch errors it is the one that matched the
        # input's shape (a mapping's own keys), the most specific message; then file order.
        located.sort(
            key=lambda e: (-e.key.count(".") - e.key.count("["), e.line if isinstance(e.line, int) else 10**9)
        )
        raise located[0] from None


def _valid_keys_at(path: Path_, data: dict) -> list[str]:
    model: type[BaseModel] | None = Scene
    node: Any = data
    for part in path:
        if model is None:
            return []
        if isinstance(part, int):
            node = node[part] if isinstance(node, list) and part < len(node) else None
            continue
        fld = model.model_fields.get(part)
        node = node.get(part) if isinstance(node, dict) else None
        item = node[0] if isinstance(node, list) and node else node
        candidates = _model_types(fld.annotation) if fld else []
        model = None
        for c in candidates:
            tf = c.model_fields.get("type")
            tag = typing.get_args(tf.annotation)[0] if tf is not None else None
            if len(candidates) == 1 or (isinstance(item, dict) and item.get("type") == tag):
                model = c
                break
    return sorted(model.model_fields) if model is not None else []


# --- checks across keys -----------------------------------------------------------------------


def _nonzero(v, path, loc, what="a non-zero vector"):
    if float(np.linalg.norm(v)) == 0.0:
        raise loc.error(path, f"got {v}; expected {what}")


def _check(scene: Scene, data: dict, loc: _Locator, base_dir: Path) -> None:
    cam = scene.camera
    set_keys = cam.model_fields_set
    if not _VARIANT_RE.match(scene.render.variant):
        raise loc.error(
            ("render", "variant"),
            f"got {scene.render.variant!r}; expected auto, rgb, spectral or a Mitsuba variant "
            "such as llvm_ad_rgb",
        )
    if cam.model == "thin_lens":
        for key in ("focal_length_mm", "f_number", "focus_distance_m"):
            if getattr(cam, key) is None:
                raise loc.error(("camera", key), "required key is missing for model thin_lens")
        for key in ("aperture_diameter_mm", "intrinsics"):
            if key in set_keys:
                raise loc.error(
                    ("camera", key),
                    "applies to model pinhole only; remove it (thin_lens derives K from the lens)",
                )
        if cam.focus_distance_m * 1000.0 <= cam.focal_length_mm:
            raise loc.error(
                ("camera", "focus_distance_m"),
                f"got {cam.focus_distance_m} m; expected a focus distance beyond the focal length "
                f"({cam.focal_length_mm / 1000.0:g} m): nearer objects form no real image",
            )
    else:
        for key in ("f_number", "focus_distance_m"):
            if key in set_keys and getattr(cam, key) is not None:
                raise loc.error(
                    ("camera", key), "applies to model thin_lens only; a pinhole uses aperture_diameter_mm"
                )
        if cam.intrinsics is None and cam.focal_length_mm is None:
            raise loc.error(
                ("camera", "focal_length_mm"),
                "required key is missing: a pinhole needs focal_length_mm or intrinsics",
            )
        if cam.intrinsics is not None and cam.focal_length_mm is not None:
            raise loc.error(("camera", "intrinsics"), "give either intrinsics or focal_length_mm, not both")
    if cam.diffraction == "fresnel" and (cam.model != "pinhole" or cam.aperture.blades or cam.aperture.mask):
        raise loc.error(
            ("camera", "diffraction"),
            "fresnel diffraction is for a pinhole with a circular hole; use fraunhofer otherwise",
        )
    if cam.diffraction != "none" and cam.model == "pinhole" and cam.aperture_diameter_mm == 0:
        raise loc.error(
            ("camera", "diffraction"),
            "an ideal pinhole (aperture_diameter_mm: 0) has no finite diffraction pattern; "
            "give aperture_diameter_mm > 0",
        )
    if cam.intrinsics is not None and cam.intrinsics.fx != cam.intrinsics.fy:
        if scene.pipeline is not None or cam.diffraction != "none":
            raise loc.error(
                ("camera", "intrinsics", "fy"),
                "non-square pixels (fx != fy) cannot be used with the sensor pipeline or diffraction, "
                "which assume square pixels; expected fy == fx",
            )
    _check_spectra(scene, loc)
    sensor = cam.sensor
    if sensor.sensitivities is not None:
        key = ("camera", "sensor", "sensitivities")
        if "spectral" not in scene.render.variant:
            raise loc.error(
                key, "spectral sensitivities need a spectral variant; set render.variant: spectral"
            )
        if sensor.sensitivities.lower().endswith(".csv"):
            path = _resolve(base_dir, sensor.sensitivities)
            if not path.is_file():
                raise loc.error(
                    key, f"sensitivity file {sensor.sensitivities!r} not found (looked in {base_dir})"
                )
            from lenssim.pipeline.colour_correction import load_sensitivities_csv

            try:
                load_sensitivities_csv(path)
            except ValueError as exc:
                raise loc.error(key, f"bad sensitivity CSV: {exc}") from None
            # Resolved once here, so every later use reads the same file wherever it runs from.
            sensor.sensitivities = str(path.resolve())
        else:
            import colour

            known = sorted(colour.MSDS_CAMERA_SENSITIVITIES)
            if sensor.sensitivities not in known:
                raise loc.error(
                    key,
                    f"unknown camera {sensor.sensitivities!r}; expected a CSV file (wavelength_nm, r, g, b) "
                    f"or one of: {', '.join(known)}",
                )
    if sensor.gain_dn_per_e is not None and sensor.iso is not None:
        raise loc.error(("camera", "sensor", "iso"), "give either gain_dn_per_e or iso, not both")
    ap = cam.aperture
    if ap.blades in (1, 2):
        raise loc.error(
            ("camera", "aperture", "blades"),
            f"got {ap.blades}; expected 0 (circular) or a polygon of ≥ 3 blades",
        )
    if ap.mask is not None:
        if ap.blades:
            raise loc.error(("camera", "aperture", "mask"), "give either blades or a mask, not both")
        if not _resolve(base_dir, ap.mask).is_file():
            raise loc.error(
                ("camera", "aperture", "mask"), f"mask file {ap.mask!r} not found (looked in {base_dir})"
            )
        try:
            from lenssim.camera.geometry import load_aperture_mask

            load_aperture_mask(_resolve(base_dir, ap.mask))
        except Exception as exc:  # unreadable image, or a mask that transmits nothing
            raise loc.error(
                ("camera", "aperture", "mask"),
                f"cannot use {ap.mask!r} as a mask ({exc}); expected a grey PNG",
            ) from None
    pose = cam.pose
    if pose.R is not None or pose.t is not None:
        for key in ("position", "look_at", "up"):
            if getattr(pose, key) is not None:
                raise loc.error(
                    ("camera", "pose", key),
                    "cannot be combined with R, t; give either {position, look_at, up} or {R, t}",
                )
        if pose.R is None or pose.t is None:
            missing = "R" if pose.R is None else "t"
            raise loc.error(
                ("camera", "pose", missing), "required key is missing: the extrinsics form needs both R and t"
            )
        R = np.asarray(pose.R, dtype=float)
        err = float(np.abs(R.T @ R - np.eye(3)).max())
        if err > ORTHONORMAL_TOL or abs(np.linalg.det(R) - 1.0) > ORTHONORMAL_TOL:
            raise loc.error(
                ("camera", "pose", "R"),
                f"not a rotation (max |RᵀR − I| = {err:.3g}, det = {np.linalg.det(R):.6g}); "
                f"expected an orthonormal matrix with det +1 (within {ORTHONORMAL_TOL:g})",
            )
    else:
        pose.position = pose.position if pose.position is not None else [0.0, 0.0, 0.0]
        pose.look_at = pose.look_at if pose.look_at is not None else [0.0, 0.0, 1.0]
        pose.up = pose.up if pose.up is not None else [0.0, -1.0, 0.0]
        view = np.subtract(pose.look_at, pose.position)
        if float(np.linalg.norm(view)) == 0.0:
            raise loc.error(
                ("camera", "pose", "look_at"), f"equals position {pose.position}; expected a point to look at"
            )
        up = np.asarray(pose.up, dtype=float)
        cross = np.linalg.norm(np.cross(view, up))
        if cross <= 1e-9 * np.linalg.norm(view) * max(np.linalg.norm(up), 1e-300):
            raise loc.error(
                ("camera", "pose", "up"),
                f"got {pose.up}, parallel to the view direction {view.tolist()} (or zero); "
                "expected the world direction that appears up in the image",
            )

    for i, obj in enumerate(scene.objects):
        base = ("objects", i)
        if getattr(obj, "normal", None) is not None:
            _nonzero(obj.normal, base + ("normal",), loc)
        rot = getattr(obj, "rotate", None)
        if obj.type == "mesh":
            rot = obj.transform.rotate
            path = base + ("file",)
            if Path(obj.file).suffix.lower() not in (".obj", ".ply"):
                raise loc.error(path, f"got {obj.file!r}; expected a .obj or .ply file")
            if not _resolve(base_dir, obj.file).is_file():
                raise loc.error(path, f"mesh file {obj.file!r} not found (looked in {base_dir})")
        if rot is not None:
            rpath = base + (("transform", "rotate", "axis") if obj.type == "mesh" else ("rotate", "axis"))
            _nonzero(rot.axis, rpath, loc)
        refl = obj.reflectance
        if refl is not None and hasattr(refl, "image"):
            if not _resolve(base_dir, refl.image).is_file():
                raise loc.error(
                    base + ("reflectance", "image"),
                    f"texture file {refl.image!r} not found (looked in {base_dir})",
                )
    for i, light in enumerate(scene.lights):
        base = ("lights", i)
        if light.type == "directional":
            _nonzero(light.direction, base + ("direction",), loc)
        if light.type == "spot" and np.allclose(light.position, light.look_at):
            raise loc.error(base + ("look_at",), "equals position; expected the point the spot is aimed at")


def _check_spectra(scene: Scene, loc: _Locator) -> None:
    """Named illuminants and ColorChecker patches must exist in colour-science's datasets."""
    from lenssim.scene.schema import Spectral

    found = []
    for i, obj in enumerate(scene.objects):
        for key in ("emission", "reflectance"):
            if isinstance(getattr(obj, key), Spectral):
                found.append((("objects", i, key), getattr(obj, key)))
    for i, light in enumerate(scene.lights):
        for key in ("radiance", "intensity", "irradiance"):
            if isinstance(getattr(light, key, None), Spectral):
                found.append((("lights", i, key), getattr(light, key)))
    wb = scene.pipeline.white_balance if scene.pipeline is not None else None
    needs_illuminant = wb is not None and wb.method == "illuminant" and wb.gains is None
    if not found and not needs_illuminant:
        return
    import colour

    illuminants = sorted(colour.SDS_ILLUMINANTS)
    patches = list(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"])
    for path, spec in found:
        if spec.illuminant is not None and spec.illuminant not in colour.SDS_ILLUMINANTS:
            raise loc.error(
                path + ("illuminant",),
                f"unknown illuminant {spec.illuminant!r}; "
                f"expected one of colour-science's: {', '.join(illuminants)}",
            )
        cc = spec.colorchecker
        if cc is not None and not (isinstance(cc, int) and 0 <= cc < len(patches)) and cc not in patches:
            raise loc.error(
                path + ("colorchecker",),
                f"unknown ColorChecker patch {cc!r}; expected an index 0–{len(patches) - 1} or one of: "
                + ", ".join(patches),
            )
    if needs_illuminant and wb.illuminant not in colour.SDS_ILLUMINANTS:
        raise loc.error(
            ("pipeline", "white_balance", "illuminant"),
            f"unknown illuminant {wb.illuminant!r}; "
            f"expected one of colour-science's: {', '.join(illuminants)}",
        )


def _resolve(base_dir: Path, relative: str) -> Path:
    p = Path(relative)
    return p if p.is_absolute() else base_dir / p


# --- public -----------------------------------------------------------------------------------


def scene_from_data(
    data: Any,
    *,
    source: str = "<dict>",
    base_dir: str | Path = ".",
    lines: dict[Path_, int] | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    name: str | None = None,
) -> LoadedScene:
    """Validate scene data (a mapping as from YAML) into a :class:`LoadedScene`."""
    if not isinstance(data, dict):
        raise SceneError(
            source, 1, "(scene)", f"expected a mapping of scene keys, got a {type(data).__name__}"
        )
    import copy

    data = copy.deepcopy(data)
    overridden: dict[Path_, str] = {}
    for spec in overrides:
        overridden[apply_override(data, spec, source)] = spec
    loc = _Locator(source, lines or {}, overridden)
    scene = _validate(data, loc)
    base = Path(base_dir)
    _check(scene, data, loc, base)
    resolved_name = scene.name or name or "scene"
    if not re.fullmatch(r"[A-Za-z0-9._-]+", resolved_name) or resolved_name in (".", ".."):
        raise loc.error(
            ("name",), f"got {resolved_name!r}; expected a folder name of letters, digits, '.', '_' or '-'"
        )
    return LoadedScene(
        scene=scene,
        source=source,
        base_dir=base,
        name=resolved_name,
        overrides=list(overrides),
        locator=loc,
    )


def load_scene(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> LoadedScene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The YAML scene file.
    overrides : list of str
        ``key.path=value`` strings (value parsed as YAML), applied before validation.

    Raises
    ------
    SceneError
        With ``FILE:LINE: key.path: message`` for any problem.
    """
    file = str(path)
    p = Path(path)
    if not p.is_file():
        what = "is a directory" if p.is_dir() else "no such file"
        raise SceneError(file, 1, "(file)", f"{what}; expected a path to a scene .yaml file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(file, 1, "(file)", f"cannot read it ({exc}); expected a UTF-8 YAML file") from None
    data, lines = _parse_yaml(text, file)
    return scene_from_data(
        data, source=file, base_dir=p.resolve().parent, lines=lines, overrides=overrides, name=p.stem
    )
