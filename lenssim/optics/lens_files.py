"""Lens files: Zemax ``.zmx``, pbrt ``.dat`` and lenssim's ``.yaml``, read into a ``LensPrescription``.

Every problem is a ``LensError`` carrying the file and its 1-based line (docs/contributing.md: bad
input reads ``FILE:LINE: key: what was wrong``). Pure numpy and PyYAML.

- **Zemax sequential** (``.zmx``, the text format of OpticStudio's lens files; UTF-8 or UTF-16 with
  its byte-order mark): ``SURF n`` blocks with ``TYPE STANDARD`` or ``TYPE EVENASPH``, ``CURV c``
  (1/mm; the radius is 1/c, 0 is flat), ``DISZ t`` (``INFINITY`` on the object surface), ``GLAS
  NAME ...`` (the name only; the catalogue comes from lenssim's search order), ``DIAM sd`` (Zemax's
  "semi-diameter" despite the name), ``CONI k``, ``PARM i a`` (EVENASPH: PARM 1 is the r² term,
  PARM 2 the r⁴ term A4, PARM 3 A6, …), ``STOP``, ``PZUP`` pickups of DIAM (``PZUP from scale
  offset`` solves the semi-diameter to another surface's), ``UNIT MM``. Surface 0 (the object) and
  the image surface are dropped; the DISZ of the last lens surface is kept as
  ``image_distance_mm``.
- **pbrt** (``.dat``, pbrt-v3/v4 ``RealisticCamera``): one surface per row, ``radius thickness n
  aperture_diameter`` in mm, ``#`` comments; n is the index *after* the surface (0 or 1: air), the
  row with radius 0 is the aperture stop; radii in the same sign convention as Zemax (pbrt's rows
  run object side first). The last row's thickness is the designed distance to the film.
- **lenssim** (``.yaml``): ``{name, source, surfaces: [...]}`` with the scene's inline surface
  dictionaries (``radius_mm``, ``thickness_mm``, ``semi_diameter_mm``, ``material``, ``conic``,
  ``aspheric``, ``stop``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from lenssim.optics.glass import material
from lenssim.optics.prescription import LensError, LensPrescription, Surface

__all__ = [
    "LENS_DIR",
    "LENS_SUFFIXES",
    "load_lens",
    "read_lens_file",
    "shipped_lenses",
    "surfaces_from_dicts",
]

#: Where the lenses shipped with lenssim live (package data); a bare name resolves here.
LENS_DIR = Path(__file__).resolve().parents[1] / "lenses"

#: The lens file formats, by suffix.
LENS_SUFFIXES = (".zmx", ".dat", ".yaml", ".yml")

SURFACE_KEYS = ("radius_mm", "thickness_mm", "semi_diameter_mm", "material", "conic", "aspheric", "stop")


def shipped_lenses() -> dict[str, Path]:
    """Name (file stem) → file of every lens shipped in ``lenssim/lenses/``."""
    return {p.stem: p for p in sorted(LENS_DIR.iterdir()) if p.suffix in LENS_SUFFIXES}


def _resolve(file: str | Path, base_dir: str | Path | None) -> Path:
    path = Path(file).expanduser()
    candidates = [path] if path.is_absolute() else [Path(base_dir or ".") / path]
    if not path.is_absolute() and len(path.parts) == 1:
        shipped = shipped_lenses()
        if path.stem in shipped and (path.suffix == "" or path.suffix == shipped[path.stem].suffix):
            candidates.append(shipped[path.stem])
    for c in candidates:
        if c.is_file():
            return c
    names = ", ".join(shipped_lenses())
    raise LensError(
        f"lens file {str(file)!r} not found (relative to {Path(base_dir or '.').resolve()}); "
        f"shipped lenses: {names}",
        key="file",
    )


def surfaces_from_dicts(
    rows: Any, *, key: str = "surfaces", lines: Sequence[int | None] | None = None, path: Path | None = None
) -> tuple[Surface, ...]:
    """Surfaces from a list of dictionaries (the scene's inline ``surfaces``, or a ``.yaml`` file).

    ``thickness_mm`` is required on every surface but the last (which has none: 0).
    """
    if not isinstance(rows, Sequence) or isinstance(rows, str | bytes) or not rows:
        raise LensError("expected a non-empty list of surfaces", key=key, path=path)
    out = []
    for i, row in enumerate(rows):
        k = f"{key}[{i}]"
        line = lines[i] if lines is not None and i < len(lines) else None
        if not isinstance(row, Mapping):
            raise LensError(f"expected a mapping, got {type(row).__name__}", key=k, line=line, path=path)
        unknown = sorted(set(row) - set(SURFACE_KEYS))
        if unknown:
            raise LensError(
                f"unknown keys {unknown}; expected {', '.join(SURFACE_KEYS)}", key=k, line=line, path=path
            )
        last = i == len(rows) - 1
        for req in ("radius_mm", "semi_diameter_mm") + (() if last else ("thickness_mm",)):
            if req not in row:
                raise LensError("missing", key=f"{k}.{req}", line=line, path=path)
        try:
            mat = material(row.get("material"))
        except LensError as err:
            raise err.with_context(key_prefix=f"{k}.material", line=line, path=path) from None
        stop = row.get("stop", False)
        if not isinstance(stop, bool):
            raise LensError(f"expected true or false, got {stop!r}", key=f"{k}.stop", line=line, path=path)
        try:
            out.append(
                Surface(
                    radius_mm=row["radius_mm"],
                    thickness_mm=row.get("thickness_mm", 0.0) or 0.0,
                    semi_diameter_mm=row["semi_diameter_mm"],
                    material=mat,
                    conic=row.get("conic", 0.0) or 0.0,
                    aspheric=tuple(row.get("aspheric", ()) or ()),
                    stop=stop,
                )
            )
        except LensError as err:
            raise err.with_context(key_prefix=k, line=line, path=path) from None
        except TypeError:
            raise LensError(
                f"expected a list of numbers, got {row.get('aspheric')!r}",
                key=f"{k}.aspheric",
                line=line,
                path=path,
            ) from None
    return tuple(out)


def _prescription(surfaces, *, name, source, image_distance_mm=None, path=None, line=None):
    try:
        return LensPrescription(
            surfaces=surfaces,
            name=name,
            source=source,
            image_distance_mm=image_distance_mm,
            path=None if path is None else str(path),
        )
    except LensError as err:
        raise err.with_context(line=line, path=path) from None


def load_lens(spec: Any, base_dir: str | Path | None = None) -> LensPrescription:
    """See ``lenssim.optics.prescription.load_lens``."""
    if isinstance(spec, LensPrescription):
        return spec
    if isinstance(spec, str | Path):
        return read_lens_file(_resolve(spec, base_dir))
    if not isinstance(spec, Mapping):
        raise LensError(f"expected {{file: ...}}, {{surfaces: [...]}} or a path, got {type(spec).__name__}")
    if "file" in spec and "surfaces" in spec:
        raise LensError("give either file or surfaces, not both", key="surfaces")
    if "file" in spec:
        if not isinstance(spec["file"], str | Path):
            raise LensError(f"expected a path, got {spec['file']!r}", key="file")
        return read_lens_file(_resolve(spec["file"], base_dir))
    if "surfaces" in spec:
        surfaces = surfaces_from_dicts(spec["surfaces"])
        return _prescription(
            surfaces, name=str(spec.get("name", "inline")), source=str(spec.get("source", "inline surfaces"))
        )
    raise LensError("expected a file or a list of surfaces", key="file")


def read_lens_file(path: str | Path) -> LensPrescription:
    """Read a ``.zmx``, ``.dat`` or ``.yaml`` lens file (by its suffix)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in LENS_SUFFIXES:
        raise LensError(
            f"unknown lens file type {suffix!r}; expected one of {', '.join(LENS_SUFFIXES)}", path=path
        )
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise LensError(f"cannot read: {err.strerror}", path=path) from None
    if suffix == ".zmx":
        return read_zmx(raw, path)
    text = _decode(raw, path)
    if suffix == ".dat":
        return read_pbrt_dat(text, path)
    return read_lens_yaml(text, path)


def _decode(raw: bytes, path: Path) -> str:
    """Text of a file: UTF-16 (either byte order) or UTF-8 by its byte-order mark, else UTF-8 or
    Latin-1 (Zemax writes ANSI files too)."""
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return raw.decode("utf-16")
    if raw.startswith(b"\xef\xbb\xbf"):
        return raw[3:].decode("utf-8")
    # UTF-16 without a BOM: every other byte of ASCII text is NUL.
    if len(raw) >= 4 and raw[1:2] == b"\x00" and raw[3:4] == b"\x00":
        return raw.decode("utf-16-le")
    if len(raw) >= 4 and raw[0:1] == b"\x00" and raw[2:3] == b"\x00":
        return raw.decode("utf-16-be")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def read_lens_yaml(text: str, path: Path) -> LensPrescription:
    raise LensError("not implemented yet", path=path)


def read_pbrt_dat(text: str, path: Path) -> LensPrescription:
    raise LensError("not implemented yet", path=path)


def read_zmx(raw: bytes, path: Path) -> LensPrescription:
    raise LensError("not implemented yet", path=path)
