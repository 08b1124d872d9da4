"""Atomic output: a folder or file is replaced completely, or not at all."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from lenssim.io import atomic
from lenssim.io.atomic import MARKER_NAME, atomic_output_dir, atomic_write_bytes, atomic_write_text


class _Boom(Exception):
    """Raised inside a block to simulate a failed render."""


def _snapshot(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` (relative), with file bytes, or None for directories."""
    return {
        str(path.relative_to(root)): (path.read_bytes() if path.is_file() else None)
        for path in sorted(root.rglob("*"))
    }


def _make_old_output(final: Path) -> dict[str, bytes | None]:
    """A previous output (written by lenssim, so carrying its marker) and its snapshot."""
    with atomic_output_dir(final) as staging:
        (staging / "image.exr").write_bytes(b"old exr \x00\x01")
        (staging / "raw.png").write_bytes(b"old png")
        (staging / "meta.json").write_text('{"old": true}\n')
    return _snapshot(final)


def _files(root: Path) -> dict[str, bytes | None]:
    """The snapshot without lenssim's markers."""
    return {k: v for k, v in _snapshot(root).items() if Path(k).name != MARKER_NAME}


def test_success_replaces_old_contents_entirely(tmp_path):
    final = tmp_path / "out"
    _make_old_output(final)

    with atomic_output_dir(final) as staging:
        (staging / "image.exr").write_bytes(b"new exr")
        (staging / "meta.json").write_text("{}\n")

    # raw.png was not part of the new output: it must be gone.
    assert _files(final) == {"image.exr": b"new exr", "meta.json": b"{}\n"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_staging_dir_is_a_hidden_sibling_of_the_final_dir(tmp_path):
    final = tmp_path / "out"
    with atomic_output_dir(final) as staging:
        assert staging.parent == final.absolute().parent
        assert staging.name.startswith(f".out.tmp-{os.getpid()}.")
        assert staging.is_dir() and [p.name for p in staging.iterdir()] == [MARKER_NAME]
        assert not final.exists()
    assert final.is_dir()


def test_published_dir_has_ordinary_permissions(tmp_path):
    # mkdtemp creates 0o700 folders; the output must look like one made by mkdir.
    final = tmp_path / "out"
    with atomic_output_dir(final):
        pass
    reference = tmp_path / "reference"
    reference.mkdir()
    assert stat.S_IMODE(final.stat().st_mode) == stat.S_IMODE(reference.stat().st_mode)


def test_failure_mid_block_leaves_old_contents_byte_identical(tmp_path):
    final = tmp_path / "out"
    before = _make_old_output(final)

    with pytest.raises(_Boom), atomic_output_dir(final) as staging:
        (staging / "image.exr").write_bytes(b"half-written")
        raise _Boom

    assert _snapshot(final) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temp or backup dirs


def test_keyboard_interrupt_mid_block_is_cleaned_up_and_reraised(tmp_path):
    final = tmp_path / "out"
    before = _make_old_output(final)

    with pytest.raises(KeyboardInterrupt), atomic_output_dir(final) as staging:
        (staging / "image.exr").write_bytes(b"half-written")
        raise KeyboardInterrupt

    assert _snapshot(final) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_failure_when_folder_did_not_exist_leaves_nothing_at_all(tmp_path):
    final = tmp_path / "renders" / "scene" / "out"

    with pytest.raises(_Boom), atomic_output_dir(final) as staging:
        (staging / "image.exr").write_bytes(b"half-written")
        raise _Boom

    assert list(tmp_path.iterdir()) == []


def test_success_creates_missing_parents(tmp_path):
    final = tmp_path / "renders" / "scene" / "out"
    with atomic_output_dir(final) as staging:
        (staging / "meta.json").write_text("a")
    assert _files(tmp_path / "renders") == {
        "scene": None,
        "scene/out": None,
        "scene/out/meta.json": b"a",
    }


def test_parents_are_not_created_before_the_block_is_entered(tmp_path):
    final = tmp_path / "renders" / "out"
    manager = atomic_output_dir(final)
    assert not (tmp_path / "renders").exists()
    with manager:
        assert (tmp_path / "renders").is_dir()


def test_final_path_that_is_a_file_is_refused_untouched(tmp_path):
    final = tmp_path / "out"
    final.write_bytes(b"not a folder")
    with pytest.raises(NotADirectoryError), atomic_output_dir(final):
        pytest.fail("the block must not run")
    assert final.read_bytes() == b"not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_atomic_write_bytes_replaces_file(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    atomic_write_bytes(target, b"new \x00 bytes")
    assert target.read_bytes() == b"new \x00 bytes"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.bin"]


def test_atomic_write_text_writes_utf8_without_newline_translation(tmp_path):
    target = tmp_path / "note.txt"
    atomic_write_text(target, "pitch 3.45 µm\nline 2\n")
    assert target.read_bytes() == "pitch 3.45 µm\nline 2\n".encode()


def test_atomic_write_keeps_permissions_of_a_new_file_ordinary(tmp_path):
    # mkstemp creates 0o600 files; a new output must look like one made by open().
    target = tmp_path / "new.bin"
    atomic_write_bytes(target, b"x")
    reference = tmp_path / "reference.bin"
    reference.write_bytes(b"x")
    assert stat.S_IMODE(target.stat().st_mode) == stat.S_IMODE(reference.stat().st_mode)


def test_atomic_write_keeps_permissions_of_the_replaced_file(tmp_path):
    target = tmp_path / "exec.sh"
    target.write_bytes(b"old")
    os.chmod(target, 0o750)
    atomic_write_bytes(target, b"new")
    assert stat.S_IMODE(target.stat().st_mode) == 0o750


def test_atomic_file_write_error_leaves_no_temp_file_and_old_contents(tmp_path, monkeypatch):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")

    def failing_fsync(fd):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="simulated"):
        atomic_write_bytes(target, b"new")

    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.bin"]


def test_atomic_file_write_error_in_new_folder_leaves_nothing(tmp_path, monkeypatch):
    def failing_replace(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(tmp_path / "a" / "b" / "note.txt", "text")

    assert list(tmp_path.iterdir()) == []


def test_failed_swap_restores_old_contents(tmp_path, monkeypatch):
    """Where renameat2 is missing (two renames), a refused second rename puts the old folder back."""
    monkeypatch.setattr(atomic, "_USE_RENAMEAT2", False)
    final = tmp_path / "out"
    before = _make_old_output(final)
    real_rename = os.rename
    calls = []

    def rename_failing_on_publish(src, dst):
        calls.append((Path(src).name, Path(dst).name))
        if Path(dst) == final.absolute() and Path(src).name.startswith(".out.tmp-"):
            raise OSError("rename refused (simulated)")
        real_rename(src, dst)

    monkeypatch.setattr(os, "rename", rename_failing_on_publish)
    with pytest.raises(OSError, match="simulated"), atomic_output_dir(final) as staging:
        (staging / "image.exr").write_bytes(b"new")

    assert len(calls) == 3  # final -> backup, staging -> final (refused), backup -> final
    assert _snapshot(final) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_swap_is_one_exchange_on_linux(tmp_path, monkeypatch):
    """With renameat2 the folder is never renamed away: no os.rename at all replaces it."""
    if not atomic._USE_RENAMEAT2:
        pytest.skip("renameat2 is Linux-only")
    a, b = tmp_path / "probe-a", tmp_path / "probe-b"
    a.mkdir()
    b.mkdir()
    if not atomic._renameat2(a, b, atomic._RENAME_EXCHANGE):
        pytest.skip(f"this filesystem ({tmp_path}) refuses RENAME_EXCHANGE: the two-rename scheme is used")
    a.rmdir()
    b.rmdir()
    final = tmp_path / "out"
    _make_old_output(final)
    calls = []
    monkeypatch.setattr(os, "rename", lambda *a: calls.append(a))
    with atomic_output_dir(final) as staging:
        (staging / "image.exr").write_bytes(b"new")
    assert calls == []
    assert _files(final) == {"image.exr": b"new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_both_swap_schemes_install_the_new_set_and_remove_the_old(tmp_path, monkeypatch, exchange):
    if exchange and not atomic._USE_RENAMEAT2:
        pytest.skip("renameat2 is Linux-only")
    monkeypatch.setattr(atomic, "_USE_RENAMEAT2", exchange)
    final = tmp_path / "out"
    _make_old_output(final)
    installed = []
    with atomic_output_dir(final, on_installed=installed.append) as staging:
        (staging / "meta.json").write_text("new")
    assert installed == [final.absolute()]
    assert _files(final) == {"meta.json": b"new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_on_installed_must_be_callable_and_is_checked_before_anything_is_made(tmp_path):
    final = tmp_path / "renders" / "out"
    with pytest.raises(TypeError, match="on_installed must be callable or None, not int"):
        with atomic_output_dir(final, on_installed=5):
            pytest.fail("the block must not run")
    assert list(tmp_path.iterdir()) == []


def test_a_failing_on_installed_still_removes_the_old_set(tmp_path):
    """The callback runs after the swap: the new set is installed; the old set must not be left
    in the hidden staging folder when the callback raises, and the error reaches the caller."""
    final = tmp_path / "out"
    _make_old_output(final)

    def fails(path):
        raise _Boom("callback failed")

    with (
        pytest.raises(_Boom, match="callback failed"),
        atomic_output_dir(final, on_installed=fails) as staging,
    ):
        (staging / "image.exr").write_bytes(b"new")
    assert _files(final) == {"image.exr": b"new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def _dead_owner() -> str:
    """``PID.START`` of a process that has exited (a child reaped just now)."""
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    return f"{int(proc.stdout)}.12345"


def _first_marker_bytes(tmp_path: Path) -> bytes:
    """The exact bytes of the 'staging' marker a run writes first (by lenssim's own writer)."""
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    atomic._write_marker(scratch, {}, "staging")
    data = (scratch / MARKER_NAME).read_bytes()
    (scratch / MARKER_NAME).unlink()
    scratch.rmdir()
    return data


def test_staging_folder_killed_while_writing_its_first_marker_is_cleaned(tmp_path):
    """attack5 #3: SIGKILL between ``staging.mkdir`` and the rename of the first marker leaves the
    staging folder with only the marker's ``mkstemp`` file (empty: killed right after mkstemp; or
    holding the whole marker: killed before ``os.replace``). The next run into the folder removes
    both; an unmarked staging folder holding anything else (other bytes under the same temporary
    name, or another file beside it) is left untouched, as before."""
    out = tmp_path / "out"
    marker_bytes = _first_marker_bytes(tmp_path)
    owner = _dead_owner()
    after_mkstemp = tmp_path / f".out.tmp-{owner}-deadbeef"
    after_mkstemp.mkdir()
    (after_mkstemp / f".{MARKER_NAME}.tmp-abcd1234").write_bytes(b"")
    before_rename = tmp_path / f".out.tmp-{owner}-cafebabe"
    before_rename.mkdir()
    (before_rename / f".{MARKER_NAME}.tmp-x_9Qz0k1").write_bytes(marker_bytes)
    probe = tmp_path / f".out.tmp-{owner}-probe1a2b3c"  # probe_output_dir's folder, same window
    probe.mkdir()
    (probe / f".{MARKER_NAME}.tmp-p0p0p0p0").write_bytes(b"")
    # Not provably lenssim's: kept, whatever their names say.
    other_bytes = tmp_path / f".out.tmp-{owner}-0000aaaa"
    other_bytes.mkdir()
    (other_bytes / f".{MARKER_NAME}.tmp-abcd1234").write_bytes(b"my notes\n")
    extra_file = tmp_path / f".out.tmp-{owner}-0000bbbb"
    extra_file.mkdir()
    (extra_file / f".{MARKER_NAME}.tmp-abcd1234").write_bytes(b"")
    (extra_file / "notes.txt").write_bytes(b"")
    complete_marker = tmp_path / f".out.tmp-{owner}-0000cccc"  # a 'complete' marker: not the first
    complete_marker.mkdir()
    (complete_marker / f".{MARKER_NAME}.tmp-abcd1234").write_bytes(
        marker_bytes.replace(b'"staging"', b'"complete"')
    )
    not_staging_name = tmp_path / ".out.tmp-notanowner"  # no PID.START: never a staging folder
    not_staging_name.mkdir()
    (not_staging_name / f".{MARKER_NAME}.tmp-abcd1234").write_bytes(b"")
    kept = [other_bytes, extra_file, complete_marker, not_staging_name]
    kept_before = {p.name: _snapshot(p) for p in kept}

    with atomic_output_dir(out) as staging:
        (staging / "image.exr").write_bytes(b"new")

    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted(["out", *(p.name for p in kept)]), left
    assert {p.name: _snapshot(p) for p in kept} == kept_before
    assert (out / "image.exr").read_bytes() == b"new"


def test_sweep_step_staging_folder_killed_while_writing_its_first_marker_is_cleaned(tmp_path):
    """The same window inside a killed sweep's staging folder (a step's ``.NNN.tmp-*`` folder)."""
    owner = _dead_owner()
    sweep_staging = tmp_path / f".sw.tmp-{owner}-deadbeef"
    sweep_staging.mkdir()
    atomic._write_marker(sweep_staging, {}, "staging")
    step = sweep_staging / f".000.tmp-{owner}-0a1b2c3d"
    step.mkdir()
    (step / f".{MARKER_NAME}.tmp-abcd1234").write_bytes(b"")
    with atomic_output_dir(tmp_path / "sw") as staging:
        (staging / "index.json").write_bytes(b"{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sw"]
