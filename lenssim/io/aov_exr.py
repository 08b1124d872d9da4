"""``aovs.exr``: the depth and normal AOVs of a render (``render.aovs``), named float32 channels.

The channels are described in :mod:`lenssim.rendering.aovs` and ``docs/outputs.md``; the header
carries the same lenssim attributes as ``image.exr`` (the camera's K, pose, units).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lenssim.io.atomic import atomic_write_bytes
from lenssim.io.exr import add_attributes


def write_aovs_exr(
    path: str | Path, channels: Mapping[str, np.ndarray], attributes: Mapping[str, Any] | None = None
) -> None:
    """Write named H×W channels (float32, ZIP) and ``attributes`` to ``path`` atomically.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_aovs_exr(Path(tmp) / "a.exr", {"depth.Z_m": np.full((2, 3), 2.0)})
    ...     out, header = read_aovs_exr(Path(tmp) / "a.exr")
    >>> sorted(out), out["depth.Z_m"].shape, float(out["depth.Z_m"][0, 0])
    (['depth.Z_m'], (2, 3), 2.0)
    """
    import OpenEXR

    planes = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in channels.items()}
    header: dict[str, Any] = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    add_attributes(header, attributes)
    buffer = io.BytesIO()
    OpenEXR.File(header, planes).write(buffer)
    atomic_write_bytes(path, buffer.getvalue())


def read_aovs_exr(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The channels (name → H×W float32) and the raw header of an ``aovs.exr``."""
    import OpenEXR

    with Path(path).open("rb") as stream:
        exr = OpenEXR.File(stream, separate_channels=True)
    chans = {k: np.asarray(c.pixels, dtype=np.float32) for k, c in exr.channels().items()}
    return chans, exr.header()
