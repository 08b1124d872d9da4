"""Mitsuba's own log goes through lenssim (attack3 #12): one plain line per message on stderr (no
ANSI colours, no date), nothing with ``-q``; errors stay errors (raised, not printed)."""

from __future__ import annotations

import pytest
import yaml

SCENE = {
    "render": {"spp": 3, "sampler": "ldsampler"},
    "camera": {"model": "pinhole", "focal_length_mm": 36, "sensor": {"width_mm": 36, "resolution": [16, 12]}},
    "objects": [{"type": "rectangle", "center": [0, 0, 2.0], "size": [20, 20], "normal": [0, 0, -1]}],
    "lights": [{"type": "constant", "radiance": 1.0}],
}


def test_mitsuba_warnings_are_one_plain_line_and_nothing_with_q(tmp_path, capsys, variant):
    from lenssim.cli import main
    from lenssim.rendering import renderer

    renderer._seen_lines.clear()
    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump({**SCENE, "render": {**SCENE["render"], "variant": variant}}))
    assert main(["render", str(scene), "-q", "-o", str(tmp_path / "q")]) == 0
    quiet = capsys.readouterr()
    assert main(["render", str(scene), "-o", str(tmp_path / "loud")]) == 0
    loud = capsys.readouterr()
    with capsys.disabled():
        print(f"-q stderr {quiet.err!r}; without -q stderr {loud.err!r}")
    assert quiet.err == "" and quiet.out == ""
    lines = loud.err.splitlines()
    assert lines == [
        "lenssim: mitsuba: WARN [LowDiscrepancySampler] "
        "Sample count should be square and power of two, rounding to 4"
    ]
    assert "\x1b" not in loud.err


def test_mitsuba_errors_are_still_raised(variant):
    import mitsuba as mi

    from lenssim.rendering import renderer

    renderer.set_variant(variant)
    with pytest.raises(Exception, match="nonexistent_plugin"):
        mi.load_dict({"type": "nonexistent_plugin"})
