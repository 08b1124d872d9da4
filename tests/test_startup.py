"""Start-up cost: commands import only what the features they use need (docs/sweeps.md, Start-up).

``lenssim info`` loads a scene and prints derived numbers: no renderer, no image or EXR library,
no colour science, no scipy, no plotting. A small render without a sensor pipeline needs Mitsuba
and OpenEXR, but no Pillow (lenssim encodes its PNGs itself), no scipy.signal (diffraction) and
no colour-science. (The timings
themselves are measured by ``benchmarks/bench_sweep.py --startup``, not here.)
"""

from __future__ import annotations

import json
import os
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
    "concurrent.futures": "writing an output folder (io.atomic's fsync thread, io.outputs' writers)",
    "importlib.metadata": "versions() of a record (io.outputs), and only where a module says none",
}
#: Modules a small render without a sensor pipeline or diffraction must not import.
NOT_FOR_TINY_RENDER = ("PIL", "scipy.signal", "colour", "colour_demosaicing", "matplotlib", "cv2", "dask")
#: Modules that lenssim itself imports only where they are needed, which a thin-lens render with the
#: independent sampler and a cached libLLVM verdict does not reach (issue 11 §2), each with its reason.
LAZY_FOR_TINY_RENDER = {
    "lenssim.optics.lens_trace": "real lenses (camera.model lens_system): the camera plugin's lens methods",
    "subprocess": "the libLLVM probe, run once and then cached (lenssim.rendering.variant)",
    "lenssim.tiles": "--tiles",
    "lenssim.progress": "a progress bar (not with -q, nor for one pass)",
    "lenssim.rendering.aovs": "render.aovs",
    "lenssim.pipeline.chain": "a scene with a sensor pipeline",
    "lenssim.optics.diffraction": "camera.diffraction",
    "lenssim.optics.prescription": "camera.model lens_system (scene.checks.check_lens, past its guard)",
    "lenssim.scene.mitsuba_xml": "a mitsuba_scene base XML, bsdf names (scene.checks)",
    # Not lenssim's own, but imported only through calls lenssim no longer makes on this path:
    "importlib.metadata": "versions() of a record: modules' __version__, .dist-info names (io.outputs)",
    "numpy.ma": "np.percentile's first call: the preview's exposure is png.percentile_linear",
}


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


def test_tiny_render_leaves_lenssims_lazy_modules_unimported(tmp_path):
    # The first render may probe the LLVM backend in a subprocess (no cached verdict yet); the
    # second is the start-up path of every later render.
    argv = ["render", str(SCENE), "--set", "camera.sensor.resolution=[16,12]", "--set", "render.spp=1", "-q"]
    _loaded_after([*argv, "-o", str(tmp_path / "warm")])
    modules = set(_loaded_after([*argv, "-o", str(tmp_path / "out")]))
    assert "mitsuba" in modules and "lenssim.camera.plugin" in modules  # it did render
    found = {m: why for m, why in LAZY_FOR_TINY_RENDER.items() if m in modules}
    print("modules a tiny render imported though it does not need them:", found)
    assert found == {}


def test_independent_sampler_keeps_every_count_so_it_is_not_probed(variant, monkeypatch):
    """Pass planning skips loading a sampler of ``KEEPS_EVERY_COUNT`` (its count is n): Mitsuba's
    own ``sample_count()`` says the same for counts from 1 to beyond 2**20, and with Mitsuba's
    loader disabled the count still comes back."""
    import mitsuba as mi

    from lenssim.rendering import renderer

    renderer.set_variant(variant)
    counts = (1, 2, 3, 5, 7, 16, 17, 100, 1000, 4097, 2**20 + 3)
    assert renderer.KEEPS_EVERY_COUNT  # at least independent
    for sampler in renderer.KEEPS_EVERY_COUNT:
        mitsuba = [int(mi.load_dict({"type": sampler, "sample_count": n}).sample_count()) for n in counts]
        print(f"{sampler}: Mitsuba's sample_count() for {counts}: {mitsuba}")
        assert mitsuba == list(counts)

    def refuse(*args, **kwargs):
        raise AssertionError("a sampler of KEEPS_EVERY_COUNT was loaded to probe its count")

    monkeypatch.setattr(mi, "load_dict", refuse)
    probe = renderer._quiet_sample_count.__wrapped__  # not the cache
    assert [probe("independent", n) for n in counts] == list(counts)
    assert renderer.rendered_spp("independent", [3, 3, 2]) == 8
    assert renderer.plan_passes(64, 48, 100, 64 * 48 * 30, "independent") == [25, 25, 25, 25]


def _first_match_by_glob(patterns) -> str | None:
    """What find_good_libllvm returned before it listed each folder once: glob per pattern."""
    import glob

    for pattern in patterns:
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
    return None


def test_libllvm_search_finds_what_a_glob_per_pattern_finds(tmp_path, monkeypatch):
    from lenssim.rendering import variant as variant_mod

    assert variant_mod.find_good_libllvm() == _first_match_by_glob(variant_mod.GOOD_LIBLLVM_GLOBS)
    for name in ("lib/libLLVM-15.so", "lib/libLLVM.so.19.1", "lib/libLLVM.so.19.0", "lib/.libLLVM.so.21"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("")
    (tmp_path / "llvm-21" / "lib").mkdir(parents=True)
    (tmp_path / "llvm-21" / "lib" / "libLLVM.so.1").write_text("")
    (tmp_path / "llvm-2x").write_text("")  # a file where the pattern expects a folder
    cases = [
        (
            f"{tmp_path}/nowhere/libLLVM.so*",
            f"{tmp_path}/lib/libLLVM.so.2[0-9]*",
            f"{tmp_path}/lib/libLLVM.so.19*",
        ),
        (f"{tmp_path}/llvm-2[0-9x]/lib/libLLVM.so*", f"{tmp_path}/lib/libLLVM-1[5-8].so*"),
        (f"{tmp_path}/lib/libLLVM-1[6-8].so*", f"{tmp_path}/lib/libLLVM-15.so*"),
        (f"{tmp_path}/lib/libLLVM.so.2[0-9]*",),
    ]
    found = []
    for patterns in cases:
        monkeypatch.setattr(variant_mod, "GOOD_LIBLLVM_GLOBS", patterns)
        found.append(variant_mod.find_good_libllvm())
        assert found[-1] == _first_match_by_glob(patterns)
    print("found:", found)
    assert found[0].endswith("libLLVM.so.19.0") and found[-1] is None


def test_llvm_verdict_key_uses_the_same_drjit_version_as_the_package_metadata():
    # The probe cache is keyed by drjit's version: read from drjit once it is imported (no
    # importlib.metadata on a render's path), it must be the string the metadata gave before.
    from importlib.metadata import version

    import drjit  # noqa: F401

    from lenssim.rendering import variant as variant_mod

    assert variant_mod._drjit_version() == version("drjit")


def test_atomic_imports_socket_uuid_and_futures_only_to_write_an_output():
    # `lenssim info` imports lenssim.io.atomic (through lenssim.io) but writes nothing; socket (the
    # marker's host), uuid (staging names) and concurrent.futures (the fsync thread) belong to the
    # functions that write. (Other modules on the info path may still import them, so the check
    # is on atomic's own module-level imports.)
    import ast

    import lenssim.io.atomic as atomic

    tree = ast.parse(Path(atomic.__file__).read_text())
    top = {a.name for node in tree.body if isinstance(node, ast.Import) for a in node.names}
    top |= {node.module for node in tree.body if isinstance(node, ast.ImportFrom)}
    print("lenssim.io.atomic's module-level imports:", sorted(top))
    assert {"socket", "uuid", "concurrent.futures"} & top == set()


def test_pipeline_chain_does_not_import_diffraction():
    # The pipeline needs the RGB channels' wavelengths, not the PSFs (optics.diffraction pulls scipy.signal).
    code = (
        "import sys, lenssim.pipeline.chain; "
        "print('lenssim.optics.diffraction' in sys.modules, 'scipy.signal' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.stdout.split() == ["False", "False"], proc.stdout + proc.stderr


def test_info_and_the_loader_import_no_pydantic():
    # pydantic's import (0.06 s) and the build of its validators (0.045 s) were a third of
    # `lenssim info`; the schema is checked by lenssim.scene._model, plain Python.
    code = "import sys, lenssim.scene.loader; print(sorted(m for m in sys.modules if 'pydantic' in m))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
    modules = _loaded_after(["info", str(SCENE)])
    assert [m for m in modules if "pydantic" in m] == []


def test_importing_the_schema_makes_no_checker_until_a_scene_is_read():
    # Importing the schema makes its 36 classes only; each class makes its checker the first time
    # it validates, so a command pays for the models its scene uses (depth_of_field: no
    # spectra, textures, meshes, lens prescriptions, motion or pipeline).
    code = (
        "import inspect, json\n"
        "from lenssim.scene import schema\n"
        "from lenssim.scene._model import Model\n"
        "models = [m for _, m in inspect.getmembers(schema, inspect.isclass)\n"
        "          if issubclass(m, Model) and m.__module__ == schema.__name__]\n"
        "built = sorted(m.__name__ for m in models if m._plan is not None)\n"
        "from lenssim.scene.loader import load_scene\n"
        f"load_scene({str(SCENE)!r})\n"
        "after = sorted(m.__name__ for m in models if m._plan is not None)\n"
        "print(json.dumps([len(models), built, after]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    n_models, built_at_import, built_after_load = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"{n_models} models, built at import: {built_at_import}, after loading: {built_after_load}")
    assert n_models > 30
    assert built_at_import == []
    assert "Scene" in built_after_load and "Camera" in built_after_load
    assert {"Spectral", "Mesh", "Lens", "Pipeline", "ObjectMotion"}.isdisjoint(built_after_load)


def _entry_threads(env_value: str | None) -> tuple[str | None, int]:
    """(OPENBLAS_NUM_THREADS, OS threads) at the exit of a ``lenssim info`` console-entry run."""
    code = (
        "import sys, atexit, os\n"
        "atexit.register(lambda: print('RESULT', os.environ.get('OPENBLAS_NUM_THREADS'),"
        " len(os.listdir('/proc/self/task')), file=sys.stderr))\n"
        "from lenssim.cli import run\n"
        f"sys.argv = ['lenssim', 'info', {str(SCENE)!r}]\n"
        "run()\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if env_value is not None:
        env["OPENBLAS_NUM_THREADS"] = env_value
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT, env=env
    )
    line = [x for x in proc.stderr.splitlines() if x.startswith("RESULT ")][-1].split()
    return (None if line[1] == "None" else line[1]), int(line[2])


def test_command_runs_numpy_blas_on_one_thread_unless_the_user_says_otherwise():
    # numpy's OpenBLAS pool (one thread per core, started at import) only competed with
    # Mitsuba's threads; the command sets OPENBLAS_NUM_THREADS=1 for itself (cli.COMMAND_ENVIRONMENT).
    value, threads = _entry_threads(None)
    print("unset by the user: OPENBLAS_NUM_THREADS =", value, "threads at exit:", threads)
    assert (value, threads) == ("1", 1)  # info starts no thread of its own
    assert _entry_threads("3")[0] == "3"  # the user's own setting wins


def test_importing_lenssim_as_a_library_leaves_blas_threads_alone():
    code = "import os, lenssim.cli, lenssim.api; print(os.environ.get('OPENBLAS_NUM_THREADS'))"
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT, env=env
    )
    assert proc.stdout.strip() == "None", proc.stdout + proc.stderr
