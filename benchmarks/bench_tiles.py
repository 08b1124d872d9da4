"""Time of a tiled render (bands rendered one after another in this process, lenssim/rendering/rows.py)
against the untiled render (mi.render), interleaved and repeated; prints the medians and their ratio.

    .venv/bin/python benchmarks/bench_tiles.py [--res 320x240] [--spp 16] [--bands 4] [--repeat 5] [--crop]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from lenssim import tiles
from lenssim.api import render
from lenssim.scene.loader import scene_from_data


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--res", default="320x240")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--bands", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--crop", action="store_true", help="the old bands: film crop windows, a seed each")
    a = ap.parse_args()
    if a.crop:
        from lenssim.rendering import rows

        rows.exact_rows_reason = lambda variant, sampler: "forced by --crop"
    w, h = (int(x) for x in a.res.split("x"))
    scene = {
        "name": "bench_tiles",
        "render": {"spp": a.spp, "seed": 1},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 36.0, "resolution": [w, h]},
            "focal_length_mm": 50.0,
            "f_number": 2.8,
            "focus_distance_m": 2.0,
        },
        "objects": [{"type": "sphere", "center": [0, 0, 2], "radius": 0.3, "reflectance": [0.7, 0.5, 0.3]}],
        "lights": [{"type": "constant", "radiance": 0.5}],
    }
    whole = render(scene_from_data(scene), variant=a.variant).image  # compile both paths first
    tiled = tiles.render_tiled(scene, a.bands, variant=a.variant).image
    same = np.array_equal(whole, tiled)
    t_whole, t_tiled = [], []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        render(scene_from_data(scene), variant=a.variant)
        t_whole.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        tiles.render_tiled(scene, a.bands, variant=a.variant)
        t_tiled.append(time.perf_counter() - t0)
    mw, mt = statistics.median(t_whole), statistics.median(t_tiled)
    print(f"{w}x{h} {a.spp} spp, {a.bands} bands, {a.variant}, crop {a.crop}: bit-identical {same}")
    print(f"untiled median {mw:.3f} s, tiled (sequential) median {mt:.3f} s, ratio {mt / mw:.2f}")


if __name__ == "__main__":
    main()
