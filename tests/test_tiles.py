"""Sweeps and tiled renders in worker processes and on a Dask cluster (a 2-worker LocalCluster):
the images are bit for bit those of the same work done in this process."""

from __future__ import annotations

import numpy as np
import pytest

from lenssim import sweep, tiles

SCENE = {
    "name": "tiles",
    "render": {"spp": 2, "seed": 5},
    "camera": {
        "model": "thin_lens",
        "sensor": {"width_mm": 36.0, "resolution": [24, 18]},
        "focal_length_mm": 50.0,
        "f_number": 2.8,
        "focus_distance_m": 2.0,
    },
    "objects": [{"type": "sphere", "center": [0, 0, 2], "radius": 0.3, "reflectance": [0.7, 0.5, 0.3]}],
    "lights": [{"type": "constant", "radiance": 0.5}],
}


def test_bands_cover_the_image_in_order():
    assert tiles.plan_bands(18, 4) == [(0, 5), (5, 5), (10, 4), (14, 4)]
    assert tiles.plan_bands(3, 10) == [(0, 1), (1, 1), (2, 1)]


@pytest.mark.parametrize(
    "args,words",
    [
        (["--tiles", "0"], "--tiles: got 0; expected at least 1"),
        (["--tiles", "-3"], "--tiles: got -3; expected at least 1"),
        (["--tiles", "100"], "--tiles: got 100; expected at most 18 (the image's rows)"),
        (["--tiles", "2", "--jobs", "0"], "--jobs: got 0; expected at least 1"),
        (["--jobs", "4"], "--jobs: got 4 without --tiles"),
        (["--dask", "127.0.0.1:8786"], "--dask: given without --tiles"),
    ],
)
def test_cli_bad_tiles_jobs_and_dask_are_one_line_exit_2(tmp_path, capsys, args, words):
    import yaml

    from lenssim.cli import main

    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(SCENE))
    out = tmp_path / "never"
    assert main(["render", str(scene), "-q", "-o", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{scene}:1: ") and words in err and "\n" not in err, err
    assert not out.exists()


@pytest.mark.parametrize("command", ["render", "sweep"])
@pytest.mark.parametrize(
    "address,words",
    [
        ("notanaddress", "--dask: got 'notanaddress'; expected HOST:PORT"),
        ("foo://h:1", "unknown scheme 'foo'"),
        ("h:99999", "--dask: got 'h:99999'"),
        ("127.0.0.1:1", "--dask: cannot reach tcp://127.0.0.1:1 ("),
    ],
)
def test_cli_bad_or_unreachable_dask_is_one_line_exit_2(
    tmp_path, capsys, monkeypatch, command, address, words
):
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    import gc
    import time

    import yaml

    from lenssim.cli import main

    monkeypatch.setattr(tiles, "DASK_TIMEOUT_S", 0.5)
    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(SCENE))
    out = tmp_path / "never"
    more = ["--tiles", "2"] if command == "render" else ["--set", "camera.f_number=2,4"]
    t0 = time.monotonic()
    assert main([command, str(scene), "-q", "-o", str(out), "--dask", address, *more]) == 2
    assert time.monotonic() - t0 < 10
    gc.collect()  # a half-made Client must not print "Exception ignored in ... __del__"
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{scene}:1: ") and words in err and "\n" not in err, err
    assert not out.exists()


def test_tiled_render_and_sweep_are_bit_identical_locally_in_jobs_and_on_dask(variant):
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")
    local = tiles.render_tiled(SCENE, 3, variant=variant)
    assert local.image.shape == (18, 24, 3)
    axes = {"camera.f_number": [2.0, 4.0]}
    local_sweep = sweep.run(SCENE, axes, variant=variant)
    in_jobs = sweep.run(SCENE, axes, variant=variant, jobs=2)
    assert all(
        np.array_equal(a.image, b.image) for a, b in zip(local_sweep.results, in_jobs.results, strict=True)
    )
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        on_dask = tiles.render_tiled(SCENE, 3, variant=variant, dask=cluster.scheduler_address)
        dask_sweep = sweep.run(SCENE, axes, variant=variant, dask=cluster.scheduler_address)
    assert np.array_equal(local.image, on_dask.image)
    assert all(
        np.array_equal(a.image, b.image) for a, b in zip(local_sweep.results, dask_sweep.results, strict=True)
    )
