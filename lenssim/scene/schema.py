"""Scene format v1: typed models with unit-suffixed fields.

The key names and meanings here are a contract (documented in ``docs/scene-format.md``). Structure,
types, ranges and the limits below are checked by :mod:`lenssim.scene._model` (in pydantic's
spelling; every float is :data:`Finite`); checks
that relate several keys or read files (a focus distance beyond the focal length, an orthonormal
R, look_at ≠ position, files that are what they claim, derived camera values) live in
:mod:`lenssim.scene.checks`, where each can name its own key.
"""

import collections
import math
import os
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

from lenssim.scene._model import (
    AfterValidator,
    Field,
    Model,
    ValidationInfo,
    field_validator,
    model_serializer,
)

#: Largest magnitude of any number in a scene. Mitsuba computes in 32-bit floats (largest 3.4e38):
#: 1e18 leaves 20 orders of magnitude for the squares, sums and products a render makes.
MAX_MAGNITUDE = 1e18
#: Largest samples per pixel: a pixel's sample-weight sum is a float32, exact to 2**24.
MAX_SPP = 2**24
#: Longest path: after 1024 bounces a throughput below 1 is beneath float32 resolution.
MAX_DEPTH = 1024
#: Largest image side and pixel count (a float32 RGB film of 2**26 pixels is 805 MB, and the
#: sensor pipeline holds several float64 copies).
MAX_RESOLUTION_SIDE = 16384
MAX_PIXELS = 2**26
#: Longest exposure (one hour).
MAX_EXPOSURE_S = 3600.0
#: Most aperture blades (beyond, a polygon is a circle to any render) and checkerboard squares.
MAX_BLADES = 1024
MAX_SQUARES = 2**16
#: Most time slices (each slice is a full render of the scene: 4096 is hours at any useful spp).
MAX_TIME_SLICES = 4096
#: Largest angular velocity (deg/s): 10⁶ °/s turns ~2800 times a second, beyond any propeller.
MAX_ANGULAR_VELOCITY_DEG_S = 1e6


#: Longest output folder name (leaves room under the 255-byte file-name limit for the hidden
#: temporary folders written beside it).
MAX_NAME_LENGTH = 200


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters for a one-line message."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def resolve_path(base_dir: str | os.PathLike, relative: str) -> Path:
    """A file named in the scene: absolute as given, else relative to the scene file's folder."""
    p = Path(relative)
    return p if p.is_absolute() else Path(base_dir) / p


def _bounded(v: float) -> float:
    if abs(v) > MAX_MAGNITUDE:
        raise ValueError(f"got {v:g}; expected a number of magnitude at most {MAX_MAGNITUDE:g}")
    return v


#: Every float of the scene: finite (the model layer refuses NaN and ±inf in every float) and at
#: most :data:`MAX_MAGNITUDE` in magnitude.
Finite = Annotated[float, AfterValidator(_bounded)]
PositiveFloat = Annotated[Finite, Field(gt=0)]
NonNegFloat = Annotated[Finite, Field(ge=0)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Vec2 = Annotated[list[Finite], Field(min_length=2, max_length=2)]


class _Model(Model):
    """Every model of the scene: unknown keys refused, no coercion (``bool`` is not a number, a
    string is not a number), NaN and ±inf refused (:mod:`lenssim.scene._model`). A model's
    checker is made when it first validates, so importing the schema costs only the classes;
    defaults that are models are default factories (each instance its own)."""


class Spectral(_Model):
    """A spectrum: tabulated, a CIE illuminant, or a ColorChecker patch's reflectance.

    Exactly one of ``spectrum`` (``[[wavelength_nm, value], ...]``), ``illuminant`` (a
    colour-science illuminant name, e.g. D65, normalised to 1 at 560 nm) or ``colorchecker``
    (a patch name or 0-based index of the colour-science ColorChecker named by
    :data:`lenssim.pipeline.spectra.COLORCHECKER`), times ``scale``.
    """

    spectrum: list[Vec2] | None = None
    illuminant: str | None = None
    colorchecker: str | int | None = None
    scale: NonNegFloat = 1.0


def spectral_values(spec) -> list[tuple[float, float]]:
    """(wavelength_nm, value) pairs of a :class:`Spectral`, as the render gets them
    (:mod:`lenssim.scene.to_mitsuba`) and :func:`lenssim.scene.checks.check_spectra` bounds them."""
    if spec.spectrum is not None:
        return [(float(w), float(v) * spec.scale) for w, v in spec.spectrum]
    import colour  # only scenes that name an illuminant or a ColorChecker patch pay for it

    if spec.illuminant is not None:
        sd = colour.SDS_ILLUMINANTS[spec.illuminant]
        norm = float(sd[560.0])
        return [
            (float(w), float(v) / norm * spec.scale) for w, v in zip(sd.wavelengths, sd.values, strict=True)
        ]
    from lenssim.pipeline.spectra import COLORCHECKER

    checker = colour.SDS_COLOURCHECKERS[COLORCHECKER]
    names = list(checker)
    name = names[spec.colorchecker] if isinstance(spec.colorchecker, int) else spec.colorchecker
    sd = checker[name]
    return [(float(w), float(v) * spec.scale) for w, v in zip(sd.wavelengths, sd.values, strict=True)]


def _spectral(value: dict, what: str, upper: float | None = None) -> Spectral:
    """A :class:`Spectral` from a mapping; a tabulated one's values × scale at most ``upper``
    (a reflectance: 1, as an RGB reflectance; a named patch or illuminant is capped in
    :func:`lenssim.scene.checks.check_spectra`, which reads its data)."""
    spec = Spectral.model_validate(value)
    given = [k for k in ("spectrum", "illuminant", "colorchecker") if getattr(spec, k) is not None]
    if len(given) != 1:
        raise ValueError(f"expected {what} spectrum with exactly one of spectrum, illuminant, colorchecker")
    if spec.spectrum is not None:
        wl = [p[0] for p in spec.spectrum]
        if len(wl) < 2 or any(b <= a for a, b in zip(wl, wl[1:], strict=False)) or wl[0] <= 0:
            raise ValueError(
                "expected [[wavelength_nm, value], ...] with at least 2 increasing, positive wavelengths"
            )
        if any(p[1] < 0 for p in spec.spectrum):
            raise ValueError("expected non-negative spectrum values")
        peak = max(p[1] for p in spec.spectrum) * spec.scale
        if upper is not None and peak > upper:
            raise ValueError(
                f"expected {what} in [0, {upper:g}], got a spectrum whose values × scale reach {peak:.15g}"
            )
    return spec


def _finite_number(c: int | float) -> bool:
    """``c`` is finite and at most :data:`MAX_MAGNITUDE` in magnitude; an int of any size is
    compared exactly (``math.isfinite`` of an int beyond a double's range raises OverflowError)."""
    if isinstance(c, int):
        return -MAX_MAGNITUDE <= c <= MAX_MAGNITUDE
    return math.isfinite(c) and abs(c) <= MAX_MAGNITUDE


def _color(value: Any, *, what: str, upper: float | None = None) -> list[float] | Spectral:
    """A float or an RGB triple, every entry ≥ 0 (and ≤ ``upper``); returned as RGB.

    A mapping is a :class:`Spectral` (tabulated, illuminant or ColorChecker patch)."""
    if isinstance(value, dict) and set(value) & {"spectrum", "illuminant", "colorchecker"}:
        return _spectral(value, what, upper)
    if isinstance(value, bool) or not isinstance(value, int | float | list):
        raise ValueError(f"expected {what}: a number or a list [r, g, b], got {shown(value)}")
    rgb = [value] * 3 if isinstance(value, int | float) else value
    if len(rgb) != 3 or any(isinstance(c, bool) or not isinstance(c, int | float) for c in rgb):
        raise ValueError(f"expected {what}: a number or a list of 3 numbers [r, g, b], got {shown(value)}")
    if not all(_finite_number(c) for c in rgb):
        raise ValueError(f"got {shown(value)}; expected {what} of finite numbers at most {MAX_MAGNITUDE:g}")
    if any(c < 0 for c in rgb) or (upper is not None and any(c > upper for c in rgb)):
        bound = f"in [0, {upper:g}]" if upper is not None else "≥ 0"
        raise ValueError(f"expected {what} {bound}, got {shown(value)}")
    return [float(c) for c in rgb]


class RenderSettings(_Model):
    spp: Annotated[int, Field(gt=0, le=MAX_SPP)] = 64
    """Samples per pixel."""
    seed: Annotated[int, Field(ge=0, lt=2**32)] = 0
    integrator: Literal["path", "direct"] = "path"
    sampler: Literal["independent", "stratified", "multijitter", "orthogonal", "ldsampler"] = "independent"
    """Mitsuba sampler; independent (the default) is what the tests' noise estimates assume."""
    aovs: list[Literal["depth", "normal"]] = []
    """Extra outputs written to ``aovs.exr``: depth (camera-frame z in metres) and normal (world
    space); each name at most once. See :mod:`lenssim.rendering.aovs`."""
    max_depth: Annotated[int, Field(ge=1, le=MAX_DEPTH)] = 8
    """Longest path (path integrator only)."""
    variant: str = "auto"
    """auto (cuda > llvm > scalar) | rgb | spectral | an explicit Mitsuba variant."""
    filter: Literal["box", "tent", "gaussian", "mitchell", "catmullrom", "lanczos"] = "box"
    """Reconstruction filter; box (the default) makes a pixel the mean over its own area."""
    max_samples_per_pass: Annotated[int, Field(ge=1, lt=2**32)] = 2**28
    """Wavefront size limit: spp is split into passes of at most this many samples in all."""
    time_slices: Annotated[int, Field(ge=1, le=MAX_TIME_SLICES)] | Literal["auto"] = "auto"
    """Time slices for moving objects (each one a render at spp); auto: ceil(path / 0.5 px), the
    longest image path of a moving object over the frame, at most 256 (1 without object motion).
    See :mod:`lenssim.camera.motion`."""

    @field_validator("aovs")
    @classmethod
    def _aovs_once(cls, v: list[str]) -> list[str]:
        # linear in the list's length (a 10⁵-entry list is checked in milliseconds)
        twice = sorted(a for a, n in collections.Counter(v).items() if n > 1)
        if twice:
            raise ValueError(f"expected each AOV at most once, got {', '.join(twice)} twice")
        return v


#: ISO 100 corresponds to this conversion gain (DN per electron); ``iso`` scales it linearly.
BASE_GAIN_DN_PER_E_AT_ISO100 = 0.25


class Sensor(_Model):
    width_mm: PositiveFloat = 36.0
    resolution: Annotated[
        list[Annotated[int, Field(gt=0, le=MAX_RESOLUTION_SIDE)]], Field(min_length=2, max_length=2)
    ] = [
        768,
        512,
    ]
    """[W, H] in pixels, W·H ≤ MAX_PIXELS; pixels are square, so the height in mm is width_mm · H / W."""
    # --- capture (used when the scene has a `pipeline` section) ---
    cfa: Literal["RGGB", "BGGR", "GRBG", "GBRG", "none"] = "RGGB"
    """Bayer pattern read from the top-left 2×2 block row by row, or none (3 values per pixel)."""
    sensitivities: str | None = None
    """A colour-science camera (colour.MSDS_CAMERA_SENSITIVITIES) or a CSV file
    (wavelength_nm, r, g, b); spectral variants only. None: the RGB stand-in."""
    quantum_efficiency: Annotated[Finite, Field(gt=0, le=1)] = 0.6
    """Peak quantum efficiency (of the sensitivities, or of every channel in the RGB stand-in)."""
    full_well_e: PositiveFloat = 30000.0
    read_noise_e: NonNegFloat = 2.0
    dark_current_e_per_s: NonNegFloat = 1.0
    gain_dn_per_e: PositiveFloat | None = None
    """Conversion gain K; default from ``iso`` (0.25 DN/e⁻ at ISO 100), else 0.25."""
    iso: PositiveFloat | None = None
    adc_bits: Annotated[int, Field(ge=1, le=32)] = 12
    black_level_dn: NonNegFloat = 64.0
    noise: bool = True
    """False gives the noise-free expected signal."""

    @field_validator("sensitivities")
    @classmethod
    def _csv_beside_the_scene(cls, v: str | None, info: ValidationInfo) -> str | None:
        # A CSV file is named relative to the scene file; it is made absolute as the scene is
        # read (the loader passes base_dir), so every later use reads the same file wherever
        # lenssim runs from.
        base = (info.context or {}).get("base_dir")
        if v is None or base is None or not v.lower().endswith(".csv"):
            return v
        return str(resolve_path(base, v).resolve())

    @property
    def gain(self) -> float:
        if self.gain_dn_per_e is not None:
            return self.gain_dn_per_e
        return BASE_GAIN_DN_PER_E_AT_ISO100 * (self.iso or 100.0) / 100.0


class Intrinsics(_Model):
    fx: PositiveFloat
    fy: PositiveFloat
    cx: Finite
    cy: Finite
    skew: Finite = 0.0


class Distortion(_Model):
    """OpenCV's Brown–Conrady lens distortion on normalised coordinates (``cv2.projectPoints``).

    Radial k1, k2, k3 (k1 < 0 barrel, k1 > 0 pincushion), tangential p1, p2, and the rational
    denominator k4, k5, k6; all default to 0. See ``docs/physics.md`` (Lens distortion)."""

    k1: Finite = 0.0
    k2: Finite = 0.0
    p1: Finite = 0.0
    p2: Finite = 0.0
    k3: Finite = 0.0
    k4: Finite = 0.0
    k5: Finite = 0.0
    k6: Finite = 0.0

    def coefficients(self) -> tuple[float, ...]:
        """(k1, k2, p1, p2, k3, k4, k5, k6), OpenCV's order."""
        return (self.k1, self.k2, self.p1, self.p2, self.k3, self.k4, self.k5, self.k6)


class FisheyeCoefficients(_Model):
    """OpenCV's fisheye model θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸); all default to 0
    (the ideal equidistant fisheye r = f·θ)."""

    k1: Finite = 0.0
    k2: Finite = 0.0
    k3: Finite = 0.0
    k4: Finite = 0.0

    def coefficients(self) -> tuple[float, float, float, float]:
        return (self.k1, self.k2, self.k3, self.k4)


class Pose(_Model):
    """Either look-at form (position, look_at, up; the defaults) or extrinsics (R, t)."""

    position: Vec3 = [0.0, 0.0, 0.0]
    look_at: Vec3 = [0.0, 0.0, 1.0]
    up: Vec3 = [0.0, -1.0, 0.0]
    """The world direction that appears up in the image (OpenCV camera: −y)."""
    R: Annotated[list[Vec3], Field(min_length=3, max_length=3)] | None = None
    t: Vec3 | None = None

    @model_serializer(mode="wrap")
    def _one_form(self, handler):
        # The record of an extrinsics pose holds R and t alone: the look-at defaults are not its
        # pose (and recorded beside R, t they would make the record unloadable).
        data = handler(self)
        if self.R is not None or self.t is not None:
            for key in ("position", "look_at", "up"):
                if key not in self.model_fields_set:
                    data.pop(key, None)
        return data


class Stop(_Model):
    """A circular stop (e.g. the lens barrel's front opening), coaxial, in front of the lens."""

    stop_diameter_mm: PositiveFloat
    stop_distance_mm: PositiveFloat
    """Distance in front of the lens (object side)."""


class Aperture(_Model):
    """The aperture's shape: circular (blades = 0), a regular polygon, or a transmission mask."""

    blades: Annotated[int, Field(ge=0, le=MAX_BLADES)] = 0
    """0: circular; n ≥ 3: regular n-gon inscribed in the circle of diameter f/N (thin lens) or
    aperture_diameter_mm (pinhole)."""
    rotation_deg: Finite = 0.0
    """Angle of the first vertex from camera +x toward +y (image right toward down)."""
    mask: str | None = None
    """Grey image (PNG, linear 8/16-bit transmission = value / max) spanning the square
    circumscribing the aperture circle, row 0 at camera −y; relative to the scene file."""


AngularVelocity = Annotated[
    list[Annotated[Finite, Field(ge=-MAX_ANGULAR_VELOCITY_DEG_S, le=MAX_ANGULAR_VELOCITY_DEG_S)]],
    Field(min_length=3, max_length=3),
]


class PoseTo(_Model):
    """The camera pose reached at the end of the frame (look-at form)."""

    position: Vec3
    look_at: Vec3
    up: Vec3 = [0.0, -1.0, 0.0]


class CameraMotion(_Model):
    """Constant velocities (world frame, about the camera centre) or a second pose ``to``."""

    angular_velocity_deg_s: AngularVelocity | None = None
    """[wx, wy, wz], right-hand rule about the world axes through the camera centre."""
    velocity_m_s: Vec3 | None = None
    to: PoseTo | None = None
    """Reached at the end of the frame (the last row's end); rotation along the geodesic,
    position linearly."""


class Shutter(_Model):
    type: Literal["global", "rolling"] = "global"
    readout_s: Annotated[PositiveFloat, Field(le=MAX_EXPOSURE_S)] | None = None
    """Time to read the frame, row by row (rolling: required; global: recorded, no effect)."""
    direction: Literal["top_to_bottom", "bottom_to_top"] = "top_to_bottom"


class ObjectMotion(_Model):
    """Constant during the frame: x(t) = c + Rot(ω t)(x₀ − c) + v t (world frame)."""

    velocity_m_s: Vec3 = [0.0, 0.0, 0.0]
    angular_velocity_deg_s: AngularVelocity = [0.0, 0.0, 0.0]
    center: Vec3 | None = None
    """Centre of rotation; default the object's centre (a mesh's transform.translate)."""


class Lens(_Model):
    """A real lens (model lens_system): a lens file or inline surfaces, object side first
    (lenssim/optics/prescription.py reads them; docs/scene-format.md)."""

    file: str | None = None
    """A ``.zmx`` (Zemax sequential), ``.dat`` (pbrt) or ``.yaml`` lens file, or a shipped lens."""
    surfaces: list[dict[str, Any]] | None = None
    """Inline: ``{radius_mm, thickness_mm, semi_diameter_mm, material, conic, aspheric, stop}``."""
    reference_wavelength_nm: Annotated[PositiveFloat, Field(ge=300.0, le=1100.0)] = 587.5618
    """Wavelength of the first-order data, the f-number and the focusing (the d line)."""
    coating_losses: bool = False
    """Multiply each ray's weight by the unpolarised Fresnel transmittance of every surface (an
    uncoated lens); default: no reflection losses."""


class Camera(_Model):
    model: Literal["pinhole", "thin_lens", "fisheye", "orthographic", "weak_perspective", "lens_system"]
    exposure_s: Annotated[PositiveFloat, Field(le=MAX_EXPOSURE_S)] | Literal["auto"] = 0.01
    """Exposure time (used by the sensor pipeline), or ``auto``: chosen by the pipeline."""
    sensor: Sensor = Field(default_factory=Sensor)
    focal_length_mm: PositiveFloat | None = None
    f_number: PositiveFloat | None = None
    focus_distance_m: PositiveFloat | None = None
    aperture_diameter_mm: NonNegFloat = 0.0
    intrinsics: Intrinsics | None = None
    pose: Pose = Field(default_factory=Pose)
    radiometry: Literal["irradiance", "radiance"] = "irradiance"
    aperture: Aperture = Field(default_factory=Aperture)
    vignetting: list[Stop] = []
    """One stop or a list; a ray leaving the lens toward the scene that misses any carries nothing."""
    match_scene_sensor: bool = False
    """Take model, pose, field of view and resolution (and a thinlens's aperture and focus) from
    the first sensor of ``mitsuba_scene``; keys given here override them."""
    diffraction: Literal["none", "fraunhofer", "fresnel"] = "none"
    """fraunhofer (or true): convolve the irradiance image with the aperture's far-field PSF per
    colour channel; fresnel: a pinhole's exact near-field PSF (shadow + diffraction) for far
    objects, which replaces the geometric blur of the hole."""
    motion: CameraMotion | None = None
    """The camera's motion during the frame; the plugin moves each ray with its time."""
    shutter: Shutter = Field(default_factory=Shutter)
    """global: every row integrates over [0, exposure_s]; rolling: row v over
    [t_v, t_v + exposure_s], t_v = v · readout_s / H (v counted from the first row read)."""
    distortion: Distortion | None = None
    """Brown–Conrady distortion (pinhole and thin_lens): the camera renders the distorted image."""
    fisheye: FisheyeCoefficients | None = None
    """Model fisheye only: the angle polynomial's k1..k4 (default: all 0, equidistant)."""
    view_width_m: PositiveFloat | None = None
    """Model orthographic only: width of the viewed region in metres (square pixels)."""
    reference_depth_m: PositiveFloat | None = None
    """Model weak_perspective only: the depth Z₀ at which every point is projected."""
    lens: Lens | None = None
    """Model lens_system only: the prescription traced ray by ray (lenssim/optics/lens_trace.py)."""
    sensor_distance_mm: PositiveFloat | None = None
    """Model lens_system only: last vertex to sensor, instead of focusing at focus_distance_m."""

    @field_validator("exposure_s", mode="before")
    @classmethod
    def _seconds_or_auto(cls, v):
        if (
            isinstance(v, bool)
            or not isinstance(v, int | float | str)
            or (isinstance(v, str) and v != "auto")
        ):
            raise ValueError(
                f"got {shown(v)}; expected a time in seconds, 0 < t ≤ {MAX_EXPOSURE_S:g}, or auto"
            )
        return v

    @field_validator("diffraction", mode="before")
    @classmethod
    def _diffraction_bool(cls, v):
        return {True: "fraunhofer", False: "none"}.get(v, v) if isinstance(v, bool) else v

    @field_validator("vignetting", mode="before")
    @classmethod
    def _one_or_more_stops(cls, v):
        return [v] if isinstance(v, dict) else v


class Checkerboard(_Model):
    squares: Annotated[list[Annotated[int, Field(gt=0, le=MAX_SQUARES)]], Field(min_length=2, max_length=2)]
    colors: Annotated[list[Any], Field(min_length=2, max_length=2)]

    @field_validator("colors")
    @classmethod
    def _colors(cls, v):
        return [_color(c, what="a reflectance", upper=1.0) for c in v]


class CheckerboardTexture(_Model):
    checkerboard: Checkerboard


class ImageTexture(_Model):
    image: str
    """PNG/JPEG/EXR file, relative to the scene file; 8-bit images are sRGB-decoded. On a
    rectangle the image's top edge lies along +height (normal × width) and its left edge at
    −width."""


class _Object(_Model):
    emission: Any = None
    """Radiance W·m⁻²·sr⁻¹ (float or RGB); a rectangle or disk emits on its ``normal`` side."""
    reflectance: Any = None
    """Diffuse albedo: float, RGB, {checkerboard: ...} or {image: file}. Default 0.5, or 0 for an
    object with an emission (a pure emitter)."""
    name: str | None = None
    motion: ObjectMotion | None = None
    """Constant motion during the frame (rendered in ``render.time_slices``)."""
    bsdf: dict[str, Any] | None = None
    """A Mitsuba BSDF plugin instead of the diffuse ``reflectance``: ``{type: conductor,
    material: Al}``; numbers, [r, g, b] lists, strings, booleans and nested ``{type: ...}``
    plugins, checked against the plugin's parameters (:mod:`lenssim.scene.mitsuba_xml`)."""

    @field_validator("bsdf")
    @classmethod
    def _bsdf_type(cls, v):
        if v is not None and not isinstance(v.get("type"), str):
            raise ValueError("expected a Mitsuba BSDF as a mapping with a `type`, e.g. {type: conductor}")
        return v

    @field_validator("emission")
    @classmethod
    def _emission(cls, v):
        return None if v is None else _color(v, what="an emitted radiance")

    @field_validator("reflectance")
    @classmethod
    def _reflectance(cls, v):
        if v is None:
            return None
        if isinstance(v, dict):
            if set(v) & {"spectrum", "illuminant", "colorchecker"}:
                return _spectral(v, "a reflectance", upper=1.0)
            if "checkerboard" in v:
                return CheckerboardTexture.model_validate(v)
            if "image" in v:
                return ImageTexture.model_validate(v)
            raise ValueError(
                f"expected a reflectance: a number, [r, g, b], {{checkerboard: ...}} or "
                f"{{image: file}}, got a mapping with keys {sorted(v)}"
            )
        return _color(v, what="a reflectance", upper=1.0)


class Sphere(_Object):
    type: Literal["sphere"]
    center: Vec3
    radius: PositiveFloat


class Rectangle(_Object):
    type: Literal["rectangle"]
    center: Vec3
    size: Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)]
    """[width, height] in metres; width runs along world +x projected onto the plane (world +z
    when the normal is along x), height along normal × width."""
    normal: Vec3


class Disk(_Object):
    type: Literal["disk"]
    center: Vec3
    radius: PositiveFloat
    normal: Vec3


class Rotation(_Model):
    axis: Vec3
    angle_deg: Finite


class Transform(_Model):
    """Applied as scale, then rotate, then translate."""

    translate: Vec3 = [0.0, 0.0, 0.0]
    rotate: Rotation | None = None
    scale: PositiveFloat | Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)] = 1.0


class Cube(_Object):
    type: Literal["cube"]
    center: Vec3
    size: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]
    rotate: Rotation | None = None


class Mesh(_Object):
    type: Literal["mesh"]
    file: str
    """.obj or .ply, relative to the scene file."""
    transform: Transform = Field(default_factory=Transform)
    face_normals: bool = False


SceneObject = Annotated[Sphere | Rectangle | Disk | Cube | Mesh, Field(discriminator="type")]


def _type_tags(union) -> tuple[str, ...]:
    """The ``type`` values of a discriminated union's models, in declaration order."""
    members = typing.get_args(typing.get_args(union)[0])
    return tuple(typing.get_args(m.model_fields["type"].annotation)[0] for m in members)


class ConstantLight(_Model):
    type: Literal["constant"]
    radiance: Any
    """W·m⁻²·sr⁻¹ from every direction."""

    _v = field_validator("radiance")(lambda cls, v: _color(v, what="a radiance"))


class PointLight(_Model):
    type: Literal["point"]
    position: Vec3
    intensity: Any
    """W·sr⁻¹."""

    _v = field_validator("intensity")(lambda cls, v: _color(v, what="an intensity"))


class DirectionalLight(_Model):
    type: Literal["directional"]
    direction: Vec3
    """Direction the light travels in."""
    irradiance: Any
    """W·m⁻² on a surface facing the light."""

    _v = field_validator("irradiance")(lambda cls, v: _color(v, what="an irradiance"))


class SpotLight(_Model):
    type: Literal["spot"]
    position: Vec3
    look_at: Vec3
    intensity: Any
    """W·sr⁻¹ on the axis."""
    cutoff_angle_deg: Annotated[Finite, Field(gt=0, le=90)] = 20.0
    beam_width_deg: Annotated[Finite, Field(gt=0, le=90)] | None = None
    """Full-intensity half-angle; default 3/4 of the cutoff (Mitsuba's default)."""

    _v = field_validator("intensity")(lambda cls, v: _color(v, what="an intensity"))


SceneLight = Annotated[ConstantLight | PointLight | DirectionalLight | SpotLight, Field(discriminator="type")]

#: The ``type`` names of objects and of lights.
OBJECT_TYPES = _type_tags(SceneObject)
LIGHT_TYPES = _type_tags(SceneLight)


class WhiteBalance(_Model):
    method: Literal["illuminant", "gray_world", "none"] | None = None
    illuminant: str = "D65"
    gains: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)] | None = None


class ColourCorrection(_Model):
    matrix: Annotated[list[Vec3], Field(min_length=3, max_length=3)]


class Pipeline(_Model):
    """After the render: electrons, CFA, noise, ADC, then processing to an sRGB image."""

    demosaic: Literal["bilinear", "malvar2004", "menon2007"] = "menon2007"
    white_balance: WhiteBalance = Field(default_factory=lambda: WhiteBalance(method="illuminant"))
    """{method: illuminant, illuminant: D65} | {method: gray_world} | {method: none} |
    {gains: [r, g, b]}; a bare string is the method."""
    color_correction: Literal["colorchecker", "none"] | ColourCorrection = "colorchecker"
    """colorchecker: a 3×3 camera RGB → XYZ matrix fitted on the 24 patches for the
    sensitivities under the white-balance illuminant (RGB variants: the renderer's own
    linear-sRGB → XYZ matrix); none: camera RGB taken as linear sRGB; {matrix: 3×3}."""
    output: Literal["srgb"] = "srgb"
    flat_field: Literal["none", "analytic"] = "none"
    """analytic: divide by the optics' relative illumination before demosaicing."""

    @field_validator("white_balance", mode="before")
    @classmethod
    def _wb(cls, v):
        if isinstance(v, str):
            return {"method": v}
        if isinstance(v, dict) and "gains" in v and "method" not in v:
            return {**v, "method": None}
        return v


class MitsubaScene(_Model):
    """An existing Mitsuba 3 XML scene to start from (``docs/scene-format.md``, Mitsuba scenes)."""

    file: str
    """The XML file, relative to the scene file."""
    unit_m: PositiveFloat = 1.0
    """Metres per scene unit of the XML (0.001: the XML is in millimetres)."""
    parameters: dict[str, str | int | float] = {}
    """Values for the XML's ``<default name=...>`` parameters (``$spp``, ``$res``, ...)."""


class Scene(_Model):
    name: str | None = None
    """Output folder name; default: the scene file's stem."""
    mitsuba_scene: MitsubaScene | None = None
    """Base scene: its shapes, emitters, media and (unless ``render.integrator`` is given)
    integrator are kept, ``objects`` and ``lights`` are added, its sensor is replaced."""
    render: RenderSettings = Field(default_factory=RenderSettings)
    camera: Camera
    objects: list[SceneObject] = []
    lights: list[SceneLight] = []
    pipeline: Pipeline | None = None
    """The sensor pipeline; without it only the irradiance image is written."""
