"""The Python API: load a scene, override parameters, render to numpy, write the output folder.

Examples
--------
In a notebook::

    import lenssim
    scene = lenssim.load_scene("scenes/depth_of_field.yaml", overrides=["camera.f_number=4"])
    result = lenssim.render(scene)          # result.image: H×W×3 float32, W/m²
    lenssim.scene_info(scene)["hyperfocal_distance_m"]
    lenssim.write_outputs(result, scene, "renders/dof_f4")
"""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from lenssim.camera.geometry import CameraGeometry
from lenssim.io import atomic_output_dir, write_exr, write_meta_json, write_png, write_png_pixels
from lenssim.optics import analytic
from lenssim.scene.loader import LoadedScene, load_scene, scene_from_data

__all__ = ["load_scene", "scene_from_data", "render", "write_outputs", "scene_info", "versions"]


def versions() -> dict[str, str]:
    """Versions of lenssim and of everything that shapes its numbers."""
    out = {"python": platform.python_version()}
    for pkg in ("lenssim", "mitsuba", "drjit", "numpy", "colour-science", "OpenEXR", "pydantic"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def render(scene, overrides=(), variant: str | None = None, sensor: dict | None = None):
    """Render a scene (a :class:`LoadedScene`, a file path or a mapping) to a ``RenderResult``.

    ``overrides`` are ``key.path=value`` strings as on the command line.
    """
    from lenssim.rendering.renderer import render as _render

    if isinstance(scene, str | Path):
        scene = load_scene(scene, overrides)
    elif isinstance(scene, dict):
        scene = scene_from_data(scene, overrides=overrides)
    elif overrides:
        scene = scene_from_data(
            _raw(scene), source=scene.source, base_dir=scene.base_dir, overrides=overrides, name=scene.name
        )
    return _render(scene, variant=variant, sensor=sensor)


def _raw(loaded: LoadedScene) -> dict:
    return loaded.scene.model_dump(mode="python", exclude_unset=True)


def camera_record(geom: CameraGeometry) -> dict:
    """The camera numbers recorded in ``meta.json`` and ``lenssim info``."""
    fov_x, fov_y = geom.fov_deg
    return {
        "model": geom.model,
        "K": geom.K.tolist(),
        "R": geom.R.tolist(),
        "t": geom.t.tolist(),
        "camera_center_m": geom.center_m.tolist(),
        "resolution": list(geom.resolution),
        "pixel_pitch_mm": geom.pixel_pitch_mm[0],
        "pixel_pitch_xy_mm": list(geom.pixel_pitch_mm),
        "sensor_size_mm": list(geom.sensor_size_mm),
        "focal_length_mm": geom.focal_length_mm,
        "image_distance_mm": geom.image_distance_mm,
        "fov_deg": {"x": fov_x, "y": fov_y},
        "f_number": geom.f_number,
        "focus_distance_m": geom.focus_distance_m,
        "aperture_diameter_mm": geom.aperture_diameter_mm,
        "radiometry": geom.radiometry,
        "aperture": {
            "blades": geom.blades,
            "rotation_deg": geom.blade_rotation_deg,
            "mask": geom.aperture_mask,
            "area_mm2": geom.aperture_area_mm2,
            "nominal_area_mm2": geom.nominal_area_mm2,
            "light_fraction": geom.light_fraction,
            "light_loss_stops": float(-np.log2(geom.light_fraction)) if geom.light_fraction > 0 else None,
        },
        "vignetting": vignetting_record(geom),
    }


def vignetting_record(geom: CameraGeometry) -> list[dict]:
    """Per front stop: where it starts to vignette and where the image goes black (field angles)."""
    conjugate_mm = geom.focus_distance_m * 1000.0 if geom.model == "thin_lens" else -geom.image_distance_mm
    out = []
    for diameter_mm, distance_mm in geom.stops:
        onset, black = analytic.vignetting_field_angles_deg(
            geom.aperture_radius_mm, diameter_mm / 2, distance_mm, conjugate_mm
        )
        out.append(
            {
                "stop_diameter_mm": diameter_mm,
                "stop_distance_mm": distance_mm,
                "onset_field_angle_deg": onset,
                "black_field_angle_deg": black,
            }
        )
    return out


#: Files lenssim writes into an output folder; a folder holding anything else is never replaced.
OUTPUT_FILES = frozenset({"image.exr", "image.png", "meta.json", "raw.exr", "raw.png", "demosaiced.exr"})


def check_output_dir(out_dir: str | Path) -> str | None:
    """Why ``out_dir`` must not be replaced by a render's outputs, or None if it may be.

    It may be if it does not exist, is empty, or holds only files lenssim writes (a previous
    render): replacing the folder is how outputs are written atomically, so anything else in it
    would be deleted.
    """
    out = Path(out_dir)
    if not out.exists():
        return None
    if not out.is_dir():
        return f"{out} is a file; expected a folder for image.exr, image.png and meta.json"
    others = sorted(p.name for p in out.iterdir() if p.name not in OUTPUT_FILES)
    if others:
        shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
        return f"{out} holds files lenssim did not write ({shown}); choose an empty or new folder"
    return None


def write_outputs(result, loaded: LoadedScene, out_dir: str | Path | None = None) -> Path:
    """Write ``image.exr``, ``image.png`` and ``meta.json`` atomically into ``out_dir``.

    The default folder is ``renders/<name>/``. The previous contents survive any failure.
    """
    out = Path(out_dir) if out_dir is not None else Path("renders") / loaded.name
    problem = check_output_dir(out)
    if problem:
        raise ValueError(problem)
    geom = result.geometry
    vers = versions()
    cam = camera_record(geom)
    header = {
        "lenssim:K": geom.K,
        "lenssim:pixel_pitch_mm": float(geom.pixel_pitch_mm[0]),
        "lenssim:focal_length_mm": float(geom.focal_length_mm),
        "lenssim:image_distance_mm": float(geom.image_distance_mm),
        "lenssim:f_number": float(geom.f_number) if geom.f_number is not None else 0.0,
        "lenssim:focus_distance_m": float(geom.focus_distance_m) if geom.focus_distance_m else 0.0,
        "lenssim:aperture_diameter_mm": float(geom.aperture_diameter_mm),
        "lenssim:model": geom.model,
        "lenssim:radiometry": geom.radiometry,
        "lenssim:units": _units(geom, getattr(result, "spectral_film", False)),
        "lenssim:spp": int(result.spp),
        "lenssim:seed": int(result.seed),
        "lenssim:variant": result.variant,
        "lenssim:scene_name": loaded.name,
        "lenssim:versions": vers,
    }
    sensor = getattr(result, "sensor", None)
    with atomic_output_dir(out) as tmp:
        write_exr(tmp / "image.exr", result.image, header)
        if sensor is None:
            scale = write_png(tmp / "image.png", result.image)
        else:
            scale = _write_sensor_outputs(tmp, sensor, header)
        meta = {
            "aperture": cam["aperture"],
            "vignetting": cam["vignetting"],
            **{
                k: cam[k]
                for k in (
                    "K",
                    "resolution",
                    "pixel_pitch_mm",
                    "image_distance_mm",
                    "fov_deg",
                    "aperture_diameter_mm",
                    "focal_length_mm",
                    "f_number",
                    "focus_distance_m",
                )
            },
            "spp": result.spp,
            "seed": result.seed,
            "variant": result.variant,
            "versions": vers,
            "render_seconds": result.render_seconds,
            "passes": result.passes,
            "units": _units(geom, getattr(result, "spectral_film", False)),
            "camera": cam,
            "png_exposure": {
                "rule": "linear image × scale, scale = 1 / 99th-percentile luminance, clipped to "
                "[0, 1], sRGB-encoded (colour.cctf_encoding), 8 bit",
                "scale": scale,
            },
            **(
                {"sensor": sensor.info, "pipeline_seconds": result.pipeline_seconds}
                if sensor is not None
                else {}
            ),
            "source": loaded.source,
            "overrides": loaded.overrides,
            "scene": loaded.resolved(),
        }
        write_meta_json(tmp / "meta.json", meta)
    return out


def _write_sensor_outputs(folder: Path, sensor, header: dict) -> float:
    """raw.exr (Y, DN), raw.png (the mosaic in its filter colours), demosaiced.exr (camera RGB,
    black level subtracted, DN) and image.png (the processed sRGB image)."""
    from lenssim.pipeline.cfa import cfa_colour_image

    info = sensor.info
    raw_header = {
        **header,
        "lenssim:cfa": info["cfa"],
        "lenssim:units": "digital numbers (DN), black level included",
        "lenssim:black_level_dn": float(info["noise"]["black_level_dn"]),
    }
    write_exr(folder / "raw.exr", sensor.raw_dn, raw_header)
    black = float(info["noise"]["black_level_dn"])
    if sensor.raw_dn.ndim == 2:
        shown = cfa_colour_image(sensor.raw_dn - black, info["cfa"])
    else:
        shown = sensor.raw_dn - black
    write_png(folder / "raw.png", np.maximum(shown, 0.0))
    write_exr(
        folder / "demosaiced.exr",
        sensor.camera_rgb,
        {**header, "lenssim:units": "camera RGB, DN above black level", "lenssim:demosaic": info["demosaic"]},
    )
    write_png_pixels(
        folder / "image.png",
        sensor.srgb8,
        {
            "lenssim:exposure_scale": repr(info["srgb_exposure_scale"]),
            "lenssim:exposure_rule": "processed sRGB: XYZ → linear sRGB × 1/99th-percentile luminance",
        },
    )
    return info["srgb_exposure_scale"]


def _units(geom: CameraGeometry, spectral_film: bool = False) -> str:
    if spectral_film:
        return (
            "spectral film: per channel the integral of E(lambda) * eta_c(lambda) * lambda_nm over lambda "
            "(E in W m^-2 nm^-1, eta_c the quantum efficiency); x 1e-9/(h c) gives photoelectrons m^-2 s^-1"
        )
    if geom.radiometry == "radiance":
        return "radiance W m^-2 sr^-1 (ray weight 1)"
    if geom.model == "pinhole" and geom.aperture_diameter_mm == 0:
        return "relative irradiance L cos^4(theta) (ideal pinhole)"
    return "sensor irradiance W m^-2"


def scene_info(loaded: LoadedScene) -> dict:
    """Derived quantities of a scene without rendering (what ``lenssim info`` prints).

    Depth of field and hyperfocal distance use an acceptable blur of one pixel pitch.
    """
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
