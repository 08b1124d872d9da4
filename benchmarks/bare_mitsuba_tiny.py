"""A bare Mitsuba 3 script rendering scenes/depth_of_field.yaml at 64×48 and 1 spp (``thinlens``).

The baseline of the start-up target (docs/sweeps.md, Start-up): a tiny ``lenssim render`` should take
at most 1.3× this whole process. Written by hand, importing nothing from lenssim: the same geometry,
materials, lights, integrator and box filter as the scene (as benchmarks/bare_mitsuba_dof.py, with
the resolution and spp of the tiny render), and an EXR written at the end. Run by
benchmarks/bench_sweep.py (``--startup``), or by hand::

    python benchmarks/bare_mitsuba_tiny.py /tmp/bare_tiny.exr
"""

import math
import sys

import mitsuba as mi

mi.set_variant(sys.argv[2] if len(sys.argv) > 2 else "llvm_ad_rgb")
out = sys.argv[1] if len(sys.argv) > 1 else "bare_tiny.exr"
T = mi.ScalarTransform4f
v_mm = 50.0 * 2000.0 / (2000.0 - 50.0)
fov = math.degrees(2 * math.atan(36.0 / (2 * v_mm)))


def diffuse(rgb):
    return {"type": "diffuse", "reflectance": {"type": "rgb", "value": rgb}}


scene = mi.load_dict(
    {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 4},
        "sensor": {
            "type": "thinlens",
            "fov": fov,
            "fov_axis": "x",
            "aperture_radius": 0.0125,
            "focus_distance": 2.0,
            "to_world": T().look_at(origin=[0, -0.35, 0], target=[0, -0.1, 2.0], up=[0, -1, 0]),
            "film": {
                "type": "hdrfilm",
                "width": 64,
                "height": 48,
                "rfilter": {"type": "box"},
                "pixel_format": "rgb",
                "component_format": "float32",
            },
            "sampler": {"type": "independent", "sample_count": 1},
        },
        "floor": {
            "type": "rectangle",
            "to_world": T().translate([0, 0.2, 3.0]).rotate([1, 0, 0], 90).scale([3.0, 4.0, 1.0]),
            "bsdf": {
                "type": "diffuse",
                "reflectance": {
                    "type": "checkerboard",
                    "color0": {"type": "uniform", "value": 0.8},
                    "color1": {"type": "uniform", "value": 0.1},
                    "to_uv": T().scale([12.0, 16.0, 1.0]),
                },
            },
        },
        "near": {
            "type": "sphere",
            "center": [-0.3, 0.05, 1.3],
            "radius": 0.15,
            "bsdf": diffuse([0.8, 0.2, 0.2]),
        },
        "focus": {
            "type": "sphere",
            "center": [0.0, 0.05, 2.0],
            "radius": 0.15,
            "bsdf": diffuse([0.2, 0.8, 0.2]),
        },
        "far": {
            "type": "sphere",
            "center": [0.6, 0.05, 4.0],
            "radius": 0.15,
            "bsdf": diffuse([0.2, 0.3, 0.9]),
        },
        "far_light": {
            "type": "sphere",
            "center": [-0.9, -0.6, 6.0],
            "radius": 0.05,
            "bsdf": {"type": "diffuse", "reflectance": {"type": "uniform", "value": 0.0}},
            "emitter": {"type": "area", "radiance": {"type": "uniform", "value": 40.0}},
        },
        "sky": {"type": "constant", "radiance": {"type": "uniform", "value": 0.6}},
        "sun": {
            "type": "directional",
            "direction": [-0.3, 1.0, 0.6],
            "irradiance": {"type": "uniform", "value": 3.0},
        },
    }
)
image = mi.render(scene, spp=1)
mi.Bitmap(image).write(out)
