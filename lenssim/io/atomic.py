"""Atomic writes: a reader sees the old output or the new one, never half of either.

Two granularities are offered:

* :func:`atomic_write_bytes` / :func:`atomic_write_text` for one file: the data go to a hidden
  temporary file in the destination's directory, are flushed and fsync'ed, and the temporary file is
  moved over the destination with :func:`os.replace` (atomic on POSIX and on Windows when both
  names are on one filesystem, which a shared directory guarantees).
* :func:`atomic_output_dir` for a whole output folder (EXR + PNG + meta.json of one render): the
  block writes into a fresh hidden sibling directory, and only a block that completes swaps it in
  place of the old folder. The rules it follows (which folders may be replaced, the ``.lenssim``
  marker, locking, the atomic exchange and what is guaranteed where) are in ``docs/outputs.md``.

Never deleting a user's data is the first rule: a folder is replaced only when it is empty or when
its ``.lenssim`` marker lists exactly the files in it (lenssim's own names only), with their sizes
and hashes; lenssim removes only files that such a marker names, and hidden staging folders only
when their owner process is gone.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

# socket (the marker's host), uuid (staging names) and concurrent.futures (the background fsync
# thread, with logging) are imported by the functions that write an output: `lenssim info`
# imports this module through lenssim.io and writes nothing (~7 ms; tests/test_startup.py).
if TYPE_CHECKING:
    from concurrent.futures import Future, ThreadPoolExecutor

__all__ = [
    "MARKER_NAME",
    "OUTPUT_FILES",
    "OutputDirError",
    "atomic_output_dir",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_replaceable",
    "probe_output_dir",
    "resolve_output_dir",
]

#: The marker lenssim writes into every output folder: JSON listing the files it wrote, with sizes.
MARKER_NAME = ".lenssim"

#: Files lenssim writes into an output folder (what a killed staging folder may hold).
OUTPUT_FILES = frozenset(
    {
        *("image.exr", "image.png", "meta.json", "raw.exr", "raw.png", "demosaiced.exr"),  # render
        "aovs.exr",  # render with render.aovs
        *("calibration.json", "corners.png"),  # lenssim calibrate
        *("report.md", "report.html", "report.json"),  # lenssim validate
        *("index.json", "sheet.png"),  # lenssim sweep
    }
)

#: Sub-folders an output may hold: a sweep's step folders, each a complete output with its own
#: marker, listed in the sweep folder's marker under ``folders`` (``docs/outputs.md``).
STEP_FOLDER_RE = re.compile(r"^\d{3,6}$")
_STAGING_STEP_RE = re.compile(r"^\.\d{3,6}\.(tmp|old)-")

_MARKER_FORMAT = 1


class OutputDirError(ValueError):
    """An output folder that must not be replaced or cannot be written; the message is one line.

    A ValueError, as a refused folder was before the marker existed, so older callers still catch it.
    """


def _current_umask() -> int:
    """Return the process umask without changing it (where the OS allows).

    ``os.umask`` can only be read by setting it, which races with other threads creating files;
    Linux exposes the value in ``/proc/self/status``, so that is tried first.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _missing_ancestors(directory: Path) -> list[Path]:
    """Return the ancestors of ``directory`` (itself included) that do not exist, deepest first."""
    missing = []
    current = directory
    while not current.exists():
        missing.append(current)
        if current.parent == current:
            break
        current = current.parent
    return missing


def _remove_created_dirs(created: list[Path]) -> None:
    """Remove directories this module created (deepest first), stopping at the first non-empty."""
    for directory in created:
        try:
            directory.rmdir()
        except OSError:
            # Not empty any more (someone else wrote there meanwhile) or already gone: leave it.
            break


def _fsync_dir(directory: Path) -> None:
    """Flush a directory entry change (a rename) to disk; best effort where the OS refuses."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _make_parent(path: Path) -> list[Path]:
    """Create ``path.parent`` with its parents and return the directories that were created."""
    created = _missing_ancestors(path.parent)
    path.parent.mkdir(parents=True, exist_ok=True)
    return created


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that ``path`` never holds a partial file.

    Parameters
    ----------
    path
        Destination file. Missing parent directories are created (and removed again if the write
        fails).
    data
        The complete file contents.

    Notes
    -----
    The bytes go to a hidden temporary file ``.{name}.tmp-XXXX`` in the destination directory,
    which is flushed, fsync'ed and then renamed over ``path`` with :func:`os.replace`. On any
    exception (``KeyboardInterrupt`` included) the temporary file is deleted and ``path`` keeps its
    previous contents. The new file gets the permissions of the file it replaces, or the usual
    ``0o666 & ~umask`` for a new file (``tempfile`` alone would leave it at ``0o600``).

    Into the staging folder of an open :func:`atomic_output_dir` block of this process (invisible
    until the swap), the fsync and the SHA-256 of ``data`` run in a background thread instead, and
    the directory is fsync'd once before the swap: the block's marker waits for them
    (:func:`wait_staged_fsyncs`) before it calls the set complete.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     target = Path(tmp) / "hello.bin"
    ...     atomic_write_bytes(target, b"hi")
    ...     target.read_bytes()
    b'hi'
    """
    path = Path(path)
    data = bytes(data)
    # Into a staging folder of this process: the fsync and the digest of these very bytes (so that
    # the marker need not read the file back) run in the background while the next file is
    # encoded; the folder's own fsync is left to the one before the swap.
    staged = str(path.parent) in _STAGING_DIRS
    job: Future | None = None
    created = _make_parent(path)
    try:
        mode = stat.S_IMODE(path.stat().st_mode)
    except OSError:
        mode = 0o666 & ~_current_umask()

    tmp_name = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            if hasattr(os, "fchmod"):  # POSIX only; Windows has no permission bits to carry
                os.fchmod(handle.fileno(), mode)
            if staged:
                # Its fsync runs in the background while the next file is encoded; the folder's
                # marker waits for it (_wait_fsyncs) before it is written and the folder swapped.
                sync_fd = os.dup(handle.fileno())
            else:
                os.fsync(handle.fileno())
            ino = os.fstat(handle.fileno()).st_ino
        if staged:
            job = _fsync_behind(path, sync_fd, data)
        os.replace(tmp_name, path)
        tmp_name = None
    except BaseException:
        if tmp_name is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp_name)
        _remove_created_dirs(created)
        raise
    if job is None:
        _fsync_dir(path.parent)
        return
    with contextlib.suppress(OSError):
        st = os.stat(path)  # after the rename, which sets the file's ctime
        if st.st_ino == ino and st.st_size == len(data):
            with _DIGESTS_LOCK:
                if len(_WRITTEN) >= _VERIFIED_MAX:  # files of folders that never got a marker
                    _WRITTEN.clear()
                _WRITTEN[_stat_key(st)] = job


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Parameters
    ----------
    path
        Destination file.
    text
        The complete file contents. Written as given: no newline translation, so a file written
        on Windows has the same bytes as one written on Linux.
    encoding
        Text encoding, UTF-8 by default.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     target = Path(tmp) / "note.txt"
    ...     atomic_write_text(target, "µm\\n")
    ...     target.read_bytes()
    b'\\xc2\\xb5m\\n'
    """
    atomic_write_bytes(path, text.encode(encoding))


# --------------------------------------------------------------------------------------------
# Output folders: ownership, the marker, the lock, the exchange.


def _start_ticks(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), to tell PID reuse."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as handle:
            # The command name (field 2) may hold spaces and parentheses: split after the last ')'.
            return handle.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _boot_id() -> str | None:
    try:
        with open("/proc/sys/kernel/random/boot_id", encoding="ascii") as handle:
            return handle.read().strip()
    except OSError:
        return None


def _owner_token() -> str:
    """``PID.START``: names the process that owns a staging folder, PID reuse included."""
    return f"{os.getpid()}.{_start_ticks(os.getpid()) or 0}"


_OWNER_RE = re.compile(r"^(?P<pid>\d+)\.(?P<start>\d+)-[0-9a-z]+$")


def _parse_owner(suffix: str) -> tuple[int, str] | None:
    match = _OWNER_RE.match(suffix)
    return (int(match["pid"]), match["start"]) if match else None


def _owner_alive(pid: int, start: str) -> bool:
    """Whether the process that made a staging folder may still be using it.

    Only a process of this machine can be asked: see :func:`_other_machine` for folders made
    elsewhere. On Windows ``os.kill(pid, 0)`` would send a console Ctrl-C, so nothing is asked and
    every owner counts as alive (stale folders are left there, as docs/outputs.md says).
    """
    if os.name == "nt":
        return True
    if pid == os.getpid():
        return start in ("0", _start_ticks(pid) or "0")
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # alive, owned by another user
    except OSError:
        return True  # cannot tell: keep the folder
    now = _start_ticks(pid)
    return not (now is not None and start != "0" and now != start)  # a different process, same PID


def _other_machine(owner: object) -> bool:
    """Whether a marker's owner record names another machine (a shared or network folder), whose
    processes this one cannot see; a record of this host from an earlier boot is this machine's
    (its processes are all gone)."""
    if not isinstance(owner, dict) or "host" not in owner:
        return False  # written before hosts were recorded: judged by PID as before
    import socket

    return owner.get("host") != socket.gethostname()


def _owner_record() -> dict:
    import socket

    return {
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "start_ticks": _start_ticks(os.getpid()),
        "boot_id": _boot_id(),
        "created_unix_s": time.time(),
    }


#: Staging folders of this process's open :func:`atomic_output_dir` blocks (absolute paths).
_STAGING_DIRS: set[str] = set()

#: Digests of the bytes :func:`atomic_write_bytes` wrote into a staging folder (the background
#: job that computes it), by the file's :func:`_stat_key` after the write; read (and dropped) by
#: that folder's marker only.
_WRITTEN: dict[tuple[int, ...], Future] = {}

#: Digests this process verified by reading a file, by its :func:`_stat_key`; only entries whose
#: ctime was older than the read by :data:`_RACY_NS`, on a filesystem of :data:`CTIME_FILESYSTEMS`
#: (see :func:`_sha256`).
_VERIFIED: dict[tuple[int, ...], str] = {}
_DIGESTS_LOCK = threading.Lock()
_VERIFIED_MAX = 4096

#: A file whose ctime is within this of the moment it was read is hashed again at every check:
#: an edit in the same timestamp tick (4 ms at HZ=250, the kernel's coarse clock) could keep its
#: size, mtime and ctime. 0.1 s is 10× the coarsest tick (HZ=100).
_RACY_NS = 100_000_000


#: The background fsyncs of files written into each staging folder: (file, future).
_PENDING_FSYNCS: dict[str, list[tuple[Path, Future]]] = {}
_FSYNC_POOL: ThreadPoolExecutor | None = None

#: Threads that fsync (and hash) staged files side by side. Concurrent fsyncs share the journal
#: commits they wait for instead of queueing behind each other: on the shared 2-core machine
#: (load 3-4, other processes writing too), writing a pipeline's folder took a median 27 % of the
#: pipeline's wall time with 3, 38 % with 1 (7 interleaved runs each, same CPU time:
#: benchmarks/bench_startup.py --writing, docs/outputs.md).
FSYNC_THREADS = 3


def _forget_fsync_pool() -> None:
    """In a forked child the pool's threads do not exist (a job submitted there would never run)."""
    global _FSYNC_POOL
    _FSYNC_POOL = None
    _PENDING_FSYNCS.clear()
    _WRITTEN.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_fsync_pool)


def _fsync_close(fd: int, data: bytes) -> str:
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    return hashlib.sha256(data).hexdigest()


def _fsync_behind(path: Path, fd: int, data: bytes) -> Future:
    """fsync ``fd`` (then close it) and hash ``data`` in a background thread (:data:`FSYNC_THREADS`);
    the folder's marker waits for it. Returns the job, whose result is the digest."""
    global _FSYNC_POOL
    with _DIGESTS_LOCK:
        if _FSYNC_POOL is None:
            from concurrent.futures import ThreadPoolExecutor

            _FSYNC_POOL = ThreadPoolExecutor(FSYNC_THREADS, thread_name_prefix="lenssim-fsync")
        try:
            job = _FSYNC_POOL.submit(_fsync_close, fd, data)
        except BaseException:
            os.close(fd)
            raise
        _PENDING_FSYNCS.setdefault(str(path.parent), []).append((path, job))
    return job


def wait_staged_fsyncs(staging: str | Path) -> list[tuple[Path, OSError]]:
    """Wait for the background fsyncs of the files written into ``staging``; return the failures.

    :func:`atomic_output_dir` calls it before the folder's marker is written (raising the first
    failure); a writer that names a failed file in its own message calls it first.
    """
    with _DIGESTS_LOCK:
        jobs = _PENDING_FSYNCS.pop(str(staging), [])
    failed = []
    for path, job in jobs:
        try:
            job.result()
        except OSError as exc:
            failed.append((path, exc))
    return failed


def _wait_fsyncs(staging: Path) -> None:
    failed = wait_staged_fsyncs(staging)
    if failed:
        path, exc = failed[0]
        raise OSError(exc.errno, exc.strerror, str(path))


def _stat_key(st: os.stat_result) -> tuple[int, ...]:
    """What must be unchanged for a file to hold the bytes it held: any write, truncation,
    rename, ``utime`` or ``chmod`` moves the ctime, which no user call can set back, on the
    filesystems of :data:`CTIME_FILESYSTEMS` (elsewhere no key is trusted: :func:`_ctime_trusted`)."""
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


#: ``statfs(2)`` ``f_type`` of the local filesystems whose ctime the kernel itself sets to its
#: clock at every change of a file (data, size, ``utime``, ``chmod``, rename), with no call that
#: sets it back: only on these is a file's :func:`_stat_key` trusted to stand for its bytes.
#: Values from Linux's include/uapi/linux/magic.h; ZFS's from OpenZFS (include/sys/fs/zfs.h).
#: Left out on purpose: vfat/exfat (their "ctime" is the creation time), FUSE (sshfs reports the
#: mtime; ntfs-3g), NFS, CIFS/SMB (the server's clock, attribute caching), and every other type:
#: a same-size edit there that restores the mtime (``cp -p``, ``rsync -t --inplace``,
#: ``touch -r``) could keep the whole key, and the file would then be removed as lenssim's.
CTIME_FILESYSTEMS = {
    0xEF53: "ext2/ext3/ext4",
    0x58465342: "xfs",
    0x9123683E: "btrfs",
    0x01021994: "tmpfs",
    0x2FC12FC1: "zfs",
    0xF2F52010: "f2fs",
    0xCA451A4E: "bcachefs",
    0x794C7630: "overlayfs",  # its files' ctimes are the upper or lower layer's (local filesystems)
}

_statfs_funcs: tuple | None = None


def _filesystem_magic(target: str | Path | int) -> int | None:
    """The ``f_type`` of the filesystem holding ``target`` (a path, or an open file descriptor,
    through ``fstatfs``), as ``statfs(2)`` reports it; None where it cannot be told (not Linux,
    no libc function, the call failed)."""
    global _statfs_funcs
    if not sys.platform.startswith("linux"):
        return None
    if _statfs_funcs is None:
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            by_path, by_fd = libc.statfs, libc.fstatfs
        except (OSError, AttributeError):
            _statfs_funcs = ()
        else:
            by_path.argtypes = [ctypes.c_char_p, ctypes.c_void_p]
            by_fd.argtypes = [ctypes.c_int, ctypes.c_void_p]
            by_path.restype = by_fd.restype = ctypes.c_int
            _statfs_funcs = (by_path, by_fd)
    if not _statfs_funcs:
        return None
    # struct statfs is 120 bytes on 64-bit Linux, 64 on 32-bit; its first field is f_type, a
    # C long (__fsword_t). Where it is narrower (s390x: unsigned int) the value read is not one
    # of CTIME_FILESYSTEMS, and files are hashed as elsewhere.
    buffer = ctypes.create_string_buffer(256)
    if isinstance(target, int):
        rc = _statfs_funcs[1](target, buffer)
    else:
        rc = _statfs_funcs[0](os.fsencode(target), buffer)
    if rc != 0:
        return None
    return ctypes.c_long.from_buffer(buffer).value & 0xFFFFFFFF


def _ctime_trusted(target: str | Path | int) -> bool:
    """Whether the filesystem holding ``target`` is one of :data:`CTIME_FILESYSTEMS`, whose
    ctimes make a file's :func:`_stat_key` stand for its contents; False where not known."""
    return _filesystem_magic(target) in CTIME_FILESYSTEMS


def _sha256(path: Path, *, written: bool = False, recorded: tuple[list[int], str] | None = None) -> str:
    """The SHA-256 of the file at ``path``, read at most once per change within this process.

    A digest is reused only while the file's :func:`_stat_key` is the one it was computed under,
    and only where the file's ctime was more than :data:`_RACY_NS` older than the read (the racy
    case git's index has: an edit within the same timestamp tick would keep the key). The file is
    opened and ``fstat``'d either way. On a filesystem outside :data:`CTIME_FILESYSTEMS` no key
    is trusted (an edit there may keep it): the file is read at every check, ``recorded`` or
    not. ``written``: the file is one :func:`atomic_write_bytes`
    just wrote into a staging folder of this process; the digest of the bytes it wrote is used
    while the key is the one recorded right after the write. ``recorded``: the key and digest
    the folder's marker holds for a settled file (:func:`_settled_stats`), used while the key is
    that one.
    """
    with open(path, "rb") as handle:
        now_ns = time.time_ns()
        st = os.fstat(handle.fileno())
        key = _stat_key(st)
        trusted = _ctime_trusted(handle.fileno())
        if trusted and recorded is not None and list(key) == recorded[0]:
            return recorded[1]
        with _DIGESTS_LOCK:
            job = _WRITTEN.pop(key, None) if written else None
            known = _VERIFIED.get(key) if trusted else None
        if job is not None:
            with contextlib.suppress(OSError):  # a failed fsync is reported by _wait_fsyncs
                return job.result()
        if known is not None:
            return known
        digest = hashlib.sha256()
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    hexdigest = digest.hexdigest()
    if trusted and st.st_ctime_ns < now_ns - _RACY_NS:
        with _DIGESTS_LOCK:
            if len(_VERIFIED) >= _VERIFIED_MAX:
                _VERIFIED.clear()
            _VERIFIED[key] = hexdigest
    return hexdigest


def _write_marker(
    folder: Path,
    files: dict[str, int],
    state: str,
    sha256: dict[str, str] | None = None,
    folders: list[str] | None = None,
    stats: dict[str, list[int]] | None = None,
) -> None:
    # Atomically: a kill mid-write must not leave a truncated marker, which would make the folder
    # unrecognisable and so never cleaned (its temporary name is one a staging folder may hold).
    data = {"lenssim_output": _MARKER_FORMAT, "state": state, "files": files}
    if sha256 is not None:
        data["sha256"] = sha256
    if stats:
        data["stat"] = stats
    if folders:
        data["folders"] = folders
    data["owner"] = _owner_record()
    atomic_write_text(folder / MARKER_NAME, json.dumps(data, indent=2) + "\n")


def _read_marker(folder: Path) -> dict | None:
    """The marker of ``folder`` if it is a well-formed lenssim marker (a regular file), else None."""
    path = folder / MARKER_NAME
    try:
        if not stat.S_ISREG(path.lstat().st_mode):
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not (
        isinstance(data, dict)
        and data.get("lenssim_output") == _MARKER_FORMAT
        and data.get("state") in ("staging", "complete")
        and isinstance(data.get("files"), dict)
        and all(isinstance(k, str) and type(v) is int for k, v in data["files"].items())
    ):
        return None
    # Content hashes (recorded since a same-size edit went unnoticed); a marker written before
    # has none and is judged by sizes alone. One that has them must have one per listed file.
    hashes = data.get("sha256")
    if hashes is not None and not (
        isinstance(hashes, dict)
        and set(hashes) == set(data["files"])
        and all(isinstance(v, str) and re.fullmatch(r"[0-9a-f]{64}", v) for v in hashes.values())
    ):
        return None
    # Keys of settled files (_settled_stats): a subset of the hashed files, five integers each.
    stats = data.get("stat")
    if stats is not None and not (
        hashes is not None
        and isinstance(stats, dict)
        and set(stats) <= set(hashes)
        and all(
            isinstance(v, list) and len(v) == 5 and all(type(x) is int for x in v) for v in stats.values()
        )
    ):
        return None
    folders = data.get("folders")
    if folders is not None and not (
        isinstance(folders, list) and all(isinstance(n, str) and STEP_FOLDER_RE.match(n) for n in folders)
    ):
        return None
    return data


def _listing(folder: Path) -> dict[str, os.stat_result]:
    with os.scandir(folder) as entries:
        return {e.name: e.stat(follow_symlinks=False) for e in entries}


def _shown(names) -> str:
    names = sorted(names)
    return ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")


def _is_staging_name(name: str) -> bool:
    """A file a killed staging folder may hold: an output, the marker, or their temporary files."""
    if name in OUTPUT_FILES or name == MARKER_NAME:
        return True
    return any(name.startswith(f".{f}.tmp-") for f in (*OUTPUT_FILES, MARKER_NAME))


#: The temporary name :func:`_write_marker` gives the marker before its rename (``mkstemp``'s).
_MARKER_TMP_RE = re.compile(rf"^{re.escape(f'.{MARKER_NAME}.tmp-')}[A-Za-z0-9_]+$")
#: The name :func:`atomic_output_dir` (or :func:`probe_output_dir`) gives a staging folder.
_STAGING_DIR_RE = re.compile(r"^\..+\.tmp-\d+\.\d+-[0-9a-z]+$")


def _unmarked_staging_leftover(folder: Path, entries: dict[str, os.stat_result]) -> bool:
    """Whether a stale staging folder with no marker holds only what a run killed while writing
    its first marker leaves: the marker's temporary file, empty (killed after ``mkstemp``) or
    holding that very 'staging' marker (killed before the rename), nothing else.

    Such a folder is lenssim's by its content, not by its name alone: any other entry, a
    temporary file with other bytes, or one too large to be that marker, and it is not.
    """
    if not entries or not _STAGING_DIR_RE.match(folder.name):
        return False
    for name, st in entries.items():
        if not (_MARKER_TMP_RE.match(name) and stat.S_ISREG(st.st_mode) and st.st_size <= 4096):
            return False
        if st.st_size == 0:
            continue  # no data to lose
        try:
            data = json.loads((folder / name).read_bytes().decode("utf-8"))
        except (OSError, ValueError):
            return False
        if not (
            isinstance(data, dict)
            and data.get("lenssim_output") == _MARKER_FORMAT
            and data.get("state") == "staging"
            and data.get("files") == {}
            and set(data) <= {"lenssim_output", "state", "files", "owner"}
        ):
            return False
    return True


def _why_not_lenssims(
    folder: Path,
    *,
    allow_staging: bool = False,
    entries: dict[str, os.stat_result] | None = None,
    nested: bool = False,
    stale: bool = False,
) -> str | None:
    """Why ``folder`` is not (entirely) lenssim's to delete; None if it is empty or it is.

    It is lenssim's when its marker lists exactly its entries, all of them names lenssim writes
    (:data:`OUTPUT_FILES`: a marker listing any other name is not lenssim's, however it got there),
    all regular files with the sizes (and, where recorded, the SHA-256 hashes) recorded. A staging
    folder (``allow_staging``: a stale or an old set, judged for removal) may instead hold any of
    lenssim's own names, or a subset of what its complete marker lists (a removal cut short).
    ``entries``: the listing to judge (default: list the folder now).

    A sweep folder also holds step folders (:data:`STEP_FOLDER_RE`), one level deep: those its
    marker lists under ``folders`` (or, staging, any step folder or a step's own staging folder)
    are lenssim's when they are, by these same rules; any other sub-folder is not.

    ``stale``: ``folder`` is a staging folder of a run that is gone (judged by its name and owner
    before this call, or a step's staging folder inside one): without a marker it is lenssim's
    too when it holds only the marker's temporary file (:func:`_unmarked_staging_leftover`, a
    run killed while it wrote its first marker).
    """
    entries = _listing(folder) if entries is None else entries
    if not entries:
        return None
    marker = _read_marker(folder)
    if marker is None:
        if stale and _unmarked_staging_leftover(folder, entries):
            return None
        return f"holds files lenssim did not write ({_shown(entries)}; no {MARKER_NAME} marker)"
    others = {n: s for n, s in entries.items() if n != MARKER_NAME}
    dirs = {n for n, s in others.items() if stat.S_ISDIR(s.st_mode)}
    staging = marker["state"] == "staging"
    allowed_dirs = set() if nested else set(marker.get("folders", ()))
    not_files = [
        n
        for n, s in others.items()
        if not stat.S_ISREG(s.st_mode)
        and not (
            n in dirs
            and (
                n in allowed_dirs
                or (
                    staging
                    and allow_staging
                    and not nested
                    and (STEP_FOLDER_RE.match(n) or _STAGING_STEP_RE.match(n))
                )
            )
        )
    ]
    if not_files:
        return f"holds entries that are not files lenssim wrote ({_shown(not_files)})"
    for n in sorted(dirs):
        # A step's staging folder inside a staging folder being removed: its run is gone too.
        step_stale = (stale or (staging and allow_staging)) and bool(_STAGING_STEP_RE.match(n))
        why = _why_not_lenssims(
            folder / n, allow_staging=allow_staging or staging, nested=True, stale=step_stale
        )
        if why is None and not (staging or allow_staging):
            sub = _read_marker(folder / n)
            why = None if sub is not None and sub["state"] == "complete" else "is unfinished"
        if why is not None:
            return f"holds a folder {n} that {why}"
    others = {n: s for n, s in others.items() if n not in dirs}
    if staging:
        if not allow_staging:
            return f"holds an unfinished lenssim output ({MARKER_NAME} says 'staging')"
        unknown = [n for n in others if not _is_staging_name(n)]
        return f"holds files lenssim did not write ({_shown(unknown)})" if unknown else None
    missing_dirs = allowed_dirs - dirs
    if missing_dirs and not allow_staging:
        return f"lacks folders its {MARKER_NAME} marker lists ({_shown(missing_dirs)})"
    listed = marker["files"]
    foreign = [n for n in listed if n not in OUTPUT_FILES]
    if foreign:
        return f"has a {MARKER_NAME} marker listing files lenssim never writes ({_shown(foreign)})"
    extra = set(others) - set(listed)
    if extra:
        return f"holds files lenssim did not write ({_shown(extra)})"
    missing = set(listed) - set(others)
    if missing and not allow_staging:
        return f"lacks files its {MARKER_NAME} marker lists ({_shown(missing)})"
    changed = [n for n, s in others.items() if s.st_size != listed[n]]
    if not changed and marker.get("sha256") is not None:
        recorded = _recorded_stats(marker)
        changed = [
            n
            for n in others
            if _sha256(folder / n, recorded=(recorded[n], marker["sha256"][n]) if n in recorded else None)
            != marker["sha256"][n]
        ]
    if changed:
        return f"holds files changed since lenssim wrote them ({_shown(changed)})"
    return None


def resolve_output_dir(path: str | Path) -> Path:
    """The absolute output folder; a symbolic link is followed (its target is written).

    Raises
    ------
    OutputDirError
        For a symbolic link that does not resolve (a loop).
    """
    given = Path(path).absolute()
    resolved = Path(os.path.realpath(given))
    if resolved.is_symlink():
        raise OutputDirError(f"{path} is a symbolic link that does not resolve (a loop)")
    return resolved


def check_replaceable(final_dir: str | Path, files: str = "image.exr, image.png and meta.json") -> str | None:
    """Why the folder ``final_dir`` must not be replaced by new outputs, or None if it may be.

    It may be if it does not exist, is empty, or is a complete previous output: its ``.lenssim``
    marker lists exactly the files in it, all names lenssim writes, with their sizes and hashes.
    Anything else (a file, a folder of someone's files, a sub-directory, a file edited since, a
    mount point, the working directory or a folder above it) is refused, so nothing lenssim did not
    write is ever deleted. A symbolic link is judged by its target. ``files`` names what the
    folder is for, in the message for a regular file given as the folder.
    """
    try:
        final = resolve_output_dir(final_dir)
    except OutputDirError as exc:
        return str(exc)
    try:
        st = final.lstat()
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        above = next((p for p in final.parents if p.exists()), None)
        return f"{final_dir} cannot be created: {above} is a file, not a folder"
    except OSError as exc:
        return f"{final_dir} cannot be read ({exc.strerror})"
    if not stat.S_ISDIR(st.st_mode):
        return f"{final_dir} is a file; expected a folder for {files}"
    # The folder itself is swapped, not its contents: a mount point cannot be renamed (EBUSY), and
    # a working directory swapped away would leave the shell in a deleted folder.
    if os.path.ismount(final):
        return f"{final_dir} is a mount point, which cannot be replaced; choose a folder inside it"
    with contextlib.suppress(OSError):
        cwd = Path(os.path.realpath(os.getcwd()))
        if final == cwd or final in cwd.parents:
            what = "the current folder" if final == cwd else "a folder above the current one"
            return (
                f"{final_dir} is {what}, which would be swapped away under the shell; "
                "choose a folder inside it or elsewhere"
            )
    try:
        why = _why_not_lenssims(final)
    except OSError as exc:
        return f"{final_dir} cannot be read ({exc.strerror})"
    if why:
        return f"{final_dir} {why}; choose an empty or new folder"
    return None


@contextlib.contextmanager
def _locked(parent: Path, name: str) -> Iterator[None]:
    """Hold an exclusive ``flock`` that serialises swaps into ``parent/name``.

    The lock is taken on the parent directory itself, so no lock file is left behind. It is
    therefore one lock for every output folder in ``parent`` (all of ``renders/``): swaps into
    sibling folders wait for each other too, which costs only the milliseconds of a swap. Where a
    filesystem refuses ``flock`` on a directory, a ``.NAME.lock`` file beside the folder is used
    (and left there: removing a lock file races with the next locker).
    """
    try:
        import fcntl
    except ImportError:  # Windows: no flock; swaps are not serialised (docs/outputs.md)
        yield
        return
    fd = os.open(parent, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            os.close(fd)
            fd = os.open(parent / f".{name}.lock", os.O_RDWR | os.O_CREAT, 0o666)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the folder is swapped and the old one removed.

    A signal that arrives meanwhile is acted on right after (its previous handler is called), so an
    interrupted run can say truthfully whether the new outputs were installed. Python-level
    handlers are swapped rather than the signal mask, because the kernel may deliver the signal to
    any thread (Mitsuba's worker threads included) while Python runs handlers in the main thread.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if pending:
            handler = previous[pending[0]]
            if callable(handler):
                handler(pending[0], None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), pending[0])


def _test_pause(phase: str) -> None:
    """Stop at a named phase when ``LENSSIM_TEST_PAUSE_AT`` names it (tests kill the process there).

    Prints ``lenssim-test: paused at PHASE`` on stderr, then sleeps ``LENSSIM_TEST_PAUSE_S``
    seconds (60 by default). Never set outside tests.
    """
    if os.environ.get("LENSSIM_TEST_PAUSE_AT") == phase:
        print(f"lenssim-test: paused at {phase}", file=sys.stderr, flush=True)
        time.sleep(float(os.environ.get("LENSSIM_TEST_PAUSE_S", "60")))


_AT_FDCWD = -100
_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2
#: Tests set this to exercise the two-rename scheme used where renameat2 is missing.
_USE_RENAMEAT2 = sys.platform.startswith("linux")
_renameat2_func = None


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2(src, dst, flags)`` through libc; False where the system cannot do it."""
    global _renameat2_func
    if not _USE_RENAMEAT2:
        return False
    if _renameat2_func is None:
        try:
            func = ctypes.CDLL(None, use_errno=True).renameat2
        except (OSError, AttributeError):  # glibc < 2.28, musl without it
            func = False
        else:
            func.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
            func.restype = ctypes.c_int
        _renameat2_func = func
    if not _renameat2_func:
        return False
    if _renameat2_func(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):  # old kernel, or a filesystem without it
        return False
    raise OSError(err, os.strerror(err), str(src), None, str(dst))


def _remove_lenssims(folder: Path, *, stale: bool = False) -> None:
    """Delete a folder lenssim owns, file by file; leave it (with a warning) if it holds others.

    ``stale``: a staging folder of a run that is gone (see :func:`_why_not_lenssims`)."""
    try:
        # Judge one listing and delete exactly the names it approved: a file that appears after
        # the check is not in it, so it is never deleted (the final rmdir then fails: warn).
        approved = _listing(folder)
        why = _why_not_lenssims(folder, allow_staging=True, entries=approved, stale=stale)
        if why is None:
            staging = stale or (_read_marker(folder) or {}).get("state") == "staging"
            for name, st in approved.items():
                if stat.S_ISDIR(st.st_mode):  # a step folder of a sweep, judged above
                    _remove_lenssims(folder / name, stale=staging and bool(_STAGING_STEP_RE.match(name)))
            for name, st in approved.items():
                # Only lenssim's own names, whatever a marker says (a forged one may list others).
                if name != MARKER_NAME and stat.S_ISREG(st.st_mode) and _is_staging_name(name):
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(folder / name)
            with contextlib.suppress(FileNotFoundError):
                os.unlink(folder / MARKER_NAME)
            os.rmdir(folder)
            return
    except OSError as exc:
        why = f"could not be removed ({exc.strerror})"
    warnings.warn(f"lenssim: left {folder}: it {why}", stacklevel=2)


def _staging_dirs(parent: Path, name: str) -> Iterator[tuple[Path, str]]:
    """Hidden staging/backup folders for ``name`` whose owner process is gone, with their kind."""
    with os.scandir(parent) as entries:
        found = list(entries)
    for entry in found:
        for kind in ("tmp", "old"):
            prefix = f".{name}.{kind}-"
            if entry.name.startswith(prefix):
                owner = _parse_owner(entry.name[len(prefix) :])
                if not owner or not entry.is_dir(follow_symlinks=False):
                    continue
                marker = _read_marker(Path(entry.path))
                if marker is not None and _other_machine(marker.get("owner")):
                    continue  # its owner may be alive on the other machine
                if not _owner_alive(*owner):
                    yield Path(entry.path), kind


def _recover_and_clean(final: Path) -> None:
    """Before a swap (lock held): undo a half-done two-rename swap, then remove stale folders.

    A run killed between the two renames of the fallback scheme leaves no ``final`` and the old
    outputs in ``.NAME.old-*``: they are renamed back. Stale ``.NAME.tmp-*``/``.NAME.old-*``
    folders are removed only when their marker shows that they hold lenssim's files alone.
    """
    stale = list(_staging_dirs(final.parent, final.name))
    if not os.path.lexists(final):
        for path, kind in stale:
            marker = _read_marker(path)
            if kind == "old" and marker and marker["state"] == "complete" and _why_not_lenssims(path) is None:
                os.rename(path, final)
                stale.remove((path, kind))
                break
    for path, kind in stale:
        if _why_not_lenssims(path, allow_staging=True, stale=kind == "tmp") is None:
            _remove_lenssims(path, stale=kind == "tmp")


def probe_output_dir(final_dir: str | Path, files: str = "image.exr, image.png and meta.json") -> Path:
    """Check before rendering that ``final_dir`` may be replaced and can be written; clean stale runs.

    Creates and removes a staging folder beside it (and any missing parents), so that a read-only
    folder, a path under a regular file or under ``/proc`` is refused up front. ``files`` names
    what the folder is for, as :func:`check_replaceable` does.

    Returns
    -------
    pathlib.Path
        The resolved output folder (a symbolic link followed).

    Raises
    ------
    OutputDirError
        With a one-line reason.
    """
    import uuid

    final = resolve_output_dir(final_dir)
    problem = check_replaceable(final_dir, files)
    if problem:
        raise OutputDirError(problem)
    parent = final.parent
    created = _missing_ancestors(parent)
    probe = parent / f".{final.name}.tmp-{_owner_token()}-probe{uuid.uuid4().hex[:6]}"
    parent_made = False
    try:
        parent.mkdir(parents=True, exist_ok=True)
        parent_made = True
        with _locked(parent, final.name):
            _recover_and_clean(final)
            problem = check_replaceable(final_dir, files)
            if problem:
                raise OutputDirError(problem)
            probe.mkdir()
            _write_marker(probe, {}, "staging")
    except OSError as exc:
        if parent_made and exc.errno == errno.ENOENT and not parent.is_dir():
            # A concurrent run (into the folder above, say) swapped or removed it meanwhile.
            raise OutputDirError(
                f"{final_dir} cannot be written: its folder {parent} was removed or replaced while "
                "lenssim checked it (by another program, or a lenssim run into that folder); try again"
            ) from None
        raise OutputDirError(f"{final_dir} cannot be written ({exc.strerror or exc})") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(probe / MARKER_NAME)
        with contextlib.suppress(OSError):
            probe.rmdir()
        _remove_created_dirs(created)
    return final


def _copy_folder_attributes(final: Path, staging: Path) -> None:
    """Give the staging folder the mode (setgid included) and, as root, the owner and group of the
    folder it replaces, since the folder itself is swapped; best effort."""
    try:
        st = final.stat()
    except OSError:
        return
    with contextlib.suppress(OSError, AttributeError):
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            os.chown(staging, st.st_uid, st.st_gid)
    with contextlib.suppress(OSError):
        os.chmod(staging, stat.S_IMODE(st.st_mode))  # after chown, which clears setgid


class _ChangedDuringSwap(OutputDirError):
    """The folder gained entries between the last check and the swap (the swap is undone)."""


def _check_old_set(final_dir: str | Path, old: Path) -> None:
    """After the swap: the old set (now at ``old``) must hold lenssim's files alone; anything that
    appeared between the last check and the swap means the swap must be undone."""
    why = _why_not_lenssims(old, allow_staging=True)
    if why is not None:
        raise _ChangedDuringSwap(
            f"{final_dir} changed while lenssim replaced it: it {why}; nothing was replaced"
        )


def _undo_exchange(final_dir: str | Path, final: Path, old: Path, changed: _ChangedDuringSwap) -> None:
    """Something appeared in the folder after the last check: exchange back, so that the entry
    stays where it was put, drop the new set (under the staging name again) and raise ``changed``."""
    try:
        back = _renameat2(old, final, _RENAME_EXCHANGE)
    except OSError:
        back = False
    if not back:  # cannot happen just after an exchange succeeded; say where everything is
        raise OutputDirError(
            f"{str(changed).rsplit('; nothing was replaced', 1)[0]}; the new outputs are installed "
            f"and the previous contents, with that entry, are in {old}"
        ) from None
    _remove_lenssims(old)
    raise changed


def _filesystem_now_ns(folder: Path) -> int:
    """The filesystem's own clock now, as it stamps a change: the ctime of a new empty file."""
    fd, name = tempfile.mkstemp(prefix=f".{MARKER_NAME}.tmp-", dir=folder)
    try:
        return os.fstat(fd).st_ctime_ns
    finally:
        os.close(fd)
        os.unlink(name)


def _settled_stats(staging: Path, names: list[str]) -> dict[str, list[int]]:
    """The :func:`_stat_key` of each file whose last change the filesystem stamped strictly
    before now, for the marker beside its digest.

    Any later change of such a file, its contents included, is stamped later (its ctime moves;
    no call can set it back), so a later run of this boot may take the marker's digest while the
    key is the recorded one instead of reading the file (:func:`_recorded_stats`). A file
    changed in the current timestamp tick, whose next change could keep its ctime, is left out
    and read as before. The staging folder is private to this run until the swap. On a
    filesystem outside :data:`CTIME_FILESYSTEMS` nothing is recorded.
    """
    if not _ctime_trusted(staging):
        return {}
    now_ns = _filesystem_now_ns(staging)
    stats = {}
    for name in names:
        with contextlib.suppress(OSError):
            st = os.stat(staging / name, follow_symlinks=False)
            if stat.S_ISREG(st.st_mode) and st.st_ctime_ns < now_ns:
                stats[name] = list(_stat_key(st))
    return stats


def _recorded_stats(marker: dict) -> dict[str, list[int]]:
    """The marker's settled keys, where a digest may be taken from it: only in the boot that
    wrote it (after a restart a crash may have lost a change's timestamps, and device numbers
    may differ), and only for a marker of this machine. Each file's filesystem is checked when
    it is opened (:func:`_sha256`): a folder moved or copied since, to a USB stick or a network
    share, is read again."""
    owner = marker.get("owner")
    stats = marker.get("stat")
    if not stats or not isinstance(owner, dict) or _other_machine(owner):
        return {}
    boot = _boot_id()
    return stats if boot is not None and owner.get("boot_id") == boot else {}


def _finish_marker(staging: Path) -> None:
    _wait_fsyncs(staging)  # every file's data on disk before the marker calls the set complete
    files, hashes, folders = {}, {}, []
    for name, st in _listing(staging).items():
        if name == MARKER_NAME:
            continue
        if stat.S_ISDIR(st.st_mode) and STEP_FOLDER_RE.match(name):
            # A sweep's step: a complete output of its own (written by atomic_output_dir).
            sub = _read_marker(staging / name)
            if sub is None or sub["state"] != "complete" or _why_not_lenssims(staging / name, nested=True):
                raise OutputDirError(f"{staging / name} is not a complete lenssim output")
            folders.append(name)
            continue
        if not stat.S_ISREG(st.st_mode):
            raise OutputDirError(f"{staging / name} is not a file; an output folder holds files only")
        if name not in OUTPUT_FILES:  # a later run could not recognise the folder as lenssim's
            raise OutputDirError(f"{staging / name} is not one of lenssim's output files ({MARKER_NAME})")
        files[name] = st.st_size
        hashes[name] = _sha256(staging / name, written=True)
    _write_marker(
        staging,
        dict(sorted(files.items())),
        "complete",
        dict(sorted(hashes.items())),
        sorted(folders),
        _settled_stats(staging, sorted(files)),
    )
    _wait_fsyncs(staging)  # the marker's own
    _fsync_dir(staging)  # once, for every file renamed into it (atomic_write_bytes left it to this)


@contextlib.contextmanager
def atomic_output_dir(
    final_dir: str | Path, on_installed: Callable[[Path], None] | None = None
) -> Iterator[Path]:
    """Fill a fresh directory that replaces ``final_dir`` only if the block completes.

    Parameters
    ----------
    final_dir
        The output folder to create or replace. It may not exist yet, nor may its parents. A
        symbolic link is followed: its target is replaced, in the target's parent.
    on_installed
        Called with the folder right after the new outputs took its name (before the old ones are
        deleted), so that a caller interrupted later knows that they were installed.

    Yields
    ------
    pathlib.Path
        A new, empty, hidden directory ``.{name}.tmp-PID.START-XXXX`` next to ``final_dir`` (same
        parent, hence same filesystem). Write the outputs there as plain files.

    Raises
    ------
    NotADirectoryError
        If ``final_dir`` exists and is not a directory (nothing is touched).
    OutputDirError
        If ``final_dir`` holds anything but a complete previous output (see
        :func:`check_replaceable`), checked before the block and again under the lock before the
        swap; the staging folder is removed and ``final_dir`` left as it was.

    Notes
    -----
    On normal exit of the block, the staging folder gets a ``.lenssim`` marker listing its files
    and their sizes; then, holding an exclusive lock (``flock``) that serialises runs into the
    same folder and with SIGINT/SIGTERM deferred until it is done:

    1. stale staging folders of killed runs are removed (only those their marker identifies, and
       whose owner process is gone);
    2. ``final_dir`` is checked again;
    3. on Linux, ``renameat2(RENAME_EXCHANGE)`` swaps the staging folder and ``final_dir`` in one
       atomic step, so the name always points at a complete set; elsewhere ``final_dir`` is renamed
       to ``.{name}.old-*`` and the staging folder renamed to it (a short window without it; the
       next run renames a stranded backup back); the old set is checked once more, and if
       anything appeared in it after step 2 the swap is undone and :class:`OutputDirError` raised;
    4. ``on_installed`` is called, then the old outputs are deleted file by file (only the files
       their marker lists), even when ``on_installed`` raises.

    On an exception inside the block (``KeyboardInterrupt`` and ``SystemExit`` included) the
    staging directory is deleted, ``final_dir`` is left exactly as it was, the parent directories
    that this call created are removed again, and the exception propagates.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = Path(tmp) / "renders" / "scene"
    ...     with atomic_output_dir(out) as staging:
    ...         _ = (staging / "meta.json").write_text("{}")
    ...     sorted(p.name for p in out.iterdir())
    ['.lenssim', 'meta.json']
    """
    if on_installed is not None and not callable(on_installed):
        raise TypeError(
            f"atomic_output_dir: on_installed must be callable or None, not {type(on_installed).__name__}"
        )
    import uuid

    final = resolve_output_dir(final_dir)
    if final.exists() and not final.is_dir():
        raise NotADirectoryError(f"{final} exists and is not a directory")
    # Under the lock: a concurrent run's swap must not be seen half-way (a listing of the old set
    # with the marker of the new one).
    with _locked(final.parent, final.name) if final.parent.is_dir() else contextlib.nullcontext():
        problem = check_replaceable(final_dir)
    if problem:
        raise OutputDirError(problem)

    parent = final.parent
    created = _missing_ancestors(parent)
    staging: Path | None = None
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = parent / f".{final.name}.tmp-{_owner_token()}-{uuid.uuid4().hex[:8]}"
        staging.mkdir(0o777)  # the umask applies, as for any folder made by mkdir
        _write_marker(staging, {}, "staging")  # fsync'd with its folder: a crash leaves it known
        _STAGING_DIRS.add(str(staging))
        try:
            yield staging
            _test_pause("written")
            _finish_marker(staging)
        finally:
            _STAGING_DIRS.discard(str(staging))
            wait_staged_fsyncs(staging)  # after a failure too: no fsync left behind on a removed file
        with _locked(parent, final.name), _signals_deferred():
            _recover_and_clean(final)
            problem = check_replaceable(final_dir)
            if problem:
                raise OutputDirError(problem)
            if os.path.isdir(final):
                _copy_folder_attributes(final, staging)
            _test_pause("swap")
            old: Path | None = None
            if os.path.lexists(final):
                if _renameat2(staging, final, _RENAME_EXCHANGE):
                    # The staging name now holds the previous outputs: never rmtree it below.
                    old, staging = staging, None
                    try:
                        _check_old_set(final_dir, old)
                    except _ChangedDuringSwap as changed:
                        _undo_exchange(final_dir, final, old, changed)
                else:
                    old = parent / f".{final.name}.old-{_owner_token()}-{uuid.uuid4().hex[:8]}"
                    os.rename(final, old)
                    _test_pause("between-renames")
                    try:
                        _check_old_set(final_dir, old)  # nothing reaches it by its old name now
                        os.rename(staging, final)
                    except BaseException:
                        os.rename(old, final)
                        raise
            elif not _renameat2(staging, final, _RENAME_NOREPLACE):
                os.rename(staging, final)
            staging = None  # installed: nothing of ours left to undo
            try:
                if on_installed is not None:
                    on_installed(final)
            finally:  # a failing callback must not strand the old set in a hidden folder
                _fsync_dir(parent)
                _test_pause("swapped")
                if old is not None:
                    _remove_lenssims(old)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
            _remove_created_dirs(created)
        raise
