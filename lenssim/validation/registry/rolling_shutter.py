"""Rolling shutter: row v integrates over [t_v, t_v + T], t_v = v·readout/H (physics.md, "Time
during the exposure").

* A camera panning at ω images a vertical bar at u(v) = cx + fx·tan(θ₀ − ω·t), t = t_v + T/2 the
  middle of the row's interval: the bar slants by about −fx·ω·readout/H px per row. Each row's
  position is the intensity centroid of that row. Tolerance: the issue's 0.3 px on every row; the
  centroid's Monte Carlo noise is √(Σ (u − ū)² p(1 − p)/spp)/Σ p ≈ 0.02 px for a 3 px bar at
  256 spp, and the centroid of the row's smear (fx·ω·T = 0.6 px) sits at its middle time within
  fx·ω²T²·tan θ/4 < 10⁻³ px. The slope is fitted over all rows and compared with the slope fitted
  to the formula's u(v) within the issue's 2 %.
* With a global shutter (same readout recorded, ignored by a global shutter) every row sees the
  same instant: the fitted slope times H stays below the per-row tolerance.
* A propeller (a mesh with two blades) turning about the optical axis at Ω: row v sees the blade
  at the angle φ₀ + Ω·t_v, so the blade's angle measured row by row, atan2(v − cy, u_v − cx),
  grows by Ω·readout/H per row (the bent blades of a rolling-shutter photograph). The exposure
  is one row time and there are H time slices, so slice k is exactly row k's interval and the
  mesh stands at that row's mid time. Tolerance 2 % of the rate: the per-row angle noise
  (≈ 0.02 px / r with r ≥ 8 px) over the fitted rows gives a slope σ below 0.2 %.
* A disk moving across the rows is stretched or squeezed by 1/(1 ∓ s·readout/H) (see
  :func:`stretch`), within STRETCH_TOLERANCE = 1 %.

Quick runs keep these settings (96×48 and 64×64 renders, under a second each).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.registry import Check, add, compare, say

#: The issue's per-row tolerance and slope tolerance.
ROW_TOLERANCE_PX = 0.3
SLOPE_TOLERANCE = 0.02
STRETCH_TOLERANCE = 0.01

W, H = 96, 48
FX = 200.0
READOUT = 1.0 / 30.0
AREA = "Rolling shutter"
TEST = "tests/physics/test_rolling_shutter.py"
SOURCE = "docs/physics.md (Time during the exposure); analytic.rolling_shutter_row_start_s"


def pan_scene(shutter: dict, exposure_s: float, omega: float, theta0: float) -> dict:
    depth = 2.0
    return {
        "render": {"spp": 256, "seed": 5, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 20.0,
            "exposure_s": exposure_s,
            "sensor": {"width_mm": 9.6, "resolution": [W, H]},
            "radiometry": "radiance",
            "shutter": shutter,
            "motion": {"angular_velocity_deg_s": [0.0, float(np.degrees(omega)), 0.0]},
        },
        "objects": [
            {
                "type": "rectangle",
                "center": [depth * np.tan(theta0), 0.0, depth],
                "size": [3.0 / FX * depth, 2.0],
                "normal": [0.0, 0.0, -1.0],
                "emission": 1.0,
            }
        ],
    }


def row_centroids(img: np.ndarray) -> np.ndarray:
    u = np.arange(img.shape[1], dtype=float)
    return (img * u).sum(axis=1) / img.sum(axis=1)


PAN = (0.1, 3.0, 0.001)  # θ₀ rad, ω rad/s, exposure s: a 0.6 px smear per row


def rolling_pan(render, quick):
    theta0, omega, exposure = PAN
    shutter = {"type": "rolling", "readout_s": READOUT}
    img = render(pan_scene(shutter, exposure, omega, theta0)).image[..., 0].astype(np.float64)
    v = np.arange(H)
    measured = row_centroids(img)
    t_mid = analytic.rolling_shutter_row_start_s(v, READOUT, H) + exposure / 2
    expected = analytic.rolling_shutter_u_px(t_mid, (W - 1) / 2, FX, theta0, omega)
    err = np.abs(measured - expected)
    slope = np.polyfit(v, measured, 1)[0]
    slope_expected = np.polyfit(v, expected, 1)[0]
    say(
        f"rolling pan: max |u − u(v)| {err.max():.3f} px (row {int(err.argmax())}), "
        f"slope {slope:.4f} px/row vs {slope_expected:.4f} (≈ −fx·ω·readout/H = "
        f"{-FX * omega * READOUT / H:.4f})"
    )
    return [
        compare(
            f"max |row centroid − u(v)| over {H} rows",
            err.max(),
            analytic=0.0,
            tolerance=ROW_TOLERANCE_PX,
            kind="abs",
            unit="px",
        ),
        compare(
            "slant of the bar (fitted slope)",
            slope,
            analytic=slope_expected,
            tolerance=SLOPE_TOLERANCE,
            unit="px/row",
            formula="slope of u(v) = cx + fx·tan(θ₀ − ω(t_v + T/2)), ≈ −fx·ω·readout/H",
        ),
    ]


def global_pan(render, quick):
    theta0, omega, exposure = PAN
    shutter = {"type": "global", "readout_s": READOUT}
    img = render(pan_scene(shutter, exposure, omega, theta0)).image[..., 0].astype(np.float64)
    v = np.arange(H)
    measured = row_centroids(img)
    expected = analytic.rolling_shutter_u_px(exposure / 2, (W - 1) / 2, FX, theta0, omega)
    slope = np.polyfit(v, measured, 1)[0]
    off = float(np.abs(measured - expected).max())
    say(f"global pan: slant over the frame {slope * H:.4f} px, max |u − u(T/2)| {off:.3f} px")
    return [
        compare(
            "slant over the frame (fitted slope × H)",
            abs(slope * H),
            tolerance=ROW_TOLERANCE_PX,
            kind="below",
            unit="px",
        ),
        compare(
            "max |row centroid − u(T/2)|",
            off,
            analytic=0.0,
            tolerance=ROW_TOLERANCE_PX,
            kind="abs",
            unit="px",
            formula="u = cx + fx·tan(θ₀ − ω·T/2) on every row",
        ),
    ]


def write_two_blade_propeller(path, radius_m: float, width_m: float) -> None:
    """A flat strip through the hub (two opposite blades) in the z = 0 plane, along x, facing −z
    (an area emitter emits on the side its faces point to)."""
    r, w = radius_m, width_m / 2
    Path(path).write_text(f"v {-r} {-w} 0\nv {r} {-w} 0\nv {r} {w} 0\nv {-r} {w} 0\nf 1 3 2\nf 1 4 3\n")


PROPELLER_H = 64


def propeller(render, quick):
    h = PROPELLER_H
    omega = np.pi / 2 / READOUT  # a quarter turn while the frame is read
    depth = 2.0
    row_time = READOUT / h
    tmp = Path(tempfile.mkdtemp(prefix="lenssim-propeller-"))
    try:
        mesh = tmp / "propeller.obj"
        write_two_blade_propeller(mesh, radius_m=0.3, width_m=0.02)
        scene = {
            "render": {"spp": 64, "seed": 6, "integrator": "direct", "time_slices": h},
            "camera": {
                "model": "pinhole",
                "focal_length_mm": 20.0,
                "exposure_s": row_time,
                "sensor": {"width_mm": 6.4, "resolution": [h, h]},
                "radiometry": "radiance",
                "shutter": {"type": "rolling", "readout_s": READOUT},
            },
            "objects": [
                {
                    "type": "mesh",
                    "file": str(mesh),
                    "transform": {
                        "translate": [0.0, 0.0, depth],
                        "rotate": {"axis": [0, 0, 1], "angle_deg": 20.0},
                    },
                    "emission": 1.0,
                    "motion": {"angular_velocity_deg_s": [0.0, 0.0, float(np.degrees(omega))]},
                }
            ],
        }
        result = render(scene)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    img = result.image[..., 0].astype(np.float64)
    c = (h - 1) / 2
    # Rows whose blade point lies 8–25 px from the hub: the angle is resolved (r ≥ 8 px) and the
    # row does not reach a blade's tip (30 px out), whose cut end would pull the centroid off
    # the centre line.
    rows, angles = [], []
    for v in range(h):
        if abs(v - c) < 8 or img[v].sum() == 0:
            continue
        # One blade crosses this row; its centroid lies on the blade's centre line.
        u = row_centroids(img[v : v + 1])[0]
        if np.hypot(u - c, v - c) < 25:
            rows.append(v)
            angles.append(np.arctan2(v - c, u - c))
    angles = np.unwrap(np.mod(np.asarray(angles), np.pi), period=np.pi)
    rate = np.polyfit(rows, angles, 1)[0]
    expected = omega * READOUT / h
    say(f"propeller: blade angle rate {rate:.5f} rad/row vs Ω·readout/H = {expected:.5f} ({len(rows)} rows)")
    return [
        compare(
            f"blade angle rate over {len(rows)} rows",
            rate,
            analytic=expected,
            tolerance=SLOPE_TOLERANCE,
            unit="rad/row",
        ),
        compare(
            "time slices (one per row)",
            result.time.time_slices,
            analytic=h,
            tolerance=0.5,
            kind="abs",
            formula="slices = H",
        ),
    ]


def stretch(render, quick):
    """A disk moving down the image at s px/s, read by rows moving at H/readout rows/s: the rolling
    line meets its top and bottom at t = y/(H/readout ∓ s), so its image is taller by
    1/(1 − s·readout/H) read top to bottom (the shutter chases it) and shorter, 1/(1 + s·readout/H),
    bottom to top; widths are unchanged, so the frame's total scales the same way (a global
    shutter's is the disk's own). Exposure 0.5 ms (0.1 px of motion). Tolerance STRETCH_TOLERANCE
    = 1 %: the rows sample the stretched disk's area by the midpoint rule (< 0.3 % for ~30 rows)
    and the total's Monte Carlo noise is ≈ 0.1 %."""
    h, readout, speed_m_s, depth = 64, 0.1, 2.0, 2.0
    s_px = FX * speed_m_s / depth  # 200 px/s down the image (world +y is image down)

    def total(shutter, y0):
        scene = {
            "render": {"spp": 64, "seed": 7, "integrator": "direct"},
            "camera": {
                "model": "pinhole",
                "focal_length_mm": 20.0,
                "exposure_s": 0.0005,
                "sensor": {"width_mm": 6.4, "resolution": [h, h]},
                "radiometry": "radiance",
                "shutter": shutter,
            },
            "objects": [
                {
                    "type": "disk",
                    "center": [0.0, y0, depth],
                    "radius": 0.1,
                    "normal": [0, 0, -1.0],
                    "emission": 1.0,
                    "motion": {"velocity_m_s": [0.0, speed_m_s, 0.0]},
                }
            ],
        }
        return float(render(scene).image[..., 0].sum())

    ref = total({"type": "global"}, 0.0)
    records = []
    for direction, y0, expected in (
        ("top_to_bottom", -0.12, 1.0 / (1.0 - s_px * readout / h)),
        ("bottom_to_top", 0.0, 1.0 / (1.0 + s_px * readout / h)),
    ):
        got = total({"type": "rolling", "readout_s": readout, "direction": direction}, y0) / ref
        say(f"rolling {direction}: area ratio {got:.4f}, expected {expected:.4f}")
        records.append(
            compare(
                f"image area, rolling {direction} / global",
                got,
                analytic=expected,
                tolerance=STRETCH_TOLERANCE,
                formula="1/(1 − s·readout/H)" if direction == "top_to_bottom" else "1/(1 + s·readout/H)",
            )
        )
    return records


add(
    Check(
        name="rolling_shutter.pan",
        area=AREA,
        quantity="a panned vertical bar slants row by row (rolling shutter)",
        formula="u(v) = cx + fx·tan(θ₀ − ω(t_v + T/2)), t_v = v·readout/H",
        source=SOURCE,
        tolerance="0.3 px per row (the issue's; centroid σ ≈ 0.02 px at 256 spp), slope 2 %",
        test=TEST,
        fn=rolling_pan,
    )
)
add(
    Check(
        name="rolling_shutter.global-pan",
        area=AREA,
        quantity="the same pan with a global shutter does not slant",
        formula="u = cx + fx·tan(θ₀ − ω·T/2) on every row",
        source=SOURCE,
        tolerance="slant over the frame and per-row offset < 0.3 px",
        test=TEST,
        fn=global_pan,
    )
)
add(
    Check(
        name="rolling_shutter.propeller",
        area=AREA,
        quantity="a turning propeller's blade angle grows row by row",
        formula="dφ/dv = Ω·readout/H",
        source=SOURCE,
        tolerance="2 % of the rate (slope σ < 0.2 % from ≈ 0.02 px / r per row, r ≥ 8 px)",
        test=TEST,
        fn=propeller,
    )
)
add(
    Check(
        name="rolling_shutter.stretch",
        area=AREA,
        quantity="a disk moving across the rows is stretched or squeezed",
        formula="area ratio 1/(1 ∓ s·readout/H)",
        source=SOURCE,
        tolerance="1 % (midpoint rule over ~30 rows < 0.3 %, total's noise ≈ 0.1 %)",
        test=TEST,
        fn=stretch,
    )
)
