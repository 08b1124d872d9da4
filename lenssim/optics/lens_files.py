"""Lens files: Zemax ``.zmx``, pbrt ``.dat`` and lenssim's ``.yaml``, read into a ``LensPrescription``.

Every problem is a ``LensError`` carrying the file and its 1-based line (docs/contributing.md: bad
input reads ``FILE:LINE: key: what was wrong``). Pure numpy and PyYAML.

- **Zemax sequential** (``.zmx``, the text format of OpticStudio's lens files; UTF-8, or UTF-16
  with or without its byte-order mark): ``SURF n`` blocks with ``TYPE STANDARD`` or ``TYPE
  EVENASPH``, ``CURV c`` (1/mm; the radius is 1/c, 0 is flat), ``DISZ t`` (``INFINITY`` on the
  object surface), ``GLAS NAME ...`` (the name, looked up in lenssim's catalogue order; ``___BLANK``
  with n_d, V_d on the record is a model glass; a six-digit code a model glass; ``MIRROR`` is
  refused), ``DIAM sd`` (Zemax's "semi-diameter" despite the name), ``CONI k``, ``PARM i a``
  (EVENASPH: PARM 1 is the r² term, PARM 2 the r⁴ term A4, PARM 3 A6, …), ``STOP``, ``UNIT`` (MM,
  CM, IN, METER: converted to mm). Pickups are resolved from the surfaces they copy: CURV with solve
  type 4 (``CURV c 4 from scale``), DIAM with solve type 2 (``DIAM sd 2 from``) and thickness
  pickups ``PZUP from scale offset``. Other records (wavelengths, fields, tolerances, coatings, FLAP,
  CLAP) are ignored. Surface 0 (the object) and the image surface are dropped (the object distance,
  INFINITY or finite, is the scene's business: lenssim focuses the lens itself); the DISZ of the
  last lens surface is kept as ``image_distance_mm``.
- **pbrt** (``.dat``, pbrt-v3/v4 ``RealisticCamera``): one surface per row, ``radius thickness n
  aperture_diameter`` in mm, ``#`` comments; n is the index *after* the surface (0 or 1: air), the
  row with radius 0 is the aperture stop; radii in the same sign convention as Zemax (pbrt's rows
  run object side first). The last row's thickness is the designed distance to the film.
- **lenssim** (``.yaml``): ``{name, source, surfaces: [...]}`` with the scene's inline surface
  dictionaries (``radius_mm``, ``thickness_mm``, ``semi_diameter_mm``, ``material``, ``conic``,
  ``aspheric``, ``stop``).
"""

from __future__ import annotations

import math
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

    ``thickness_mm`` is required on every surface but the last, which has none (0): the sensor
    distance is solved by focusing. A key given as None (YAML ``~``) counts as not given.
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
            if row.get(req) is None:
                raise LensError("missing", key=f"{k}.{req}", line=line, path=path)
        if last and row.get("thickness_mm") not in (None, 0, 0.0):
            raise LensError(
                "the last surface has no thickness: the sensor distance comes from focusing "
                "(camera.focus_distance_m) or camera.sensor_distance_mm",
                key=f"{k}.thickness_mm",
                line=line,
                path=path,
            )
        try:
            mat = material(row.get("material"))
        except LensError as err:
            raise err.with_context(key_prefix=f"{k}.material", line=line, path=path) from None
        stop = row.get("stop") or False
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
                    aspheric=_coefficients(row.get("aspheric")),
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


def _coefficients(value: Any) -> Any:
    """A YAML list of aspheric coefficients as a tuple (anything else goes to Surface's check)."""
    if value is None:
        return ()
    return tuple(value) if isinstance(value, list | tuple) else value


def _prescription(surfaces, *, name, source, image_distance_mm=None, path=None, line=None, surface_lines=()):
    try:
        return LensPrescription(
            surfaces=surfaces,
            name=name,
            source=source,
            image_distance_mm=image_distance_mm,
            path=None if path is None else str(path),
            surface_lines=tuple(surface_lines),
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
    """lenssim's own lens file: ``name``, ``source`` and ``surfaces`` (the scene's inline list)."""
    import yaml

    try:
        root = yaml.compose(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = None if mark is None else mark.line + 1
        raise LensError(f"not valid YAML: {getattr(err, 'problem', err)}", line=line, path=path) from None
    if root is None or not isinstance(root, yaml.MappingNode):
        raise LensError("expected a mapping with name, source and surfaces", line=1, path=path)
    lines: dict[str, int] = {}
    row_lines: list[int | None] = []
    for knode, vnode in root.value:
        lines[knode.value] = knode.start_mark.line + 1
        if knode.value == "surfaces" and isinstance(vnode, yaml.SequenceNode):
            row_lines = [item.start_mark.line + 1 for item in vnode.value]
    data = yaml.safe_load(text)
    unknown = sorted(set(data) - {"name", "source", "surfaces"})
    if unknown:
        raise LensError(
            f"unknown keys {unknown}; expected name, source, surfaces", line=lines[unknown[0]], path=path
        )
    if "source" not in data or not str(data["source"]).strip():
        raise LensError("missing: say where the prescription comes from", key="source", line=1, path=path)
    surfaces = surfaces_from_dicts(data.get("surfaces"), lines=row_lines, path=path)
    return _prescription(
        surfaces,
        name=str(data.get("name", path.stem)),
        source=str(data["source"]),
        path=path,
        line=lines.get("surfaces"),
        surface_lines=row_lines,
    )


def _comments(text: str, marker: str = "#") -> str:
    out = []
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith(marker):
            out.append(line.lstrip(marker).strip())
    return " ".join(x for x in out if x)


def read_pbrt_dat(text: str, path: Path) -> LensPrescription:
    """pbrt's ``RealisticCamera`` lens file (``radius thickness n aperture_diameter`` per row, mm).

    Notes
    -----
    pbrt-v4 (``cameras.cpp``, ``RealisticCamera::Create``) reads the rows object side first, takes
    the fourth column as a *diameter* (it halves it), treats n = 0 as air (1 is air too) and the
    row with radius 0 as the aperture stop. The thickness of the last row is the distance to the
    film in the lens's design (kept as ``image_distance_mm``).
    """
    rows: list[tuple[int, list[float]]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.split()
        if len(fields) != 4:
            raise LensError(
                f"expected 4 numbers (radius thickness n aperture_diameter), got {len(fields)}",
                line=lineno,
                path=path,
            )
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise LensError(f"expected numbers, got {line!r}", line=lineno, path=path) from None
        rows.append((lineno, values))
    if not rows:
        raise LensError("no surfaces (rows of radius thickness n aperture_diameter)", line=1, path=path)
    surfaces = []
    for i, (lineno, (radius, thickness, n, diameter)) in enumerate(rows):
        last = i == len(rows) - 1
        try:
            mat = None if n in (0.0, 1.0) else material(n)
            surfaces.append(
                Surface(
                    radius_mm=radius,
                    thickness_mm=0.0 if last else thickness,
                    semi_diameter_mm=diameter / 2.0,
                    material=mat,
                    stop=radius == 0.0,
                )
            )
        except LensError as err:
            raise err.with_context(key_prefix=f"surfaces[{i}]", line=lineno, path=path) from None
    stops = [i for i, s in enumerate(surfaces) if s.stop]
    if len(stops) > 1:
        # pbrt's convention takes the flat row as the stop; flats that are glass faces are not stops.
        stops_air = [i for i in stops if _medium_before_is_air(surfaces, i) and surfaces[i].material is None]
        keep = stops_air[:1] if len(stops_air) == 1 else None
        if keep is None:
            raise LensError(
                f"more than one row with radius 0 (rows of surfaces {stops}); pbrt takes one as the stop",
                line=rows[stops[1]][0],
                path=path,
            )
        from dataclasses import replace

        surfaces = [replace(s, stop=(j == keep[0])) for j, s in enumerate(surfaces)]
    return _prescription(
        tuple(surfaces),
        name=path.stem,
        source=_comments(text) or str(path),
        image_distance_mm=rows[-1][1][1] if rows[-1][1][1] > 0.0 else None,
        path=path,
        surface_lines=[lineno for lineno, _ in rows],
    )


def _medium_before_is_air(surfaces: Sequence[Surface], i: int) -> bool:
    return i == 0 or surfaces[i - 1].material is None


#: Terms of Zemax's Even Asphere surface (TYPE EVENASPH): PARM 1 … 8 are the coefficients α₁ … α₈
#: of r², r⁴, …, r¹⁶ (OpticStudio manual, Surface Types: Even Asphere).
ZMX_EVENASPH_TERMS = 8

# Zemax length units (UNIT record) in mm.
_ZMX_UNITS_MM = {"MM": 1.0, "CM": 10.0, "IN": 25.4, "METER": 1000.0, "M": 1000.0}
# Zemax records lenssim reads; the others (wavelengths, fields, tolerances, coatings, ...) are ignored.
_ZMX_UNSUPPORTED_TYPES_HINT = "only sequential STANDARD and EVENASPH surfaces are supported"


class _ZmxSurface:
    def __init__(self, number: int, line: int) -> None:
        self.number = number
        self.line = line
        self.lines: dict[str, int] = {}
        self.type = "STANDARD"
        self.curv = 0.0
        self.curv_pickup: tuple[int, float] | None = None
        self.disz: float | None = None
        self.disz_pickup: tuple[int, float, float] | None = None
        self.glass: str | None = None
        self.glass_nd_vd: tuple[float, float] | None = None
        self.diam: float | None = None
        self.diam_pickup: int | None = None
        self.conic = 0.0
        self.parm: dict[int, float] = {}
        self.parm_lines: dict[int, int] = {}
        self.stop = False
        self.comment = ""


def _num(text: str, lineno: int, path: Path, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise LensError(f"{what}: expected a number, got {text!r}", line=lineno, path=path) from None
    if not math.isfinite(value):
        raise LensError(f"{what}: expected a finite number, got {text!r}", line=lineno, path=path)
    return value


def _surface_number(text: str, lineno: int, path: Path, what: str) -> int:
    """A pickup's source surface: a whole, non-negative number (Zemax writes it as a float)."""
    value = _num(text, lineno, path, what)
    if value < 0 or value != int(value):
        raise LensError(f"{what}: expected a surface number, got {text!r}", line=lineno, path=path)
    return int(value)


def read_zmx(raw: bytes, path: Path) -> LensPrescription:
    """A Zemax sequential lens file (see the module docstring for what is read)."""
    text = _decode(raw, path)
    name = ""
    notes: list[str] = []
    unit = 1.0
    surfs: list[_ZmxSurface] = []
    mode_seq = True
    cur: _ZmxSurface | None = None
    for lineno, raw_line in enumerate(text.splitlines(), start=1):
        line = raw_line.strip()
        if not line:
            continue
        cmd, _, rest = line.partition(" ")
        rest = rest.strip()
        args = rest.split()
        if cmd == "SURF":
            if not args or not args[0].isdigit():
                raise LensError(f"SURF: expected a surface number, got {rest!r}", line=lineno, path=path)
            number = int(args[0])
            if number != len(surfs):
                raise LensError(f"SURF {number}: expected SURF {len(surfs)} next", line=lineno, path=path)
            cur = _ZmxSurface(number, lineno)
            surfs.append(cur)
            continue
        if raw_line[:1] not in (" ", "\t"):
            cur = None  # a top-level record ends the surface block
            if cmd == "NAME":
                name = rest
            elif cmd == "NOTE":
                notes.append(rest.partition(" ")[2] if args and args[0].isdigit() else rest)
            elif cmd == "MODE":
                mode_seq = rest.upper().startswith("SEQ")
            elif cmd == "UNIT":
                key = args[0].upper() if args else ""
                if key not in _ZMX_UNITS_MM:
                    raise LensError(
                        f"UNIT: unknown lens unit {key!r}; expected one of {', '.join(_ZMX_UNITS_MM)}",
                        line=lineno,
                        path=path,
                    )
                unit = _ZMX_UNITS_MM[key]
            continue
        if cur is None:
            continue
        cur.lines.setdefault(cmd, lineno)
        if cmd == "TYPE":
            cur.type = args[0].upper() if args else "STANDARD"
        elif cmd == "STOP":
            cur.stop = True
        elif cmd == "COMM":
            cur.comment = rest
        elif cmd == "CURV":
            cur.curv = _num(args[0] if args else "", lineno, path, "CURV")
            if len(args) >= 4 and args[1] == "4":  # solve type 4: pickup from surface, with a scale
                cur.curv_pickup = (
                    _surface_number(args[2], lineno, path, "CURV pickup surface"),
                    _num(args[3], lineno, path, "CURV pickup scale"),
                )
        elif cmd == "DISZ":
            value = args[0] if args else ""
            cur.disz = float("inf") if value.upper() == "INFINITY" else _num(value, lineno, path, "DISZ")
        elif cmd == "PZUP":  # thickness pickup: from surface, scale, offset
            vals = [_num(a, lineno, path, "PZUP") for a in args[:3]] + [0.0, 1.0, 0.0][len(args[:3]) :]
            if vals[0] < 0 or vals[0] != int(vals[0]):
                raise LensError(f"PZUP: expected a surface number, got {args[0]!r}", line=lineno, path=path)
            cur.disz_pickup = (int(vals[0]), vals[1], vals[2])
        elif cmd == "GLAS":
            if not args:
                raise LensError("GLAS: expected a glass name", line=lineno, path=path)
            cur.glass = args[0]
            if len(args) >= 5:
                try:
                    cur.glass_nd_vd = (float(args[3]), float(args[4]))
                except ValueError:
                    cur.glass_nd_vd = None
        elif cmd == "DIAM":
            cur.diam = _num(args[0] if args else "", lineno, path, "DIAM")
            if len(args) >= 3 and args[1] == "2":  # solve type 2: pickup from surface args[2]
                cur.diam_pickup = _surface_number(args[2], lineno, path, "DIAM pickup surface")
        elif cmd == "CONI":
            cur.conic = _num(args[0] if args else "", lineno, path, "CONI")
        elif cmd == "PARM":
            if len(args) < 2 or not args[0].isdigit():
                raise LensError(f"PARM: expected 'PARM index value', got {rest!r}", line=lineno, path=path)
            cur.parm[int(args[0])] = _num(args[1], lineno, path, "PARM")
            cur.parm_lines[int(args[0])] = lineno
    if not mode_seq:
        raise LensError("MODE: only sequential (MODE SEQ) files are supported", line=1, path=path)
    if len(surfs) < 3:
        raise LensError(
            f"expected an object surface, at least one lens surface and the image surface; "
            f"found {len(surfs)} SURF records",
            line=surfs[-1].line if surfs else 1,
            path=path,
        )
    _resolve_zmx_pickups(surfs, path)
    lens_surfs = surfs[1:-1]
    surfaces = []
    for i, zs in enumerate(lens_surfs):
        key = f"surfaces[{i}]"
        where = dict(line=zs.line, path=path)
        if zs.type not in ("STANDARD", "EVENASPH"):
            raise LensError(
                f"SURF {zs.number}: TYPE {zs.type} is not supported; {_ZMX_UNSUPPORTED_TYPES_HINT}",
                key=key,
                line=zs.lines.get("TYPE", zs.line),
                path=path,
            )
        mat = _zmx_material(zs, key, path)
        if zs.disz is None and i < len(lens_surfs) - 1:
            raise LensError(f"SURF {zs.number}: no DISZ (thickness)", key=key, **where)
        if zs.disz is not None and not math.isfinite(zs.disz):
            raise LensError(
                f"SURF {zs.number}: DISZ INFINITY is allowed on the object surface only",
                key=f"{key}.thickness_mm",
                line=zs.lines.get("DISZ", zs.line),
                path=path,
            )
        if zs.diam is None or zs.diam <= 0.0:
            raise LensError(
                f"SURF {zs.number}: no semi-diameter (DIAM > 0) to bound the surface",
                key=f"{key}.semi_diameter_mm",
                line=zs.lines.get("DIAM", zs.line),
                path=path,
            )
        aspheric: tuple[float, ...] = ()
        if zs.type == "EVENASPH" and zs.parm:
            for j, value in sorted(zs.parm.items()):
                if value != 0.0 and not 1 <= j <= ZMX_EVENASPH_TERMS:
                    raise LensError(
                        f"SURF {zs.number}: PARM {j} is not a term of an even asphere (Zemax's EVENASPH "
                        f"has PARM 1 to {ZMX_EVENASPH_TERMS}, the coefficients of r², r⁴, …, "
                        f"r^{2 * ZMX_EVENASPH_TERMS}); got PARM {j} {value:g}",
                        key=f"{key}.aspheric",
                        line=zs.parm_lines.get(j, zs.line),
                        path=path,
                    )
            if zs.parm.get(1, 0.0) != 0.0:
                raise LensError(
                    f"SURF {zs.number}: PARM 1 (an r² term of an even asphere) is not supported; "
                    "fold it into CURV",
                    key=f"{key}.aspheric",
                    line=zs.parm_lines.get(1, zs.line),
                    path=path,
                )
            top = max([1] + [j for j, v in zs.parm.items() if v != 0.0 and j <= ZMX_EVENASPH_TERMS])
            # PARM j (j >= 2) multiplies r^(2j); in mm that coefficient scales as unit^(1 - 2j).
            aspheric = tuple(zs.parm.get(j, 0.0) * unit ** (1 - 2 * j) for j in range(2, top + 1))
            while aspheric and aspheric[-1] == 0.0:
                aspheric = aspheric[:-1]
        last = i == len(lens_surfs) - 1
        try:
            surfaces.append(
                Surface(
                    radius_mm=0.0 if zs.curv == 0.0 else unit / zs.curv,
                    thickness_mm=0.0 if last else zs.disz * unit,
                    semi_diameter_mm=zs.diam * unit,
                    material=mat,
                    conic=zs.conic,
                    aspheric=aspheric,
                    stop=zs.stop,
                )
            )
        except LensError as err:
            if err.key == "semi_diameter_mm":  # at the DIAM record
                where = dict(line=zs.lines.get("DIAM", zs.line), path=path)
            elif (err.key or "").startswith("aspheric") and zs.parm_lines:  # at the PARM records
                where = dict(line=min(zs.parm_lines.values()), path=path)
            raise err.with_context(key_prefix=key, **where) from None
    if surfs[-1].stop or surfs[0].stop:
        raise LensError(
            "STOP on the object or image surface",
            line=(surfs[0] if surfs[0].stop else surfs[-1]).line,
            path=path,
        )
    source = " ".join(notes).strip() or str(path)
    back = lens_surfs[-1].disz
    return _prescription(
        tuple(surfaces),
        name=name or path.stem,
        source=source,
        image_distance_mm=None if back is None else back * unit,
        path=path,
        line=surfs[1].line,
        surface_lines=[zs.line for zs in lens_surfs],
    )


def _zmx_material(zs: _ZmxSurface, key: str, path: Path):
    if zs.glass is None:
        return None
    line = zs.lines.get("GLAS", zs.line)
    name = zs.glass
    if name.upper() == "MIRROR":
        raise LensError(
            f"SURF {zs.number}: mirrors are not supported (refracting lenses only)",
            key=f"{key}.material",
            line=line,
            path=path,
        )
    if name == "___BLANK":  # Zemax's model glass: n_d, V_d on the GLAS record (V_d = 0: no dispersion)
        if zs.glass_nd_vd is None:
            raise LensError("GLAS ___BLANK without n_d and V_d", key=f"{key}.material", line=line, path=path)
        nd, vd = zs.glass_nd_vd
        spec: Any = nd if vd == 0.0 else {"n_d": nd, "v_d": vd}
    else:
        spec = name
    try:
        return material(spec)
    except LensError as err:
        raise err.with_context(key_prefix=f"{key}.material", line=line, path=path) from None


def _resolve_zmx_pickups(surfs: list[_ZmxSurface], path: Path) -> None:
    """Pickups (Zemax solves that copy another surface's value): CURV (solve 4: from, scale), DISZ
    (PZUP: from, scale, offset) and DIAM (solve 2: from). Resolved in surface order, so chains work."""
    for zs in surfs:
        for what, pick, rec in (
            ("CURV", zs.curv_pickup, "CURV"),
            ("DISZ", zs.disz_pickup, "PZUP"),
            ("DIAM", None if zs.diam_pickup is None else (zs.diam_pickup,), "DIAM"),
        ):
            if pick is None:
                continue
            src = pick[0]
            if not 0 <= src < zs.number:
                raise LensError(
                    f"SURF {zs.number}: {rec} picks up from surface {src}, which is not an earlier surface",
                    line=zs.lines.get(rec, zs.line),
                    path=path,
                )
            other = surfs[src]
            if what == "CURV":
                zs.curv = other.curv * pick[1]
            elif what == "DISZ":
                if other.disz is None or not math.isfinite(other.disz):
                    raise LensError(
                        f"SURF {zs.number}: PZUP from surface {src}, which has no finite DISZ",
                        line=zs.lines.get(rec, zs.line),
                        path=path,
                    )
                zs.disz = other.disz * pick[1] + pick[2]
            else:
                if other.diam is None:
                    raise LensError(
                        f"SURF {zs.number}: DIAM picks up from surface {src}, which has no DIAM",
                        line=zs.lines.get(rec, zs.line),
                        path=path,
                    )
                zs.diam = other.diam
