"""How a glass name resolves, and the glass table's build (lenssim/optics/glass.py).

The resolution order is documented in the module docstring ("How a bare name resolves") and in
docs/scene-format.md (``material``): an exact name (ignoring case) in any catalogue, in the order of
``CATALOGS``, before opticalglass's decoded form of it, in the same order. The table is built once
into ``$XDG_CACHE_HOME/lenssim`` (the test run's own temporary folder: conftest.py), under a lock.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lenssim.optics import glass
from lenssim.optics.glass import FRAUNHOFER_NM, catalog_glass, material

ROOT = Path(__file__).resolve().parents[2]

# Schott's N-BK7 Sellmeier coefficients (B1..B3, C1..C3 in µm²), and the same with B1 scaled, so
# that the two synthetic glasses below have different indices.
_SELLMEIER = [1.03961212, 0.231792344, 1.01046945, 0.00600069867, 0.0200179144, 103.560653]
_OTHER = [1.1 * _SELLMEIER[0], *_SELLMEIER[1:]]


@pytest.fixture
def synthetic_table(monkeypatch):
    """A glass table with Schott "N-FOO 5" (found by decoding "N-FOO5") and Ohara "N-FOO5"
    (exact), so that the two passes disagree; the name caches are cleared around the test."""
    from opticalglass.glass import decode_glass_name

    key = repr(decode_glass_name("N-FOO5"))
    assert key == repr(decode_glass_name("N-FOO 5")), "the test relies on both decoding alike"
    cats = {c: {"glasses": {}, "lookup": []} for c in glass.CATALOGS}
    cats["Schott"] = {
        "glasses": {"N-FOO 5": {"formula": "sellmeier3", "coefs": _SELLMEIER}},
        "lookup": [[key, "N-FOO 5"]],
    }
    cats["Ohara"] = {"glasses": {"N-FOO5": {"formula": "sellmeier3", "coefs": _OTHER}}, "lookup": []}
    fake = {"version": glass.TABLE_VERSION, "stamp": "synthetic", "catalogs": cats}
    glass._names.cache_clear()
    monkeypatch.setattr(glass, "_table", lambda: fake)
    yield fake
    glass._names.cache_clear()


def test_an_exact_name_in_a_later_catalogue_wins_over_a_decoded_one_in_an_earlier(synthetic_table):
    """ "N-FOO5" is Ohara's exactly and decodes to Schott's "N-FOO 5": the exact pass comes first,
    over all catalogues. Searching Schott alone, the decoded pass finds Schott's."""
    hit = catalog_glass("n-foo5 ")
    print(f"'n-foo5 ' -> {hit.catalog} {hit.name}")
    assert (hit.catalog, hit.name) == ("Ohara", "N-FOO5")
    assert (catalog_glass("N-FOO 5").catalog, catalog_glass("N-FOO 5").name) == ("Schott", "N-FOO 5")
    alone = catalog_glass("N-FOO5", "Schott")
    assert (alone.catalog, alone.name) == ("Schott", "N-FOO 5")
    assert float(hit.index(FRAUNHOFER_NM["d"])) != float(alone.index(FRAUNHOFER_NM["d"]))


def test_a_name_two_catalogues_list_is_the_first_catalogue_s():
    """F2 is in Schott's and CDGM's catalogues (with different indices): the bare name is Schott's,
    the first of CATALOGS; CDGM's is reached by naming the catalogue."""
    schott, cdgm = material("F2"), material({"catalog": "CDGM", "glass": "F2"})
    n_s, n_c = float(schott.index(FRAUNHOFER_NM["d"])), float(cdgm.index(FRAUNHOFER_NM["d"]))
    print(f"F2: Schott n_d = {n_s:.5f}, CDGM n_d = {n_c:.5f}")
    assert (schott.catalog, cdgm.catalog) == ("Schott", "CDGM") and n_s != n_c


def test_no_catalogue_name_resolves_otherwise_than_catalogue_by_catalogue():
    """Every glass of every catalogue, typed as its catalogue spells it (stripped, as a scene's
    value is: Hoya's file has "FDS20-W " with a trailing space): the two-pass order gives the
    same glass as the order before c60b7ae (each catalogue exact, then decoded, before the next).
    This holds for opticalglass's catalogues as shipped; a new catalogue where it fails changes
    what some names mean, and the docs must then say which."""
    changed, seen = [], set()
    count = 0
    for cat, spelt in glass.glass_names():
        count += 1
        seen.add(cat)
        name = spelt.strip()
        now = glass._resolve(name, glass.CATALOGS)  # the name only: some rows have no coefficients
        before = None
        for c in glass.CATALOGS:
            hit = glass._lookup(name, c) or glass._lookup_decoded(name, c)
            if hit is not None:
                before = (c, hit)
                break
        if before != now:
            changed.append((cat, name, before, now))
    print(f"{count} catalogue names; {len(changed)} resolve differently: {changed[:5]}")
    assert seen == set(glass.CATALOGS) and not changed


def _cache_files(cache: Path) -> list[str]:
    return sorted(p.name for p in (cache / "lenssim").iterdir())


def test_processes_starting_together_build_the_glass_table_once(tmp_path):
    """Two processes ask for the table in an empty cache at the same moment (they wait on a file
    to start): one builds it (it logs "building the glass table"), the other waits on the lock and
    reads it. Both get the whole table; no temporary file is left."""
    cache, go = tmp_path / "cache", tmp_path / "go"
    code = (
        "import logging, sys, time; from pathlib import Path; "
        "logging.basicConfig(level=logging.INFO, format='%(message)s'); "
        "from lenssim.optics import glass; print('ready', flush=True); "
        "go = Path(sys.argv[1])\nwhile not go.exists(): time.sleep(0.005)\n"
        "t = glass._table(); print('catalogues', 0 if t is None else len(t['catalogs']), flush=True)"
    )
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(go)],
            cwd=ROOT,
            env=env,
            text=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for _ in range(2)
    ]
    try:
        assert [p.stdout.readline().strip() for p in procs] == ["ready", "ready"]
        go.touch()
        outs = [p.communicate(timeout=300) for p in procs]
    finally:
        for p in procs:
            p.kill() if p.poll() is None else None
    builds = sum(err.count("building the glass table") for _, err in outs)
    print(f"builds: {builds}; stdout {[o.strip() for o, _ in outs]}; cache {_cache_files(cache)}")
    assert [p.returncode for p in procs] == [0, 0], [e for _, e in outs]
    assert [o.strip() for o, _ in outs] == [f"catalogues {len(glass.CATALOGS)}"] * 2
    assert builds == 1
    files = _cache_files(cache)
    assert (
        len([f for f in files if f.endswith(".json")]) == 1
        and len([f for f in files if f.endswith(".lock")]) == 1
    )
    assert not [f for f in files if ".tmp" in f]


def test_a_failed_build_warns_with_the_child_s_last_error_line(tmp_path, monkeypatch, caplog):
    """A build that fails (here a stand-in interpreter printing a traceback's last line, as
    build_glass_table's formula check would) falls back to the catalogues in this process, and
    the warning carries the child's last stderr line, not only its exit status."""
    fake = tmp_path / "python"
    fake.write_text(
        "#!/bin/sh\necho 'Traceback (most recent call last):' >&2\n"
        "echo 'ValueError: Schott N-XX: the table'\"'\"'s sellmeier3 formula differs "
        "from opticalglass' >&2\nexit 1\n"
    )
    fake.chmod(0o755)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(sys, "executable", str(fake))
    glass._table.cache_clear()
    glass._DEFERRED.clear()
    try:
        with caplog.at_level("WARNING", logger="lenssim.optics.glass"):
            assert glass._table() is None
            assert not caplog.text, "the warning waits until a catalogue glass's index is needed"
            glass._emit_deferred()
    finally:
        glass._table.cache_clear()
        glass._DEFERRED.clear()
    print(caplog.text.strip())
    assert "exited with status 1: ValueError: Schott N-XX: the table's sellmeier3 formula" in caplog.text
    assert "reading the catalogues in this process" in caplog.text and "\n" not in caplog.text.strip()


def test_the_test_run_keeps_lenssim_s_cache_out_of_the_home_folder():
    """conftest.py points XDG_CACHE_HOME at a temporary folder for the session."""
    where = glass._table_path("any")
    print(where)
    assert Path.home() / ".cache" not in where.parents and where.parent.parent == Path(
        os.environ["XDG_CACHE_HOME"]
    )


# ---- the glass table checks itself on reading: a wrong table is rebuilt -----------------------


def _session_table() -> tuple[Path, str, dict]:
    """The session's glass table (built on first use): its path, its stamp and its content."""
    import json

    assert glass._table() is not None
    stamp = glass._opticalglass_stamp()
    path = glass._table_path(stamp)
    return path, stamp, json.loads(path.read_text())


def _resealed(table: dict) -> dict:
    """``table`` with its sha256 recomputed, so that only the structure check can refuse it."""
    return {**table, "sha256": glass._table_digest(table)}


def _double_gauss_efl_mm() -> float:
    """The Double Gauss's EFL at the reference wavelength (paraxial, lenssim.optics.lens_trace)."""
    from lenssim.optics.lens_trace import first_order, trace_surfaces
    from lenssim.optics.prescription import REFERENCE_WAVELENGTH_NM, load_lens

    lens = load_lens("double_gauss_50mm")
    idx = tuple(float(n) for n in lens.indices(REFERENCE_WAVELENGTH_NM))
    return first_order(trace_surfaces(lens.surfaces, stop_index=lens.stop_index()), idx).efl_mm


def _break(table: dict, how: str) -> dict:
    import copy

    bad = copy.deepcopy(table)
    if how == "catalogs-empty":
        bad["catalogs"] = {}
    elif how == "catalogs-null":
        bad["catalogs"] = None
    elif how == "unknown-formula":
        bad["catalogs"]["Schott"]["glasses"]["N-BK7"]["formula"] = "sellmeier9"
    elif how == "short-coefs":
        bad["catalogs"]["Ohara"]["glasses"]["S-BSL 7"]["coefs"].pop()
    elif how == "string-coef":
        bad["catalogs"]["Hoya"]["glasses"]["BSC7"]["coefs"][0] = "1.7"
    elif how == "nan-coef":
        bad["catalogs"]["Schott"]["glasses"]["N-BK7"]["coefs"][0] = float("nan")
    elif how == "glass-not-a-mapping":
        bad["catalogs"]["CDGM"]["glasses"]["H-K9L"] = [1, 2]
    elif how == "lookup-dangling":
        bad["catalogs"]["Sumita"]["lookup"].append(["('K', 'X', 1, '')", "NO SUCH GLASS"])
    elif how == "scaled-coefs":  # every glass's first coefficient × 1.3, the sha256 left as built
        for cat in bad["catalogs"].values():
            for g in cat["glasses"].values():
                if g is not None:
                    g["coefs"][0] *= 1.3
    return bad


_STRUCTURE_BREAKS = (
    "catalogs-empty",
    "catalogs-null",
    "unknown-formula",
    "short-coefs",
    "string-coef",
    "nan-coef",
    "glass-not-a-mapping",
    "lookup-dangling",
)


def test_the_table_as_built_passes_its_own_check_and_each_breakage_is_refused():
    """The session's table reads back (its sha256 matches, its structure is whole). Each structural
    breakage, with the sha256 recomputed so that the hash check cannot be what refuses it, is
    refused by the structure check; the scaled coefficients, sha256 kept, by the hash check."""
    path, stamp, table = _session_table()
    assert glass._table_problem(table, stamp) is None and glass._read_table(path, stamp) == table
    problems = {how: glass._table_problem(_resealed(_break(table, how)), stamp) for how in _STRUCTURE_BREAKS}
    problems["scaled-coefs"] = glass._table_problem(_break(table, "scaled-coefs"), stamp)
    problems["no-sha256"] = glass._table_problem({k: v for k, v in table.items() if k != "sha256"}, stamp)
    for how, why in problems.items():
        print(f"{how:20s} -> {why}")
    assert all(problems.values()), [h for h, why in problems.items() if not why]
    assert "sha256" in problems["scaled-coefs"] and "sha256" in problems["no-sha256"]
    assert all("sha256" not in problems[h] for h in _STRUCTURE_BREAKS)


@pytest.mark.parametrize("how", ["catalogs-empty", "unknown-formula", "scaled-coefs"])
def test_a_wrong_table_in_the_cache_is_rebuilt_and_the_lens_efl_is_right(how, tmp_path, monkeypatch):
    """The hostile tester's tables (round 4, #4): valid JSON, version and stamp kept, but
    ``catalogs`` emptied (sha256 kept: the hash refuses it), a glass with an unknown formula
    (sha256 recomputed: the structure check refuses it), or every first coefficient × 1.3
    (EFL 40.7 mm if used). Each is rebuilt on the next use: the file is the table as built again,
    and the Double Gauss's paraxial EFL is the session table's exactly, within 1 % of the nominal
    50 mm (tests/optics/test_lens_files.py, NOMINAL_EFL_MM and EFL_REL_TOL)."""
    import json
    import shutil

    path, stamp, table = _session_table()
    glass._names.cache_clear()
    efl_good = _double_gauss_efl_mm()
    cache = tmp_path / "cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache))
    mine = glass._table_path(stamp)
    mine.parent.mkdir(parents=True)
    shutil.copyfile(path, mine)
    bad = _break(table, how)
    mine.write_text(json.dumps(_resealed(bad) if how == "unknown-formula" else bad))
    glass._table.cache_clear()
    glass._names.cache_clear()
    try:
        efl = _double_gauss_efl_mm()
        rebuilt = json.loads(mine.read_text())
    finally:
        glass._table.cache_clear()
        glass._names.cache_clear()
    print(f"{how}: EFL {efl:.4f} mm after the rebuild, {efl_good:.4f} mm with the session table")
    assert rebuilt == table
    assert efl == efl_good and abs(efl - 50.0) < 0.01 * 50.0


def test_an_unusable_cache_folder_warns_once_not_under_q_and_not_before_a_lens_error(tmp_path):
    """XDG_CACHE_HOME naming a file (round 4, #5): ``lenssim info`` falls back to reading the
    catalogues, and says so in one warning line; under -q it prints nothing. A lens whose second
    catalogue glass is misspelt (the first one found) gives its one error line only, with or
    without -q: the warning waits until a glass's index is needed, which a refused lens never gets
    to."""
    afile = tmp_path / "afile"
    afile.write_text("not a folder\n")
    zmx = (ROOT / "lenssim" / "lenses" / "double_gauss_50mm.zmx").read_text().splitlines(keepends=True)
    glas = [i for i, line in enumerate(zmx) if line.strip().startswith("GLAS N-BAF10")]
    zmx[glas[1]] = zmx[glas[1]].replace("N-BAF10", "N-BAFF10")
    (tmp_path / "misspelt.zmx").write_text("".join(zmx))
    env = {**os.environ, "XDG_CACHE_HOME": str(afile)}
    env.pop("LENSSIM_QUIET", None)
    scene = str(ROOT / "scenes" / "double_gauss.yaml")
    bad = ["--set", f"camera.lens.file={tmp_path / 'misspelt.zmx'}"]
    runs = {}
    for label, extra in (("info", []), ("info -q", ["-q"]), ("misspelt", bad), ("misspelt -q", ["-q", *bad])):
        p = subprocess.run(
            [sys.executable, "-m", "lenssim", "info", scene, *extra],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        runs[label] = (p.returncode, [line for line in p.stderr.splitlines() if line.strip()])
        print(f"{label}: rc {p.returncode}, stderr {runs[label][1]}")
    assert runs["info"][0] == 0 and len(runs["info"][1]) == 1
    assert runs["info"][1][0].startswith("lenssim: could not build the glass table at ")
    assert "reading the catalogues in this process" in runs["info"][1][0]
    assert runs["info -q"] == (0, [])
    for label in ("misspelt", "misspelt -q"):
        rc, lines = runs[label]
        assert rc == 2 and len(lines) == 1 and "unknown glass 'N-BAFF10'" in lines[0], (label, lines)
