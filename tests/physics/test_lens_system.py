"""Renders through a real lens (camera model lens_system) against exact ray traces and rayoptics.

docs/physics.md, "Real lens systems"; issue 9 §3. Every check (its formula or oracle, its
tolerance and the noise derivation behind it) is defined once, in
``lenssim/validation/registry/lens_system.py``, and run both here and by ``lenssim validate``;
these tests assert that every record it returns passed and print what it measured
(``pytest -s``), with the seconds each check took.

- first-order data of every shipped lens and of rayoptics' own Zemax file vs rayoptics (0.05 %);
- far-point centroids of the Double Gauss vs the exact spot diagram (0.1 px);
- distortion of the wide-angle lens vs rayoptics' real chief ray (0.05 percentage points);
- spherical aberration of the plano-convex singlet both ways round, per RGB channel: paraxial −
  marginal-zone best focus found on renders vs the traced zones (2 %), convex side first the
  smaller rendered shift (< 0.5 of flat first); third-order term vs rayoptics' S_I (10 %);
- longitudinal colour: F, d, C best focus on spectral renders, singlet vs paraxial (2 %), the
  achromat's F and C at a common focus; lateral colour of the Double Gauss (0.15 px);
- relative illumination of the Double Gauss vs rayoptics' real-ray pupil data (2 %);
- cat's-eye bokeh at full aperture, gone stopped down; a thin weak lens vs the thin_lens camera.
"""

from __future__ import annotations

import time

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.lens_system import CENTROID_FIELDS, SA_ORIENTATIONS, SHIPPED_LENSES


def _run(name: str, render_scene) -> None:
    t0 = time.perf_counter()
    result = run_check(name, render_scene)
    print(f"{name}: {time.perf_counter() - t0:.1f} s")
    assert_passed(result)


@pytest.mark.parametrize("lens", [*SHIPPED_LENSES, "outside-zmx"])
def test_first_order_data_matches_rayoptics(render_scene, lens):
    _run(f"lens_system.first-order[{lens}]", render_scene)


@pytest.mark.parametrize("field", list(CENTROID_FIELDS))
def test_far_point_centroids_match_the_traced_spot_diagram(render_scene, field):
    _run(f"lens_system.centroid[{field}]", render_scene)


def test_wide_angle_distortion_matches_rayoptics_chief_ray(render_scene):
    _run("lens_system.distortion", render_scene)


def test_spherical_aberration_marginal_vs_paraxial_focus_on_renders(render_scene):
    """Both orientations, all three channels; convex side first the smaller rendered shift."""
    _run("lens_system.spherical", render_scene)


@pytest.mark.parametrize("orientation", list(SA_ORIENTATIONS))
def test_third_order_spherical_aberration_matches_rayoptics_seidel_sum(render_scene, orientation):
    _run(f"lens_system.seidel[{orientation}]", render_scene)


def test_longitudinal_colour_singlet_and_achromat_best_focus_on_renders(render_scene):
    _run("lens_system.longitudinal-colour", render_scene)


def test_lateral_colour_of_the_double_gauss_matches_the_trace(render_scene):
    _run("lens_system.lateral-colour", render_scene)


def test_double_gauss_relative_illumination_matches_rayoptics(render_scene):
    _run("lens_system.relative-illumination", render_scene)


def test_cats_eye_bokeh_at_full_aperture_vanishes_stopped_down(render_scene):
    _run("lens_system.cats-eye", render_scene)


def test_thin_weak_lens_reproduces_the_thin_lens_camera(render_scene):
    _run("lens_system.thin-lens", render_scene)


def test_every_lens_check_is_run_here():
    """The registry's lens_system checks and the tests above are the same list."""
    from lenssim.validation.registry import discover

    names = {n for n in discover() if n.startswith("lens_system.")}
    expected = (
        {f"lens_system.first-order[{x}]" for x in (*SHIPPED_LENSES, "outside-zmx")}
        | {f"lens_system.centroid[{f}]" for f in CENTROID_FIELDS}
        | {f"lens_system.seidel[{o}]" for o in SA_ORIENTATIONS}
        | {
            "lens_system.spherical",
            "lens_system.distortion",
            "lens_system.longitudinal-colour",
            "lens_system.lateral-colour",
            "lens_system.relative-illumination",
            "lens_system.cats-eye",
            "lens_system.thin-lens",
        }
    )
    assert names == expected


#: The checks that need rayoptics (the ``test`` extra); without it they report "not run".
RAYOPTICS_CHECKS = (
    *(f"lens_system.first-order[{x}]" for x in (*SHIPPED_LENSES, "outside-zmx")),
    *(f"lens_system.seidel[{o}]" for o in SA_ORIENTATIONS),
    "lens_system.distortion",
    "lens_system.relative-illumination",
)


def test_validate_without_rayoptics_reports_not_run_and_exits_0(tmp_path, variant, monkeypatch, capsys):
    """rayoptics made unimportable (``sys.modules['rayoptics'] = None``): the 11 checks that need it
    are listed as not run (why, and how to install it) in report.json/md/html and in the summary
    line, none counts as failed; the one other check runs and passes, so the exit status is 0. A
    test asserting such a check still fails (a test never passes without its oracle)."""
    import json
    import sys

    from lenssim import cli
    from lenssim.validation.oracles import RAYOPTICS_MISSING

    monkeypatch.setitem(sys.modules, "rayoptics", None)
    out = tmp_path / "v"
    argv = ["validate", "-q", "--variant", variant, "-o", str(out), "--only", "depth_of_field[1.5]"]
    for name in RAYOPTICS_CHECKS:
        argv += ["--only", name]
    code = cli.main(argv)
    summary = capsys.readouterr().out
    print(summary)
    data = json.loads((out / "report.json").read_text())
    n = len(RAYOPTICS_CHECKS)
    assert code == 0
    assert data["passed"] and data["n_failed"] == 0 and data["n_not_run"] == n and data["n_checks"] == n + 1
    assert data["not_run"] == dict.fromkeys(RAYOPTICS_CHECKS, RAYOPTICS_MISSING)
    states = {c["name"]: (c["passed"], c["not_run"]) for c in data["checks"]}
    assert states.pop("depth_of_field[1.5]") == (True, None)
    assert set(states.values()) == {(False, RAYOPTICS_MISSING)}
    expected = f"{n} of {n + 1} checks NOT RUN: {RAYOPTICS_MISSING}"
    assert expected in summary and "all 1 that ran passed" in summary
    md = (out / "report.md").read_text()
    assert expected in md and md.count("| not run |") == n and "**FAIL**" not in md
    page = (out / "report.html").read_text()
    assert page.count('class="notrun">not run<') == n
    result = run_check("lens_system.seidel[convex-first]", None)
    assert result.not_run == RAYOPTICS_MISSING and not result.passed and not result.failed
    with pytest.raises(AssertionError, match="not run: needs rayoptics"):
        assert_passed(result)


def test_the_rayoptics_oracle_imports_no_qt():
    """Using the oracle (model, first-order data, Seidel sums, chief ray, beam area, its .zmx
    reader) and importing the lens checks loads no PySide6 (``make setup`` installs rayoptics
    with --no-deps, without its GUI's dependencies): checked in a fresh interpreter."""
    import subprocess
    import sys

    code = (
        "import sys, pathlib, rayoptics\n"
        "import lenssim.validation.registry.lens_system\n"
        "from lenssim.optics.prescription import load_lens\n"
        "from lenssim.validation.oracles import load_rayoptics\n"
        "ro = load_rayoptics()\n"
        "lens = load_lens('double_gauss_50mm')\n"
        "o = ro.build_model(lens)\n"
        "o.first_order(); o.seidel(); o.chief_ray_image_height_mm(10.0)\n"
        "o.set_clear_apertures(lens); o.transmitted_beam_area_mm2(5.0, 8)\n"
        "ro.open_file_model(pathlib.Path(rayoptics.__file__).parent / 'zemax' / 'tests' / "
        "'US00583336-2-scaled.zmx').first_order()\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('PySide6', 'qtconsole', 'qtpy')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    print(f"Qt modules imported by the oracle: {out.stdout.strip()}")
    assert out.stdout.strip().splitlines()[-1] == "[]"
