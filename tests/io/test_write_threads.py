"""``lenssim.io.outputs.WRITE_THREADS`` > 1: the files of one folder written side by side give the
same folder as one at a time, a failure names the first failing file in order, and no thread
writes into the staging folder once the block has ended."""

from __future__ import annotations

import errno
import threading
import time

import numpy as np
import pytest

from lenssim.io import outputs
from lenssim.io.atomic import atomic_output_dir
from lenssim.io.exr import write_exr
from lenssim.io.png import write_png

RNG = np.random.default_rng(3)
IMAGE = RNG.random((64, 96, 3))
RAW = np.round(RNG.random((64, 96)) * 1000)


def _jobs(write) -> None:
    write("raw.png", lambda p: write_png(p, np.repeat(RAW[..., None], 3, axis=2)))
    write("raw.exr", lambda p: write_exr(p, RAW, {"lenssim:spp": 4}))
    write("image.exr", lambda p: write_exr(p, IMAGE, {"lenssim:spp": 4}))
    write("image.png", lambda p: write_png(p, IMAGE, 2.0))
    write("meta.json", lambda p: p.write_text("{}"))


def _folder(out, threads):
    with atomic_output_dir(out) as staging, outputs._Writer(staging, out, 0, threads) as write:
        _jobs(write)
    return {p.name: p.read_bytes() for p in out.iterdir()}


def test_threads_write_the_same_folder_as_one_at_a_time(tmp_path):
    one, three = _folder(tmp_path / "one", 1), _folder(tmp_path / "three", 3)
    assert set(one) == {".lenssim", "raw.png", "raw.exr", "image.exr", "image.png", "meta.json"}
    one.pop(".lenssim"), three.pop(".lenssim")  # owner record and time differ
    assert one == three


@pytest.mark.parametrize("threads", [1, 3])
def test_a_failure_names_the_first_failing_file_and_keeps_the_old_folder(tmp_path, threads):
    out = tmp_path / "out"
    before = _folder(out, 1)

    def full(path):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    with pytest.raises(outputs.OutputError) as failed:
        with atomic_output_dir(out) as staging, outputs._Writer(staging, out, 10**6, threads) as write:
            write("image.exr", lambda p: (time.sleep(0.05), write_exr(p, IMAGE)))
            write("raw.exr", full)
            write("meta.json", full)
    print("failed:", failed.value)
    assert str(failed.value).startswith(f"{out / 'raw.exr'}: could not be written: no space left")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_an_interrupt_waits_for_running_files_and_leaves_no_staging_folder(tmp_path):
    out = tmp_path / "out"
    both_running, finished = threading.Barrier(3, timeout=5), []

    def slow(path):
        both_running.wait()
        time.sleep(0.2)
        path.write_text("{}")
        finished.append(path)

    with pytest.raises(KeyboardInterrupt):
        with atomic_output_dir(out) as staging, outputs._Writer(staging, out, 0, 2) as write:
            write("meta.json", slow)
            write("image.exr", slow)
            write("image.png", slow)  # queued behind the two: cancelled
            both_running.wait()
            raise KeyboardInterrupt
    assert len(finished) == 2  # both running files finished before the staging folder went
    assert list(tmp_path.iterdir()) == []
