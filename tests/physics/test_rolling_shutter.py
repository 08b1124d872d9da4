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
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.optics import analytic

#: The issue's per-row tolerance and slope tolerance.
ROW_TOLERANCE_PX = 0.3
SLOPE_TOLERANCE = 0.02

W, H = 96, 48
FX = 200.0
READOUT = 1.0 / 30.0


def _pan_scene(shutter: dict, exposure_s: float, omega: float, theta0: float) -> dict:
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


def test_rolling_shutter_slants_a_panned_bar_row_by_row(render_scene):
    theta0, omega, exposure = 0.1, 3.0, 0.001  # rad, rad/s, s: a 0.6 px smear per row
    shutter = {"type": "rolling", "readout_s": READOUT}
    img = render_scene(_pan_scene(shutter, exposure, omega, theta0)).image[..., 0].astype(np.float64)
    v = np.arange(H)
    measured = row_centroids(img)
    t_mid = analytic.rolling_shutter_row_start_s(v, READOUT, H) + exposure / 2
    expected = analytic.rolling_shutter_u_px(t_mid, (W - 1) / 2, FX, theta0, omega)
    err = np.abs(measured - expected)
    slope = np.polyfit(v, measured, 1)[0]
    slope_expected = np.polyfit(v, expected, 1)[0]
    print(
        f"rolling pan: max |u − u(v)| {err.max():.3f} px (row {int(err.argmax())}), "
        f"slope {slope:.4f} px/row vs {slope_expected:.4f} (≈ −fx·ω·readout/H = "
        f"{-FX * omega * READOUT / H:.4f})"
    )
    assert err.max() < ROW_TOLERANCE_PX
    assert abs(slope / slope_expected - 1.0) < SLOPE_TOLERANCE


def test_global_shutter_with_the_same_readout_does_not_slant(render_scene):
    theta0, omega, exposure = 0.1, 3.0, 0.001
    shutter = {"type": "global", "readout_s": READOUT}
    img = render_scene(_pan_scene(shutter, exposure, omega, theta0)).image[..., 0].astype(np.float64)
    v = np.arange(H)
    measured = row_centroids(img)
    expected = analytic.rolling_shutter_u_px(exposure / 2, (W - 1) / 2, FX, theta0, omega)
    slope = np.polyfit(v, measured, 1)[0]
    print(
        f"global pan: slant over the frame {slope * H:.4f} px, max |u − u(T/2)| "
        f"{np.abs(measured - expected).max():.3f} px"
    )
    assert abs(slope * H) < ROW_TOLERANCE_PX
    assert np.abs(measured - expected).max() < ROW_TOLERANCE_PX


def write_two_blade_propeller(path, radius_m: float, width_m: float) -> None:
    """A flat strip through the hub (two opposite blades) in the z = 0 plane, along x, facing −z
    (an area emitter emits on the side its faces point to)."""
    r, w = radius_m, width_m / 2
    path.write_text(f"v {-r} {-w} 0\nv {r} {-w} 0\nv {r} {w} 0\nv {-r} {w} 0\nf 1 3 2\nf 1 4 3\n")


def test_propeller_blade_angle_grows_by_omega_readout_over_h_per_row(render_scene, tmp_path):
    h = 64
    omega = np.pi / 2 / READOUT  # a quarter turn while the frame is read
    mesh = tmp_path / "propeller.obj"
    write_two_blade_propeller(mesh, radius_m=0.3, width_m=0.02)
    depth = 2.0
    row_time = READOUT / h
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
    result = render_scene(scene)
    assert result.time.time_slices == h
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
    print(
        f"propeller: blade angle rate {rate:.5f} rad/row vs Ω·readout/H = {expected:.5f} ({len(rows)} rows)"
    )
    assert abs(rate / expected - 1.0) < SLOPE_TOLERANCE


def test_meta_json_and_exr_record_the_shutter_motion_and_slices(tmp_path, variant):
    """meta.json → time: exposure and frame intervals, shutter, motion, slices; the EXR agrees."""
    import json

    from lenssim.cli import main
    from lenssim.io.exr import read_exr

    scene = tmp_path / "rs.yaml"
    scene.write_text(
        "render: {spp: 2, integrator: direct, time_slices: 6}\n"
        "camera: {model: pinhole, focal_length_mm: 20, exposure_s: 0.002,\n"
        "  sensor: {width_mm: 3.2, resolution: [32, 16]},\n"
        "  shutter: {type: rolling, readout_s: 0.016, direction: bottom_to_top},\n"
        "  motion: {angular_velocity_deg_s: [0, 90, 0]}}\n"
        "objects:\n"
        "  - {type: sphere, center: [0, 0, 2], radius: 0.1, emission: 1, motion: {velocity_m_s: [1, 0, 0]}}\n"
    )
    out = tmp_path / "out"
    assert main(["render", str(scene), "-o", str(out), "--variant", variant, "-q"]) == 0
    time = json.loads((out / "meta.json").read_text())["time"]
    print(time)
    assert time["exposure_interval_s"] == [0.0, 0.002]
    assert time["frame_interval_s"] == [0.0, pytest.approx(15 / 16 * 0.016 + 0.002)]
    assert time["shutter"] | {"row_interval": None} == {
        "type": "rolling",
        "readout_s": 0.016,
        "direction": "bottom_to_top",
        "row_interval": None,
    }
    assert time["camera_motion"]["angular_velocity_deg_s"] == pytest.approx([0.0, 90.0, 0.0])
    assert time["object_motion"]["0"]["velocity_m_s"] == [1.0, 0.0, 0.0]
    assert time["time_slices"] == 6 and time["time_slices_rule"] == "given"
    _, header = read_exr(out / "image.exr")
    assert header["lenssim:shutter"] == "rolling" and header["lenssim:time_slices"] == 6


def test_motion_across_the_rows_stretches_or_squeezes_the_image_by_the_readout_speed(render_scene):
    """A disk moving down the image at s px/s, read by rows moving at H/readout rows/s: the rolling
    line meets its top and bottom at t = y/(H/readout ∓ s), so its image is taller by
    1/(1 − s·readout/H) read top to bottom (the shutter chases it) and shorter, 1/(1 + s·readout/H),
    bottom to top; widths are unchanged, so the frame's total scales the same way (a global
    shutter's is the disk's own). Exposure 0.5 ms (0.1 px of motion). Tolerance STRETCH_TOLERANCE
    = 1 %: the rows sample the stretched disk's area by the midpoint rule (< 0.3 % for ~30 rows)
    and the total's Monte Carlo noise is ≈ 0.1 %."""
    stretch_tolerance = 0.01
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
        return float(render_scene(scene).image[..., 0].sum())

    ref = total({"type": "global"}, 0.0)
    for direction, y0, expected in (
        ("top_to_bottom", -0.12, 1.0 / (1.0 - s_px * readout / h)),
        ("bottom_to_top", 0.0, 1.0 / (1.0 + s_px * readout / h)),
    ):
        got = total({"type": "rolling", "readout_s": readout, "direction": direction}, y0) / ref
        print(f"rolling {direction}: area ratio {got:.4f}, expected {expected:.4f}")
        assert abs(got / expected - 1.0) < stretch_tolerance
