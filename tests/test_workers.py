"""``--jobs`` worker processes die with the command that started them (attack3 #6).

A ``lenssim render --tiles N --jobs M`` or ``lenssim sweep --jobs M`` killed by SIGKILL must not
leave its spawned workers (and the resource tracker) running, re-parented to PID 1; a SIGTERM
ends with the one ``lenssim: terminated`` line. The command runs in its own session, so every
process it started shares its process group id (found in ``/proc/*/stat`` even after the
re-parenting) and nothing else does.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")

#: Seconds the workers may take to go once their parent is gone: the kernel's PDEATHSIG is
#: immediate, the fallback watchdog polls every lenssim.tiles.PARENT_POLL_S = 0.5 s.
GONE_WITHIN_S = 5.0
#: Seconds to wait for the command to start its two workers (each spawns a fresh Python).
START_WITHIN_S = 60.0

SCENE = """\
render: {spp: 1000000, seed: 0, integrator: path, max_depth: 3}
camera:
  model: pinhole
  focal_length_mm: 36
  sensor: {width_mm: 36, resolution: [64, 48]}
  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, -1, 0]}
objects:
  - {type: rectangle, center: [0, 0, 2.0], size: [20, 20], normal: [0, 0, -1], reflectance: 0.5}
lights:
  - {type: constant, radiance: 1.0}
"""


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, ppid, pgid) of a process from /proc, or None when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return fields[0], int(fields[1]), int(fields[2])


def _group(pgid: int) -> dict[int, int]:
    """Live (not zombie) processes of process group ``pgid``: pid → ppid."""
    out = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            st = _stat(int(entry))
            if st is not None and st[2] == pgid and st[0] != "Z":
                out[int(entry)] = st[1]
    return out


def _kill_leftovers(pids) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def _start(tmp_path: Path, argv: list[str]) -> tuple[subprocess.Popen, dict[int, int]]:
    """Start ``python -m lenssim ARGV`` in its own session; wait for its two workers. Its stderr
    goes to ``tmp_path/err.txt`` (a pipe would be held open by workers that outlive it)."""
    with open(tmp_path / "err.txt", "w") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "lenssim", *argv],
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,
        )
    t0 = time.monotonic()
    while time.monotonic() - t0 < START_WITHIN_S:
        group = _group(proc.pid)
        workers = [p for p, ppid in group.items() if ppid == proc.pid]
        # two workers and the resource tracker
        if len(workers) >= 3:
            time.sleep(1.0)  # past the initializer: the workers are rendering
            return proc, _group(proc.pid)
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    proc.kill()
    proc.wait()
    _kill_leftovers(_group(proc.pid))
    err = (tmp_path / "err.txt").read_text()
    pytest.fail(f"the workers did not start: rc {proc.returncode}, stderr {err!r}")


def _wait_gone(pids, within_s: float) -> tuple[set[int], float]:
    """The pids still alive after ``within_s`` seconds (or as soon as none is), and the time."""
    t0 = time.monotonic()
    alive = set(pids)
    while alive and time.monotonic() - t0 < within_s:
        alive = {p for p in alive if (st := _stat(p)) is not None and st[0] != "Z"}
        time.sleep(0.05)
    return alive, time.monotonic() - t0


@pytest.mark.parametrize(
    "command",
    [
        ["render", "s.yaml", "-q", "-o", "out", "--tiles", "4", "--jobs", "2"],
        ["sweep", "s.yaml", "-q", "-o", "out", "--jobs", "2", "--set", "render.seed=1,2,3,4"],
    ],
    ids=["render-tiles", "sweep"],
)
def test_workers_die_within_seconds_when_the_parent_is_sigkilled(tmp_path, command):
    (tmp_path / "s.yaml").write_text(SCENE)
    proc, group = _start(tmp_path, command)
    children = set(group) - {proc.pid}
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        alive, waited = _wait_gone(children, GONE_WITHIN_S)
        print(
            f"{command[0]}: {len(children)} processes below the parent, "
            f"{len(alive)} alive after {waited:.2f} s"
        )
        assert not alive, f"still running after the parent's SIGKILL: {sorted(alive)}"
    finally:
        _kill_leftovers(children)


def test_sigterm_stops_a_jobs_render_at_once_with_one_line(tmp_path):
    """SIGTERM: the workers are killed rather than left to finish their bands, the command exits
    143 with ``lenssim: terminated; out unchanged`` and nothing else (no resource-tracker
    warning), and no worker outlives it."""
    (tmp_path / "s.yaml").write_text(SCENE)
    proc, group = _start(tmp_path, ["render", "s.yaml", "-o", "out", "--tiles", "4", "--jobs", "2"])
    children = set(group) - {proc.pid}
    try:
        t0 = time.monotonic()
        os.kill(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
        took = time.monotonic() - t0
        err = (tmp_path / "err.txt").read_text()
        alive, _ = _wait_gone(children, GONE_WITHIN_S)
        print(f"rc {proc.returncode} after {took:.2f} s; stderr {err!r}; {len(alive)} workers alive")
        assert proc.returncode == 143
        assert err.strip().splitlines() == ["lenssim: terminated; out unchanged"], err
        assert took < GONE_WITHIN_S and not alive
        assert not (tmp_path / "out").exists()
    finally:
        _kill_leftovers(children)


@pytest.mark.parametrize("platform", ["linux", "other"])
def test_a_worker_whose_parent_dies_exits_by_prctl_or_by_the_watchdog(tmp_path, platform):
    """lenssim.tiles.die_with_parent in a grandchild: once its parent is SIGKILLed it ends, by the
    kernel's PR_SET_PDEATHSIG on Linux, by the polling thread elsewhere (sys.platform patched)."""
    worker = tmp_path / "worker.py"
    worker.write_text(
        "import os, sys, time\n"
        f"if {platform!r} != 'linux':\n"
        "    sys.platform = 'darwin'\n"
        "from lenssim.tiles import die_with_parent\n"
        "die_with_parent(os.getppid())\n"
        "print('armed', flush=True)\n"
        "time.sleep(120)\n"
    )
    script = tmp_path / "middle.py"
    script.write_text(
        "import subprocess, sys, time\n"
        f"subprocess.Popen([sys.executable, {str(worker)!r}])\n"
        "time.sleep(120)\n"
    )
    middle = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        assert middle.stdout.readline().strip() == "armed"
        group = set(_group(middle.pid)) - {middle.pid}
        assert len(group) == 1
        os.kill(middle.pid, signal.SIGKILL)
        middle.wait()
        alive, waited = _wait_gone(group, GONE_WITHIN_S)
        print(f"{platform}: the worker was gone {waited:.2f} s after its parent's SIGKILL")
        assert not alive
    finally:
        _kill_leftovers(_group(middle.pid))
        middle.kill()


def test_a_worker_whose_parent_already_died_exits_at_once(tmp_path):
    """The parent died before the initializer ran: the pid it was given is no longer its parent."""
    code = (
        "import os; from lenssim.tiles import die_with_parent; "
        "die_with_parent(os.getppid() + 1); print('ran on')"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    print(f"rc {done.returncode}, stdout {done.stdout!r}")
    assert done.returncode == 1 and done.stdout == ""
