"""A real lens's cost: the Double Gauss against the thin lens (``python benchmarks/bench_lens_system.py``).

``scenes/double_gauss.yaml`` (Double Gauss 50 mm f/2 focused at 2 m, 480 × 320) against the same
scene with a thin lens of the same focal length, f-number and focus (model thin_lens, EFL and
f-number from the lens's first-order data); same spp, seed, integrator and variant (llvm_ad_rgb):

1. render time, two ways, each the median of ``--repeats`` runs with the two cameras interleaved
   (lens, thin, lens, thin, …) so that the shared machine's load hits both alike:

   * **steady state** (compile excluded; the issue's target, ≤ 1.6×, is judged on this one): one
     process, after one warm-up render of each camera; ``render_seconds`` of ``lenssim.render``:
     loading the Mitsuba scene (the lens camera's set-up included; its exit-pupil table is kept
     per lens and focus, as for a scene rendered again) and the render passes. drjit finds every
     kernel in its cache (the kernel counts are recorded: drjit sometimes orders a kernel's
     inputs differently and compiles a second variant once, for either camera). This is what a render costs
     once the program runs: a sweep, the tiles of a large render, every further frame.
   * **first render** (compile included): a fresh process per run with an empty drjit kernel
     cache (``HOME`` pointed at a new folder), timing the first ``render`` call: scene set-up, the
     lens's exit-pupil table traced from nothing, every kernel compiled, the render. What a
     single ``lenssim render`` of a new scene costs, once; drjit's kernel history splits it
     into kernel compilation and execution. Also the whole process from before
     ``import lenssim.api`` to the end of that render (the glass table is read from the user's
     cache; it is built once per opticalglass install, not per run).

2. peak memory: the same fresh processes' peak resident set (``ru_maxrss``) after the first
   render, and the resident set right after ``import lenssim.api`` (the common base). Target:
   the lens camera's peak within 10 % of the thin lens's.
3. the fraction of the camera's generated rays that reach the scene (weight > 0: not blocked by
   a clear aperture or the stop), from ``sample_ray`` on a uniform grid of film and pupil
   samples over the whole frame (target ≥ 60 %);
4. the RGB variants' noise cost of one channel per ray: the per-pixel standard deviation of a
   uniform sky (L = 1) image relative to its mean, Double Gauss against the thin lens (whose rays
   carry all three channels).

Results go to benchmarks/results_lens_system.json.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
VARIANT = "llvm_ad_rgb"


def _rss_mb() -> float:
    """The current resident set (MB), from /proc/self/status."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _scenes(spp: int):
    """The Double Gauss scene and its thin-lens twin (same EFL, f-number, focus, spp)."""
    from lenssim.scene.loader import load_scene, scene_from_data

    scenes = ROOT / "scenes"
    lens_loaded = load_scene(scenes / "double_gauss.yaml", [f"render.spp={spp}"])
    base = lens_loaded.scene.model_dump(mode="json", exclude_unset=True)
    fo = lens_loaded.geometry().lens.first_order
    thin = copy.deepcopy(base)
    cam = thin["camera"]
    for key in ("lens", "sensor_distance_mm"):
        cam.pop(key, None)
    cam.update({"model": "thin_lens", "focal_length_mm": fo.efl_mm, "f_number": fo.f_number})
    return lens_loaded, scene_from_data(thin, base_dir=scenes), base, thin


def _child(which: str, spp: int) -> None:
    """One fresh process: the first render of one camera (compile included) and its peak RSS."""
    import time

    start = time.perf_counter()
    import lenssim.api  # noqa: F401  (the common base: mitsuba, drjit, the scene model)

    base_mb = _rss_mb()
    import drjit as dr

    from lenssim.api import render
    from lenssim.scene.loader import load_scene, scene_from_data

    if which == "lens":
        loaded = load_scene(ROOT / "scenes" / "double_gauss.yaml", [f"render.spp={spp}"])
    else:
        # The parent's thin-lens twin, as data: this process never reads the lens (or its glass).
        data = json.loads(Path(os.environ["LENSSIM_BENCH_THIN"]).read_text())
        loaded = scene_from_data(data, base_dir=ROOT / "scenes")
    from lenssim.rendering.renderer import set_variant

    set_variant(VARIANT)  # first: kernels are recorded only once the variant is set (observed)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    seconds = render(loaded, variant=VARIANT).render_seconds
    process_seconds = time.perf_counter() - start
    # Where the first render's time went: drjit's own record of every kernel (ms).
    jit = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    compiled = [k for k in jit if not k.get("cache_hit")]
    compile_s = sum(k.get("codegen_time", 0.0) + k.get("backend_time", 0.0) for k in compiled) / 1e3
    execute_s = sum(k.get("execution_time", 0.0) for k in jit) / 1e3
    print(
        json.dumps(
            {
                "seconds": seconds,
                "process_seconds": process_seconds,
                "kernels_launched": len(jit),
                "kernels_compiled": len(compiled),
                "kernel_compile_seconds": compile_s,
                "kernel_execution_seconds": execute_s,
                "rss_after_import_mb": base_mb,
                "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            }
        )
    )


def _fresh(which: str, spp: int, thin_file: Path) -> dict:
    """Run :func:`_child` in a new process with an empty drjit kernel cache."""
    with tempfile.TemporaryDirectory() as home:
        env = dict(os.environ, HOME=home, LENSSIM_BENCH_THIN=str(thin_file))
        # Keep the user's cache folder (libLLVM probe verdict, glass table): only drjit's kernel
        # cache (~/.drjit) starts empty.
        env.setdefault("XDG_CACHE_HOME", str(Path.home() / ".cache"))
        out = subprocess.run(
            [sys.executable, __file__, "--child", which, "--spp", str(spp)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
        )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--cold-repeats", type=int, default=3)
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results_lens_system.json"))
    parser.add_argument("--child", choices=("lens", "thin"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child, args.spp)
        return

    # First renders (compile included) and peak memory: fresh processes, interleaved.
    lens_loaded, thin_loaded, base, thin = _scenes(args.spp)
    cold = {"lens": [], "thin": []}
    with tempfile.TemporaryDirectory() as tmp:
        thin_file = Path(tmp) / "thin.json"
        thin_file.write_text(json.dumps(thin))
        for _ in range(args.cold_repeats):
            for which in ("lens", "thin"):
                cold[which].append(_fresh(which, args.spp, thin_file))
    med = {k: {f: statistics.median(r[f] for r in v) for f in v[0]} for k, v in cold.items()}
    print(
        f"first render (compile included): Double Gauss {med['lens']['seconds']:.3f} s, thin lens "
        f"{med['thin']['seconds']:.3f} s: {med['lens']['seconds'] / med['thin']['seconds']:.3f}×"
    )
    print(
        f"  of which kernel compilation {med['lens']['kernel_compile_seconds']:.3f} s vs "
        f"{med['thin']['kernel_compile_seconds']:.3f} s, kernel execution "
        f"{med['lens']['kernel_execution_seconds']:.3f} s vs {med['thin']['kernel_execution_seconds']:.3f} s"
    )
    print(
        f"whole process (imports, scene and lens loading, first render): Double Gauss "
        f"{med['lens']['process_seconds']:.3f} s, thin lens {med['thin']['process_seconds']:.3f} s"
    )
    print(
        f"peak RSS: Double Gauss {med['lens']['peak_rss_mb']:.0f} MB, thin lens "
        f"{med['thin']['peak_rss_mb']:.0f} MB (after import lenssim.api: "
        f"{med['thin']['rss_after_import_mb']:.0f} MB)"
    )

    import mitsuba as mi

    from lenssim.api import render
    from lenssim.camera import plugin
    from lenssim.rendering.renderer import count_kernels
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import scene_from_data

    scenes = ROOT / "scenes"

    # Steady state (compile excluded): one process, warm-up, then interleaved repeats.
    render(lens_loaded, variant=VARIANT)
    render(thin_loaded, variant=VARIANT)
    times = {"lens": [], "thin": []}
    count_kernels(start=True)
    for _ in range(args.repeats):
        times["lens"].append(render(lens_loaded, variant=VARIANT).render_seconds)
        times["thin"].append(render(thin_loaded, variant=VARIANT).render_seconds)
    steady_compiled = count_kernels()["compiled"]
    lens_s, thin_s = statistics.median(times["lens"]), statistics.median(times["thin"])
    print(
        f"steady state (compile excluded, {steady_compiled} kernels compiled): Double Gauss "
        f"{lens_s:.3f} s, thin lens {thin_s:.3f} s: {lens_s / thin_s:.3f}×"
    )

    # Ray efficiency: the sensor's own sample_ray over the whole frame.
    mi.set_variant(VARIANT)
    plugin.register()
    geom = lens_loaded.geometry()
    sensor = mi.load_dict(to_mitsuba.sensor_dict(geom, lens_loaded, 1))
    n = 256
    g = (np.arange(n) + 0.5) / n
    rng = np.random.default_rng(0)
    pos = rng.uniform(size=(2, n * n))
    ax, ay = (a.ravel() for a in np.meshgrid(g, g))
    _, weight = sensor.sample_ray(
        0.0,
        mi.Float(rng.uniform(size=n * n)),
        mi.Point2f(mi.Float(pos[0]), mi.Float(pos[1])),
        mi.Point2f(ax, ay),
    )
    w = np.asarray(weight).sum(axis=0)
    fraction = float(np.mean(w > 0))
    print(f"rays reaching the scene: {100 * fraction:.1f} %")

    # Noise of one channel per ray: a uniform sky, 16 spp, relative per-pixel scatter.
    def sky(data) -> float:
        d = copy.deepcopy(data)
        d["objects"], d["lights"] = [], [{"type": "constant", "radiance": 1.0}]
        d["render"]["spp"] = 16
        d["camera"]["sensor"]["resolution"] = [96, 64]
        img = render(scene_from_data(d, base_dir=scenes), variant=VARIANT).image[24:40, 40:56]
        return float(np.std(img) / np.mean(img))

    noise_lens, noise_thin = sky(base), sky(thin)
    print(
        f"uniform sky, 16 spp: relative scatter {noise_lens:.4f} (Double Gauss) "
        f"vs {noise_thin:.4f} (thin lens)"
    )
    out = {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
        "spp": args.spp,
        "variant": VARIANT,
        "scene": "scenes/double_gauss.yaml vs the same scene with model thin_lens "
        "(same EFL, f-number, focus, spp, seed)",
        "steady_state": {
            "what": "compile excluded: one process, after a warm-up render of each camera, "
            f"median of {args.repeats} interleaved renders (render_seconds: scene load + passes)",
            "double_gauss_seconds": lens_s,
            "thin_lens_seconds": thin_s,
            "time_ratio": lens_s / thin_s,
            "paired_ratio_median": statistics.median(
                a / b for a, b in zip(times["lens"], times["thin"], strict=True)
            ),
            "kernels_compiled_while_timed": steady_compiled,
            "all_seconds": times,
        },
        "first_render": {
            "what": "compile included: a fresh process per run with an empty drjit kernel cache, "
            f"median of {args.cold_repeats} interleaved runs (first render_seconds)",
            "double_gauss_seconds": med["lens"]["seconds"],
            "thin_lens_seconds": med["thin"]["seconds"],
            "time_ratio": med["lens"]["seconds"] / med["thin"]["seconds"],
            "process_seconds": {
                "what": "the same processes from before import lenssim.api to the end of the "
                "render (imports, scene and lens loading, the glass table read, first render)",
                "double_gauss": med["lens"]["process_seconds"],
                "thin_lens": med["thin"]["process_seconds"],
                "ratio": med["lens"]["process_seconds"] / med["thin"]["process_seconds"],
            },
            "runs": cold,
        },
        "time_target": "≤ 1.6× (judged on steady_state: the render cost the issue compares; "
        "first_render is reported beside it)",
        "peak_rss_mb": {
            "what": "ru_maxrss of the fresh first-render processes (median), and VmRSS right "
            "after import lenssim.api",
            "double_gauss": med["lens"]["peak_rss_mb"],
            "thin_lens": med["thin"]["peak_rss_mb"],
            "ratio": med["lens"]["peak_rss_mb"] / med["thin"]["peak_rss_mb"],
            "after_import": med["thin"]["rss_after_import_mb"],
        },
        "memory_target": "within 10 % of the thin lens",
        "ray_fraction_reaching_scene": fraction,
        "ray_fraction_target": "≥ 0.6",
        "sky_relative_scatter_16spp": {"double_gauss": noise_lens, "thin_lens": noise_thin},
    }
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
