"""Loading a scene: YAML with line numbers → ``--set`` overrides → typed, checked :class:`Scene`.

Every problem becomes one :class:`SceneError` that reads ``FILE:LINE: key.path: what was wrong and
what is expected``; the CLI prints it and exits with status 2 before anything is rendered.
"""

from __future__ import annotations

import difflib
import functools
import re
import typing
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lenssim.scene._model import MAX_ERRORS, Model, ValidationError
from lenssim.scene.checks import check_scene, file_kind_problem
from lenssim.scene.schema import LIGHT_TYPES, MAX_NAME_LENGTH, OBJECT_TYPES, Scene, resolve_path, shown
from lenssim.scene.yaml_reader import MAX_DEPTH, MAX_FILE_BYTES, YamlProblem, read_yaml

Path_ = tuple[str | int, ...]


class SceneError(ValueError):
    """A scene problem located at ``file:line`` and a dotted key path."""

    def __init__(self, file: str, line: int | str, key: str, message: str):
        # One line always: a newline or carriage return in a --set value, a key or a message is
        # shown escaped, as \n and \r.
        file, key, message = _one_line(str(file)), _one_line(str(key)), _one_line(str(message))
        line = _one_line(line) if isinstance(line, str) else line
        self.file, self.line, self.key, self.message = file, line, key, message
        super().__init__(f"{file}:{line}: {key}: {message}")

    def __reduce__(self):
        # raised on a worker process or a Dask worker, it must come back whole to be one line
        return (type(self), (self.file, self.line, self.key, self.message))


def _one_line(text: str) -> str:
    return text.replace("\r", "\\r").replace("\n", "\\n")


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
    derived: dict[str, str] = field(default_factory=dict)
    """Keys the scene file did not give, filled from elsewhere: ``camera.model`` →
    ``"cornell_box.xml:20"`` (``camera.match_scene_sensor``, the XML's sensor and its line)."""

    def error(self, path: Path_, message: str) -> SceneError:
        """A :class:`SceneError` for key ``path`` (a tuple such as ``("pipeline", "white_balance")``)
        located at its line in the scene file, or at the ``--set`` that gave it.

        For problems only the render can reveal (a black scene under ``gray_world``): raise it.
        """
        if self.locator is None:
            return SceneError(self.source, 1, format_key(path), message)
        return self.locator.error(path, message)

    def resolve_path(self, relative: str) -> Path:
        return resolve_path(self.base_dir, relative)

    def geometry(self):
        """The scene camera's :class:`~lenssim.camera.geometry.CameraGeometry`."""
        from lenssim.camera.geometry import geometry_from_scene

        return geometry_from_scene(self.scene.camera, self.resolve_path)

    def resolved(self) -> dict:
        """The fully resolved scene (all defaults) as plain data, for ``meta.json``."""
        return self.scene.model_dump(mode="json")


# --- key paths and where they are ---------------------------------------------------------


#: How an override that removes a key or a list entry is written (``--unset KEY``).
UNSET_PREFIX = "--unset "


def unset_spec(key: str) -> str:
    """The override string that removes ``key`` (``camera.aperture_diameter_mm``, ``lights[0]``)."""
    return UNSET_PREFIX + key


def _at_set(spec: str) -> str:
    """The location of a ``--set`` (or ``--unset``) in a message (a long one cut short)."""
    shown_spec = spec if len(spec) <= 80 else spec[:79] + "…"
    return shown_spec if spec.startswith(UNSET_PREFIX) else f"--set {shown_spec}"


class MappingKey:
    """A mapping key that is not a string (YAML ``null:``, ``1.5:``, ``true:``, ``3:``) in a key
    path, shown as YAML writes it (``camera.null``), never as a list index (``camera[3]``).

    Equal to, and hashed as, the key itself, so a path holding it finds the key's line in the
    YAML reader's line map."""

    __slots__ = ("raw",)

    def __init__(self, raw: Any):
        self.raw = raw

    def __eq__(self, other: Any) -> bool:
        return (other.raw if isinstance(other, MappingKey) else other) == self.raw

    def __hash__(self) -> int:
        return hash(self.raw)

    def __repr__(self) -> str:
        return f"MappingKey({self.raw!r})"

    def __str__(self) -> str:
        raw = self.raw
        if raw is None:
            return "null"
        if isinstance(raw, bool):
            return "true" if raw else "false"
        if isinstance(raw, float):
            if raw != raw:
                return ".nan"
            if raw in (float("inf"), float("-inf")):
                return ".inf" if raw > 0 else "-.inf"
        return str(raw)


def format_key(path: Path_) -> str:
    """``("objects", 0, "radius")`` → ``objects[0].radius``; a :class:`MappingKey` is a name
    (``("camera", MappingKey(None))`` → ``camera.null``)."""
    out = ""
    for part in path:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out or "(scene)"


class _Locator:
    """Turns a key path into ``file:line`` (the nearest enclosing key that has a line)."""

    def __init__(
        self,
        file: str,
        lines: dict[Path_, int],
        overridden: dict[Path_, str],
        derived: dict[Path_, tuple[str, int]] | None = None,
    ):
        self.file, self.lines, self.overridden = file, lines, overridden
        self.derived = derived or {}

    def error(self, path: Path_, message: str) -> SceneError:
        # A value that a --set gave is the --set's, even where the file had one.
        for n in range(len(path), -1, -1):
            if path[:n] in self.overridden:
                return SceneError(self.file, _at_set(self.overridden[path[:n]]), format_key(path), message)
        # A value read from another file (the XML's sensor) is located there.
        for n in range(len(path), 0, -1):
            if path[:n] in self.derived:
                file, line = self.derived[path[:n]]
                return SceneError(file, line, format_key(path), message)
        for n in range(len(path), -1, -1):
            if path[:n] in self.lines:
                return SceneError(self.file, self.lines[path[:n]], format_key(path), message)
        return SceneError(self.file, 1, format_key(path), message)


def _parse_yaml(text: str, file: str) -> tuple[Any, dict[Path_, int]]:
    try:
        data, lines = read_yaml(text)
    except YamlProblem as exc:
        raise SceneError(
            file, exc.line, format_key(exc.path) if exc.path is not None else "(yaml)", exc.message
        ) from None
    if data is None:
        raise SceneError(
            file, 1, "(scene)", "the file is empty; expected a mapping with at least a `camera` section"
        )
    if not isinstance(data, dict):
        raise SceneError(
            file,
            lines.get((), 1),
            "(scene)",
            "expected a mapping of scene keys (name, render, camera, objects, lights), "
            f"got a {type(data).__name__}",
        )
    return data, lines


# --- overrides --------------------------------------------------------------------------------


def _split_key(key: str) -> Path_:
    """``objects[0].radius`` or ``objects.0.radius`` → ``("objects", 0, "radius")``; an empty part
    (``camera..f_number``, a trailing dot) gives ``()``."""
    parts: list[str | int] = []
    for token in key.replace("[", ".[").split("."):
        if token == "" and not parts and key.startswith("["):
            continue  # "[0].x": the split leaves an empty first part before "[0]"
        m = re.fullmatch(r"\[(\d+)\]", token)
        if not token or not (m or re.fullmatch(r"[^\[\]\s]+", token)):
            return ()
        parts.append(int(m.group(1)) if m else (int(token) if token.isdigit() else token))
    return tuple(parts)


def _apply_unset(data: dict, spec: str, file: str) -> Path_:
    """Remove the key or list entry that ``--unset KEY`` names from ``data``; return its path."""
    key = spec[len(UNSET_PREFIX) :].strip()
    path = _split_key(key)
    if not path:
        raise SceneError(
            file,
            _at_set(spec),
            key or "(--unset)",
            "expected a key path of names and [index] parts joined by dots, e.g. lights[0]",
        )
    node: Any = data
    for i, part in enumerate(path):
        last = i == len(path) - 1
        if isinstance(node, dict) and not isinstance(part, int) and part in node:
            if last:
                del node[part]
                return path
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            if last:
                del node[part]
                return path
            node = node[part]
        else:
            what = f"a list of {len(node)}" if isinstance(node, list) else "no such key"
            raise SceneError(
                file, _at_set(spec), format_key(path[: i + 1]), f"nothing to remove ({what} there)"
            )
    return path


def _shift_lines(lines: dict[Path_, int], path: Path_) -> dict[Path_, int]:
    """Line numbers after list entry ``path`` was removed: later entries move up by one."""
    parent, index = path[:-1], path[-1]
    out = {}
    for p, line in lines.items():
        if len(p) > len(parent) and p[: len(parent)] == parent and isinstance(p[len(parent)], int):
            k = p[len(parent)]
            if k == index:
                continue
            if k > index:
                p = (*parent, k - 1, *p[len(parent) + 1 :])
        out[p] = line
    return out


def apply_override(data: dict, spec: str, file: str) -> Path_:
    """Apply one ``key.path=value`` (value parsed as YAML) to ``data`` in place; return the path.

    ``--unset KEY`` (:data:`UNSET_PREFIX`) removes a key or a list entry instead."""
    if spec.startswith(UNSET_PREFIX):
        return _apply_unset(data, spec, file)
    if "=" not in spec:
        raise SceneError(file, _at_set(spec), spec or "(--set)", "expected key.path=value")
    key, _, raw = spec.partition("=")
    path = _split_key(key.strip())
    if not path:
        raise SceneError(
            file,
            _at_set(spec),
            key.strip() or "(--set)",
            "expected a non-empty key path of names and [index] parts joined by dots, e.g. camera.f_number",
        )
    try:
        value, _ = read_yaml(raw) if raw.strip() else (None, {})
    except YamlProblem as exc:
        syntax = exc.message.startswith("YAML syntax error: ")
        problem = exc.message.removeprefix("YAML syntax error: ").removesuffix("; expected valid YAML")
        message = f"value is not valid YAML ({problem})" if syntax else f"value: {exc.message}"
        raise SceneError(file, _at_set(spec), format_key(path), message) from None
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
                file, _at_set(spec), format_key(path[: i + 1]), "no such list item or mapping to set into"
            )
    last = path[-1]
    if isinstance(node, dict):
        node[last] = value
    elif isinstance(node, list) and isinstance(last, int) and last < len(node):
        node[last] = value
    else:
        raise SceneError(file, _at_set(spec), format_key(path), "no such list item or mapping to set into")
    return path


# --- validation errors → SceneError -----------------------------------------------------------


def _model_types(annotation: Any) -> list[type[Model]]:
    """All model classes inside an annotation (through Optional, list, Annotated, unions)."""
    if isinstance(annotation, type) and issubclass(annotation, Model):
        return [annotation]
    out: list[type[Model]] = []
    for arg in typing.get_args(annotation):
        out.extend(_model_types(arg))
    return out


def _schema_field_names(model: type[Model] = Scene, seen: set | None = None) -> set[str]:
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


def _known_keys(data: Any) -> set[str]:
    return set(_schema_keys()) | _data_keys(data)


def _data_keys(node: Any) -> set[str]:
    if isinstance(node, dict):
        return {str(k) for k in node} | {k for v in node.values() for k in _data_keys(v)}
    if isinstance(node, list):
        return {k for v in node for k in _data_keys(v)}
    return set()


@functools.cache
def _schema_keys() -> frozenset[str]:
    """Every field name of the schema and every object and light type (computed once)."""
    return frozenset(_schema_field_names() | set(OBJECT_TYPES) | set(LIGHT_TYPES))


def _clean_loc(loc: tuple, data: Any, known: frozenset[str] | set[str] | None = None) -> Path_:
    """Turn a validation error location into the scene's key path.

    ``known``: the schema's keys and the data's (:func:`_known_keys`); computed when not given,
    which walks the whole scene, so a caller with many errors passes it once.
    """
    # Keep only parts that are keys of the schema or of the data (a mapping key that is neither
    # a string nor an int, e.g. 1.5, is reported at its mapping).
    if known is None:
        known = _known_keys(data)
    path: list[str | int | MappingKey] = []
    node = data
    for part in loc:
        if isinstance(node, dict) and not isinstance(part, str) and _has_key(node, part):
            path.append(MappingKey(part))  # a key that is not a string: named as YAML writes it
            node = node[part]
            continue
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


#: What YAML made of a key that is not a string.
_KEY_KINDS = {type(None): "null", bool: "a boolean", int: "an integer", float: "a number"}


def _has_key(node: dict, key: Any) -> bool:
    try:
        return key in node
    except TypeError:  # an unhashable location part
        return False


def _describe(err: dict, valid_keys: list[str]) -> str:
    kind, msg, value = err["type"], err["msg"], err.get("input")
    if kind == "invalid_key":
        kind_read = _KEY_KINDS.get(type(value), f"a {type(value).__name__}")
        return f"got the key {MappingKey(value)}, which YAML reads as {kind_read}; expected a string key"
    if kind == "extra_forbidden":
        key = str(err["loc"][-1])
        close = difflib.get_close_matches(key, valid_keys, n=1, cutoff=0.6)
        hint = f" (did you mean `{close[0]}`?)" if close else ""
        return f"unknown key{hint}; expected one of: {', '.join(valid_keys)}"
    if kind == "missing":
        return "required key is missing"
    if kind == "union_tag_invalid":
        ctx = err.get("ctx", {})
        return f"unknown type {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    if kind == "union_tag_not_found":
        kinds = OBJECT_TYPES if err["loc"][:1] == ("objects",) else LIGHT_TYPES
        tags = err.get("ctx", {}).get("expected_tags") or ", ".join(kinds)
        return f"missing `type`; expected one of {tags}"
    if kind == "literal_error":
        return f"got {shown(value)}; {msg[0].lower() + msg[1:]}"
    if kind == "value_error":
        return msg.removeprefix("Value error, ")
    text = msg[0].lower() + msg[1:]
    return f"got {shown(value)}; expected: {text}" if not isinstance(value, dict | list) else text


#: Validation errors turned into located messages (validation stops collecting after these).
MAX_LOCATED = MAX_ERRORS


def _validate(data: dict, loc: _Locator, base_dir: Path) -> Scene:
    try:
        return Scene.model_validate(data, context={"base_dir": base_dir}, max_errors=MAX_LOCATED)
    except ValidationError as exc:
        # A scene with thousands of bad entries would give thousands of errors (more with union
        # branches): validation stops after MAX_LOCATED, each located against keys gathered
        # once, so the message comes in linear time (the first problem in file order is shown).
        errors = exc.errors()[:MAX_LOCATED]
        known = _known_keys(data)
        located = []
        for err in errors:
            path = _clean_loc(err["loc"], data, known)
            valid = _valid_keys_at(path[:-1], data) if err["type"] == "extra_forbidden" else []
            located.append(loc.error(path, _describe(err, valid)))
        # The deepest path first: of a union's branch errors it is the one that matched the
        # input's shape (a mapping's own keys), the most specific message; then file order.
        located.sort(
            key=lambda e: (-e.key.count(".") - e.key.count("["), e.line if isinstance(e.line, int) else 10**9)
        )
        raise located[0] from None


def _valid_keys_at(path: Path_, data: dict) -> list[str]:
    """The keys the model at ``path`` takes (``objects[1]``: the model of that item's ``type``)."""
    candidates: list[type[Model]] = [Scene]
    node: Any = data
    for part in path:
        if isinstance(part, int) and not isinstance(part, bool):
            node = node[part] if isinstance(node, list) and part < len(node) else None
            continue
        model = _model_of(candidates, node)
        if model is None or not isinstance(part, str):
            return []
        fld = model.model_fields.get(part)
        node = node.get(part) if isinstance(node, dict) else None
        candidates = _model_types(fld.annotation) if fld else []
    model = _model_of(candidates, node)
    return sorted(model.model_fields) if model is not None else []


def _model_of(candidates: list[type[Model]], node: Any) -> type[Model] | None:
    """The one candidate model, or the one whose ``type`` tag the node (a mapping) gives."""
    if len(candidates) == 1:
        return candidates[0]
    for c in candidates:
        tf = c.model_fields.get("type")
        tag = typing.get_args(tf.annotation)[0] if tf is not None else None
        if isinstance(node, dict) and node.get("type") == tag:
            return c
    return None


# --- public -----------------------------------------------------------------------------------


_NAME_RE = re.compile(r"[A-Za-z0-9._-]+")


def safe_name(stem: str) -> str:
    """An output folder name from a file stem: accents folded to ASCII (``szène`` → ``szene``),
    every other character outside letters, digits, ``.``, ``_``, ``-`` replaced by ``_``.

    >>> safe_name("my scène (2)")
    'my_scene__2_'
    """
    folded = unicodedata.normalize("NFKD", stem).encode("ascii", "ignore").decode("ascii")
    name = re.sub(r"[^A-Za-z0-9._-]", "_", folded).strip(".")[:MAX_NAME_LENGTH]
    return name or "scene"


def _unshared(node: Any, source: str, lines: dict[Path_, int], path: Path_ = ()) -> Any:
    """A copy in which no two places share a mapping or list (YAML aliases share them), so that a
    ``--set`` changes only the place it names; refuses nesting deeper than the YAML reader's bound
    (which aliases nested in aliases, or a mapping that contains itself, also meet), at the line
    of the deepest key that has one."""
    if isinstance(node, dict | list) and len(path) > MAX_DEPTH:
        line = next((lines[path[:n]] for n in range(len(path), -1, -1) if path[:n] in lines), 1)
        raise SceneError(
            source,
            line,
            format_key(path[:3]) + ("…" if len(path) > 3 else ""),
            f"nested deeper than {MAX_DEPTH} levels (through aliases); expected at most {MAX_DEPTH}",
        )
    if isinstance(node, dict):
        return {k: _unshared(v, source, lines, (*path, k)) for k, v in node.items()}
    if isinstance(node, list):
        return [_unshared(v, source, lines, (*path, i)) for i, v in enumerate(node)]
    return node


def _created_prefixes(data: dict, path: Path_) -> list[Path_]:
    """The prefixes of ``path`` (itself included) that do not exist in ``data`` yet."""
    node: Any = data
    for n, part in enumerate(path):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            return [path[:m] for m in range(n + 1, len(path) + 1)]
    return [path]


def scene_from_data(
    data: Any,
    *,
    source: str = "<dict>",
    base_dir: str | Path = ".",
    lines: dict[Path_, int] | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    name: str | None = None,
) -> LoadedScene:
    """Validate scene data (a mapping as from YAML) into a :class:`LoadedScene`.

    ``name`` (a file stem) is made a safe folder name when the scene has no ``name`` key; an
    explicit ``name`` must already be one.
    """
    if not isinstance(data, dict):
        raise SceneError(
            source, 1, "(scene)", f"expected a mapping of scene keys, got a {type(data).__name__}"
        )
    data = _unshared(data, source, lines or {})
    lines = dict(lines or {})
    overridden: dict[Path_, str] = {}
    for spec in overrides:
        if spec.startswith(UNSET_PREFIX):
            path = apply_override(data, spec, source)
            if isinstance(path[-1], int):  # the entries after it move up
                lines = _shift_lines(lines, path)
                overridden = _shift_lines(overridden, path)
            else:
                overridden[path] = spec  # a key now missing is the --unset's
            continue
        key, _, _ = spec.partition("=")
        created = _created_prefixes(data, _split_key(key.strip())) if _split_key(key.strip()) else []
        path = apply_override(data, spec, source)
        # A problem inside what a --set created (camera.foo.bar=1: camera.foo) is the --set's.
        for p in [path, *created]:
            overridden[p] = spec
    base = Path(base_dir)
    _scene_sensor_source(data, base, _Locator(source, lines or {}, overridden, {}))
    derived = _scene_sensor_keys(data, base, source)
    loc = _Locator(source, lines or {}, overridden, derived)
    scene = _validate(data, loc, base)
    check_scene(scene, loc, base)
    if scene.name is not None:
        resolved_name = scene.name
        if (
            not _NAME_RE.fullmatch(resolved_name)
            or resolved_name.startswith(".")
            or len(resolved_name) > MAX_NAME_LENGTH
        ):
            # A leading '.' would make a hidden folder, named like lenssim's own `.NAME.tmp-*`
            # staging folders and `.lenssim` marker.
            raise loc.error(
                ("name",),
                f"got {shown(resolved_name)}; expected a folder name of letters, digits, '.', '_' or '-', "
                "not starting with '.' (hidden folders are lenssim's own), "
                f"at most {MAX_NAME_LENGTH} characters",
            )
    else:
        resolved_name = safe_name(name) if name else "scene"
    return LoadedScene(
        scene=scene,
        source=source,
        base_dir=base,
        name=resolved_name,
        overrides=list(overrides),
        locator=loc,
        derived={format_key(k): f"{f}:{n}" for k, (f, n) in derived.items()},
    )


def _scene_sensor_source(data: dict, base_dir: Path, loc: _Locator) -> None:
    """``camera.match_scene_sensor: true`` reads the camera from the XML, so a missing
    ``mitsuba_scene`` or XML file is reported at its own key here, before the schema would
    blame the camera keys the XML was to give (``camera.model: required key is missing``).
    The same messages as :func:`lenssim.scene.checks.check_mitsuba_scene`."""
    cam, xml = data.get("camera"), data.get("mitsuba_scene")
    if not (isinstance(cam, dict) and cam.get("match_scene_sensor") is True):
        return
    if xml is None:
        raise loc.error(
            ("camera", "match_scene_sensor"),
            "there is no mitsuba_scene to match; expected mitsuba_scene: {file: scene.xml} beside it",
        )
    if isinstance(xml, dict) and isinstance(xml.get("file"), str):
        path = resolve_path(base_dir, xml["file"])
        what = file_kind_problem(path)
        if what is not None:
            raise loc.error(
                ("mitsuba_scene", "file"), f"{what} ({path}); expected a Mitsuba 3 XML scene file"
            )
    if isinstance(xml, dict):
        # A bad unit_m or parameters leaves the camera keys unread: report it here, at its own
        # key (or its --set), not as the camera.model that the XML was to give.
        from lenssim.scene.schema import MitsubaScene

        try:
            MitsubaScene.model_validate(xml)
        except ValidationError as exc:
            err = exc.errors()[0]
            path = ("mitsuba_scene", *_clean_loc(err["loc"], xml))
            valid = _valid_keys_at(path[:-1], data) if err["type"] == "extra_forbidden" else []
            raise loc.error(path, _describe(err, valid)) from None


def _scene_sensor_keys(data: dict, base_dir: Path, source: str) -> dict[Path_, tuple[str, int]]:
    """``camera.match_scene_sensor``: set the camera keys read from ``mitsuba_scene``'s first
    sensor into ``data`` (the loader's own copy) where the scene does not give them, before the
    schema sees them; returns where each came from (the XML file and its sensor's line).

    Malformed ``mitsuba_scene`` or ``camera`` values are left for the schema and the checks to
    report at their own keys."""
    cam, xml = data.get("camera"), data.get("mitsuba_scene")
    if not (isinstance(cam, dict) and cam.get("match_scene_sensor") is True and isinstance(xml, dict)):
        return {}
    file, unit, params = xml.get("file"), xml.get("unit_m", 1.0), xml.get("parameters", {})
    if (
        not isinstance(file, str)
        or isinstance(unit, bool)
        or not isinstance(unit, int | float)
        or not 0 < unit < float("inf")
        or not isinstance(params, dict)
        or file_kind_problem(resolve_path(base_dir, file)) is not None
    ):
        return {}
    from lenssim.scene.mitsuba_xml import XmlProblem, sensor_camera_keys
    from lenssim.scene.schema import Sensor

    try:
        keys, where = sensor_camera_keys(
            resolve_path(base_dir, file), float(unit), params, cam, Sensor.model_fields["width_mm"].default
        )
    except XmlProblem as exc:
        raise SceneError(exc.file, exc.line, "camera.match_scene_sensor", exc.message) from None
    placed = {}
    for key, value in keys.items():
        node = data
        for part in key[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                break  # a malformed section (sensor: 5): the schema reports it
        else:
            node[key[-1]] = value
            placed[key] = where
    return placed


def read_scene_file(path: str | Path) -> tuple[dict, dict[Path_, int]]:
    """Read and parse a scene file once: its data (a mapping) and the line of every key path.

    The file checks and YAML parse of :func:`load_scene`, which validates what this returns
    (:func:`scene_from_read`); a sweep builds every step from one such read (``lenssim/sweep.py``).

    Raises
    ------
    SceneError
        ``FILE:LINE: key.path: message`` for a file that is missing, too large, not UTF-8, not
        YAML, empty or not a mapping (``FILE`` is ``str(path)``).
    """
    file = str(path)
    p = Path(path)
    what = file_kind_problem(p)
    if what is not None:
        raise SceneError(file, 1, "(file)", f"{what}; expected a path to a scene .yaml file")
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise SceneError(
                file,
                1,
                "(file)",
                f"the file is {size / 2**20:.1f} MiB; expected a scene file of at most "
                f"{MAX_FILE_BYTES // 2**20} MiB",
            )
        with open(p, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)  # the file may have grown since stat
        if len(raw) > MAX_FILE_BYTES:
            raise SceneError(
                file, 1, "(file)", f"expected a scene file of at most {MAX_FILE_BYTES // 2**20} MiB"
            )
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(file, 1, "(file)", f"cannot read it ({exc}); expected a UTF-8 YAML file") from None
    return _parse_yaml(text, file)


def load_scene(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> LoadedScene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The YAML scene file (at most :data:`~lenssim.scene.yaml_reader.MAX_FILE_BYTES`).
    overrides : list of str
        ``key.path=value`` strings (value parsed as YAML), applied before validation.

    Raises
    ------
    SceneError
        With ``FILE:LINE: key.path: message`` for any problem.
    """
    return scene_from_read(read_scene_file(path), path, overrides)


def scene_from_read(
    read: tuple[dict, dict[Path_, int]], path: str | Path, overrides: list[str] | tuple[str, ...] = ()
) -> LoadedScene:
    """The scene :func:`load_scene` gives for ``path`` and ``overrides``, from a
    :func:`read_scene_file` of ``path`` (its source, folder, lines and name; the same located
    errors). ``read`` is left as it was (:func:`scene_from_data` validates a copy), so one read
    serves every step of a sweep (``lenssim/sweep.py``)."""
    data, lines = read
    p = Path(path)
    return scene_from_data(
        data, source=str(path), base_dir=p.resolve().parent, lines=lines, overrides=overrides, name=p.stem
    )
