"""Output folders: only a previous lenssim output (its marker matching its contents) is replaced,
stale staging folders of killed runs are cleaned, and impossible folders are refused up front."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lenssim.io import atomic
from lenssim.io.atomic import (
    MARKER_NAME,
    OutputDirError,
    atomic_output_dir,
    check_replaceable,
    probe_output_dir,
)


def _write_output(final: Path, files: dict[str, bytes]) -> None:
    with atomic_output_dir(final) as staging:
        for name, data in files.items():
            (staging / name).write_bytes(data)


def _tree(root: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))
    }


def _dead_pid() -> int:
    """The PID of a process that has exited (a child reaped just now)."""
    proc = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    return int(proc.stdout)


def test_folder_named_like_outputs_without_marker_is_refused_untouched(tmp_path):
    """The reported data loss: image.exr/precious.txt merely carries lenssim's file names."""
    out = tmp_path / "v"
    (out / "image.exr").mkdir(parents=True)
    (out / "image.exr" / "precious.txt").write_text("x")
    before = _tree(tmp_path)
    assert "no .lenssim marker" in check_replaceable(out)
    with pytest.raises(OutputDirError, match="lenssim did not write"), atomic_output_dir(out):
        pytest.fail("the block must not run")
    with pytest.raises(OutputDirError):
        probe_output_dir(out)
    assert _tree(tmp_path) == before


@pytest.mark.parametrize(
    "tamper, reason",
    [
        (lambda d: (d / "notes.txt").write_text("mine"), "did not write (notes.txt)"),
        (lambda d: (d / "sub").mkdir(), "not files lenssim wrote (sub)"),
        (lambda d: (d / "image.exr").write_bytes(b"edited, longer"), "changed since"),
        (lambda d: (d / "meta.json").unlink(), "lacks files"),
        (lambda d: (d / MARKER_NAME).write_text("{not json"), "no .lenssim marker"),
    ],
    ids=["extra-file", "sub-directory", "size-changed", "file-missing", "garbled-marker"],
)
def test_output_whose_marker_does_not_match_is_refused_untouched(tmp_path, tamper, reason):
    out = tmp_path / "out"
    _write_output(out, {"image.exr": b"exr", "meta.json": b"{}"})
    assert check_replaceable(out) is None
    tamper(out)
    before = _tree(tmp_path)
    assert reason in check_replaceable(out)
    with pytest.raises(OutputDirError), atomic_output_dir(out):
        pytest.fail("the block must not run")
    assert _tree(tmp_path) == before


def test_empty_folder_and_previous_output_are_replaced(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    _write_output(empty, {"image.exr": b"1"})
    _write_output(empty, {"image.png": b"2"})
    assert sorted(p.name for p in empty.iterdir()) == [MARKER_NAME, "image.png"]
    marker = json.loads((empty / MARKER_NAME).read_text())
    assert marker["files"] == {"image.png": 1} and marker["owner"]["pid"] == os.getpid()


def test_symlinked_output_is_followed_and_stays_a_link(tmp_path):
    target = tmp_path / "renders" / "real"
    _write_output(target, {"image.exr": b"old"})
    link = tmp_path / "latest"
    link.symlink_to(target)
    _write_output(link, {"image.exr": b"new"})
    assert link.is_symlink() and link.resolve() == target.resolve()
    assert (target / "image.exr").read_bytes() == b"new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["latest", "renders"]
    assert sorted(p.name for p in target.parent.iterdir()) == ["real"]


def test_symlink_loop_is_refused(tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    with pytest.raises(OutputDirError, match="does not resolve"):
        probe_output_dir(tmp_path / "a")


def _stale(
    parent: Path, name: str, kind: str, pid: int, start: str, files: dict[str, bytes], state: str
) -> Path:
    folder = parent / f".{name}.{kind}-{pid}.{start}-deadbeef"
    folder.mkdir()
    for fname, data in files.items():
        (folder / fname).write_bytes(data)
    listed = {f: len(d) for f, d in files.items()} if state == "complete" else {}
    (folder / MARKER_NAME).write_text(
        json.dumps({"lenssim_output": 1, "state": state, "files": listed, "owner": {"pid": pid}})
    )
    return folder


def test_next_run_removes_staging_folders_of_dead_runs(tmp_path):
    out = tmp_path / "out"
    _write_output(out, {"image.exr": b"old"})
    dead = _dead_pid()
    half = _stale(
        tmp_path, "out", "tmp", dead, "1", {"image.exr": b"half", ".meta.json.tmp-x1": b""}, "staging"
    )
    old = _stale(tmp_path, "out", "old", dead, "1", {"image.exr": b"older"}, "complete")
    probe_output_dir(out)
    assert not half.exists() and not old.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_staging_folder_of_a_live_run_is_kept(tmp_path):
    """The parent of this process is alive; its staging folder (by name) must survive."""
    ppid = os.getppid()
    live = _stale(
        tmp_path, "out", "tmp", ppid, atomic._start_ticks(ppid) or "0", {"image.exr": b"x"}, "staging"
    )
    probe_output_dir(tmp_path / "out")
    _write_output(tmp_path / "out", {"image.exr": b"new"})
    assert live.is_dir() and (live / "image.exr").read_bytes() == b"x"


def test_reused_pid_does_not_make_a_stale_folder_live(tmp_path):
    """Same PID, different start time: another process now, so the folder is stale."""
    ppid = os.getppid()
    stale = _stale(tmp_path, "out", "tmp", ppid, "1", {"image.exr": b"x"}, "staging")
    probe_output_dir(tmp_path / "out")
    assert not stale.exists()


def test_stale_folder_holding_a_users_file_is_never_removed(tmp_path):
    stale = _stale(tmp_path, "out", "tmp", _dead_pid(), "1", {"notes.txt": b"mine"}, "staging")
    (tmp_path / ".out.tmp-12.34-nomarker").mkdir()
    (tmp_path / ".out.tmp-12.34-nomarker" / "image.exr").write_bytes(b"?")
    probe_output_dir(tmp_path / "out")
    _write_output(tmp_path / "out", {"image.exr": b"new"})
    assert (stale / "notes.txt").read_bytes() == b"mine"
    assert (tmp_path / ".out.tmp-12.34-nomarker" / "image.exr").exists()


def test_backup_stranded_between_two_renames_is_restored(tmp_path):
    """The fallback scheme killed between its renames leaves no folder: the next run puts it back."""
    backup = _stale(tmp_path, "out", "old", _dead_pid(), "1", {"image.exr": b"previous"}, "complete")
    probe_output_dir(tmp_path / "out")
    assert not backup.exists()
    assert (tmp_path / "out" / "image.exr").read_bytes() == b"previous"


def test_folder_changed_during_the_block_is_refused_at_the_swap(tmp_path):
    out = tmp_path / "out"
    _write_output(out, {"image.exr": b"old"})
    with pytest.raises(OutputDirError, match="notes.txt"), atomic_output_dir(out) as staging:
        (staging / "image.exr").write_bytes(b"new")
        (out / "notes.txt").write_text("written while rendering")
    assert (out / "image.exr").read_bytes() == b"old" and (out / "notes.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize(
    "where, reason",
    [
        (lambda tmp: tmp / "afile" / "out", "is a file, not a folder"),
        (lambda tmp: tmp / "afile", "is a file; expected a folder"),
        (lambda tmp: Path("/proc/lenssim-nonexistent/out"), "cannot be written"),
        (lambda tmp: Path("/proc/self/out"), "cannot be written"),
    ],
    ids=["under-a-file", "a-file", "under-proc", "in-proc"],
)
def test_impossible_output_folder_is_refused_before_rendering(tmp_path, where, reason):
    (tmp_path / "afile").write_text("x")
    with pytest.raises(OutputDirError, match=reason):
        probe_output_dir(where(tmp_path))
    assert (tmp_path / "afile").read_text() == "x"


def test_probe_leaves_nothing_behind(tmp_path):
    probe_output_dir(tmp_path / "renders" / "a" / "out")
    assert list(tmp_path.iterdir()) == []


def test_read_only_parent_is_refused_before_rendering(tmp_path, monkeypatch):
    """Root ignores permission bits, so a read-only filesystem is simulated at mkdir."""
    import errno

    real_mkdir = Path.mkdir

    def read_only(self, *a, **k):
        if self.name.startswith(".out.tmp-"):
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return real_mkdir(self, *a, **k)

    monkeypatch.setattr(Path, "mkdir", read_only)
    with pytest.raises(OutputDirError, match=r"out cannot be written \(Read-only file system\)"):
        probe_output_dir(tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_stale_folder_of_another_machine_is_kept(tmp_path):
    """A marker naming another host (a folder shared over the network): its PID says nothing
    about a process there, so the folder is left, however dead the PID is here."""
    other = _stale(tmp_path, "out", "tmp", _dead_pid(), "1", {"image.exr": b"x"}, "staging")
    marker = json.loads((other / MARKER_NAME).read_text())
    marker["owner"]["host"] = "another-machine.example"
    (other / MARKER_NAME).write_text(json.dumps(marker))
    probe_output_dir(tmp_path / "out")
    assert (other / "image.exr").read_bytes() == b"x"
    marker["owner"]["host"] = __import__("socket").gethostname()  # this host, an earlier run
    (other / MARKER_NAME).write_text(json.dumps(marker))
    probe_output_dir(tmp_path / "out")
    assert not other.exists()


def test_a_file_appearing_after_the_check_is_never_deleted(tmp_path, monkeypatch):
    """Removing an old output deletes exactly the names the check approved: a user's file written
    between the check and the deletion survives, and so does the folder holding it."""
    out = tmp_path / "out"
    _write_output(out, {"image.exr": b"old"})
    judged = atomic._why_not_lenssims

    def judge_then_race(folder, **kw):
        verdict = judged(folder, **kw)
        (folder / "precious.txt").write_bytes(b"mine")  # appears just after the check
        return verdict

    monkeypatch.setattr(atomic, "_why_not_lenssims", judge_then_race)
    with pytest.warns(UserWarning, match="left"):
        atomic._remove_lenssims(out)
    assert (out / "precious.txt").read_bytes() == b"mine"


def test_marker_is_written_atomically(tmp_path, monkeypatch):
    """The marker goes through atomic_write_text: a kill mid-write leaves the old marker or none,
    never a truncated one that would make the folder unrecognisable."""
    written = []
    monkeypatch.setattr(atomic, "atomic_write_text", lambda path, text: written.append(Path(path).name))
    atomic._write_marker(tmp_path, {"image.exr": 3}, "complete")
    assert written == [MARKER_NAME]


def _forge_marker(folder: Path, files: dict[str, int], state: str = "complete") -> None:
    (folder / MARKER_NAME).write_text(
        json.dumps({"lenssim_output": 1, "state": state, "files": files, "owner": {}})
    )


def test_forged_marker_listing_a_users_file_is_refused_and_the_file_kept(tmp_path):
    """The reported data loss: a hand-written marker listing thesis.txt made lenssim delete it.
    Only lenssim's own output names (atomic.OUTPUT_FILES) make a marker lenssim's."""
    out = tmp_path / "f1"
    out.mkdir()
    (out / "thesis.txt").write_text("my thesis")  # 10 bytes, as the marker says
    _forge_marker(out, {"thesis.txt": 10})
    reason = check_replaceable(out)
    print("refused:", reason)
    assert reason is not None and "lenssim never writes (thesis.txt)" in reason
    with pytest.raises(OutputDirError, match="never writes"), atomic_output_dir(out):
        pytest.fail("the block must not run")
    with pytest.warns(UserWarning, match="left"):
        atomic._remove_lenssims(out)
    assert (out / "thesis.txt").read_text() == "my thesis"
    # The same forged marker in a stale staging folder of a dead run: not removed either.
    stale = tmp_path / f".f1.tmp-{_dead_pid()}.1-deadbeef"
    stale.mkdir()
    (stale / "thesis.txt").write_text("my thesis")
    _forge_marker(stale, {"thesis.txt": 10})
    probe_output_dir(tmp_path / "f1b")
    assert (stale / "thesis.txt").read_text() == "my thesis"


def test_a_same_size_edit_is_refused_by_its_content_hash(tmp_path):
    out = tmp_path / "ed"
    _write_output(out, {"meta.json": b'{"spp": 4}', "image.exr": b"exr"})
    marker = json.loads((out / MARKER_NAME).read_text())
    assert marker["files"] == {"image.exr": 3, "meta.json": 10}  # sizes, as documented
    assert set(marker["sha256"]) == {"image.exr", "meta.json"}
    (out / "meta.json").write_bytes(b'{"spp": 8}')  # the user's edit: same byte count
    before = _tree(tmp_path)
    reason = check_replaceable(out)
    print("refused:", reason)
    assert reason is not None and "changed since lenssim wrote them (meta.json)" in reason
    with pytest.raises(OutputDirError, match="changed since"), atomic_output_dir(out):
        pytest.fail("the block must not run")
    assert _tree(tmp_path) == before


def test_a_marker_without_hashes_is_judged_by_sizes(tmp_path):
    """Markers written before hashes were recorded stay replaceable when their sizes match."""
    out = tmp_path / "out"
    _write_output(out, {"image.exr": b"exr"})
    marker = json.loads((out / MARKER_NAME).read_text())
    del marker["sha256"]
    (out / MARKER_NAME).write_text(json.dumps(marker))
    (out / "image.exr").write_bytes(b"EXR")
    assert check_replaceable(out) is None
    (out / MARKER_NAME).write_text(json.dumps({**marker, "sha256": {"image.exr": "not hex"}}))
    assert "no .lenssim marker" in check_replaceable(out)  # a malformed hash table: not lenssim's


def test_half_removed_old_set_of_a_dead_run_is_cleaned(tmp_path):
    """A run killed while deleting the old set leaves a complete marker with some listed files
    gone: that remainder is lenssim's (nothing unlisted, sizes match) and the next run removes it."""
    out = tmp_path / "out"
    _write_output(out, {"image.exr": b"exr", "image.png": b"png", "meta.json": b"{}"})
    dead = _dead_pid()
    halves = []
    for kind, gone in (("tmp", "image.png"), ("old", "meta.json")):
        half = tmp_path / f".out.{kind}-{dead}.1-abcd"
        half.mkdir()
        for p in out.iterdir():
            (half / p.name).write_bytes(p.read_bytes())
        (half / gone).unlink()
        halves.append(half)
    kept = tmp_path / f".out.tmp-{dead}.1-keep"  # the same, but with a user's file in it
    kept.mkdir()
    for p in out.iterdir():
        (kept / p.name).write_bytes(p.read_bytes())
    (kept / "image.png").unlink()
    (kept / "notes.txt").write_text("mine")
    probe_output_dir(out)
    assert not any(h.exists() for h in halves)
    assert (kept / "notes.txt").read_text() == "mine"
    assert (out / "image.exr").read_bytes() == b"exr"


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_a_file_appearing_just_before_the_swap_is_not_hidden(tmp_path, monkeypatch, exchange):
    """A user's file written between the last check and the swap went into the hidden staging
    folder with the old set: now the swap is undone and the run fails, the file where it was put."""
    if exchange and not atomic._USE_RENAMEAT2:
        pytest.skip("renameat2 is Linux-only")
    monkeypatch.setattr(atomic, "_USE_RENAMEAT2", exchange)
    out = tmp_path / "a"
    _write_output(out, {"image.exr": b"old"})

    def race(phase):
        if phase == "swap":
            (out / "notes.txt").write_text("user data")

    monkeypatch.setattr(atomic, "_test_pause", race)
    with pytest.raises(OutputDirError, match="changed while lenssim replaced it") as caught:
        with atomic_output_dir(out) as staging:
            (staging / "image.exr").write_bytes(b"new")
    print(caught.value)
    assert "\n" not in str(caught.value) and str(caught.value).endswith("nothing was replaced")
    assert (out / "notes.txt").read_text() == "user data"
    assert (out / "image.exr").read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]


def test_replaced_empty_folder_keeps_its_mode_and_owner(tmp_path):
    """The folder itself is swapped: the new one gets the old one's mode (setgid) and owner."""
    out = tmp_path / "e1"
    out.mkdir()
    os.chmod(out, 0o2770)
    if os.geteuid() == 0:
        os.chown(out, 65534, 65534)
    before = out.stat()
    _write_output(out, {"image.exr": b"new"})
    after = out.stat()
    print(f"mode {after.st_mode:o}, owner {after.st_uid}:{after.st_gid}")
    assert (out / "image.exr").read_bytes() == b"new"
    assert after.st_mode == before.st_mode
    assert (after.st_uid, after.st_gid) == (before.st_uid, before.st_gid)


def test_the_current_folder_is_refused_before_rendering(tmp_path, monkeypatch):
    """``-o .`` would swap the shell's working directory away (leaving it in a deleted folder)."""
    here = tmp_path / "d4"
    (here / "sub").mkdir(parents=True)
    monkeypatch.chdir(here)
    with pytest.raises(OutputDirError, match="is the current folder"):
        probe_output_dir(".")
    monkeypatch.chdir(here / "sub")
    with pytest.raises(OutputDirError, match="a folder above the current one"):
        probe_output_dir(here)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d4"]


def test_a_mount_point_is_refused_before_rendering(tmp_path, monkeypatch):
    """A mount point cannot be renamed (EBUSY at the swap, after rendering): refused up front.
    Mounting needs privileges, so os.path.ismount is told which folder is one."""
    mnt = tmp_path / "mnt" / "small"
    mnt.mkdir(parents=True)
    real = os.path.ismount
    monkeypatch.setattr(os.path, "ismount", lambda p: Path(p) == mnt or real(p))
    with pytest.raises(OutputDirError, match="mount point, which cannot be replaced; choose a folder inside"):
        probe_output_dir(mnt)
    assert list(mnt.iterdir()) == []


def test_a_failed_exchange_back_keeps_the_users_file_and_says_where(tmp_path, monkeypatch):
    """If undoing the swap failed, the hidden folder holding the user's file must not be deleted
    as if it were our staging folder: the message names it instead."""
    if not atomic._USE_RENAMEAT2:
        pytest.skip("renameat2 is Linux-only")
    out = tmp_path / "a"
    _write_output(out, {"image.exr": b"old"})
    real = atomic._renameat2
    calls = []

    def second_exchange_fails(src, dst, flags):
        calls.append(flags)
        if len(calls) == 2:
            raise OSError(5, "Input/output error (simulated)")
        return real(src, dst, flags)

    monkeypatch.setattr(atomic, "_renameat2", second_exchange_fails)
    monkeypatch.setattr(atomic, "_test_pause", lambda p: p == "swap" and (out / "notes.txt").write_text("x"))
    with pytest.raises(
        OutputDirError, match="the new outputs are installed and the previous contents"
    ) as caught:
        with atomic_output_dir(out) as staging:
            (staging / "image.exr").write_bytes(b"new")
    print(caught.value)
    if not calls or calls[0] != atomic._RENAME_EXCHANGE:
        pytest.skip("this filesystem refuses RENAME_EXCHANGE")
    hidden = [p for p in tmp_path.iterdir() if p.name.startswith(".a.tmp-")]
    assert len(hidden) == 1 and str(hidden[0]) in str(caught.value)
    assert (hidden[0] / "notes.txt").read_text() == "x" and (hidden[0] / "image.exr").read_bytes() == b"old"
    assert (out / "image.exr").read_bytes() == b"new"


def test_a_parent_removed_during_the_probe_is_named_as_such(tmp_path, monkeypatch):
    """Concurrent runs into ``a`` and ``a/b``: the folder ``a`` may vanish under the probe of
    ``a/b``; that said "No such file or directory", as if the path could never be written."""
    out = tmp_path / "a" / "b"

    def parent_vanishes(final):
        final.parent.rmdir()

    monkeypatch.setattr(atomic, "_recover_and_clean", parent_vanishes)
    with pytest.raises(
        OutputDirError, match=r"its folder .*a was removed or replaced while lenssim checked it"
    ):
        probe_output_dir(out)
