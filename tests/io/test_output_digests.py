"""The marker's SHA-256 checks read each file once per change (lenssim/io/atomic.py ``_sha256``),
or not at all where the marker recorded the file settled (``_settled_stats``), and a same-size
edit made at any point between the probe and the swap, or right after the install, is still
refused, as when every check read every file again (docs/outputs.md)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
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


#: statfs(2) f_type values (include/uapi/linux/magic.h): one filesystem whose ctime is a
#: kernel-maintained change time, and ones where it is not.
EXT4 = 0xEF53
UNTRUSTED = {
    "vfat": 0x4D44,  # MSDOS_SUPER_MAGIC: ctime is the creation time
    "exfat": 0x2011BAB0,
    "fuse": 0x65735546,  # sshfs: ctime = mtime
    "nfs": 0x6969,
    "cifs": 0xFF534D42,
    "smb2": 0xFE534D42,
    "unknown": None,  # statfs failed, or not Linux
}


@pytest.fixture(autouse=True)
def _on_ext4(monkeypatch):
    """These tests show the fast path where it applies (whatever holds pytest's tmp_path); the
    ones about other filesystems patch the type again."""
    monkeypatch.setattr(atomic, "_filesystem_magic", lambda target: EXT4)


def _write(out: Path, files: dict[str, bytes], *, settle: bool = False) -> None:
    with atomic_output_dir(out) as staging:
        for name, data in files.items():
            atomic_write_bytes(staging / name, data)
        if settle:
            _clock_past_ctimes(staging)


def _clock_past_ctimes(staging: Path) -> None:
    """Wait, before the marker is written, until the filesystem's clock (the ctime of a fresh
    file, ``_filesystem_now_ns``) is past every staged file's ctime: with coarse timestamps
    (Linux before 6.13: one jiffy) all of them may otherwise share the marker's tick and none be
    recorded settled."""
    newest = max(p.stat().st_ctime_ns for p in staging.iterdir())
    deadline = time.monotonic() + 5.0
    while atomic._filesystem_now_ns(staging) <= newest:
        assert time.monotonic() < deadline, "the filesystem's clock did not move in 5 s"
        time.sleep(0.002)


def _ctime_frozen(monkeypatch) -> None:
    """As a filesystem shows a file whose "ctime" is not a change time (vfat/exfat: the creation
    time; sshfs: the mtime): an edit that restores the mtime keeps the whole key."""
    monkeypatch.setattr(atomic, "_stat_key", lambda st: (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, 0))


def _edit_keeping_mtime(path: Path, data: bytes) -> None:
    """A same-size edit in place, then the old mtime put back (``cp -p``, ``rsync -t --inplace``)."""
    before = path.stat()
    assert len(data) == before.st_size
    with open(path, "r+b") as handle:
        handle.write(data)
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))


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


def _count_hashing(monkeypatch) -> _CountingHashlib:
    """Count what lenssim.io.atomic hashes, whether it imports hashlib with the module or in the
    functions that hash."""
    counting = _CountingHashlib()
    monkeypatch.setattr(atomic, "hashlib", counting, raising=False)
    monkeypatch.setitem(sys.modules, "hashlib", counting)
    return counting


def _forget(out: Path, *, stat: bool = True, boot_id: str | None = None) -> None:
    """As a later process sees the folder: no digest known in memory; ``stat=False`` drops the
    marker's record of settled files, ``boot_id`` rewrites the boot that wrote it."""
    atomic._VERIFIED.clear()
    marker = json.loads((out / MARKER_NAME).read_text())
    if not stat:
        marker.pop("stat", None)
    if boot_id is not None:
        marker["owner"]["boot_id"] = boot_id
    (out / MARKER_NAME).write_text(json.dumps(marker))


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
    """A marker without settled keys (written before they were recorded): read once."""
    out = tmp_path / "out"
    _write(out, OLD)
    _settled(out)
    _forget(out, stat=False)
    counting = _count_hashing(monkeypatch)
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
    _forget(out, stat=False)
    counting = _count_hashing(monkeypatch)
    monkeypatch.setattr(atomic, "_RACY_NS", 3600 * 10**9)  # every file is "just written"
    assert check_replaceable(out) is None
    assert check_replaceable(out) is None
    assert counting.read_bytes == 2 * sum(map(len, OLD.values()))


def test_settled_files_are_not_read_by_a_later_run_of_the_same_boot(tmp_path, monkeypatch):
    """The marker records each file's key (device, inode, size, mtime, ctime) where the file's
    ctime is older than the filesystem's clock at the marker: a later change would move it."""
    out = tmp_path / "out"
    _write(out, OLD, settle=True)
    marker = json.loads((out / MARKER_NAME).read_text())
    assert set(marker["stat"]) == set(OLD)
    for name in marker["stat"]:
        st = (out / name).stat()
        assert marker["stat"][name] == [st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns]
    _forget(out)
    counting = _count_hashing(monkeypatch)
    assert check_replaceable(out) is None
    print(f"read {counting.read_bytes} B of {sum(map(len, OLD.values()))} B")
    assert counting.read_bytes == 0


@pytest.mark.parametrize("magic", UNTRUSTED.values(), ids=UNTRUSTED.keys())
def test_no_key_is_recorded_where_ctime_is_not_a_change_time(tmp_path, monkeypatch, magic):
    monkeypatch.setattr(atomic, "_filesystem_magic", lambda target: magic)
    out = tmp_path / "out"
    _write(out, OLD, settle=True)
    assert "stat" not in json.loads((out / MARKER_NAME).read_text())


@pytest.mark.parametrize("moved", [False, True], ids=["written-there", "moved-there"])
@pytest.mark.parametrize("fs", ["vfat", "fuse", "nfs"])
def test_a_same_size_edit_keeping_the_key_is_refused_where_ctime_is_not_trusted(
    tmp_path, monkeypatch, fs, moved
):
    """On vfat, sshfs or NFS an edit that puts the mtime back can keep (device, inode, size,
    mtime, ctime): the file must be read, found changed, and kept; ``moved``: the folder was
    written on ext4 (its marker records the keys), then copied or moved there."""
    _ctime_frozen(monkeypatch)
    if not moved:
        monkeypatch.setattr(atomic, "_filesystem_magic", lambda target: UNTRUSTED[fs])
    out = tmp_path / "out"
    _write(out, OLD, settle=True)
    probe_output_dir(out)  # as `lenssim render` does before rendering: every digest checked
    if moved:
        _forget(out)
        monkeypatch.setattr(atomic, "_filesystem_magic", lambda target: UNTRUSTED[fs])
    key = atomic._stat_key((out / "meta.json").stat())
    _edit_keeping_mtime(out / "meta.json", b'{"spp": 8}')
    assert atomic._stat_key((out / "meta.json").stat()) == key  # what such a filesystem shows
    with pytest.raises(OutputDirError, match=r"changed since lenssim wrote them \(meta.json\)"):
        with atomic_output_dir(out):
            pytest.fail("the block must not run")
    assert (out / "meta.json").read_bytes() == b'{"spp": 8}'
    assert (out / "image.exr").read_bytes() == OLD["image.exr"]


def test_the_filesystem_type_is_the_one_statfs_reports(tmp_path, monkeypatch):
    """``_filesystem_magic`` (statfs/fstatfs through ctypes) against coreutils' ``stat -f``."""
    monkeypatch.undo()  # the real detection, not the autouse fixture's
    if not sys.platform.startswith("linux"):
        assert atomic._filesystem_magic(tmp_path) is None
        return
    shown = subprocess.run(
        ["stat", "-f", "-c", "%t", str(tmp_path)], capture_output=True, text=True, check=True
    ).stdout.strip()
    print(f"{tmp_path}: f_type 0x{shown}, trusted {atomic._ctime_trusted(tmp_path)}")
    assert atomic._filesystem_magic(tmp_path) == int(shown, 16)
    fd = os.open(tmp_path, os.O_RDONLY)
    try:
        assert atomic._filesystem_magic(fd) == int(shown, 16)
    finally:
        os.close(fd)
    assert atomic._filesystem_magic(tmp_path / "missing") is None
    assert atomic._filesystem_magic("/proc") == 0x9FA0  # PROC_SUPER_MAGIC
    assert not atomic._ctime_trusted("/proc")


def test_a_marker_of_another_boot_is_read_again(tmp_path, monkeypatch):
    """After a restart a crash may have lost a change's timestamps (lazytime): every file is read."""
    out = tmp_path / "out"
    _write(out, OLD)
    _forget(out, boot_id="another-boot")
    counting = _count_hashing(monkeypatch)
    assert check_replaceable(out) is None
    assert counting.read_bytes == sum(map(len, OLD.values()))


def test_a_file_changed_in_the_markers_tick_is_not_recorded(tmp_path, monkeypatch):
    """A file whose ctime is not older than the filesystem's clock at the marker could change
    again with the same ctime: it is left out of ``stat`` and read by the next run."""
    monkeypatch.setattr(atomic, "_filesystem_now_ns", lambda folder: 0)
    out = tmp_path / "out"
    _write(out, OLD)
    assert "stat" not in json.loads((out / MARKER_NAME).read_text())


@pytest.mark.parametrize("round_", range(5))
def test_a_same_size_edit_right_after_the_install_is_refused(tmp_path, round_):
    """No wait: the edit lands in the same timestamp tick as the marker, or later; either way
    after the clock the settled keys were judged by, so the ctime moves and the file is read."""
    out = tmp_path / "out"
    _write(out, OLD)
    (out / "meta.json").write_bytes(b'{"spp": 8}')  # same size as b'{"spp": 4}'
    atomic._VERIFIED.clear()
    assert "changed since lenssim wrote them (meta.json)" in check_replaceable(out)


@pytest.mark.parametrize(
    "stat",
    [
        {"meta.json": [1, 2, 3, 4]},  # four numbers, not five
        {"meta.json": [1, 2, 3, 4, "5"]},
        {"thesis.txt": [1, 2, 3, 4, 5]},  # a file the marker does not hash
        ["meta.json"],
    ],
    ids=["short", "text", "unlisted", "list"],
)
def test_a_marker_with_a_malformed_stat_record_is_not_lenssims(tmp_path, stat):
    out = tmp_path / "out"
    _write(out, OLD)
    marker = json.loads((out / MARKER_NAME).read_text())
    marker["stat"] = stat
    (out / MARKER_NAME).write_text(json.dumps(marker))
    assert "no .lenssim marker" in check_replaceable(out)
