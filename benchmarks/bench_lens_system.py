"""A real lens's cost: the Double Gauss against the thin lens (``python benchmarks/bench_lens_system.py``).

``scenes/double_gauss.yaml`` (Double Gauss 50 mm f/2 focused at 2 m) against the same scene with
a thin lens of the same focal length, f-number and focus (model thin_lens, EFL and f-number from
the lens's first-order data), same spp:

1. render time (median of ``--repeats`` after a warm-up; render call only; target ≤ 1.6×);
2. the fraction of the camera's generated rays that reach the scene (weight > 0: not blocked by
   a clear aperture or the stop), from ``sample_ray`` on a uniform grid of film and pupil
   samples over the whole frame (target ≥ 60 %);
3. the RGB variants' noise cost of one channel per ray: the per-pixel standard deviation of a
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
import statistics
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results_lens_system.json"))
    args = parser.parse_args()

    import mitsuba as mi

    from lenssim.api import render
    from lenssim.camera import plugin
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import load_scene, scene_from_data

    scenes = ROOT / "scenes"
    lens_loaded = load_scene(scenes / "double_gauss.yaml", [f"render.spp={args.spp}"])
    base = lens_loaded.scene.model_dump(mode="json", exclude_unset=True)
    fo = lens_loaded.geometry().lens.first_order
    thin = copy.deepcopy(base)
    cam = thin["camera"]
    for key in ("lens", "sensor_distance_mm"):
        cam.pop(key, None)
    cam.update({"model": "thin_lens", "focal_length_mm": fo.efl_mm, "f_number": fo.f_number})
    thin_loaded = scene_from_data(thin, base_dir=scenes)

    def timed(loaded) -> float:
        render(loaded, variant="llvm_ad_rgb")  # warm-up
        return statistics.median(
            render(loaded, variant="llvm_ad_rgb").render_seconds for _ in range(args.repeats)
        )

    lens_s, thin_s = timed(lens_loaded), timed(thin_loaded)
    print(f"Double Gauss {lens_s:.3f} s, thin lens {thin_s:.3f} s: {lens_s / thin_s:.3f}×")

    # Ray efficiency: the sensor's own sample_ray over the whole frame.
    mi.set_variant("llvm_ad_rgb")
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
        img = render(scene_from_data(d, base_dir=scenes), variant="llvm_ad_rgb").image[24:40, 40:56]
        return float(np.std(img) / np.mean(img))

    noise_lens, noise_thin = sky(base), sky(thin)
    print(
        f"uniform sky, 16 spp: relative scatter {noise_lens:.4f} (Double Gauss) "
        f"vs {noise_thin:.4f} (thin lens)"
    )
    out = {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
        "spp": args.spp,
        "scene": "scenes/double_gauss.yaml vs the same scene with model thin_lens "
        "(same EFL, f-number, focus)",
        "double_gauss_seconds": lens_s,
        "thin_lens_seconds": thin_s,
        "time_ratio": lens_s / thin_s,
        "time_target": "≤ 1.6×",
        "ray_fraction_reaching_scene": fraction,
        "ray_fraction_target": "≥ 0.6",
        "sky_relative_scatter_16spp": {"double_gauss": noise_lens, "thin_lens": noise_thin},
    }
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
