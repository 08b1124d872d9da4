"""The one place Mitsuba scene dictionaries are built from a validated scene."""

from __future__ import annotations

import json

import numpy as np

from lenssim.camera.geometry import CameraGeometry
from lenssim.camera.plugin import PLUGIN_NAME
from lenssim.optics.analytic import DISTORTION_KEYS
from lenssim.scene.loader import LoadedScene
from lenssim.scene.schema import spectral_values
from lenssim.units import MM2_PER_M2, MM_PER_M


def _mi():
    import mitsuba as mi

    return mi


def _spectrum(rgb) -> dict:
    """A flat spectrum for grey values (exact in spectral variants), else an RGB one; a
    :class:`~lenssim.scene.schema.Spectral` becomes a tabulated spectrum."""
    if not isinstance(rgb, list):
        return {"type": "spectrum", "value": spectral_values(rgb)}
    if rgb[0] == rgb[1] == rgb[2]:
        return {"type": "uniform", "value": float(rgb[0])}
    return {"type": "rgb", "value": [float(c) for c in rgb]}


def _frame(normal, width_hint=None) -> np.ndarray:
    """Columns (width axis, height axis, normal) for a planar shape; see the scene format."""
    n = np.asarray(normal, dtype=float)
    n /= np.linalg.norm(n)
    ref = np.array([1.0, 0.0, 0.0])
    w = ref - n * (ref @ n)
    if np.linalg.norm(w) < 1e-9:  # normal along x: width runs along world +z
        ref = np.array([0.0, 0.0, 1.0])
        w = ref - n * (ref @ n)
    w /= np.linalg.norm(w)
    h = np.cross(n, w)
    return np.stack([w, h, n], axis=1)


def _affine(linear: np.ndarray, translate) -> object:
    m = np.eye(4)
    m[:3, :3] = linear
    m[:3, 3] = np.asarray(translate, dtype=float)
    return _mi().ScalarTransform4f(m.tolist())


def _rotation_matrix(axis, angle_deg: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a /= np.linalg.norm(a)
    th = np.radians(angle_deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * (k @ k)


def _bsdf(obj, loaded: LoadedScene) -> dict:
    if getattr(obj, "bsdf", None) is not None:  # a Mitsuba plugin, checked while loading
        from lenssim.scene.mitsuba_xml import _resolved_filenames, bsdf_plugin_dict

        return _resolved_filenames(bsdf_plugin_dict(obj.bsdf), loaded.resolve_path)
    refl = obj.reflectance
    if refl is None:
        refl = [0.0] * 3 if obj.emission is not None else [0.5] * 3
    if isinstance(refl, list) or hasattr(refl, "scale"):
        return {"type": "diffuse", "reflectance": _spectrum(refl)}
    if hasattr(refl, "checkerboard"):
        cb = refl.checkerboard
        nu, nv = cb.squares
        # Mitsuba's checkerboard has two squares per unit of uv; uv spans [0, 1] over a shape.
        tex = {
            "type": "checkerboard",
            "color0": _spectrum(cb.colors[0]),
            "color1": _spectrum(cb.colors[1]),
            "to_uv": _mi().ScalarTransform4f().scale([nu / 2.0, nv / 2.0, 1.0]),
        }
        return {"type": "diffuse", "reflectance": tex}
    bitmap = {"type": "bitmap", "filename": str(loaded.resolve_path(refl.image))}
    if obj.type == "rectangle":
        # Mitsuba puts the image's top row at v = 0, the rectangle's −height edge: flip v so the
        # top of the image lies along +height (up in the image of a camera facing the normal).
        bitmap["to_uv"] = _mi().ScalarTransform4f().translate([0, 1, 0]).scale([1, -1, 1])
    return {"type": "diffuse", "reflectance": bitmap}


def _shape(obj, loaded: LoadedScene) -> dict:
    if obj.type == "sphere":
        d = {"type": "sphere", "center": [float(c) for c in obj.center], "radius": float(obj.radius)}
    elif obj.type == "rectangle":
        frame = _frame(obj.normal)
        scale = np.diag([obj.size[0] / 2.0, obj.size[1] / 2.0, 1.0])
        d = {"type": "rectangle", "to_world": _affine(frame @ scale, obj.center)}
    elif obj.type == "disk":
        frame = _frame(obj.normal)
        d = {"type": "disk", "to_world": _affine(frame @ np.diag([obj.radius] * 2 + [1.0]), obj.center)}
    elif obj.type == "cube":
        rot = np.eye(3) if obj.rotate is None else _rotation_matrix(obj.rotate.axis, obj.rotate.angle_deg)
        d = {"type": "cube", "to_world": _affine(rot @ np.diag(np.asarray(obj.size) / 2.0), obj.center)}
    else:  # mesh
        tr = obj.transform
        scale = np.diag([tr.scale] * 3 if isinstance(tr.scale, float | int) else tr.scale)
        rot = np.eye(3) if tr.rotate is None else _rotation_matrix(tr.rotate.axis, tr.rotate.angle_deg)
        path = loaded.resolve_path(obj.file)
        d = {
            "type": path.suffix.lower().lstrip("."),
            "filename": str(path),
            "to_world": _affine(rot @ scale, tr.translate),
            "face_normals": bool(obj.face_normals),
        }
    d["bsdf"] = _bsdf(obj, loaded)
    if obj.emission is not None:
        d["emitter"] = {"type": "area", "radiance": _spectrum(obj.emission)}
    return d


def _light(light) -> dict:
    mi = _mi()
    if light.type == "constant":
        return {"type": "constant", "radiance": _spectrum(light.radiance)}
    if light.type == "point":
        return {
            "type": "point",
            "position": [float(c) for c in light.position],
            "intensity": _spectrum(light.intensity),
        }
    if light.type == "directional":
        return {
            "type": "directional",
            "direction": [float(c) for c in light.direction],
            "irradiance": _spectrum(light.irradiance),
        }
    up = [0.0, 1.0, 0.0]
    axis = np.subtract(light.look_at, light.position)
    if np.linalg.norm(np.cross(axis, up)) < 1e-9 * np.linalg.norm(axis):
        up = [1.0, 0.0, 0.0]
    d = {
        "type": "spot",
        "to_world": mi.ScalarTransform4f().look_at(origin=light.position, target=light.look_at, up=up),
        "intensity": _spectrum(light.intensity),
        "cutoff_angle": float(light.cutoff_angle_deg),
    }
    if light.beam_width_deg is not None:
        d["beam_width"] = float(light.beam_width_deg)
    return d


def camera_to_world(geom: CameraGeometry) -> np.ndarray:
    """4×4 camera-to-world matrix: columns are the camera axes in world, then the centre."""
    m = np.eye(4)
    m[:3, :3] = geom.R.T
    m[:3, 3] = geom.center_m
    return m


def spectral_film_dict(width: int, height: int, curves, rfilter: str = "box") -> dict:
    """A Mitsuba ``specfilm`` whose three channels R, G, B respond with ``curves``.

    ``curves`` is ``(wavelengths_nm, values (n, 3))``. The film renders ∫ L(λ)·S_c(λ) dλ with no
    normalisation, and the sensor samples wavelengths in proportion to S_R + S_G + S_B.
    """
    wl, values = curves
    film = {
        "type": "specfilm",
        "width": int(width),
        "height": int(height),
        "rfilter": {"type": rfilter},
        "component_format": "float32",
        "sample_border": False,
    }
    for c, name in enumerate(("red", "green", "blue")):  # insertion order is the channel order
        film[name] = {
            "type": "spectrum",
            "value": [(float(w), float(v)) for w, v in zip(wl, values[:, c], strict=True)],
        }
    return film


def sensor_dict(geom: CameraGeometry, loaded: LoadedScene, spp: int, film_curves=None) -> dict:
    """The ``lenssim_camera`` sensor (with its film and sampler) for a scene.

    ``film_curves`` (wavelengths, 3 response curves) selects a spectral ``specfilm``."""
    mi = _mi()
    settings = loaded.scene.render
    w, h = geom.resolution
    K = geom.K
    fresnel = loaded.scene.camera.diffraction == "fresnel"
    return {
        "type": PLUGIN_NAME,
        "model": geom.model,
        "radiometry": geom.radiometry,
        "fx": float(K[0, 0]),
        "fy": float(K[1, 1]),
        "cx": float(K[0, 2]),
        "cy": float(K[1, 2]),
        "skew": float(K[0, 1]),
        "image_distance_m": geom.image_distance_mm / MM_PER_M,
        # Fresnel mode: the PSF holds the hole's shadow, so rays go through its centre; the
        # irradiance still counts the hole's area.
        "aperture_radius_m": 0.0 if fresnel else geom.aperture_radius_mm / MM_PER_M,
        "irradiance_area_m2": geom.aperture_area_mm2 / MM2_PER_M2 if fresnel else 0.0,
        "focus_distance_m": float(geom.focus_distance_m or 0.0),
        "reference_depth_m": float(geom.reference_depth_m or 0.0),
        **{f"distortion_{k}": float(c) for k, c in zip(DISTORTION_KEYS, geom.distortion, strict=False)},
        **{f"fisheye_k{i + 1}": float(c) for i, c in enumerate(geom.fisheye or ())},
        "to_world": mi.ScalarTransform4f(camera_to_world(geom).tolist()),
        "blades": int(geom.blades),
        "blade_rotation_deg": float(geom.blade_rotation_deg),
        "aperture_mask": geom.aperture_mask or "",
        "stop_count": len(geom.stops),
        **{
            key: value
            for i, (diameter_mm, distance_mm) in enumerate(geom.stops)
            for key, value in (
                (f"stop{i}_radius_m", diameter_mm / 2.0 / MM_PER_M),
                (f"stop{i}_distance_m", distance_mm / MM_PER_M),
            )
        },
        "film": film_dict(w, h, settings.filter)
        if film_curves is None
        else spectral_film_dict(w, h, film_curves, settings.filter),
        "sampler": {"type": settings.sampler, "sample_count": int(spp), "seed": int(settings.seed)},
        **time_props(geom, loaded),
        **lens_props(geom),
    }


def lens_props(geom: CameraGeometry) -> dict:
    """A lens_system camera's prescription for the plugin (JSON: surfaces, focus, index tables)."""
    if geom.lens is None:
        return {}
    from lenssim.optics.analytic import RGB_WAVELENGTHS_NM  # not diffraction: it imports scipy

    return {
        "lens_json": json.dumps(geom.lens.plugin_data(RGB_WAVELENGTHS_NM)),
        "lens_unit_m": 1.0 / MM_PER_M,
    }


def time_props(geom: CameraGeometry, loaded: LoadedScene) -> dict:
    """The plugin's time properties (none for a scene where nothing moves).

    Mitsuba draws a ray's time uniformly in [shutter_open, shutter_close] = [0, 1]; the plugin maps
    it into the ray's row interval and the current slice (``lenssim/camera/motion.py``)."""
    from lenssim.camera.motion import plan_time

    plan = plan_time(loaded.scene, geom)
    if not plan.timed:
        return {}
    cam = plan.camera
    return {
        "timed": True,
        "shutter_open": 0.0,
        "shutter_close": 1.0,
        "exposure_s": float(plan.shutter.exposure_s),
        "readout_s": float(plan.shutter.readout_s),
        "readout_bottom_to_top": bool(plan.shutter.bottom_to_top),
        **{f"camera_omega_{a}_rad_s": float(cam.angular_velocity_rad_s[i]) for i, a in enumerate("xyz")},
        **{f"camera_velocity_{a}_m_s": float(cam.velocity_m_s[i]) for i, a in enumerate("xyz")},
    }


def object_key(index: int, obj) -> str:
    """The key of ``scene.objects[index]`` in the Mitsuba scene (and in ``mi.traverse``)."""
    return f"object_{index:03d}_{obj.type}"


def film_dict(width: int, height: int, rfilter: str = "box") -> dict:
    return {
        "type": "hdrfilm",
        "width": int(width),
        "height": int(height),
        "rfilter": {"type": rfilter},
        "pixel_format": "rgb",
        "component_format": "float32",
        "sample_border": False,
    }


def integrator_dict(loaded: LoadedScene) -> dict:
    r = loaded.scene.render
    if r.integrator == "direct":
        return {"type": "direct"}
    return {"type": "path", "max_depth": int(r.max_depth)}


def world_dict(loaded: LoadedScene) -> dict:
    """Shapes and lights of the scene, keyed for ``mi.load_dict`` (no sensor, no integrator)."""
    out: dict = {}
    for i, obj in enumerate(loaded.scene.objects):
        out[object_key(i, obj)] = _shape(obj, loaded)
    for i, light in enumerate(loaded.scene.lights):
        out[f"light_{i:03d}_{light.type}"] = _light(light)
    return out


def scene_dict(
    geom: CameraGeometry, loaded: LoadedScene, spp: int, sensor: dict | None = None, film_curves=None
) -> dict:
    """The complete Mitsuba scene dictionary; ``sensor`` replaces the lenssim camera if given."""
    d = {"type": "scene", "integrator": integrator_dict(loaded)}
    d["sensor"] = sensor if sensor is not None else sensor_dict(geom, loaded, spp, film_curves)
    d.update(world_dict(loaded))
    if loaded.scene.mitsuba_scene is not None:
        # The XML's shapes, emitters and integrator, with this camera and world in its units.
        from lenssim.scene.mitsuba_xml import with_base_scene

        d = with_base_scene(d, loaded)
    return d
