"""``meta.json``: the record of how a render was made, in strict JSON.

Everything that describes a render (scene file, camera intrinsics, exposure, seeds, timings, the
versions of Mitsuba and lenssim) is written next to the images as one JSON object. The file must be
readable by any JSON parser, so the values are first converted by :func:`to_jsonable`, which also
spells out the two cases strict JSON cannot hold: NaN and infinity.
"""

from __future__ import annotations

import dataclasses
import datetime
import enum
import json
import math
from pathlib import Path, PurePath
from typing import Any

import numpy as np

from lenssim.io.atomic import atomic_write_text

__all__ = ["read_meta_json", "to_jsonable", "write_meta_json"]


def _float_to_jsonable(value: float) -> float | str | None:
    if math.isnan(value):
        return None
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def _key_to_str(key: Any, where: str) -> str:
    if isinstance(key, str):
        return key
    if isinstance(key, PurePath):
        return str(key)
    if isinstance(key, bool | int | float | np.integer | np.floating | np.bool_) or key is None:
        # The same spelling as json.dumps uses for non-string keys.
        return json.dumps(to_jsonable(key))
    raise TypeError(f"{where}: dict key {key!r} of type {type(key).__name__} is not JSON-able")


def _to_jsonable(obj: Any, where: str) -> Any:
    # bool before int: bool is a subclass of int and must stay true/false.
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        return _float_to_jsonable(obj)
    if isinstance(obj, np.generic):
        if isinstance(obj, np.complexfloating):
            raise TypeError(f"{where}: complex value {obj!r} is not JSON-able")
        return _to_jsonable(obj.item(), where)
    if isinstance(obj, np.ndarray):
        if np.iscomplexobj(obj):
            raise TypeError(f"{where}: complex array is not JSON-able")
        return _to_jsonable(obj.tolist(), where)
    if isinstance(obj, PurePath):
        return str(obj)
    if isinstance(obj, enum.Enum):
        return _to_jsonable(obj.value, where)
    if isinstance(obj, datetime.datetime | datetime.date | datetime.time):
        return obj.isoformat()
    if isinstance(obj, dict):
        return {
            _key_to_str(key, where): _to_jsonable(value, f"{where}[{key!r}]") for key, value in obj.items()
        }
    if isinstance(obj, list | tuple):
        return [_to_jsonable(item, f"{where}[{i}]") for i, item in enumerate(obj)]
    if isinstance(obj, set | frozenset):
        items = [_to_jsonable(item, f"{where}{{}}") for item in obj]
        try:
            return sorted(items)
        except TypeError:
            return items
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _to_jsonable(dataclasses.asdict(obj), where)
    model_dump = getattr(obj, "model_dump", None)
    if callable(model_dump):
        # Models with ``model_dump`` (the scene schema, lenssim.scene._model): their own JSON view
        # of the fields.
        return _to_jsonable(model_dump(mode="json"), where)
    raise TypeError(f"{where}: value of type {type(obj).__name__} is not JSON-able: {obj!r}")


def to_jsonable(obj: Any) -> Any:
    """Convert ``obj`` recursively into values that strict JSON can hold.

    Parameters
    ----------
    obj
        Any nesting of dicts, lists, tuples, sets, numpy arrays and scalars, paths, enums,
        dataclasses, models with ``model_dump`` (lenssim.scene._model), dates, and Python scalars.

    Returns
    -------
    object
        ``dict`` (with ``str`` keys), ``list``, ``str``, ``int``, ``float``, ``bool`` or ``None``.

    Raises
    ------
    TypeError
        For a value with no JSON meaning (complex numbers, bytes, arbitrary objects); the message
        names where in ``obj`` it sits, e.g. ``meta['camera']['K']``.

    Notes
    -----
    The conversions are:

    ==============================  ==========================================================
    input                           JSON value
    ==============================  ==========================================================
    ``nan`` (float or numpy)        ``null``: "no value", as pandas and JavaScript read it
    ``+inf`` / ``-inf``             the strings ``"inf"`` / ``"-inf"`` (``float("inf")`` reads
                                    them back)
    numpy scalar / array            Python scalar / nested lists (``ndarray.tolist``)
    tuple, list                     list; a set becomes a sorted list when its items sort
    ``pathlib`` path                ``str(path)``
    ``enum.Enum``                   its ``value``
    dataclass, scene model          dict of its fields (``model_dump(mode="json")``)
    date, time, datetime            ISO 8601 string
    non-string dict key             spelled as ``json.dumps`` spells it (``1`` → ``"1"``)
    ==============================  ==========================================================

    The conversion is one way: :func:`read_meta_json` returns ``None`` where a NaN was written and
    ``"inf"`` where an infinity was.

    Examples
    --------
    >>> import numpy as np
    >>> to_jsonable({"K": np.eye(2), "pitch_um": np.float32(3.5), "z_m": (float("inf"), np.nan)})
    {'K': [[1.0, 0.0], [0.0, 1.0]], 'pitch_um': 3.5, 'z_m': ['inf', None]}
    """
    return _to_jsonable(obj, "meta")


def write_meta_json(path: str | Path, meta: dict) -> None:
    """Write ``meta`` as pretty, strict JSON, atomically.

    Parameters
    ----------
    path
        Destination, conventionally ``<output>/meta.json``.
    meta
        The record; converted with :func:`to_jsonable`. Key order is kept as given.

    Notes
    -----
    The file is UTF-8 (non-ASCII such as ``µm`` is written as is), indented by 2 spaces, keys in
    insertion order, and ends with a newline. It is written with
    :func:`lenssim.io.atomic.atomic_write_text`, so a reader never sees half a file.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_meta_json(Path(tmp) / "meta.json", {"spp": 64, "fov_deg": 40.0})
    ...     print((Path(tmp) / "meta.json").read_text(), end="")
    {
      "spp": 64,
      "fov_deg": 40.0
    }
    """
    if not isinstance(meta, dict):
        raise TypeError(f"meta must be a dict, not {type(meta).__name__}")
    text = json.dumps(to_jsonable(meta), indent=2, sort_keys=False, ensure_ascii=False, allow_nan=False)
    atomic_write_text(path, text + "\n")


def read_meta_json(path: str | Path) -> dict:
    """Read a ``meta.json`` written by :func:`write_meta_json`.

    Parameters
    ----------
    path
        The JSON file.

    Returns
    -------
    dict
        The decoded object, keys in file order. NaNs come back as ``None`` and infinities as the
        strings ``"inf"``/``"-inf"`` (see :func:`to_jsonable`).

    Raises
    ------
    ValueError
        If the file does not hold a JSON object (the message names the file).
    """
    path = Path(path)
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        where = f"{path}:{error.lineno}:{error.colno}"
        raise ValueError(f"{where}: invalid JSON: {error.msg}") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: expected a JSON object, found {type(meta).__name__}")
    return meta
