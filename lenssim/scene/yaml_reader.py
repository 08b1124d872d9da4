"""Reading scene YAML once, with line numbers, within bounds.

The file is read in one pass over libyaml's events (PyYAML's C parser where it is installed, its
pure-Python parser otherwise). The data and the line of every key are built from the same events,
without recursion, so that hostile input is refused with one located message instead of a hang or
a traceback:

* a file larger than :data:`MAX_FILE_BYTES`;
* nesting deeper than :data:`MAX_DEPTH`;
* more than :data:`MAX_NODES` values, aliases expanded (an "alias bomb" of a few KB meets it at
  the alias that crosses it, a huge list at its item), or aliases that refer
  to a collection they sit inside (a recursive alias);
* a key given twice in one mapping (both lines are named);
* integers too long for Python's int parser, tags other than YAML's own.

Numbers follow YAML 1.2's core schema: ``1e-3``, ``1E5``, ``+1e3`` and ``-.5e-2`` are floats
(PyYAML alone reads them as strings); YAML 1.1's ``1:30`` (sexagesimal), ``1_0`` and ``0b1`` are
strings, ``0o17`` and ``0x1F`` ints. Merge keys (``<<: *base``) work as in PyYAML.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

#: Largest scene file read (bytes). Scenes are small; a larger file is a mistake or an attack.
MAX_FILE_BYTES = 16 * 2**20
#: Deepest nesting of mappings and lists.
MAX_DEPTH = 100
#: Most values (scalars, mappings, lists) in one file, each alias counting its anchor's whole
#: subtree again. A scene with 100 objects of 400-point spectra holds about 120 000.
MAX_NODES = 10**6

Path_ = tuple[str | int, ...]

_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

# YAML 1.2 core schema numbers, in place of PyYAML's YAML 1.1 ones: no sexagesimal `1:30` (90 in
# YAML 1.1), no `1_0` (10), no `0b`, and `010` is ten, not octal eight; exponents without a dot or
# a sign (`1e3`) and a signed leading dot (`-.5`) are floats. Everything else is a string, which
# the schema then refuses where a number belongs.
_INT_12 = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT_12 = re.compile(
    r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
)
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"

_MAP = "tag:yaml.org,2002:map"
_SEQ = "tag:yaml.org,2002:seq"
_MERGE = "tag:yaml.org,2002:merge"
_STR = "tag:yaml.org,2002:str"
_TIMESTAMP = "tag:yaml.org,2002:timestamp"
#: The scalar tags a scene may hold (plain YAML values); !!set, !!omap, !!timestamp, !!binary,
#: !!python/... and custom tags are refused.
_SCALAR_TAGS = frozenset(f"tag:yaml.org,2002:{t}" for t in ("null", "bool", "int", "float", "str"))


class _Loader(_BaseLoader):
    """libyaml's parser with PyYAML's safe scalar types and YAML 1.2 core ints and floats."""


# PyYAML keeps implicit resolvers per class, keyed by a scalar's first character: this class gets
# its own lists without the YAML 1.1 int and float entries (bools, null and the rest kept), then
# the YAML 1.2 ones, int before float ("10" matches both).
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in (_INT, _FLOAT)]
    for first, resolvers in _BaseLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(_INT, _INT_12, list("-+0123456789"))
_Loader.add_implicit_resolver(_FLOAT, _FLOAT_12, list("-+0123456789."))


def _construct_int_12(loader, node) -> int:
    """A YAML 1.2 core int: decimal (leading zeros allowed), ``0o`` octal, ``0x`` hexadecimal."""
    text = loader.construct_scalar(node)
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    return int(text, 10)


_Loader.add_constructor(_INT, _construct_int_12)


class YamlProblem(ValueError):
    """A problem at a 1-based ``line`` and key ``path`` of the YAML text."""

    def __init__(self, line: int, path: Path_ | None, message: str):
        self.line, self.path, self.message = line, path, message
        super().__init__(f"{line}: {message}")


@dataclass
class _Open:
    """A mapping or list being built."""

    value: Any
    path: Path_
    line: int
    anchor: str | None
    is_map: bool
    nodes: int = 1
    key: Any = None
    key_line: int = 0
    has_key: bool = False
    key_tag: str | None = None
    merges: list = field(default_factory=list)
    key_lines: dict = field(default_factory=dict)


@dataclass
class _Anchored:
    value: Any
    nodes: int
    open: bool = False


def read_yaml(text: str) -> tuple[Any, dict[Path_, int]]:
    """Parse one YAML document into plain data and a map of key path → 1-based line.

    Raises
    ------
    YamlProblem
        For syntax errors and every bound in this module's docstring.
    """
    loader = _Loader(text)
    try:
        return _build(loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "unreadable"
        if "nesting depth" in problem:  # libyaml's own bound, met before ours in flow collections
            raise YamlProblem(
                mark.line + 1 if mark else 1,
                None,
                f"nested deeper than libyaml's limit; expected at most {MAX_DEPTH} levels",
            ) from None
        raise YamlProblem(
            mark.line + 1 if mark else 1, None, f"YAML syntax error: {problem}; expected valid YAML"
        ) from None
    except yaml.YAMLError as exc:
        raise YamlProblem(
            1, None, f"YAML syntax error: {str(exc).splitlines()[0]}; expected valid YAML"
        ) from None
    finally:
        loader.dispose()


def _scalar(loader, event) -> Any:
    tag = event.tag
    if tag is None or tag == "!":
        tag = loader.resolve(yaml.ScalarNode, event.value, event.implicit)
        if tag == _TIMESTAMP:  # an unquoted date (`name: 2026-01-01`) is text to a scene
            return event.value
    if tag == _STR:
        return event.value
    if tag == _MERGE:
        return "<<"
    node = yaml.ScalarNode(tag, event.value, event.start_mark, event.end_mark, event.style)
    constructor = loader.yaml_constructors.get(tag)
    line = event.start_mark.line + 1
    if constructor is None or tag not in _SCALAR_TAGS:
        raise YamlProblem(
            line,
            None,
            f"unsupported YAML tag {event.tag or tag!r}; expected plain values (null, bool, int, float, str)",
        )
    try:
        value = constructor(loader, node)
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        reason = str(exc).split(";")[0]
        raise YamlProblem(
            line, None, f"cannot read {event.value[:20]!r}… ({reason}); expected a value of sensible size"
        ) from None
    except Exception:  # PyYAML's constructors raise KeyError etc. on an explicit tag's bad value
        raise YamlProblem(
            line, None, f"cannot read {event.value[:20]!r} as {event.tag or tag!r}; expected a plain value"
        ) from None
    if value is not None and not isinstance(value, bool | int | float | str):
        raise YamlProblem(line, None, f"unsupported YAML value {event.value[:20]!r}; expected a plain value")
    return value


def _build(loader) -> tuple[Any, dict[Path_, int]]:
    loader.get_event()  # StreamStart
    if loader.check_event(yaml.StreamEndEvent):
        return None, {}
    loader.get_event()  # DocumentStart
    lines: dict[Path_, int] = {(): loader.peek_event().start_mark.line + 1}
    anchors: dict[str, _Anchored] = {}
    stack: list[_Open] = []
    total = 0  # values so far, aliases expanded
    result: Any = None
    done = False

    def place(value: Any, nodes: int, line: int) -> None:
        """Put a finished value into the collection being built (or make it the result)."""
        nonlocal result, done
        if not stack:
            result, done = value, True
            return
        top = stack[-1]
        top.nodes += nodes
        if not top.is_map:
            top.value.append(value)
            return
        if not top.has_key:
            if isinstance(value, dict | list):
                raise YamlProblem(line, top.path, "a mapping or list used as a key; expected a plain key")
            top.key, top.key_line, top.has_key = value, line, True
            return
        key, top.has_key = top.key, False
        if top.key_tag == _MERGE:
            top.merges.append((value, top.key_line))
            return
        if key in top.key_lines:
            raise YamlProblem(
                top.key_line,
                top.path + (key,),
                f"duplicate key (first at line {top.key_lines[key]}, again at line {top.key_line}); "
                "expected each key once in a mapping",
            )
        top.key_lines[key] = top.key_line
        top.value[key] = value

    while not done:
        event = loader.get_event()
        line = event.start_mark.line + 1
        if stack and stack[-1].is_map and stack[-1].has_key:
            path = stack[-1].path + (stack[-1].key,)
            child_line = stack[-1].key_line
        elif stack and not stack[-1].is_map:
            path = stack[-1].path + (len(stack[-1].value),)
            child_line = line
        else:
            path, child_line = (stack[-1].path if stack else ()), line
        is_value = not (stack and stack[-1].is_map and not stack[-1].has_key)
        if isinstance(event, yaml.AliasEvent):
            target = anchors.get(event.anchor)
            if target is None:
                raise YamlProblem(
                    line,
                    path if is_value else None,
                    f"undefined alias *{event.anchor}; expected an anchor defined above it",
                )
            if target.open:
                raise YamlProblem(
                    line,
                    path if is_value else None,
                    f"recursive alias *{event.anchor} (it refers to a collection it is inside); "
                    "expected an alias to a finished value",
                )
            total += target.nodes
            if total > MAX_NODES:
                raise YamlProblem(
                    line,
                    path if is_value else None,
                    f"aliases expand the scene to more than {MAX_NODES:,} values (at *{event.anchor}); "
                    "expected a scene of sensible size",
                )
            if is_value:
                lines.setdefault(path, child_line)
            elif stack:
                stack[-1].key_tag = None
            place(target.value, target.nodes, line)
        elif isinstance(event, yaml.ScalarEvent | yaml.MappingStartEvent | yaml.SequenceStartEvent) and (
            (total := total + 1) > MAX_NODES
        ):
            raise YamlProblem(
                line,
                path[:3],
                f"more than {MAX_NODES:,} values in the scene; expected a scene of sensible size",
            )
        elif isinstance(event, yaml.ScalarEvent):
            try:
                value = _scalar(loader, event)
            except YamlProblem as exc:
                exc.path = path if is_value else (stack[-1].path if stack else ())
                raise
            if is_value:
                lines.setdefault(path, child_line)
            else:
                stack[-1].key_tag = (
                    loader.resolve(yaml.ScalarNode, event.value, event.implicit)
                    if event.tag is None
                    else event.tag
                )
            if event.anchor is not None:
                anchors[event.anchor] = _Anchored(value, 1)
            place(value, 1, line)
        elif isinstance(event, yaml.MappingStartEvent | yaml.SequenceStartEvent):
            is_map = isinstance(event, yaml.MappingStartEvent)
            want = _MAP if is_map else _SEQ
            if event.tag not in (None, "!", want):
                raise YamlProblem(
                    line, path, f"unsupported YAML tag {event.tag!r}; expected plain mappings and lists"
                )
            if not is_value:
                raise YamlProblem(
                    line, stack[-1].path, "a mapping or list used as a key; expected a plain key"
                )
            if len(stack) >= MAX_DEPTH:
                raise YamlProblem(
                    line, path[:2], f"nested deeper than {MAX_DEPTH} levels; expected at most {MAX_DEPTH}"
                )
            lines.setdefault(path, child_line)
            frame = _Open({} if is_map else [], path, line, event.anchor, is_map)
            stack.append(frame)
            if event.anchor is not None:
                anchors[event.anchor] = _Anchored(frame.value, 0, open=True)
        elif isinstance(event, yaml.MappingEndEvent | yaml.SequenceEndEvent):
            frame = stack.pop()
            if frame.is_map and frame.merges:
                frame.value = _merged(frame)
            if frame.anchor is not None:
                anchors[frame.anchor] = _Anchored(frame.value, frame.nodes)
            place(frame.value, frame.nodes, frame.line)
        else:  # pragma: no cover - the parser yields nothing else inside a document
            raise YamlProblem(line, None, f"unexpected YAML event {type(event).__name__}")
    loader.get_event()  # DocumentEnd
    if not loader.check_event(yaml.StreamEndEvent):
        line = loader.peek_event().start_mark.line + 1
        raise YamlProblem(line, None, "a second YAML document (---); expected one scene per file")
    return result, lines


def _merged(frame: _Open) -> dict:
    """PyYAML's merge-key rule: explicit keys win, then earlier merged mappings over later ones."""
    out: dict = {}
    for value, line in reversed(frame.merges):
        sources = value if isinstance(value, list) else [value]
        for src in reversed(sources):
            if not isinstance(src, dict):
                raise YamlProblem(line, frame.path, "a merge key (<<) needs a mapping or a list of mappings")
            out.update(src)
    out.update(frame.value)
    return out
