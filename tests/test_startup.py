"""Start-up cost: commands import only what the features they use need (docs/sweeps.md, Start-up).

``lenssim info`` loads a scene and prints derived numbers: no renderer, no image or EXR library,
no colour science, no scipy, no plotting. A small render without a sensor pipeline needs Mitsuba
and OpenEXR, but no Pillow (lenssim encodes its PNGs itself), no scipy.signal (diffraction) and
no colour-science. (The timings
themselves are measured by ``benchmarks/bench_sweep.py --startup``, not here.)
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "depth_of_field.yaml"

#: Modules no `lenssim info` may import, each with the feature that needs it.
NOT_FOR_INFO = {
    "mitsuba": "rendering",
    "drjit": "rendering",
    "PIL": "writing PNGs",
    "OpenEXR": "writing EXRs",
    "scipy": "diffraction, the sensor pipeline",
    "colour": "spectral scenes and the sensor pipeline",
    "colour_demosaicing": "the sensor pipeline",
    "matplotlib": "figures and the validation report",
    "tqdm": "progress bars",
    "cv2": "lenssim calibrate",
    "dask": "lenssim sweep --dask",
    "distributed": "lenssim sweep --dask",
}
#: Modules a small render without a sensor pipeline or diffraction must not import.
NOT_FOR_TINY_RENDER = ("PIL", "scipy.signal", "colour", "colour_demosaicing", "matplotlib", "cv2", "dask")


def _loaded_after(argv: list[str]) -> list[str]:
    code = (
        "import sys, io, contextlib, json\n"
        "from lenssim.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    code = main({argv!r})\n"
        "print(json.dumps([code, sorted(sys.modules)]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    code, modules = json.loads(proc.stdout.strip().splitlines()[-1])
    assert code == 0
    return modules


def test_info_imports_no_renderer_image_colour_or_plotting_library():
    modules = set(_loaded_after(["info", str(SCENE)]))
    found = {m: why for m, why in NOT_FOR_INFO.items() if m in modules}
    print("heavy modules imported by lenssim info:", found)
    assert found == {}


def test_tiny_render_without_pipeline_imports_no_pillow_scipy_signal_or_colour(tmp_path):
    argv = ["render", str(SCENE), "--set", "camera.sensor.resolution=[16,12]", "--set", "render.spp=1"]
    modules = set(_loaded_after([*argv, "-o", str(tmp_path / "out"), "-q"]))
    assert "mitsuba" in modules  # it did render
    assert [m for m in NOT_FOR_TINY_RENDER if m in modules] == []


def test_pipeline_chain_does_not_import_diffraction():
    # The pipeline needs the RGB channels' wavelengths, not the PSFs (optics.diffraction pulls scipy.signal).
    code = (
        "import sys, lenssim.pipeline.chain; "
        "print('lenssim.optics.diffraction' in sys.modules, 'scipy.signal' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.stdout.split() == ["False", "False"], proc.stdout + proc.stderr


def test_importing_the_schema_builds_no_validator_until_a_scene_is_read():
    # Building all 36 models' pydantic validators at import was a third of `lenssim info`; they are
    # built on first use (defer_build), and reading a scene builds the ones it needs.
    code = (
        "import inspect, json, pydantic\n"
        "from lenssim.scene import schema\n"
        "models = [m for _, m in inspect.getmembers(schema, inspect.isclass)\n"
        "          if issubclass(m, pydantic.BaseModel) and m.__module__ == schema.__name__]\n"
        "built = sorted(m.__name__ for m in models if m.__pydantic_complete__)\n"
        "from lenssim.scene.loader import load_scene\n"
        f"load_scene({str(SCENE)!r})\n"
        "print(json.dumps([len(models), built, schema.Scene.__pydantic_complete__]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    n_models, built_at_import, scene_built_after_load = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"{n_models} models, built at import: {built_at_import}")
    assert n_models > 30
    assert built_at_import == []
    assert scene_built_after_load
