"""The validation report: run the registry's checks, write ``report.md``, ``report.html``, ``report.json``.

``lenssim validate`` calls :func:`run_checks` and :func:`write_report`. The JSON is the source of
the other two and of the README's validation table (``tools/update_readme_validation.py``); the
HTML is self-contained (its plots are embedded as base64 PNG, drawn with matplotlib's Agg
backend). Every number comes from a :class:`lenssim.validation.registry.Record`.
"""

from __future__ import annotations

import base64
import html as _html
import io
import math
import time
from pathlib import Path

from lenssim.validation import registry

REPORT_FILES = ("report.md", "report.html", "report.json")
FORMAT = 1


def default_variant(requested: str | None = None) -> str:
    """The variant the checks run in: ``requested``, else ``llvm_ad_rgb`` (what the tests use and
    the tolerances are sized for) when drjit's LLVM backend works, else the best available."""
    from lenssim.rendering.variant import configure_libllvm, llvm_backend_works, resolve_variant

    if requested is not None:
        return resolve_variant(requested)
    configure_libllvm()
    return "llvm_ad_rgb" if llvm_backend_works() else resolve_variant("auto")


def make_renderer(variant: str):
    """``render(data, *overrides, sensor=None)`` for the checks: lenssim's API in ``variant``
    (the same callable as the ``render_scene`` fixture of the tests)."""
    from lenssim.api import render as _render
    from lenssim.scene.loader import scene_from_data

    def render(data: dict, *overrides: str, sensor: dict | None = None, variant_override: str | None = None):
        loaded = scene_from_data(data, overrides=list(overrides))
        return _render(loaded, variant=variant_override or variant, sensor=sensor)

    return render


def run_checks(render, quick: bool = False, only=None, progress=None, on_result=None) -> list:
    """Run the registered checks (``only``: names or name prefixes) and return their results.

    ``progress`` (a :class:`lenssim.progress.Progress` or None) is advanced once per check;
    ``on_result(result)`` is called after each. An exception inside a check is a failed check
    with a one-line error, not an aborted run; a check whose optional dependency is missing
    (:class:`lenssim.validation.registry.NotRun`) is "not run", not failed.
    """
    names = select(only)
    results = []
    for name in names:
        if quick and registry.CHECKS[name].full_only and not only:
            if progress is not None:
                progress.update(f"{name} skipped (full run only)")
            continue
        result = registry.run_check(name, render, quick, catch=True)
        results.append(result)
        if progress is not None:
            state = "not run" if result.not_run else ("pass" if result.passed else "FAIL")
            progress.update(f"{name} {state}")
        if on_result is not None:
            on_result(result)
    return results


def select(only=None) -> list[str]:
    """Names of the checks to run: all, or those equal to or starting with one of ``only``.

    Raises ``KeyError`` (a one-line message) for an empty or blank pattern, which would be a
    prefix of every check, and for a pattern that matches nothing (with the nearest names).
    """
    import difflib

    names = list(registry.discover())
    if not only:
        return names
    chosen = []
    for pattern in only:
        if not pattern.strip():
            raise KeyError(
                f"--only {pattern!r}: an empty pattern; expected a check name or name prefix "
                "(lenssim validate --list names them; leave out --only to run every check)"
            )
        hit = [n for n in names if n == pattern or n.startswith(pattern)]
        if not hit:
            near = difflib.get_close_matches(pattern, names, n=3, cutoff=0.6)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise KeyError(
                f"--only {pattern}: no check has this name or name prefix{hint} "
                f"(lenssim validate --list names all {len(names)})"
            )
        chosen += [n for n in hit if n not in chosen]
    return chosen


def report_data(results, *, quick: bool, seconds: float, variant: str, versions: dict, command: str) -> dict:
    """The report as a JSON-ready dict (what ``report.json`` holds)."""
    checks = []
    for res in results:
        c = res.check
        checks.append(
            {
                "name": c.name,
                "area": c.area,
                "quantity": c.quantity,
                "formula": c.formula,
                "source": c.source,
                "tolerance": c.tolerance,
                "test": c.test,
                "quick_settings": c.quick,
                "seconds": res.seconds,
                "passed": res.passed,
                "error": res.error,
                "not_run": res.not_run,
                "lines": res.lines,
                "records": [r.to_dict() for r in res.records],
            }
        )
    n_not_run = sum(c["not_run"] is not None for c in checks)
    n_failed = sum(not c["passed"] and c["not_run"] is None for c in checks)
    return {
        "lenssim_validation": FORMAT,
        "quick": quick,
        # True when no check failed and at least one ran; the checks that did not run (a missing
        # optional dependency) are counted in n_not_run and listed under not_run, not as
        # failures. When none ran nothing was validated: not passed (``lenssim validate`` exits 1).
        "passed": n_failed == 0 and n_not_run < len(checks),
        "n_checks": len(checks),
        "n_failed": n_failed,
        "n_not_run": n_not_run,
        "not_run": {c["name"]: c["not_run"] for c in checks if c["not_run"] is not None},
        "seconds": seconds,
        "variant": variant,
        "versions": versions,
        "command": command,
        "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "checks": checks,
        "not_in_registry": dict(registry.NOT_YET_MIGRATED),
        "skipped": {
            name: check.quick
            for name, check in registry.CHECKS.items()
            if quick and check.full_only and name not in {c["name"] for c in checks}
        },
    }


# --- formatting -----------------------------------------------------------------------------------


def _num(x, unit: str = "") -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("−inf" if x < 0 else "nan")
    if x == 0:
        s = "0"
    elif abs(x) >= 1e5 or abs(x) < 1e-3:
        s = f"{x:.3e}"
    else:
        s = f"{x:.6g}"
    return f"{s} {unit}".strip()


def fmt_error(r: dict) -> str:
    kind, e = r["kind"], r["error"]
    if e is None:
        return "inf"
    if kind == "rel":
        return f"{100 * e:+.3f} %"
    if kind == "abs":
        return f"{e:+.3g} {r['unit']}".strip()
    return "—"


def fmt_tolerance(r: dict) -> str:
    kind, t, unit = r["kind"], r["tolerance"], r["unit"]
    if kind == "rel":
        return f"{100 * t:.3g} %"
    if kind == "abs":
        return f"± {_num(t, unit)}"
    return f"{'<' if kind == 'below' else '>'} {_num(t, unit)}"


def tolerance_used(r: dict) -> float:
    """How much of its tolerance a record uses (< 1 passes): |error|/tol, measured/bound, or
    bound/measured for a bound that must be exceeded."""
    kind, t, m = r["kind"], r["tolerance"], r["measured"]
    if r["error"] is None or m is None:
        return math.inf
    if kind in ("rel", "abs"):
        return abs(r["error"]) / t if t else math.inf
    if kind == "below":
        return m / t if t else math.inf
    return t / m if m else math.inf


def _areas(data: dict) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for c in data["checks"]:
        out.setdefault(c["area"], []).append(c)
    return out


def verdict(data: dict) -> str:
    """The report's one-line verdict: "all passed", "N of M checks FAILED", and how many did not
    run (a missing optional dependency), e.g. "all passed; 11 of 29 checks not run: needs
    rayoptics (pip install 'lenssim[test]')"."""
    n_not_run = data.get("n_not_run", 0)
    ran = data["n_checks"] - n_not_run
    if data["n_failed"]:
        out = f"{data['n_failed']} of {data['n_checks']} checks FAILED"
    elif ran == 0:
        out = "none ran, nothing was validated"
    else:
        out = "all passed" if not n_not_run else f"all {ran} that ran passed"
    if n_not_run:
        why = sorted(set(data["not_run"].values()))
        out += f"; {n_not_run} of {data['n_checks']} checks NOT RUN: {'; '.join(why)}"
    return out


def _md_cell(s) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def markdown(data: dict) -> str:
    """``report.md``: one table per area, then what is not yet in the registry."""
    lines = [
        "# lenssim validation report",
        "",
        f"{'Quick' if data['quick'] else 'Full'} run, {data['n_checks']} checks: **{verdict(data)}** "
        f"in {data['seconds']:.1f} s ({data['variant']}, {data['date_utc']}).",
        "",
        f"Command: `{data['command']}`. Each check is defined once in `lenssim/validation/registry/` and "
        "asserted by the test named with it. Every row is one comparison the check makes: the headline "
        "measurement first, then the noise bound that makes a pass meaningful and the counter-checks "
        "(a bound that must be *exceeded* shows that the check can fail).",
        "",
    ]
    for area, checks in _areas(data).items():
        lines += [
            f"## {area}",
            "",
            "| check | quantity | formula / oracle | source | analytic | measured | error | tolerance "
            "| pass | s |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for c in checks:
            if c.get("not_run"):
                lines.append(
                    f"| `{c['name']}` | {_md_cell(c['quantity'])} | {_md_cell(c['formula'])} | "
                    f"{_md_cell(c['source'])} | — | — | {_md_cell(c['not_run'])} | "
                    f"{_md_cell(c['tolerance'])} | not run | {c['seconds']:.2f} |"
                )
            if c["error"]:
                lines.append(
                    f"| `{c['name']}` | {_md_cell(c['quantity'])} | {_md_cell(c['formula'])} | "
                    f"{_md_cell(c['source'])} | — | — | {_md_cell(c['error'])} | "
                    f"{_md_cell(c['tolerance'])} | **FAIL** | {c['seconds']:.2f} |"
                )
            for r in c["records"]:
                lines.append(
                    f"| `{c['name']}` | {_md_cell(r['quantity'])} | {_md_cell(r['formula'])} | "
                    f"{_md_cell(r['source'])} | {_num(r['analytic'], r['unit'])} | "
                    f"{_num(r['measured'], r['unit'])} | {fmt_error(r)} | {fmt_tolerance(r)} | "
                    f"{'pass' if r['passed'] else '**FAIL**'} | {r['seconds']:.2f} |"
                )
        lines += ["", "Tolerances and where they come from:", ""]
        for c in checks:
            said = "; ".join(c["lines"])
            lines.append(
                f"- `{c['name']}` ({c['test']}): {c['tolerance']}." + (f" Measured: {said}" if said else "")
            )
        lines.append("")
    if data.get("not_run"):
        lines += ["## Not run (optional dependency missing; not counted as failures)", ""]
        lines += [f"- `{name}`: {why}" for name, why in data["not_run"].items()]
        lines.append("")
    if data.get("skipped"):
        lines += ["## Skipped by --quick (full run only)", ""]
        lines += [f"- `{name}`: {why}" for name, why in data["skipped"].items()]
        lines.append("")
    lines += [
        "## Not yet in the registry",
        "",
        "These analytic-vs-render checks are asserted only by their tests (run `pytest -s FILE`):",
        "",
    ]
    lines += [
        f"- {what}: not yet in the registry (asserted only by `{path}`)"
        for path, what in data["not_in_registry"].items()
    ]
    lines.append("")
    return "\n".join(lines)


def _plot_png(checks: list[dict], title: str) -> bytes:
    """Horizontal bars: the fraction of its tolerance each comparison uses (log scale, 1 = limit)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    rows = [
        (f"{c['name']}: {r['quantity']}"[:70], tolerance_used(r), r["passed"])
        for c in checks
        for r in c["records"]
    ]
    if not rows:
        rows = [("(not run)" if all(c.get("not_run") for c in checks) else "(no records)", math.inf, False)]
    width_in, height_in = 9.0, 0.32 * len(rows) + 1.2
    fig = Figure(figsize=(width_in, height_in), dpi=100)
    ax = fig.add_subplot()
    floor, cap = 1e-4, 10.0
    vals = [min(max(v, floor), cap) if math.isfinite(v) else cap for _, v, _ in rows]
    colours = ["#0072B2" if ok else "#D55E00" for *_, ok in rows]  # colour-blind-safe (Okabe-Ito)
    y = list(range(len(rows)))[::-1]
    ax.barh(y, vals, color=colours, left=floor)
    ax.axvline(1.0, color="black", lw=1)
    ax.set_xscale("log")
    ax.set_xlim(floor, cap)
    ax.set_yticks(y, [label for label, *_ in rows], fontsize=7)
    ax.set_xlabel("fraction of the tolerance used (|error| / tolerance; < 1 passes)")
    ax.set_title(title, fontsize=10)
    # Fixed margins instead of tight_layout, which measures every tick label again (a third of the
    # report's time): the labels are ≤ 70 characters of 7 pt text (≤ 0.056 in each), the title
    # and the x label take ~0.4 in and ~0.55 in.
    longest = max(len(label) for label, *_ in rows)
    fig.subplots_adjust(
        left=min(0.15 + longest * 0.056, 4.4) / width_in,
        right=1 - 0.2 / width_in,
        bottom=0.55 / height_in,
        top=1 - 0.4 / height_in,
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()


def html(data: dict) -> str:
    """``report.html``: the same tables, each area with its plot embedded as a base64 PNG."""
    e = _html.escape
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8"><title>lenssim validation report</title>',
        "<style>body{font-family:sans-serif;margin:2em;max-width:110em}table{border-collapse:collapse;"
        "font-size:90%}td,th{border:1px solid #bbb;padding:3px 6px;vertical-align:top}th{background:#eee}"
        ".fail{color:#D55E00;font-weight:bold}.notrun{color:#555;font-style:italic}.pass{color:#0072B2}code{font-size:95%}</style></head><body>",
        "<h1>lenssim validation report</h1>",
        f"<p>{'Quick' if data['quick'] else 'Full'} run, {data['n_checks']} checks: "
        f'<b class="{"pass" if data["passed"] else "fail"}">{e(verdict(data))}</b> '
        f"in {data['seconds']:.1f} s "
        f"({e(data['variant'])}, {e(data['date_utc'])}). Command: <code>{e(data['command'])}</code>.</p>",
    ]
    for area, checks in _areas(data).items():
        png = base64.b64encode(_plot_png(checks, area)).decode("ascii")
        out += [
            f"<h2>{e(area)}</h2>",
            f'<img alt="fraction of tolerance used, {e(area)}" src="data:image/png;base64,{png}">',
            "<table><tr><th>check</th><th>quantity</th><th>formula / oracle</th><th>source</th>"
            "<th>analytic</th><th>measured</th><th>error</th><th>tolerance</th><th>pass</th><th>s</th></tr>",
        ]
        for c in checks:
            if c.get("not_run"):
                out.append(
                    f"<tr><td><code>{e(c['name'])}</code></td><td>{e(c['quantity'])}</td><td>{e(c['formula'])}</td>"
                    f"<td>{e(c['source'])}</td><td>—</td><td>—</td><td>{e(c['not_run'])}</td>"
                    f'<td>{e(c["tolerance"])}</td><td class="notrun">not run</td>'
                    f"<td>{c['seconds']:.2f}</td></tr>"
                )
            if c["error"]:
                out.append(
                    f"<tr><td><code>{e(c['name'])}</code></td><td>{e(c['quantity'])}</td><td>{e(c['formula'])}</td>"
                    f"<td>{e(c['source'])}</td><td>—</td><td>—</td><td>{e(c['error'])}</td>"
                    f'<td>{e(c["tolerance"])}</td><td class="fail">FAIL</td><td>{c["seconds"]:.2f}</td></tr>'
                )
            for r in c["records"]:
                ok = r["passed"]
                out.append(
                    f"<tr><td><code>{e(c['name'])}</code></td><td>{e(r['quantity'])}</td><td>{e(r['formula'])}</td>"
                    f"<td>{e(r['source'])}</td><td>{e(_num(r['analytic'], r['unit']))}</td>"
                    f"<td>{e(_num(r['measured'], r['unit']))}</td><td>{e(fmt_error(r))}</td>"
                    f'<td>{e(fmt_tolerance(r))}</td><td class="{"pass" if ok else "fail"}">'
                    f"{'pass' if ok else 'FAIL'}</td><td>{r['seconds']:.2f}</td></tr>"
                )
        out.append("</table><ul>")
        for c in checks:
            said = "; ".join(c["lines"])
            out.append(
                f"<li><code>{e(c['name'])}</code> ({e(c['test'])}): {e(c['tolerance'])}."
                + (f" Measured: {e(said)}" if said else "")
                + "</li>"
            )
        out.append("</ul>")
    if data.get("not_run"):
        out += ["<h2>Not run (optional dependency missing; not counted as failures)</h2><ul>"]
        out += [f"<li><code>{e(name)}</code>: {e(why)}</li>" for name, why in data["not_run"].items()]
        out += ["</ul>"]
    if data.get("skipped"):
        out += ["<h2>Skipped by --quick (full run only)</h2><ul>"]
        out += [f"<li><code>{e(name)}</code>: {e(why)}</li>" for name, why in data["skipped"].items()]
        out += ["</ul>"]
    out += ["<h2>Not yet in the registry</h2><ul>"]
    out += [
        f"<li>{e(what)}: not yet in the registry (asserted only by <code>{e(path)}</code>)</li>"
        for path, what in data["not_in_registry"].items()
    ]
    out += ["</ul></body></html>", ""]
    return "\n".join(out)


def write_report(data: dict, out_dir: str | Path) -> Path:
    """Write ``report.md``, ``report.html`` and ``report.json`` into ``out_dir`` atomically
    (:func:`lenssim.io.atomic.atomic_output_dir`: the folder is replaced only when all three are
    written)."""
    import json

    from lenssim.io.atomic import atomic_output_dir

    md, page = markdown(data), html(data)
    with atomic_output_dir(out_dir) as staging:
        (staging / "report.json").write_text(
            json.dumps(data, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
        (staging / "report.md").write_text(md, encoding="utf-8")
        (staging / "report.html").write_text(page, encoding="utf-8")
    return Path(out_dir)
