"""The output folder of a render: what goes in it, and the one record its metadata comes from.

A render writes ``image.exr``, ``image.png`` and ``meta.json`` (plus ``raw.exr``, ``raw.png`` and
``demosaiced.exr`` with a sensor pipeline) into one folder, atomically and only where nothing but a
previous lenssim output would be replaced (:mod:`lenssim.io.atomic`, ``docs/outputs.md``).

``meta.json`` *is* :func:`output_record`; every EXR header attribute is read from that record
through :data:`EXR_HEADER_FROM_RECORD`, so the two cannot disagree. Their key and attribute names
are a contract with readers of old renders (``tests/io``, ``tests/test_outputs.py`` pin them).

No mitsuba or drjit here: a render result is read through its attributes only.
"""

from __future__ import annotations

import errno
import functools
import os
import platform
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lenssim.io.atomic import (
    OUTPUT_FILES,
    OutputDirError,
    atomic_output_dir,
    check_replaceable,
    probe_output_dir,
    wait_staged_fsyncs,
)
from lenssim.io.exr import write_exr
from lenssim.io.meta import write_meta_json
from lenssim.io.png import EXPOSURE_RULE, preview_scale, write_mosaic_png, write_png, write_png_pixels
from lenssim.optics import analytic
from lenssim.units import MM_PER_M

if TYPE_CHECKING:
    from concurrent.futures import Future

    from lenssim.camera.geometry import CameraGeometry
    from lenssim.scene.loader import LoadedScene

__all__ = [
    "EXR_HEADER_FROM_RECORD",
    "OUTPUT_FILES",
    "OutputError",
    "camera_record",
    "check_output_dir",
    "exr_header",
    "output_record",
    "probe_output_dir",
    "versions",
    "vignetting_record",
    "write_outputs",
]


class OutputError(OutputDirError):
    """Outputs that could not be written (a full disk, a refused folder); the message is one line."""


def versions() -> dict[str, str]:
    """Versions of lenssim and of everything that shapes its numbers."""
    return dict(_versions())


#: The distributions whose versions a record holds, each with the module whose ``__version__``
#: is that distribution's version (tests/io/test_versions.py checks each against
#: importlib.metadata).
VERSION_MODULES = {
    "lenssim": "lenssim",
    "mitsuba": "mitsuba",
    "drjit": "drjit",
    "numpy": "numpy",
    "colour-science": "colour",
    "OpenEXR": "OpenEXR",
}


@functools.cache
def _versions() -> dict[str, str]:
    # Once per process (a sweep writes many records), and without importlib.metadata where it
    # can: its import (email, zipfile, csv, ...) and six lookups cost 25-40 ms of a small render.
    # An imported module says its own version; one not imported (colour-science in a render
    # without spectra or pipeline) is read from the name of its installed .dist-info folder.
    out = {"python": platform.python_version()}
    for dist, module in VERSION_MODULES.items():
        mod = sys.modules.get(module)
        found = getattr(mod, "__version__", None) if mod is not None else None
        out[dist] = found if isinstance(found, str) else None
    missing = [dist for dist, found in out.items() if found is None]
    found_in_folders = _dist_info_versions(missing) if missing else {}
    for dist in missing:
        found = found_in_folders.get(dist)
        out[dist] = found if found is not None else _metadata_version(dist)
    return out


def _dist_info_versions(dists: list[str]) -> dict[str, str]:
    """The version in the name of each distribution's ``<name>-<version>.dist-info`` folder, the
    first on ``sys.path`` (as importlib.metadata finds it); those without one are left out."""
    stems = {dist.replace("-", "_").replace(".", "_").lower() + "-": dist for dist in dists}
    found: dict[str, str] = {}
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:  # a zip file or a missing folder on sys.path
            continue
        for name in names:
            if name.endswith(".dist-info"):
                stem = name.lower().split("-", 1)[0] + "-"
                if stem in stems and stems[stem] not in found:
                    found[stems[stem]] = name[len(stem) : -len(".dist-info")]
        if len(found) == len(stems):
            break
    return found


def _metadata_version(dist: str) -> str:
    """importlib.metadata's answer (an egg or zip install), or "unknown"."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "unknown"


def fisheye_circle_record(geom: CameraGeometry) -> dict | None:
    """A fisheye's image circle r = f·θ_d(90°) beside the frame's reach (docs/scene-format.md):
    ``fov_deg`` stops at 180°, film points beyond the circle get no light."""
    if geom.model != "fisheye":
        return None
    from lenssim.optics import analytic

    w, h = geom.resolution
    fx, fy = float(geom.K[0, 0]), float(geom.K[1, 1])
    circle = float(analytic.fisheye_distort_angle(np.pi / 2, geom.fisheye))
    edge = (w / (2 * fx), h / (2 * fy))
    corner = float(np.hypot(*edge))
    return {
        "theta_d_90deg_rad": circle,
        "radius_px": [fx * circle, fy * circle],
        "theta_d_edge_rad": list(edge),
        "theta_d_corner_rad": corner,
        "frame_beyond_circle": corner > circle,
    }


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
        "fisheye_image_circle": fisheye_circle_record(geom),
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
        # Geometric models (docs/scene-format.md): OpenCV's order of the coefficients.
        "distortion": dict(zip(analytic.DISTORTION_KEYS, geom.distortion, strict=True))
        if geom.distortion
        else None,
        "fisheye": dict(zip(("k1", "k2", "k3", "k4"), geom.fisheye, strict=True)) if geom.fisheye else None,
        "view_width_m": geom.view_width_m,
        "reference_depth_m": geom.reference_depth_m if geom.model == "weak_perspective" else None,
        # Model lens_system: paraxial first-order data at the reference wavelength, the sensor
        # distance after focusing and the resolved prescription (lenssim/optics/lens_trace.py).
        "lens": geom.lens.record(*geom.sensor_size_mm) if geom.lens is not None else None,
    }


def vignetting_record(geom: CameraGeometry) -> list[dict]:
    """Per front stop: where it starts to vignette and where the image goes black (field angles)."""
    conjugate_mm = geom.focus_distance_m * MM_PER_M if geom.model == "thin_lens" else -geom.image_distance_mm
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


def units_label(geom: CameraGeometry, spectral_film: bool = False) -> str:
    """What the numbers of ``image.exr`` are, in words with units."""
    if spectral_film:
        return (
            "spectral film: per channel the integral of E(lambda) * eta_c(lambda) * lambda_nm over lambda "
            "(E in W m^-2 nm^-1, eta_c the quantum efficiency); x 1e-9/(h c) gives photoelectrons m^-2 s^-1"
        )
    if geom.radiometry == "radiance":
        return "radiance W m^-2 sr^-1 (ray weight 1)"
    if geom.model == "pinhole" and geom.aperture_diameter_mm == 0:
        return "relative irradiance L cos^4(theta) (ideal pinhole)"
    if geom.model == "fisheye":
        return "relative irradiance L cos(theta) sin(theta) / (theta_d theta_d') (ideal fisheye)"
    if geom.parallel:
        return "relative irradiance L (parallel projection: a telecentric view, the same for every pixel)"
    return "sensor irradiance W m^-2"


def check_output_dir(out_dir: str | Path) -> str | None:
    """Why ``out_dir`` must not be replaced by a render's outputs, or None if it may be.

    It may be if it does not exist, is empty, or is a complete previous output (its ``.lenssim``
    marker lists exactly its files, with their sizes); see :func:`lenssim.io.atomic.check_replaceable`.
    """
    return check_replaceable(out_dir)


def output_record(result: Any, loaded: LoadedScene, png_scale: float | None = None) -> dict:
    """The one record of a render: written as ``meta.json``, and the source of every EXR attribute.

    Parameters
    ----------
    result
        A :class:`lenssim.rendering.renderer.RenderResult`.
    loaded
        The :class:`lenssim.scene.loader.LoadedScene` it was rendered from.
    png_scale
        The preview's exposure factor when the caller chose it (a sweep's shared exposure);
        None applies the automatic rule.
    """
    geom = result.geometry
    cam = camera_record(geom)
    sensor = getattr(result, "sensor", None)
    if sensor is None and png_scale is not None:
        scale = float(png_scale)
        rule = "explicit (a series' shared exposure: the automatic rule over all its images)"
    elif sensor is None:
        scale = preview_scale(result.image)
        rule = EXPOSURE_RULE.format(percentile=99.0)
    else:
        scale = sensor.info["srgb_exposure_scale"]
        rule = "processed sRGB: XYZ → linear sRGB × 1/99th-percentile luminance"
    record = {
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
        **({"spp_rendered": result.spp_rendered} if getattr(result, "spp_rendered", None) else {}),
        "seed": result.seed,
        "variant": result.variant,
        "versions": versions(),
        "render_seconds": result.render_seconds,
        "passes": result.passes,
        **({"tiles": result.tiles} if getattr(result, "tiles", None) else {}),
        "units": units_label(geom, getattr(result, "spectral_film", False)),
        "camera": cam,
        "png_exposure": {
            "rule": "linear image × scale, scale = 1 / 99th-percentile luminance, clipped to "
            "[0, 1], sRGB-encoded (colour.cctf_encoding), 8 bit",
            "png_rule": rule,
            "scale": scale,
        },
        **(
            {"sensor": sensor.info, "pipeline_seconds": result.pipeline_seconds} if sensor is not None else {}
        ),
        "time": _time_record(result, loaded),
        **({"aovs": _aov_record(result)} if getattr(result, "aovs", None) else {}),
        "scene_name": loaded.name,
        "source": loaded.source,
        "overrides": loaded.overrides,
        **({"derived": loaded.derived} if loaded.derived else {}),
        "scene": loaded.resolved(),
    }
    return record


def _aov_record(result: Any) -> dict:
    """What ``aovs.exr`` holds (``render.aovs``; :mod:`lenssim.rendering.aovs`)."""
    return {
        "file": "aovs.exr",
        "channels": sorted(result.aovs),
        "depth": "depth.Z_m: camera-frame z (m) of the hit point, mean over the pixel's hits; inf: no hit",
        "normal": "normal.X/Y/Z: world-space shading normal, mean over the pixel's hits; 0: no hit",
        "coverage": "fraction of the pixel's samples that hit a surface, of those that leave the "
        "camera: a lens_system ray the lens blocks is counted neither as a hit nor as a miss",
    }


def _time_record(result: Any, loaded: LoadedScene) -> dict:
    """Exposure interval, shutter, motion and time slices (``lenssim/camera/motion.py``)."""
    from lenssim.camera.motion import plan_time

    plan = getattr(result, "time", None)
    return (plan if plan is not None else plan_time(loaded.scene, result.geometry)).record()


def _zero_if_none(x) -> float:
    return float(x) if x else 0.0


#: EXR header attribute ← (its path in :func:`output_record`, the conversion to the header type).
#: A missing value (``None``: no f-number for a pinhole) is written as 0.0, as before.
EXR_HEADER_FROM_RECORD: dict[str, tuple[tuple[str, ...], Callable[[Any], Any]]] = {
    "lenssim:K": (("K",), lambda v: np.asarray(v, dtype=np.float64)),
    "lenssim:pixel_pitch_mm": (("pixel_pitch_mm",), float),
    "lenssim:focal_length_mm": (("focal_length_mm",), float),
    "lenssim:image_distance_mm": (("image_distance_mm",), float),
    "lenssim:f_number": (("f_number",), _zero_if_none),
    "lenssim:focus_distance_m": (("focus_distance_m",), _zero_if_none),
    "lenssim:aperture_diameter_mm": (("aperture_diameter_mm",), float),
    "lenssim:model": (("camera", "model"), str),
    "lenssim:radiometry": (("camera", "radiometry"), str),
    "lenssim:units": (("units",), str),
    "lenssim:spp": (("spp",), int),
    "lenssim:seed": (("seed",), int),
    "lenssim:variant": (("variant",), str),
    "lenssim:scene_name": (("scene_name",), str),
    "lenssim:versions": (("versions",), dict),
    "lenssim:shutter": (("time", "shutter", "type"), str),
    "lenssim:time_slices": (("time", "time_slices"), int),
    "lenssim:time": (("time",), dict),
}


def _at(record: dict, path: tuple[str, ...]) -> Any:
    value: Any = record
    for key in path:
        value = value[key]
    return value


def exr_header(record: dict) -> dict[str, Any]:
    """The EXR header attributes of ``image.exr``, each read from the record."""
    return {attr: convert(_at(record, path)) for attr, (path, convert) in EXR_HEADER_FROM_RECORD.items()}


def _needed_bytes(result: Any) -> int:
    """An upper estimate of the folder's size: uncompressed float32 EXRs, 8-bit PNGs, 1 MB of JSON."""
    h, w = result.image.shape[:2]
    total = result.image.size * 4 + h * w * 3 + 2**20
    sensor = getattr(result, "sensor", None)
    if sensor is not None:
        total += sensor.raw_dn.size * 4 + sensor.camera_rgb.size * 4 + h * w * 3
    return int(total)


def _mb(n: int) -> str:
    """A size for a message: MB, or kB below 1 MB (a nearly full disk is not "0.0 MB free")."""
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB"


#: Threads that encode, write and fsync the files of one output folder side by side: zlib,
#: OpenEXR, hashlib, numpy and fsync release the GIL, so one file's fsync overlaps the next one's
#: encoding (benchmarks/bench_startup.py --writing, docs/outputs.md). 1: one file at a time.
#: One by default: on the shared 2-core machine it was measured on, 2 or 3 threads cost 10-15 %
#: more CPU for no shorter wall time; a machine with idle cores may set more.
WRITE_THREADS = 1


class _Writer:
    """Writes the files into the staging folder, up to :data:`WRITE_THREADS` at once; a failure
    names the file in one line (the first failing file in the order they were asked for).

    Used as a context manager inside :func:`lenssim.io.atomic.atomic_output_dir`'s block: leaving
    it waits for every file, so that no thread writes into the staging folder once the block ends
    (an interrupt included: files not yet started are cancelled, running ones finish first).
    """

    def __init__(self, staging: Path, shown: Path, needed: int, threads: int | None = None):
        self.staging, self.shown, self.needed = staging, shown, needed
        threads = WRITE_THREADS if threads is None else threads
        self._pool = None
        if threads > 1:  # concurrent.futures (and logging) only where files are written side by side
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(threads, thread_name_prefix="lenssim-write")
        self._jobs: list[tuple[str, Future]] = []

    def __call__(self, name: str, write: Callable[[Path], Any]) -> None:
        if self._pool is None:
            self._run(name, write)
        else:
            self._jobs.append((name, self._pool.submit(self._run, name, write)))

    def _run(self, name: str, write: Callable[[Path], Any]) -> None:
        try:
            write(self.staging / name)
        except OSError as exc:
            raise OutputError(self._message(name, exc)) from None

    def __enter__(self) -> _Writer:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if self._pool is not None:
            # Wait for every file even when one failed or the main thread was interrupted.
            self._pool.shutdown(wait=True, cancel_futures=kind is not None)
            if kind is None:
                for _name, job in self._jobs:
                    job.result()  # the first failure in order, as one file at a time would raise it
        # The files' fsyncs ran in the background (lenssim.io.atomic): a failure names its file.
        failed = wait_staged_fsyncs(self.staging)
        if failed and kind is None:
            path, exc = failed[0]
            raise OutputError(self._message(path.name, exc))

    def _message(self, name: str, exc: OSError) -> str:
        target = self.shown / name
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            try:
                free = f", {_mb(shutil.disk_usage(self.staging).free)} free"
            except OSError:
                free = ""
            return (
                f"{target}: could not be written: no space left on the device (the outputs need "
                f"about {_mb(self.needed)}{free}); the folder is unchanged"
            )
        return f"{target}: could not be written ({exc.strerror or exc}); the folder is unchanged"


def _check_arrays(result: Any) -> None:
    """The images to be written: H×W×3 (the image) and finite, or nothing is written."""
    image = np.asarray(result.image)
    if image.ndim != 3 or image.shape[2] != 3 or 0 in image.shape:
        raise OutputError(
            f"write_outputs: result.image has shape {image.shape}; expected (H, W, 3), an RGB image"
        )
    sensor = getattr(result, "sensor", None)
    arrays = {"result.image": image}
    if sensor is not None:
        arrays.update(
            {f"result.sensor.{name}": getattr(sensor, name, None) for name in ("raw_dn", "camera_rgb")}
        )
    for name, values in arrays.items():
        if values is None:
            continue
        values = np.asarray(values)
        if not np.issubdtype(values.dtype, np.number):
            raise OutputError(f"write_outputs: {name} holds {values.dtype} values; expected numbers")
        bad = int(values.size - np.count_nonzero(np.isfinite(values)))
        if bad:
            raise OutputError(
                f"write_outputs: {name} holds {bad} non-finite values (NaN or inf) of {values.size}; "
                "nothing was written"
            )


def _check_args(result: Any, loaded: Any, out_dir: Any, on_installed: Any = None) -> None:
    if result is None or not all(hasattr(result, a) for a in ("image", "geometry", "spp", "seed")):
        raise TypeError(
            f"write_outputs: result must be a RenderResult (from lenssim.render), not {type(result).__name__}"
        )
    if loaded is None or not all(hasattr(loaded, a) for a in ("name", "source", "resolved")):
        raise TypeError(
            "write_outputs: loaded must be the LoadedScene the result was rendered from "
            f"(lenssim.load_scene), not {type(loaded).__name__}"
        )
    if out_dir is not None and not isinstance(out_dir, str | Path):
        raise TypeError(
            f"write_outputs: out_dir must be a path (str or Path) or None, not {type(out_dir).__name__}"
        )
    if on_installed is not None and not callable(on_installed):
        raise TypeError(
            f"write_outputs: on_installed must be callable or None, not {type(on_installed).__name__}"
        )
    if out_dir is not None and "\x00" in str(out_dir):
        raise OutputError(f"write_outputs: out_dir {str(out_dir)!r} holds a NUL character; expected a path")


def write_outputs(
    result: Any,
    loaded: LoadedScene,
    out_dir: str | Path | None = None,
    *,
    on_installed: Callable[[Path], None] | None = None,
    png_scale: float | None = None,
) -> Path:
    """Write ``image.exr``, ``image.png`` and ``meta.json`` atomically into ``out_dir``.

    Parameters
    ----------
    result
        A :class:`lenssim.rendering.renderer.RenderResult` (from :func:`lenssim.render`).
    loaded
        The :class:`lenssim.scene.loader.LoadedScene` it was rendered from.
    out_dir
        The output folder; ``renders/<name>/`` by default. A symbolic link is followed.
    on_installed
        Called with the folder as soon as the new outputs took its name.
    png_scale
        Exposure factor of ``image.png`` (no pipeline); None: the automatic rule.

    Returns
    -------
    pathlib.Path
        The folder, as given.

    Raises
    ------
    TypeError
        For arguments of the wrong kind (``on_installed`` that is not callable included).
    OutputError
        When the folder must not be replaced (it holds files lenssim did not write) or a file
        could not be written (the message names it and, for a full disk, the space needed); for a
        path holding a NUL character, an image that is not H×W×3, or an image (or sensor output)
        holding NaN or infinite values, before anything is written. The previous contents survive
        any failure.
    """
    _check_args(result, loaded, out_dir, on_installed)
    _check_arrays(result)
    out = Path(out_dir) if out_dir is not None else Path("renders") / loaded.name
    record = output_record(result, loaded, png_scale)
    header = exr_header(record)
    sensor = getattr(result, "sensor", None)
    try:
        with atomic_output_dir(out, on_installed=on_installed) as tmp:
            with _Writer(tmp, out, _needed_bytes(result)) as write:
                if sensor is not None:  # the slowest files first: the others fill in beside them
                    _write_sensor_outputs(write, sensor, record, header)
                write("image.exr", lambda p: write_exr(p, result.image, header))
                if sensor is None:
                    # The record's scale is the preview's (the automatic rule already applied there).
                    png = record["png_exposure"]
                    rule = None if png_scale is not None else png["png_rule"]
                    write("image.png", lambda p: write_png(p, result.image, png["scale"], rule=rule))
                if getattr(result, "aovs", None):
                    from lenssim.io.aov_exr import write_aovs_exr

                    aov_units = "coverage: fraction; depth.Z_m: camera-frame z, m; normal.X/Y/Z: world, unit"
                    aov_header = {**header, "lenssim:units": aov_units}
                    write("aovs.exr", lambda p: write_aovs_exr(p, result.aovs, aov_header))
                write("meta.json", lambda p: write_meta_json(p, record))
    except OutputError:
        raise
    except OutputDirError as exc:
        raise OutputError(str(exc)) from None
    except NotADirectoryError as exc:
        raise OutputError(f"{out} is a file; expected a folder ({exc.strerror or exc})") from None
    except OSError as exc:
        raise OutputError(f"{out}: the outputs could not be installed ({exc.strerror or exc})") from None
    return out


#: How the sensor pipeline's own files are stored, chosen by measurement against the budget of
#: issue 11 (writing ≤ 25 % of the pipeline's time; benchmarks/bench_startup.py --compression,
#: docs/outputs.md): on scenes/sensor_noise.yaml at 768×512 ZIP would take raw.exr from 1.58 to
#: 1.02 MB for 16 ms more than storing it and demosaiced.exr from 4.73 to 4.53 MB for 58 ms more,
#: and zlib raw.png from 1.18 to 0.50 MB for 10 ms more (benchmarks/results_startup.json,
#: "compression": 16.8 - 1.0, 59.5 - 1.9, 11.1 - 1.0 ms), where the whole pipeline takes about
#: 230 ms; a stored byte costs 1-1.6 ns instead (hashed for the marker, written, removed), a sixth
#: of zlib's cost or less.
#: All lossless.
SENSOR_EXR_COMPRESSION = "none"
RAW_PNG_ZLIB_LEVEL = 0


def _write_sensor_outputs(write: _Writer, sensor, record: dict, header: dict) -> None:
    """raw.exr (Y, DN), raw.png (the mosaic in its filter colours), demosaiced.exr (camera RGB,
    black level subtracted, DN) and image.png (the processed sRGB image)."""
    from lenssim.pipeline.cfa import NO_CFA, pattern_channels

    info = record["sensor"]
    black = float(info["noise"]["black_level_dn"])
    raw_header = {
        **header,
        "lenssim:cfa": info["cfa"],
        "lenssim:units": "digital numbers (DN), black level included",
        "lenssim:black_level_dn": black,
    }

    def raw_preview(path: Path) -> None:
        shown = np.subtract(sensor.raw_dn, black, dtype=np.float64)
        np.maximum(shown, 0.0, out=shown)
        if shown.ndim == 2 and info["cfa"] != NO_CFA:
            # The mosaic in its filter colours (cfa_colour_image), encoded on its H×W sites.
            write_mosaic_png(path, shown, pattern_channels(info["cfa"]), level=RAW_PNG_ZLIB_LEVEL)
        else:
            write_png(path, shown)

    # The slowest first (raw.png: exposure, sRGB table), so that the quick ones fill in beside
    # it; no probe for the sensor's own files (SENSOR_EXR_COMPRESSION): it would cost 2-3 ms each.
    write("raw.png", raw_preview)
    write("raw.exr", lambda p: write_exr(p, sensor.raw_dn, raw_header, compression=SENSOR_EXR_COMPRESSION))
    png = record["png_exposure"]
    text = {"lenssim:exposure_scale": repr(png["scale"]), "lenssim:exposure_rule": png["png_rule"]}
    write("image.png", lambda p: write_png_pixels(p, sensor.srgb8, text))
    demosaiced_header = {
        **header,
        "lenssim:units": "camera RGB, DN above black level",
        "lenssim:demosaic": info["demosaic"],
        # The white-balance gains were applied to the mosaic before demosaicing (docs/pipeline.md).
        "lenssim:white_balance_applied": bool(info.get("demosaiced_white_balanced", False)),
        "lenssim:white_balance_gains": [float(g) for g in info["white_balance"]["gains"]],
    }
    write(
        "demosaiced.exr",
        lambda p: write_exr(p, sensor.camera_rgb, demosaiced_header, compression=SENSOR_EXR_COMPRESSION),
    )
