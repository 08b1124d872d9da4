"""The marker's SHA-256 checks read each file once per change (lenssim/io/atomic.py ``_sha256``),
and a same-size edit made at any point between the probe and the swap is still refused, as when
every check read every file again (docs/outputs.md)."""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import pytest

from lenssim.io import atomic
from lenssim.io.atomic import (
    MARKER_NAME,
    OutputDirError,
    atomic_output_dir,
    atomic_write_bytes,
    check_replaceable,
    probe_output_dir,
)

OLD = {"image.exr": os.urandom(50_000), "meta.json": b'{"spp": 4}'}


def _tree(root: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))
    }


def _write(out: Path, files: dict[str, bytes]) -> None:
    with atomic_output_dir(out) as staging:
        for name, data in files.items():
            atomic_write_bytes(staging / name, data)


def _settled(out: Path) -> None:
    """Wait until the files' ctimes are older than the racy window, so their digests may be kept."""
    newest = max(p.stat().st_ctime_ns for p in out.iterdir())
    while time.time_ns() - newest <= atomic._RACY_NS:
        time.sleep(0.02)


class _CountingHashlib:
    """Stands in for ``hashlib`` in lenssim.io.atomic: counts the file bytes hashed by reading
    (``update``) apart from the bytes hashed in memory as they are written (the constructor)."""

    def __init__(self):
        self.read_bytes = 0
        self.memory_bytes = 0

    def sha256(self, data=b""):
        self.memory_bytes += len(data)
        counter, inner = self, hashlib.sha256(data)

        class Counting:
            def update(self, block):
                counter.read_bytes += len(block)
                inner.update(block)

            def hexdigest(self):
                return inner.hexdigest()

        return Counting()


def test_a_same_size_edit_before_the_block_is_refused(tmp_path):
    out = tmp_path / "out"
    _write(out, OLD)
    _settled(out)
    probe_output_dir(out)  # the probe before rendering: every digest now known and kept
    (out / "meta.json").write_bytes(b'{"spp": 8}')  # same size, after the probe
    before = _tree(tmp_path)
    with pytest.raises(OutputDirError, match=r"changed since lenssim wrote them \(meta.json\)"):
        with atomic_output_dir(out):
            pytest.fail("the block must not run")
    assert _tree(tmp_path) == before


def test_a_same_size_edit_during_the_block_is_refused_at_the_swap(tmp_path):
    out = tmp_path / "out"
    _write(out, OLD)
    _settled(out)
    probe_output_dir(out)
    with pytest.raises(OutputDirError, match=r"changed since lenssim wrote them \(meta.json\)"):
        with atomic_output_dir(out) as staging:
            atomic_write_bytes(staging / "meta.json", b'{"spp": 9}')
            (out / "meta.json").write_bytes(b'{"spp": 8}')  # between the first check and the swap
    assert (out / "meta.json").read_bytes() == b'{"spp": 8}'
    assert (out / "image.exr").read_bytes() == OLD["image.exr"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("exchange", [True, False], ids=["exchange", "two-renames"])
def test_a_same_size_edit_just_before_the_swap_is_not_hidden(tmp_path, monkeypatch, exchange):
    """The edit lands after the check under the lock (the ``swap`` pause), so only the check of
    the old set after the rename can see it: the swap is undone, the edit stays in place."""
    monkeypatch.setattr(atomic, "_USE_RENAMEAT2", exchange)
    out = tmp_path / "out"
    _write(out, OLD)
    _settled(out)
    probe_output_dir(out)

    def edit_at(phase):
        if phase == "swap":
            (out / "meta.json").write_bytes(b'{"spp": 8}')

    monkeypatch.setattr(atomic, "_test_pause", edit_at)
    with pytest.raises(OutputDirError, match="changed") as refused:
        with atomic_output_dir(out) as staging:
            atomic_write_bytes(staging / "meta.json", b'{"spp": 9}')
    print("refused:", refused.value)
    assert "meta.json" in str(refused.value)
    assert (out / "meta.json").read_bytes() == b'{"spp": 8}'
    assert (out / "image.exr").read_bytes() == OLD["image.exr"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_old_files_are_read_once_and_new_ones_not_read_back(tmp_path, monkeypatch):
    out = tmp_path / "out"
    _write(out, OLD)
    _settled(out)
    counting = _CountingHashlib()
    monkeypatch.setattr(atomic, "hashlib", counting)
    new = {"image.exr": os.urandom(60_000), "meta.json": b'{"spp": 16}'}
    probe_output_dir(out)  # as `lenssim render` does before rendering
    _write(out, new)
    old_bytes = sum(map(len, OLD.values()))
    print(f"read {counting.read_bytes} B of an old set of {old_bytes} B; {counting.memory_bytes} B in memory")
    # Before: the probe (twice), the check before the block, under the lock, after the swap and
    # before removal each read the old set (6x), and the marker read the new files back.
    assert counting.read_bytes == old_bytes
    assert counting.memory_bytes >= sum(map(len, new.values()))
    marker = json.loads((out / MARKER_NAME).read_text())
    assert marker["sha256"] == {n: hashlib.sha256(d).hexdigest() for n, d in new.items()}


def test_a_file_just_written_is_read_at_every_check(tmp_path, monkeypatch):
    """Within the racy window an edit may keep size, mtime and ctime: no digest is kept."""
    out = tmp_path / "out"
    _write(out, OLD)
    counting = _CountingHashlib()
    monkeypatch.setattr(atomic, "hashlib", counting)
    monkeypatch.setattr(atomic, "_RACY_NS", 3600 * 10**9)  # every file is "just written"
    assert check_replaceable(out) is None
    assert check_replaceable(out) is None
    assert counting.read_bytes == 2 * sum(map(len, OLD.values()))
