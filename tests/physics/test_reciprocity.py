"""Reciprocity: f/2.8 at 1/500 s and f/11 at 1/30 s give (nearly) the same exposure, different blur.

The sensor's mean photoelectrons are ∝ E·T with the exact on-axis irradiance E = πL·sin²α,
sin²α = a²/(a² + v²) (physics.md, "Radiometry" and "Time during the exposure"); their ratio is
:func:`lenssim.optics.analytic.reciprocity_ratio`, 0.900 for this pair (T/N² alone gives 0.926).
Measured on the uniform background (5.5 m, filling the lens's view from every pixel) of
``scenes/shutter_aperture_reciprocity.yaml`` with the noise-free sensor chain, away from the ball.

Tolerance RATIO_TOLERANCE = 0.5 %: a uniform emitter seen through the whole aperture leaves only
the spread of the per-ray weight cos⁴θ·πa²/v² over the lens (≤ 3·(a/v)² ≈ 3 % at f/2.8), averaged
over ≥ 1500 pixels × 16 spp, σ < 10⁻⁴; off axis (field angle ≤ 1.6°) the exact disc formula's
ratio differs from the on-axis one by < 10⁻⁵. The naive T/N² ratio is 2.9 % away, so the test
tells the two apart.

The blur differs: the ball (3 m/s at the focus distance) streaks fx·v·T/Z px, 34 px at 1/30 s
(within the motion-blur tolerance of 2 %) and about 2 px at 1/500 s, where the measured width is
the ball's own image (6.7 px across) instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lenssim.api import render
from lenssim.optics import analytic
from lenssim.scene.loader import load_scene

RATIO_TOLERANCE = 0.005
STREAK_TOLERANCE = 0.02
SCENE = Path(__file__).resolve().parents[2] / "scenes" / "shutter_aperture_reciprocity.yaml"
#: A 96×32 crop of the scene's 240×160 image (same pixel pitch, 30 µm), noise-free, no CFA.
SMALL = [
    "camera.sensor.width_mm=2.88",
    "camera.sensor.resolution=[96, 32]",
    "camera.sensor.noise=false",
    "camera.sensor.cfa=none",
    "render.spp=16",
]


def streak_px(row: np.ndarray) -> float:
    """Distance between the half-level crossings of a row above its background (one plateau;
    the background is read at the row's two ends)."""
    p = row - 0.5 * (row[:5].mean() + row[-5:].mean())
    top = np.nonzero(p > 0.95 * p.max())[0]
    i0, i1 = top[0], top[-1]
    lo, hi = i0, i1
    left, right = p[i0 : i0 + 3].mean() / 2, p[i1 - 2 : i1 + 1].mean() / 2
    while p[lo] >= left:
        lo -= 1
    while p[hi] >= right:
        hi += 1
    u_left = lo + (left - p[lo]) / (p[lo + 1] - p[lo])
    u_right = hi - (right - p[hi]) / (p[hi - 1] - p[hi])
    return float(u_right - u_left)


def test_f2_8_at_1_500_and_f11_at_1_30_give_the_exact_exposure_ratio_and_different_blur(variant):
    pairs = ((2.8, 1 / 500), (11.0, 1 / 30))
    results = [
        render(
            load_scene(SCENE, [*SMALL, f"camera.f_number={n!r}", f"camera.exposure_s={t!r}"]), variant=variant
        )
        for n, t in pairs
    ]
    electrons = [r.sensor.electrons[..., 1] for r in results]
    background = [float(e[:8].mean() + e[-8:].mean()) / 2 for e in electrons]
    measured = background[0] / background[1]
    geom = results[0].geometry
    expected = float(analytic.reciprocity_ratio(50.0, *pairs[0], *pairs[1], geom.focus_distance_m))
    naive = (pairs[0][1] / pairs[0][0] ** 2) / (pairs[1][1] / pairs[1][0] ** 2)
    print(
        f"reciprocity: mean electrons {background[0]:.1f} (f/2.8, 1/500 s) vs {background[1]:.1f} "
        f"(f/11, 1/30 s): ratio {measured:.5f}, exact sin²α·T ratio {expected:.5f}, T/N² {naive:.5f}"
    )
    assert abs(measured / expected - 1.0) < RATIO_TOLERANCE
    assert abs(measured / naive - 1.0) > 4 * RATIO_TOLERANCE

    fx = float(geom.K[0, 0])
    streaks = [streak_px(r.image[..., 1][14:18].mean(axis=0)) for r in results]
    long_expected = float(analytic.point_streak_px(fx, 3.0, 5.0, pairs[1][1]))
    print(
        f"ball streak: {streaks[0]:.2f} px at 1/500 s, {streaks[1]:.2f} px at 1/30 s "
        f"(fx·v·T/Z = {float(analytic.point_streak_px(fx, 3.0, 5.0, pairs[0][1])):.2f} "
        f"and {long_expected:.2f})"
    )
    assert abs(streaks[1] / long_expected - 1.0) < STREAK_TOLERANCE
    assert streaks[0] < 0.2 * streaks[1]
