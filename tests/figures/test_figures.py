"""Lecture figures (``lenssim figure``): every available one builds, is deterministic, carries
its command; unavailable ones say why; a bad name gets one line and exit status 2.

The builds use the ``test`` quality (48 px wide renders, 4 spp) so the whole file stays near
20 s on 2 cores; what is checked is the figure machinery, not the physics (tests/physics does
that with the same analytic functions and measurements).
"""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from lenssim import figures  # noqa: E402
from lenssim.cli import main  # noqa: E402
from lenssim.figures._base import QUALITIES, preview_overrides  # noqa: E402


@pytest.fixture(scope="module")
def built():
    """Every available figure made once at test quality, as (record, PNG bytes)."""
    out = {}
    for name in figures.available():
        fig = figures.make(name, quality="test")
        out[name] = (fig.lenssim_record, figures.figure_bytes(fig, "png"))
        plt.close(fig)
    return out


def test_every_available_figure_builds_with_its_command_and_scenes(built):
    from PIL import Image

    assert len(built) >= 10
    for name, (record, png) in built.items():
        text = Image.open(io.BytesIO(png)).text
        print(f"{name}: {record['seconds']:.2f} s, {len(record['renders'])} renders, {len(png)} bytes")
        assert text["lenssim:command"].startswith(f"lenssim figure {name} ")
        assert record["command"] == text["lenssim:command"]
        for r in record["renders"]:  # a floor of 160-320 px where a measurement needs it
            assert r["scene"]["camera"]["sensor"]["resolution"][0] <= max(QUALITIES["test"].max_width_px, 320)


def test_same_figure_twice_gives_the_same_bytes_in_every_format(built, tmp_path):
    name = "natural-vignetting"
    again = figures.make(name, quality="test")
    try:
        assert figures.figure_bytes(again, "png") == built[name][1]
        for fmt in ("pdf", "svg"):
            assert figures.figure_bytes(again, fmt) == figures.figure_bytes(again, fmt)
        path, sidecar = figures.save(again, tmp_path / "a.svg")
        first = path.read_bytes(), sidecar.read_bytes()
        figures.save(again, tmp_path / "a.svg")
        assert (path.read_bytes(), sidecar.read_bytes()) == first
    finally:
        plt.close(again)
    meta = json.loads(sidecar.read_text())
    assert meta["figure"] == name and meta["renders"][0]["scene"]["camera"]["model"] == "thin_lens"


def test_preview_scale_keeps_sensor_size_field_of_view_and_focal_length():
    """Draft renders lower the resolution only: width_mm fixed, so fov and pitch·f_px fixed."""
    import lenssim
    from lenssim.figures._base import SCENES

    for scene in ("pinhole_projection.yaml", "depth_of_field.yaml"):
        full = lenssim.load_scene(SCENES / scene)
        small = lenssim.load_scene(SCENES / scene, overrides=preview_overrides(full, 160))
        g, s = full.geometry(), small.geometry()
        ratio = g.resolution[0] / s.resolution[0]
        print(f"{scene}: {g.resolution} → {s.resolution}, fov {g.fov_deg} → {s.fov_deg}")
        assert s.resolution[0] == 160
        assert s.sensor_size_mm[0] == pytest.approx(g.sensor_size_mm[0])
        assert s.pixel_pitch_mm[0] == pytest.approx(g.pixel_pitch_mm[0] * ratio)
        assert s.K[0, 0] * s.pixel_pitch_mm[0] == pytest.approx(g.K[0, 0] * g.pixel_pitch_mm[0])
        # the principal point keeps its place on the sensor (in mm from the top-left corner)
        mm_from_corner = (g.K[0, 2] + 0.5) * g.pixel_pitch_mm[0]
        assert (s.K[0, 2] + 0.5) * s.pixel_pitch_mm[0] == pytest.approx(mm_from_corner)


def test_shared_exposure_is_one_scale_for_the_series():
    from lenssim.figures._base import Context

    bright, dim = np.full((4, 4, 3), 2.0), np.full((4, 4, 3), 0.5)
    ctx = Context(QUALITIES["test"], png_exposure="shared")
    assert ctx.exposures([bright, dim]) == [pytest.approx(0.5)] * 2
    ctx.png_exposure = "auto"
    assert ctx.exposures([bright, dim]) == [pytest.approx(0.5), pytest.approx(2.0)]
    ctx.png_exposure = "3"
    assert ctx.exposures([bright, dim]) == [3.0, 3.0]


def test_list_marks_unavailable_figures_with_their_reason(capsys):
    assert main(["figure", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    by_name = {line.split()[0]: line for line in lines}
    assert set(by_name) == set(figures.FIGURES)
    assert "[available]" in by_name["aperture-sweep"]
    assert "[available]" in by_name["depth-from-focus"]
    for name, spec in figures.FIGURES.items():
        assert (spec.func is None) == ("unavailable:" in by_name[name])


def test_bad_figure_name_exits_2_with_one_line_naming_the_nearest(capsys, tmp_path, monkeypatch):
    assert main(["figure", "aperture-swep", "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'aperture-sweep'" in err[0]
    # Every figure of the list exists now; an unavailable one is still refused.
    assert len(figures.FIGURES) > 0
    monkeypatch.setitem(
        figures.FIGURES, "not-built", figures.FigureSpec("not-built", "a stand-in", None, "a reason")
    )
    assert main(["figure", "not-built", "-o", str(tmp_path)]) == 2
    assert "unavailable" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_figure_command_writes_the_figure_and_its_sidecar(tmp_path, capsys):
    assert main(["figure", "depth-of-field-chart", "-o", str(tmp_path), "--quality", "test", "-q"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["depth-of-field-chart.json", "depth-of-field-chart.png"]


def test_figure_refuses_to_overwrite_files_lenssim_did_not_write(tmp_path, capsys):
    """Attack D1: a user's DIR/<name>.png or .json is never replaced; lenssim's own are."""
    name = "depth-of-field-chart"
    for files in ({"png": b"my own figure"}, {"json": b"mine"}, {"png": b"x", "json": b'{"figure": 1}'}):
        d = tmp_path / "-".join(files)
        d.mkdir()
        for ext, data in files.items():
            (d / f"{name}.{ext}").write_bytes(data)
        assert main(["figure", name, "-o", str(d), "--quality", "test", "-q"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "not written by lenssim" in err[0], err
        assert {p.name: p.read_bytes() for p in d.iterdir()} == {f"{name}.{e}": b for e, b in files.items()}
    # --all checks every target before making any figure
    d = tmp_path / "all"
    d.mkdir()
    (d / f"{figures.available()[-1]}.png").write_bytes(b"mine")
    assert main(["figure", "--all", "-o", str(d), "--quality", "test", "-q"]) == 2
    assert [p.name for p in d.iterdir()] == [f"{figures.available()[-1]}.png"]
    # lenssim's own output (sidecar carries its record) is replaced as before
    d = tmp_path / "ours"
    assert main(["figure", name, "-o", str(d), "--quality", "test", "-q"]) == 0
    assert main(["figure", name, "-o", str(d), "--quality", "test", "-q", "--format", "svg"]) == 0
    assert main(["figure", name, "-o", str(d), "--quality", "test", "-q"]) == 0
    assert sorted(p.name for p in d.iterdir()) == [f"{name}.json", f"{name}.png", f"{name}.svg"]


def test_list_with_all_or_a_name_is_refused(capsys):
    """Attack W9: --list --all (or --list NAME) is an invalid combination, like NAME --all."""
    for argv in (["figure", "--list", "--all"], ["figure", "--list", "aperture-sweep"]):
        assert main(argv) == 2
        err = capsys.readouterr()
        assert err.out == "" and err.err.strip() == "lenssim figure: give one NAME, --all or --list"


def _furnace_plane(sampler: str, spp: int) -> dict:
    """A Lambertian plane (ρ = 0.5) filling the view under uniform radiance L = 1, seen through
    a thin lens f/2 with ``radiometry: radiance``: every pixel's expected value is ρ·L (the
    furnace test: a Lambertian reflector under uniform incident radiance L reflects ρL)."""
    return {
        "name": "grain",
        "render": {"spp": spp, "seed": 1, "integrator": "direct", "sampler": sampler},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 36.0, "resolution": [256, 170]},  # a draft figure's render
            "focal_length_mm": 50.0,
            "f_number": 2.0,
            "focus_distance_m": 1.5,
            "radiometry": "radiance",
        },
        "objects": [
            {
                "type": "rectangle",
                "center": [0, 0, 2.0],
                "size": [4, 4],
                "normal": [0, 0, -1],
                "reflectance": 0.5,
            }
        ],
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


def test_low_discrepancy_samplers_reduce_grain_at_equal_spp_without_bias(render_scene):
    """render.sampler for figures: at 16 spp (a draft figure's) on a 256×170 render of a uniform
    region, the pixel variance of stratified, multijitter and ldsampler against independent, and
    every sampler's mean against the furnace value ρ·L = 0.5.

    Tolerances: the mean within 5 standard errors (σ/√N, N = 43 520 pixels, each pixel's samples
    independent of the next pixel's); a variance ratio below 1 by more than 5 of its standard
    deviations (≈ 2/√N for two independent variance estimates, 4.8 % here) counts as a reduction.
    """
    spp, rho_L = 16, 0.5
    var = {}
    for sampler in ("independent", "stratified", "multijitter", "ldsampler"):
        g = render_scene(_furnace_plane(sampler, spp)).image[..., 1].astype(float)
        n = g.size
        mean_err = abs(g.mean() - rho_L)
        var[sampler] = g.var()
        print(
            f"\n{sampler:12s} mean {g.mean():.5f} (ρL = {rho_L}, |Δ| = {mean_err:.1e}, 5σ = "
            f"{5 * g.std() / np.sqrt(n):.1e}), pixel std {g.std():.4f}, "
            f"variance / independent's {var[sampler] / var['independent']:.3f}"
        )
        assert mean_err <= 5 * g.std() / np.sqrt(n)
    margin = 5 * 2 / np.sqrt(n)
    for sampler in ("stratified", "multijitter", "ldsampler"):
        assert var[sampler] / var["independent"] < 1 - margin, sampler


def test_figure_output_that_cannot_be_a_folder_is_one_line_exit_2_before_rendering(
    tmp_path, capsys, monkeypatch
):
    """Attack 3 finding 8: ``-o`` a file, under a file, empty, a link loop or an unwritable place
    (``/proc``) is refused with one line and exit 2, for one figure and for --all, before anything
    renders (as ``render -o`` is); a folder of the user's files is still fine."""
    made = []
    monkeypatch.setattr(figures, "make", lambda *a, **k: made.append(a) or pytest.fail("rendered"))
    afile = tmp_path / "afile"
    afile.write_bytes(b"mine")
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    cases = {
        str(afile): "is a file; expected a folder for depth-of-field-chart.png",
        str(afile / "sub"): "is a file, not a folder",
        "": "empty path",
        str(loop): "does not resolve",
        "/proc/lenssim-figure-test": "cannot be written",
    }
    for out, expected in cases.items():
        for which in (["depth-of-field-chart"], ["--all"]):
            assert main(["figure", *which, "-o", out, "--quality", "test", "-q"]) == 2, (out, which)
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and err[0].startswith("lenssim figure: -o: "), err
            if which == ["--all"] and "depth-of-field-chart" in expected:
                expected = "is a file; expected a folder for the figures'"
            assert expected in err[0], err
    assert made == [] and afile.read_bytes() == b"mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "loop"]


def test_a_set_that_breaks_a_figures_scene_names_the_figure_and_the_set(tmp_path, capsys):
    """Attack 3 finding 9: a figure's scenes are built in code, so a --set that makes one invalid
    is reported as ``figure NAME: --set SPEC: key: message`` (not ``<dict>:1``), exit 2."""
    argv = ["figure", "depth-from-focus", "--quality", "test", "-o", str(tmp_path / "f"), "-q"]
    assert main([*argv, "--set", "render.spp=2", "--set", "camera.model=orthographic"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "figure depth-from-focus: --set camera.model=orthographic: camera.view_width_m: "
        "required key is missing for model orthographic"
    ], err
    assert main([*argv, "--set", "camera.sensor.resolution=[0,0]"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "figure depth-from-focus: --set camera.sensor.resolution=[0,0]: camera.sensor.resolution"
    ), err
    assert not (tmp_path / "f").exists()


def test_every_figure_refuses_a_resolution_too_small_to_measure_on(tmp_path, capsys):
    """Attack 3 finding 10: at 3×3 px a figure's measurement means nothing (pinhole-size wrote a
    JSON of NaN with exit 0). Every figure that renders refuses a resolution below its render at
    --quality test with one line naming the figure, the --set and the size it needs; one that
    only plots formulas (depth-of-field-chart) is made as usual."""
    spec = "camera.sensor.resolution=[3,3]"
    made = []
    for name in figures.available():
        try:
            fig = figures.make(name, quality="test", overrides=[spec])
        except figures.FigureSceneError as exc:
            text = str(exc)
            print(f"{name}: {text}")
            assert "\n" not in text and text.startswith(f"figure {name}: --set {spec}: "), text
            assert "needs at least" in text, text
            continue
        made.append(name)
        assert fig.lenssim_record["renders"] == [] and not figures._undefined(fig.lenssim_record["measured"])
        plt.close(fig)
    assert made == ["depth-of-field-chart"], made
    argv = ["figure", "pinhole-size", "--quality", "test", "-o", str(tmp_path / "p")]
    assert main([*argv, "--set", spec]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs at least 48×32 px" in err[0], err
    # its point-spread renders are compared with a square kernel: a non-square sensor is refused
    assert main([*argv, "--set", "camera.sensor.resolution=[64,48]"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs a square sensor" in err[0], err
    assert not (tmp_path / "p").exists()


def test_a_measurement_made_meaningless_by_a_set_is_refused_and_numpy_warnings_are_one_line(
    tmp_path, capsys, monkeypatch
):
    """Attack 3 finding 10: with the user's --set, a figure whose measurement fails (ValueError)
    or comes out NaN is refused (one line, exit 2, nothing written); numpy's RuntimeWarning is
    one line naming the figure. Without --set the default scenes are tested, so a failure there
    stays an error of lenssim's (not exit 2)."""

    def nan_figure(ctx):
        fig = plt.figure()
        ctx.measured["blur_um"] = {"a": float(np.float64(0.0) / np.float64(0.0))}  # RuntimeWarning
        return fig

    def failing_figure(ctx):
        raise ValueError("no bright region in the image")

    for name, func, expected in (
        ("nan-figure", nan_figure, "(measurement): undefined (NaN or none) under these settings: blur_um.a"),
        ("failing-figure", failing_figure, "(measurement): no bright region in the image; the figure"),
    ):
        monkeypatch.setitem(figures.FIGURES, name, figures.FigureSpec(name, "a stand-in", func))
        out = tmp_path / name
        assert main(["figure", name, "-o", str(out), "--set", "render.spp=2"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"figure {name}: --set render.spp=2: {expected}"), err
        assert not out.exists()
    with pytest.raises(ValueError, match="no bright region"):
        figures.make("failing-figure", quality="test")

    def warning_figure(ctx):
        ctx.measured["ratio"] = float(np.nanmax(np.array([1.0, np.float64(0.0) / np.float64(0.0)])))
        return plt.figure()

    spec = figures.FigureSpec("warning-figure", "a stand-in", warning_figure)
    monkeypatch.setitem(figures.FIGURES, "warning-figure", spec)
    with pytest.warns(UserWarning) as caught:
        argv = ["figure", "warning-figure", "-o", str(tmp_path / "w"), "-q", "--set", "render.spp=2"]
        assert main(argv) == 0
    text = [str(w.message) for w in caught]
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(text) == 1 and text[0].startswith("lenssim: figure warning-figure: invalid value"), text
    assert "\n" not in text[0] and "(at test_figures.py:" in text[0]


def test_a_set_of_a_key_the_figure_sets_itself_is_refused_and_one_it_honours_is_used(tmp_path, capsys):
    """Attack 4 finding 3: aperture-sweep with --set camera.f_number=1e9 rendered at f/2, 5.6 and
    16 with exit 0, and --quality test rendered at 4 spp whatever render.spp said, while the
    sidecar recorded the --set. A --set (or --unset) whose key the scene the figure renders does
    not have at the user's value is refused (one line, exit 2, nothing written); a --set the
    figure passes through is used, as the sidecar's resolved scenes show."""
    argv = ["figure", "aperture-sweep", "--quality", "test", "-q"]
    cases = (
        ("camera.f_number=1e9", "camera.f_number: set by the figure itself (it varies or fixes this key"),
        ("render.spp=7", "render.spp: set by the figure itself (--quality test renders at most 4 spp;"),
    )
    for spec, expected in cases:
        out = tmp_path / spec.partition("=")[0]
        assert main([*argv, "-o", str(out), "--set", spec]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        print(err)
        assert len(err) == 1 and err[0].startswith(f"figure aperture-sweep: --set {spec}: {expected}"), err
        assert not out.exists()
    with pytest.raises(figures.FigureSceneError, match=r"^figure aperture-sweep: --unset camera.f_number: "):
        figures.make("aperture-sweep", quality="test", overrides=["--unset camera.f_number"])
    # honoured: a light's radiance, an spp below the quality's, the test quality's own resolution
    honoured = ["lights[0].radiance=0.25", "render.spp=2", "camera.sensor.resolution=[48,32]"]
    fig = figures.make("aperture-sweep", quality="test", overrides=honoured)
    plt.close(fig)
    scenes = [r["scene"] for r in fig.lenssim_record["renders"]]
    assert len(scenes) == QUALITIES["test"].series, len(scenes)
    for s in scenes:
        assert s["lights"][0]["radiance"] == [0.25] * 3 and s["render"]["spp"] == 2, s
        assert list(s["camera"]["sensor"]["resolution"]) == [48, 32], s
    assert [s["camera"]["f_number"] for s in scenes] == [2.0, 5.6, 16.0]
