"""Start-up cost of small commands, and the share of output writing (issue 11 §2, docs/sweeps.md).

Processes (each run as a fresh process, all of them interleaved round by round so that the load
of a shared machine falls on every side alike; the order rotates each round):

* ``empty_python``: ``python -c pass``;
* ``info``: ``lenssim info scenes/depth_of_field.yaml``;
* ``tiny_render``: ``lenssim render scenes/depth_of_field.yaml`` at 64×48 × 1 spp, ``-q``, into a
  fresh folder each run: it loads and validates the YAML scene, renders through the lenssim camera
  plugin (llvm_ad_rgb) and writes ``image.exr``, ``image.png``, ``meta.json`` and the ``.lenssim``
  marker atomically (fsync'd);
* ``bare_mitsuba_tiny``: ``benchmarks/bare_mitsuba_tiny.py``: the same geometry, materials, lights,
  integrator and resolution written as a Mitsuba dict by hand, Mitsuba's built-in ``thinlens``,
  ``mi.render`` at 1 spp and one EXR written by ``mi.Bitmap.write`` (no PNG, no metadata, no fsync);
* ``bare_mitsuba_tiny+numpy_yaml``: the same script after ``import numpy, yaml`` (then run by
  ``runpy``): the floor of any lenssim render, which reads YAML and holds its images in numpy
  (Mitsuba itself imports neither). Reported beside the others as ``floor_over_bare_*`` and
  ``tiny_over_floor_*``: a target ratio over the bare script below ``floor_over_bare`` cannot be
  met by lenssim's own code.

Python's bytecode cache is on for every side (``PYTHONDONTWRITEBYTECODE`` removed, the cache in a
temporary ``PYTHONPYCACHEPREFIX``) as it is for an installed lenssim; drjit's kernel cache
(``~/.drjit``) is warm after the warm-up rounds. Reported: median and minimum wall and CPU
(user + sys of the child) seconds, and the median of the per-round ratio tiny / bare.

Output writing (``--writing``): in one process, a 768×512 pipeline scene
(``scenes/sensor_noise.yaml`` at 4 spp) is rendered once; then the sensor pipeline
(:func:`lenssim.pipeline.chain.run`) and :func:`lenssim.io.outputs.write_outputs` (six files and
the marker, each replacing the output written two rounds before) alternate ``--repeats`` times,
the writing once with ``WRITE_THREADS`` threads and once with 2 (order alternating by round);
reported: median CPU and wall of each, their ratio, and the median of the per-round ratios.

Compression (``--compression``): each lossless EXR compression (none, RLE, ZIPS, ZIP, PIZ) on a
raw mosaic, a demosaiced image and two irradiance images (noisy: sensor_noise at 4 spp; smooth:
depth_of_field at 64 spp), 768×512, encoded in memory, with the one lenssim writes (the sensor's
files: :data:`lenssim.io.outputs.SENSOR_EXR_COMPRESSION`; images: the probe of
:mod:`lenssim.io.exr`); and the PNG previews (and the depth_of_field preview) by
:func:`lenssim.io.png.encode_png` (its rule, level 0 stored, level 1) against Pillow (level 1,
default and Z_RLE strategies; level 6): minimum CPU ms of 5 and size (the tables in
docs/outputs.md).

``--baseline-tree DIR`` (a source tree of another commit, e.g. ``git archive COMMIT | tar -x -C
DIR``) adds ``info@base`` and ``tiny_render@base``: the same commands run from that tree
(``PYTHONPATH`` and the working directory: ``python -c`` puts the working directory first on
``sys.path``, ahead of ``PYTHONPATH``, so from this repository's root it would import this tree's
lenssim), interleaved with the others, for before/after figures under the same load.

Run: ``python benchmarks/bench_startup.py [--rounds 15] [--writing] [--baseline-tree DIR]``;
results go to ``benchmarks/results_startup.json`` (the sections a run does not measure are kept).
A writing baseline: ``PYTHONPATH=DIR python benchmarks/bench_startup.py --no-processes --writing
--writing-key writing@base``, alternated with the same run without ``PYTHONPATH``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "depth_of_field.yaml"
LENSSIM = str(Path(sys.executable).with_name("lenssim"))


#: What the ``lenssim`` console script runs (``python -c`` of it, so that a baseline tree on
#: ``PYTHONPATH`` runs the same way).
_ENTRY = "import sys; from lenssim.cli import run; sys.argv[0] = 'lenssim'; sys.exit(run())"


#: The bare script after ``import numpy, yaml`` (the floor of a lenssim render; module docstring),
#: numpy imported under the environment the ``lenssim`` command sets for itself
#: (``lenssim.cli.COMMAND_ENVIRONMENT``: one OpenBLAS thread unless the user chose otherwise).
_FLOOR = (
    "import os, sys, runpy; "
    "os.environ['OPENBLAS_NUM_THREADS'] = os.environ.get('OPENBLAS_NUM_THREADS') or '1'; "
    "import numpy, yaml; "
    f"sys.argv[0] = {str(ROOT / 'benchmarks' / 'bare_mitsuba_tiny.py')!r}; "
    "runpy.run_path(sys.argv[0], run_name='__main__')"
)


def _commands(tmp: str, baseline: str | None) -> dict[str, tuple[list[str], str | None]]:
    tiny = ["--set", "camera.sensor.resolution=[64,48]", "--set", "render.spp=1"]
    lenssim = [sys.executable, "-c", _ENTRY]
    cmds: dict[str, tuple[list[str], str | None]] = {
        "empty_python": ([sys.executable, "-c", "pass"], None),
        "info": ([*lenssim, "info", str(SCENE)], None),
        "tiny_render": ([*lenssim, "render", str(SCENE), *tiny, "-o", f"{tmp}/tiny{{n}}", "-q"], None),
        "bare_mitsuba_tiny": (
            [sys.executable, str(ROOT / "benchmarks" / "bare_mitsuba_tiny.py"), f"{tmp}/b{{n}}.exr"],
            None,
        ),
        "bare_mitsuba_tiny+numpy_yaml": ([sys.executable, "-c", _FLOOR, f"{tmp}/f{{n}}.exr"], None),
    }
    if baseline:
        cmds["info@base"] = (cmds["info"][0], baseline)
        cmds["tiny_render@base"] = (cmds["tiny_render"][0], baseline)
    return cmds


def _run(cmd: list[str], n: int, env: dict, tree: str | None) -> tuple[float, float]:
    cmd = [c.replace("{n}", str(n)) for c in cmd]
    if tree is not None:
        env = {**env, "PYTHONPATH": tree}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env, cwd=tree or ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def bench_processes(rounds: int, warmup: int = 2, baseline: str | None = None) -> dict:
    """Interleaved process timings (see the module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = f"{tmp}/pycache"
        cmds = _commands(tmp, baseline)
        names = list(cmds)
        samples: dict[str, list[tuple[float, float]]] = {k: [] for k in names}
        n = 0
        for r in range(warmup + rounds):
            order = names[r % len(names) :] + names[: r % len(names)]
            for name in order:
                n += 1
                timing = _run(cmds[name][0], n, env, cmds[name][1])
                if r >= warmup:
                    samples[name].append(timing)
    out: dict = {"rounds": rounds}
    for name, s in samples.items():
        walls, cpus = [w for w, _ in s], [c for _, c in s]
        out[name] = {
            "wall_median_s": statistics.median(walls),
            "wall_min_s": min(walls),
            "cpu_median_s": statistics.median(cpus),
            "cpu_min_s": min(cpus),
        }
    tiny, bare = samples["tiny_render"], samples["bare_mitsuba_tiny"]
    out["tiny_over_bare_wall_median_of_rounds"] = statistics.median(
        t[0] / b[0] for t, b in zip(tiny, bare, strict=True)
    )
    out["tiny_over_bare_cpu_median_of_rounds"] = statistics.median(
        t[1] / b[1] for t, b in zip(tiny, bare, strict=True)
    )
    out["tiny_over_bare_wall_min"] = out["tiny_render"]["wall_min_s"] / out["bare_mitsuba_tiny"]["wall_min_s"]
    floor = samples["bare_mitsuba_tiny+numpy_yaml"]
    for key, (a, b) in {"floor_over_bare": (floor, bare), "tiny_over_floor": (tiny, floor)}.items():
        for i, what in enumerate(("wall", "cpu")):
            out[f"{key}_{what}_median_of_rounds"] = statistics.median(
                x[i] / y[i] for x, y in zip(a, b, strict=True)
            )
    out["floor_over_bare_wall_min"] = min(w for w, _ in floor) / out["bare_mitsuba_tiny"]["wall_min_s"]
    if baseline:
        for name in ("info", "tiny_render"):
            base = samples[f"{name}@base"]
            out[f"{name}@base_over_bare_cpu_median_of_rounds"] = statistics.median(
                t[1] / b[1] for t, b in zip(base, bare, strict=True)
            )
            out[f"{name}@base_over_bare_wall_median_of_rounds"] = statistics.median(
                t[0] / b[0] for t, b in zip(base, bare, strict=True)
            )
    return out


def bench_writing(repeats: int) -> dict:
    """CPU and wall time of the sensor pipeline and of writing its outputs (in this process).

    Each round runs the pipeline, then writes its outputs with :data:`lenssim.io.outputs.
    WRITE_THREADS` threads and (where the module has that setting) with 2 threads (1 if the
    setting is not 1), in an order
    that alternates by round; the two write into folders of their own, each replacing the
    output it wrote two rounds before (as a re-render into the same folder does).
    """
    from lenssim.io import outputs
    from lenssim.io.outputs import write_outputs
    from lenssim.pipeline import chain
    from lenssim.rendering.renderer import render
    from lenssim.scene.loader import load_scene

    loaded = load_scene(ROOT / "scenes" / "sensor_noise.yaml", ["render.spp=4"])
    result = render(loaded)
    irradiance = result.image
    threads = getattr(outputs, "WRITE_THREADS", None)
    alt = 2 if threads == 1 else 1
    sides = {"writing": threads, **({f"writing_{alt}thread": alt} if threads is not None else {})}
    pipe: list[tuple[float, float]] = []
    write: dict[str, list[tuple[float, float]]] = {k: [] for k in sides}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats + 1):
            c0, w0 = time.process_time(), time.perf_counter()
            result.sensor = chain.run(irradiance, loaded, result.geometry, spectral_film=result.spectral_film)
            c1, w1 = time.process_time(), time.perf_counter()
            if i:  # the first round imports Pillow and OpenEXR
                pipe.append((c1 - c0, w1 - w0))
            names = list(sides) if i % 2 == 0 else list(sides)[::-1]
            for name in names:
                if sides[name] is not None:
                    outputs.WRITE_THREADS = sides[name]
                c1, w1 = time.process_time(), time.perf_counter()
                write_outputs(result, loaded, Path(tmp) / f"{name}{i % 2}")
                c2, w2 = time.process_time(), time.perf_counter()
                if i:
                    write[name].append((c2 - c1, w2 - w1))
    if threads is not None:
        outputs.WRITE_THREADS = threads
    med = lambda xs, k: statistics.median(x[k] for x in xs)  # noqa: E731
    out = {
        "scene": "scenes/sensor_noise.yaml (768x512, render.spp=4)",
        "repeats": repeats,
        "write_threads": threads,
        "pipeline_cpu_s": med(pipe, 0),
        "pipeline_wall_s": med(pipe, 1),
    }
    for name, samples in write.items():
        out[f"{name}_cpu_s"] = med(samples, 0)
        out[f"{name}_wall_s"] = med(samples, 1)
        out[f"{name}_over_pipeline_cpu"] = out[f"{name}_cpu_s"] / out["pipeline_cpu_s"]
        out[f"{name}_over_pipeline_wall"] = out[f"{name}_wall_s"] / out["pipeline_wall_s"]
        # The ratio within each round, where pipeline and writing shared the same load.
        out[f"{name}_over_pipeline_wall_median_of_rounds"] = statistics.median(
            w[1] / p[1] for w, p in zip(samples, pipe, strict=True)
        )
        out[f"{name}_over_pipeline_cpu_median_of_rounds"] = statistics.median(
            w[0] / p[0] for w, p in zip(samples, pipe, strict=True)
        )
    return out


def _cpu_ms(f, n: int = 5):
    best, out = float("inf"), None
    for _ in range(n):
        c = time.process_time()
        out = f()
        best = min(best, time.process_time() - c)
    return 1000 * best, out


def bench_compression() -> dict:
    """Encoding time (CPU ms) and size (bytes) of each EXR compression and PNG encoder."""
    import io
    import warnings
    import zlib

    import numpy as np
    import OpenEXR
    from PIL import Image

    from lenssim.io import exr, outputs, png
    from lenssim.rendering.renderer import render
    from lenssim.scene.loader import load_scene

    warnings.simplefilter("ignore")  # the scenes' clipping warnings
    noisy = render(load_scene(ROOT / "scenes" / "sensor_noise.yaml", ["render.spp=4"]))
    smooth = render(load_scene(ROOT / "scenes" / "depth_of_field.yaml", ["render.spp=64"]))
    images = {
        "raw (sensor_noise, DN)": noisy.sensor.raw_dn[..., None],
        "demosaiced (sensor_noise)": noisy.sensor.camera_rgb,
        "irradiance (sensor_noise, 4 spp)": noisy.image,
        "irradiance (depth_of_field, 64 spp)": smooth.image,
    }
    out: dict = {"exr": {}, "png": {}}
    for name, image in images.items():
        names = ("Y",) if image.shape[2] == 1 else ("R", "G", "B")
        channels = {k: np.ascontiguousarray(image[..., i], dtype=np.float32) for i, k in enumerate(names)}
        sensor_file = name.startswith(("raw", "demosaiced"))
        probed = exr._compression(OpenEXR, dict(channels)).name.removesuffix("_COMPRESSION").lower()
        chosen = outputs.SENSOR_EXR_COMPRESSION if sensor_file else probed.replace("no", "none")
        row = {"chosen": chosen}
        for comp in ("NO", "RLE", "ZIPS", "ZIP", "PIZ"):
            header = {"compression": getattr(OpenEXR, f"{comp}_COMPRESSION"), "type": OpenEXR.scanlineimage}

            def encode(header=header, channels=channels):
                buffer = io.BytesIO()
                OpenEXR.File(header, dict(channels)).write(buffer)
                return len(buffer.getvalue())

            row[comp] = dict(zip(("cpu_ms", "bytes"), _cpu_ms(encode), strict=True))
        out["exr"][name] = row
    with tempfile.TemporaryDirectory() as tmp:
        from lenssim.io.outputs import write_outputs

        write_outputs(noisy, load_scene(ROOT / "scenes" / "sensor_noise.yaml", ["render.spp=4"]), tmp + "/o")
        previews = {n: np.asarray(Image.open(f"{tmp}/o/{n}")) for n in ("image.png", "raw.png")}
    previews["preview (depth_of_field, 64 spp)"] = png.to_srgb8(smooth.image)
    for name, pixels in previews.items():

        def pillow(level, strategy, pixels=pixels):
            buffer = io.BytesIO()
            Image.fromarray(pixels).save(buffer, format="PNG", compress_level=level, compress_type=strategy)
            return len(buffer.getvalue())

        encoders = {
            "lenssim encode_png": lambda pixels=pixels: len(png.encode_png(pixels)),
            "lenssim encode_png level 0": lambda pixels=pixels: len(png.encode_png(pixels, level=0)),
            "lenssim encode_png level 1": lambda pixels=pixels: len(png.encode_png(pixels, level=1)),
            "Pillow level 1": lambda: pillow(1, -1),
            "Pillow level 1 Z_RLE": lambda: pillow(1, zlib.Z_RLE),
            "Pillow level 6": lambda: pillow(6, -1),
        }
        out["png"][name] = {
            k: dict(zip(("cpu_ms", "bytes"), _cpu_ms(f), strict=True)) for k, f in encoders.items()
        }
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=15)
    p.add_argument("--writing", action="store_true", help="also time the pipeline against its writing")
    p.add_argument("--compression", action="store_true", help="also time EXR compressions and PNG encoders")
    p.add_argument("--no-processes", action="store_true")
    p.add_argument("--repeats", type=int, default=7, help="repeats of the writing measurement")
    p.add_argument("--baseline-tree", help="a source tree of another commit, run interleaved")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results_startup.json"))
    p.add_argument(
        "--writing-key",
        default="writing",
        help="the results key of the writing figures (writing@base for a baseline tree on PYTHONPATH)",
    )
    args = p.parse_args()
    # The sections not measured this time are kept (a --no-processes run keeps the start-up figures).
    try:
        results: dict = json.loads(Path(args.out).read_text())
    except (OSError, ValueError):
        results = {}
    results["machine"] = {"cpus": os.cpu_count(), "loadavg_before": os.getloadavg()}
    if not args.no_processes:
        s = bench_processes(args.rounds, baseline=args.baseline_tree)
        results["startup"] = s
        if args.baseline_tree:
            results["startup"]["baseline_tree"] = args.baseline_tree
        for k in [k for k in s if isinstance(s[k], dict)]:
            print(
                f"{k:18s} wall median {s[k]['wall_median_s']:.3f} s (min {s[k]['wall_min_s']:.3f}), "
                f"cpu median {s[k]['cpu_median_s']:.3f} s (min {s[k]['cpu_min_s']:.3f})"
            )
        print(
            f"tiny render / bare Mitsuba, median of {args.rounds} rounds: wall "
            f"{s['tiny_over_bare_wall_median_of_rounds']:.2f}x, "
            f"cpu {s['tiny_over_bare_cpu_median_of_rounds']:.2f}x"
        )
        r = {k: f"{v:.2f}x" for k, v in s.items() if isinstance(v, float)}
        print(
            f"floor (bare + import numpy, yaml) / bare: wall {r['floor_over_bare_wall_median_of_rounds']} "
            f"(min/min {r['floor_over_bare_wall_min']}), cpu {r['floor_over_bare_cpu_median_of_rounds']}; "
            f"tiny render / floor: wall {r['tiny_over_floor_wall_median_of_rounds']}, "
            f"cpu {r['tiny_over_floor_cpu_median_of_rounds']}"
        )
        if args.baseline_tree:
            print(
                "baseline tree: tiny render / bare Mitsuba wall "
                f"{s['tiny_render@base_over_bare_wall_median_of_rounds']:.2f}x, cpu "
                f"{s['tiny_render@base_over_bare_cpu_median_of_rounds']:.2f}x"
            )
    if args.writing:
        w = bench_writing(args.repeats)
        results[args.writing_key] = w
        for name in ("writing", "writing_1thread", "writing_2thread"):
            if f"{name}_cpu_s" not in w:
                continue
            print(
                f"{name:15s} pipeline cpu {w['pipeline_cpu_s']:.3f} s, "
                f"writing cpu {w[f'{name}_cpu_s']:.3f} s "
                f"({100 * w[f'{name}_over_pipeline_cpu']:.0f} %); wall {w['pipeline_wall_s']:.3f} / "
                f"{w[f'{name}_wall_s']:.3f} s ({100 * w[f'{name}_over_pipeline_wall']:.0f} %); "
                f"per-round median: wall {100 * w[f'{name}_over_pipeline_wall_median_of_rounds']:.0f} %, "
                f"cpu {100 * w[f'{name}_over_pipeline_cpu_median_of_rounds']:.0f} %"
            )
    if args.compression:
        c = results["compression"] = bench_compression()
        for kind in ("exr", "png"):
            for name, row in c[kind].items():
                cells = [
                    f"{k} {v['cpu_ms']:.1f} ms {v['bytes'] / 1e6:.3f} MB"
                    for k, v in row.items()
                    if k != "chosen"
                ]
                print(
                    f"{kind} {name}: "
                    + " | ".join(cells)
                    + (f" | chosen {row['chosen']}" if "chosen" in row else "")
                )
    results["machine"]["loadavg_after"] = os.getloadavg()
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
