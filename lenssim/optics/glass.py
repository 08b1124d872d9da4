"""Optical glasses: catalogue glasses, model glasses and constant indices, as ``Material`` objects.

A lens's ``material`` (docs/physics.md, "Real lens systems") is one of

- a glass name, ``"N-BK7"``, looked up in the manufacturers' catalogues that the ``opticalglass``
  package ships (Schott, Ohara, Hoya, CDGM, Hikari, Sumita: their own Excel files, read offline with
  pandas/openpyxl/xlrd); the index is the manufacturer's dispersion formula with the catalogue's
  coefficients (Sellmeier for Schott and Ohara; the Schott/Laurent power series
  n² = A0 + A1λ² + A2λ⁻² + … for Hoya, CDGM, Sumita, with one more term for Hikari);
- ``{catalog: Schott, glass: N-BK7}``: the same, in one catalogue;
- a model glass ``{n_d: 1.5168, v_d: 64.17}`` (optionally ``name``): Buchdahl's quadratic model in
  his chromatic coordinate, through n_d with n_F − n_C = (n_d − 1)/V_d (see ``ModelGlass``);
- a plain number n: no dispersion; 1 (or ``"air"``) is air, returned as None (``Surface.material``
  None means air);
- a six-digit glass code ``"517642"`` (n_d = 1.517, V_d = 64.2, as patents write them): a model glass.

The glass table. opticalglass reads the manufacturers' Excel files with pandas: importing it and
reading the six catalogues takes seconds and about 80 MB of memory that a render would carry to
its end. So the first catalogue glass asked for builds a glass table *from opticalglass*, in a
child process (:func:`build_glass_table`): every glass's name, its catalogue's dispersion formula
and its coefficients exactly as opticalglass reads them, each formula checked against
opticalglass's own ``calc_rindex`` at seven wavelengths to 1e-12. It is kept in the user's cache
folder (``$XDG_CACHE_HOME/lenssim``, default ``~/.cache/lenssim``), keyed by opticalglass's version
and its catalogue files, so a new opticalglass or catalogue rebuilds it; later lookups read only
the table (175 kB of JSON, milliseconds). No value is typed by hand. The table carries the SHA-256
of its content, and a table read back is used only when that matches and every catalogue and glass
has the expected shape (a known formula, that many finite coefficients); anything else (missing,
truncated, garbled, edited) is rebuilt, under the same lock. Where the table cannot be written,
the catalogues are read in-process as before (lazily, one at a time, cached), with one warning,
given when a catalogue glass's index is first needed (so not before a lens file's error) and
not under ``lenssim -q``. A name
that no catalogue has exactly is decoded by opticalglass (``decode_glass_name``), which imports it.
Pure numpy at import.

How a bare name resolves (:func:`catalog_glass`), in two passes over :data:`CATALOGS`:

1. the name as a catalogue spells it, ignoring case and surrounding spaces, in the order Schott,
   Ohara, Hoya, CDGM, Hikari, Sumita; the first catalogue that lists it wins ("F2" and "F5" are
   Schott's; CDGM's are ``{catalog: CDGM, glass: F2}``);
2. only where no catalogue lists it so: opticalglass's decoded form (``decode_glass_name``:
   prefix, group, number, suffix, so "S-BSL7" finds Ohara's "S-BSL 7"), in the same order.

So an exact name in a later catalogue wins over a decoded match in an earlier one. (Until
c60b7ae each catalogue was tried exactly, then decoded, before the next; with opticalglass
1.1.1's catalogues no catalogue's glass name resolves differently under the two orders, which
``tests/optics/test_glass.py`` checks name by name.) With ``catalog`` given, both passes search
that catalogue alone.
"""

from __future__ import annotations

import difflib
import functools
import logging
import math
import os
import threading
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lenssim.optics.prescription import LensError, Material

__all__ = [
    "CATALOGS",
    "FRAUNHOFER_NM",
    "CatalogGlass",
    "ConstantIndex",
    "ModelGlass",
    "abbe_number",
    "catalog_glass",
    "glass_names",
    "material",
]

#: The catalogues searched for a bare glass name, in this order (the first that has it wins; an
#: exact name anywhere before a decoded one: the module docstring, "How a bare name resolves").
CATALOGS: tuple[str, ...] = ("Schott", "Ohara", "Hoya", "CDGM", "Hikari", "Sumita")

#: Fraunhofer lines (nm): F (hydrogen, 486.1327), d (helium, 587.5618), C (hydrogen, 656.2725), the
#: wavelengths of n_d and of V_d = (n_d − 1)/(n_F − n_C) in the glass catalogues.
FRAUNHOFER_NM: dict[str, float] = {"F": 486.1327, "d": 587.5618, "C": 656.2725}

#: The largest constant index accepted (germanium, about 4.0 in the infrared, with a margin).
MAX_CONSTANT_INDEX = 4.5

#: Number of suggestions for a misspelt glass name.
SUGGESTIONS = 3


def _as_float_or_array(n: Any) -> float | NDArray[np.float64]:
    out = np.asarray(n, dtype=np.float64)
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class ConstantIndex:
    """A medium with one index at every wavelength (no dispersion).

    >>> ConstantIndex(1.5).index(np.array([450.0, 650.0])).tolist()
    [1.5, 1.5]
    """

    n: float
    name: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            object.__setattr__(self, "name", f"n={self.n:g}")

    def index(self, wavelength_nm: ArrayLike) -> float | NDArray[np.float64]:
        wl = np.asarray(wavelength_nm, dtype=np.float64)
        return _as_float_or_array(np.full(wl.shape, self.n))


# Buchdahl's chromatic coordinate ω(λ) = Δλ / (1 + 2.5 Δλ), Δλ = λ − λ_d in µm (Buchdahl 1954).
_BUCHDAHL_ALPHA_PER_UM = 2.5
# The line ν₁ = b + m ν₂ through the catalogue glasses' quadratic Buchdahl coefficients, as fitted
# by opticalglass (``opticalglass.buchdahl.Buchdahl2``); it fixes the second coefficient from n_d, V_d.
_BUCHDAHL_B = -0.064667
_BUCHDAHL_M = -1.604048


def _omega(wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    d_um = (np.asarray(wavelength_nm, dtype=np.float64) - FRAUNHOFER_NM["d"]) * 1e-3
    return d_um / (1.0 + _BUCHDAHL_ALPHA_PER_UM * d_um)


@dataclass(frozen=True)
class ModelGlass:
    """A glass given by n_d and V_d only: Buchdahl's quadratic dispersion model.

    Notes
    -----
    n(λ) = n_d + ν₁ ω + ν₂ ω², with Buchdahl's chromatic coordinate ω = Δλ/(1 + 2.5 Δλ), Δλ = λ − λ_d
    in µm. The two coefficients satisfy n_F − n_C = ν₁(ω_F − ω_C) + ν₂(ω_F² − ω_C²) = (n_d − 1)/V_d
    and ν₁ = b + m ν₂, the straight line that real glasses' coefficients follow (b = −0.064667,
    m = −1.604048, the constants of the ``opticalglass`` package's ``Buchdahl2`` model). So n(d) = n_d
    and the Abbe number is V_d exactly; the partial dispersion is that of a "normal" glass (N-BK7's
    model is within 1e-3 of the real glass from 400 to 700 nm). opticalglass 1.1.1's own
    ``ModelGlass`` solves the two conditions with the opposite sign in the denominator of ν₂ (its V_d
    for (1.5168, 64.17) is 68.04), so lenssim solves them itself.

    References
    ----------
    H. A. Buchdahl, "Optical Aberration Coefficients", 1954; P. N. Robb and R. I. Mercado,
    "Calculation of refractive indices using Buchdahl's chromatic coordinate", Applied Optics 22,
    1198 (1983).

    Examples
    --------
    >>> g = ModelGlass(1.5168, 64.17)
    >>> round(float(g.index(FRAUNHOFER_NM["d"])), 6), round(float(abbe_number(g)), 6)
    (1.5168, 64.17)
    """

    n_d: float
    v_d: float
    name: str = ""
    nu: tuple[float, float] = field(default=(0.0, 0.0), compare=False, repr=False)

    def __post_init__(self) -> None:
        if not self.name:
            object.__setattr__(self, "name", f"model n_d={self.n_d:g} V_d={self.v_d:g}")
        om_f, om_c = (float(_omega(FRAUNHOFER_NM[x])) for x in ("F", "C"))
        d_om, d_om2 = om_f - om_c, om_f**2 - om_c**2
        d_fc = (self.n_d - 1.0) / self.v_d
        nu2 = (d_fc - _BUCHDAHL_B * d_om) / (_BUCHDAHL_M * d_om + d_om2)
        nu1 = _BUCHDAHL_B + _BUCHDAHL_M * nu2
        object.__setattr__(self, "nu", (nu1, nu2))

    def index(self, wavelength_nm: ArrayLike) -> float | NDArray[np.float64]:
        om = _omega(wavelength_nm)
        return _as_float_or_array(self.n_d + self.nu[0] * om + self.nu[1] * om * om)


@dataclass(frozen=True)
class CatalogGlass:
    """A manufacturer's glass, its index from the catalogue's dispersion formula (via opticalglass)."""

    name: str
    catalog: str
    medium: Any = field(compare=False, repr=False, hash=False)

    def index(self, wavelength_nm: ArrayLike) -> float | NDArray[np.float64]:
        if _DEFERRED:  # the glass table could not be used: say so now the lens has loaded
            _emit_deferred()
        wl = np.asarray(wavelength_nm, dtype=np.float64)
        return _as_float_or_array(self.medium.calc_rindex(wl))


def abbe_number(glass: Material) -> float:
    """V_d = (n_d − 1)/(n_F − n_C) of a material (docs/physics.md, "Real lens systems")."""
    n_f, n_d, n_c = (float(glass.index(FRAUNHOFER_NM[x])) for x in ("F", "d", "C"))
    return (n_d - 1.0) / (n_f - n_c) if n_f != n_c else math.inf


# --------------------------------------------------------------------------------------------
# The glass table: the catalogues' names and dispersion coefficients, read from opticalglass once
# --------------------------------------------------------------------------------------------

#: The catalogues' dispersion formulas, by the opticalglass glass class that evaluates them
#: (``calc_rindex`` of ``opticalglass.schott.SchottGlass`` etc.), λ in µm:
#: ``sellmeier3``: n² = 1 + Σ_{j<3} B_j λ²/(λ² − C_j), coefficients (B1, B2, B3, C1, C2, C3);
#: ``power6``: n² = A0 + A1 λ² + A2 λ⁻² + A3 λ⁻⁴ + A4 λ⁻⁶ + A5 λ⁻⁸;
#: ``power9``: n² = A0 + A1 λ² + A2 λ⁴ + A3 λ⁻² + … + A8 λ⁻¹².
#: The table builder checks every glass's formula against opticalglass's own ``calc_rindex``
#: (:data:`TABLE_CHECK_WAVELENGTHS_NM`, to :data:`TABLE_CHECK_REL`) before writing it.
GLASS_FORMULAS: dict[str, str] = {
    "SchottGlass": "sellmeier3",
    "OharaGlass": "sellmeier3",
    "HoyaGlass": "power6",
    "CDGMGlass": "power6",
    "SumitaGlass": "power6",
    "HikariGlass": "power9",
}
#: Where the table's formulas are checked against opticalglass (nm): 365 (i line) to 1014 (t).
TABLE_CHECK_WAVELENGTHS_NM = (365.01, 435.83, 486.13, 587.56, 656.27, 852.11, 1013.98)
#: Largest relative difference from opticalglass's index allowed in the table (float64 rounding).
TABLE_CHECK_REL = 1e-12
#: Bumped when the table's layout changes.
TABLE_VERSION = 1
#: The number of coefficients of each formula of :data:`GLASS_FORMULAS`, as the table holds them.
FORMULA_COEFS: dict[str, int] = {"sellmeier3": 6, "power6": 6, "power9": 9}
#: Set (to "1") by ``lenssim -q`` (``lenssim.rendering.renderer.QUIET_ENV``): the glass table's
#: warnings are dropped.
_QUIET_ENV = "LENSSIM_QUIET"


def _formula_index(formula: str, coefs, wavelength_nm):
    """The refractive index of one table formula (:data:`GLASS_FORMULAS`) at λ (nm)."""
    wv = 0.001 * np.asarray(wavelength_nm, dtype=np.float64)
    wv2 = wv * wv
    c = coefs
    if formula == "sellmeier3":
        n2 = 1.0 + c[0] * wv2 / (wv2 - c[3]) + c[1] * wv2 / (wv2 - c[4]) + c[2] * wv2 / (wv2 - c[5])
    elif formula == "power6":
        m = 1.0 / wv2
        n2 = c[0] + c[1] * wv2 + m * (c[2] + m * (c[3] + m * (c[4] + m * c[5])))
    elif formula == "power9":
        m = 1.0 / wv2
        n2 = c[0] + wv2 * (c[1] + wv2 * c[2])
        n2 = n2 + m * (c[3] + m * (c[4] + m * (c[5] + m * (c[6] + m * (c[7] + m * c[8])))))
    else:  # pragma: no cover - the table holds only the formulas above
        raise ValueError(f"unknown dispersion formula {formula!r}")
    return _as_float_or_array(np.sqrt(n2))


@dataclass(frozen=True)
class _TableMedium:
    """A catalogue glass evaluated from the glass table (same formula and coefficients as
    opticalglass's medium; ``calc_rindex`` as opticalglass names it)."""

    formula: str
    coefs: tuple[float, ...]

    def calc_rindex(self, wavelength_nm):
        return _formula_index(self.formula, self.coefs, wavelength_nm)


def _opticalglass_stamp() -> str | None:
    """opticalglass's version and its catalogue files' sizes and times, without importing it
    (None where it is not installed): the table is rebuilt when any of them changes."""
    import importlib.metadata
    import importlib.util

    try:
        version = importlib.metadata.version("opticalglass")
        spec = importlib.util.find_spec("opticalglass")
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    data = Path(next(iter(spec.submodule_search_locations))) / "data"
    files = sorted(p for p in data.glob("*.xls*") if not p.name.startswith("~"))
    parts = [f"{p.name}:{p.stat().st_size}:{int(p.stat().st_mtime)}" for p in files]
    return f"opticalglass {version}; " + "; ".join(parts)


def _table_path(stamp: str) -> Path:
    import hashlib
    import os

    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "lenssim"
    digest = hashlib.sha256(f"{TABLE_VERSION} {stamp}".encode()).hexdigest()[:16]
    return base / f"glass-table-{digest}.json"


def build_glass_table(path) -> None:
    """Read every catalogue of :data:`CATALOGS` through opticalglass and write the glass table.

    The table (JSON) holds, per catalogue, each glass's name, its dispersion formula
    (:data:`GLASS_FORMULAS`) and its coefficients exactly as opticalglass reads them from the
    manufacturer's file, and opticalglass's decoded-name lookup. Every glass's formula is checked
    against opticalglass's ``calc_rindex`` first. Run in a child process by :func:`_table`, so
    that pandas and the Excel readers never enter the rendering process.
    """
    import json
    import os

    stamp = _opticalglass_stamp()
    table: dict[str, Any] = {"version": TABLE_VERSION, "stamp": stamp, "catalogs": {}}
    wl = np.asarray(TABLE_CHECK_WAVELENGTHS_NM)
    for cat in CATALOGS:
        catalog = _catalog(cat)
        glasses = {}
        for name in catalog.get_glass_names():
            name = str(name)
            try:
                medium = catalog.create_glass(name, cat)
            except (ValueError, TypeError):  # a row without coefficients ("-" in the file)
                glasses[name] = None
                continue
            formula = GLASS_FORMULAS[type(medium).__name__]
            coefs = [float(x) for x in np.asarray(medium.coefs, dtype=np.float64).ravel()]
            if len(coefs) != FORMULA_COEFS[formula] or not all(math.isfinite(x) for x in coefs):
                raise ValueError(
                    f"{cat} {name}: expected {FORMULA_COEFS[formula]} finite {formula} "
                    f"coefficients, got {coefs}"
                )
            ref = np.asarray(medium.calc_rindex(wl), dtype=np.float64)
            mine = np.asarray(_formula_index(formula, coefs, wl))
            ok = np.isfinite(ref)
            if np.any(np.abs(mine[ok] - ref[ok]) > TABLE_CHECK_REL * np.abs(ref[ok])):
                raise ValueError(f"{cat} {name}: the table's {formula} formula differs from opticalglass")
            glasses[name] = {"formula": formula, "coefs": coefs}
        lookup = [[repr(k), str(v[0])] for k, v in catalog.glass_lookup.items()]
        table["catalogs"][cat] = {"glasses": glasses, "lookup": lookup}
    table["sha256"] = _table_digest(table)
    problem = _table_problem(table, stamp)
    if problem is not None:  # pragma: no cover - the build above makes only what the check accepts
        raise ValueError(f"the glass table built does not pass its own check: {problem}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(table))
    os.replace(tmp, path)


def _table_digest(table: Mapping[str, Any]) -> str:
    """The SHA-256 (hex) of the table's canonical JSON (sorted keys, no spaces), without its
    ``sha256`` entry. JSON writes each float as its shortest round-trip form, so a table read
    back gives the digest it was written with."""
    import hashlib
    import json

    content = {k: v for k, v in table.items() if k != "sha256"}
    text = json.dumps(content, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _table_problem(table: Any, stamp: str) -> str | None:
    """What is wrong with a glass table read from the cache, or None when it can be used.

    It must be this layout (:data:`TABLE_VERSION`) for this opticalglass (``stamp``), carry the
    SHA-256 of its content (:func:`_table_digest`: an edited coefficient is caught), and hold
    every catalogue of :data:`CATALOGS`, each glass either None (no coefficients in the file) or
    a formula of :data:`FORMULA_COEFS` with that many finite coefficients, and each decoded-name
    lookup pointing at one of the catalogue's glasses."""
    if not isinstance(table, dict):
        return "not a JSON object"
    if table.get("version") != TABLE_VERSION:
        return f"layout version {table.get('version')!r}, expected {TABLE_VERSION}"
    if table.get("stamp") != stamp:
        return "built for another opticalglass or other catalogue files"
    if table.get("sha256") != _table_digest(table):
        return "its sha256 does not match its content"
    cats = table.get("catalogs")
    if not isinstance(cats, dict) or set(cats) != set(CATALOGS):
        got = sorted(cats) if isinstance(cats, dict) else type(cats).__name__
        return f"catalogs: expected {', '.join(CATALOGS)}, got {got}"
    for cat in CATALOGS:
        entry = cats[cat]
        if not (
            isinstance(entry, dict)
            and isinstance(entry.get("glasses"), dict)
            and isinstance(entry.get("lookup"), list)
        ):
            return f"catalogs.{cat}: expected {{glasses: {{...}}, lookup: [...]}}"
        glasses = entry["glasses"]
        for name, g in glasses.items():
            if g is None:
                continue
            formula = g.get("formula") if isinstance(g, dict) else None
            if not isinstance(formula, str) or formula not in FORMULA_COEFS:
                return f"{cat} {name}: unknown dispersion formula {formula!r}"
            coefs = g.get("coefs")
            if not (
                isinstance(coefs, list)
                and len(coefs) == FORMULA_COEFS[formula]
                and all(
                    isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in coefs
                )
            ):
                return f"{cat} {name}: expected {FORMULA_COEFS[formula]} finite {formula} coefficients"
        for pair in entry["lookup"]:
            if not (
                isinstance(pair, list)
                and len(pair) == 2
                and all(isinstance(x, str) for x in pair)
                and pair[1] in glasses
            ):
                return f"catalogs.{cat}.lookup: {pair!r} is not [key, one of the catalogue's glasses]"
    return None


def _read_table(path: Path, stamp: str) -> dict | None:
    """The glass table at ``path`` if it is there, whole, self-consistent and for this
    opticalglass (:func:`_table_problem`), else None: a missing, truncated, garbled or edited
    table is rebuilt alike."""
    import json

    try:
        table = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        return None
    problem = _table_problem(table, stamp)
    if problem is not None:
        logging.getLogger(__name__).info("lenssim: the glass table at %s is not usable (%s)", path, problem)
        return None
    return table


#: The glass table's warnings not printed yet (:func:`_warn_later`).
_DEFERRED: list[str] = []


def _warn_later(message: str) -> None:
    """Keep a glass-table warning until a catalogue glass's index is first evaluated
    (:func:`_emit_deferred`): a lens whose loading fails (a misspelt glass, a bad key) then
    gives its one error line, not this warning before it."""
    if message not in _DEFERRED:
        _DEFERRED.append(message)


def _emit_deferred() -> None:
    """Log the deferred glass-table warnings (once each); none under ``lenssim -q``."""
    log = logging.getLogger(__name__)
    while _DEFERRED:
        message = _DEFERRED.pop(0)
        if os.environ.get(_QUIET_ENV) != "1":
            log.warning("%s", message)


def _last_line(text) -> str:
    """The last non-empty line of a child's output (bytes or str), for a one-line warning."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    lines = [line.strip() for line in (text or "").splitlines() if line.strip()]
    return lines[-1] if lines else "no output"


@functools.cache
def _table() -> dict | None:
    """The glass table (built in a child process at first use and kept in the user's cache
    folder), or None where it cannot be built: the catalogues are then read in this process.

    Processes starting together (``--jobs``, several renders, a test run) build it once: the
    build holds an exclusive ``fcntl.flock`` on ``glass-table-*.lock`` beside the table, and a
    process that finds the lock taken waits for it, then reads the table the other one wrote
    (``os.replace``, so a reader never sees half a file)."""
    import subprocess
    import sys

    stamp = _opticalglass_stamp()
    if stamp is None:
        return None
    path = _table_path(stamp)
    table = _read_table(path, stamp)
    if table is not None:
        return table
    log = logging.getLogger(__name__)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, each process may build
        fcntl = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = open(path.with_suffix(".lock"), "a")  # held across the build
    except OSError as err:
        _warn_later(
            f"lenssim: could not build the glass table at {path} ({err}); "
            "reading the catalogues in this process"
        )
        return None
    with lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes or the process ends
        table = _read_table(path, stamp)  # another process built it while this one waited
        if table is not None:
            return table
        log.info("lenssim: building the glass table at %s from opticalglass (once, a few seconds)", path)
        root = str(Path(__file__).resolve().parents[2])
        code = (
            "import sys; sys.path.insert(0, sys.argv[1]); "
            "from lenssim.optics.glass import build_glass_table; build_glass_table(sys.argv[2])"
        )
        try:
            subprocess.run(
                [sys.executable, "-c", code, root, str(path)],
                check=True,
                capture_output=True,
                text=True,
                timeout=300,
            )
        except (OSError, subprocess.SubprocessError) as err:
            if isinstance(err, subprocess.CalledProcessError):
                why = f"the build exited with status {err.returncode}: {_last_line(err.stderr)}"
            elif isinstance(err, subprocess.TimeoutExpired):
                why = f"the build took over {err.timeout:g} s: {_last_line(err.stderr)}"
            else:
                why = str(err)
            _warn_later(
                f"lenssim: could not build the glass table at {path} ({why}); "
                "reading the catalogues in this process"
            )
            return None
        table = _read_table(path, stamp)
        if table is None:
            _warn_later(
                f"lenssim: the glass table built at {path} does not read back; "
                "reading the catalogues in this process"
            )
        return table


_LOCK = threading.Lock()


@functools.cache
def _catalog(name: str) -> Any:
    """The opticalglass catalogue object (cached; the first call reads the Excel file)."""
    with _LOCK:
        logging.getLogger("opticalglass").setLevel(logging.ERROR)
        import opticalglass.glassfactory as gf

        # pandas deprecation warnings from opticalglass's Excel readers: not ours to fix.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return gf.get_glass_catalog(name)


@functools.cache
def _names(catalog: str) -> dict[str, str]:
    """Upper-case name, stripped → the catalogue's spelling (from the glass table where there is
    one). Stripped: a few names carry a trailing space in the manufacturer's file (Hoya's
    "FDS20-W "), which a name typed in a scene, stripped, must still find."""
    table = _table()
    names = (
        table["catalogs"][catalog]["glasses"] if table is not None else _catalog(catalog).get_glass_names()
    )
    return {str(n).strip().upper(): str(n) for n in names}


def glass_names(catalog: str | None = None) -> list[tuple[str, str]]:
    """``(catalog, glass)`` pairs of one catalogue, or of all of ``CATALOGS``."""
    cats = CATALOGS if catalog is None else (_canonical_catalog(catalog),)
    return [(c, n) for c in cats for n in _names(c).values()]


def _canonical_catalog(name: str) -> str:
    for c in CATALOGS:
        if c.upper() == str(name).strip().upper():
            return c
    raise LensError(f"unknown glass catalogue {name!r}; expected one of {', '.join(CATALOGS)}")


def _lookup(glass: str, catalog: str) -> str | None:
    """The catalogue's spelling of ``glass``: exact (ignoring case), else None."""
    return _names(catalog).get(glass.upper())


def _lookup_decoded(glass: str, catalog: str) -> str | None:
    """opticalglass's decoded form of ``glass`` (prefix, group, number, suffix: tolerates e.g.
    "S-BSL7" for Ohara's "S-BSL 7") in one catalogue, else None. Decoding needs opticalglass itself (and
    pandas): it is tried only for a name that no catalogue searched has exactly."""
    from opticalglass.glass import decode_glass_name

    try:
        key = decode_glass_name(glass)
    except Exception:  # a name opticalglass cannot decode is simply not found
        return None
    table = _table()
    if table is not None:
        return dict(table["catalogs"][catalog]["lookup"]).get(repr(key))
    hit = _catalog(catalog).glass_lookup.get(key)
    return None if hit is None else str(hit[0])


def _medium(name: str, catalog: str) -> Any:
    """The glass's index function: from the glass table, or opticalglass's own medium."""
    table = _table()
    if table is not None:
        entry = table["catalogs"][catalog]["glasses"][name]
        if entry is None:
            raise LensError(f"the {catalog} catalogue lists {name} without dispersion coefficients")
        return _TableMedium(entry["formula"], tuple(entry["coefs"]))
    import opticalglass.glassfactory as gf

    return gf.create_glass(name, catalog)


def _suggest(glass: str, catalogs: tuple[str, ...]) -> str:
    pool = {n.upper(): f"{n} ({c})" for c in reversed(catalogs) for n in _names(c).values()}
    close = difflib.get_close_matches(glass.upper(), list(pool), n=SUGGESTIONS, cutoff=0.5)
    return f"; did you mean {', '.join(pool[c] for c in close)}?" if close else ""


def _resolve(glass: str, cats: tuple[str, ...]) -> tuple[str, str] | None:
    """``(catalog, spelling)`` of a stripped name: an exact name in any of ``cats`` first (the
    glass table alone), then opticalglass's decoding; each pass in the order of ``cats``."""
    for find in (_lookup, _lookup_decoded):
        for c in cats:
            hit = find(glass, c)
            if hit is not None:
                return c, hit
    return None


def catalog_glass(glass: str, catalog: str | None = None) -> CatalogGlass:
    """A catalogue glass by name, in ``catalog`` or in the first of ``CATALOGS`` that has it.

    An exact name (ignoring case) in any catalogue searched is preferred to opticalglass's decoded
    form of it in any catalogue; within each pass the order is :data:`CATALOGS` (module
    docstring, "How a bare name resolves").

    Raises
    ------
    LensError
        An unknown name, with the nearest names (difflib) over the catalogues searched.

    Examples
    --------
    >>> g = catalog_glass("n-bk7")
    >>> g.name, g.catalog, round(float(g.index(FRAUNHOFER_NM["d"])), 5)
    ('N-BK7', 'Schott', 1.5168)
    """
    glass = str(glass).strip()
    cats = CATALOGS if catalog is None else (_canonical_catalog(catalog),)
    found = _resolve(glass, cats)
    if found is not None:
        return CatalogGlass(name=found[1], catalog=found[0], medium=_medium(found[1], found[0]))
    where = "the catalogues " + ", ".join(cats) if catalog is None else f"the {cats[0]} catalogue"
    raise LensError(f"unknown glass {glass!r} in {where}{_suggest(glass, cats)}")


def material(spec: Any) -> Material | None:
    """The material of a ``material`` value in a prescription; None for air.

    Parameters
    ----------
    spec
        A glass name; ``{catalog: ..., glass: ...}``; ``{n_d: ..., v_d: ...}`` (optional ``name``);
        a six-digit glass code (``"517642"``); a number n in [1, 4.5] (1: air); ``"air"``, ``""``
        or None: air; or a ``Material`` (returned as is).

    Raises
    ------
    LensError
        With ``key`` None or the sub-key (``glass``, ``n_d``); the caller prefixes the surface's key.

    Examples
    --------
    >>> material(None) is None, material("AIR") is None, material(1.0) is None
    (True, True, True)
    >>> material(1.6).index(500.0)
    1.6
    >>> material({"n_d": 1.62, "v_d": 36.4}).name
    'model n_d=1.62 V_d=36.4'
    >>> material({"catalog": "Schott", "glass": "N-SF5"}).catalog
    'Schott'
    """
    if spec is None:
        return None
    if isinstance(spec, bool):
        raise LensError(f"expected a glass name, a number or a mapping, got {spec!r}")
    if isinstance(spec, int | float | np.number):
        n = float(spec)
        if not math.isfinite(n) or not 1.0 <= n <= MAX_CONSTANT_INDEX:
            raise LensError(
                f"a refractive index must be a number in [1, {MAX_CONSTANT_INDEX:g}], got {spec!r}"
            )
        return None if n == 1.0 else ConstantIndex(n)
    if isinstance(spec, str):
        text = spec.strip()
        if text.upper() in ("", "AIR"):
            return None
        if len(text) == 6 and text.isdigit():
            # a six-digit glass code nnnvvv: n_d = 1.nnn, V_d = vv.v (as patents and Zemax write them)
            return ModelGlass(1.0 + int(text[:3]) / 1000.0, int(text[3:]) / 10.0, name=text)
        try:
            return material(float(text))
        except ValueError:
            pass
        return catalog_glass(text)
    if isinstance(spec, Mapping):
        keys = set(spec)
        if {"n_d", "v_d"} <= keys:
            extra = keys - {"n_d", "v_d", "name"}
            if extra:
                raise LensError(f"unknown keys {sorted(extra)} in a model glass; expected n_d, v_d, name")
            n_d, v_d = spec["n_d"], spec["v_d"]
            for k, v, ok in (("n_d", n_d, lambda x: 1.0 <= x <= 3.0), ("v_d", v_d, lambda x: 0.0 < x)):
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not ok(v):
                    want = "a number in [1, 3]" if k == "n_d" else "a number > 0"
                    raise LensError(f"expected {want}, got {v!r}", key=k)
            return ModelGlass(float(n_d), float(v_d), name=str(spec.get("name", "")))
        if "glass" in keys:
            extra = keys - {"glass", "catalog"}
            if extra:
                raise LensError(f"unknown keys {sorted(extra)} in a catalogue glass; expected catalog, glass")
            try:
                return catalog_glass(str(spec["glass"]), spec.get("catalog"))
            except LensError as err:
                sub = "catalog" if err.message.startswith("unknown glass catalogue") else "glass"
                raise err.with_context(key_prefix=sub) from None
        raise LensError(
            f"a material mapping needs {{catalog, glass}} or {{n_d, v_d}}, got keys {sorted(keys)}"
        )
    if isinstance(spec, Material):
        return spec
    raise LensError(f"expected a glass name, a number or a mapping, got {type(spec).__name__}")
