"""lenssim: physically based image formation through real camera models, measured against optics.

Public API
----------
load_scene(path, overrides=())
    Read and validate a YAML scene file; ``overrides`` are ``key.path=value`` strings (or one).
scene_from_data(data, overrides=())
    The same from a mapping laid out as a scene file.
render(scene, overrides=(), variant=None, sensor=None)
    Render a scene (a loaded scene, a path or a mapping) to a ``RenderResult``; ``result.image``
    is an H×W×3 float32 numpy array.
scene_info(scene, overrides=())
    Derived camera quantities without rendering (what ``lenssim info`` prints).
write_outputs(result, loaded, out_dir=None)
    Write ``image.exr``, ``image.png`` and ``meta.json`` atomically into a folder.
versions()
    Versions of lenssim and of everything that shapes its numbers.
SceneError
    A scene problem, reported as ``file:line: key: message``.
OutputError
    An output folder that must not be replaced or could not be written (one line).
VariantError
    A Mitsuba variant this installation does not have (a ValueError).

These names are imported lazily, so that ``import lenssim`` is cheap and ``lenssim.optics`` and
``lenssim.io`` stay importable without Mitsuba; ``dir(lenssim)`` and ``help(lenssim)`` list them.
"""

import warnings as _warnings

__version__ = "0.1.0"

# colour-science warns on import when matplotlib (its optional plotting) is absent; lenssim uses
# none of that API, so the warning would only confuse users of `lenssim render`.
_warnings.filterwarnings("ignore", message='"Matplotlib" related API features are not available')

#: Public name -> the module that defines it (imported on first access).
_LAZY = {
    "load_scene": "lenssim.api",
    "scene_from_data": "lenssim.api",
    "render": "lenssim.api",
    "scene_info": "lenssim.api",
    "write_outputs": "lenssim.api",
    "versions": "lenssim.api",
    "SceneError": "lenssim.scene.loader",
    "OutputError": "lenssim.io.outputs",
    "VariantError": "lenssim.rendering.variant",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'lenssim' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
