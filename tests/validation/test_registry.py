"""The validation registry and ``lenssim validate``: one definition of each check, two ways to run it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lenssim import cli
from lenssim.optics import analytic
from lenssim.validation import registry, report

ROOT = Path(__file__).resolve().parents[2]
FAST = "depth_of_field[1.5]"  # one 200×40 render, a fraction of a second


def test_registry_lists_named_documented_checks():
    checks = registry.discover()
    assert len(checks) >= 20
    for name, check in checks.items():
        assert check.name == name
        for field in ("area", "quantity", "formula", "source", "tolerance"):
            assert getattr(check, field).strip(), f"{name}: empty {field}"
        assert (ROOT / check.test).is_file(), f"{name}: its test {check.test} does not exist"
    with pytest.raises(ValueError, match="registered twice"):
        registry.add(checks[FAST])


def test_every_physics_test_file_is_in_the_registry_or_listed_as_not_yet():
    checks = registry.discover()
    migrated = {c.test for c in checks.values()}
    listed = set(registry.NOT_YET_MIGRATED)
    assert not migrated & listed
    for path in (ROOT / "tests" / "physics").glob("test_*.py"):
        rel = path.relative_to(ROOT).as_posix()
        assert rel in migrated | listed, f"{rel} is neither in the registry nor listed as not yet migrated"


def test_compare_kinds():
    assert registry.compare("x", 1.02, analytic=1.0, tolerance=0.01).passed is False
    assert registry.compare("x", 0.4, analytic=0.5, tolerance=0.2, kind="abs").passed is True
    assert registry.compare("x", 3.0, tolerance=2.0, kind="above").passed is True
    assert registry.compare("x", float("nan"), tolerance=2.0, kind="below").passed is False
    with pytest.raises(ValueError):
        registry.compare("x", 1.0, tolerance=1.0, kind="approx")


def _validate(tmp_path, *extra):
    return cli.main(["validate", "--quick", "-q", "--only", FAST, "-o", str(tmp_path / "v"), *extra])


def test_validate_quick_one_check_writes_the_report(tmp_path, variant):
    assert _validate(tmp_path, "--variant", variant) == 0
    out = tmp_path / "v"
    assert sorted(p.name for p in out.iterdir()) == [".lenssim", "report.html", "report.json", "report.md"]
    data = json.loads((out / "report.json").read_text())
    assert data["passed"] and data["quick"] and [c["name"] for c in data["checks"]] == [FAST]
    rec = data["checks"][0]["records"][0]
    assert rec["passed"] and rec["analytic"] == pytest.approx(10.6838, abs=1e-3)
    assert "not yet in the registry" in (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    assert "data:image/png;base64," in page and "<script" not in page and 'src="http' not in page


def test_validate_exits_1_when_a_check_fails(tmp_path, variant, monkeypatch):
    true_coc = analytic.circle_of_confusion_mm
    monkeypatch.setattr(analytic, "circle_of_confusion_mm", lambda *a: 1.1 * true_coc(*a))  # 10 % wrong
    assert _validate(tmp_path, "--variant", variant) == 1
    data = json.loads((tmp_path / "v" / "report.json").read_text())
    assert not data["passed"] and data["n_failed"] == 1
    assert "**FAIL**" in (tmp_path / "v" / "report.md").read_text()


def test_validate_unknown_check_is_one_line_exit_2(tmp_path, capsys):
    code = cli.main(["validate", "--only", "no-such-check", "-o", str(tmp_path / "v")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "no-such-check" in err
    assert not (tmp_path / "v").exists()


def test_select_by_prefix():
    assert report.select(["exposure.centre"]) == [
        "exposure.centre[f/1.4]",
        "exposure.centre[f/2.8]",
        "exposure.centre[f/8]",
    ]


def test_quick_skips_full_run_only_checks_unless_named(monkeypatch):
    ran = []
    monkeypatch.setattr(registry, "run_check", lambda name, *a, **k: ran.append(name))
    full_only = [n for n, c in registry.discover().items() if c.full_only]
    assert full_only, "the expensive checks are marked full-run-only"
    report.run_checks(None, quick=True)
    assert not set(full_only) & set(ran) and len(ran) == len(registry.CHECKS) - len(full_only)
    ran.clear()
    report.run_checks(None, quick=True, only=[full_only[0]])
    assert ran == [full_only[0]]


def _readme_tool():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "update_readme_validation", ROOT / "tools" / "update_readme_validation.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_tables_have_one_section_per_area_and_name_what_a_quick_run_left_out(tmp_path):
    """tools/update_readme_validation.py: one table per area of the report (new areas included),
    a failing check shows as FAIL, and the full-run-only checks a quick run skipped are named."""
    tool = _readme_tool()
    rec = registry.compare("x", 1.001, analytic=1.0, tolerance=0.01).to_dict()
    checks = [
        {
            "name": n,
            "area": a,
            "quantity": "q",
            "formula": "f",
            "tolerance": "t",
            "test": "tests/x.py",
            "passed": ok,
            "error": None,
            "records": [dict(rec, passed=ok)],
        }
        for n, a, ok in (("a[1]", "Lens distortion", True), ("b", "Calibration", False))
    ]
    data = {
        "quick": True,
        "passed": False,
        "n_checks": 2,
        "n_failed": 1,
        "seconds": 3.0,
        "variant": "v",
        "date_utc": "d",
        "checks": checks,
        "skipped": {"c[full]": "full run only: slow"},
        "not_in_registry": {"tests/y.py": "a check"},
    }
    text = tool.tables(data)
    assert "**Lens distortion**" in text and "**Calibration**" in text
    assert "| **FAIL** | `b` (`x.py`) |" in text and "`a[1]` (`x.py`)" in text
    assert "full run only" in text and "`c[full]`" in text and "(`tests/y.py`)" in text
    readme = tmp_path / "README.md"
    readme.write_text("top\n<!-- validation:begin -->\nold\n<!-- validation:end -->\nbottom\n")
    report_json = tmp_path / "report.json"
    report_json.write_text(json.dumps(data))
    assert tool.main([str(report_json), "--readme", str(readme)]) == 0
    new = readme.read_text()
    assert new.startswith("top\n<!-- validation:begin -->\n") and new.endswith(
        "<!-- validation:end -->\nbottom\n"
    )
    assert "old" not in new and "**Calibration**" in new
    readme.write_text("no markers\n")
    assert tool.main([str(report_json), "--readme", str(readme)]) == 2
    assert readme.read_text() == "no markers\n"


def test_the_registry_covers_every_migrated_area():
    """The checks issue 11 moved out of their tests are registered under their tests' names."""
    tests = {c.test for c in registry.discover().values()}
    for name in (
        "distortion",
        "fisheye",
        "parallel_projection",
        "motion_blur",
        "rolling_shutter",
        "reciprocity",
        "xml_equivalence",
        "vanishing_points",
        "homography",
        "pinhole_diffraction",
    ):
        assert f"tests/physics/test_{name}.py" in tests, name
    assert "tests/test_calibration.py" in tests


def test_validate_output_file_names_the_report_files_and_blank_only_is_refused(tmp_path, capsys):
    """Attack 3 finding 13: ``-o FILE`` names the report's files (not a render's); an empty or
    blank ``--only`` (a prefix of every check) is refused, as is one that matches nothing, each
    with one line and exit 2, before any check runs or anything is written."""
    afile = tmp_path / "afile"
    afile.write_bytes(b"mine")
    assert cli.main(["validate", "--quick", "--only", FAST, "-o", str(afile)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expected a folder for report.md, report.html and report.json" in err[0], err
    assert afile.read_bytes() == b"mine"
    for pattern, expected in (("", "empty pattern"), ("  ", "empty pattern"), ("exposure.centrx", "did you")):
        for only in (["--only", pattern], ["--only", FAST, "--only", pattern]):
            code = cli.main(["validate", "--quick", *only, "-o", str(tmp_path / "v")])
            err = capsys.readouterr().err.strip().splitlines()
            assert code == 2 and len(err) == 1 and expected in err[0], (pattern, err)
    assert "exposure.centre" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_validate_exits_1_when_no_check_ran(tmp_path, variant, monkeypatch, capsys):
    """Attack 4 finding 6: with rayoptics made unimportable (``sys.modules['rayoptics'] = None``)
    every ``lens_system.first-order[...]`` check is "not run", so nothing was validated: exit 1,
    and the summary line (on stderr, printed under -q too) says so. Some checks run and passing
    with others not run still exits 0 (tests/physics/test_lens_system.py,
    test_validate_without_rayoptics_reports_not_run_and_exits_0)."""
    import sys

    from lenssim.validation.oracles import RAYOPTICS_MISSING

    monkeypatch.setitem(sys.modules, "rayoptics", None)
    names = report.select(["lens_system.first-order"])
    out = tmp_path / "v"
    code = cli.main(
        [
            "validate",
            "--quick",
            "-q",
            "--variant",
            variant,
            "--only",
            "lens_system.first-order",
            "-o",
            str(out),
        ]
    )
    captured = capsys.readouterr()
    print(captured.err)
    data = json.loads((out / "report.json").read_text())
    n = len(names)
    assert n >= 2 and code == 1
    assert not data["passed"] and data["n_failed"] == 0 and data["n_not_run"] == data["n_checks"] == n
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and not captured.out
    assert f"validation: {n} checks, none ran, nothing was validated; {n} of {n} checks NOT RUN: " in lines[0]
    assert RAYOPTICS_MISSING in lines[0]
    assert "nothing was validated" in (out / "report.md").read_text()
