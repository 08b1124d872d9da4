"""Choosing a Mitsuba variant, and making drjit's LLVM backend usable.

drjit's ``llvm_ad_*`` variants JIT-compile through a shared libLLVM found at run time. Debian 12's
default libLLVM 14 and 15 abort the whole process (``LLVM ERROR: Cannot select: ... fminimum``) on
the first kernel, so the backend cannot be tried in-process. lenssim therefore

1. points ``DRJIT_LIBLLVM_PATH`` at a known-good libLLVM (19 or newer, e.g. Debian's ``libllvm19``)
   when the user has not set it, *before* drjit is imported;
2. probes the backend once in a subprocess (a tiny kernel using ``fminimum``) and caches the
   verdict per (libLLVM path, drjit version) in ``~/.cache/lenssim``;
3. falls back to ``scalar_rgb`` / ``scalar_spectral`` with a one-line warning when the probe fails.

``make demo`` / ``make test`` install ``libllvm19`` with apt when they can (root + apt), see the
README.
"""

from __future__ import annotations

import json
import os
import sys
import warnings
from functools import lru_cache
from pathlib import Path

# subprocess is imported where it is used: a render whose libLLVM verdict is cached needs it not
# (the start-up path, docs/sweeps.md; tests/test_startup.py). glob (a pattern's wildcard folder,
# llvm-2[0-9]) and hashlib (the verdict's key; lenssim.io.atomic imports it anyway) are imported
# where they are used too, but every render reaches both.

#: libLLVM builds known to JIT drjit 1.5 kernels, most preferred first.
GOOD_LIBLLVM_GLOBS = (
    "/usr/lib/llvm-2[0-9]/lib/libLLVM.so*",
    "/usr/lib/llvm-19/lib/libLLVM.so*",
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.2[0-9]*",
    "/usr/lib/x86_64-linux-gnu/libLLVM-2[0-9].so*",
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.19*",
    "/usr/lib/x86_64-linux-gnu/libLLVM-19.so*",
    "/usr/lib/aarch64-linux-gnu/libLLVM.so.19*",
    "/usr/lib/aarch64-linux-gnu/libLLVM-19.so*",
    "/usr/lib/llvm-1[6-8]/lib/libLLVM.so*",
    "/usr/lib/x86_64-linux-gnu/libLLVM-1[6-8].so*",
)

FAST_PATH_HINT = (
    "install Debian's libllvm19 (`sudo apt-get install libllvm19`) or set DRJIT_LIBLLVM_PATH "
    "to a libLLVM >= 16 for the ~10x faster llvm_ad_* variants"
)

_PROBE = r"""
import drjit as dr
from drjit.llvm import Float
x = dr.arange(Float, 16) * 0.5
y = dr.minimum(x, Float(3.0)) + dr.maximum(x, 1.0)
print(dr.sum(y)[0])
"""


def find_good_libllvm() -> str | None:
    """Path of a libLLVM that drjit can JIT with, or None (no search beyond system paths).

    The first pattern of :data:`GOOD_LIBLLVM_GLOBS` with a match wins, its first match in sorted
    order (as ``sorted(glob.glob(pattern))[0]``). A folder is listed once however many patterns
    name it: ``/usr/lib/x86_64-linux-gnu`` holds a thousand files, and listing it once per pattern
    was 5 ms of every render's start-up.
    """
    from fnmatch import fnmatchcase

    listed: dict[str, list[str]] = {}

    def names(folder: str) -> list[str]:
        if folder not in listed:
            try:
                listed[folder] = [n for n in os.listdir(folder) if n.startswith("libLLVM")]
            except OSError:
                listed[folder] = []
        return listed[folder]

    for pattern in GOOD_LIBLLVM_GLOBS:
        folder, name = os.path.split(pattern)
        if any(c in folder for c in "*?["):
            import glob

            folders = sorted(glob.glob(folder))
        else:
            folders = [folder]
        hits = sorted(os.path.join(f, n) for f in folders for n in names(f) if fnmatchcase(n, name))
        if hits:
            return hits[0]
    return None


def configure_libllvm() -> str | None:
    """Set ``DRJIT_LIBLLVM_PATH`` to a known-good libLLVM unless the user set it; return it.

    Must run before drjit is imported (importing :mod:`lenssim.rendering.renderer` does it).
    """
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return os.environ["DRJIT_LIBLLVM_PATH"]
    path = find_good_libllvm()
    if path is not None:
        os.environ["DRJIT_LIBLLVM_PATH"] = path
    return path


def _cache_file() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "lenssim" / "llvm_probe.json"


def _drjit_version() -> str:
    """drjit's version, as its package metadata gives it (the probe cache's key).

    ``drjit.__version__`` when drjit is already imported (a render: importing
    :mod:`importlib.metadata` alone costs ~15 ms of start-up); the distribution's metadata
    otherwise, so that this never imports drjit before :func:`configure_libllvm` has run.
    """
    drjit = sys.modules.get("drjit")
    if isinstance(getattr(drjit, "__version__", None), str):
        return drjit.__version__
    from importlib.metadata import version

    try:
        return version("drjit")
    except Exception:  # pragma: no cover - drjit is a hard dependency
        return "unknown"


@lru_cache(maxsize=1)
def llvm_backend_works() -> bool:
    """Whether drjit's LLVM backend JIT-compiles a kernel here (probed once in a subprocess)."""
    import hashlib

    lib = configure_libllvm() or ""
    key = hashlib.sha1(f"{lib}|{_drjit_version()}|{sys.executable}".encode()).hexdigest()
    cache = _cache_file()
    try:
        verdicts = json.loads(cache.read_text())
    except (OSError, ValueError):
        verdicts = {}
    if key in verdicts:
        return bool(verdicts[key])
    import subprocess

    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE],
            capture_output=True,
            text=True,
            timeout=120,
            env=os.environ.copy(),
        )
        ok = proc.returncode == 0 and proc.stdout.strip() != ""
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    verdicts[key] = ok
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(verdicts))
        os.replace(tmp, cache)
    except OSError:
        pass
    return ok


@lru_cache(maxsize=1)
def cuda_backend_works() -> bool:
    """Whether a CUDA device is usable by drjit (never required)."""
    try:
        import drjit as dr

        return bool(dr.has_backend(dr.JitBackend.CUDA))
    except Exception:
        return False


class VariantError(ValueError):
    """An explicit Mitsuba variant that this installation does not have."""


def resolve_variant(requested: str, spectral: bool = False) -> str:
    """Turn the scene's ``render.variant`` into an installed Mitsuba variant name.

    Parameters
    ----------
    requested : str
        ``"auto"`` (cuda > llvm > scalar, RGB), ``"rgb"`` (the same search, RGB),
        ``"spectral"`` (the same search, spectral), or an explicit Mitsuba variant.
    spectral : bool
        Prefer spectral variants for ``"auto"``.
    """
    import mitsuba as mi

    available = set(mi.variants())
    if requested not in ("auto", "rgb", "spectral"):
        if requested not in available:
            raise VariantError(
                f"unknown Mitsuba variant {requested!r}; expected auto, rgb, spectral or one of "
                + ", ".join(sorted(available))
            )
        if requested.startswith("cuda") and not cuda_backend_works():
            raise VariantError(f"variant {requested!r} needs a CUDA GPU, and drjit finds none here")
        if requested.startswith("llvm") and not llvm_backend_works():
            fallback = requested.replace("llvm_ad_", "scalar_")
            if fallback not in available:
                fallback = "scalar_rgb"
            warnings.warn(
                f"lenssim: LLVM backend unusable, falling back to {fallback}: {FAST_PATH_HINT}",
                RuntimeWarning,
                stacklevel=2,
            )
            return fallback
        return requested
    kind = "spectral" if (requested == "spectral" or (requested == "auto" and spectral)) else "rgb"
    if f"cuda_ad_{kind}" in available and cuda_backend_works():
        return f"cuda_ad_{kind}"
    if f"llvm_ad_{kind}" in available and llvm_backend_works():
        return f"llvm_ad_{kind}"
    warnings.warn(
        f"lenssim: LLVM backend unusable, using the slow scalar_{kind}: {FAST_PATH_HINT}",
        RuntimeWarning,
        stacklevel=2,
    )
    return f"scalar_{kind}"


# --- loading scenes the same way every time -------------------------------------------------------

#: Keyword arguments for every ``mi.load_dict`` / ``mi.load_file`` whose scene lenssim renders.
#:
#: ``optimize=False`` turns off Mitsuba's scene-loading transforms (``merge_equivalent`` and
#: ``merge_meshes``, on by default since Mitsuba 3.7). ``merge_meshes`` groups the scene's meshes in
#: a ``std::unordered_map`` keyed by the *addresses* of their BSDF, emitter and media
#: (``src/shapes/merge.cpp``) and hands the groups to the scene in that map's order, which changes
#: from load to load with the heap layout. The order of the shapes fixes the order of their area
#: emitters, and so which emitter each light sample picks: a scene with two or more glowing meshes
#: (``emission`` on a cube, a mesh file, an XML ``<emitter type="area">`` on a mesh) then rendered
#: one of several different images for the same seed (about 1 load in 15 with two glowing cubes;
#: attack3 finding 1; ``tests/rendering/test_determinism.py``). With the transforms off the shapes
#: keep the order of the scene dict (file order for XML).
SCENE_LOAD_KWARGS: dict = {"optimize": False}


def load_dict(scene_dict: dict):
    """``mi.load_dict`` with :data:`SCENE_LOAD_KWARGS`: the same scene every time for one dict.

    Parameters
    ----------
    scene_dict : dict
        A Mitsuba scene (or plugin) dictionary; the current variant is used.
    """
    import mitsuba as mi

    return mi.load_dict(scene_dict, **SCENE_LOAD_KWARGS)


def load_file(path, **params: str):
    """``mi.load_file`` with :data:`SCENE_LOAD_KWARGS`: shapes and emitters in file order.

    Parameters
    ----------
    path : str or os.PathLike
        The XML scene file.
    **params : str
        The file's ``$name`` substitutions.
    """
    import mitsuba as mi

    return mi.load_file(str(path), **SCENE_LOAD_KWARGS, **params)
