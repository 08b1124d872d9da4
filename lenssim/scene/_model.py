"""A small declarative model layer: typed classes checked the way the scene schema needs.

:mod:`lenssim.scene.schema` declares its 36 models with this module, in pydantic's spelling
(``class Sensor(Model)``, ``spp: Annotated[int, Field(gt=0)] = 64``, ``field_validator``,
``model_validate``, ``model_dump``), so that the schema reads as the contract it is
(``docs/scene-format.md``). The layer exists for start-up cost: pydantic's import and the build of
its validators were a third of ``lenssim info``; this module is plain Python, imports in about a
millisecond, and turns a class's annotations into nested checking functions the first time the
class validates something (``docs/scene-format.md``, "How the schema is checked").

Rules, the same for every model (pydantic's ``extra="forbid", strict=True, allow_inf_nan=False``):

* an unknown key is an error (``extra_forbidden``), and so is a key that is not a string;
* no coercion: ``bool`` is never a number, a string never a number, a tuple never a list. A
  ``float`` field takes a ``float`` (subclasses such as ``numpy.float64`` included), an ``int``
  that is not a ``bool``, or a numpy integer or floating scalar (``numpy.float32``,
  ``numpy.int64``), stored as ``float``; ``numpy.bool_``, ``Decimal`` and ``Fraction`` are
  refused (pydantic 2.14 strict takes any ``__float__`` but a Python ``bool``: here no bool is a
  number). An ``int`` field takes an ``int`` that is not a ``bool`` (numpy integers refused, as
  pydantic strict does), stored as a plain ``int``; a ``Literal`` value is stored as the
  Literal's own object. NaN and ±inf are refused;
* defaults are not checked; any default that is not an immutable scalar (a list, a dict, a
  model instance, ...) is deep-copied for each instance;
* ``X | Y`` tries the members in order and takes the first that accepts the value; when none
  does, the errors of every member are reported (the loader shows the deepest);
  ``Annotated[A | B, Field(discriminator="type")]`` picks the member by the value's ``type``.

An error is a record ``{"type", "loc", "msg", "input"[, "ctx"]}`` (pydantic's error types and
wording, e.g. ``greater_than``, "Input should be greater than 0"); ``loc`` is the key path in the
data. At most ``max_errors`` records are collected, so a hostile input of a million bad entries
costs the same as one of ``max_errors``.

Examples
--------
>>> from typing import Annotated, Literal
>>> class Lamp(Model):
...     power_w: Annotated[float, Field(gt=0)]
...     kind: Literal["led", "halogen"] = "led"
>>> Lamp.model_validate({"power_w": 5})
Lamp(power_w=5.0, kind='led')
>>> try:
...     Lamp.model_validate({"power_w": True, "colour": "red"})
... except ValidationError as exc:
...     [(e["loc"], e["msg"]) for e in exc.errors()]
[(('power_w',), 'Input should be a valid number'), (('colour',), 'Extra inputs are not permitted')]
"""

import types
import typing
from typing import Annotated, Any, Literal, Union

__all__ = [
    "MAX_ERRORS",
    "AfterValidator",
    "Field",
    "FieldInfo",
    "Model",
    "REQUIRED",
    "ValidationError",
    "ValidationInfo",
    "field_validator",
    "model_serializer",
]

#: Most error records one validation collects (then it stops).
MAX_ERRORS = 200


class _Required:
    """The default of a field that has none (``FieldInfo.default``)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "REQUIRED"

    def __reduce__(self):
        return "REQUIRED"


REQUIRED = _Required()


class ValidationError(ValueError):
    """Data that does not fit a model; :meth:`errors` lists every problem found.

    Parameters
    ----------
    title : str
        The model's name.
    records : list of dict
        ``{"type", "loc", "msg", "input"[, "ctx"]}`` per problem, in the order found.
    """

    def __init__(self, title: str, records: list[dict]):
        self.title, self._records = title, records
        super().__init__(title, records)

    def errors(self) -> list[dict]:
        """The problems: one dict each with ``type``, ``loc`` (a tuple), ``msg``, ``input`` and,
        for some types, ``ctx``."""
        return [dict(r) for r in self._records]

    def error_count(self) -> int:
        return len(self._records)

    def __str__(self) -> str:
        n = len(self._records)
        lines = [f"{n} validation error{'s' if n != 1 else ''} for {self.title}"]
        for r in self._records:
            lines.append(".".join(map(str, r["loc"])) or "(root)")
            lines.append(f"  {r['msg']} [type={r['type']}, input_value={r['input']!r:.60}]")
        return "\n".join(lines)

    def __reduce__(self):
        return (type(self), (self.title, self._records))


class ValidationInfo:
    """What a validator taking a third argument gets: ``context`` (the ``context=`` given to
    ``model_validate``), ``field_name`` and ``data`` (the fields validated before this one)."""

    __slots__ = ("context", "field_name", "data")

    def __init__(self, context: Any, field_name: str, data: dict):
        self.context, self.field_name, self.data = context, field_name, data


class Field:
    """A field's constraints (inside ``Annotated[...]``) or its default (``= Field(...)``).

    Parameters
    ----------
    default : object, optional
        The value when the key is absent (copied for each instance if mutable).
    default_factory : callable, optional
        Called with no argument for the value when the key is absent.
    gt, ge, lt, le : number, optional
        Bounds on a number (strictly greater, greater or equal, ...).
    min_length, max_length : int, optional
        Bounds on a list's length.
    discriminator : str, optional
        On a union of models: the key whose value picks the member (its ``Literal`` field).
    """

    __slots__ = (
        "default",
        "default_factory",
        "gt",
        "ge",
        "lt",
        "le",
        "min_length",
        "max_length",
        "discriminator",
    )

    def __init__(
        self,
        default: Any = REQUIRED,
        *,
        default_factory: Any = None,
        gt: Any = None,
        ge: Any = None,
        lt: Any = None,
        le: Any = None,
        min_length: int | None = None,
        max_length: int | None = None,
        discriminator: str | None = None,
    ):
        self.default, self.default_factory = default, default_factory
        self.gt, self.ge, self.lt, self.le = gt, ge, lt, le
        self.min_length, self.max_length, self.discriminator = min_length, max_length, discriminator

    def __repr__(self) -> str:
        given = {k: getattr(self, k) for k in self.__slots__}
        shown = ", ".join(f"{k}={v!r}" for k, v in given.items() if v is not None and v is not REQUIRED)
        return f"Field({shown})"


class AfterValidator:
    """``Annotated[T, AfterValidator(fn)]``: ``fn(value)`` runs on the checked value and returns
    it (or a replacement); a ``ValueError`` it raises is a ``value_error`` record."""

    __slots__ = ("func",)

    def __init__(self, func):
        self.func = func

    def __repr__(self) -> str:
        return f"AfterValidator({getattr(self.func, '__name__', self.func)})"


class FieldInfo:
    """A model field: its annotation and default (``Model.model_fields[name]``)."""

    __slots__ = ("annotation", "default", "default_factory", "_checked")

    def __init__(self, annotation: Any, default: Any = REQUIRED, default_factory: Any = None):
        self.annotation, self.default, self.default_factory = annotation, default, default_factory
        self._checked = annotation  # what is compiled: the annotation and an `= Field(...)`'s bounds

    def is_required(self) -> bool:
        return self.default is REQUIRED and self.default_factory is None

    def get_default(self, *, call_default_factory: bool = False) -> Any:
        """The default: a fresh copy of a mutable one, or the factory's value when asked for."""
        if self.default_factory is not None:
            return self.default_factory() if call_default_factory else None
        return _fresh(self.default)

    def __repr__(self) -> str:
        default = (
            f"default_factory={self.default_factory!r}"
            if self.default_factory
            else f"default={self.default!r}"
        )
        return f"FieldInfo(annotation={self.annotation!r}, {default})"


_IMMUTABLE = frozenset({int, float, str, bool, type(None), bytes, complex})


def _fresh(value: Any) -> Any:
    # a default is never shared between instances: immutable scalars (and tuples of them) as
    # they are, lists and dicts rebuilt, models and anything else deep-copied (as pydantic's
    # smart_deepcopy)
    t = type(value)
    if t in _IMMUTABLE or value is REQUIRED:
        return value
    if t is list:
        return [_fresh(v) for v in value]
    if t is dict:
        return {k: _fresh(v) for k, v in value.items()}
    if t is tuple and all(type(v) in _IMMUTABLE for v in value):
        return value
    if isinstance(value, Model):
        return value.model_copy(deep=True)
    import copy  # only for an unusual default: keeps the layer's import light

    return copy.deepcopy(value)


class _FieldValidator:
    __slots__ = ("fields", "mode", "func")

    def __init__(self, fields: tuple[str, ...], mode: str, func):
        self.fields, self.mode = fields, mode
        # a classmethod, a staticmethod or a plain function/lambda taking (cls, value[, info])
        self.func = getattr(func, "__func__", func)


def field_validator(*fields: str, mode: Literal["before", "after"] = "after"):
    """Decorate ``(cls, value)`` or ``(cls, value, info)``: runs on ``fields``' values.

    ``mode="before"``: on the raw value, before the field's type is checked; ``"after"``: on the
    checked value. It returns the value to keep; a ``ValueError`` it raises becomes a
    ``value_error`` record at the field (a :class:`ValidationError` from a nested
    ``model_validate``: its records, located under the field).
    """
    if mode not in ("before", "after"):
        raise ValueError(f"mode must be 'before' or 'after', got {mode!r}")

    def wrap(func):
        return _FieldValidator(fields, mode, func)

    return wrap


class _Serializer:
    __slots__ = ("func",)

    def __init__(self, func):
        self.func = func


def model_serializer(mode: Literal["wrap"] = "wrap"):
    """Decorate ``(self, handler)``: ``handler(self)`` gives the plain dump of the model (as
    ``model_dump`` was asked for), and the method returns the dump to use."""
    if mode != "wrap":
        raise ValueError("only mode='wrap' is supported")
    return _Serializer


# --- checking ---------------------------------------------------------------------------------

#: What a checker returns for a value it refused (its records are in the collector).
_FAIL = object()


class _Full(Exception):
    """A collector reached its bound; caught by the collector's owner."""

    def __init__(self, errors):
        self.errors = errors


class _Errors:
    __slots__ = ("items", "limit")

    def __init__(self, limit: int):
        self.items: list[dict] = []
        self.limit = limit

    def add(self, loc: tuple, kind: str, msg: str, value: Any, ctx: dict | None = None):
        rec = {"type": kind, "loc": loc, "msg": msg, "input": value}
        if ctx is not None:
            rec["ctx"] = ctx
        self.items.append(rec)
        if len(self.items) >= self.limit:
            raise _Full(self)
        return _FAIL

    def extend(self, records: list[dict]) -> None:
        for rec in records:
            self.items.append(rec)
            if len(self.items) >= self.limit:
                raise _Full(self)


def _num(x: Any) -> str:
    """A bound as pydantic writes it: 3600.0 → 3600."""
    return str(int(x)) if isinstance(x, float) and x.is_integer() else str(x)


def _check_any(v, loc, errs, ctx):
    return v


def _check_int(v, loc, errs, ctx):
    if type(v) is int:
        return v
    if isinstance(v, int) and not isinstance(v, bool):
        return int.__int__(v)  # a subclass (an IntEnum, ...): stored as a plain int, as pydantic did
    return errs.add(loc, "int_type", "Input should be a valid integer", v)


def _numpy_number(v) -> bool:
    # a numpy integer or floating scalar (not numpy.bool_, not complex), without importing numpy
    t = type(v)
    return t.__module__ == "numpy" and getattr(getattr(v, "dtype", None), "kind", None) in ("i", "u", "f")


def _check_float(v, loc, errs, ctx):
    t = type(v)
    if t is float:
        f = v
    elif isinstance(v, float) or (isinstance(v, int) and t is not bool) or _numpy_number(v):
        try:
            f = float(v)  # an int, numpy.float64 or numpy.int64, ...: stored as a Python float
        except OverflowError:  # an int beyond a double's range
            return errs.add(loc, "float_type", "Input should be a valid number", v)
    else:  # bool, str, numpy.bool_, Decimal, Fraction, ...
        return errs.add(loc, "float_type", "Input should be a valid number", v)
    if f - f != 0.0:  # NaN or ±inf
        return errs.add(loc, "finite_number", "Input should be a finite number", v)
    return f


def _check_str(v, loc, errs, ctx):
    if isinstance(v, str):
        return v
    return errs.add(loc, "string_type", "Input should be a valid string", v)


def _check_bool(v, loc, errs, ctx):
    if v is True or v is False:
        return v
    return errs.add(loc, "bool_type", "Input should be a valid boolean", v)


def _check_none(v, loc, errs, ctx):
    if v is None:
        return v
    return errs.add(loc, "none_required", "Input should be None", v)


def _call(func, args: tuple, value: Any, loc: tuple, errs: _Errors):
    """Run a validator; its ValueError is a record (a nested ValidationError: its records)."""
    try:
        return func(*args)
    except ValidationError as exc:
        errs.extend([{**r, "loc": loc + tuple(r["loc"])} for r in exc._records])
        return _FAIL
    except ValueError as exc:
        return errs.add(loc, "value_error", f"Value error, {exc}", value, {"error": exc})
    except AssertionError as exc:
        return errs.add(loc, "assertion_error", f"Assertion failed, {exc}", value, {"error": exc})


def _literal(values: tuple):
    shown = [repr(v) for v in values]
    expected = shown[0] if len(shown) == 1 else ", ".join(shown[:-1]) + " or " + shown[-1]
    msg, ctx = f"Input should be {expected}", {"expected": expected}
    if all(type(x) is str for x in values):
        # the value found is returned as the Literal's own object (as pydantic does): equal
        # names in a model share one string, so later comparisons of them are identity checks
        canonical = {x: x for x in values}

        def check(v, loc, errs, c):
            x = canonical.get(v) if isinstance(v, str) else None
            if x is not None:
                return x
            return errs.add(loc, "literal_error", msg, v, ctx)

    else:

        def check(v, loc, errs, c):
            for x in values:
                if type(v) is type(x) and v == x:
                    return x
            return errs.add(loc, "literal_error", msg, v, ctx)

    return check


def _length_error(errs: _Errors, loc: tuple, v: list, kind: str, words: str, name: str, bound: int):
    # a too_long / too_short record, in pydantic's wording
    n = len(v)
    return errs.add(
        loc,
        kind,
        f"List should have {words} {bound} item{'s' if bound != 1 else ''} after validation, not {n}",
        v,
        {"field_type": "List", name: bound, "actual_length": n},
    )


def _list(item, min_length: int | None = None, max_length: int | None = None):
    def check(v, loc, errs, ctx):
        if not isinstance(v, list):
            return errs.add(loc, "list_type", "Input should be a valid list", v)
        n = len(v)
        if max_length is not None and n > max_length:
            return _length_error(errs, loc, v, "too_long", "at most", "max_length", max_length)
        out, ok = [], True
        for i, x in enumerate(v):
            r = item(x, (*loc, i), errs, ctx)
            if r is _FAIL:
                ok = False
            else:
                out.append(r)
        if not ok:
            return _FAIL
        if min_length is not None and n < min_length:
            return _length_error(errs, loc, v, "too_short", "at least", "min_length", min_length)
        return out

    return check


def _dict(key, value):
    def check(v, loc, errs, ctx):
        if not isinstance(v, dict):
            return errs.add(loc, "dict_type", "Input should be a valid dictionary", v)
        out, ok = {}, True
        for k, x in v.items():
            kk = key(k, (*loc, k), errs, ctx)
            r = value(x, (*loc, k), errs, ctx)
            if kk is _FAIL or r is _FAIL:
                ok = False
            else:
                out[kk] = r
        return out if ok else _FAIL

    return check


def _union(members: list):
    def check(v, loc, errs, ctx):
        found: list[dict] = []
        for member in members:
            sub = _Errors(errs.limit)
            try:
                r = member(v, loc, sub, ctx)
            except _Full as full:
                if full.errors is not sub:
                    raise
                r = _FAIL
            if r is not _FAIL:
                return r
            found += sub.items
        errs.extend(found)
        return _FAIL

    return check


def _nullable(inner):
    def check(v, loc, errs, ctx):
        return None if v is None else inner(v, loc, errs, ctx)

    return check


def _tagged(base: Any, key: str):
    # Annotated[A | B (| None), Field(discriminator=key)]: each member a model whose field `key`
    # is a Literal of its tags
    if typing.get_origin(base) not in (Union, types.UnionType):
        raise TypeError(f"discriminator={key!r} needs a union of models, not {base!r}")
    args = typing.get_args(base)
    members = tuple(a for a in args if a is not type(None))
    by_tag = {}
    for m in members:
        field = m.model_fields.get(key) if isinstance(m, type) and issubclass(m, Model) else None
        if field is None or typing.get_origin(field.annotation) is not Literal:
            raise TypeError(f"discriminator={key!r}: {m!r} is not a model with a Literal field {key!r}")
        for tag in typing.get_args(field.annotation):
            by_tag[tag] = m
    expected = ", ".join(repr(t) for t in by_tag)

    def check(v, loc, errs, ctx):
        if isinstance(v, members):  # an instance of a member: taken as is (like a model field)
            return v
        if not isinstance(v, dict):
            return errs.add(
                loc,
                "model_attributes_type",
                "Input should be a valid dictionary or object to extract fields from",
                v,
            )
        if key not in v:
            return errs.add(
                loc,
                "union_tag_not_found",
                f"Unable to extract tag using discriminator {key!r}",
                v,
                {"discriminator": repr(key)},
            )
        tag = v[key]
        model = by_tag.get(tag) if isinstance(tag, str) else None
        if model is None:
            return errs.add(
                loc,
                "union_tag_invalid",
                f"Input tag '{tag}' found using {key!r} does not match any of the expected tags: {expected}",
                v,
                {"discriminator": repr(key), "tag": str(tag), "expected_tags": expected},
            )
        return model._check(v, loc, errs, ctx)

    return _nullable(check) if len(members) < len(args) else check


def _bound(name: str, limit: Any):
    # a step after the type check: (checked value, the input as given, ...) → value or _FAIL
    kind, words, ok = {
        "gt": ("greater_than", "greater than", lambda x: x > limit),
        "ge": ("greater_than_equal", "greater than or equal to", lambda x: x >= limit),
        "lt": ("less_than", "less than", lambda x: x < limit),
        "le": ("less_than_equal", "less than or equal to", lambda x: x <= limit),
    }[name]
    msg, ctx = f"Input should be {words} {_num(limit)}", {name: limit}

    def check(v, given, loc, errs):
        return v if ok(v) else errs.add(loc, kind, msg, given, ctx)

    return check


def _after(func):
    def check(v, given, loc, errs):
        return _call(func, (v,), given, loc, errs)

    return check


def _chain(first, steps: list):
    # errors name the input as given (an int 4000, not the float 4000.0 it became)
    def check(v, loc, errs, ctx):
        r = first(v, loc, errs, ctx)
        for step in steps:
            if r is _FAIL:
                break
            r = step(r, v, loc, errs)
        return r

    return check


_SIMPLE = {Any: _check_any, int: _check_int, float: _check_float, str: _check_str, bool: _check_bool}
_SIMPLE[type(None)] = _check_none
#: Checkers by annotation. Thread-safe without a lock: an entry is a finished checker, stored by
#: one dict assignment (atomic); two threads compiling one annotation at once each build an
#: equivalent checker and one store wins, which costs only the duplicate build.
_compiled: dict = {}


def _cache_key(ann: Any) -> Any:
    # typing's Union and Literal compare regardless of order (int | float == float | int), but
    # a union's order is its first-match order and a Literal's is its message: key by the
    # annotation and, recursively, its arguments in order
    args = typing.get_args(ann)
    return (ann, tuple(_cache_key(a) for a in args)) if args else ann


def _compile(ann: Any):
    """The checker of an annotation: ``checker(value, loc, errors, context)`` → value or _FAIL."""
    key = _cache_key(ann)
    try:
        return _compiled[key]
    except (KeyError, TypeError):
        pass
    checker = _compile_new(ann)
    try:
        _compiled[key] = checker
    except TypeError:
        pass
    return checker


def _compile_new(ann: Any):
    simple = _SIMPLE.get(ann) if isinstance(ann, type) or ann is Any else None
    if simple is not None:
        return simple
    if isinstance(ann, type) and issubclass(ann, Model):
        return ann._check
    if isinstance(ann, str):
        raise TypeError(
            f"annotation {ann!r} is a string: a module of models must not use "
            "`from __future__ import annotations`"
        )
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin is Annotated:
        return _compile_annotated(args[0], args[1:])
    if origin is list:
        return _list(_compile(args[0]))
    if origin is dict:
        return _dict(_compile(args[0]), _compile(args[1]))
    if origin is Union or origin is types.UnionType:
        rest = [a for a in args if a is not type(None)]
        inner = _compile(rest[0]) if len(rest) == 1 else _union([_compile(a) for a in rest])
        return _nullable(inner) if len(rest) < len(args) else inner
    if origin is Literal:
        return _literal(args)
    raise TypeError(f"unsupported annotation {ann!r}")


def _compile_annotated(base: Any, metadata: tuple):
    fields = [m for m in metadata if isinstance(m, Field)]
    for f in fields:
        if f.default is not REQUIRED or f.default_factory is not None:
            raise TypeError(f"{f!r} inside Annotated: give a default after `=`, not in Annotated")
    tag = next((f.discriminator for f in fields if f.discriminator), None)
    if tag is not None:
        if len(metadata) != 1 or _constraints(fields[0]) != ["discriminator"]:
            raise TypeError(
                f"Annotated[{base!r}, ...]: Field(discriminator=...) cannot be combined with other "
                f"metadata or constraints ({', '.join(map(repr, metadata))})"
            )
        return _tagged(base, tag)
    lengths = [
        (f.min_length, f.max_length) for f in fields if f.min_length is not None or f.max_length is not None
    ]
    if lengths:
        if typing.get_origin(base) is not list:
            raise TypeError(f"min_length/max_length apply to lists, not {base!r}")
        low = max((lo for lo, _ in lengths if lo is not None), default=None)
        high = min((hi for _, hi in lengths if hi is not None), default=None)
        first = _list(_compile(typing.get_args(base)[0]), low, high)
    else:
        first = _compile(base)
    steps = []
    for m in metadata:  # in order: a bound after an AfterValidator checks its result
        if isinstance(m, AfterValidator):
            steps.append(_after(m.func))
        elif isinstance(m, Field):
            steps += [
                _bound(name, getattr(m, name))
                for name in ("gt", "ge", "lt", "le")
                if getattr(m, name) is not None
            ]
        else:
            raise TypeError(f"unsupported metadata {m!r} in Annotated")
    return _chain(first, steps) if steps else first


def _constraints(f: Field) -> list[str]:
    # the names of a Field's arguments other than its default
    return [k for k in Field.__slots__[2:] if getattr(f, k) is not None]


# --- models -----------------------------------------------------------------------------------


def _dump(value: Any, json: bool, unset: bool) -> Any:
    if isinstance(value, Model):
        return value._dump(json, unset)
    if type(value) is list:
        return [_dump(v, json, unset) for v in value]
    if type(value) is dict:
        return {k: _dump(v, json, unset) for k, v in value.items()}
    if type(value) is tuple:
        return [_dump(v, json, unset) for v in value] if json else tuple(_dump(v, json, unset) for v in value)
    return value


class Model:
    """Base of a declarative model: annotated class attributes are its fields.

    ``name: T`` is a required field, ``name: T = value`` one with a default, ``name: T =
    Field(default_factory=f)`` one whose default is ``f()``. Names starting with ``_`` are not
    fields. Methods, properties and constants of the class stay as they are.

    Attributes
    ----------
    model_fields : dict of str to FieldInfo
        The fields, in declaration order (a base class's first).
    model_fields_set : set of str
        (On an instance) the fields the data gave, and those a ``model_copy(update=...)`` or an
        assignment set since.
    """

    __slots__ = ("__dict__", "_fields_set")
    model_fields: dict[str, FieldInfo] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        fields: dict[str, FieldInfo] = {}
        validators: dict[str, _FieldValidator] = {}
        serializer = None
        for base in reversed(cls.__mro__[1:]):
            if issubclass(base, Model):
                fields.update(base.model_fields)
                validators.update(base.__dict__.get("_validators", {}))
                serializer = base.__dict__.get("_serializer", serializer)
        ns = cls.__dict__
        # the class's own annotations: `cls.__annotations__` (not `ns["__annotations__"]`, which
        # Python 3.14 no longer fills, PEP 649/749; on 3.10+ it never returns a base's). No
        # inspect.get_annotations: importing inspect costs ~6 ms, this layer ~1 ms.
        own = cls.__annotations__
        for name, ann in own.items():
            if name.startswith("_") or typing.get_origin(ann) is typing.ClassVar or ann is typing.ClassVar:
                continue
            default = ns.get(name, REQUIRED)
            if isinstance(default, Field):
                constraints = _constraints(default)
                if constraints:
                    # `x: float = Field(1.0, gt=0)` checks as `x: Annotated[float, Field(gt=0)] = 1.0`;
                    # model_fields keeps the annotation as written, as pydantic's does
                    kept = Field(**{k: getattr(default, k) for k in constraints})
                    fields[name] = FieldInfo(ann, default.default, default.default_factory)
                    fields[name]._checked = Annotated[ann, kept]
                    _compile(fields[name]._checked)  # a misplaced constraint fails here, now
                else:
                    fields[name] = FieldInfo(ann, default.default, default.default_factory)
            else:
                fields[name] = FieldInfo(ann, default)
            if name in ns:
                delattr(cls, name)
        for name, value in list(ns.items()):
            if isinstance(value, _FieldValidator):
                validators[name] = value
                delattr(cls, name)
            elif isinstance(value, _Serializer):
                serializer = value.func
                delattr(cls, name)
        for name, v in validators.items():
            unknown = [f for f in v.fields if f not in fields]
            if unknown:
                raise TypeError(
                    f"{cls.__name__}.{name}: field_validator names no field of the model: "
                    f"{', '.join(map(repr, unknown))} (fields: {', '.join(fields) or 'none'})"
                )
        cls.model_fields = fields
        cls._validators = validators
        cls._serializer = serializer
        cls._plan = None  # built on first use: see _build

    @classmethod
    def _build(cls) -> list:
        """Each field's checker and validators, made once (on the first validation).

        Thread-safe without a lock: the plan is built in a local list and published by one
        attribute assignment (atomic), and nothing mutates it afterwards; threads that validate a
        class for the first time at once (the CLI's loader thread, the sweep pool, the output
        writers) at worst each build an equal plan and the last store wins. Keep it so: filling
        ``cls._plan`` in place would let another thread read a half-built plan.
        """
        plan = []
        for name, info in cls.model_fields.items():
            before = [v.func for v in cls._validators.values() if name in v.fields and v.mode == "before"]
            after = [v.func for v in cls._validators.values() if name in v.fields and v.mode == "after"]
            with_info = [f.__code__.co_argcount > 2 for f in before + after]
            plan.append((name, _compile(info._checked), before, after, with_info, info))
        cls._plan = plan
        return plan

    @classmethod
    def _check(cls, data: Any, loc: tuple, errs: _Errors, ctx: Any):
        if isinstance(data, cls):
            return data
        if not isinstance(data, dict):
            return errs.add(
                loc,
                "model_type",
                f"Input should be a valid dictionary or instance of {cls.__name__}",
                data,
                {"class_name": cls.__name__},
            )
        plan = cls._plan or cls._build()
        values: dict[str, Any] = {}
        given: set[str] = set()
        ok = True
        for name, checker, before, after, with_info, info in plan:
            if name not in data:
                if info.default_factory is not None:
                    values[name] = info.default_factory()
                elif info.default is not REQUIRED:
                    values[name] = _fresh(info.default)
                else:
                    errs.add((*loc, name), "missing", "Field required", data)
                    ok = False
                continue
            given.add(name)
            v = raw = data[name]
            floc = (*loc, name)
            k = 0
            for f in before:
                args = (cls, v, ValidationInfo(ctx, name, values)) if with_info[k] else (cls, v)
                k += 1
                v = _call(f, args, raw, floc, errs)
                if v is _FAIL:
                    break
            if v is not _FAIL:
                v = checker(v, floc, errs, ctx)
            if v is not _FAIL:
                for f in after:
                    args = (cls, v, ValidationInfo(ctx, name, values)) if with_info[k] else (cls, v)
                    k += 1
                    v = _call(f, args, raw, floc, errs)
                    if v is _FAIL:
                        break
            if v is _FAIL:
                ok = False
            else:
                values[name] = v
        if len(given) != len(data):
            fields = cls.model_fields
            for key, v in data.items():
                if not isinstance(key, str):
                    errs.add((*loc, key), "invalid_key", "Keys should be strings", key)
                    ok = False
                elif key not in fields:
                    errs.add((*loc, key), "extra_forbidden", "Extra inputs are not permitted", v)
                    ok = False
        if not ok:
            return _FAIL
        obj = cls.__new__(cls)
        object.__setattr__(obj, "__dict__", values)
        object.__setattr__(obj, "_fields_set", given)
        return obj

    @classmethod
    def model_validate(cls, obj: Any, *, context: Any = None, max_errors: int = MAX_ERRORS):
        """Check ``obj`` (a mapping, or an instance of the class, returned as is) into an instance.

        Parameters
        ----------
        obj : dict or Model
            The data, keyed by field name.
        context : object, optional
            Given to validators that take ``info`` (``info.context``).
        max_errors : int
            Stop after this many problems.

        Raises
        ------
        ValidationError
            With every problem found (at most ``max_errors``).
        """
        errs = _Errors(max_errors)
        try:
            result = cls._check(obj, (), errs, context)
        except _Full as full:
            if full.errors is not errs:
                raise
            result = _FAIL
        if result is _FAIL:
            raise ValidationError(cls.__name__, errs.items)
        return result

    def __init__(self, **data: Any):
        checked = type(self).model_validate(data)
        object.__setattr__(self, "__dict__", checked.__dict__)
        object.__setattr__(self, "_fields_set", checked._fields_set)

    @property
    def model_fields_set(self) -> set[str]:
        return self._fields_set

    def _dump(self, json: bool, unset: bool) -> dict:
        d = self.__dict__
        keys = [k for k in d if k in self._fields_set] if unset else d
        data = {k: _dump(d[k], json, unset) for k in keys}
        serializer = type(self)._serializer
        return data if serializer is None else serializer(self, lambda _self: data)

    def model_dump(self, *, mode: Literal["python", "json"] = "python", exclude_unset: bool = False) -> dict:
        """The fields as plain data (nested models as dicts).

        Parameters
        ----------
        mode : {"python", "json"}
            ``json``: JSON types only (tuples as lists).
        exclude_unset : bool
            Only the fields the data gave (:attr:`model_fields_set`), at every level.
        """
        if mode not in ("python", "json"):
            raise ValueError(f"mode must be 'python' or 'json', got {mode!r}")
        return self._dump(mode == "json", exclude_unset)

    def model_copy(self, *, update: dict | None = None, deep: bool = False):
        """A copy (shallow unless ``deep``); ``update``'s values replace fields, unchecked, and its
        keys join :attr:`model_fields_set`."""
        new = type(self).__new__(type(self))
        values, given = dict(self.__dict__), set(self._fields_set)
        if deep:
            import copy

            values = copy.deepcopy(values)
        if update:
            values.update(update)
            given.update(update)
        object.__setattr__(new, "__dict__", values)
        object.__setattr__(new, "_fields_set", given)
        return new

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in self.model_fields:
            raise ValueError(f'"{type(self).__name__}" object has no field "{name}"')
        self.__dict__[name] = value
        self._fields_set.add(name)

    def __eq__(self, other: Any) -> bool:
        if not isinstance(other, Model):
            return NotImplemented
        return type(self) is type(other) and self.__dict__ == other.__dict__

    __hash__ = None  # mutable, like a dict

    def __iter__(self):
        yield from self.__dict__.items()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.__dict__.items())})"

    def __str__(self) -> str:
        return " ".join(f"{k}={v!r}" for k, v in self.__dict__.items())

    def __getstate__(self):
        return (self.__dict__, self._fields_set)

    def __setstate__(self, state) -> None:
        values, given = state
        # copies: copy.copy hands over the original's own dict and set
        object.__setattr__(self, "__dict__", dict(values))
        object.__setattr__(self, "_fields_set", set(given))
