"""meta.json records the spp asked for and the samples taken (attack3 #11): Mitsuba's samplers
round ``sample_count`` (ldsampler to a power of two, orthogonal to a prime's square); a request
whose rounded count exceeds 2²⁴ is refused before rendering."""

from __future__ import annotations

import json

import yaml

SCENE = {
    "render": {"spp": 3},
    "camera": {"model": "pinhole", "focal_length_mm": 36, "sensor": {"width_mm": 36, "resolution": [16, 12]}},
    "objects": [{"type": "rectangle", "center": [0, 0, 2.0], "size": [20, 20], "normal": [0, 0, -1]}],
    "lights": [{"type": "constant", "radiance": 1.0}],
}


def _scene(tmp_path, variant, **render):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**SCENE, "render": {**SCENE["render"], "variant": variant, **render}}))
    return path


def test_meta_json_records_the_requested_and_the_rendered_spp(tmp_path, variant):
    """ldsampler rounds 3 to 4 (the next power of two); independent takes 3; the sampler itself
    says so after loading (``sample_count()``)."""
    from lenssim.cli import main
    from lenssim.rendering import renderer

    renderer.set_variant(variant)
    assert renderer.rendered_spp("ldsampler", [3]) == 4
    assert renderer.rendered_spp("independent", [3, 3]) == 6
    for sampler, expected in (("ldsampler", 4), ("independent", 3)):
        out = tmp_path / sampler
        assert main(["render", str(_scene(tmp_path, variant, sampler=sampler)), "-q", "-o", str(out)]) == 0
        meta = json.loads((out / "meta.json").read_text())
        print(f"{sampler}: spp {meta['spp']}, spp_rendered {meta['spp_rendered']}, passes {meta['passes']}")
        assert (meta["spp"], meta["spp_rendered"]) == (3, expected)


def test_a_spp_rounded_above_two_to_the_24_is_refused_in_one_line(tmp_path, capsys, variant):
    """orthogonal rounds 16 777 000 (≤ 2²⁴) per pass to a prime's square: above 2²⁴ in all."""
    from lenssim.cli import main

    out = tmp_path / "out"
    scene = _scene(tmp_path, variant, sampler="orthogonal", spp=16777000)
    assert main(["render", str(scene), "-q", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    print(err.strip())
    assert err.count("\n") == 1 and err.startswith(f"{scene}:1: render.spp: got 16777000; the orthogonal")
    assert "16777216" in err and not out.exists()
