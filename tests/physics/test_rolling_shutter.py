"""Rolling shutter: row v integrates over [t_v, t_v + T], t_v = v·readout/H (physics.md, "Time
during the exposure").

The render checks (a panned bar slants row by row within 0.3 px per row and 2 % on the slope;
a global shutter with the same readout does not slant; a propeller's blade angle grows by
Ω·readout/H per row within 2 %; a disk moving across the rows is stretched or squeezed by
1/(1 ∓ s·readout/H) within 1 %) and the derivations of their tolerances are defined once, in
``lenssim/validation/registry/rolling_shutter.py``, and run both here and by ``lenssim validate``;
these tests assert that every record passed and print what was measured (``pytest -s``). What
meta.json and the EXR record is not an analytic-vs-render check and stays here.
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.rolling_shutter import (
    ROW_TOLERANCE_PX,
    SLOPE_TOLERANCE,
    STRETCH_TOLERANCE,
)


def test_rolling_shutter_slants_a_panned_bar_row_by_row(render_scene):
    result = run_check("rolling_shutter.pan", render_scene)
    assert [r.tolerance for r in result.records] == [ROW_TOLERANCE_PX, SLOPE_TOLERANCE]
    assert_passed(result)


def test_global_shutter_with_the_same_readout_does_not_slant(render_scene):
    result = run_check("rolling_shutter.global-pan", render_scene)
    assert [r.tolerance for r in result.records] == [ROW_TOLERANCE_PX] * 2
    assert_passed(result)


def test_propeller_blade_angle_grows_by_omega_readout_over_h_per_row(render_scene):
    result = run_check("rolling_shutter.propeller", render_scene)
    assert result.records[0].tolerance == SLOPE_TOLERANCE
    assert_passed(result)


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
    result = run_check("rolling_shutter.stretch", render_scene)
    assert [r.tolerance for r in result.records] == [STRETCH_TOLERANCE] * 2
    assert_passed(result)
