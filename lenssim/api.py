"""The Python API: load a scene, override parameters, render to numpy, write the output folder.

Examples
--------
In a notebook::

    import lenssim
    scene = lenssim.load_scene("scenes/depth_of_field.yaml", overrides=["camera.f_number=4"])
    result = lenssim.render(scene)          # result.image: H×W×3 float32, W/m²
    lenssim.scene_info(scene)["hyperfocal_distance_m"]
    lenssim.write_outputs(result, scene, "renders/dof_f4")

Wrong kinds of argument raise :class:`TypeError` naming the argument; scene problems raise
:class:`lenssim.SceneError` (``file:line: key: message``); output folder problems raise
:class:`lenssim.OutputError`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping

import numpy as np

from lenssim.io.outputs import (
    OUTPUT_FILES,
    OutputError,
    camera_record,
    check_output_dir,
    versions,
    vignetting_record,
    write_outputs,
)
from lenssim.optics import analytic
from lenssim.scene import loader as _loader
from lenssim.scene.loader import LoadedScene, SceneError

__all__ = [
    "OUTPUT_FILES",
    "OutputError",
    "camera_record",
    "check_output_dir",
    "load_scene",
    "render",
    "scene_from_data",
    "scene_info",
    "versions",
    "vignetting_record",
    "write_outputs",
]


def _overrides(overrides, func: str) -> list[str]:
    """``overrides`` as a list of ``key.path=value`` strings; one string is one override."""
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    if isinstance(overrides, bytes | Mapping) or not isinstance(overrides, Iterable):
        raise TypeError(
            f"{func}: overrides must be a 'key.path=value' string or a list of them, "
            f"not {type(overrides).__name__}"
        )
    out = list(overrides)
    bad = [o for o in out if not isinstance(o, str)]
    if bad:
        raise TypeError(
            f"{func}: overrides must be 'key.path=value' strings; got {type(bad[0]).__name__} {bad[0]!r}"
        )
    return out


def load_scene(path: str | os.PathLike, overrides=()) -> LoadedScene:
    """Read and validate a scene file (see :func:`lenssim.scene.loader.load_scene`).

    ``overrides`` is one ``key.path=value`` string or a list of them.
    """
    if not isinstance(path, str | os.PathLike) or isinstance(path, bytes):
        raise TypeError(
            f"load_scene: path must be a scene file path (str or os.PathLike), not {type(path).__name__}"
        )
    return _loader.load_scene(path, _overrides(overrides, "load_scene"))


def scene_from_data(data: Mapping, *, overrides=(), **kwargs) -> LoadedScene:
    """Validate a scene given as a mapping (see :func:`lenssim.scene.loader.scene_from_data`).

    ``overrides`` is one ``key.path=value`` string or a list of them.
    """
    if not isinstance(data, Mapping):
        raise TypeError(
            f"scene_from_data: data must be a mapping laid out as a scene file, not {type(data).__name__}"
        )
    return _loader.scene_from_data(dict(data), overrides=_overrides(overrides, "scene_from_data"), **kwargs)


def _loaded(scene, overrides, func: str) -> LoadedScene:
    """A :class:`LoadedScene` from what ``render`` and ``scene_info`` accept."""
    overrides = _overrides(overrides, func)
    if isinstance(scene, LoadedScene):
        if not overrides:
            return scene
        return _loader.scene_from_data(
            _raw(scene), source=scene.source, base_dir=scene.base_dir, overrides=overrides, name=scene.name
        )
    if isinstance(scene, str | os.PathLike) and not isinstance(scene, bytes):
        return _loader.load_scene(scene, overrides)
    if isinstance(scene, Mapping):
        return _loader.scene_from_data(dict(scene), overrides=overrides)
    raise TypeError(
        f"{func}: scene must be a LoadedScene (lenssim.load_scene), a path to a YAML file or a "
        f"mapping, not {type(scene).__name__}"
    )


def render(scene, overrides=(), variant: str | None = None, sensor: dict | None = None, progress=None):
    """Render a scene to a ``RenderResult`` (``result.image``: H×W×3 float32).

    Parameters
    ----------
    scene
        A :class:`LoadedScene`, a path to a scene file (str or ``os.PathLike``), or a mapping laid
        out as a scene file.
    overrides
        ``key.path=value`` strings as given to ``--set`` on the command line: one string, or a list.
    variant
        A Mitsuba variant name, overriding ``render.variant``.
    sensor
        A Mitsuba sensor dictionary (with a ``"type"``) used instead of the lenssim camera, for
        cross-checks.
    progress
        ``progress(done, total)``, called after every render pass (``lenssim/progress.py`` draws it).

    Raises
    ------
    TypeError
        For an argument of the wrong kind, naming it.
    SceneError
        For a problem with the scene.
    VariantError
        For an explicit variant this Mitsuba does not have (``lenssim.VariantError``, a ValueError).
    ValueError
        For a ``sensor`` dict Mitsuba refuses (an unknown type, a parameter of the wrong type),
        with Mitsuba's message.
    """
    if variant is not None and not isinstance(variant, str):
        raise TypeError(
            f"render: variant must be a Mitsuba variant name (str) or None, not {type(variant).__name__}"
        )
    if sensor is not None and not (isinstance(sensor, Mapping) and isinstance(sensor.get("type"), str)):
        raise TypeError(
            "render: sensor must be a Mitsuba sensor dict with a 'type' (e.g. {'type': 'perspective', ...}) "
            f"or None, not {type(sensor).__name__} {sensor!r:.60}"
        )
    loaded = _loaded(scene, overrides, "render")
    if variant is not None:
        from lenssim.scene.checks import check_variant

        problem = check_variant(variant)
        if problem:
            raise SceneError(loaded.source, 1, "variant", problem)
    from lenssim.rendering.renderer import render as _render

    if sensor is None:
        return _render(loaded, variant=variant, progress=progress)
    try:
        return _render(loaded, variant=variant, sensor=dict(sensor), progress=progress)
    except RuntimeError as exc:
        first = (str(exc).strip().splitlines() or [""])[0]
        if 'node "sensor' not in first:  # not Mitsuba refusing the sensor dict
            raise
        raise ValueError(f"render: sensor {sensor.get('type')!r} was refused by Mitsuba: {first}") from None


def _raw(loaded: LoadedScene) -> dict:
    return loaded.scene.model_dump(mode="python", exclude_unset=True)


def scene_info(scene, overrides=()) -> dict:
    """Derived quantities of a scene without rendering (what ``lenssim info`` prints).

    ``scene`` is what :func:`render` takes: a :class:`LoadedScene`, a path or a mapping. Depth of
    field and hyperfocal distance use an acceptable blur of one pixel pitch.
    """
    loaded = _loaded(scene, overrides, "scene_info")
    geom = loaded.geometry()
    info = camera_record(geom)
    coc_mm = geom.pixel_pitch_mm[0]
    info["coc_limit_mm"] = coc_mm
    if geom.model == "thin_lens":
        info["hyperfocal_distance_m"] = float(
            analytic.hyperfocal_distance_m(geom.focal_length_mm, geom.f_number, coc_mm)
        )
        near, far = analytic.depth_of_field_m(
            geom.focal_length_mm, geom.f_number, geom.focus_distance_m, coc_mm
        )
        info["depth_of_field_m"] = {"near": float(near), "far": float(far)}
    else:
        info["hyperfocal_distance_m"] = None
        info["depth_of_field_m"] = None
    objects = []
    for i, obj in enumerate(loaded.scene.objects):
        center = obj.transform.translate if obj.type == "mesh" else obj.center
        depth = float(geom.depth_m(np.asarray([center]))[0])
        entry = {"index": i, "type": obj.type, "name": obj.name, "depth_m": depth}
        if depth > 0:
            entry["pixel_uv"] = geom.project(np.asarray([center]))[0].tolist()
            entry["coc_px"] = float(geom.coc_px(depth))
        else:
            entry["pixel_uv"] = None
            entry["coc_px"] = None
        objects.append(entry)
    info["objects"] = objects
    return info
