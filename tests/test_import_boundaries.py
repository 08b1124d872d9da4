"""Only scene/to_mitsuba, camera/plugin and render/ may import mitsuba or drjit (docs/contributing.md):
the analytic optics, the IO and the measurements stay importable without them."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "lenssim"
ALLOWED = {
    "scene/to_mitsuba.py": "builds the Mitsuba scene dictionaries",
    "camera/plugin.py": "the Mitsuba sensor plugin",
    "rendering/renderer.py": "calls mi.render",
    "rendering/aovs.py": "the lenssim_aov integrator (depth and normal AOVs)",
    "rendering/rows.py": "renders a band of rows as the whole film does (tiles)",
    "rendering/variant.py": "probes drjit backends (imports inside functions)",
    "scene/mitsuba_xml.py": "reads XML scenes, checks BSDF plugins (imports inside functions)",
}


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_only_allowed_modules_import_mitsuba_or_drjit():
    offenders = []
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG).as_posix()
        if _imports(path) & {"mitsuba", "drjit"} and rel not in ALLOWED:
            offenders.append(rel)
    assert offenders == []


def test_optics_io_validation_import_without_mitsuba():
    code = (
        "import sys; import lenssim.optics.analytic, lenssim.io, lenssim.validation.measure, "
        "lenssim.camera.geometry, lenssim.scene.loader; "
        "bad = [m for m in ('mitsuba', 'drjit') if m in sys.modules]; print(bad); sys.exit(bool(bad))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
