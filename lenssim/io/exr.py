"""Linear RGB images as OpenEXR files, with the render's metadata in the header.

The image is the sensor's linear signal, kept at full float32 precision: three separate ``FLOAT``
channels ``R``, ``G``, ``B``, scanline storage, lossless: ZIP compressed where that pays (else
uncompressed), or as the caller chose (``compression=``; ``docs/outputs.md`` has the measurements).
Scalars, vectors and the intrinsic matrix go into typed header attributes (``lenssim:K`` as an
``m33d``), so that ``exrheader`` or any EXR viewer shows them without lenssim, and :func:`read_exr`
gives them back as Python values.

OpenEXR's Python binding (3.5) picks the attribute type from the Python type, with three traps this
module designs out: a Python ``float`` becomes a 32-bit ``float`` attribute (``0.1`` comes back as
``0.10000000149``), an ``int`` outside 32 bits silently wraps, and a nested list is dropped
without an error. See :func:`write_exr` for the mapping used instead.
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lenssim.io.atomic import atomic_write_bytes
from lenssim.io.meta import to_jsonable

__all__ = ["COMPRESSIONS", "JSON_ATTRIBUTES_KEY", "read_exr", "write_exr"]

#: Header attribute (a ``stringvector``) naming the attributes that hold JSON text, so that
#: :func:`read_exr` decodes exactly those and leaves an ordinary string that happens to look like
#: JSON alone.
JSON_ATTRIBUTES_KEY = "lenssim:json_attributes"

#: Attributes that describe the file layout itself; :func:`write_exr` sets them and refuses them
#: in ``attributes``.
_LAYOUT_ATTRIBUTES = frozenset(
    {
        "channels",
        "chunkCount",
        "compression",
        "dataWindow",
        "displayWindow",
        "lineOrder",
        "name",
        "pixelAspectRatio",
        "screenWindowCenter",
        "screenWindowWidth",
        "tiles",
        "type",
        "version",
        JSON_ATTRIBUTES_KEY,
    }
)

_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1

_CHANNELS = ("R", "G", "B")


def _fits_int32(values: np.ndarray | int) -> bool:
    values = np.asarray(values)
    return bool(np.all(values >= _INT32_MIN) and np.all(values <= _INT32_MAX))


def _json_text(value: Any) -> str:
    return json.dumps(to_jsonable(value), ensure_ascii=False, allow_nan=False)


def _encode_attribute(value: Any) -> tuple[Any, bool]:
    """Return ``(value for OpenEXR.File, stored_as_json)`` for one header attribute value."""
    # bool before int: bool is an int subclass; stored as int 0/1.
    if isinstance(value, bool | np.bool_):
        return int(value), False
    if isinstance(value, int | np.integer):
        if _fits_int32(int(value)):
            return int(value), False
        return _json_text(int(value)), True
    if isinstance(value, float | np.floating):
        # A one-element float64 array is what the binding writes as a 'double' attribute.
        return np.array([float(value)], dtype=np.float64), False
    if isinstance(value, str):
        return value, False
    if isinstance(value, np.ndarray | list | tuple):
        try:
            array = np.asarray(value)
        except ValueError:  # ragged nesting
            return _json_text(value), True
        if array.ndim == 1 and array.size > 0 and array.dtype.kind == "U":
            return [str(item) for item in array.tolist()], False
        if array.dtype.kind in "iuf":
            if array.shape in {(3, 3), (4, 4)}:
                return np.ascontiguousarray(array, dtype=np.float64), False
            if array.shape in {(2,), (3,)}:
                if array.dtype.kind in "iu" and _fits_int32(array):
                    return np.ascontiguousarray(array, dtype=np.int32), False
                return np.ascontiguousarray(array, dtype=np.float64), False
    # dict, None, lists of other shapes, large ints...: JSON text (TypeError if not JSON-able).
    return _json_text(value), True


def _decode_attribute(name: str, value: Any, json_names: set[str]) -> Any:
    """Turn one attribute value from ``OpenEXR.File.header()`` into a Python-native value."""
    import OpenEXR

    if name in json_names and isinstance(value, str):
        return json.loads(value)
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, np.ndarray):
        if value.ndim == 2:
            return np.array(value, dtype=np.float64)
        if value.shape == (1,) and value.dtype.kind == "f":
            return float(value[0])  # a 'double' attribute
        return value.tolist()
    if isinstance(value, list):
        return [item.name if isinstance(item, OpenEXR.Channel) else item for item in value]
    if (
        isinstance(value, tuple)
        and len(value) == 2
        and all(isinstance(corner, np.ndarray) for corner in value)
    ):
        # box2i / box2f: ((x_min, y_min), (x_max, y_max)), inclusive pixel bounds.
        return tuple(tuple(corner.tolist()) for corner in value)
    if isinstance(value, OpenEXR.Compression | OpenEXR.LineOrder | OpenEXR.Storage):
        return value.name
    # Attribute types lenssim never writes (chromaticities, timecode, ...): their text form.
    return str(value)


#: Keep ZIP compression only where the probe's blocks shrink below this fraction of their raw size.
ZIP_WORTH_IT = 0.9
_ZIP_BLOCK_ROWS = 16  # OpenEXR's ZIP compresses blocks of 16 scanlines
_PROBE_BLOCKS = 4  # 16-row blocks, spread over the image, that the probe compresses

#: What ``compression=`` of :func:`write_exr` accepts: "auto" (:func:`_compression`'s probe) or
#: one of OpenEXR's lossless methods by name.
COMPRESSIONS = ("auto", "none", "rle", "zips", "zip", "piz")
_METHODS = {name: f"{name.upper()}_COMPRESSION" for name in COMPRESSIONS[2:]} | {"none": "NO_COMPRESSION"}


def _compression(OpenEXR, channels: dict[str, np.ndarray]):
    """ZIP where it pays, else none (lossless either way).

    A smooth render halves under ZIP (about 50 ns a pixel); sensor noise, a raw mosaic's or a
    noisy irradiance image's, does not compress (ZIP saved 4-5 % of a 768×512 pipeline image's
    4.7 MB in 120 ms, more than the pipeline's own output budget). :data:`_PROBE_BLOCKS` of
    OpenEXR's 16-row blocks, centred at evenly spaced heights, are compressed together to decide:
    spread, not one middle block, as for the PNG probe (``png._level``), since a render may be
    noisy across its middle only, or flat there alone. Each block is 16 of the file's rows (aligned
    as its ZIP blocks are) and a quarter of its width, the quarters in turn. Images under 4 × 16
    rows are always compressed (``benchmarks/bench_sweep.py`` reports the write times).
    """
    height = next(iter(channels.values())).shape[0]
    if height < 4 * _ZIP_BLOCK_ROWS:
        return OpenEXR.ZIP_COMPRESSION
    n_blocks = height // _ZIP_BLOCK_ROWS
    picked = (np.arange(_PROBE_BLOCKS) + 0.5) * n_blocks / _PROBE_BLOCKS
    starts = picked.astype(np.intp) * _ZIP_BLOCK_ROWS
    # Each block a quarter of the width, the quarters in turn (a diagonal): as many pixels as one
    # full-width block, so the probe costs what the middle block's did (zlib's time per byte is
    # what it is on noise), and the columns are spread too.
    width = next(iter(channels.values())).shape[1]
    step = width // _PROBE_BLOCKS if width >= _PROBE_BLOCKS * _ZIP_BLOCK_ROWS else 0
    columns = [slice(i * step, (i + 1) * step) if step else slice(None) for i in range(_PROBE_BLOCKS)]
    block = {
        k: np.concatenate([v[r : r + _ZIP_BLOCK_ROWS, c] for r, c in zip(starts, columns, strict=True)])
        for k, v in channels.items()
    }
    sizes = []
    for c in (OpenEXR.ZIP_COMPRESSION, OpenEXR.NO_COMPRESSION):
        buffer = io.BytesIO()
        OpenEXR.File({"compression": c, "type": OpenEXR.scanlineimage}, block).write(buffer)
        sizes.append(len(buffer.getvalue()))
    return OpenEXR.ZIP_COMPRESSION if sizes[0] < ZIP_WORTH_IT * sizes[1] else OpenEXR.NO_COMPRESSION


def write_exr(
    path: str | Path,
    rgb: np.ndarray,
    attributes: Mapping[str, Any] | None = None,
    *,
    compression: str = "auto",
) -> None:
    """Write a linear RGB image to an OpenEXR file, atomically.

    Parameters
    ----------
    path
        Destination ``.exr`` file. Missing parent directories are created.
    rgb
        Linear image, shape ``(H, W, 3)`` (channels R, G, B) or ``(H, W)`` (one channel Y), any
        real dtype; stored as float32 (values beyond the float32 range become ``±inf``).
    attributes
        Extra header attributes by name, e.g. ``{"lenssim:K": K, "lenssim:pixel_pitch_mm": 0.004}``.
        Names of layout attributes (``channels``, ``compression``, ``dataWindow``, ...) are refused.
    compression
        ``"auto"``: ZIP where four 16-row blocks spread over the image's height shrink below
        :data:`ZIP_WORTH_IT` of their size under ZIP, else none; or one of :data:`COMPRESSIONS` by
        name (all lossless), for a file whose content is known (a raw mosaic's noise).

    Raises
    ------
    ValueError
        If ``rgb`` is not ``(H, W, 3)`` with ``H, W ≥ 1``, an attribute name is reserved, or
        ``compression`` is not one of :data:`COMPRESSIONS`.
    TypeError
        If ``rgb`` is not real-valued, or an attribute value has no EXR or JSON form.

    Notes
    -----
    The EXR attribute type is chosen from the Python value (read back by :func:`read_exr` as):

    - ``float``, numpy floating → ``double`` (``float``);
    - ``int``, numpy integer within int32 → ``int`` (``int``); ``bool`` → ``int`` 0/1;
    - ``str`` → ``string`` (``str``);
    - 3×3 or 4×4 array / nested list of numbers → ``m33d`` / ``m44d`` (float64 ``ndarray``);
    - length-2 or 3 sequence of ints within int32 → ``v2i`` / ``v3i`` (``list`` of ``int``);
    - any other length-2 or 3 sequence of numbers → ``v2d`` / ``v3d`` (``list`` of ``float``);
    - non-empty list of ``str`` → ``stringvector`` (``list`` of ``str``);
    - anything else JSON-able (``dict``, ``None``, lists of other shapes, ints beyond 32 bits)
      → ``string`` holding JSON (the decoded value).

    Double precision is used throughout (rather than OpenEXR's ``float``/``v2f``/``m33f``) so that
    every Python float survives the round trip bit for bit. JSON values are converted with
    :func:`lenssim.io.meta.to_jsonable` (NaN → ``null``, infinity → ``"inf"``); their names are
    listed in the ``lenssim:json_attributes`` header attribute so that only they are decoded.

    The file is encoded in memory and written with :func:`lenssim.io.atomic.atomic_write_bytes`:
    a reader never sees a partial file, even when this is called outside
    :func:`lenssim.io.atomic.atomic_output_dir`.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> K = np.array([[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_exr(Path(tmp) / "a.exr", np.ones((2, 3, 3)), {"lenssim:K": K})
    ...     rgb, header = read_exr(Path(tmp) / "a.exr")
    >>> rgb.shape, rgb.dtype, bool(np.array_equal(header["lenssim:K"], K))
    ((2, 3, 3), dtype('float32'), True)
    """
    image = np.asarray(rgb)
    single = image.ndim == 2  # one channel, "Y" (a raw mosaic)
    if single:
        image = image[:, :, None]
    if (
        image.ndim != 3
        or image.shape[2] not in ((1,) if single else (3,))
        or image.shape[0] < 1
        or image.shape[1] < 1
    ):
        raise ValueError(f"rgb must have shape (H, W, 3) or (H, W) with H, W >= 1, got {np.shape(rgb)}")
    if image.dtype.kind not in "biuf":
        raise TypeError(f"rgb must be real-valued, got dtype {image.dtype}")
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
    import OpenEXR  # here: lenssim info and the loader never pay for it

    # Contiguous native float32 planes: the binding reads the raw buffer and ignores strides. One
    # (C, H, W) block filled channel by channel: 1.5 ms for a 768×512 float64 image where a
    # contiguous copy of each strided channel took 2.8 ms.
    names = ("Y",) if single else _CHANNELS
    planes = np.empty((len(names), *image.shape[:2]), dtype=np.float32)
    for i in range(len(names)):
        planes[i] = image[:, :, i]
    channels = dict(zip(names, planes, strict=True))
    header: dict[str, Any] = {
        "compression": _compression(OpenEXR, channels)
        if compression == "auto"
        else getattr(OpenEXR, _METHODS[compression]),
        "type": OpenEXR.scanlineimage,
    }
    add_attributes(header, attributes)

    buffer = io.BytesIO()
    OpenEXR.File(header, channels).write(buffer)
    atomic_write_bytes(path, buffer.getvalue())


def add_attributes(header: dict[str, Any], attributes: Mapping[str, Any] | None) -> None:
    """Encode lenssim's ``attributes`` into an OpenEXR ``header`` (in place): native EXR values where
    the format has a type, JSON strings otherwise, listed under :data:`JSON_ATTRIBUTES_KEY`."""
    json_names = []
    for name, value in (attributes or {}).items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"attribute names must be non-empty strings, got {name!r}")
        if name in _LAYOUT_ATTRIBUTES:
            raise ValueError(f"attribute {name!r} is set by write_exr and cannot be overridden")
        try:
            header[name], as_json = _encode_attribute(value)
        except TypeError as error:
            raise TypeError(f"attribute {name!r}: {error}") from None
        if as_json:
            json_names.append(name)
    if json_names:
        header[JSON_ATTRIBUTES_KEY] = json_names


def read_exr(path: str | Path) -> tuple[np.ndarray, dict[str, Any]]:
    """Read an RGB OpenEXR file and its header.

    Parameters
    ----------
    path
        The ``.exr`` file (the first part of a multi-part file is read).

    Returns
    -------
    rgb : numpy.ndarray
        float32 array of shape ``(H, W, 3)`` from the ``R``, ``G``, ``B`` channels (``HALF`` and
        ``UINT`` channels are converted to float32), or ``(H, W)`` for a single ``Y`` channel.
    header : dict
        Every header attribute with a Python-native value: numbers, strings, lists; matrices as
        float64 ``ndarray`` (3×3 or 4×4); boxes such as ``dataWindow`` as
        ``((x_min, y_min), (x_max, y_max))``; enums such as ``compression`` by name
        (``"ZIP_COMPRESSION"``); ``channels`` as the list of channel names; attributes stored as
        JSON by :func:`write_exr` decoded. See :func:`write_exr` for the type mapping.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file lacks one of the ``R``, ``G``, ``B`` channels or has subsampled ones.
    """
    import OpenEXR

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no EXR file at {path}")
    # Read through a Python file object: no dependence on how the C++ side decodes the path.
    with path.open("rb") as stream:
        exr = OpenEXR.File(stream, separate_channels=True)
    raw_header = exr.header()
    raw_channels = exr.channels()

    names = ("Y",) if "Y" in raw_channels and "R" not in raw_channels else _CHANNELS
    missing = [name for name in names if name not in raw_channels]
    if missing:
        raise ValueError(f"{path}: missing channel(s) {missing}; found {sorted(raw_channels)}")
    planes = []
    for name in names:
        channel = raw_channels[name]
        if channel.xSampling != 1 or channel.ySampling != 1:
            raise ValueError(f"{path}: channel {name} is subsampled; read_exr does not support it")
        planes.append(np.asarray(channel.pixels, dtype=np.float32))
    rgb = planes[0] if names == ("Y",) else np.stack(planes, axis=-1)

    json_names = set(raw_header.get(JSON_ATTRIBUTES_KEY, []))
    header = {
        name: _decode_attribute(name, value, json_names)
        for name, value in raw_header.items()
        if name != JSON_ATTRIBUTES_KEY
    }
    return rgb, header
