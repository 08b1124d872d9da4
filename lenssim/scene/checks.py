"""Checks across keys, on referenced files and on derived values, one function per scene section.

They run after the schema has typed the scene and before anything is rendered. None of them changes
the scene: defaults live in :mod:`lenssim.scene.schema`. Each problem is raised as the loader's
located :class:`~lenssim.scene.loader.SceneError` through ``loc.error(key_path, message)``.

The limits (see ``docs/scene-format.md``) are named constants here and in the schema.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lenssim.scene.schema import MAX_MAGNITUDE, Scene, Spectral, resolve_path, shown, spectral_values
from lenssim.units import MM2_PER_M2, MM_PER_M

if TYPE_CHECKING:
    from lenssim.scene.loader import _Locator

#: Tolerance for checking that a given R is a rotation: |RᵀR − I| and |det R − 1|.
ORTHONORMAL_TOL = 1e-6
#: Variants lenssim renders with: RGB or spectral (Mitsuba's *_mono variants have one channel).
#: Variant names lenssim renders with: RGB or spectral (optionally polarised, double precision),
#: on any backend of a standard or custom Mitsuba build; whether this build has it is checked when
#: rendering (rendering/variant.py). Monochrome variants are refused: the camera writes RGB.
VARIANT_RE = re.compile(
    r"^(auto|rgb|spectral|(scalar|llvm|llvm_ad|cuda|cuda_ad)_(rgb|spectral)(_polarized)?(_double)?)$"
)
#: Wavelengths of the visible range (nm) and how much of it a sensitivity CSV must cover.
VISIBLE_NM = (380.0, 780.0)
MIN_VISIBLE_OVERLAP_NM = 200.0
#: Smallest ratio of a sensitivity channel's peak to the strongest channel's (per unit power,
#: over 380–780 nm): a channel a million times weaker than another carries no colour signal, and
#: the film's normalisation to the strongest channel would take it towards float32's zero.
MIN_CHANNEL_PEAK_RATIO = 1e-6
#: Smallest ratio of the least to the largest singular value of the 3×N matrix of the
#: peak-normalised channels over 380–780 nm: below it the channels are (nearly) linearly
#: dependent and the ColorChecker colour-correction fit (a 3×3 solve) is singular.
MIN_CHANNEL_INDEPENDENCE = 1e-3
#: Smallest peak of a channel's film response η·λ (what Mitsuba's specfilm receives, in float32):
#: Mitsuba builds a sampling distribution per channel and finds none below float32's smallest
#: normal number (1.2·10⁻³⁸); 10⁻³⁰ leaves room for the products a render makes.
MIN_FILM_RESPONSE = 1e-30
#: Largest and smallest magnitude of a float32 (normal numbers).
FLOAT32_MAX = float(np.finfo(np.float32).max)
FLOAT32_TINY = float(np.finfo(np.float32).tiny)
#: Largest per-ray irradiance weight area·v²/|p|⁴ (≈ π/(4N²) on axis: 1000 is f/0.03, beyond any
#: lens). With every radiance ≤ 1e18 and spp ≤ 2**24 a film's float32 sums then stay finite.
MAX_IRRADIANCE_WEIGHT = 1e3
#: Image formats Mitsuba's bitmap texture reads, by suffix; the first group is opened with Pillow.
PILLOW_TEXTURES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".ppm")
MAGIC_TEXTURES = {".exr": (b"\x76\x2f\x31\x01",), ".hdr": (b"#?RADIANCE", b"#?RGBE"), ".pfm": (b"PF", b"Pf")}

Key = tuple[str | int, ...]


def file_kind_problem(path: Path) -> str | None:
    """What keeps ``path`` from being read as a regular file, in words (``"no such file"``, ``"is a
    directory"``, ``"is a FIFO, not a regular file"``, ``"is a symbolic link loop"``, ...), or None.

    It looks with ``stat`` only and never opens the path: opening a FIFO for reading would block.
    Used by the loader for the scene file and by every referenced-file check.
    """
    import errno
    import os
    import stat

    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "is a symbolic link loop"
        if exc.errno == errno.ENOENT and os.path.islink(path):
            return "is a symbolic link to a missing file"
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            return "no such file"
        return f"cannot be reached ({exc.strerror or exc})"
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "is a directory"
    if stat.S_ISFIFO(mode):
        return "is a FIFO, not a regular file"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "is a device, not a regular file"
    if stat.S_ISSOCK(mode):
        return "is a socket, not a regular file"
    return "is not a regular file"


def _referenced_file(what: str, name: str, key: Key, loc: _Locator, base_dir: Path) -> Path:
    """The resolved path of a referenced file, or a located refusal saying what it is instead."""
    path = resolve_path(base_dir, name)
    problem = file_kind_problem(path)
    if problem == "no such file":
        raise loc.error(key, f"{what} file {name!r} not found (looked in {base_dir})")
    if problem is not None:
        raise loc.error(key, f"{what} file {name!r} {problem} ({path}); expected a regular file")
    return path


def check_variant(variant: str) -> str | None:
    """The problem with a variant name (``render.variant`` or ``--variant``), or None."""
    if VARIANT_RE.match(variant):
        return None
    return (
        f"got {shown(variant)}; expected auto, rgb, spectral or a Mitsuba RGB or spectral variant such as "
        "llvm_ad_rgb (lenssim does not render *_mono variants)"
    )


def check_scene(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    """Every check, section by section, in the order a reader meets the keys."""
    check_render(scene, loc)
    check_mitsuba_scene(scene, loc, base_dir)
    check_camera(scene, loc)
    check_camera_model(scene, loc)
    check_lens(scene, loc, base_dir)
    check_sensor(scene, loc, base_dir)
    check_aperture(scene, loc, base_dir)
    check_pose(scene, loc)
    check_derived_camera(scene, loc, base_dir)
    check_camera_projection(scene, loc, base_dir)
    check_objects(scene, loc, base_dir)
    check_lights(scene, loc)
    check_spectra(scene, loc)
    check_pipeline(scene, loc)
    check_time(scene, loc)
    check_scene_units(scene, loc, base_dir)


# --- render -----------------------------------------------------------------------------------


def check_render(scene: Scene, loc: _Locator) -> None:
    problem = check_variant(scene.render.variant)
    if problem:
        raise loc.error(("render", "variant"), problem)


# --- mitsuba_scene ----------------------------------------------------------------------------


def check_mitsuba_scene(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    """The base XML exists and Mitsuba loads it (its errors at the XML's own FILE:LINE);
    ``camera.match_scene_sensor`` needs one."""
    xml = scene.mitsuba_scene
    if xml is None:
        if scene.camera.match_scene_sensor:
            raise loc.error(
                ("camera", "match_scene_sensor"),
                "there is no mitsuba_scene to match; expected mitsuba_scene: {file: scene.xml} beside it",
            )
        return
    from lenssim.scene.mitsuba_xml import XmlProblem, check_base_scene  # only with a base XML

    path = resolve_path(base_dir, xml.file)
    what = file_kind_problem(path)
    if what is not None:
        raise loc.error(("mitsuba_scene", "file"), f"{what} ({path}); expected a Mitsuba 3 XML scene file")
    try:
        check_base_scene(path, xml.parameters)
    except XmlProblem as exc:
        from lenssim.scene.loader import SceneError

        raise SceneError(exc.file, exc.line, "mitsuba_scene.file", exc.message) from None
    if xml.unit_m != 1.0:
        for i, obj in enumerate(scene.objects):
            if obj.motion is not None:
                # The time slices move shapes in metres; the base scene renders in its own units.
                raise loc.error(
                    ("objects", i, "motion"),
                    "moving objects are not supported with a mitsuba_scene whose unit_m is not 1; "
                    "expected no motion here (or an XML in metres)",
                )


# --- camera -----------------------------------------------------------------------------------


def _given(model, key: str) -> bool:
    """Whether ``key`` was given with a value other than its default.

    A key that repeats its default is harmless anywhere, so a scene recorded in full (every
    default filled in, as meta.json's ``scene`` is) loads again unchanged.
    """
    if key not in model.model_fields_set:
        return False
    field = type(model).model_fields[key]
    return getattr(model, key) != field.get_default(call_default_factory=True)


def check_camera(scene: Scene, loc: _Locator) -> None:
    """Which keys go with which camera model, and the focus distance."""
    cam = scene.camera
    set_keys = cam.model_fields_set
    if cam.model == "thin_lens":
        for key in ("focal_length_mm", "f_number", "focus_distance_m"):
            if getattr(cam, key) is None:
                raise loc.error(("camera", key), "required key is missing for model thin_lens")
        for key in ("aperture_diameter_mm", "intrinsics"):
            if _given(cam, key):
                raise loc.error(
                    ("camera", key),
                    "applies to model pinhole only; remove it (thin_lens derives K from the lens)",
                )
        if cam.focus_distance_m * MM_PER_M <= cam.focal_length_mm:
            raise loc.error(
                ("camera", "focus_distance_m"),
                f"got {cam.focus_distance_m} m; expected a focus distance beyond the focal length "
                f"({cam.focal_length_mm / MM_PER_M:g} m): nearer objects form no real image",
            )
    elif cam.model == "lens_system":
        check_lens_system(cam, loc)
    elif cam.model != "orthographic":  # pinhole, fisheye, weak_perspective (check_camera_model)
        for key in ("f_number", "focus_distance_m"):
            if key in set_keys and getattr(cam, key) is not None:
                raise loc.error(
                    ("camera", key), "applies to model thin_lens only; a pinhole uses aperture_diameter_mm"
                )
        if cam.intrinsics is None and cam.focal_length_mm is None:
            fisheye = cam.model == "fisheye"
            raise loc.error(
                ("camera", "intrinsics" if fisheye else "focal_length_mm"),
                f"required key is missing: model {cam.model} needs "
                + ("intrinsics: {fx, fy, cx, cy}" if fisheye else "focal_length_mm or intrinsics"),
            )
        if cam.intrinsics is not None and cam.focal_length_mm is not None:
            raise loc.error(("camera", "intrinsics"), "give either intrinsics or focal_length_mm, not both")
    if cam.diffraction == "fresnel" and (cam.model != "pinhole" or cam.aperture.blades or cam.aperture.mask):
        raise loc.error(
            ("camera", "diffraction"),
            "fresnel diffraction is for a pinhole with a circular hole; use fraunhofer otherwise",
        )
    if cam.diffraction != "none" and cam.model == "pinhole" and cam.aperture_diameter_mm == 0:
        raise loc.error(
            ("camera", "diffraction"),
            "an ideal pinhole (aperture_diameter_mm: 0) has no finite diffraction pattern; "
            "give aperture_diameter_mm > 0",
        )
    if cam.intrinsics is not None and cam.intrinsics.fx != cam.intrinsics.fy:
        if scene.pipeline is not None or cam.diffraction != "none":
            raise loc.error(
                ("camera", "intrinsics", "fy"),
                "non-square pixels (fx != fy) cannot be used with the sensor pipeline or diffraction, "
                "which assume square pixels; expected fy == fx",
            )


#: Keys a lens_system camera takes its values of from the prescription instead.
LENS_SYSTEM_FOREIGN = (
    "focal_length_mm",
    "intrinsics",
    "aperture_diameter_mm",
    "aperture",
    "vignetting",
    "distortion",
    "fisheye",
    "view_width_m",
    "reference_depth_m",
)


def check_lens_system(cam, loc: _Locator) -> None:
    """The keys of model lens_system: a lens, at most one way of focusing, none of the ideal
    models' lens keys (the prescription sets them)."""
    if cam.lens is None:
        raise loc.error(("camera", "lens"), "required key is missing for model lens_system: {file: ...}")
    if (cam.lens.file is None) == (cam.lens.surfaces is None):
        raise loc.error(("camera", "lens"), "expected exactly one of file (a lens file) or surfaces (inline)")
    if cam.focus_distance_m is not None and cam.sensor_distance_mm is not None:
        raise loc.error(
            ("camera", "sensor_distance_mm"),
            "give either focus_distance_m (the sensor distance is solved) or sensor_distance_mm, not both",
        )
    for key in LENS_SYSTEM_FOREIGN:
        if _given(cam, key):
            raise loc.error(
                ("camera", key),
                "does not apply to model lens_system (the prescription sets the focal length, "
                "pupils and vignetting); remove it",
            )
    if cam.diffraction != "none":
        raise loc.error(("camera", "diffraction"), "is not modelled for lens_system; expected none")


def _lens_key(key: str | None) -> Key:
    """A LensError key such as ``surfaces[3].material`` as a key path ("surfaces", 3, "material")."""
    out: list[str | int] = []
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", key or ""):
        out.append(int(part[1:-1]) if part.startswith("[") else part)
    return tuple(out)


def check_lens(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    """A lens_system camera's prescription loads, its stop scales and it focuses: a LensError
    from an inline surface is reported at that surface's key, one from a lens file at the file's
    own line (``LENSFILE:LINE: camera.lens.file: ...``)."""
    cam = scene.camera
    if cam.model != "lens_system":
        for key in ("lens", "sensor_distance_mm"):
            if _given(cam, key):
                raise loc.error(("camera", key), "applies to model lens_system only")
        return
    # Only for a real lens: optics.prescription's import is 1.5-2 ms of every other scene's load.
    from lenssim.camera.geometry import lens_camera_from_scene
    from lenssim.optics.prescription import LensError
    from lenssim.scene.loader import SceneError, format_key

    try:
        with np.errstate(all="ignore"):
            lens = lens_camera_from_scene(cam, lambda p: resolve_path(base_dir, p))
    except LensError as exc:
        if cam.lens.file is not None:
            key = ("camera", "lens", "file")
            if exc.path is not None and exc.line is not None:
                raise SceneError(
                    exc.path, exc.line, format_key(key + _lens_key(exc.key)), exc.message
                ) from None
            raise loc.error(key, f"{exc}") from None
        raise loc.error(("camera", "lens") + _lens_key(exc.key), exc.message) from None
    fo = lens.first_order
    numbers = (fo.efl_mm, fo.bfl_mm, fo.entrance_pupil_diameter_mm, lens.pinhole_distance_mm)
    if not all(math.isfinite(x) for x in numbers) or fo.efl_mm <= 0.0:
        raise loc.error(
            ("camera", "lens"),
            f"has no finite positive focal length (EFL {fo.efl_mm:.6g} mm); expected an imaging lens",
        )
    if cam.f_number is not None:
        _check_lens_f_number(lens, float(cam.f_number), loc)
    if not (lens.sensor_distance_mm > 0.0 and math.isfinite(lens.sensor_distance_mm)):
        key = ("camera", "sensor_distance_mm" if cam.sensor_distance_mm is not None else "focus_distance_m")
        raise loc.error(
            key,
            f"puts the sensor {lens.sensor_distance_mm:.6g} mm behind the last vertex; expected a real "
            "image behind the lens (focus beyond the front focal point)",
        )
    _check_axial_beam(cam, lens, loc)


#: The real on-axis beam must carry at least this share of what the paraxial trace passes: the
#: shipped lenses carry 0.85 to 1.07 of it at f/1 to f/64, focused at 0.3 m or infinity
#: (pupil aberration); a surface the paraxial trace cannot see (an aspheric term of 1e30) 0.005.
AXIAL_BEAM_MIN_RELATIVE = 0.1


def _check_axial_beam(cam, lens, loc: _Locator) -> None:
    """The real rays of the on-axis beam must get through the lens (``lens_trace.axial_beam``):
    where (almost) none do, the image is black or nearly so, and the surface that loses them is
    named, at its line of the lens file."""
    from lenssim.optics.lens_trace import axial_beam
    from lenssim.scene.loader import SceneError, format_key

    with np.errstate(all="ignore"):
        beam = axial_beam(lens)
    if beam.relative >= AXIAL_BEAM_MIN_RELATIVE:
        return
    i, why = beam.worst_surface, ""
    # The paraxial trace sees only curvatures: a beam it passes and the real rays do not is lost
    # to a conic or aspheric term. Blame the surface whose terms, removed, restore the most rays.
    restored = {}
    for j, ts in enumerate(lens.surfaces[: i + 1]):
        if ts.aspheric or ts.conic:
            plain = list(lens.surfaces)
            plain[j] = dataclasses.replace(ts, aspheric=(), conic=0.0)
            with np.errstate(all="ignore"):
                restored[j] = axial_beam(dataclasses.replace(lens, surfaces=tuple(plain))).passing
    if restored and max(restored.values()) > beam.passing:
        i = max(restored, key=lambda j: (restored[j], -j))
        surface = lens.prescription.surfaces[i]
        terms = [f"conic {surface.conic:g}"] if surface.conic else []
        terms += [f"A{2 * j} = {a:g}" for j, a in enumerate(surface.aspheric, start=2) if a]
        why = (
            f" ({', '.join(terms)}: without them {restored[i]} rays pass; the paraxial trace, which "
            "sees only the curvature, passes the beam)"
        )
    message = (
        f"the on-axis beam does not get through the lens: {beam.passing} of {beam.rays} real rays over "
        f"the entrance pupil pass every clear aperture ({beam.fraction:.1%}; the paraxial trace passes "
        f"{beam.paraxial_fraction:.1%}); "
        + (f"surfaces[{i}] turns them away{why}" if why else f"they are lost at surfaces[{i}]")
        + "; the image would be black "
        "or nearly so; expected a surface that passes the beam (check its aspheric coefficients, conic, "
        "curvature and semi-diameter)"
    )
    key = ("surfaces", i)
    if cam.lens.file is not None:
        lines = lens.prescription.surface_lines
        path = lens.prescription.path
        if path is not None and i < len(lines) and lines[i] is not None:
            raise SceneError(path, lines[i], format_key(("camera", "lens", "file") + key), message)
        raise loc.error(("camera", "lens", "file"), f"{path}: {format_key(key)}: {message}")
    raise loc.error(("camera", "lens") + key, message)


def _check_lens_f_number(lens, n: float, loc: _Locator) -> None:
    """The stop scaled to ``f_number`` must fit the lens (no wider than its largest clear aperture)
    and give an exit pupil the renderer's pupil search can find (two cells of its grid over 1.5×
    the rear semi-diameter): a smaller one is missed and the image is black."""
    from lenssim.optics.lens_trace import PUPIL_BOUND_GRID

    surfaces = lens.prescription.surfaces
    s = lens.prescription.stop_index()
    sd = surfaces[s].semi_diameter_mm
    others = [x.semi_diameter_mm for i, x in enumerate(surfaces) if i != s]
    if others and sd > max(others):
        raise loc.error(
            ("camera", "f_number"),
            f"f/{n:g} needs a stop semi-diameter of {sd:.6g} mm, wider than the lens's largest clear "
            f"aperture ({max(others):.6g} mm); expected f_number >= {n * sd / max(others):.4g}",
        )
    cell_mm = 2.0 * 1.5 * surfaces[-1].semi_diameter_mm / PUPIL_BOUND_GRID
    d_exp = lens.first_order.exit_pupil_diameter_mm
    if not d_exp >= 2.0 * cell_mm:
        raise loc.error(
            ("camera", "f_number"),
            f"f/{n:g} gives an exit pupil of {d_exp:.3g} mm, smaller than two cells ({2 * cell_mm:.3g} mm) "
            f"of the renderer's exit-pupil search grid ({PUPIL_BOUND_GRID} cells over 1.5× the rear "
            f"semi-diameter), so no ray is found and the image is black; expected f_number <= "
            f"{n * d_exp / (2.0 * cell_mm):.4g}",
        )


#: Models whose rays all pass one ideal point (fisheye) or run parallel: no aperture, no stops.
IDEAL_MODELS = ("fisheye", "orthographic", "weak_perspective")


def check_camera_model(scene: Scene, loc: _Locator) -> None:
    """The keys of the geometric models (distortion, fisheye, orthographic, weak perspective),
    and that the distortion can be inverted over the whole frame."""
    cam = scene.camera
    set_keys = cam.model_fields_set
    owner = {"fisheye": "fisheye", "view_width_m": "orthographic", "reference_depth_m": "weak_perspective"}
    for key, model in owner.items():
        if key in set_keys and getattr(cam, key) is not None and cam.model != model:
            raise loc.error(
                ("camera", key), f"applies to model {model} only; remove it or set model: {model}"
            )
        if cam.model == model and key != "fisheye" and getattr(cam, key) is None:
            raise loc.error(("camera", key), f"required key is missing for model {model}")
    if cam.distortion is not None and cam.model not in ("pinhole", "thin_lens"):
        raise loc.error(
            ("camera", "distortion"),
            f"applies to models pinhole and thin_lens only, not {cam.model}"
            + (
                "; expected the fisheye's own coefficients under camera.fisheye"
                if cam.model == "fisheye"
                else ""
            ),
        )
    if cam.model == "fisheye" and cam.intrinsics is None:
        raise loc.error(
            ("camera", "focal_length_mm" if cam.focal_length_mm is not None else "intrinsics"),
            "model fisheye takes its projection from intrinsics; expected intrinsics: {fx, fy, cx, cy}",
        )
    if cam.model == "orthographic":
        for key in ("focal_length_mm", "intrinsics", "f_number", "focus_distance_m"):
            if key in set_keys and getattr(cam, key) is not None:
                raise loc.error(
                    ("camera", key), "does not apply to model orthographic; expected view_width_m only"
                )
    if cam.model in IDEAL_MODELS:
        for key, given in (
            ("aperture_diameter_mm", cam.aperture_diameter_mm != 0),
            ("aperture", _given(cam, "aperture")),
            ("vignetting", bool(cam.vignetting)),
            ("diffraction", cam.diffraction != "none"),
        ):
            if given:
                raise loc.error(
                    ("camera", key),
                    f"model {cam.model} is an ideal projection (no aperture, stops or diffraction); "
                    "expected it removed, or model pinhole / thin_lens",
                )
    if (cam.model in IDEAL_MODELS or cam.distortion is not None) and scene.pipeline is not None:
        if scene.pipeline.flat_field != "none":
            raise loc.error(
                ("pipeline", "flat_field"),
                "the analytic flat field models the undistorted pinhole and thin lens only; expected none",
            )


def check_camera_projection(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    """Lens distortion and the fisheye polynomial must be invertible over the whole frame (after
    :func:`check_derived_camera`: K is known to be finite)."""
    from lenssim.camera.geometry import geometry_from_scene

    cam = scene.camera
    if not (cam.model == "fisheye" and cam.fisheye is not None) and not (
        cam.distortion is not None and any(cam.distortion.coefficients())
    ):
        return
    K = geometry_from_scene(cam, lambda p: resolve_path(base_dir, p)).K
    w, h = cam.sensor.resolution
    us, vs = np.linspace(-0.5, w - 0.5, 48), np.linspace(-0.5, h - 0.5, 48)
    u, v = (a.ravel() for a in np.meshgrid(us, vs))  # the frame to its outer pixel edges
    yd = (v - K[1, 2]) / K[1, 1]
    xd = (u - K[0, 2] - K[0, 1] * yd) / K[0, 0]
    if cam.model == "fisheye":
        _check_fisheye_monotonic(cam.fisheye.coefficients(), float(np.max(np.hypot(xd, yd))), loc)
    else:
        _check_distortion_invertible(cam.distortion.coefficients(), xd, yd, K, loc)


def _check_distortion_invertible(coeffs, xd, yd, K, loc: _Locator) -> None:
    """The inverse iteration must converge everywhere in the frame, on the unfolded branch."""
    from lenssim.optics import analytic

    try:
        with np.errstate(all="ignore"):
            xn, yn = analytic.undistort_brown_conrady(xd, yd, coeffs)
            xr, yr = analytic.distort_brown_conrady(xn, yn, coeffs)
            residual = float(np.max(np.hypot((xr - xd) * K[0, 0], (yr - yd) * K[1, 1])))
            r_max = float(np.max(np.hypot(xn, yn)))
            slope = analytic.radial_distortion_slope(np.linspace(0.0, r_max, 512), coeffs)
            folded = not (math.isfinite(r_max) and np.all(slope > 0))
    except (ValueError, ArithmeticError):
        residual, folded = math.inf, True
    if folded or not residual <= analytic.UNDISTORT_TOLERANCE_PX:
        why = (
            "the radial map r·ρ(r) folds over (stops increasing) inside the frame"
            if folded
            else f"the inverse iteration leaves {residual:.3g} px after {analytic.UNDISTORT_ITERATIONS} steps"
        )
        raise loc.error(
            ("camera", "distortion"),
            f"{why}, so some film points have no ray; expected coefficients whose distortion is "
            f"monotonic and invertible to {analytic.UNDISTORT_TOLERANCE_PX:g} px over the frame "
            "(smaller |k|, or a narrower field of view)",
        )


def _check_fisheye_monotonic(k, theta_d_max: float, loc: _Locator) -> None:
    """θ_d(θ) must increase up to the frame's largest field angle (or 90°, the model's limit)."""
    from lenssim.optics import analytic

    with np.errstate(all="ignore"):
        theta = np.linspace(0.0, math.pi / 2, 2048)
        td = analytic.fisheye_distort_angle(theta, k)
        slope = analytic.fisheye_distort_slope(theta, k)
        # The angles the frame needs: up to the first θ where θ_d reaches the frame's corner.
        beyond = np.nonzero(td >= theta_d_max)[0]
        needed = theta[: beyond[0] + 1] if beyond.size else theta
        ok = bool(np.all(np.isfinite(td)) and np.all(slope[: needed.size] > 0))
        if ok and not beyond.size:
            ok = bool(np.all(np.diff(td) > 0))  # the image circle θ_d(90°) lies inside the frame
    if not ok:
        raise loc.error(
            ("camera", "fisheye"),
            "θ_d(θ) = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸) folds over (stops increasing) inside the frame; "
            "expected coefficients with an increasing θ_d up to the frame's field angle (at most 90°)",
        )


# --- sensor -----------------------------------------------------------------------------------


def check_sensor(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    from lenssim.scene.schema import MAX_PIXELS

    sensor = scene.camera.sensor
    w, h = sensor.resolution
    if w * h > MAX_PIXELS:
        raise loc.error(
            ("camera", "sensor", "resolution"),
            f"got {w}×{h} = {w * h:,} pixels; expected at most {MAX_PIXELS:,} (2**26) pixels",
        )
    if sensor.sensitivities is not None:
        _check_sensitivities(scene, loc, base_dir)
    if sensor.gain_dn_per_e is not None and sensor.iso is not None:
        raise loc.error(("camera", "sensor", "iso"), "give either gain_dn_per_e or iso, not both")
    adc_max = 2**sensor.adc_bits - 1
    if sensor.black_level_dn >= adc_max:
        key = "black_level_dn" if "black_level_dn" in sensor.model_fields_set else "adc_bits"
        raise loc.error(
            ("camera", "sensor", key),
            f"black level {sensor.black_level_dn:g} DN is not below the ADC maximum {adc_max} DN of "
            f"{sensor.adc_bits} bits; expected black_level_dn < 2**adc_bits − 1 (lower it or add bits)",
        )


def _check_sensitivities(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    sensor = scene.camera.sensor
    key = ("camera", "sensor", "sensitivities")
    if "spectral" not in scene.render.variant:
        raise loc.error(key, "spectral sensitivities need a spectral variant; set render.variant: spectral")
    if not sensor.sensitivities.lower().endswith(".csv"):
        import colour

        known = sorted(colour.MSDS_CAMERA_SENSITIVITIES)
        if sensor.sensitivities not in known:
            raise loc.error(
                key,
                f"unknown camera {shown(sensor.sensitivities)}; expected a CSV file (wavelength_nm, r, g, b) "
                f"or one of: {', '.join(known)}",
            )
        _check_film_response(sensor.sensitivities, scene, loc)
        return
    path = _referenced_file("sensitivity", sensor.sensitivities, key, loc, base_dir)
    from lenssim.pipeline.colour_correction import load_sensitivities_csv

    try:
        sens = load_sensitivities_csv(path)
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        raise loc.error(key, f"bad sensitivity CSV: {exc}") from None
    wl = np.asarray(sens.wavelengths, dtype=float)
    values = np.asarray(sens.values, dtype=float)
    lo, hi = max(wl.min(), VISIBLE_NM[0]), min(wl.max(), VISIBLE_NM[1])
    if hi - lo < MIN_VISIBLE_OVERLAP_NM:
        raise loc.error(
            key,
            f"bad sensitivity CSV {path.name}: sampled at {wl.min():g}–{wl.max():g} nm, which covers "
            f"{max(hi - lo, 0):g} nm of the visible {VISIBLE_NM[0]:g}–{VISIBLE_NM[1]:g} nm; expected "
            f"at least {MIN_VISIBLE_OVERLAP_NM:g} nm of it",
        )
    inside = (wl >= lo) & (wl <= hi)
    for c, name in enumerate("rgb"):
        if not np.any(values[inside, c] > 0):
            raise loc.error(
                key,
                f"bad sensitivity CSV {path.name}: channel {name} is zero over the visible range; "
                "expected a response to visible light in every channel",
            )
    if np.max(values) > MAX_MAGNITUDE:
        k, c = np.unravel_index(int(np.argmax(values)), values.shape)
        raise loc.error(
            key,
            f"bad sensitivity CSV {path.name}: {'rgb'[c]} = {values[k, c]:.3g} at {wl[k]:g} nm; expected "
            f"values of at most {MAX_MAGNITUDE:.0e}, as every number in a scene (the colour fit's "
            "float64 sums over wavelengths must stay finite)",
        )
    grid = np.arange(lo, hi + 0.5, 1.0)  # the visible part, every nm
    curves = np.stack([np.interp(grid, wl, values[:, c]) for c in range(3)])
    peaks = curves.max(axis=1)
    weakest = int(np.argmin(peaks))
    if peaks[weakest] < MIN_CHANNEL_PEAK_RATIO * peaks.max():
        raise loc.error(
            key,
            f"bad sensitivity CSV {path.name}: channel {'rgb'[weakest]} peaks at {peaks[weakest]:.3g}, "
            f"{peaks[weakest] / peaks.max():.3g} of the strongest channel's {peaks.max():.3g}; expected "
            f"every channel's peak within a factor {1 / MIN_CHANNEL_PEAK_RATIO:.0e} of the others "
            "(the film is normalised to the strongest channel, in 32-bit floats)",
        )
    sigma = np.linalg.svd(curves / peaks[:, None], compute_uv=False)
    if sigma[-1] < MIN_CHANNEL_INDEPENDENCE * sigma[0]:
        raise loc.error(
            key,
            f"bad sensitivity CSV {path.name}: the channels r, g, b are linearly dependent over "
            f"{lo:g}–{hi:g} nm (singular values of the peak-normalised curves {sigma[-1] / sigma[0]:.2g} "
            f"of the largest); expected three independent responses, the smallest singular value at least "
            f"{MIN_CHANNEL_INDEPENDENCE:g} of the largest (the ColorChecker colour-correction fit solves a "
            "3×3 system with them)",
        )
    _check_film_response(path, scene, loc)


def _check_film_response(sensitivities, scene: Scene, loc: _Locator) -> None:
    """Each channel of the spectral film (η·λ, as ``pipeline.chain.film_channel_curves`` gives
    it Mitsuba) must peak at a float32 of at least :data:`MIN_FILM_RESPONSE`."""
    from lenssim.pipeline.spectra import quantum_efficiency_curves, resolve_sensitivities

    sensor = scene.camera.sensor
    sens = resolve_sensitivities(sensitivities)
    wl = np.asarray(sens.wavelengths, dtype=float)
    film = (quantum_efficiency_curves(sens, wl, sensor.quantum_efficiency) * wl[:, None]).astype(np.float32)
    peaks = film.max(axis=0)
    if np.min(peaks) < MIN_FILM_RESPONSE:
        c = int(np.argmin(peaks))
        raise loc.error(
            ("camera", "sensor", "quantum_efficiency"),
            f"got {sensor.quantum_efficiency:g}, which makes the spectral film's channel {'rgb'[c]} peak at "
            f"{float(peaks[c]):.3g} in 32-bit floats; expected a quantum efficiency that gives every "
            f"channel a response of at least {MIN_FILM_RESPONSE:g} (Mitsuba finds no probability "
            "mass below float32's smallest numbers)",
        )


# --- aperture ---------------------------------------------------------------------------------


def check_aperture(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    ap = scene.camera.aperture
    if ap.blades in (1, 2):
        raise loc.error(
            ("camera", "aperture", "blades"),
            f"got {ap.blades}; expected 0 (circular) or a polygon of ≥ 3 blades",
        )
    if ap.mask is None:
        return
    key = ("camera", "aperture", "mask")
    if ap.blades:
        raise loc.error(key, "give either blades or a mask, not both")
    path = _referenced_file("mask", ap.mask, key, loc, base_dir)
    from lenssim.camera.geometry import load_aperture_mask

    try:
        _open_image(path, load=False)
    except _TooLarge as exc:
        raise loc.error(key, f"mask file {ap.mask!r} {exc}") from None
    except Exception:
        pass  # the mask reader below says what is wrong
    try:
        with np.errstate(invalid="ignore"):
            mask = load_aperture_mask(path)
    except Exception as exc:  # Pillow raises many kinds for a file that is not an image
        raise loc.error(
            key, f"cannot use {ap.mask!r} as a mask ({_short(exc)}); expected a grey PNG"
        ) from None
    if mask.ndim != 2 or min(mask.shape) < 1:
        raise loc.error(key, f"{ap.mask!r} has shape {mask.shape}; expected a 2-D grey image")
    if not np.all(np.isfinite(mask)):
        raise loc.error(
            key,
            f"{ap.mask!r} holds {int(np.sum(~np.isfinite(mask)))} NaN or infinite values; "
            "expected a transmission in [0, 1] everywhere",
        )


# --- pose -------------------------------------------------------------------------------------


def check_pose(scene: Scene, loc: _Locator) -> None:
    pose = scene.camera.pose
    given = pose.model_fields_set
    if pose.R is not None or pose.t is not None:
        for key in ("position", "look_at", "up"):
            if key in given:
                raise loc.error(
                    ("camera", "pose", key),
                    "cannot be combined with R, t; give either {position, look_at, up} or {R, t}",
                )
        if pose.R is None or pose.t is None:
            missing = "R" if pose.R is None else "t"
            raise loc.error(
                ("camera", "pose", missing), "required key is missing: the extrinsics form needs both R and t"
            )
        R = np.asarray(pose.R, dtype=float)
        err = float(np.abs(R.T @ R - np.eye(3)).max())
        if err > ORTHONORMAL_TOL or abs(np.linalg.det(R) - 1.0) > ORTHONORMAL_TOL:
            raise loc.error(
                ("camera", "pose", "R"),
                f"not a rotation (max |RᵀR − I| = {err:.3g}, det = {np.linalg.det(R):.6g}); "
                f"expected an orthonormal matrix with det +1 (within {ORTHONORMAL_TOL:g})",
            )
        return
    view = np.subtract(pose.look_at, pose.position)
    if float(np.linalg.norm(view)) == 0.0:
        raise loc.error(
            ("camera", "pose", "look_at"), f"equals position {pose.position}; expected a point to look at"
        )
    up = np.asarray(pose.up, dtype=float)
    cross = np.linalg.norm(np.cross(view, up))
    if cross <= 1e-9 * np.linalg.norm(view) * max(np.linalg.norm(up), 1e-300):
        raise loc.error(
            ("camera", "pose", "up"),
            f"got {pose.up}, parallel to the view direction {view.tolist()} (or zero); "
            "expected the world direction that appears up in the image",
        )


# --- derived camera values --------------------------------------------------------------------


def check_derived_camera(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    """What reaches the Mitsuba plugin (K, image distance, aperture, stops, the irradiance weight)
    must be finite 32-bit floats, and positive quantities must not round to zero."""
    from lenssim.camera.geometry import geometry_from_scene

    cam = scene.camera
    if cam.model == "thin_lens":
        focal_key: Key = ("camera", "focal_length_mm")
        aperture_key: Key = ("camera", "f_number")
    elif cam.model == "lens_system":
        focal_key, aperture_key = ("camera", "lens"), ("camera", "f_number")
    elif cam.intrinsics is not None:
        focal_key, aperture_key = ("camera", "intrinsics", "fx"), ("camera", "aperture_diameter_mm")
    else:
        focal_key, aperture_key = ("camera", "focal_length_mm"), ("camera", "aperture_diameter_mm")
    w = cam.sensor.resolution[0]
    if not cam.sensor.width_mm / w >= FLOAT32_TINY:
        raise loc.error(
            ("camera", "sensor", "width_mm"),
            f"gives a pixel pitch of {cam.sensor.width_mm / w:.3g} mm, which rounds to zero in 32-bit "
            "floats; expected a sensor of physically sensible size",
        )
    if cam.model == "thin_lens" and not cam.focal_length_mm / cam.f_number <= FLOAT32_MAX:
        raise loc.error(
            aperture_key,
            f"gives an aperture diameter f/N of {cam.focal_length_mm / cam.f_number:.3g} mm, beyond 32-bit "
            "floats; expected an f-number of physically sensible size",
        )
    try:
        with np.errstate(all="ignore"):
            geom = geometry_from_scene(cam, lambda p: resolve_path(base_dir, p))
    except (ValueError, ArithmeticError) as exc:  # the geometry's own checks, or an overflow
        raise loc.error(
            focal_key,
            f"the camera geometry cannot be computed ({_short(exc)}); expected values of sensible size",
        ) from None
    with np.errstate(all="ignore"):
        K = geom.K
        v_m = geom.image_distance_mm / MM_PER_M
        a_m = geom.aperture_radius_mm / MM_PER_M
        values = [
            (focal_key, "fx (px)", K[0, 0], True),
            (
                focal_key if cam.intrinsics is None else ("camera", "intrinsics", "fy"),
                "fy (px)",
                K[1, 1],
                True,
            ),
            (focal_key, "cx (px)", K[0, 2], False),
            (focal_key, "cy (px)", K[1, 2], False),
            (focal_key, "the image distance (m)", v_m, cam.model != "orthographic"),
            (aperture_key, "the aperture radius (m)", a_m, False),
        ]
        if geom.reference_depth_m is not None:  # weak_perspective's Z₀ reaches the plugin in float32
            values.append(
                (("camera", "reference_depth_m"), "the reference depth (m)", geom.reference_depth_m, True)
            )
        if geom.focus_distance_m is not None:
            values.append(
                (("camera", "focus_distance_m"), "the focus distance (m)", geom.focus_distance_m, True)
            )
        for i, (diameter_mm, distance_mm) in enumerate(geom.stops):
            base = ("camera", "vignetting", i)
            values.append(
                (
                    base + ("stop_diameter_mm",),
                    "the stop radius² (m²)",
                    (diameter_mm / 2.0 / MM_PER_M) ** 2,
                    True,
                )
            )
            values.append(
                (base + ("stop_distance_mm",), "the stop distance (m)", distance_mm / MM_PER_M, True)
            )
    lens = "focal_length_mm, focus_distance_m" if cam.model == "thin_lens" else "focal_length_mm"
    source = {
        ("camera", "focal_length_mm"): f" (from {lens} and the pixel pitch sensor.width_mm / W)",
        ("camera", "f_number"): " (from focal_length_mm / f_number)",
    }
    for key, what, value, positive in values:
        value = float(value)
        ok = math.isfinite(value) and abs(value) <= FLOAT32_MAX and not (positive and value < FLOAT32_TINY)
        if not ok:
            raise loc.error(
                key,
                f"gives {what} = {value:.6g}{source.get(key, '')}, which is not a "
                f"{'positive ' if positive else ''}finite "
                f"32-bit float (magnitude {FLOAT32_TINY:.3g} to {FLOAT32_MAX:.3g}); expected a value "
                "of physically sensible size",
            )
    if cam.radiometry == "irradiance" and cam.model in ("pinhole", "thin_lens"):
        _check_irradiance_weight(geom, v_m, a_m, (focal_key, aperture_key), loc)


def _check_irradiance_weight(
    geom, v_m: float, a_m: float, keys: tuple[Key, Key], loc: _Locator, s: float = 1.0, unit_key=None
) -> None:
    """The plugin's per-ray weight area·v²/|p|⁴ for the image centre and corners, through the
    aperture's centre and its rim, computed as the plugin does in float32.

    With a base XML the plugin receives lengths in scene units (``s`` per metre: ``v_m`` and
    ``a_m`` are then given in scene units and the area is scaled by s²): the weight is the same,
    its float32 intermediates area·v² and |p|⁴ are not, and a fault is the scene unit's
    (``unit_key``)."""
    w, h = geom.resolution
    K = geom.K
    f32 = np.float32
    with np.errstate(all="ignore"):
        u = np.array([0.0, w, 0.0, w, geom.K[0, 2]], dtype=f32)
        v = np.array([0.0, 0.0, h, h, geom.K[1, 2]], dtype=f32)
        yn = (v - f32(K[1, 2])) * (f32(1.0) / f32(K[1, 1]))
        xn = (u - f32(K[0, 2]) - f32(K[0, 1]) * yn) * (f32(1.0) / f32(K[0, 0]))
        vd = f32(v_m)
        rim = np.array([0.0, a_m], dtype=f32)[:, None]  # aperture point offset along x
        wx, wy = rim + xn * vd, yn * vd
        r2 = wx * wx + (wy * wy + vd * vd)
        area = float(geom.aperture_area_mm2) / MM2_PER_M2 * s * s
        k = area * v_m * v_m if a_m > 0.0 else v_m**4
        weight = f32(k) / (r2 * r2)
    good = np.isfinite(weight) & (weight > 0) & (weight <= MAX_IRRADIANCE_WEIGHT)
    if not np.all(good):
        # Not finite and positive through the aperture's centre: the lens's image distance is at
        # fault; too large, or bad only through the rim: the aperture.
        centre = weight[0]
        key = keys[0] if not np.all(np.isfinite(centre) & (centre > 0)) else keys[1]
        if unit_key is not None:
            raise loc.error(
                unit_key,
                f"{1.0 / s:.3g} m per scene unit gives the camera an irradiance weight area·v²/|p|⁴ of "
                f"{float(np.min(weight)):.3g} to {float(np.max(weight)):.3g} in 32-bit floats (image "
                f"distance {v_m:.3g}, aperture radius {a_m:.3g} scene units; its intermediates "
                f"overflow or underflow); {_UNIT_EXPECTED}",
            )
        raise loc.error(
            key,
            f"gives an irradiance weight area·v²/|p|⁴ of {float(np.min(weight)):.3g} to "
            f"{float(np.max(weight)):.3g} across the image (image distance {v_m:.3g} m, aperture radius "
            f"{a_m:.3g} m); expected a finite weight in (0, {MAX_IRRADIANCE_WEIGHT:g}] in 32-bit floats, "
            "from a lens of physically sensible size",
        )


# --- the base XML's scene unit ----------------------------------------------------------------

#: Largest coordinate or length, in the units the render runs in, that may reach Mitsuba: its
#: ray-shape intersections square lengths in float32 (√FLOAT32_MAX ≈ 1.8·10¹⁹). It is the bound the
#: schema puts on every value in metres (MAX_MAGNITUDE), where unit_m is 1.
MAX_SCENE_COORD = MAX_MAGNITUDE
_UNIT_EXPECTED = (
    "expected the metres per unit of the XML's own lengths (0.001 for millimetres, 0.01 for "
    "centimetres), so that the camera and the YAML objects stay of float32-representable size"
)


def _peak(value) -> float:
    """Largest component of an emitted quantity (a float, [r, g, b] or a :class:`Spectral`)."""
    if isinstance(value, list):
        return max(float(c) for c in value)
    if isinstance(value, int | float):
        return float(value)
    if getattr(value, "spectrum", None) is not None:
        return value.scale * max(p[1] for p in value.spectrum)
    return getattr(value, "scale", 1.0) * 2.0  # an illuminant (1 at 560 nm) or a patch (≤ 1)


def check_scene_units(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    """With a base XML whose ``unit_m`` is not 1, what reaches Mitsuba in scene units (every
    length ÷ unit_m, areas ÷ unit_m², a point intensity ÷ unit_m²; :mod:`lenssim.scene.mitsuba_xml`) must stay
    finite in float32: the camera's lengths and irradiance weight, the YAML objects' positions and
    to_world scales, the YAML point and spot lights. Every value was checked in metres already;
    a fault found here is the scene unit's, reported at ``mitsuba_scene.unit_m``.

    Without this, ``unit_m: 1e-15`` rendered an image of NaN (the camera's area·v² overflowed).
    """
    from lenssim.camera.geometry import geometry_from_scene

    xml = scene.mitsuba_scene
    if xml is None or xml.unit_m == 1.0:
        return
    s = 1.0 / xml.unit_m
    key: Key = ("mitsuba_scene", "unit_m")

    def check(what: str, value_m: float, factor: float, lo=1.0 / MAX_SCENE_COORD, hi=MAX_SCENE_COORD,
              why="what Mitsuba's 32-bit floats hold and square"):  # fmt: skip
        """|value_m·factor| in [lo, hi] (or 0 when value_m is 0), as a float32."""
        with np.errstate(all="ignore"):
            scaled = abs(float(np.float32(value_m * factor)))
        if not (math.isfinite(scaled) and scaled <= hi and (value_m == 0.0 or scaled >= lo)):
            raise loc.error(
                key,
                f"{xml.unit_m:.3g} m per scene unit makes {what} {value_m * factor:.3g} in scene units "
                f"({value_m:.3g} in metres), outside {lo:.3g} to {hi:.3g} ({why}); {_UNIT_EXPECTED}",
            )

    cam = scene.camera
    with np.errstate(all="ignore"):
        geom = geometry_from_scene(cam, lambda p: resolve_path(base_dir, p))
    v_m = geom.image_distance_mm / MM_PER_M
    a_m = geom.aperture_radius_mm / MM_PER_M
    area = (FLOAT32_TINY, FLOAT32_MAX)
    check("the camera's image distance", v_m, s)
    check("the camera's aperture radius", a_m, s)
    check("the camera's aperture area", float(geom.aperture_area_mm2) / MM2_PER_M2, s * s, *area)
    check("the camera's position", float(np.max(np.abs(geom.center_m))), s, 0.0)
    depths = (("focus distance", geom.focus_distance_m), ("reference depth", geom.reference_depth_m))
    for what, value in depths:
        if value:
            check(f"the camera's {what}", float(value), s)
    for diameter_mm, distance_mm in geom.stops:
        check("a vignetting stop's radius²", (diameter_mm / 2.0 / MM_PER_M) ** 2, s * s, *area)
        check("a vignetting stop's distance", distance_mm / MM_PER_M, s)
    if cam.radiometry == "irradiance" and cam.model in ("pinhole", "thin_lens"):
        _check_irradiance_weight(geom, v_m * s, a_m * s, (key, key), loc, s=s, unit_key=key)
    for i, obj in enumerate(scene.objects):
        where = f"objects[{i}]"
        centre = obj.transform.translate if obj.type == "mesh" else obj.center
        check(f"{where}'s position", float(np.max(np.abs(centre))), s, 0.0)
        factors = [f * s for f in _shape_scale_factors(obj)[0]]
        det = float(np.prod(np.asarray(factors, dtype=np.float64)))
        if not (FLOAT32_TINY <= det <= FLOAT32_MAX) or min(factors) < FLOAT32_TINY:
            raise loc.error(
                key,
                f"{xml.unit_m:.3g} m per scene unit gives {where} a to_world scale of "
                f"{', '.join(f'{f:.3g}' for f in factors)} in scene units (product {det:.3g}), which "
                f"32-bit floats cannot invert; {_UNIT_EXPECTED}",
            )
    for i, light in enumerate(scene.lights):
        if light.type in ("point", "spot"):
            where = f"lights[{i}]"
            check(f"{where}'s position", float(np.max(np.abs(light.position))), s, 0.0)
            # I/unit_m² gives the same I/r² at r metres; it must stay a radiometric value lenssim's
            # float32 film sums hold (every radiance ≤ MAX_MAGNITUDE, MAX_IRRADIANCE_WEIGHT above)
            check(f"{where}'s intensity", _peak(light.intensity), s * s, 0.0, MAX_MAGNITUDE,
                  "the radiometric values lenssim's float32 film sums hold")  # fmt: skip


# --- objects ----------------------------------------------------------------------------------


def check_objects(scene: Scene, loc: _Locator, base_dir: Path) -> None:
    for i, obj in enumerate(scene.objects):
        base = ("objects", i)
        _check_shape_scale(obj, base, loc)
        if getattr(obj, "normal", None) is not None:
            _nonzero(obj.normal, base + ("normal",), loc)
        rot = getattr(obj, "rotate", None)
        if obj.type == "mesh":
            rot = obj.transform.rotate
            _check_mesh_file(obj.file, base + ("file",), loc, base_dir)
        if rot is not None:
            rpath = base + (("transform", "rotate", "axis") if obj.type == "mesh" else ("rotate", "axis"))
            _nonzero(rot.axis, rpath, loc)
        refl = obj.reflectance
        if refl is not None and hasattr(refl, "image"):
            _check_texture_file(refl.image, base + ("reflectance", "image"), loc, base_dir)
        if obj.bsdf is not None:
            _check_bsdf(obj.bsdf, obj.reflectance is not None, base, loc, base_dir)


def _check_bsdf(bsdf: dict, has_reflectance: bool, base: Key, loc: _Locator, base_dir: Path) -> None:
    """Parameter names against the plugin's (:data:`~lenssim.scene.mitsuba_xml.BSDF_PARAMETERS`),
    then Mitsuba's own instantiation (values, material names, files)."""
    from lenssim.scene.mitsuba_xml import bsdf_names_problem, mitsuba_bsdf_problem

    if has_reflectance:
        raise loc.error(
            base + ("reflectance",), "give either reflectance (a diffuse surface) or bsdf, not both"
        )
    problem = bsdf_names_problem(bsdf, base + ("bsdf",))
    if problem is not None:
        raise loc.error(*problem)
    message = mitsuba_bsdf_problem(bsdf, lambda p: resolve_path(base_dir, p))
    if message is not None:
        raise loc.error(base + ("bsdf",), message)


def _check_mesh_file(name: str, key: Key, loc: _Locator, base_dir: Path) -> None:
    suffix = Path(name).suffix.lower()
    if suffix not in (".obj", ".ply"):
        raise loc.error(key, f"got {name!r}; expected a .obj or .ply file")
    path = _referenced_file("mesh", name, key, loc, base_dir)
    try:
        _obj_problem(path) if suffix == ".obj" else _ply_problem(path)
    except _MeshProblem as exc:
        raise loc.error(
            key, f"mesh file {name!r}: {exc}; expected a valid {suffix[1:].upper()} mesh"
        ) from None
    except OSError as exc:
        raise loc.error(key, f"cannot read mesh file {name!r} ({exc.strerror or exc})") from None


class _MeshProblem(ValueError):
    pass


def _obj_problem(path: Path) -> None:
    """Wavefront OBJ: finite vertices, faces of ≥ 3 vertices that exist, texture coordinates and
    normals that exist; in the forms Mitsuba's OBJ loader reads (positive indices, lines ended
    by LF or CRLF)."""
    counts = {"v": 0, "vt": 0, "vn": 0}
    largest = {"v": 0, "vt": 0, "vn": 0}
    n_faces = 0
    # newline="\n": Mitsuba ends lines at LF only, so a CR-only file is one long line to it.
    with open(path, encoding="utf-8", errors="replace", newline="\n") as fh:
        for lineno, line in enumerate(fh, 1):
            tokens = line.split()  # OBJ separates by any whitespace: tabs and indents too
            keyword = tokens[0] if tokens else ""
            if (keyword in counts or keyword == "f") and "\r" in line.rstrip("\n").rstrip("\r"):
                raise _MeshProblem(
                    f"line {lineno} holds a carriage return inside it (CR-only line endings?), and Mitsuba's "
                    "OBJ loader ends lines at LF only (save it with LF or CRLF line endings)"
                )
            if keyword == "v":
                parts = tokens[1:4]
                try:
                    xyz = [float(p) for p in parts]
                except ValueError:
                    raise _MeshProblem(
                        f"line {lineno}: vertex {line.strip()[:40]!r} is not 3 numbers"
                    ) from None
                if len(xyz) != 3 or not all(math.isfinite(c) and abs(c) <= MAX_MAGNITUDE for c in xyz):
                    raise _MeshProblem(f"line {lineno}: vertex {line.strip()[:40]!r} is not 3 finite numbers")
                counts["v"] += 1
            elif keyword in ("vt", "vn"):
                counts[keyword] += 1
            elif keyword == "f":
                refs = [r.split("/") for r in tokens[1:]]
                try:
                    idx = [[int(x) if x else None for x in r[:3]] for r in refs]
                except ValueError:
                    raise _MeshProblem(
                        f"line {lineno}: face {line.strip()[:40]!r} has non-integer indices"
                    ) from None
                if len(idx) < 3 or any(r[0] is None for r in idx):
                    raise _MeshProblem(
                        f"line {lineno}: face {line.strip()[:40]!r} is not ≥ 3 valid vertex indices"
                    )
                for r in idx:
                    for kind, j in zip(("v", "vt", "vn"), r, strict=False):
                        if j is None:
                            continue
                        if j < 0:
                            raise _MeshProblem(
                                f"line {lineno}: face {line.strip()[:40]!r} has a negative (relative) index; "
                                "Mitsuba's OBJ loader needs positive (absolute) indices"
                            )
                        if j == 0:
                            raise _MeshProblem(
                                f"line {lineno}: face {line.strip()[:40]!r} has an index 0 "
                                "(OBJ counts from 1)"
                            )
                        largest[kind] = max(largest[kind], j)
                n_faces += 1
    if counts["v"] < 3 or n_faces < 1:
        raise _MeshProblem(f"{counts['v']} vertices and {n_faces} faces (is it an OBJ file?)")
    names = {"v": "vertex", "vt": "texture coordinate", "vn": "normal"}
    for kind, name in names.items():
        if largest[kind] > counts[kind]:
            raise _MeshProblem(f"a face refers to {name} {largest[kind]} of {counts[kind]}")


_PLY_TYPES = {
    "char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
    "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8,
}  # fmt: skip


def _ply_problem(path: Path) -> None:
    """PLY: the header (format, a vertex element with x, y, z, a face element with a list), and
    enough data after it for the counts it declares."""
    with open(path, "rb") as fh:
        head = fh.read(65536)
    if not head.startswith(b"ply"):
        raise _MeshProblem("it does not start with 'ply'")
    end = head.find(b"end_header")
    if end < 0:
        raise _MeshProblem("no end_header within its first 64 KiB")
    if b"\r" in head[:end].replace(b"\r\n", b""):
        raise _MeshProblem("its header has CR-only line endings (save it with LF or CRLF line endings)")
    header = head[:end].decode("ascii", errors="replace").splitlines()
    fmt, elements, current = None, {}, None
    for line in header[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            current = elements.setdefault(words[1], {"count": int(words[2]), "props": []})
        elif words[0] == "property" and current is not None:
            current["props"].append(words[1:])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise _MeshProblem(f"format {fmt!r}")
    vertex, face = elements.get("vertex"), elements.get("face")
    if vertex is None or vertex["count"] < 3 or not {"x", "y", "z"} <= {p[-1] for p in vertex["props"]}:
        raise _MeshProblem("no vertex element of ≥ 3 vertices with x, y, z")
    if face is None or face["count"] < 1 or not any(p[0] == "list" for p in face["props"]):
        raise _MeshProblem("no face element with a list of vertex indices")
    lists = [p for p in face["props"] if p[0] == "list"]
    if len(lists) != 1 or len(lists[0]) != 4 or lists[0][3] not in ("vertex_indices", "vertex_index"):
        raise _MeshProblem(
            "the face element needs one list property named vertex_indices (or vertex_index), which "
            "Mitsuba's PLY loader reads"
        )
    for name, el in elements.items():
        for prop in el["props"]:
            types = prop[1:3] if prop[0] == "list" else prop[:1]
            if len(prop) < (4 if prop[0] == "list" else 2) or any(t not in _PLY_TYPES for t in types):
                raise _MeshProblem(f"element {name}: property {' '.join(prop)!r} is not a PLY property")
    data_start = end + len(b"end_header")
    data_start = head.index(b"\n", data_start) + 1 if b"\n" in head[data_start:] else len(head)
    if fmt == "ascii":
        _ply_ascii_body(path, data_start, elements)
    else:
        _ply_binary_body(path, data_start, elements, "<" if fmt == "binary_little_endian" else ">")


def _ply_ascii_body(path: Path, data_start: int, elements: dict) -> None:
    """Each element's rows in order: finite x, y, z; triangle faces whose indices exist."""
    nv, nf = elements["vertex"]["count"], elements["face"]["count"]
    with open(path, "rb") as fh:
        fh.seek(data_start)
        rows = (line.split() for line in fh if line.strip())
        for name, el in elements.items():
            props = el["props"]
            xyz = [i for i, p in enumerate(props) if p[0] != "list" and p[-1] in ("x", "y", "z")]
            for k in range(el["count"]):
                row = next(rows, None)
                if row is None:
                    raise _MeshProblem(
                        f"the data ends inside element {name} ({k} of {el['count']} rows), for {nv} vertices "
                        f"and {nf} faces"
                    )
                if name == "vertex" and all(p[0] != "list" for p in props):
                    try:
                        values = [float(row[i]) for i in xyz]
                    except (ValueError, IndexError):
                        raise _MeshProblem(f"vertex {k} is not {len(props)} numbers") from None
                    if not all(math.isfinite(v) and abs(v) <= MAX_MAGNITUDE for v in values):
                        raise _MeshProblem(f"vertex {k} is not 3 finite numbers")
                elif name == "face":
                    at = 0
                    for p in props:
                        if p[0] != "list":
                            at += 1
                            continue
                        try:
                            n = int(row[at])
                            idx = [int(t) for t in row[at + 1 : at + 1 + n]]
                        except (ValueError, IndexError):
                            raise _MeshProblem(f"face {k} is not a count and integer indices") from None
                        _ply_face(k, n, idx, nv)
                        at += 1 + n


def _ply_face(k: int, n: int, idx, nv: int) -> None:
    if n != 3:
        raise _MeshProblem(f"face {k} has {n} vertices; Mitsuba's PLY loader reads triangles only")
    bad = [j for j in idx if not 0 <= j < nv]
    if len(idx) != 3 or bad:
        raise _MeshProblem(
            f"face {k} refers to vertex {bad[0] if bad else '?'} of {nv} (indices 0 to {nv - 1})"
        )


_PLY_NUMPY = {
    "char": "i1", "uchar": "u1", "int8": "i1", "uint8": "u1", "short": "i2", "ushort": "u2", "int16": "i2",
    "uint16": "u2", "int": "i4", "uint": "u4", "int32": "i4", "uint32": "u4", "float": "f4", "float32": "f4",
    "double": "f8", "float64": "f8",
}  # fmt: skip


def _ply_binary_body(path: Path, data_start: int, elements: dict, order: str) -> None:
    """Each element as a numpy record array in order (faces read as triangles): enough bytes,
    finite x, y, z, every face a triangle whose indices exist."""
    nv = elements["vertex"]["count"]
    size = path.stat().st_size
    offset = data_start
    with open(path, "rb") as fh:
        for name, el in elements.items():
            fields = []
            for i, p in enumerate(el["props"]):
                if p[0] == "list":
                    if name != "face":
                        return  # rows of unknown size: Mitsuba reads only vertex and face
                    fields += [("n", order + _PLY_NUMPY[p[1]]), ("idx", order + _PLY_NUMPY[p[2]], (3,))]
                else:
                    fields.append((f"p{i}", order + _PLY_NUMPY[p[0]]))
            dtype = np.dtype(fields)
            need = el["count"] * dtype.itemsize
            if size - offset < need:
                raise _MeshProblem(
                    f"{size - data_start} bytes of data, fewer than {nv} vertices and "
                    f"{elements['face']['count']} faces (as triangles) need (the data ends in element {name})"
                )
            fh.seek(offset)
            rows = np.frombuffer(fh.read(need), dtype=dtype)
            offset += need
            if name == "vertex":
                for i, p in enumerate(el["props"]):
                    if p[-1] in ("x", "y", "z"):
                        v = rows[f"p{i}"].astype(float)
                        bad = ~(np.isfinite(v) & (np.abs(v) <= MAX_MAGNITUDE))
                        if bad.any():
                            raise _MeshProblem(f"vertex {int(np.argmax(bad))} is not 3 finite numbers")
            elif name == "face":
                wrong = rows["n"] != 3
                if wrong.any():
                    k = int(np.argmax(wrong))
                    _ply_face(k, int(rows["n"][k]), [], nv)
                idx = rows["idx"].astype(np.int64)
                bad = (idx < 0).any(axis=1) | (idx >= nv).any(axis=1)
                if bad.any():
                    k = int(np.argmax(bad))
                    _ply_face(k, 3, idx[k].tolist(), nv)


def _check_texture_file(name: str, key: Key, loc: _Locator, base_dir: Path) -> None:
    path = _referenced_file("texture", name, key, loc, base_dir)
    suffix = path.suffix.lower()
    expected = "expected a PNG, JPEG, BMP, TGA, PPM, EXR, HDR or PFM image"
    if suffix in MAGIC_TEXTURES:
        with open(path, "rb") as fh:
            head = fh.read(16)
        if not any(head.startswith(m) for m in MAGIC_TEXTURES[suffix]):
            raise loc.error(key, f"texture file {name!r} is not a {suffix[1:].upper()} image; {expected}")
        try:
            _FLOAT_READERS[suffix](path)
        except _TooLarge as exc:
            raise loc.error(key, f"texture file {name!r} {exc}") from None
        except Exception as exc:  # OpenEXR and the parsers below raise many kinds
            raise loc.error(
                key,
                f"cannot read texture file {name!r} ({_short(exc)}); "
                f"expected a valid {suffix[1:].upper()} image",
            ) from None
        return
    if suffix not in PILLOW_TEXTURES:
        raise loc.error(key, f"texture file {name!r} has suffix {suffix!r}; {expected}")
    try:
        _open_image(path, load=True)
    except _TooLarge as exc:
        raise loc.error(key, f"texture file {name!r} {exc}") from None
    except Exception as exc:  # Pillow raises many kinds for a file that is not an image
        raise loc.error(key, f"cannot read texture file {name!r} ({_short(exc)}); {expected}") from None


#: Most pixels in a texture or mask image read while loading.
MAX_IMAGE_PIXELS = 2**26


class _TooLarge(ValueError):
    pass


def _open_image(path: Path, load: bool) -> None:
    """Open an image with Pillow (header and, with ``load``, all its data), refusing one of more
    than :data:`MAX_IMAGE_PIXELS` pixels before decoding it."""
    import warnings

    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        with Image.open(path) as im:
            w, h = im.size
            if w * h > MAX_IMAGE_PIXELS:
                raise _TooLarge(f"has {w}×{h} pixels; expected at most {MAX_IMAGE_PIXELS:,} (2**26)")
            im.verify()
        if load:
            with Image.open(path) as im:
                im.load()


def _finite_pixels(values: np.ndarray) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        raise ValueError(f"{int(bad.sum())} NaN or infinite values; expected finite pixels")


@contextlib.contextmanager
def _c_stderr_silenced():
    """File descriptor 2 pointed at /dev/null for the block (C libraries write to it directly)."""
    import os
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _read_exr_texture(path: Path) -> None:
    """OpenEXR reads the header (its size bounded first), then every pixel (a truncated or
    corrupt body fails here, not in Mitsuba's bitmap plugin)."""
    import OpenEXR

    with _c_stderr_silenced():  # the C library prints its own complaint before raising
        header = OpenEXR.File(str(path), header_only=True).header()
    (x0, y0), (x1, y1) = (tuple(int(v) for v in c) for c in header["dataWindow"])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    if w < 1 or h < 1 or w * h > MAX_IMAGE_PIXELS:
        raise _TooLarge(f"has {w}×{h} pixels; expected 1 to {MAX_IMAGE_PIXELS:,} (2**26)")
    with _c_stderr_silenced():
        channels = OpenEXR.File(str(path), separate_channels=True).channels()
    if not channels:
        raise ValueError("no channels")
    for ch in channels.values():
        _finite_pixels(np.asarray(ch.pixels, dtype=np.float32))


def _read_hdr_texture(path: Path) -> None:
    """Radiance RGBE: the header lines up to a blank line (with FORMAT=32-bit_rle_rgbe if given),
    the resolution line ``-Y H +X W`` of a plausible size, and at least 4 bytes per scanline."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        lines = []
        while True:
            line = fh.readline(4096)
            if not line or len(lines) > 1000:
                raise ValueError("the header does not end with a blank line")
            if line.strip() == b"":
                break
            lines.append(line.strip())
        fmt = [ln for ln in lines if ln.startswith(b"FORMAT=")]
        if fmt and fmt[0] not in (b"FORMAT=32-bit_rle_rgbe", b"FORMAT=32-bit_rle_xyze"):
            raise ValueError(f"{fmt[0].decode('ascii', 'replace')}, not 32-bit_rle_rgbe")
        res = fh.readline(256).split()
        if len(res) != 4 or res[0] not in (b"-Y", b"+Y") or res[2] not in (b"+X", b"-X"):
            raise ValueError("no resolution line such as '-Y 512 +X 768' after the header")
        try:
            h, w = int(res[1]), int(res[3])
        except ValueError:
            raise ValueError("the resolution line's sizes are not integers") from None
        if w < 1 or h < 1 or w * h > MAX_IMAGE_PIXELS:
            raise _TooLarge(f"has {w}×{h} pixels; expected 1 to {MAX_IMAGE_PIXELS:,} (2**26)")
        body = size - fh.tell()
    if body < 4 * h or body > 4 * w * h + 4 * h + 4 * w * h // 128 + 64:
        raise ValueError(f"{body} bytes of pixel data, implausible for {w}×{h} RGBE pixels")


def _read_pfm_texture(path: Path) -> None:
    """Portable float map: ``PF`` (RGB) or ``Pf`` (grey), ``W H``, a non-zero scale (its sign
    the byte order), then exactly W·H·channels float32 values, all finite."""
    with open(path, "rb") as fh:
        kind = fh.readline(16).strip()
        dims = fh.readline(64).split()
        scale_line = fh.readline(64).strip()
        start = fh.tell()
        try:
            w, h = int(dims[0]), int(dims[1])
            scale = float(scale_line)
        except (ValueError, IndexError):
            raise ValueError("the header is not 'PF' or 'Pf', 'W H' and a scale, one per line") from None
        if len(dims) != 2 or kind not in (b"PF", b"Pf") or scale == 0 or not math.isfinite(scale):
            raise ValueError("the header is not 'PF' or 'Pf', 'W H' and a non-zero scale")
        if w < 1 or h < 1 or w * h > MAX_IMAGE_PIXELS:
            raise _TooLarge(f"has {w}×{h} pixels; expected 1 to {MAX_IMAGE_PIXELS:,} (2**26)")
        n = w * h * (3 if kind == b"PF" else 1)
        body = path.stat().st_size - start
        if body != 4 * n:
            raise ValueError(
                f"{body} bytes of pixel data; {w}×{h} {'RGB' if n > w * h else 'grey'} needs {4 * n}"
            )
        fh.seek(start)
        _finite_pixels(np.frombuffer(fh.read(4 * n), dtype="<f4" if scale < 0 else ">f4"))


_FLOAT_READERS = {".exr": _read_exr_texture, ".hdr": _read_hdr_texture, ".pfm": _read_pfm_texture}


# --- lights -----------------------------------------------------------------------------------


def check_lights(scene: Scene, loc: _Locator) -> None:
    for i, light in enumerate(scene.lights):
        base = ("lights", i)
        if light.type == "directional":
            _nonzero(light.direction, base + ("direction",), loc)
        if light.type == "spot":
            if light.beam_width_deg is not None and light.beam_width_deg > light.cutoff_angle_deg:
                raise loc.error(
                    base + ("beam_width_deg",),
                    f"got {light.beam_width_deg:g}°, wider than cutoff_angle_deg "
                    f"{light.cutoff_angle_deg:g}°; "
                    "expected the full-intensity cone inside the cutoff",
                )
            if list(light.position) == list(light.look_at):  # (nearly equal: _nonzero below)
                raise loc.error(
                    base + ("look_at",), "equals position; expected the point the spot is aimed at"
                )
            _nonzero(
                np.subtract(light.look_at, light.position),
                base + ("look_at",),
                loc,
                "a point away from position",
            )


# --- time during the exposure -----------------------------------------------------------------


def check_time(scene: Scene, loc: _Locator) -> None:
    """Shutter, camera motion and object motion (``lenssim/camera/motion.py``)."""
    cam = scene.camera
    shutter = cam.shutter
    if shutter.type == "rolling" and shutter.readout_s is None:
        raise loc.error(
            ("camera", "shutter", "readout_s"),
            "required key is missing for a rolling shutter; expected the time to read the frame in s",
        )
    moving = [i for i, obj in enumerate(scene.objects) if obj.motion is not None]
    timed = cam.motion is not None or moving or shutter.type == "rolling"
    if timed and cam.exposure_s == "auto":
        raise loc.error(
            ("camera", "exposure_s"),
            "auto cannot be combined with motion or a rolling shutter (the frame's time span needs "
            "the exposure); expected a time in seconds",
        )
    m = cam.motion
    if m is not None and m.to is not None:
        for key in ("angular_velocity_deg_s", "velocity_m_s"):
            if getattr(m, key) is not None:
                raise loc.error(
                    ("camera", "motion", key),
                    "cannot be combined with to; give either velocities or a second pose",
                )
        if cam.pose.R is not None:
            raise loc.error(
                ("camera", "motion", "to"),
                "a second pose needs the first in look-at form; expected camera.pose {position, look_at, up}",
            )
        view = np.subtract(m.to.look_at, m.to.position)
        if float(np.linalg.norm(view)) == 0.0:
            raise loc.error(
                ("camera", "motion", "to", "look_at"), "equals position; expected a point to look at"
            )
        if np.linalg.norm(np.cross(view, m.to.up)) <= 1e-9 * np.linalg.norm(view) * max(
            float(np.linalg.norm(m.to.up)), 1e-300
        ):
            raise loc.error(
                ("camera", "motion", "to", "up"),
                f"got {m.to.up}, parallel to the view direction (or zero); expected the world "
                "direction that appears up in the image",
            )
        _check_half_turn(cam, loc)


def _check_half_turn(cam, loc: _Locator) -> None:
    """A second pose turned 180° from the first has two equally short turns to it: refused
    (``motion.HALF_TURN_MARGIN_DEG``, ``docs/scene-format.md``, camera.motion)."""
    from lenssim.camera.geometry import look_at_rotation
    from lenssim.camera.motion import HALF_TURN_MARGIN_DEG, turn_angle_deg

    p, to = cam.pose, cam.motion.to
    try:
        r0 = np.asarray(look_at_rotation(p.position, p.look_at, p.up))
        r1 = np.asarray(look_at_rotation(to.position, to.look_at, to.up))
    except (ValueError, ArithmeticError):
        return  # a degenerate look-at is reported at its own key
    turn = turn_angle_deg(r1.T @ r0)
    if turn >= 180.0 - HALF_TURN_MARGIN_DEG:
        raise loc.error(
            ("camera", "motion", "to"),
            f"turns the camera {turn:.7g}° from camera.pose, a half turn: the two shortest turns to it "
            "(either way about its axis) are equally short, so the motion is ambiguous; expected a "
            f"second pose turned less than {180.0 - HALF_TURN_MARGIN_DEG:g}°, or "
            "camera.motion.angular_velocity_deg_s for an explicit turn",
        )


# --- spectra and the pipeline -----------------------------------------------------------------


def check_spectra(scene: Scene, loc: _Locator) -> None:
    """Named illuminants and ColorChecker patches of objects and lights must exist in
    colour-science's datasets."""
    found = []
    for i, obj in enumerate(scene.objects):
        for key in ("emission", "reflectance"):
            if isinstance(getattr(obj, key), Spectral):
                found.append((("objects", i, key), getattr(obj, key)))
    for i, light in enumerate(scene.lights):
        for key in ("radiance", "intensity", "irradiance"):
            if isinstance(getattr(light, key, None), Spectral):
                found.append((("lights", i, key), getattr(light, key)))
    if not found:
        return
    import colour

    from lenssim.pipeline.spectra import COLORCHECKER

    patches = list(colour.SDS_COLOURCHECKERS[COLORCHECKER])
    for path, spec in found:
        if spec.illuminant is not None:
            _check_illuminant(spec.illuminant, path + ("illuminant",), loc)
        cc = spec.colorchecker
        if cc is not None and not (isinstance(cc, int) and 0 <= cc < len(patches)) and cc not in patches:
            raise loc.error(
                path + ("colorchecker",),
                f"unknown ColorChecker patch {shown(cc)}; expected an index 0–{len(patches) - 1} or "
                "one of: " + ", ".join(patches),
            )
        if path[-1] == "reflectance" and spec.spectrum is None:
            # an albedo is at most 1, as an RGB one (the schema caps a tabulated spectrum), in
            # the values the render gets (an illuminant normalised to 1 at 560 nm)
            peak = max(v for _, v in spectral_values(spec))
            if peak > 1.0:
                raise loc.error(
                    path,
                    "expected a reflectance in [0, 1], got a spectrum whose values × scale reach "
                    f"{peak:.15g}",
                )


def check_pipeline(scene: Scene, loc: _Locator) -> None:
    """The white-balance illuminant must be one colour-science knows."""
    wb = scene.pipeline.white_balance if scene.pipeline is not None else None
    if wb is not None and wb.method == "illuminant" and wb.gains is None:
        _check_illuminant(wb.illuminant, ("pipeline", "white_balance", "illuminant"), loc)


def _check_illuminant(name: str, path: Key, loc: _Locator) -> None:
    import colour

    if name not in colour.SDS_ILLUMINANTS:
        raise loc.error(
            path,
            f"unknown illuminant {shown(name)}; "
            f"expected one of colour-science's: {', '.join(sorted(colour.SDS_ILLUMINANTS))}",
        )


# --- helpers ----------------------------------------------------------------------------------


def _nonzero(v, path: Key, loc: _Locator, what: str = "a non-zero vector") -> None:
    """Mitsuba normalises vectors in float32: their squared length must be a positive float32."""
    with np.errstate(all="ignore"):
        v32 = np.asarray(v, dtype=np.float32)
        n2 = float(np.dot(v32, v32))
    if not (FLOAT32_TINY <= n2 <= FLOAT32_MAX):
        raise loc.error(
            path, f"got {v}; expected {what} (of length 1e-19 to 1e19, as Mitsuba's 32-bit floats hold)"
        )


def _shape_scale_factors(obj) -> tuple[list[float], Key]:
    """The three scale factors of a shape's to_world matrix (metres), and the key that sets them."""
    if obj.type in ("sphere", "disk"):
        return [obj.radius, obj.radius, obj.radius if obj.type == "sphere" else 1.0], ("radius",)
    if obj.type == "rectangle":
        return [obj.size[0] / 2, obj.size[1] / 2, 1.0], ("size",)
    if obj.type == "cube":
        return [s / 2 for s in obj.size], ("size",)
    s = obj.transform.scale
    return ([s] * 3 if isinstance(s, float | int) else list(s)), ("transform", "scale")


def _check_shape_scale(obj, base: Key, loc: _Locator) -> None:
    """A shape's to_world matrix scales by its radius, half-sizes or mesh scale: Mitsuba inverts it
    in float32, so the product of the three factors must be a normal float32."""
    factors, key_path = _shape_scale_factors(obj)
    key_path = base + key_path
    det = float(np.prod(np.asarray(factors, dtype=np.float64)))
    if not (FLOAT32_TINY <= det <= FLOAT32_MAX) or min(factors) < FLOAT32_TINY:
        raise loc.error(
            key_path,
            f"gives a to_world scale of {', '.join(f'{f:.3g}' for f in factors)} (product {det:.3g}), which "
            "32-bit floats cannot invert; expected a shape of physically sensible size",
        )


def _short(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return text[:160]


# --- after the render -------------------------------------------------------------------------

#: A given value at least this many decades from 1 (|log10 |v|| ≥ 6: ≥ 10⁶ or ≤ 10⁻⁶) is named
#: as a suspect when a render holds NaN or inf.
SUSPECT_DECADES = 6.0


def _numeric_leaves(value, path: Key = ()):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numeric_leaves(v, path + (k,))
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            yield from _numeric_leaves(v, path + (i,))
    elif isinstance(value, int | float) and not isinstance(value, bool):
        yield path, float(value)


def suspect_values(scene: Scene) -> list[tuple[Key, float]]:
    """The scene values most likely to have driven a render to NaN or inf, most extreme first:
    ``mitsuba_scene.unit_m`` when it is not 1, then every value the scene gives (not defaults) at
    least :data:`SUSPECT_DECADES` decades from 1, at most three in all."""
    from lenssim.scene.loader import format_key

    given = scene.model_dump(exclude_unset=True)
    found: dict[Key, float] = {}
    if scene.mitsuba_scene is not None and scene.mitsuba_scene.unit_m != 1.0:
        found[("mitsuba_scene", "unit_m")] = scene.mitsuba_scene.unit_m
    extreme = [
        # a list's entries ([r, g, b], a vector) are named by the list's key
        (abs(math.log10(abs(v))), path[:-1] if path and isinstance(path[-1], int) else path, v)
        for path, v in _numeric_leaves(given)
        if v != 0.0 and abs(math.log10(abs(v))) >= SUSPECT_DECADES
    ]
    for _, path, v in sorted(extreme, key=lambda t: (-t[0], format_key(t[1]))):
        found.setdefault(path, v)
    return list(found.items())[:3]


def non_finite_render_problem(result, loaded):
    """The scene error to report when a render produced NaN or infinite pixels, or None.

    Called on the render's result before anything is written: the scene checks keep every value
    finite in 32-bit floats, yet a combination of extreme values can still overflow inside Mitsuba.
    The error is located at the most suspect value (:func:`suspect_values`) and says that nothing
    was written; it is a problem of the scene, not of the output folder.

    Returns
    -------
    SceneError or None
    """
    from lenssim.scene.loader import format_key

    arrays = {"image": getattr(result, "image", None)}
    sensor = getattr(result, "sensor", None)
    if sensor is not None:
        arrays.update({f"sensor {n}": getattr(sensor, n, None) for n in ("raw_dn", "camera_rgb")})
    bad = []
    for name, values in arrays.items():
        if values is None:
            continue
        values = np.asarray(values)
        if np.issubdtype(values.dtype, np.number):
            n = int(values.size - np.count_nonzero(np.isfinite(values)))
            if n:
                bad.append(f"{n} of {values.size} values of the {name}")
    if not bad:
        return None
    suspects = suspect_values(loaded.scene)
    if suspects:
        named = ", ".join(f"{format_key(k)} = {v:.3g}" for k, v in suspects)
        hint = f"suspect values (the scene's most extreme): {named}"
    else:
        hint = "no scene value is extreme (all within 1e-6 to 1e6); please report this scene"
    key = suspects[0][0] if suspects else ("render",)
    xml = loaded.scene.mitsuba_scene
    if xml is not None:
        # The XML's own values are rendered as written (checked only to be finite numbers).
        where = f"a value of the base XML {loaded.resolve_path(xml.file)} (rendered as written)"
        if suspects:
            hint += f"; or {where}"
        else:
            hint = f"no scene value is extreme (all within 1e-6 to 1e6); suspect {where}"
            key = ("mitsuba_scene", "file")
    return loaded.error(
        key,
        f"the render produced NaN or infinite pixels ({'; '.join(bad)}); {hint}; "
        "nothing was written; expected values of physically sensible size",
    )
