"""Progress: plain lines with an ETA when the stream is not a terminal; the renderer calls the
callback after every pass; -q shows nothing."""

from __future__ import annotations

import io

from lenssim.progress import Progress


def test_plain_lines_count_and_estimate_time_left():
    out = io.StringIO()
    p = Progress(3, "checks", stream=out)
    for name in ("a", "b", "c"):
        p.update(name)
    p.close()
    lines = out.getvalue().splitlines()
    assert [line.split(",")[0] for line in lines] == ["checks 1/3: a", "checks 2/3: b", "checks 3/3: c"]
    assert all("elapsed, ETA" in line for line in lines)


def test_quiet_progress_prints_nothing():
    out = io.StringIO()
    p = Progress(2, "passes", enabled=False, stream=out)
    p.update()
    p.write("x")
    p.close()
    assert out.getvalue() == ""


def test_render_reports_every_pass(render_scene):
    calls = []
    scene = {
        "render": {"spp": 6, "seed": 0, "integrator": "direct", "max_samples_per_pass": 8 * 8 * 2},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 1.0, "resolution": [8, 8]},
            "focal_length_mm": 10,
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }
    res = render_scene(scene, progress=lambda done, total: calls.append((done, total)))
    assert res.passes == [2, 2, 2]
    assert calls == [(1, 3), (2, 3), (3, 3)]
