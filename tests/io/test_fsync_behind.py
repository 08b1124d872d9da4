"""Files written into a staging folder are fsync'd in the background (lenssim/io/atomic.py
``_fsync_behind``): each exactly once, all of them before the marker calls the set complete and
the folder is swapped; a failed fsync names its file and leaves the old folder as it was."""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest

from lenssim.io import atomic, outputs
from lenssim.io.atomic import MARKER_NAME, atomic_output_dir, atomic_write_bytes
from lenssim.io.exr import write_exr


def _name(fd: int) -> str:
    """The file an fd is open on, by its output name (before or after its rename)."""
    name = os.readlink(f"/proc/self/fd/{fd}").rsplit("/", 1)[-1]
    return name[1:].split(".tmp-")[0] if name.startswith(".") and ".tmp-" in name else name


def test_each_file_is_fsynced_once_before_the_marker_is_complete(tmp_path, monkeypatch):
    events: list[str] = []
    real_fsync, real_marker = os.fsync, atomic._write_marker

    def fsync(fd):  # recorded once done: "before" means durable before
        real_fsync(fd)
        events.append(f"fsync {_name(fd)}")

    def marker(folder, files, state, *args, **kwargs):
        events.append(f"marker {state}")
        real_marker(folder, files, state, *args, **kwargs)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(atomic, "_write_marker", marker)
    out = tmp_path / "out"
    with atomic_output_dir(out) as staging:
        atomic_write_bytes(staging / "image.exr", b"x" * 100_000)
        atomic_write_bytes(staging / "meta.json", b"{}")
    print(events)
    complete = events.index("marker complete")
    for name in ("image.exr", "meta.json"):
        synced = [i for i, e in enumerate(events) if e == f"fsync {name}"]
        assert len(synced) == 1 and synced[0] < complete, (name, events)
    # The complete marker's data, then the staging folder's entries, then the parent after the swap.
    assert events[complete + 1 :] == ["fsync .lenssim", "fsync out", f"fsync {tmp_path.name}"], events
    assert sorted(p.name for p in out.iterdir()) == [MARKER_NAME, "image.exr", "meta.json"]


def test_a_failed_background_fsync_names_the_file_and_keeps_the_old_folder(tmp_path, monkeypatch):
    out = tmp_path / "out"
    with atomic_output_dir(out) as staging:
        atomic_write_bytes(staging / "image.exr", b"old")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_fsync = os.fsync

    def fsync(fd):
        if _name(fd) == "image.exr":
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(outputs.OutputError) as failed:
        with atomic_output_dir(out) as staging, outputs._Writer(staging, out, 10**6) as write:
            write("image.exr", lambda p: write_exr(p, np.zeros((4, 4, 3))))
            write("meta.json", lambda p: atomic_write_bytes(p, b"{}"))
    print("failed:", failed.value)
    assert str(failed.value).startswith(f"{out / 'image.exr'}: could not be written: no space left")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_forked_child_writes_an_output_folder_after_its_parent_did(tmp_path):
    """The background thread does not survive a fork: the child starts its own."""
    with atomic_output_dir(tmp_path / "parent") as staging:
        atomic_write_bytes(staging / "meta.json", b"{}")
    pid = os.fork()
    if pid == 0:  # the child: exit status 0 only if its folder was written
        try:
            with atomic_output_dir(tmp_path / "child") as staging:
                atomic_write_bytes(staging / "meta.json", b"{}")
            os._exit(0)
        except BaseException:
            os._exit(1)
    import time

    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.02)
    else:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        pytest.fail("the child hung waiting for its fsyncs")
    assert os.waitstatus_to_exitcode(status) == 0
    assert (tmp_path / "child" / "meta.json").read_bytes() == b"{}"
