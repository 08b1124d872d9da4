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
    try:
        with caplog.at_level("WARNING", logger="lenssim.optics.glass"):
            assert glass._table() is None
    finally:
        glass._table.cache_clear()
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
