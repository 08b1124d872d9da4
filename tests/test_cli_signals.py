"""The command line under signals and concurrency: SIGINT/SIGTERM stop a render at once and leave
the previous outputs; a SIGKILL at the swap never leaves the folder missing; concurrent runs into
one folder each install a complete set or exit 2. Each test runs ``lenssim`` as a subprocess."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lenssim.io import read_exr
from lenssim.io.atomic import atomic_output_dir, check_replaceable

#: A stop is "prompt" within this long after the signal (the issue asks for about a second; the
#: margin covers a loaded 2-core CI machine).
PROMPT_S = 2.0

TINY = """\
name: tiny
render: {{spp: 2, seed: {seed}}}
camera: {{model: pinhole, focal_length_mm: 20.0, sensor: {{resolution: [32, 24]}}}}
objects: [{{type: sphere, center: [0, 0, 3], radius: 0.5}}]
lights: [{{type: constant, radiance: 1.0}}]
"""

#: Several seconds of rendering, in long Mitsuba calls (64x48 px x 100k spp, 2-3 passes).
LONG = TINY.replace("spp: 2", "spp: 100000").replace("[32, 24]", "[64, 48]")


def _cli(*args: str, **env: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "lenssim", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **env},
    )


def _wait_for(proc: subprocess.Popen, line: str, timeout_s: float = 60.0) -> None:
    """Read stderr until ``line`` appears (the test hook's announcement)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = proc.stderr.readline()
        if line in got:
            return
        if not got and proc.poll() is not None:
            break
    proc.kill()
    pytest.fail(f"never saw {line!r}; exit {proc.wait()}: {proc.stderr.read()}")


def _old_output(out: Path) -> dict[str, bytes]:
    with atomic_output_dir(out) as staging:
        (staging / "image.exr").write_bytes(b"previous render")
        (staging / "meta.json").write_text('{"previous": true}')
    return {p.name: p.read_bytes() for p in out.iterdir()}


def _hidden(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize(
    "signum, code, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]
)
def test_signal_during_render_stops_at_once_and_leaves_the_folder(tmp_path, variant, signum, code, word):
    scene = tmp_path / "long.yaml"
    scene.write_text(LONG.format(seed=1))
    out = tmp_path / "out"
    before = _old_output(out)
    proc = _cli(
        "render",
        str(scene),
        "-o",
        str(out),
        "--variant",
        variant,
        LENSSIM_TEST_PAUSE_AT="render",
        LENSSIM_TEST_PAUSE_S="0",
    )
    _wait_for(proc, "paused at render")
    time.sleep(1.5)
    assert proc.poll() is None, "the render finished before the signal: make LONG longer"
    sent = time.monotonic()
    proc.send_signal(signum)
    proc.wait(timeout=30)
    latency_s = time.monotonic() - sent
    err = proc.stderr.read().strip().splitlines()
    assert proc.returncode == code, err
    print(f"{signal.Signals(signum).name}: exit {code} {latency_s:.3f} s after the signal")
    assert latency_s < PROMPT_S, f"stopped {latency_s:.2f} s after the signal"
    assert err == [f"lenssim: {word}; {out} unchanged"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _hidden(tmp_path) == []


@pytest.mark.parametrize("phase", ["swap", "swapped"])
def test_sigkill_at_the_swap_leaves_a_complete_folder_and_the_next_run_cleans_up(tmp_path, variant, phase):
    """Killed just before or just after the exchange: the name holds the old or the new set, whole."""
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.format(seed=3))
    out = tmp_path / "out"
    before = _old_output(out)
    proc = _cli("render", str(scene), "-o", str(out), "--variant", variant, "-q", LENSSIM_TEST_PAUSE_AT=phase)
    _wait_for(proc, f"paused at {phase}")
    proc.kill()
    proc.wait()
    assert check_replaceable(out) is None  # a complete set: its marker matches its files
    files = {p.name: p.read_bytes() for p in out.iterdir()}
    if phase == "swap":
        assert files == before
    else:
        assert sorted(files) == [".lenssim", "image.exr", "image.png", "meta.json"]
        assert read_exr(out / "image.exr")[1]["lenssim:seed"] == 3
    assert len(_hidden(tmp_path)) == 1  # the killed run's staging folder (new or old set)

    again = subprocess.run(
        [sys.executable, "-m", "lenssim", "render", str(scene), "-o", str(out), "--variant", variant, "-q"],
        capture_output=True,
        text=True,
    )
    assert again.returncode == 0, again.stderr
    assert _hidden(tmp_path) == []
    assert check_replaceable(out) is None


def test_concurrent_renders_into_one_folder_each_install_a_whole_set_or_exit_2(tmp_path, variant):
    runs = 8
    procs = []
    for seed in range(runs):
        scene = tmp_path / f"s{seed}.yaml"
        scene.write_text(TINY.format(seed=seed))
        procs.append(_cli("render", str(scene), "-o", str(tmp_path / "out"), "--variant", variant, "-q"))
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    for code, err in results:
        assert code in (0, 2) and "Traceback" not in err, err
        assert code == 0 or len(err.strip().splitlines()) == 1, err
    assert any(code == 0 for code, _ in results)
    out = tmp_path / "out"
    assert check_replaceable(out) is None
    meta = json.loads((out / "meta.json").read_text())
    assert read_exr(out / "image.exr")[1]["lenssim:seed"] == meta["seed"]  # one run's files
    assert _hidden(tmp_path) == []


def test_interrupt_arriving_at_the_swap_says_the_new_outputs_were_installed(tmp_path, variant):
    """SIGINT is held back from the exchange to the old set's removal, then reported truthfully."""
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.format(seed=5))
    out = tmp_path / "out"
    _old_output(out)
    proc = _cli(
        "render", str(scene), "-o", str(out), "--variant", variant, "-q",
        LENSSIM_TEST_PAUSE_AT="swapped", LENSSIM_TEST_PAUSE_S="0.5",
    )  # fmt: skip
    _wait_for(proc, "paused at swapped")
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    assert proc.returncode == 130
    assert proc.stderr.read().strip() == f"lenssim: interrupted; the new outputs were installed in {out}"
    assert read_exr(out / "image.exr")[1]["lenssim:seed"] == 5
    assert check_replaceable(out) is None and _hidden(tmp_path) == []


def test_sigterm_while_writing_removes_the_staging_folder(tmp_path, variant):
    """A run terminated with its outputs half-way to the folder leaves no hidden folder behind."""
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.format(seed=6))
    out = tmp_path / "out"
    before = _old_output(out)
    proc = _cli(
        "render", str(scene), "-o", str(out), "--variant", variant, "-q",
        LENSSIM_TEST_PAUSE_AT="written", LENSSIM_TEST_PAUSE_S="0.5",
    )  # fmt: skip
    _wait_for(proc, "paused at written")
    assert len(_hidden(tmp_path)) == 1  # the staging folder, full
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)
    assert proc.returncode == 143
    assert proc.stderr.read().strip() == f"lenssim: terminated; {out} unchanged"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _hidden(tmp_path) == []


def test_unexpected_error_is_one_line_without_traceback(monkeypatch, capsys):
    from lenssim import cli

    def broken(argv=None, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(cli, "main", broken)
    monkeypatch.delenv("LENSSIM_DEBUG", raising=False)
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # run() installs its own
    monkeypatch.setattr("threading.excepthook", __import__("threading").excepthook)
    with pytest.raises(SystemExit) as exit_info:
        cli.run()
    assert exit_info.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "lenssim: internal error: RuntimeError: boom at test_cli_signals.py:"
    )


@pytest.mark.parametrize("chained,code,word", [("cause", 143, "terminated"), ("context", 130, "interrupted")])
def test_an_error_raised_from_an_interrupt_is_the_interrupt(
    tmp_path, monkeypatch, capsys, chained, code, word
):
    """A SIGTERM/SIGINT inside drjit's custom op comes back as ``RuntimeError: drjit.custom(...)``
    raised from our KeyboardInterrupt: it exits 143/130 with the stop message, not "internal error"."""
    from lenssim import cli, sweep

    def stopped(*args, **kwargs):
        interrupt = cli._Terminated() if chained == "cause" else KeyboardInterrupt()
        try:
            raise interrupt
        except KeyboardInterrupt as exc:
            if chained == "cause":
                raise RuntimeError("drjit.custom(<mitsuba.python.util._RenderOp>): error") from exc
            raise RuntimeError("drjit.custom(<mitsuba.python.util._RenderOp>): error")  # noqa: B904

    monkeypatch.setattr(sweep, "run", stopped)
    monkeypatch.delenv("LENSSIM_DEBUG", raising=False)
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # run() installs its own
    monkeypatch.setattr("threading.excepthook", __import__("threading").excepthook)
    scene = tmp_path / "s.yaml"
    scene.write_text(TINY.format(seed=0))
    argv = ["lenssim", "sweep", str(scene), "-q", "--set", "camera.focal_length_mm=20,30"]
    monkeypatch.setattr(sys, "argv", [*argv, "-o", str(tmp_path / "sw")])
    with pytest.raises(SystemExit) as exit_info:
        cli.run()
    assert exit_info.value.code == code
    assert capsys.readouterr().err.strip() == f"lenssim: {word}"


def test_in_process_main_returns_130_on_interrupt_and_keeps_the_process(tmp_path, monkeypatch, capsys):
    """``cli.main`` called in-process (a notebook, a test) returns 130 on Ctrl-C during the render
    instead of ending the interpreter with os._exit; only the console entry exits at once."""
    from lenssim import cli

    def interrupted(api, loaded, variant, *progress):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_render_in_thread", interrupted)
    scene = tmp_path / "s.yaml"
    scene.write_text(
        "camera: {model: pinhole, focal_length_mm: 20, sensor: {width_mm: 8, resolution: [8, 6]}}\n"
    )
    out = tmp_path / "out"
    assert cli.main(["render", str(scene), "-o", str(out)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists()


def test_interrupt_python_cannot_raise_prints_no_traceback(tmp_path):
    """A SIGINT landing in importlib's module-lock callback during start-up printed "Exception
    ignored in ... KeyboardInterrupt" with a traceback before "lenssim: interrupted". The console
    entry drops unraisable (and thread) KeyboardInterrupts, and passes every other one on."""
    code = (
        "import threading, lenssim.cli as cli\n"
        "class Bomb:\n"
        "    def __init__(self, exc): self.exc = exc\n"
        "    def __del__(self): raise self.exc\n"
        "def stop(): raise KeyboardInterrupt\n"
        "def fake_main(argv=None, **kw):\n"
        "    Bomb(KeyboardInterrupt())\n"
        "    Bomb(cli._Terminated())\n"
        "    t = threading.Thread(target=stop); t.start(); t.join()\n"
        "    Bomb(ValueError('not an interrupt'))\n"
        "    return 0\n"
        "cli.main = fake_main\n"
        "cli.run()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    print(proc.stderr)
    assert proc.returncode == 0
    assert "KeyboardInterrupt" not in proc.stderr and "_Terminated" not in proc.stderr
    assert "ValueError: not an interrupt" in proc.stderr  # the default hook for everything else


def test_a_file_written_into_the_folder_at_the_swap_fails_the_run_and_stays(tmp_path, variant):
    """Finding 3 end to end: a user's file appearing just before the exchange is not hidden in a
    staging folder; the run says so in one line, exits 2 and replaces nothing."""
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.format(seed=7))
    out = tmp_path / "a"
    before = _old_output(out)
    proc = _cli(
        "render", str(scene), "-o", str(out), "--variant", variant, "-q",
        LENSSIM_TEST_PAUSE_AT="swap", LENSSIM_TEST_PAUSE_S="1.5",
    )  # fmt: skip
    _wait_for(proc, "paused at swap")
    (out / "notes.txt").write_text("user data")
    proc.wait(timeout=60)
    err = proc.stderr.read().strip()
    print(err)
    assert proc.returncode == 2
    assert err == (
        f"{scene}:1: -o: {out} changed while lenssim replaced it: it holds files lenssim did not "
        "write (notes.txt); nothing was replaced"
    )
    assert {p.name: p.read_bytes() for p in out.iterdir()} == {**before, "notes.txt": b"user data"}
    assert _hidden(tmp_path) == []
