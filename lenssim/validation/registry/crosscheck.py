"""Independent cross-check: in radiance mode the lenssim camera renders what Mitsuba's own
``perspective`` and ``thinlens`` sensors render, given the same field of view, aperture radius
and focus distance, under a non-trivial pose.

Mitsuba's camera space has +x on the left of the image and +y up (``docs/physics.md``), so its
``to_world`` is lenssim's camera-to-world with the x and y axes flipped; its fov is taken from the
image distance v (fov_x = 2·atan(W·pitch / 2v)), its aperture radius is f/2N and its focus
distance S₁, which makes its blur equal to the thin-lens c/pitch exactly (docs/physics.md).

Noise-derived check: per 8×8 block, z = mean(lenssim − builtin) / σ, with σ estimated from two
lenssim renders that differ only in seed (E[(L₀ − L₁)²] = 2σ²_pixel, the same variance as the
cross difference when both cameras agree). With ~190 blocks, max |z| < 5 fails by chance with
probability ~1e-4; the RMS of z must be near 1 (0.6–1.6), and a one-pixel shift of the built-in
image must fail the check (the check can fail). The z-scores are normalised by the noise of the
render itself, so the tolerance holds at any spp; quick runs keep 64 spp (128×96 renders).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from lenssim.scene import to_mitsuba
from lenssim.validation.measure import block_means
from lenssim.validation.registry import Check, add, compare, say

W, H, SPP = 128, 96, 64
BLOCK = 8
MAX_Z = 5.0
CASES = {"pinhole": "perspective", "thin_lens": "thinlens"}
TEST = "tests/physics/test_builtin_crosscheck.py"


def crosscheck_scene(model: str) -> dict:
    cam = {
        "model": model,
        "sensor": {"width_mm": 24.0, "resolution": [W, H]},
        "focal_length_mm": 35.0,
        "radiometry": "radiance",
        "pose": {"position": [0.4, -0.6, -0.2], "look_at": [0.1, 0.05, 3.0], "up": [0.15, -1, 0.1]},
    }
    if model == "thin_lens":
        cam.update({"f_number": 2.0, "focus_distance_m": 2.5})
    return {
        "name": "crosscheck",
        "render": {"spp": SPP, "seed": 0, "integrator": "path", "max_depth": 3},
        "camera": cam,
        "objects": [
            {
                "type": "rectangle",
                "center": [0, 0.5, 3.0],
                "size": [6, 6],
                "normal": [0, -1, 0],
                "reflectance": {"checkerboard": {"squares": [12, 12], "colors": [0.85, 0.1]}},
            },
            {"type": "sphere", "center": [-0.4, 0.1, 2.0], "radius": 0.35, "reflectance": [0.8, 0.3, 0.2]},
            {"type": "cube", "center": [0.6, 0.2, 3.5], "size": [0.6, 0.6, 0.6], "reflectance": 0.6},
            {"type": "sphere", "center": [0.3, -0.5, 4.0], "radius": 0.15, "emission": [6, 5, 3]},
        ],
        "lights": [{"type": "constant", "radiance": 0.5}],
    }


def builtin_sensor(geom, spp: int) -> dict:
    flip = to_mitsuba.camera_to_world(geom) @ np.diag([-1.0, -1.0, 1.0, 1.0])
    w, _ = geom.resolution
    fov_x = math.degrees(2 * math.atan(w * geom.pixel_pitch_mm[0] / (2 * geom.image_distance_mm)))
    d = {
        "to_world": to_mitsuba._affine(flip[:3, :3], flip[:3, 3]),
        "fov": fov_x,
        "fov_axis": "x",
        "near_clip": 1e-3,
        "film": to_mitsuba.film_dict(*geom.resolution),
        "sampler": {"type": "independent", "sample_count": spp},
    }
    if geom.model == "thin_lens":
        d.update(
            type="thinlens",
            aperture_radius=geom.aperture_radius_mm / 1000.0,
            focus_distance=geom.focus_distance_m,
        )
    else:
        d["type"] = "perspective"
    return d


def z_scores(lens0, lens1, other):
    """Block z-scores; blocks without noise (only sky: every sample sees the same radiance) must
    agree to float rounding and are returned as 0 when they do, inf when they do not."""
    diff = block_means((lens0 - other).mean(-1), BLOCK)
    noise = np.sqrt(block_means(((lens0 - lens1) ** 2).mean(-1), BLOCK) / BLOCK**2)
    quiet = noise == 0
    z = np.divide(diff, noise, out=np.zeros_like(diff), where=~quiet)
    z[quiet & (np.abs(diff) > 1e-6)] = np.inf
    return z


def matches_builtin(render, quick, *, model, builtin):
    scene = crosscheck_scene(model)
    ours0 = render(scene)
    ours1 = render(scene, "render.seed=1")
    ref = render(scene, "render.seed=2", sensor=builtin_sensor(ours0.geometry, SPP))
    a, b, c = (r.image.astype(float) for r in (ours0, ours1, ref))
    z = z_scores(a, b, c)
    noisy = z != 0
    rms = float(np.sqrt(np.mean(z[noisy] ** 2)))
    say(
        f"{model} vs {builtin}: max |z| = {np.abs(z).max():.2f}, rms z = {rms:.2f} "
        f"over {noisy.sum()} noisy of {z.size} blocks; mean image ratio {a.mean() / c.mean():.4f}"
    )
    # The same check sees a one-pixel shift of the reference: it can fail.
    shifted = np.abs(z_scores(a, b, np.roll(c, 1, axis=1))).max()
    return [
        compare(
            f"max |z| over {z.size} blocks vs Mitsuba {builtin}",
            np.abs(z).max(),
            tolerance=MAX_Z,
            kind="below",
        ),
        compare("rms z (> 0.6)", rms, tolerance=0.6, kind="above"),
        compare("rms z (< 1.6)", rms, tolerance=1.6, kind="below"),
        compare(
            "max |z| against a 1-px shifted reference (must exceed 5)", shifted, tolerance=MAX_Z, kind="above"
        ),
    ]


for _model, _builtin in CASES.items():
    add(
        Check(
            name=f"crosscheck[{_model}-{_builtin}]",
            area="Mitsuba built-in cross-checks",
            quantity=f"radiance mode vs Mitsuba `{_builtin}`"
            + (" (f/2, focus 2.5 m)" if _model == "thin_lens" else ""),
            formula="same image within MC noise (8×8 block z-scores, σ from two seeds)",
            source="Mitsuba 3 built-in sensors; docs/physics.md (Thin lens)",
            tolerance="|z| < 5 (chance failure ~1e-4 over ~190 blocks), rms 0.6–1.6",
            test=TEST,
            fn=partial(matches_builtin, model=_model, builtin=_builtin),
        )
    )
