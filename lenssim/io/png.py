"""8-bit sRGB previews of linear renders.

A preview is for looking at, not for measuring (the EXR is the data): the linear image is scaled
by one exposure factor, clipped, and sRGB-encoded. The factor follows one documented rule,
:func:`preview_scale`, and is written into the PNG so that a figure can say how it was exposed.
"""

from __future__ import annotations

import io
import math
import zlib
from pathlib import Path

import numpy as np

from lenssim.io.atomic import atomic_write_bytes

__all__ = [
    "EXPOSURE_RULE",
    "EXPOSURE_RULE_KEY",
    "EXPOSURE_SCALE_KEY",
    "LUMINANCE_WEIGHTS",
    "percentile_linear",
    "preview_scale",
    "mosaic_to_srgb8",
    "to_srgb8",
    "encode_png",
    "write_mosaic_png",
    "write_png",
    "write_png_pixels",
]

#: Rec. 709 / sRGB luminance weights of linear R, G, B (ITU-R BT.709-6, item 3.3).
LUMINANCE_WEIGHTS = (0.2126, 0.7152, 0.0722)

#: PNG text chunk keys written by :func:`write_png`.
EXPOSURE_SCALE_KEY = "lenssim:exposure_scale"
EXPOSURE_RULE_KEY = "lenssim:exposure_rule"

#: zlib level and strategy of every PNG lenssim writes. Measured on the 768×512 previews of
#: scenes/sensor_noise.yaml (benchmarks/bench_startup.py, docs/sweeps.md): level 1 encodes 3-5×
#: faster than Pillow's default 6 and gives files as small on rendered (noisy) images; zlib's
#: run-length strategy (Z_RLE: matches of distance 1 only) is faster again, 45 → 28 ms for the
#: processed image and 24 → 20 ms for the raw mosaic, and gives smaller files (1.025 → 1.017 MB,
#: 518 → 494 kB): rendered rows, once PNG-filtered, have few longer repeats to find.
PNG_COMPRESS_LEVEL = 1
PNG_COMPRESS_TYPE = zlib.Z_RLE

#: :func:`encode_png` stores the pixels without compression (deflate's "stored" blocks, zlib
#: level 0) where a probe of its rows keeps more than this fraction of their bytes under
#: :data:`PNG_COMPRESS_LEVEL`: zlib's Huffman coding costs about 9 ns a byte here whatever it
#: saves, and the processed sensor_noise preview saved 13 % (1.180 → 1.027 MB) for 12 ms, more
#: than a fifth of the pipeline's output budget (docs/outputs.md); the raw mosaic (0.42) and a
#: smooth render's preview still compress.
PNG_STORE_ABOVE = 0.8
_PROBE_ROWS = 32  # rows, spread over the image, that the probe compresses

#: Images whose values are all whole numbers in [0, LUT_MAX_VALUE] (a raw mosaic in DN) are
#: encoded through a table of their possible values (:func:`to_srgb8`): the same arithmetic on
#: the same float64 numbers, once per value instead of once per pixel.
LUT_MAX_VALUE = 2**16 - 1

EXPOSURE_RULE = (
    "scale = 1 / P{percentile:g}(Y) over finite pixels, Y = 0.2126 R + 0.7152 G + 0.0722 B "
    "(max(Y) if that percentile <= 0, 1 if max(Y) <= 0)"
)


def _check_rgb(rgb: np.ndarray) -> np.ndarray:
    image = np.asarray(rgb, dtype=np.float64)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"rgb must have shape (H, W, 3), got {image.shape}")
    return image


def preview_scale(rgb: np.ndarray, percentile: float = 99.0) -> float:
    """Exposure factor that maps the ``percentile``-th luminance percentile to white.

    Parameters
    ----------
    rgb
        Linear image, shape ``(H, W, 3)``.
    percentile
        Percentile of the luminance (0–100) that becomes display white; 99 lets the brightest
        1 % of pixels (highlights, light sources) clip.

    Returns
    -------
    float
        The factor to multiply the linear image by.

    Notes
    -----
    With the per-pixel luminance :math:`Y = 0.2126 R + 0.7152 G + 0.0722 B` (BT.709 weights) over
    the pixels where :math:`Y` is finite,

    .. math:: s = 1 / P_p(Y),

    where :math:`P_p` is the ``p``-th percentile (numpy's linear interpolation). If
    :math:`P_p(Y) \\le 0` (a mostly black image) the maximum is used instead, and if that is also
    :math:`\\le 0`, or no pixel is finite, :math:`s = 1`.

    Examples
    --------
    >>> import numpy as np
    >>> preview_scale(np.full((4, 4, 3), 0.25))
    4.0
    >>> preview_scale(np.zeros((4, 4, 3)))
    1.0
    """
    if not 0.0 <= percentile <= 100.0:
        raise ValueError(f"percentile must lie in [0, 100], got {percentile}")
    image = _check_rgb(rgb)
    return _scale_of_luminance(image @ np.asarray(LUMINANCE_WEIGHTS), percentile)


def _scale_of_luminance(luminance: np.ndarray, percentile: float) -> float:
    """:func:`preview_scale` from the pixels' luminance (any shape), an array of the caller's
    own that this reorders (the percentile partitions it in place instead of in a copy)."""
    finite = np.isfinite(luminance)
    if not finite.all():  # the copy costs more than the percentile itself: only where needed
        luminance = luminance[finite]
    if luminance.size == 0:
        return 1.0
    reference = percentile_linear(luminance, percentile)
    if reference <= 0.0:
        reference = float(luminance.max())
    if reference <= 0.0:
        return 1.0
    return 1.0 / reference


def percentile_linear(values: np.ndarray, percentile: float) -> float:
    r"""``float(np.percentile(values, percentile, overwrite_input=True))``, bit for bit, without
    the module numpy's percentile imports on its first call (numpy.ma, 7-12 ms of a small render).

    Parameters
    ----------
    values
        Finite numbers, any shape; reordered in place where they are a C-contiguous float64 array
        (as ``overwrite_input=True`` would).
    percentile
        In [0, 100].

    Returns
    -------
    float
        numpy's default ('linear', Hyndman & Fan's method 7) percentile.

    Notes
    -----
    numpy's own steps for a float64 array and a Python ``float`` or ``int`` percentile
    (numpy/lib/_function_base_impl.py, ``_quantile``): the virtual index
    :math:`v = (n - 1)\,p/100`, its neighbours :math:`i = \lfloor v \rfloor` and :math:`i + 1`
    (both the last element where :math:`v \ge n - 1`, both the first where :math:`v < 0`), a
    partition at the same sorted, de-duplicated indices ``[-1, 0, i, i + 1]``, and with
    :math:`\gamma = v - i` (the index ``-1`` included), :math:`d = b - a`, the value
    :math:`a + d\gamma`, or :math:`b - d(1 - \gamma)` where :math:`\gamma \ge 0.5`.
    Anything else (another dtype, a numpy scalar percentile) goes to ``np.percentile`` itself.
    ``tests/io/test_png_percentile.py`` compares the two on many arrays.
    """
    arr = values.ravel() if isinstance(values, np.ndarray) else None
    if (
        arr is None
        or arr.dtype != np.float64
        or type(percentile) not in (int, float)
        or arr.size == 0
        or not arr.flags.c_contiguous
    ):
        return float(np.percentile(values, percentile, overwrite_input=True))
    n = arr.size
    virtual = (n - 1) * (percentile / 100)
    if virtual >= n - 1:
        below = above = -1
    elif virtual < 0:
        below = above = 0
    else:
        below = math.floor(virtual)
        above = below + 1
    arr.partition(np.array(sorted({0, -1, below, above}), dtype=np.intp))
    a, b = arr[below], arr[above]
    gamma = float(virtual - below)
    diff = b - a
    if gamma >= 0.5:
        return float(b - diff * (1 - gamma))
    return float(a + diff * gamma)


def to_srgb8(rgb: np.ndarray, scale: float | None = None) -> np.ndarray:
    """Encode a linear image as 8-bit sRGB.

    Parameters
    ----------
    rgb
        Linear image, shape ``(H, W, 3)``.
    scale
        Exposure factor applied before clipping; ``None`` uses :func:`preview_scale`.

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``(H, W, 3)``.

    Notes
    -----
    Per channel, :math:`x = \\mathrm{clip}(s \\cdot v, 0, 1)` is encoded with the sRGB transfer
    function (IEC 61966-2-1, :func:`srgb_encode`, equal to colour-science's
    ``colour.cctf_encoding(x, function="sRGB")`` to 1e-12, which ``tests/io/test_png.py`` checks)

    .. math:: V = 12.92\\,x \\quad (x \\le 0.0031308), \\qquad
              V = 1.055\\,x^{1/2.4} - 0.055 \\quad \\text{otherwise},

    and stored as :math:`\\mathrm{round}(255\\,V)`. Non-finite values are mapped before
    clipping: NaN and :math:`-\\infty` to 0, :math:`+\\infty` to 1.

    Examples
    --------
    >>> import numpy as np
    >>> to_srgb8(np.array([[[0.0, 0.18, 0.5]]]), scale=1.0)
    array([[[  0, 118, 188]]], dtype=uint8)
    """
    image = _check_rgb(rgb)
    if scale is None:
        scale = preview_scale(image)
    # Each pixel's code is a function of its value alone: a whole-number image encodes every
    # possible value once (bit-identical, tests/io/test_png_fast_path.py) and looks pixels up.
    return _codes(image, float(scale))


def _encode_srgb8(image: np.ndarray, scale: float) -> np.ndarray:
    exposed = np.nan_to_num(image * scale, nan=0.0, posinf=1.0, neginf=0.0)
    encoded = srgb_encode(np.clip(exposed, 0.0, 1.0))
    return np.round(255.0 * encoded).astype(np.uint8)


def _whole_number_levels(image: np.ndarray) -> int | None:
    """``max + 1`` when every value is a whole number in [0, LUT_MAX_VALUE] and the image is
    larger than that table would be; else None. A rendered image fails on its first pixels."""
    flat = image.reshape(-1)
    head = flat[:256]
    if flat.size < 4096 or not np.array_equal(head, np.floor(head)):
        return None
    top = float(flat.max()) if np.all(np.isfinite(head)) else np.inf
    if not (np.isfinite(top) and 0.0 <= float(flat.min()) and top <= LUT_MAX_VALUE):
        return None
    if 4 * (int(top) + 1) > flat.size or not np.array_equal(flat, np.floor(flat)):
        return None
    return int(top) + 1


def _codes(values: np.ndarray, scale: float) -> np.ndarray:
    """:func:`to_srgb8`'s per-value encoding of an array of any shape (a table where it may)."""
    levels = _whole_number_levels(values)
    if levels is not None:
        table = _encode_srgb8(np.arange(levels, dtype=np.float64), scale)
        return table[values.astype(np.intp)]
    return _encode_srgb8(values, scale)


def _colour_image(values: np.ndarray, tile: np.ndarray) -> np.ndarray:
    colour = np.zeros((*values.shape, 3), dtype=values.dtype)
    for i in range(2):
        for j in range(2):
            colour[i::2, j::2, tile[i, j]] = values[i::2, j::2]
    return colour


def mosaic_to_srgb8(
    mosaic: np.ndarray, channels: np.ndarray, scale: float | None = None, *, percentile: float = 99.0
) -> tuple[np.ndarray, float]:
    """The 8-bit sRGB preview of a mosaic shown in its filter colours, and its exposure factor.

    Parameters
    ----------
    mosaic
        H×W linear values, one per site (a raw mosaic, black level subtracted).
    channels
        2×2 channel indices (0 R, 1 G, 2 B) of the top-left 2×2 block, repeated over the image
        (:func:`lenssim.pipeline.cfa.pattern_channels`).
    scale
        Exposure factor; ``None`` applies :func:`preview_scale` with ``percentile``.

    Returns
    -------
    pixels : numpy.ndarray
        ``uint8``, H×W×3.
    scale : float
        The exposure factor used.

    Notes
    -----
    The same pixels and factor as :func:`to_srgb8` and :func:`preview_scale` of the H×W×3 colour
    image that holds each site's value in its own channel and 0 in the other two (what
    :func:`lenssim.pipeline.cfa.cfa_colour_image` gives), bit for bit
    (``tests/io/test_png_fast_path.py``), computed on the H×W values: a pixel's luminance is
    its value times its channel's weight (the two zeros add nothing, exactly), and the two dark
    channels encode to 0. 768×512: 21 → 6 ms with the exposure. A mosaic holding NaN or
    infinities is encoded through the colour image itself.

    Examples
    --------
    >>> pixels, scale = mosaic_to_srgb8(np.array([[1.0, 2.0], [2.0, 4.0]]), np.array([[0, 1], [1, 2]]), 0.25)
    >>> pixels[1, 1].tolist(), pixels[0, 1].tolist(), scale
    ([0, 0, 255], [0, 188, 0], 0.25)
    """
    values = np.asarray(mosaic, dtype=np.float64)
    tile = np.asarray(channels)
    if values.ndim != 2 or 0 in values.shape:
        raise ValueError(f"mosaic must have shape (H, W) with H, W >= 1, got {values.shape}")
    if tile.shape != (2, 2) or not np.isin(tile, (0, 1, 2)).all():
        raise ValueError(f"channels must be 2×2 channel indices 0, 1, 2, got {tile.tolist()}")
    if not (np.isfinite(values.min()) and np.isfinite(values.max())):
        colour = _colour_image(values, tile)
        scale = preview_scale(colour, percentile) if scale is None else float(scale)
        return to_srgb8(colour, scale), scale
    if scale is None:
        if not 0.0 <= percentile <= 100.0:
            raise ValueError(f"percentile must lie in [0, 100], got {percentile}")
        h, w = values.shape
        weights = np.tile(np.asarray(LUMINANCE_WEIGHTS)[tile], ((h + 1) // 2, (w + 1) // 2))[:h, :w]
        scale = _scale_of_luminance(values * weights, percentile)
    scale = float(scale)
    return _colour_image(_codes(values, scale), tile), scale


def srgb_encode(x: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1:1999), linear [0, 1] → encoded [0, 1].

    Notes
    -----
    The same function as colour-science's ``colour.cctf_encoding(x, function="sRGB")``
    (``colour.models.eotf_inverse_sRGB``), which is the oracle in ``tests/io/test_png.py``. It is
    written out here because importing colour-science costs 1.3 s (it imports matplotlib through
    ``colour.plotting``), which was most of ``lenssim render``'s overhead over a bare Mitsuba script.

    Examples
    --------
    >>> float(srgb_encode(np.array(0.18)).round(6))
    0.461356
    """
    x = np.asarray(x, dtype=float)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0031308), 1 / 2.4) - 0.055)


def write_png(
    path: str | Path,
    rgb: np.ndarray,
    scale: float | None = None,
    *,
    percentile: float = 99.0,
    rule: str | None = None,
) -> float:
    """Write an 8-bit sRGB preview PNG of a linear image, atomically.

    Parameters
    ----------
    path
        Destination ``.png`` file. Missing parent directories are created.
    rgb
        Linear image, shape ``(H, W, 3)``.
    scale
        Exposure factor; ``None`` applies :func:`preview_scale` with ``percentile``.
    percentile
        Luminance percentile for the automatic exposure (ignored when ``scale`` is given).
    rule
        The rule recorded with a given ``scale`` (default ``"explicit"``): a caller that already
        applied the automatic rule passes its scale and :data:`EXPOSURE_RULE` instead of having it
        computed twice.

    Returns
    -------
    float
        The exposure factor used.

    Notes
    -----
    The pixels are :func:`to_srgb8` of the image. The PNG carries two text chunks:
    ``lenssim:exposure_scale`` (the factor, ``repr`` of the float, so it reads back exactly) and
    ``lenssim:exposure_rule`` (the rule of :data:`EXPOSURE_RULE`, or ``"explicit"``). The file is
    encoded in memory and written with :func:`lenssim.io.atomic.atomic_write_bytes`.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from PIL import Image
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     used = write_png(Path(tmp) / "p.png", np.full((2, 2, 3), 0.5))
    ...     with Image.open(Path(tmp) / "p.png") as png:
    ...         print(used, png.text["lenssim:exposure_scale"], png.getpixel((0, 0)))
    2.0 2.0 (255, 255, 255)
    """
    image = _check_rgb(rgb)
    if scale is None:
        scale = preview_scale(image, percentile)
        rule = EXPOSURE_RULE.format(percentile=percentile)
    elif rule is None:
        rule = "explicit"
    scale = float(scale)
    pixels = to_srgb8(image, scale)
    write_png_pixels(path, pixels, {EXPOSURE_SCALE_KEY: repr(scale), EXPOSURE_RULE_KEY: rule})
    return scale


def write_mosaic_png(
    path: str | Path,
    mosaic: np.ndarray,
    channels: np.ndarray,
    *,
    percentile: float = 99.0,
    level: int | None = None,
) -> float:
    """Write the preview of a mosaic in its filter colours, atomically: :func:`write_png` of the
    colour image (the same pixels and text, bit for bit) through :func:`mosaic_to_srgb8`;
    ``level`` as for :func:`encode_png`.

    Returns
    -------
    float
        The exposure factor used (:func:`preview_scale` with ``percentile``).
    """
    pixels, scale = mosaic_to_srgb8(mosaic, channels, percentile=percentile)
    rule = EXPOSURE_RULE.format(percentile=percentile)
    write_png_pixels(path, pixels, {EXPOSURE_SCALE_KEY: repr(scale), EXPOSURE_RULE_KEY: rule}, level=level)
    return scale


def write_png_pixels(
    path: str | Path, pixels: np.ndarray, text: dict[str, str] | None = None, *, level: int | None = None
) -> None:
    """Write already-encoded 8-bit pixels (H×W×3 or H×W uint8) as a PNG, atomically.

    RGB and grey images are encoded by :func:`encode_png` (no Pillow import: a small render pays
    for it otherwise), with its ``level``; any other layout goes through Pillow.
    """
    array = np.asarray(pixels, dtype=np.uint8)
    if array.ndim == 2 or (array.ndim == 3 and array.shape[2] == 3):
        atomic_write_bytes(path, encode_png(array, text, level=level))
        return
    from PIL import Image, PngImagePlugin  # here: lenssim info and the loader never pay for Pillow

    info = PngImagePlugin.PngInfo()
    for key, value in (text or {}).items():
        info.add_text(key, value)
    buffer = io.BytesIO()
    Image.fromarray(array).save(
        buffer, format="PNG", pnginfo=info, compress_level=PNG_COMPRESS_LEVEL, compress_type=PNG_COMPRESS_TYPE
    )
    atomic_write_bytes(path, buffer.getvalue())


#: PNG row filters tried by :func:`encode_png` (ISO/IEC 15948, section 9.2): None, Sub, Up.
PNG_FILTERS = (0, 1, 2)


def _filtered(rows: np.ndarray, kind: int, bpp: int) -> np.ndarray:
    """The rows (H × W·bpp uint8) under one PNG filter, modulo 256."""
    if kind == 0:
        return rows
    out = rows.copy()
    if kind == 1:  # Sub: the byte bpp to the left
        out[:, bpp:] -= rows[:, :-bpp]
    else:  # Up: the byte above (the first row has none above)
        out[1:] -= rows[:-1]
    return out


def _filter_cost(residual: np.ndarray) -> int:
    # libpng's heuristic: the sum of the residuals read as signed bytes, in magnitude.
    return int(np.abs(residual.view(np.int8).astype(np.int16)).sum())


def _level(rows: np.ndarray, kind: int, bpp: int) -> int:
    """zlib level for the image's rows under filter ``kind``: 0 (stored) where a probe of
    :data:`_PROBE_ROWS` rows spread evenly over the image, filtered as the image will be, keeps
    more than :data:`PNG_STORE_ABOVE` of its bytes, else :data:`PNG_COMPRESS_LEVEL`. Images under
    4 × :data:`_PROBE_ROWS` rows are always compressed (the probe would be most of them)."""
    height = rows.shape[0]
    if height < 4 * _PROBE_ROWS:
        return PNG_COMPRESS_LEVEL
    # Spread, not one block: a render may be smooth at the top and noisy in the middle, and
    # PNG_COMPRESS_TYPE (run lengths) finds its matches within a row anyway.
    picked = np.linspace(1, height - 1, _PROBE_ROWS).astype(np.intp)
    block = np.empty((_PROBE_ROWS, 1 + rows.shape[1]), dtype=np.uint8)
    block[:, 0] = kind
    if kind == 2:  # Up: each picked row less the row above it
        block[:, 1:] = rows[picked] - rows[picked - 1]
    else:
        block[:, 1:] = _filtered(rows[picked], kind, bpp)
    probe = zlib.compressobj(PNG_COMPRESS_LEVEL, zlib.DEFLATED, 15, 8, PNG_COMPRESS_TYPE)
    size = len(probe.compress(block)) + len(probe.flush())
    return 0 if size > PNG_STORE_ABOVE * block.size else PNG_COMPRESS_LEVEL


def encode_png(pixels: np.ndarray, text: dict[str, str] | None = None, *, level: int | None = None) -> bytes:
    """An 8-bit RGB (H×W×3) or grey (H×W) image as PNG bytes.

    Parameters
    ----------
    pixels
        ``uint8`` array of shape ``(H, W, 3)`` or ``(H, W)``.
    text
        Text chunks: ``tEXt`` where key and value are Latin-1, else ``iTXt`` (UTF-8), as Pillow's
        ``PngInfo.add_text`` writes them, so that ``PIL.Image.open(...).text`` reads them back.
    level
        zlib level 0-9 (0: stored, no compression, and the filter None); ``None``: the rule
        below.

    Returns
    -------
    bytes
        The file: signature, ``IHDR``, the text chunks, one ``IDAT``, ``IEND``.

    Notes
    -----
    One row filter for the whole image, the one of :data:`PNG_FILTERS` with the smallest sum of
    signed residuals over every fourth row (libpng's heuristic, per image instead of per row), then
    zlib at :data:`PNG_COMPRESS_LEVEL` with :data:`PNG_COMPRESS_TYPE`, or stored (level 0) where
    a probe of 32 rows spread over the image keeps more than :data:`PNG_STORE_ABOVE` of their
    bytes. Measured on the 768×512 previews of scenes/sensor_noise.yaml against Pillow (adaptive
    filters per row, same zlib settings), compressed: the processed image 14 ms / 1.027 MB against
    28 ms / 1.017 MB, the raw mosaic 11 ms / 495 kB against 20 ms / 494 kB (docs/outputs.md).

    Examples
    --------
    >>> import io
    >>> from PIL import Image
    >>> data = encode_png(np.array([[[255, 0, 0], [0, 0, 255]]], dtype=np.uint8), {"k": "v"})
    >>> im = Image.open(io.BytesIO(data))
    >>> im.size, im.mode, im.getpixel((1, 0)), im.text["k"]
    ((2, 1), 'RGB', (0, 0, 255), 'v')
    """
    array = np.ascontiguousarray(pixels, dtype=np.uint8)
    if array.ndim == 2:
        colour_type, bpp = 0, 1
    elif array.ndim == 3 and array.shape[2] == 3:
        colour_type, bpp = 2, 3
    else:
        raise ValueError(f"pixels must have shape (H, W, 3) or (H, W), got {array.shape}")
    height, width = array.shape[:2]
    if height < 1 or width < 1 or height >= 2**31 or width >= 2**31:
        raise ValueError(f"pixels must have 1 <= H, W < 2**31, got {array.shape}")
    if level is not None and (isinstance(level, bool) or level not in range(10)):
        raise ValueError(f"level must be a zlib level 0-9 or None, got {level!r}")
    rows = array.reshape(height, width * bpp)
    kind = 0
    if level != 0:
        # The cost of each filter on the same rows (every fourth; each with its own row above).
        step = 4 if height >= 8 else 1
        sample = rows[step::step] if height > 1 else rows
        above = rows[step - 1 : -1 : step] if height > 1 else np.zeros_like(rows)
        costs = [
            _filter_cost(sample),
            _filter_cost(_filtered(sample, 1, bpp)),
            _filter_cost(sample - above),
        ]
        kind = PNG_FILTERS[int(np.argmin(costs))]
        if level is None:
            level = _level(rows, kind, bpp)
            if level == 0:
                kind = 0  # stored: every filter gives the same size, and None costs nothing
    data = np.empty((height, 1 + width * bpp), dtype=np.uint8)
    data[:, 0] = kind
    data[:, 1:] = _filtered(rows, kind, bpp)
    deflate = zlib.compressobj(level, zlib.DEFLATED, 15, 8, PNG_COMPRESS_TYPE)
    idat = deflate.compress(data) + deflate.flush()

    def chunk(kind_: bytes, body: bytes) -> list[bytes]:
        # Pieces, joined once at the end: a megabyte IDAT is copied once, not three times.
        crc = zlib.crc32(body, zlib.crc32(kind_))
        return [len(body).to_bytes(4, "big"), kind_, body, crc.to_bytes(4, "big")]

    ihdr = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([8, colour_type, 0, 0, 0])
    parts = [b"\x89PNG\r\n\x1a\n", *chunk(b"IHDR", ihdr)]
    for key, value in (text or {}).items():
        name = key.encode("latin-1", "strict")
        try:
            parts += chunk(b"tEXt", name + b"\0" + value.encode("latin-1", "strict"))
        except UnicodeError:
            parts += chunk(b"iTXt", name + b"\0\0\0\0\0" + value.encode("utf-8", "strict"))
    parts += [*chunk(b"IDAT", idat), *chunk(b"IEND", b"")]
    return b"".join(parts)
