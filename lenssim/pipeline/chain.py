"""The sensor chain after the optics: irradiance → electrons → CFA → noise/ADC → processed sRGB.

Capture (units in names)
    * Spectral variants with ``sensitivities``: the film's three channels are the quantum
      efficiency curves η_c(λ) (peak ``quantum_efficiency``, shape s_c(λ)/λ of the camera's
      per-power sensitivities) multiplied by λ in nm, so a pixel's channel c renders
      ∫ E(λ)·η_c(λ)·λ dλ and the photoelectrons are that × 1e-9/(h·c) × pixel area × exposure:
      μ_e = t·A·∫ E(λ)·λ/(h·c)·η_c(λ) dλ.
    * RGB variants (the stand-in): each channel's irradiance E_c in W/m² is taken as
      monochromatic at :data:`RGB_WAVELENGTHS_NM` (610, 540, 465 nm) with the peak quantum
      efficiency: μ_e = E_c·t·A·λ_c/(h·c)·η.
    Then the CFA keeps one channel per pixel, and :func:`lenssim.pipeline.noise.expose` applies
    the EMVA 1288 model (shot noise, dark current, read noise, full well, gain, black level,
    ADC), with a generator seeded by the scene seed.

Exposure
    ``camera.exposure_s`` in seconds, or ``auto``: :func:`auto_exposure_s` (highlight metering,
    the 99th percentile of the expected electrons per CFA site at half the saturation capacity).
    Pixels clipped at the full well and at the ADC maximum are counted
    (``info["saturation"]``); above :data:`SATURATION_WARN_FRACTION` a one-line warning says so.

Processing (docs/pipeline.md; :data:`PIPELINE_ORDER`, recorded as ``info["pipeline_order"]``)
    black level → optional flat field → white-balance gains on the mosaic sites, clipped at the
    saturation level × the smallest gain (:func:`lenssim.pipeline.white_balance.highlight_clip_level`,
    dcraw's ``scale_colors``) → demosaic → colour correction to XYZ → linear sRGB through
    :func:`lenssim.pipeline.colour_correction.xyz_to_linear_srgb` (Bradford adaptation from the
    white of :func:`adaptation_source` to D65) → preview exposure rule → sRGB encoding.
    Balancing before demosaicing is what dcraw, LibRaw and camera ISPs do: Malvar 2004's gradient
    correction and Menon 2007's colour differences assume the channels are on a comparable scale,
    which a raw mosaic is not (a white gives electrons ∝ λ_c in the RGB stand-in).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

# The RGB stand-in's nominal channel wavelengths are the ones diffraction uses (defined beside the
# analytic formulas, so that the pipeline does not import scipy.signal through diffraction).
from lenssim.optics.analytic import RGB_WAVELENGTHS_NM
from lenssim.pipeline import cfa as cfa_mod
from lenssim.pipeline import demosaic as demosaic_mod
from lenssim.pipeline import electrons as electrons_mod
from lenssim.pipeline import noise as noise_mod
from lenssim.pipeline import white_balance as wb_mod
from lenssim.units import UM_PER_MM

#: The seed stream of the sensor noise is separate from the renderer's sampler.
NOISE_SEED_SALT = 0x5E_45_0A

#: A warning is given when more than this fraction of the pixels clip (0.1 %).
SATURATION_WARN_FRACTION = 1e-3

#: The processing steps in the order :func:`process` runs them (``flat_field`` only when asked).
PIPELINE_ORDER: tuple[str, ...] = (
    "black_level",
    "flat_field",
    "white_balance",
    "demosaic",
    "color_correction",
    "chromatic_adaptation",
    "output_encoding",
)

#: Auto exposure (:func:`auto_exposure_s`): this percentile of the expected electrons per site…
AUTO_EXPOSURE_PERCENTILE = 99.0
#: …is placed at this fraction of the saturation capacity (one stop of headroom).
AUTO_EXPOSURE_TARGET_FRACTION = 0.5
#: The longest exposure auto exposure picks: the scene format's limit for exposure_s
#: (``lenssim.scene.schema.MAX_EXPOSURE_S``, one hour; a test pins that the two agree). A dimmer
#: scene is exposed for this long and comes out darker than the rule's target, as a camera's
#: longest shutter time does.
AUTO_EXPOSURE_MAX_S = 3600.0


@dataclass
class SensorResult:
    """Everything the chain produced, for the output folder and for tests."""

    electrons: np.ndarray
    """H×W×3 expected photoelectrons per channel (before the CFA)."""
    raw_dn: np.ndarray
    """H×W raw digital numbers (H×W×3 without a CFA), black level included."""
    camera_rgb: np.ndarray
    """H×W×3 demosaiced camera RGB, black level subtracted, DN, white-balanced: the gains
    (green = 1) were applied to the mosaic before demosaicing (``info["demosaiced_white_balanced"]``)."""
    xyz: np.ndarray
    """H×W×3 CIE XYZ after white balance and colour correction (arbitrary exposure scale)."""
    srgb8: np.ndarray
    """H×W×3 uint8 display image."""
    srgb_linear: np.ndarray | None = None
    """H×W×3 linear sRGB (D65 white, after the chromatic adaptation), before the preview scale."""
    info: dict = field(default_factory=dict)
    """Pattern, noise parameters, gains, matrix, exposure scale: recorded in meta.json."""


def sensor_noise(sensor) -> noise_mod.SensorNoise:
    """The EMVA 1288 parameters of a scene's ``camera.sensor``."""
    return noise_mod.SensorNoise(
        full_well_e=sensor.full_well_e,
        read_noise_e=sensor.read_noise_e,
        dark_current_e_per_s=sensor.dark_current_e_per_s,
        gain_dn_per_e=sensor.gain,
        adc_bits=sensor.adc_bits,
        black_level_dn=sensor.black_level_dn,
    )


def film_channel_curves(sensitivities: str, peak_qe: float, wavelengths_nm=None):
    """(wavelengths_nm, 3 curves) for a spectral film: η_c(λ)·λ_nm (see the module notes)."""
    from lenssim.pipeline.spectra import quantum_efficiency_curves, resolve_sensitivities

    sens = resolve_sensitivities(sensitivities)
    wl = np.asarray(sens.wavelengths if wavelengths_nm is None else wavelengths_nm, dtype=float)
    eta = quantum_efficiency_curves(sens, wl, peak_qe)
    return wl, eta * wl[:, None]


def electrons_from_render(
    image: np.ndarray, camera, geom, spectral_film: bool, exposure_s: float | None = None
) -> np.ndarray:
    """Expected photoelectrons (H×W×3) from a rendered sensor image, for ``exposure_s``
    (default ``camera.exposure_s``; it must be a number here, see :func:`auto_exposure_s`)."""
    pitch_um = geom.pixel_pitch_mm[0] * UM_PER_MM
    t = camera.exposure_s if exposure_s is None else exposure_s
    if spectral_film:
        area_m2 = float(electrons_mod.pixel_area_m2(pitch_um))
        # The film holds ∫E·η·λ_nm dλ; λ_nm/(h·c) per joule is 1 / (photon energy at 1 nm).
        per_joule_nm = 1.0 / float(electrons_mod.photon_energy_j(1.0))
        return np.asarray(image, dtype=float) * per_joule_nm * area_m2 * t
    return electrons_mod.electrons_from_irradiance(
        np.asarray(image, dtype=float),
        t,
        pitch_um,
        np.asarray(RGB_WAVELENGTHS_NM),
        camera.sensor.quantum_efficiency,
    )


def auto_exposure_s(electrons_per_s: np.ndarray, params: noise_mod.SensorNoise) -> float:
    """The exposure a highlight-metering auto exposure picks, from the noise-free electrons.

    Parameters
    ----------
    electrons_per_s : ndarray
        Expected photoelectrons per second of each CFA site (the mosaic; H×W×3 without a CFA),
        before any noise: the rendered irradiance through :func:`electrons_from_render` for 1 s.
    params : SensorNoise
        The sensor (its saturation capacity and dark current).

    Returns
    -------
    float
        t in seconds such that the :data:`AUTO_EXPOSURE_PERCENTILE` (99th) percentile of the
        sites' expected charge, signal plus dark current, is :data:`AUTO_EXPOSURE_TARGET_FRACTION`
        (50 %) of the saturation capacity N_sat (the lower of the full well and the ADC limit,
        :attr:`SensorNoise.saturation_e`):

        .. math:: t = \\frac{0.5\\, N_\\mathrm{sat}}{P_{99}(\\dot n_e) + \\dot n_d}

    Raises
    ------
    ValueError
        When the percentile is zero (a black scene: no exposure meters it).

    Notes
    -----
    Highlight metering (as the "highlight-weighted" modes of camera makers and the
    saturation-based speed of ISO 12232, which also exposes from the clipping level with
    headroom): the brightest 1 % of the sites may clip (specular highlights, light sources), the
    rest keeps one stop below saturation, room for shot noise and for the percentile's pixels
    that lie above it. The electrons are linear in t, so doubling the scene's radiance halves t.

    Examples
    --------
    >>> params = noise_mod.SensorNoise(full_well_e=10000.0, dark_current_e_per_s=0.0)
    >>> auto_exposure_s(np.full(100, 1e6), params)
    0.005
    """
    rate = np.asarray(electrons_per_s, dtype=float)
    p = float(np.percentile(rate, AUTO_EXPOSURE_PERCENTILE)) if rate.size else 0.0
    if not np.isfinite(p) or p <= 0:
        raise ValueError(f"the image is black (its {AUTO_EXPOSURE_PERCENTILE:g}th percentile is 0)")
    return AUTO_EXPOSURE_TARGET_FRACTION * params.saturation_e / (p + params.dark_current_e_per_s)


def capture(mean_electrons: np.ndarray, camera, seed: int, exposure_s: float | None = None) -> np.ndarray:
    """Raw DN: the CFA picks one channel per pixel, then noise and the ADC (seeded)."""
    return capture_counted(mean_electrons, camera, seed, exposure_s)[0]


def capture_counted(
    mean_electrons: np.ndarray, camera, seed: int, exposure_s: float | None = None
) -> tuple[np.ndarray, dict]:
    """:func:`capture` and its saturation counts (:func:`lenssim.pipeline.noise.expose_counted`)."""
    sensor = camera.sensor
    t = camera.exposure_s if exposure_s is None else exposure_s
    mosaic_e = cfa_mod.mosaic(mean_electrons, sensor.cfa)
    rng = np.random.default_rng([int(seed), NOISE_SEED_SALT])
    return noise_mod.expose_counted(mosaic_e, t, sensor_noise(sensor), rng, noise=sensor.noise)


def saturation_warning(saturation: dict) -> str | None:
    """The one-line warning for a saturation report above :data:`SATURATION_WARN_FRACTION`."""
    parts = [
        f"{100 * saturation[key]:.1f} % of pixels clipped at {what}"
        for key, what in (("full_well_fraction", "full well"), ("adc_max_fraction", "the ADC maximum"))
        if saturation[key] > SATURATION_WARN_FRACTION
    ]
    if not parts:
        return None
    return f"lenssim: {' and '.join(parts)}; lower camera.exposure_s or raise the f-number"


def _white_response(camera, spectral_film: bool, illuminant: str) -> np.ndarray:
    """Camera response (relative) to a perfect white under ``illuminant``."""
    if spectral_film:
        from lenssim.pipeline.spectra import camera_rgb

        return camera_rgb(1.0, illuminant, camera.sensor.sensitivities)
    # RGB stand-in: the renderer turns the illuminant into linear sRGB (no adaptation), and a
    # channel's electrons are ∝ E_c·λ_c (the same QE in each channel).
    return _illuminant_linear_srgb(illuminant) * np.asarray(RGB_WAVELENGTHS_NM, dtype=float)


def _illuminant_linear_srgb(illuminant: str) -> np.ndarray:
    if illuminant == "D65":
        return np.ones(3)  # sRGB's own white; skips importing colour-science
    import colour

    from lenssim.pipeline.spectra import white_xyz

    to_rgb = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB, dtype=float)
    return to_rgb @ white_xyz(illuminant)


def adaptation_source(pipeline, spectral_film: bool) -> tuple[tuple[float, float], str]:
    """The source white of the chromatic adaptation, and why (the rules of
    :mod:`lenssim.pipeline.colour_correction`): the white that a white-balanced neutral has
    after the colour correction."""
    from lenssim.pipeline.colour_correction import SRGB_WHITE_XY

    wb = pipeline.white_balance
    if not spectral_film:
        return SRGB_WHITE_XY, "RGB variant: the white balance equalises the white in linear sRGB (D65)"
    if wb.gains is None and wb.method == "none":
        return SRGB_WHITE_XY, "white_balance none: nothing is known to be neutral, so no adaptation"
    if pipeline.color_correction == "none":
        return SRGB_WHITE_XY, "color_correction none: camera RGB is shown as linear sRGB (white D65)"
    if wb.illuminant == "D65":
        # The spectral D65 white is (0.31272, 0.32903); adapting it to sRGB's rounded white
        # would move colours by < 1e-4.
        return SRGB_WHITE_XY, "white_balance.illuminant D65 is sRGB's white"
    from lenssim.pipeline.spectra import whitepoint_xy

    x, y = whitepoint_xy(wb.illuminant)
    how = "white_balance.gains" if wb.gains is not None else f"white_balance {wb.method}"
    return (float(x), float(y)), f"{how}: a neutral maps to the white of {wb.illuminant}"


def _colour_matrix(pipeline, camera, spectral_film: bool) -> tuple[np.ndarray, str]:
    cc = pipeline.color_correction
    if not isinstance(cc, str):
        return np.asarray(cc.matrix, dtype=float), "given"
    import colour

    srgb_to_xyz = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ, dtype=float)
    if cc == "none" or not spectral_film:
        # RGB variants: after white balance the camera RGB is the renderer's linear sRGB.
        return srgb_to_xyz, "sRGB primaries" if cc != "none" else "none (camera RGB as linear sRGB)"
    from lenssim.pipeline.colour_correction import fit_colorchecker_matrix

    illuminant = pipeline.white_balance.illuminant
    fit = fit_colorchecker_matrix(camera.sensor.sensitivities, illuminant)
    return np.asarray(fit.matrix, dtype=float), f"ColorChecker fit ({fit.method}) under {illuminant}"


def _white_balance_gains(linear: np.ndarray, camera, pipeline, spectral_film: bool) -> np.ndarray:
    wb = pipeline.white_balance
    if wb.gains is not None:
        return np.asarray(wb.gains, dtype=float)
    if wb.method == "illuminant":
        return wb_mod.gains_from_illuminant(_white_response(camera, spectral_film, wb.illuminant))
    if wb.method == "gray_world":
        # The demosaiced image does not exist yet: the means over each channel's own sites.
        return wb_mod.gains_gray_world_mosaic(linear, camera.sensor.cfa)
    return np.ones(3)


def process(
    raw_dn: np.ndarray, camera, pipeline, geom, spectral_film: bool, exposure_s: float | None = None
) -> SensorResult:
    """Black level, flat field, white balance on the mosaic, demosaic, colour correction, sRGB
    (:data:`PIPELINE_ORDER`).

    Raises :class:`lenssim.pipeline.white_balance.NoLightError` for gray_world on a black image
    (:func:`run` turns it into a scene error)."""
    from lenssim.io.png import preview_scale, srgb_encode
    from lenssim.pipeline.colour_correction import chromatic_adaptation_record, xyz_to_linear_srgb

    sensor = camera.sensor
    steps = ["black_level"]
    linear = np.asarray(raw_dn, dtype=float) - sensor.black_level_dn
    # Where a site saturates, in DN above black: the full well or the ADC's largest code.
    saturation_dn = sensor.gain * sensor_noise(sensor).saturation_e
    saturation = np.full(linear.shape[:2], saturation_dn)
    if pipeline.flat_field == "analytic":
        from lenssim.pipeline.flatfield import correct, relative_illumination

        flat = relative_illumination(geom)
        linear = correct(linear, flat).image
        saturation = correct(saturation, flat).image  # the clip level moves with the signal
        steps.append("flat_field")
    gains = _white_balance_gains(linear, camera, pipeline, spectral_film)
    clip_level = wb_mod.highlight_clip_level(saturation, gains)
    balanced, n_clipped = wb_mod.apply_gains_mosaic(linear, sensor.cfa, gains, clip_level)
    steps.append("white_balance")
    rgb = demosaic_mod.demosaic(balanced, sensor.cfa, pipeline.demosaic)
    steps.append("demosaic")
    matrix, matrix_source = _colour_matrix(pipeline, camera, spectral_film)
    xyz = rgb @ matrix.T
    steps.append("color_correction")
    source_white_xy, source_reason = adaptation_source(pipeline, spectral_film)
    srgb_linear = xyz_to_linear_srgb(xyz, source_white_xy)
    steps.append("chromatic_adaptation")
    scale = preview_scale(srgb_linear)
    srgb8 = np.round(255.0 * srgb_encode(np.clip(srgb_linear * scale, 0.0, 1.0))).astype(np.uint8)
    steps.append("output_encoding")
    wb = pipeline.white_balance
    info = {
        "cfa": sensor.cfa,
        "exposure_s": camera.exposure_s if exposure_s is None else exposure_s,
        "sensitivities": sensor.sensitivities,
        "capture_model": "spectral film: η_c(λ) from the camera's sensitivities"
        if spectral_film
        else f"RGB stand-in: channels monochromatic at {list(RGB_WAVELENGTHS_NM)} nm, "
        f"QE {sensor.quantum_efficiency}",
        "noise": {**sensor_noise(sensor).as_dict(), "enabled": sensor.noise},
        "pipeline_order": steps,
        "demosaic": pipeline.demosaic,
        "demosaiced_white_balanced": True,
        "white_balance": {
            "method": wb.method if wb.gains is None else "gains",
            "illuminant": wb.illuminant,
            "gains": gains.tolist(),
            "applied_to": "the mosaic sites, before demosaicing",
            "highlight_clip": {
                "level_dn": float(saturation_dn * gains.min()),
                "sites_clipped": n_clipped,
                "rule": "dcraw scale_colors: after the gains every site is clipped at the saturation "
                "level × the smallest gain, so blown highlights stay neutral"
                + ("; the level is divided by the flat field too" if "flat_field" in steps else ""),
            },
        },
        "color_correction": {"source": matrix_source, "matrix_camera_to_xyz": matrix.tolist()},
        "chromatic_adaptation": {**chromatic_adaptation_record(source_white_xy), "why": source_reason},
        "flat_field": pipeline.flat_field,
        "srgb_exposure_scale": float(scale),
    }
    return SensorResult(
        electrons=np.empty(0),
        raw_dn=raw_dn,
        camera_rgb=rgb,
        xyz=xyz,
        srgb8=srgb8,
        srgb_linear=srgb_linear,
        info=info,
    )


def run(image: np.ndarray, loaded, geom, spectral_film: bool, seed: int | None = None) -> SensorResult:
    """The whole chain on a rendered image of ``loaded`` (a scene with a ``pipeline``).

    Raises a :class:`lenssim.scene.loader.SceneError` (``loaded.error``) where only the render
    can tell: ``exposure_s: auto`` or ``gray_world`` on a black image.
    """
    camera = loaded.scene.camera
    pipeline = loaded.scene.pipeline
    seed = loaded.scene.render.seed if seed is None else seed
    params = sensor_noise(camera.sensor)
    auto = isinstance(camera.exposure_s, str) and camera.exposure_s == "auto"
    if auto:
        per_s = cfa_mod.mosaic(
            electrons_from_render(image, camera, geom, spectral_film, 1.0), camera.sensor.cfa
        )
        try:
            exposure_s = auto_exposure_s(per_s, params)
            clamped = exposure_s > AUTO_EXPOSURE_MAX_S
            exposure_s = min(exposure_s, AUTO_EXPOSURE_MAX_S)
        except ValueError as error:
            raise loaded.error(
                ("camera", "exposure_s"),
                f"{error}; auto exposure needs light: expected exposure_s in seconds",
            ) from None
    else:
        exposure_s, clamped = float(camera.exposure_s), False
    mean_e = electrons_from_render(image, camera, geom, spectral_film, exposure_s)
    wb = pipeline.white_balance
    gray_world = wb.gains is None and wb.method == "gray_world"
    no_light = (
        "the image is black; gray_world needs light in every channel: expected a lit scene, "
        "or white_balance illuminant or gains"
    )
    if gray_world and np.any(mean_e.reshape(-1, 3).max(axis=0) <= 0):
        raise loaded.error(("pipeline", "white_balance", "method"), no_light)
    raw, saturation = capture_counted(mean_e, camera, seed, exposure_s)
    try:
        result = process(raw, camera, pipeline, geom, spectral_film, exposure_s)
    except wb_mod.NoLightError:
        raise loaded.error(("pipeline", "white_balance", "method"), no_light) from None
    result.electrons = mean_e
    result.info["saturation"] = saturation
    result.info["exposure"] = {
        "exposure_s": exposure_s,
        "auto": auto,
        "clamped_to_max_s": clamped,
        "rule": (
            f"auto: the {AUTO_EXPOSURE_PERCENTILE:g}th percentile of the expected electrons per site "
            f"(signal + dark, before noise) at {AUTO_EXPOSURE_TARGET_FRACTION:.0%} of the saturation "
            f"capacity ({params.saturation_e:g} e⁻)"
            if auto
            else "given: camera.exposure_s"
        ),
    }
    message = saturation_warning(saturation)
    if message is not None:
        warnings.warn(message, stacklevel=2)
    return result
