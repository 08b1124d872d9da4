"""meta.json records the spp asked for and the samples taken (attack3 #11): Mitsuba's samplers
round ``sample_count`` (ldsampler to a power of 4, orthogonal to a prime's square); a request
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
    """ldsampler rounds 3 to 4 (the next power of 4); independent takes 3; the sampler itself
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
    spp_line = 1 + scene.read_text().splitlines().index("  spp: 16777000")
    assert err.count("\n") == 1
    assert err.startswith(f"{scene}:{spp_line}: render.spp: got 16777000; the orthogonal")
    assert "16777216" in err and not out.exists()


def test_a_refused_spp_from_set_is_one_line_at_the_set_without_a_mitsuba_warning(tmp_path, capsys, variant):
    """Without -q too: the sampler probe that finds the rounding is silenced (attack4 #1), and the
    error is located at the ``--set`` that gave render.spp."""
    from lenssim.cli import main
    from lenssim.rendering import renderer

    renderer._seen_lines.clear()
    out = tmp_path / "out"
    args = ["--set", "render.sampler=orthogonal", "--set", "render.spp=16777000"]
    assert main(["render", str(_scene(tmp_path, variant)), "-o", str(out), *args]) == 2
    err = capsys.readouterr().err
    print(err.strip())
    assert err.count("\n") == 1 and "WARN" not in err
    assert err.startswith(f"{tmp_path / 's.yaml'}:--set render.spp=16777000: render.spp: got 16777000;")


def _check_plan(sampler, spp, width, height, max_samples):
    """``plan_passes`` for a rounding sampler: every pass a count the sampler keeps
    (``sample_count()`` unchanged), within the per-pass limit, the total being ``spp`` rounded
    once (``sample_count(spp)``)."""
    from lenssim.rendering import renderer

    passes = renderer.plan_passes(width, height, spp, max_samples, sampler)
    total = renderer.rendered_spp(sampler, [spp])
    print(
        f"{sampler} spp {spp}, {max_samples} samples/pass at {width}x{height}: {len(passes)} passes "
        f"{passes[:3]}...{passes[-2:]}, sum {sum(passes)}, sample_count(spp) {total}"
    )
    assert sum(passes) == total == renderer.rendered_spp(sampler, passes)
    assert all(renderer.rendered_spp(sampler, [p]) == p for p in set(passes))
    assert max(passes) * width * height <= max_samples
    return passes


def test_passes_of_a_rounding_sampler_take_the_rounded_spp_and_stay_within_the_limit(variant):
    """attack4 #2: ldsampler spp 10 at 5 spp per pass was [5, 5], each rounded to 16 (32 taken,
    each pass over the limit); now it is 16 taken as [4, 4, 4, 4]. Mitsuba 3.9 keeps 4^k
    (ldsampler), k² (stratified), ⌊√n⌋·⌈n/⌊√n⌋⌉ (multijitter), p² for a prime p (orthogonal)."""
    from lenssim.rendering import renderer

    renderer.set_variant(variant)
    assert _check_plan("ldsampler", 10, 16, 12, 5 * 192) == [4, 4, 4, 4]
    for sampler in ("stratified", "multijitter", "orthogonal"):
        _check_plan(sampler, 1000, 16, 12, 100 * 192)
    # 64x48 at the default 2**28 samples per pass: 6 000 000 rounds to 4**12 = 2**24 (not refused)
    assert _check_plan("ldsampler", 6000000, 64, 48, 2**28) == [4**8] * 256
    assert renderer.plan_passes(16, 12, 10, 5 * 192) == [5, 5]  # independent: unchanged


def test_meta_json_passes_are_the_samples_taken(tmp_path, variant):
    """A multi-pass ldsampler render: meta.json's passes sum to spp_rendered, each within
    render.max_samples_per_pass."""
    from lenssim.cli import main

    out = tmp_path / "out"
    scene = _scene(tmp_path, variant, sampler="ldsampler", spp=10, max_samples_per_pass=5 * 192)
    assert main(["render", str(scene), "-q", "-o", str(out)]) == 0
    meta = json.loads((out / "meta.json").read_text())
    print(f"spp {meta['spp']}, spp_rendered {meta['spp_rendered']}, passes {meta['passes']}")
    assert (meta["spp"], meta["spp_rendered"], meta["passes"]) == (10, 16, [4, 4, 4, 4])
    assert max(meta["passes"]) * 16 * 12 <= 5 * 192


def test_a_spp_no_kept_split_fits_is_refused_in_one_line(tmp_path, capsys, variant):
    """orthogonal rounds 10 to 25; the counts it keeps are 4, 9, 25, ...: 25 is no sum of 4s, so
    at 5 spp per pass there is no honest split."""
    from lenssim.cli import main

    out = tmp_path / "out"
    scene = _scene(tmp_path, variant, sampler="orthogonal", spp=10, max_samples_per_pass=5 * 192)
    assert main(["render", str(scene), "-q", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    print(err.strip())
    spp_line = 1 + scene.read_text().splitlines().index("  spp: 10")
    assert err.count("\n") == 1 and err.startswith(f"{scene}:{spp_line}: render.spp: got 10; the orthogonal")
    assert "25" in err and not out.exists()
