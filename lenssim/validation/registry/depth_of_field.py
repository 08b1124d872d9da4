"""Depth of field: the blur of a defocused edge against the thin-lens circle of confusion.

Formula (``docs/physics.md``; ``analytic.circle_of_confusion_mm``): a point at depth S₂ seen by
a thin lens of aperture A = f/N focused at S₁ (sensor at v₁ = f·S₁/(S₁ − f)) blurs into a uniform
disc of diameter c = A·v₁·|1/S₁ − 1/S₂|, i.e. c / pitch pixels.

Measurement: a half-plane emitter whose edge passes through the optical axis at depth S₂ (it
projects to the column u = cx at every depth); the row-averaged profile is fitted with the disc's
edge-spread function convolved with the 1-px box of the film (box filter), which leaves the blur
diameter as the only shape parameter (``validation.measure.fit_edge_blur_px``).

Radiance mode: the circle-of-confusion formula is geometric, and irradiance weights (cos⁴θ over
the lens) would make the disc slightly non-uniform.

Tolerance: the issue's 2 % or 0.3 px, whichever is larger. Noise: each profile point averages
40 rows × 256 spp, σ ≤ 0.5/√10240 ≈ 0.005 of the edge contrast; the fit's own standard error is
a record of its own and must stay under a quarter of the tolerance. Quick runs keep these
settings (a 200×40 render at 256 spp takes a tenth of a second).
"""

from __future__ import annotations

from functools import partial

from lenssim.optics import analytic
from lenssim.validation.measure import edge_profile, fit_edge_blur_px
from lenssim.validation.registry import Check, add, compare, say

FOCAL_MM, F_NUMBER, FOCUS_M = 50.0, 2.0, 2.0
PITCH_MM = 0.02
W, H = 200, 40
DEPTHS_M = (1.2, 1.5, 1.75, 2.5, 3.0, 4.0)
TEST = "tests/physics/test_depth_of_field.py"
FORMULA = "c = A·v₁·|1/S₁ − 1/S₂|, edge fit with the disc ESF ⊗ 1-px box"
SOURCE = "thin-lens circle of confusion (docs/physics.md, Thin lens); analytic.circle_of_confusion_mm"


def edge_scene(depth_m: float) -> dict:
    return {
        "name": "dof_edge",
        "render": {"spp": 256, "seed": 5, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": W * PITCH_MM, "resolution": [W, H]},
            "focal_length_mm": FOCAL_MM,
            "f_number": F_NUMBER,
            "focus_distance_m": FOCUS_M,
            "radiometry": "radiance",
        },
        # Half-plane x ≥ 0 at depth S₂, facing the camera, much larger than the view.
        "objects": [
            {
                "type": "rectangle",
                "center": [2.0, 0.0, depth_m],
                "size": [4.0, 4.0],
                "normal": [0, 0, -1],
                "emission": 1.0,
            }
        ],
    }


def edge_blur(render, quick, *, depth_m):
    res = render(edge_scene(depth_m))
    g = res.geometry
    expected_px = analytic.circle_of_confusion_mm(FOCAL_MM, F_NUMBER, FOCUS_M, depth_m) / g.pixel_pitch_mm[0]
    fit = fit_edge_blur_px(edge_profile(res.image, axis=1))
    measured = fit["blur_diameter_px"]
    tol = max(0.02 * expected_px, 0.3)
    say(
        f"S2 = {depth_m} m: blur {measured:.3f} px, c/pitch {expected_px:.3f} px, "
        f"error {100 * (measured / expected_px - 1):+.2f} % (fit σ {fit['blur_diameter_stderr_px']:.3f} px)"
    )
    return [
        compare(
            f"edge blur diameter at S₂ = {depth_m} m",
            measured,
            analytic=expected_px,
            tolerance=tol,
            kind="abs",
            unit="px",
        ),
        compare(
            "fit standard error (< tolerance / 4)",
            fit["blur_diameter_stderr_px"],
            tolerance=tol / 4,
            kind="below",
            unit="px",
        ),
        # The edge stays at the pinhole projection.
        compare(
            "edge position vs cx",
            fit["edge_px"],
            analytic=g.K[0, 2],
            tolerance=0.1,
            kind="abs",
            unit="px",
            formula="u = cx",
        ),
    ]


def in_focus_edge(render, quick):
    res = render(edge_scene(FOCUS_M))
    fit = fit_edge_blur_px(edge_profile(res.image, axis=1))
    say(f"S2 = S1: blur {fit['blur_diameter_px']:.3f} px")
    return [compare("edge blur at S₂ = S₁", fit["blur_diameter_px"], tolerance=0.3, kind="below", unit="px")]


for _depth in DEPTHS_M:
    add(
        Check(
            name=f"depth_of_field[{_depth}]",
            area="Depth of field",
            quantity=f"edge blur at S₂ = {_depth} m (f = 50 mm, f/2, S₁ = 2 m)",
            formula=FORMULA,
            source=SOURCE,
            tolerance="2 % or 0.3 px (the issue's); profile σ ≈ 0.005 of the contrast, fit σ < tolerance/4",
            test=TEST,
            fn=partial(edge_blur, depth_m=_depth),
        )
    )

add(
    Check(
        name="depth_of_field[in-focus]",
        area="Depth of field",
        quantity="edge at the focus distance is sharp",
        formula="c = 0 at S₂ = S₁",
        source=SOURCE,
        tolerance="blur < 0.3 px",
        test=TEST,
        fn=in_focus_edge,
    )
)
