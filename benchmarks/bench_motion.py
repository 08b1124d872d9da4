"""Time during the exposure: what motion costs (``python benchmarks/bench_motion.py``).

1. camera motion: ``scenes/motion_blur.yaml`` with its camera pan and drift against the same
   scene with a static camera (nothing else moves), same spp (target: ≤ 1.1× the time);
2. object motion: the same scene with only the ball moving, in n = 1, 4, 16, 64 time slices:
   render time against n (target: about linear) and the JIT kernels of each render from
   ``dr.kernel_history()``: launched, distinct (by hash) and compiled (not found in drjit's kernel
   cache). Slices update the scene through ``mi.traverse`` and opaque slice bounds, so the
   distinct kernels must not grow with n;
3. rolling shutter: ``scenes/rolling_shutter.yaml`` (propeller) at 96 and 384 slices, where a
   slice traces only the band of rows it exposes.

Each timing is the median of ``--repeats`` runs after a warm-up, render call only, in one process
(drjit's kernel cache is warm after the first run). Results go to
benchmarks/results_motion.json.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import statistics
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results_motion.json"))
    args = parser.parse_args()

    import drjit as dr

    from lenssim.api import render
    from lenssim.scene.loader import load_scene, scene_from_data

    scenes = ROOT / "scenes"
    base = load_scene(scenes / "motion_blur.yaml", [f"render.spp={args.spp}"]).scene.model_dump(
        mode="json", exclude_unset=True
    )

    def variant_of(camera_motion: bool, ball_motion: bool, slices="auto") -> dict:
        d = copy.deepcopy(base)
        d["render"]["time_slices"] = slices
        if not camera_motion:
            d["camera"].pop("motion", None)
        if not ball_motion:
            for obj in d["objects"]:
                obj.pop("motion", None)
        return d

    def timed(data_or_loaded) -> tuple[float, dict]:
        loaded = (
            data_or_loaded
            if hasattr(data_or_loaded, "scene")
            else scene_from_data(data_or_loaded, base_dir=scenes)
        )
        render(loaded, variant="llvm_ad_rgb")  # warm-up (compiles, fills the kernel cache)
        seconds, kernels = [], {}
        for _ in range(args.repeats):
            dr.kernel_history()  # clear
            dr.set_flag(dr.JitFlag.KernelHistory, True)
            result = render(loaded, variant="llvm_ad_rgb")
            jit = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
            dr.set_flag(dr.JitFlag.KernelHistory, False)
            seconds.append(result.render_seconds)
            kernels = {
                "launched": len(jit),
                "distinct": len({k["hash"] for k in jit}),
                "compiled": sum(1 for k in jit if not k.get("cache_hit")),
                "time_slices": result.time.time_slices if result.time else 1,
            }
        return statistics.median(seconds), kernels

    out: dict = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform()}, "spp": args.spp}
    static_s, static_k = timed(variant_of(False, False))
    cam_s, cam_k = timed(variant_of(True, False))
    out["camera_motion"] = {
        "scene": "scenes/motion_blur.yaml (ball static)",
        "static_seconds": static_s,
        "camera_motion_seconds": cam_s,
        "time_ratio": cam_s / static_s,
        "kernels_static": static_k,
        "kernels_camera_motion": cam_k,
        "target": "≤ 1.1×",
    }
    print(f"camera motion: {cam_s:.3f} s vs static {static_s:.3f} s = {cam_s / static_s:.3f}×")
    rows = []
    for n in (1, 4, 16, 64):
        s, k = timed(variant_of(False, True, n))
        rows.append({"time_slices": n, "seconds": s, "per_slice_seconds": s / n, "kernels": k})
        print(f"object motion, {n:3d} slices: {s:.3f} s ({s / n:.4f} s/slice), kernels {k}")
    out["object_motion"] = {
        "scene": "scenes/motion_blur.yaml (camera static, the ball moving)",
        "static_seconds": static_s,
        "slices": rows,
        "target": "about linear in the slices; distinct kernels independent of the slices",
    }
    rs = []
    for n in (96, 384):
        loaded = load_scene(scenes / "rolling_shutter.yaml", [f"render.time_slices={n}"])
        s, k = timed(loaded)
        rs.append({"time_slices": n, "seconds": s, "kernels": k})
        print(f"rolling shutter propeller, {n} slices: {s:.3f} s, kernels {k}")
    out["rolling_shutter"] = {"scene": "scenes/rolling_shutter.yaml", "slices": rs}
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
