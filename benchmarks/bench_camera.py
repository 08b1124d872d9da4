"""lenssim's speed and memory, in one run (``make bench``); results go to benchmarks/results.json.

1. camera: the lenssim thin-lens camera (irradiance weights) against Mitsuba's built-in
   ``thinlens`` on the same scene and spp, render call only, each in its own process
   (targets: ≤ 1.05× the time, peak RSS within 10 %);
2. whole process: ``lenssim render scenes/depth_of_field.yaml`` against a bare Mitsuba script
   rendering the same scene (benchmarks/bare_mitsuba_dof.py) (target: ≤ 1.25×);
3. high spp: 1024×1024 at 4096 spp (2³² samples, split into passes): peak RSS (must fit 24 GiB);
4. apertures: the same lenssim camera with a front stop (optical vignetting) and a 6-bladed
   aperture against the plain circular camera (target: ≤ 10 % slower);
5. sensor pipeline: electrons, CFA, noise, white balance, Menon 2007 demosaicing, colour
   correction and sRGB after a 1536×1024, 64 spp render, as a share of the render time
   (target: ≤ 20 %).

Each timing is the median of ``--repeats`` alternating runs after one warm-up (drjit caches
compiled kernels on disk, so the first run of each also pays compilation).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable

CAMERA_CHILD = r"""
import json, resource, sys, time
from lenssim.rendering.renderer import set_variant, render_dict, plan_passes
from lenssim.scene.loader import load_scene
from lenssim.camera.geometry import geometry_from_scene
from lenssim.scene import to_mitsuba
import mitsuba as mi, math
which, scene_path, spp, res = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
w, h = (int(x) for x in res.split("x"))
loaded = load_scene(scene_path, [f"camera.sensor.resolution=[{w}, {h}]", f"render.spp={spp}", *sys.argv[5:]])
set_variant("llvm_ad_rgb")
g = loaded.geometry()
sensor = None
if which == "builtin":
    import numpy as np
    flip = to_mitsuba.camera_to_world(g) @ np.diag([-1.0, -1.0, 1.0, 1.0])
    fov = math.degrees(2 * math.atan(w * g.pixel_pitch_mm[0] / (2 * g.image_distance_mm)))
    sensor = {"type": "thinlens", "fov": fov, "fov_axis": "x",
              "aperture_radius": g.aperture_radius_mm / 1000, "focus_distance": g.focus_distance_m,
              "to_world": mi.ScalarTransform4f(flip.tolist()), "film": to_mitsuba.film_dict(w, h),
              "sampler": {"type": "independent", "sample_count": spp}}
passes = plan_passes(w, h, spp, loaded.scene.render.max_samples_per_pass)
d = to_mitsuba.scene_dict(g, loaded, passes[0], sensor=sensor)
t0 = time.perf_counter()
img = render_dict(d, passes, 0)
dt = time.perf_counter() - t0
print(json.dumps({"seconds": dt, "passes": len(passes),
                  "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


PIPELINE_CHILD = r"""
import json, sys
import lenssim
scene = lenssim.load_scene(sys.argv[1], sys.argv[2:])
r = lenssim.render(scene)
print(json.dumps({"render_seconds": r.render_seconds, "pipeline_seconds": r.pipeline_seconds,
                  "variant": r.variant}))
"""


def run_child(argv: list[str]) -> tuple[float, float, str]:
    """Run a process; return (wall seconds, its own peak RSS in MB, stdout)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT, text=True)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    out, err = p.stdout.read(), p.stderr.read()
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise RuntimeError(f"{argv} failed ({p.returncode}):\n{err}")
    return wall, usage.ru_maxrss / 1024, out


def camera_run(which, scene, spp, res, *overrides):
    _, rss, out = run_child([PY, "-c", CAMERA_CHILD, which, scene, str(spp), res, *overrides])
    r = json.loads(out.strip().splitlines()[-1])
    return r["seconds"], rss, r["passes"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-high-spp", action="store_true")
    ap.add_argument(
        "--only",
        nargs="+",
        choices=["camera", "process", "apertures", "pipeline", "high_spp"],
        help="run only these measurements, keeping the others' last results in results.json",
    )
    args = ap.parse_args()
    wanted = set(args.only or ["camera", "process", "apertures", "pipeline", "high_spp"])
    if args.skip_high_spp:
        wanted.discard("high_spp")
    out_file = ROOT / "benchmarks" / "results.json"
    results: dict = json.loads(out_file.read_text()) if args.only and out_file.exists() else {}
    results["machine"] = {"cpus": os.cpu_count(), "platform": platform.platform()}
    scene = "scenes/depth_of_field.yaml"

    # 1. camera plugin vs built-in thinlens (960×640, 256 spp, path tracing)
    spp, res = 256, "960x640"
    if "camera" in wanted:
        measure_camera(results, scene, spp, res, args.repeats)
    if "process" in wanted:
        measure_process(results, scene, args.repeats)
    if "apertures" in wanted:
        measure_apertures(results, scene, spp, res, args.repeats)
    if "pipeline" in wanted:
        measure_pipeline(results, scene, args.repeats)
    if "high_spp" in wanted:
        t, rss, passes = camera_run("lenssim", "scenes/natural_vignetting.yaml", 4096, "1024x1024")
        results["high_spp"] = {
            "scene": "scenes/natural_vignetting.yaml",
            "resolution": "1024x1024",
            "spp": 4096,
            "passes": passes,
            "seconds": t,
            "peak_rss_mb": rss,
            "limit_mb": 24 * 1024,
        }
    out_file.write_text(json.dumps(results, indent=2) + "\n")
    report(results)
    return 0


def measure_camera(results, scene, spp, res, repeats):
    """1. The lenssim thin-lens camera against Mitsuba's built-in thinlens, render call only."""
    camera_run("lenssim", scene, 16, res), camera_run("builtin", scene, 16, res)  # warm-up
    ours, theirs = [], []
    for _ in range(repeats):
        ours.append(camera_run("lenssim", scene, spp, res))
        theirs.append(camera_run("builtin", scene, spp, res))
    t_ours = statistics.median(r[0] for r in ours)
    t_theirs = statistics.median(r[0] for r in theirs)
    m_ours = statistics.median(r[1] for r in ours)
    m_theirs = statistics.median(r[1] for r in theirs)
    results["camera_vs_builtin_thinlens"] = {
        "scene": scene,
        "resolution": res,
        "spp": spp,
        "lenssim_seconds": t_ours,
        "builtin_seconds": t_theirs,
        "time_ratio": t_ours / t_theirs,
        "lenssim_peak_rss_mb": m_ours,
        "builtin_peak_rss_mb": m_theirs,
        "memory_ratio": m_ours / m_theirs,
        "targets": "time ≤ 1.05×, memory within 10 %",
    }


def measure_process(results, scene, repeats):
    """2. The whole `lenssim render` process against a bare Mitsuba script."""
    with tempfile.TemporaryDirectory() as tmp:
        cli = [PY, "-m", "lenssim", "render", scene, "-o", f"{tmp}/out", "-q"]
        bare = [PY, "benchmarks/bare_mitsuba_dof.py", f"{tmp}/bare.exr"]
        run_child(cli), run_child(bare)  # warm-up
        t_cli, t_bare = [], []
        for _ in range(repeats):
            t_cli.append(run_child(cli)[0])
            t_bare.append(run_child(bare)[0])
    results["process_vs_bare_mitsuba"] = {
        "scene": scene,
        "lenssim_render_seconds": statistics.median(t_cli),
        "bare_mitsuba_seconds": statistics.median(t_bare),
        "ratio": statistics.median(t_cli) / statistics.median(t_bare),
        "target": "≤ 1.25×",
    }


def measure_apertures(results, scene, spp, res, repeats):
    """4. A front stop and 6 blades against the plain circular camera."""
    extras = ["camera.vignetting={stop_diameter_mm: 36, stop_distance_mm: 30}", "camera.aperture={blades: 6}"]
    camera_run("lenssim", scene, 16, res, *extras)  # warm-up (new kernel)
    plain, bladed = [], []
    for _ in range(repeats):
        plain.append(camera_run("lenssim", scene, spp, res)[0])
        bladed.append(camera_run("lenssim", scene, spp, res, *extras)[0])
    results["aperture_overhead"] = {
        "scene": scene,
        "resolution": res,
        "spp": spp,
        "overrides": extras,
        "plain_seconds": statistics.median(plain),
        "stop_and_blades_seconds": statistics.median(bladed),
        "ratio": statistics.median(bladed) / statistics.median(plain),
        "target": "≤ 1.10×",
    }


def measure_pipeline(results, scene, repeats):
    """5. The sensor pipeline's share of the render time (1536×1024, 64 spp)."""
    overrides = ["camera.sensor.resolution=[1536, 1024]", "render.spp=64", "pipeline={demosaic: menon2007}"]
    argv = [PY, "-c", PIPELINE_CHILD, scene, *overrides]
    run_child(argv)  # warm-up
    runs = [json.loads(run_child(argv)[2].strip().splitlines()[-1]) for _ in range(repeats)]
    r_s = statistics.median(r["render_seconds"] for r in runs)
    p_s = statistics.median(r["pipeline_seconds"] for r in runs)
    results["sensor_pipeline_share"] = {
        "scene": scene,
        "overrides": overrides,
        "variant": runs[0]["variant"],
        "render_seconds": r_s,
        "pipeline_seconds": p_s,
        "share": p_s / r_s,
        "target": "≤ 0.20",
    }


def report(results):
    if "camera_vs_builtin_thinlens" in results:
        c = results["camera_vs_builtin_thinlens"]
        print(
            f"camera vs built-in thinlens ({c['resolution']}, {c['spp']} spp): "
            f"{c['lenssim_seconds']:.2f} s vs "
            f"{c['builtin_seconds']:.2f} s = {c['time_ratio']:.3f}×; peak RSS {c['lenssim_peak_rss_mb']:.0f} "
            f"vs {c['builtin_peak_rss_mb']:.0f} MB = {c['memory_ratio']:.3f}×"
        )
    if "process_vs_bare_mitsuba" in results:
        p = results["process_vs_bare_mitsuba"]
        print(
            f"lenssim render process vs bare Mitsuba: {p['lenssim_render_seconds']:.2f} s vs "
            f"{p['bare_mitsuba_seconds']:.2f} s = {p['ratio']:.3f}×"
        )
    if "aperture_overhead" in results:
        o = results["aperture_overhead"]
        print(
            f"front stop + 6 blades vs plain camera: {o['stop_and_blades_seconds']:.2f} s vs "
            f"{o['plain_seconds']:.2f} s = {o['ratio']:.3f}×"
        )
    if "sensor_pipeline_share" in results:
        sp = results["sensor_pipeline_share"]
        print(
            f"sensor pipeline after a 1536×1024, 64 spp render: {sp['pipeline_seconds']:.2f} s of "
            f"{sp['render_seconds']:.2f} s = {100 * sp['share']:.1f} %"
        )
    if "high_spp" in results:
        h = results["high_spp"]
        print(
            f"1024×1024 at 4096 spp: {h['passes']} passes, {h['seconds']:.1f} s, "
            f"peak RSS {h['peak_rss_mb']:.0f} MB"
        )


if __name__ == "__main__":
    sys.exit(main())
