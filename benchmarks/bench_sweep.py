"""Sweeps against their baselines, and the start-up cost of small commands (issue 11, §1 and §2).

Sweeps (``scenes/depth_of_field.yaml`` at 384×256 × 16 spp, 6 steps each; ``docs/sweeps.md``):

* ``f-number`` (camera.f_number 1.4 … 8), ``focus`` (camera.focus_distance_m 1 … 6) and ``light``
  (lights[1].irradiance, the sun, 1 … 6);
* ``sweep``: :func:`lenssim.sweep.run` in this process (steps only: no writing), with the kernels
  it launched and compiled (``dr.kernel_history()``) and the new kernels per step;
* ``outputs``: what ``run`` leaves until it is read or written, timed by itself: the shared
  preview exposure, the index and the contact sheet (in memory; no files);
* ``shared``: the baseline of one compiled kernel: six renders of the first step's parameters on
  one kept scene (the kernel is compiled once, before the timing). Target: sweep ≤ 1.1× shared;
* ``kept_steps``: each step's own parameters rendered on one kept scene, the six scenes loaded
  and the kernel compiled before the timing: the renders a sweep does and nothing else (the
  ``shared`` baseline renders the first step six times, and a step's render time depends on its
  values: at f/1.4 the rays are the least coherent, so an f-number sweep is cheaper than it);
* ``reload``: six renders in this process as before the sweep machinery (a new Mitsuba scene
  each, so the kernels of a new parameter value are compiled again);
* ``processes``: six separate ``lenssim render`` processes, against one ``lenssim sweep``
  process (which also writes every step's outputs, index.json and sheet.png). Target: ≤ 0.5×.

Start-up (``--startup``): ``lenssim info``, a 64×48 × 1 spp ``lenssim render`` of the same scene
against ``benchmarks/bare_mitsuba_tiny.py`` (target 1.3×), an empty Python, run by
``benchmarks/bench_startup.py`` (interleaved rounds, bytecode caching on; see there).

Every timing is the median (sweeps; the variants of one comparison interleaved, each ratio also
the median of the rounds' ratios, a round's variants timed under the same load; wall and CPU
seconds, the CPU time of this process or of the child processes, which the load of a shared
machine moves far less) or minimum
(start-up) of ``--repeats`` runs after a warm-up; results are merged into
benchmarks/results_sweep.json (``--only`` keeps the other sweeps'). Run:
``python benchmarks/bench_sweep.py [--repeats 5] [--only f-number] [--startup]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "depth_of_field.yaml"
LENSSIM = str(Path(sys.executable).with_name("lenssim"))
BASE = ["camera.sensor.resolution=[384,256]", "render.spp=16"]
SWEEPS = {
    "f-number": ("camera.f_number", [1.4, 2.0, 2.8, 4.0, 5.6, 8.0]),
    "focus": ("camera.focus_distance_m", [1.0, 1.5, 2.0, 3.0, 4.0, 6.0]),
    "light": ("lights[1].irradiance", [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
}


def bench_sweep(name: str, repeats: int, variant: str) -> dict:
    from lenssim import api, sweep
    from lenssim.rendering import renderer

    key, values = SWEEPS[name]
    load_before = os.getloadavg()
    loaded = api.load_scene(SCENE, [*BASE, f"{key}={values[0]}"])

    # One compiled kernel: the first step's parameters, six times, on one kept scene.
    reuse = renderer.SceneReuse()
    renderer.render(loaded, variant=variant, reuse=reuse)  # compiles

    def shared_kernel():
        for _ in values:
            renderer.render(loaded, variant=variant, reuse=reuse)

    steps = [api.load_scene(SCENE, [*BASE, f"{key}={v}"]) for v in values]
    kept = renderer.SceneReuse()
    renderer.render(steps[0], variant=variant, reuse=kept)  # compiles

    def kept_steps():
        for s in steps:
            renderer.render(s, variant=variant, reuse=kept)

    def run_sweep():
        return sweep.run(SCENE, {key: values}, overrides=BASE, variant=variant)

    def reload():
        for v in values:
            renderer.render(api.load_scene(SCENE, [*BASE, f"{key}={v}"]), variant=variant)

    def outputs():
        # What run() leaves until it is read or written: the shared exposure, index, contact sheet.
        r = sweep.SweepResult(result.steps, result.axes, source=str(SCENE), fixed=BASE)
        return r.index, r.sheet

    result = run_sweep()  # warm-up (drjit's kernel cache)
    # Interleaved, so that the load of a shared machine drifts over all three alike.
    times: dict[str, list[float]] = {"shared": [], "kept_steps": [], "sweep": [], "outputs": [], "reload": []}
    variants = (
        ("shared", shared_kernel),
        ("kept_steps", kept_steps),
        ("sweep", run_sweep),
        ("outputs", outputs),
        ("reload", reload),
    )
    cpu: dict[str, list[float]] = {k: [] for k in times}  # this process's CPU seconds (all threads)
    for _ in range(repeats):
        for name, fn in variants:
            t0, c0 = time.perf_counter(), time.process_time()
            out = fn()
            times[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
            result = out if name == "sweep" else result
    shared, seconds, reload_s = (statistics.median(times[k]) for k in ("shared", "sweep", "reload"))
    # Per round: the sweep against the shared kernel timed just before it (the same load).
    round_ratio = [s / b for s, b in zip(times["sweep"], times["shared"], strict=True)]
    over_kept = [s / b for s, b in zip(times["sweep"], times["kept_steps"], strict=True)]
    with_outputs = [
        (s + o) / b for s, o, b in zip(times["sweep"], times["outputs"], times["shared"], strict=True)
    ]
    # CPU time is what the work costs whatever else the shared cores run (wall time waits on them).
    cpu_ratio = [s / b for s, b in zip(cpu["sweep"], cpu["shared"], strict=True)]
    cpu_over_kept = [s / b for s, b in zip(cpu["sweep"], cpu["kept_steps"], strict=True)]

    with tempfile.TemporaryDirectory() as tmp:

        def processes():
            for i, v in enumerate(values):
                cmd = [LENSSIM, "render", str(SCENE), "-q", "-o", f"{tmp}/r{i}", "--variant", variant]
                subprocess.run(
                    cmd + [a for b in BASE for a in ("--set", b)] + ["--set", f"{key}={v}"], check=True
                )

        def sweep_process():
            cmd = [LENSSIM, "sweep", str(SCENE), "-q", "-o", f"{tmp}/s", "--variant", variant]
            spec = f"{key}={','.join(str(v) for v in values)}"
            subprocess.run(cmd + [a for b in BASE for a in ("--set", b)] + ["--set", spec], check=True)

        proc_times: dict[str, list[float]] = {"processes": [], "sweep": []}
        proc_cpu: dict[str, list[float]] = {"processes": [], "sweep": []}
        for _ in range(repeats):
            for name, fn in (("processes", processes), ("sweep", sweep_process)):
                t0, c0 = time.perf_counter(), _children_cpu_s()
                fn()
                proc_times[name].append(time.perf_counter() - t0)
                proc_cpu[name].append(_children_cpu_s() - c0)
        proc_round_ratio = [s / b for s, b in zip(proc_times["sweep"], proc_times["processes"], strict=True)]
        proc_cpu_ratio = [s / b for s, b in zip(proc_cpu["sweep"], proc_cpu["processes"], strict=True)]
        processes_s = statistics.median(proc_times["processes"])
        sweep_process_s = statistics.median(proc_times["sweep"])
    c = result.index["compiles"]
    return {
        "key": key,
        "values": values,
        "sweep_s": seconds,
        "shared_kernel_s": shared,
        "reload_s": reload_s,
        "processes_s": processes_s,
        "sweep_process_s": sweep_process_s,
        "sweep_over_shared": seconds / shared,
        "reload_over_shared": reload_s / shared,
        "sweep_process_over_processes": sweep_process_s / processes_s,
        "sweep_over_shared_median_of_rounds": statistics.median(round_ratio),
        "sweep_over_shared_rounds": round_ratio,
        "kept_steps_s": statistics.median(times["kept_steps"]),
        "sweep_over_kept_steps_median_of_rounds": statistics.median(over_kept),
        "outputs_s": statistics.median(times["outputs"]),
        "sweep_with_outputs_over_shared_median_of_rounds": statistics.median(with_outputs),
        "sweep_process_over_processes_median_of_rounds": statistics.median(proc_round_ratio),
        "sweep_process_over_processes_rounds": proc_round_ratio,
        "cpu": {
            "shared_s": statistics.median(cpu["shared"]),
            "kept_steps_s": statistics.median(cpu["kept_steps"]),
            "sweep_s": statistics.median(cpu["sweep"]),
            "outputs_s": statistics.median(cpu["outputs"]),
            "sweep_over_shared_median_of_rounds": statistics.median(cpu_ratio),
            "sweep_over_kept_steps_median_of_rounds": statistics.median(cpu_over_kept),
            "processes_s": statistics.median(proc_cpu["processes"]),
            "sweep_process_s": statistics.median(proc_cpu["sweep"]),
            "sweep_process_over_processes_median_of_rounds": statistics.median(proc_cpu_ratio),
        },
        "repeats": repeats,
        "loadavg_before": load_before,
        "loadavg_after": os.getloadavg(),
        "compiles": c,
    }


def _children_cpu_s() -> float:
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def bench_startup(repeats: int) -> dict:
    """Start-up timings: :func:`benchmarks.bench_startup.bench_processes` (interleaved rounds,
    bytecode caching on), ``repeats`` rounds."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_startup import bench_processes

    return bench_processes(repeats)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--variant", default="llvm_ad_rgb")
    p.add_argument("--only", choices=sorted(SWEEPS), action="append")
    p.add_argument("--startup", action="store_true", help="also (or with --no-sweeps, only) start-up")
    p.add_argument("--no-sweeps", action="store_true")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results_sweep.json"))
    args = p.parse_args()
    # Merged into the file: a run of some sweeps (--only) keeps the others' last results.
    out = Path(args.out)
    try:
        results = json.loads(out.read_text())
    except (OSError, ValueError):
        results = {}
    results["machine"] = {"cpus": os.cpu_count(), "loadavg": os.getloadavg()}
    if not args.no_sweeps:
        for name in args.only or SWEEPS:
            r = bench_sweep(name, args.repeats, args.variant)
            results[name] = r
            print(
                f"{name:9s} sweep {r['sweep_s']:.2f} s = {r['sweep_over_shared']:.2f}x one shared kernel "
                f"(median of rounds {r['sweep_over_shared_median_of_rounds']:.2f}x; with index and "
                f"sheet {r['sweep_with_outputs_over_shared_median_of_rounds']:.2f}x; over its own steps "
                f"on a kept scene {r['sweep_over_kept_steps_median_of_rounds']:.2f}x) "
                f"({r['shared_kernel_s']:.2f} s; reloading {r['reload_over_shared']:.2f}x); lenssim sweep "
                f"{r['sweep_process_s']:.2f} s = {r['sweep_process_over_processes']:.2f}x six lenssim render "
                f"(median of rounds {r['sweep_process_over_processes_median_of_rounds']:.2f}x) "
                f"({r['processes_s']:.2f} s); kernels {r['compiles']['distinct_kernels']} distinct, "
                f"new per step {r['compiles']['new_kernels_per_step']}, "
                f"scene loads {r['compiles']['scene_loads']}; CPU time: sweep / shared "
                f"{r['cpu']['sweep_over_shared_median_of_rounds']:.2f}x, / its own steps "
                f"{r['cpu']['sweep_over_kept_steps_median_of_rounds']:.2f}x, lenssim sweep / six "
                f"lenssim render {r['cpu']['sweep_process_over_processes_median_of_rounds']:.2f}x",
                flush=True,
            )
    if args.startup or args.no_sweeps:
        s = bench_startup(max(args.repeats, 5))
        results["startup"] = s
        for k in ("empty_python", "info", "tiny_render", "bare_mitsuba_tiny"):
            print(
                f"{k:18s} wall median {s[k]['wall_median_s']:.3f} s, cpu median {s[k]['cpu_median_s']:.3f} s"
            )
        print(
            "tiny render / bare Mitsuba (median of rounds): "
            f"wall {s['tiny_over_bare_wall_median_of_rounds']:.2f}x, "
            f"cpu {s['tiny_over_bare_cpu_median_of_rounds']:.2f}x"
        )
    results["machine"]["loadavg_after"] = os.getloadavg()
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(results, indent=2) + "\n")
    tmp.replace(out)


if __name__ == "__main__":
    main()
