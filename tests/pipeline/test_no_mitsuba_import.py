"""lenssim.pipeline and the photon-transfer analysis stay importable without mitsuba or drjit."""

from __future__ import annotations

import subprocess
import sys

MODULES = (
    "lenssim.pipeline.electrons",
    "lenssim.pipeline.cfa",
    "lenssim.pipeline.noise",
    "lenssim.pipeline.demosaic",
    "lenssim.pipeline.white_balance",
    "lenssim.pipeline.spectra",
    "lenssim.pipeline.colour_correction",
    "lenssim.pipeline.chain",
    "lenssim.validation.photon_transfer",
)


def test_importing_the_pipeline_loads_neither_mitsuba_nor_drjit():
    # A fresh interpreter: this test session may have imported mitsuba already.
    code = (
        f"import sys, importlib; [importlib.import_module(m) for m in {MODULES!r}]; "
        "print(sorted(m for m in ('mitsuba', 'drjit') if m in sys.modules))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert result.stdout.strip().splitlines()[-1] == "[]"
