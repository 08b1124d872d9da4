"""Tiled renders are the untiled render bit for bit, whatever the band count; sweeps and tiled
renders in worker processes and on a Dask cluster (a 2-worker LocalCluster) are bit for bit the
same work done in this process."""

from __future__ import annotations

from pathlib import Path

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


NO_LENS = {"camera.f_number": None, "camera.focus_distance_m": None}
PINHOLE = {"camera.model": "pinhole", **NO_LENS}
TEXTURE = str(Path(__file__).resolve().parents[1] / "scenes" / "textures" / "astronaut.jpg")
#: Scenes whose tiled render must equal the untiled one: each camera model and time model, both
#: integrators, two passes, a bitmap texture, the spectral variant; images of a few hundred
#: pixels. At 2 and 4 spp (4: Mitsuba's coalesced accumulation) a pixel's samples never fall in
#: two threads' blocks of lanes, so the untiled render is deterministic. Not 3, 5, ... spp, nor a
#: filter wider than a pixel: there two untiled renders can already differ in the last bit
#: (docs/sweeps.md).
CASES = {
    "thin_lens-path": ({}, None),
    "thin_lens-path-2-passes": ({"render.max_samples_per_pass": 600}, None),
    # 256×128×4 lanes: the bands below row 64 start past rows.ALIGN_LANES, where the sampler's
    # index offset is not 0 (in the smaller images every band's lanes start at lane 0, masked).
    "thin_lens-path-256x128-4spp": ({"camera.sensor.resolution": [256, 128], "render.spp": 4}, None),
    "pinhole-direct-4spp": ({**PINHOLE, "render.integrator": "direct", "render.spp": 4}, None),
    "pinhole-rolling-shutter-moving-camera": (
        {
            **PINHOLE,
            "camera.exposure_s": 0.002,
            "camera.shutter": {"type": "rolling", "readout_s": 0.01},
            "camera.motion": {"angular_velocity_deg_s": [0.0, 40.0, 0.0], "velocity_m_s": [0.3, 0.0, 0.0]},
        },
        None,
    ),
    "lens_system-spectral": (
        {
            "camera.model": "lens_system",
            "camera.lens": {"file": "achromat_100mm"},
            "camera.f_number": 8.0,
            "camera.focus_distance_m": 3.0,
            "camera.focal_length_mm": None,
            "objects.0.center": [0, 0, 3.0],
        },
        "llvm_ad_spectral",
    ),
    "thin_lens-spectral-4spp": ({"render.spp": 4}, "llvm_ad_spectral"),
    "fisheye": (
        {
            **NO_LENS,
            "camera.model": "fisheye",
            "camera.focal_length_mm": None,
            "camera.intrinsics": {"fx": 10.0, "fy": 10.0, "cx": 11.5, "cy": 8.5},
            "camera.fisheye": {"k1": 0.02, "k2": -0.004, "k3": 0.0, "k4": 0.0},
        },
        None,
    ),
    "orthographic": (
        {
            **NO_LENS,
            "camera.model": "orthographic",
            "camera.focal_length_mm": None,
            "camera.view_width_m": 1.0,
        },
        None,
    ),
    "weak_perspective": (
        {**NO_LENS, "camera.model": "weak_perspective", "camera.reference_depth_m": 2.0},
        None,
    ),
    "thin_lens-image-texture": (  # ray differentials (scaled by 1/sqrt(spp)) filter the bitmap
        {
            "objects": [
                *SCENE["objects"],
                {
                    "type": "rectangle",
                    "center": [0, 0, 3],
                    "size": [2, 2],
                    "normal": [0, 0, -1],
                    "reflectance": {"image": TEXTURE},
                },
            ]
        },
        None,
    ),
}


def _scene(changes: dict) -> dict:
    import copy

    data = copy.deepcopy(SCENE)
    for key, value in changes.items():
        *path, last = key.split(".")
        node = data
        for part in path:
            node = node[int(part)] if isinstance(node, list) else node[part]
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    return data


@pytest.mark.parametrize("case", list(CASES))
def test_tiled_render_is_the_untiled_render_bit_for_bit(case, variant):
    from lenssim.api import render
    from lenssim.scene.loader import scene_from_data

    changes, case_variant = CASES[case]
    data = _scene(changes)
    name = case_variant or variant
    whole = render(scene_from_data(data), variant=name).image
    assert np.isfinite(whole).all() and whole.max() > 0
    for bands in (1, 2, 3, 7):
        tiled = tiles.render_tiled(data, bands, variant=name).image
        differ = int(np.count_nonzero(np.any(tiled != whole, axis=-1)))
        print(f"{case}: {bands} bands, {differ} of {whole.shape[0] * whole.shape[1]} pixels differ")
        assert differ == 0


def test_cli_tiled_image_exr_is_the_untiled_one(tmp_path, variant):
    """``lenssim render --tiles N``: the written image.exr holds the untiled render's pixels."""
    import yaml

    from lenssim.cli import main
    from lenssim.io.exr import read_exr

    data = _scene({"render.variant": variant})
    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(data))
    images = {}
    for args in ([], ["--tiles", "3"], ["--tiles", "7", "--jobs", "2"]):
        out = tmp_path / ("untiled" if not args else "_".join(args).strip("-"))
        assert main(["render", str(scene), "-q", "-o", str(out), *args]) == 0
        images[" ".join(args) or "untiled"] = read_exr(out / "image.exr")[0]
    whole = images.pop("untiled")
    for how, image in images.items():
        print(f"{how}: {int(np.count_nonzero(np.any(image != whole, axis=-1)))} pixels differ")
        assert np.array_equal(image, whole), how


def test_other_samplers_fall_back_to_crop_windows_that_depend_on_the_band_count(variant):
    """The stratified sampler is not reproduced (lenssim/rendering/rows.py): its bands are crop
    windows with their own seeds, so the image changes with the number of bands."""
    from lenssim.rendering.rows import exact_rows_reason

    assert "stratified" in exact_rows_reason(variant, "stratified")
    data = _scene({"render.sampler": "stratified", "render.spp": 4})
    one, three = (tiles.render_tiled(data, n, variant=variant).image for n in (1, 3))
    assert one.shape == three.shape and np.isfinite(three).all()
    assert np.array_equal(one[:6], three[:6]) and not np.array_equal(one[6:], three[6:])


def test_global_index_sampler_draws_the_independent_samplers_numbers(variant):
    """With offset 0 it draws Mitsuba's ``independent`` numbers; with offset k, lane i draws
    what lane k + i of the whole wavefront draws."""
    from lenssim.rendering import renderer, rows

    renderer.set_variant(variant)
    import mitsuba as mi

    builtin = mi.load_dict({"type": "independent", "seed": 11})
    builtin.seed(7, 1000)
    expected = np.array([np.array(builtin.next_1d()) for _ in range(3)])
    mine = rows.sampler_class()(mi.Properties(), 11, 0)
    mine.seed(7, 1000)
    assert np.array_equal(np.array([np.array(mine.next_1d()) for _ in range(3)]), expected)
    shifted = rows.sampler_class()(mi.Properties(), 11, 600)
    shifted.seed(7, 400)
    assert np.array_equal(np.array([np.array(shifted.next_1d()) for _ in range(3)]), expected[:, 600:])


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
    """Worker processes (``processes=True``): each worker imports lenssim and Mitsuba afresh, the
    tasks go to it pickled and the RenderResults come back pickled over TCP, as on a real cluster.
    ``processes=False`` would be faster but weaker: its workers share this process, and there
    distributed pickles the tasks but hands results back by reference (an unpicklable result came
    back). Most of the time is four processes importing Mitsuba (two ``--jobs``, two Dask workers)."""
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


def test_the_band_s_base_seed_comes_from_the_scene_dict_and_an_unreadable_one_fails_loudly(variant):
    """Mitsuba adds the sampler's own seed to ``mi.render``'s; a loaded sampler shows it only in
    its text (``mi.traverse`` lists nothing). rows.py takes it from the scene dictionary, checks
    it against Mitsuba 3.9's text where that reads, and without the dictionary's value refuses a
    text it cannot read (a clear ValueError, not a band drawn with another seed)."""
    from lenssim.rendering import renderer, rows

    renderer.set_variant(variant)
    import mitsuba as mi

    assert rows.dict_base_seed({"sensor": {"sampler": {"type": "independent", "seed": 9}}}) == 9
    assert rows.dict_base_seed({"sensor": {"sampler": {"type": "independent"}}}) == 0  # Mitsuba's default
    assert rows.dict_base_seed({"type": "scene"}) is None
    real = mi.load_dict({"type": "independent", "seed": 1234})
    print(str(real).replace("\n", " "))
    assert rows._base_seed(real) == 1234, "Mitsuba's sampler text no longer shows 'base_seed = N'"
    assert rows._base_seed(real, 1234) == 1234
    with pytest.raises(
        ValueError, match="seeds the sampler with 5 but the loaded sampler's base seed is 1234"
    ):
        rows._base_seed(real, 5)
    other_text = type(  # a sampler whose text another Mitsuba might write
        "Sampler", (), {"class_name": lambda self: "IndependentSampler", "__str__": lambda self: "X[seed=3]"}
    )()
    with pytest.raises(ValueError, match="cannot read the sampler's base seed: Mitsuba 3"):
        rows._base_seed(other_text)
    assert rows._base_seed(other_text, 3) == 3
    with pytest.raises(ValueError, match="needs the independent sampler"):
        rows._base_seed(mi.load_dict({"type": "stratified", "seed": 3}), 3)


def test_a_band_is_bit_for_bit_with_the_seed_from_the_scene_dict_alone(variant, monkeypatch):
    """With the sampler's text made unreadable, the tiled render still equals the untiled one:
    the renderer passes the scene dictionary's seed (5 here, not Mitsuba's default 0)."""
    import re

    from lenssim.api import render
    from lenssim.rendering import rows
    from lenssim.scene.loader import scene_from_data

    data = _scene({})
    assert data["render"]["seed"] != 0
    whole = render(scene_from_data(data), variant=variant).image
    monkeypatch.setattr(rows, "_BASE_SEED_TEXT", re.compile(r"(?!)"))  # matches nothing
    tiled = tiles.render_tiled(data, 3, variant=variant).image
    differ = int(np.count_nonzero(np.any(tiled != whole, axis=-1)))
    print(f"3 bands, the seed from the dictionary only: {differ} pixels differ")
    assert differ == 0


def test_a_tiled_render_records_its_bands_and_warns_when_they_are_crop_windows(tmp_path, capsys, variant):
    """``meta.json → tiles`` records the band count and whether the bands are the untiled rows bit
    for bit; a fallback (a scalar variant, a sampler other than independent) prints one warning
    line on stderr, none with ``-q``; an untiled render has no ``tiles`` key (attack3 #5)."""
    import json

    import yaml

    from lenssim.cli import main

    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(_scene({"render.variant": variant})))
    runs = {
        "exact": (["--tiles", "3"], {"bands": 3, "exact_rows": True, "reason": None}, False),
        "scalar": (["--tiles", "3", "--variant", "scalar_rgb"], "scalar", True),
        "stratified-quiet": (
            ["--tiles", "2", "-q", "--set", "render.sampler=stratified"],
            "stratified",
            False,
        ),
        "untiled": ([], None, False),
    }
    for name, (args, expected, warns) in runs.items():
        capsys.readouterr()
        out = tmp_path / name
        quiet = [] if "-q" in args or warns or name == "exact" else ["-q"]
        assert main(["render", str(scene), "-o", str(out), *quiet, *args]) == 0
        err = capsys.readouterr().err
        meta = json.loads((out / "meta.json").read_text())
        with capsys.disabled():
            print(f"{name}: tiles {meta.get('tiles')}; stderr {err.strip()!r}")
        if expected is None:
            assert "tiles" not in meta
        elif isinstance(expected, dict):
            assert meta["tiles"] == expected
        else:
            rec = meta["tiles"]
            assert rec["exact_rows"] is False and expected in rec["reason"]
            assert rec["bands"] == int(args[1])
        if warns:
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("lenssim: warning: --tiles 3: ")
            assert "not the untiled one bit for bit" in lines[0]
        else:
            assert err == ""
