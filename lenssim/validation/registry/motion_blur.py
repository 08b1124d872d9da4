"""Motion blur with a global shutter: a panning camera, a translating camera, a moving sphere, and
the energy of the time integral (``docs/physics.md``, "Time during the exposure").

How a streak is measured: along a row (or a band of rows) the image of a small emitter moving at a
constant image speed is a box of the streak's length L convolved with the emitter's own (symmetric)
profile and the pixel. While that profile is narrower than L, the box edges are where the
intensity crosses half of the plateau next to them, so L is the distance between the two
half-level crossings (linear interpolation between pixel centres). A sphere's image speed varies
with sec²(field angle) across the streak; the plateau is read next to each edge for that reason.

Tolerances (the issue's 2 %) against the noise: the crossing of a ramp of slope plateau/w_ramp
moves by σ_level·w_ramp/plateau, with σ_level the plateau's Monte Carlo noise; at the spp below
that is ≤ 0.1 px per edge, against 2 % of ≥ 15 px. Energy: ENERGY_SIGMAS = 4 σ of the difference
of two frame totals, var ≤ mean·(1 − mean)/spp per pixel (a pixel is w·B, B Bernoulli, w ≤ 1).

Quick runs keep these settings (128×16 to 128×32 renders; the whole area takes about 3 s).
"""

from __future__ import annotations

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.registry import Check, add, compare, say

#: The issue's tolerance on blur widths and streak lengths.
STREAK_TOLERANCE = 0.02
#: Sigmas of the Monte Carlo noise allowed on the total of a frame (energy test).
ENERGY_SIGMAS = 4.0

W, H = 128, 16
FX = 200.0  # pixels: focal length 20 mm on a 12.8 mm sensor of 128 px
T = 0.01
AREA = "Motion blur"
TEST = "tests/physics/test_motion_blur.py"
SOURCE = "docs/physics.md (Time during the exposure); analytic.pan_box_width_px, point_streak_px"
STREAK_TOL_TEXT = "2 % (the issue's); half-level crossing σ ≤ 0.1 px per edge against 2 % of ≥ 15 px"


def _camera(**extra) -> dict:
    cam = {
        "model": "pinhole",
        "focal_length_mm": 20.0,
        "exposure_s": T,
        "sensor": {"width_mm": 12.8, "resolution": [W, H]},
        "radiometry": "radiance",
    }
    cam.update(extra)
    return cam


def half_level_width(profile: np.ndarray, edge_px: int = 3) -> tuple[float, float, float]:
    """(left, right, width) of the half-level crossings of a profile with one plateau.

    The plateau is where the profile smoothed over 5 px exceeds 95 % of its maximum (smoothing
    keeps a noise spike from setting the bar); each edge's level is the mean of the ``edge_px``
    plateau pixels next to it (the level may drift slowly along the plateau)."""
    p = np.asarray(profile, dtype=float)
    smooth = np.convolve(p, np.ones(5) / 5.0, mode="same")
    top = np.nonzero(smooth > 0.95 * smooth.max())[0]
    i0, i1 = top[0], top[-1]
    left_level = p[i0 : i0 + edge_px].mean()
    right_level = p[i1 - edge_px + 1 : i1 + 1].mean()

    def crossing(i_out, i_in, level):
        a, b = p[i_out], p[i_in]
        return i_out + (0.5 * level - a) / (b - a) * (i_in - i_out)

    lo = i0
    while p[lo] >= 0.5 * left_level:
        lo -= 1
    hi = i1
    while p[hi] >= 0.5 * right_level:
        hi += 1
    left = crossing(lo, lo + 1, left_level)
    right = crossing(hi, hi - 1, right_level)
    return left, right, right - left


def panning_bar(render, quick):
    """Width fx·(tan θ₀ − tan(θ₀ − ωT)) (physics.md): a 4 px bar at θ₀ = 0.2 rad, ωT = 0.15 rad."""
    theta0, omega = 0.2, 15.0  # rad, rad/s (the camera turns toward +u: world +y is image down)
    depth = 2.0
    bar_m = 4.0 / FX * depth
    scene = {
        "render": {"spp": 256, "seed": 1, "integrator": "direct"},
        "camera": _camera(motion={"angular_velocity_deg_s": [0.0, float(np.degrees(omega)), 0.0]}),
        "objects": [
            {
                "type": "rectangle",
                "center": [depth * np.tan(theta0), 0.0, depth],
                "size": [bar_m, 1.0],
                "normal": [0.0, 0.0, -1.0],
                "emission": 1.0,
            }
        ],
    }
    img = render(scene).image[..., 0]
    left, right, width = half_level_width(img.mean(axis=0))
    expected = float(analytic.pan_box_width_px(FX, theta0, omega, T))
    cx = (W - 1) / 2
    say(
        f"pan box: measured {width:.3f} px [{left:.2f}, {right:.2f}], expected {expected:.3f} px "
        f"[{cx + FX * np.tan(theta0 - omega * T):.2f}, {cx + FX * np.tan(theta0):.2f}]"
    )
    return [
        compare(
            "box width of a 4 px bar, camera panning ωT = 0.15 rad at θ₀ = 0.2 rad",
            width,
            analytic=expected,
            tolerance=STREAK_TOLERANCE,
            unit="px",
        )
    ]


def translating_camera(render, quick):
    """Streak fx·v·T/Z: the near point (2 m) streaks twice as far as the far one (4 m)."""
    v = 30.0  # m/s along world +x: the image moves toward −u
    depths = (2.0, 4.0)
    rows = (-0.02, 0.02)  # metres per metre of depth: the near sphere above the axis, the far below
    radius = (0.02, 0.04)  # both 4 px across
    scene = {
        "render": {"spp": 1024, "seed": 2, "integrator": "direct"},
        "camera": _camera(
            sensor={"width_mm": 12.8, "resolution": [W, 32]}, motion={"velocity_m_s": [v, 0, 0]}
        ),
        "objects": [
            {"type": "sphere", "center": [0.12 * z, y * z, z], "radius": r, "emission": 1.0}
            for z, y, r in zip(depths, rows, radius, strict=True)
        ],
    }
    img = render(scene).image[..., 0]
    records = []
    for z, band in zip(depths, (img[:16], img[16:]), strict=True):
        _, _, width = half_level_width(band.sum(axis=0))
        expected = float(analytic.point_streak_px(FX, v, z, T))
        say(f"streak at {z} m: measured {width:.3f} px, expected {expected:.3f} px")
        records.append(
            compare(
                f"streak of a point at {z} m, camera translating 30 m/s",
                width,
                analytic=expected,
                tolerance=STREAK_TOLERANCE,
                unit="px",
            )
        )
    return records


def sphere_scene(shutter: dict, v: float, spp: int, slices="auto") -> dict:
    return {
        "render": {"spp": spp, "seed": 3, "integrator": "direct", "time_slices": slices},
        "camera": _camera(sensor={"width_mm": 12.8, "resolution": [W, 24]}, shutter=shutter),
        "objects": [
            {
                "type": "sphere",
                "center": [0.1, 0.0, 2.0],
                "radius": 0.05,
                "emission": 1.0,
                "motion": {"velocity_m_s": [-v, 0.0, 0.0]},
            }
        ],
    }


def moving_sphere(render, quick):
    """Each row integrates for T, so its streak is fx·v·T/Z with either shutter; rows with a chord
    of the sphere's image ≥ 3 px are measured one by one, and their mean compared."""
    v = 20.0  # m/s: fx·v·T/Z = 20 px at 2 m
    expected = float(analytic.point_streak_px(FX, v, 2.0, T))
    records = []
    for shutter, slices in (({"type": "global"}, "auto"), ({"type": "rolling", "readout_s": 0.005}, 80)):
        result = render(sphere_scene(shutter, v, 64, slices))
        img = result.image[..., 0]
        widths = [half_level_width(row)[2] for row in img[8:16]]
        width = float(np.mean(widths))
        say(
            f"{shutter['type']} sphere streak: measured {width:.3f} px (rows {np.round(widths, 2)}), "
            f"expected {expected:.3f} px, {result.time.time_slices} slices"
        )
        records.append(
            compare(
                f"mean streak of a sphere moving 20 m/s at 2 m, {shutter['type']} shutter",
                width,
                analytic=expected,
                tolerance=STREAK_TOLERANCE,
                unit="px",
            )
        )
    # The default slice count keeps a step below half a pixel: 20 px of path / 0.5 px.
    n = render(sphere_scene({"type": "global"}, v, 1)).time.time_slices
    records.append(
        compare(
            "default time slices for a 20 px path (≥ 40: steps below 0.5 px)",
            n,
            tolerance=40 - 0.5,
            kind="above",
            formula="slices ≥ path / 0.5 px",
        )
    )
    return records


def energy_scene(spp: int, planar: bool) -> dict:
    """A small emitter inside the frame.

    ``planar``: a disk facing the camera, in radiance (its image area fx²·A/Z² does not depend on
    where it sits at a fixed depth); else a sphere at 10° off axis, in irradiance through an ideal
    pinhole (cos⁴ falloff), for motions that keep every field angle (a roll about the axis).
    """
    if planar:
        obj = {"type": "disk", "center": [0.0, 0.05, 2.0], "radius": 0.06, "normal": [0, 0, -1.0]}
    else:
        obj = {"type": "sphere", "center": [0.25, 0.0, 2.0], "radius": 0.04}
    return {
        "render": {"spp": spp, "seed": 4, "integrator": "direct"},
        "camera": {
            **_camera(sensor={"width_mm": 6.4, "resolution": [64, 64]}),
            "radiometry": "radiance" if planar else "irradiance",
        },
        "objects": [{**obj, "emission": 1.0}],
    }


def energy(render, quick):
    """Σ E·T over the frame is unchanged by a motion that keeps the emitter's image size.

    With a global shutter: a roll about the optical axis (camera or emitter) keeps each field
    angle, so even the cos⁴ falloff leaves the total unchanged. With a rolling shutter the image
    must move along the rows: a motion across them stretches or squeezes the image (the rolling
    shutter's skew), which does change the total; a lateral translation of a fronto-parallel disk
    (camera or disk) moves its image along the rows at a fixed size. The time integral, the slice
    weights and the per-row intervals are checked together. Noise: a pixel's value is w·B
    (B Bernoulli, w ≤ 1), so var ≤ mean·(1 − mean)/spp per pixel; the tolerance is ENERGY_SIGMAS
    of the difference of two such totals.
    """
    spp = 64
    roll = {"angular_velocity_deg_s": [0.0, 0.0, 3000.0]}  # 30° during T, about the axis
    rolling = {"type": "rolling", "readout_s": 0.02}
    cases = {
        "camera roll, global": (False, {"motion": roll}, None),
        "sphere roll about the axis, global": (False, {}, {**roll, "center": [0.0, 0.0, 2.0]}),
        "camera translation, rolling": (
            True,
            {"motion": {"velocity_m_s": [-4.0, 0, 0]}, "shutter": rolling},
            None,
        ),
        "disk translation, rolling": (True, {"shutter": rolling}, {"velocity_m_s": [4.0, 0.0, 0.0]}),
    }
    refs = {planar: render(energy_scene(spp, planar)).image[..., 0].astype(np.float64) for planar in (0, 1)}

    def var(img):
        return float(np.sum(img * np.clip(1.0 - img, 0.0, None)) / spp)

    records = []
    for name, (planar, cam, obj_motion) in cases.items():
        scene = energy_scene(spp, planar)
        scene["camera"].update(cam)
        if obj_motion is not None:
            scene["objects"][0]["motion"] = obj_motion
        img = render(scene).image[..., 0].astype(np.float64)
        ref = refs[int(planar)]
        sigma = np.sqrt(var(ref) + var(img))
        border = float(img[0].sum() + img[-1].sum() + img[:, 0].sum() + img[:, -1].sum())
        say(f"energy, {name}: static {ref.sum():.4f}, moving {img.sum():.4f}, σ {sigma:.4f}")
        records += [
            compare(
                f"Σ E·T over the frame, {name} "
                f"(vs static, ± {ENERGY_SIGMAS:g} σ = {ENERGY_SIGMAS * sigma:.3g})",
                img.sum(),
                analytic=ref.sum(),
                tolerance=ENERGY_SIGMAS * sigma,
                kind="abs",
            ),
            compare(
                f"signal on the frame's border, {name} (the emitter stays inside: 0)",
                border,
                analytic=0.0,
                tolerance=1e-300,
                kind="abs",
            ),
        ]
    return records


add(
    Check(
        name="motion_blur.pan",
        area=AREA,
        quantity="a 4 px bar smeared by a panning camera",
        formula="w = fx·(tan θ₀ − tan(θ₀ − ωT))",
        source=SOURCE,
        tolerance=STREAK_TOL_TEXT,
        test=TEST,
        fn=panning_bar,
    )
)
add(
    Check(
        name="motion_blur.translation",
        area=AREA,
        quantity="streaks of points at 2 m and 4 m, camera translating (parallax)",
        formula="L = fx·v·T/Z",
        source=SOURCE,
        tolerance=STREAK_TOL_TEXT,
        test=TEST,
        fn=translating_camera,
    )
)
add(
    Check(
        name="motion_blur.moving-sphere",
        area=AREA,
        quantity="streak of a moving sphere, global and rolling shutter",
        formula="L = fx·v·T/Z per row",
        source=SOURCE,
        tolerance=STREAK_TOL_TEXT + "; default slices ≥ 40 for a 20 px path",
        test=TEST,
        fn=moving_sphere,
    )
)
add(
    Check(
        name="motion_blur.energy",
        area=AREA,
        quantity="total irradiance·time of an in-frame emitter under four motions",
        formula="Σ E·T unchanged by a motion that keeps the image size",
        source="docs/physics.md (Time during the exposure): the time integral and slice weights",
        tolerance="4σ of the difference of two frame totals, var ≤ mean·(1 − mean)/spp per pixel",
        test=TEST,
        fn=energy,
    )
)
