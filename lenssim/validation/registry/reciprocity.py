"""Reciprocity: f/2.8 at 1/500 s and f/11 at 1/30 s give (nearly) the same exposure, different blur.

The sensor's mean photoelectrons are ∝ E·T with the exact on-axis irradiance E = πL·sin²α,
sin²α = a²/(a² + v²) (physics.md, "Radiometry" and "Time during the exposure"); their ratio is
:func:`lenssim.optics.analytic.reciprocity_ratio`, 0.900 for this pair (T/N² alone gives 0.926).
Measured on the uniform background (5.5 m, filling the lens's view from every pixel) of
``scenes/shutter_aperture_reciprocity.yaml`` with the noise-free sensor chain, away from the ball.

Tolerance RATIO_TOLERANCE = 0.5 %: a uniform emitter seen through the whole aperture leaves only
the spread of the per-ray weight cos⁴θ·πa²/v² over the lens (≤ 3·(a/v)² ≈ 3 % at f/2.8), averaged
over ≥ 1500 pixels × 16 spp, σ < 10⁻⁴; off axis (field angle ≤ 1.6°) the exact disc formula's
ratio differs from the on-axis one by < 10⁻⁵. The naive T/N² ratio is 2.9 % away, so the check
tells the two apart (it must miss T/N² by more than 4 × 0.5 %).

The blur differs: the ball (3 m/s at the focus distance) streaks fx·v·T/Z px, 34 px at 1/30 s
(within the motion-blur tolerance of 2 %) and about 2 px at 1/500 s, where the measured width is
the ball's own image (6.7 px across) instead (it must stay under a fifth of the long streak).

Quick runs keep these settings (two 96×32 renders at 16 spp, well under a second).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.registry import Check, add, compare, say

RATIO_TOLERANCE = 0.005
STREAK_TOLERANCE = 0.02
SCENE = Path(__file__).resolve().parents[3] / "scenes" / "shutter_aperture_reciprocity.yaml"
#: A 96×32 crop of the scene's 240×160 image (same pixel pitch, 30 µm), noise-free, no CFA.
SMALL = [
    "camera.sensor.width_mm=2.88",
    "camera.sensor.resolution=[96, 32]",
    "camera.sensor.noise=false",
    "camera.sensor.cfa=none",
    "render.spp=16",
]
PAIRS = ((2.8, 1 / 500), (11.0, 1 / 30))
TEST = "tests/physics/test_reciprocity.py"
AREA = "Shutter–aperture reciprocity"
SOURCE = "docs/physics.md (Radiometry; Time during the exposure); analytic.reciprocity_ratio"


def scene_data(*overrides: str) -> dict:
    """``scenes/shutter_aperture_reciprocity.yaml`` with ``overrides`` applied, as scene data."""
    from lenssim.scene.loader import load_scene

    return load_scene(SCENE, list(overrides)).scene.model_dump(mode="python", exclude_unset=True)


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


def exposure_ratio_and_blur(render, quick):
    results = [
        render(scene_data(*SMALL, f"camera.f_number={n!r}", f"camera.exposure_s={t!r}")) for n, t in PAIRS
    ]
    electrons = [r.sensor.electrons[..., 1] for r in results]
    background = [float(e[:8].mean() + e[-8:].mean()) / 2 for e in electrons]
    measured = background[0] / background[1]
    geom = results[0].geometry
    expected = float(analytic.reciprocity_ratio(50.0, *PAIRS[0], *PAIRS[1], geom.focus_distance_m))
    naive = (PAIRS[0][1] / PAIRS[0][0] ** 2) / (PAIRS[1][1] / PAIRS[1][0] ** 2)
    say(
        f"reciprocity: mean electrons {background[0]:.1f} (f/2.8, 1/500 s) vs {background[1]:.1f} "
        f"(f/11, 1/30 s): ratio {measured:.5f}, exact sin²α·T ratio {expected:.5f}, T/N² {naive:.5f}"
    )
    fx = float(geom.K[0, 0])
    streaks = [streak_px(r.image[..., 1][14:18].mean(axis=0)) for r in results]
    long_expected = float(analytic.point_streak_px(fx, 3.0, 5.0, PAIRS[1][1]))
    say(
        f"ball streak: {streaks[0]:.2f} px at 1/500 s, {streaks[1]:.2f} px at 1/30 s "
        f"(fx·v·T/Z = {float(analytic.point_streak_px(fx, 3.0, 5.0, PAIRS[0][1])):.2f} "
        f"and {long_expected:.2f})"
    )
    return [
        compare(
            "electron ratio, f/2.8 at 1/500 s over f/11 at 1/30 s",
            measured,
            analytic=expected,
            tolerance=RATIO_TOLERANCE,
        ),
        compare(
            "|ratio / (T/N² ratio) − 1| (must exceed 4 × tolerance)",
            abs(measured / naive - 1.0),
            tolerance=4 * RATIO_TOLERANCE,
            kind="above",
            formula="T₁/N₁² ÷ T₂/N₂²",
        ),
        compare(
            "ball streak at 1/30 s",
            streaks[1],
            analytic=long_expected,
            tolerance=STREAK_TOLERANCE,
            unit="px",
            formula="L = fx·v·T/Z",
            source="docs/physics.md (Time during the exposure); analytic.point_streak_px",
        ),
        compare(
            "ball width at 1/500 s / streak at 1/30 s (< 0.2)",
            streaks[0] / streaks[1],
            tolerance=0.2,
            kind="below",
        ),
    ]


add(
    Check(
        name="reciprocity",
        area=AREA,
        quantity="f/2.8 at 1/500 s vs f/11 at 1/30 s: exposure ratio and blur",
        formula="ratio of sin²α·T, sin²α = a²/(a² + v²) (0.900; T/N² says 0.926)",
        source=SOURCE,
        tolerance="0.5 % (lens-weight spread averaged over ≥ 1500 px × 16 spp, σ < 1e-4); "
        "T/N² must miss by > 2 %; streak 2 %",
        test=TEST,
        fn=exposure_ratio_and_blur,
    )
)
