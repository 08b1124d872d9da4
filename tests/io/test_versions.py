"""The versions in every record (meta.json, EXR header, figures) are the installed distributions'.

``lenssim.io.outputs.versions`` reads them without importlib.metadata (its import and lookups
cost 25-40 ms of a small render, issue 11 §2): from each imported module's ``__version__``, else
from the name of the distribution's ``.dist-info`` folder. Each source must give exactly what
importlib.metadata gives.
"""

from __future__ import annotations

import importlib
import json
import platform
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

from lenssim.io import outputs

ROOT = Path(__file__).resolve().parents[2]


def _metadata_versions() -> dict[str, str]:
    return {"python": platform.python_version(), **{d: version(d) for d in outputs.VERSION_MODULES}}


def test_each_modules_version_attribute_is_its_distributions_version():
    found = {d: importlib.import_module(m).__version__ for d, m in outputs.VERSION_MODULES.items()}
    print("module __version__:", found)
    assert found == {d: version(d) for d in outputs.VERSION_MODULES}


def test_each_dist_info_folder_names_its_distributions_version():
    found = outputs._dist_info_versions(list(outputs.VERSION_MODULES))
    print(".dist-info versions:", found)
    assert found == {d: version(d) for d in outputs.VERSION_MODULES}
    assert outputs._dist_info_versions(["no-such-distribution-lenssim", "numpy"]) == {
        "numpy": version("numpy")
    }
    assert outputs._metadata_version("no-such-distribution-lenssim") == "unknown"


def test_versions_equal_importlib_metadatas_in_a_render_process_without_importing_it():
    # As in a small render: mitsuba, drjit, numpy, OpenEXR imported; colour-science is not.
    code = (
        "import sys, json, mitsuba, drjit, numpy, OpenEXR\n"
        "from lenssim.io import outputs\n"
        "v = outputs.versions()\n"
        "print(json.dumps([v, 'colour' in sys.modules, 'importlib.metadata' in sys.modules]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    found, colour_imported, metadata_imported = json.loads(proc.stdout.strip().splitlines()[-1])
    print("versions() in a fresh process:", found)
    assert found == _metadata_versions()
    assert (colour_imported, metadata_imported) == (False, False)


def test_versions_in_this_process_equal_importlib_metadatas():
    outputs._versions.cache_clear()
    assert outputs.versions() == _metadata_versions()
