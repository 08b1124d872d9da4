"""EMVA 1288 photon-transfer analysis: gain, read noise, saturation and SNR from flat-field pairs.

A camera is characterised from pairs of frames (A, B) of a uniform field at a series of exposures,
and pairs of dark frames at the same exposure times. Each pair gives a mean and a *temporal*
variance: ½·var(A − B) removes the fixed pattern, which is common to both frames. Against the
dark-subtracted mean, the dark-subtracted variance is a straight line of slope K, the system gain
in DN per electron (docs/physics.md, "Sensor and colour"):

    σ_y² − σ_y.dark² = K (μ_y − μ_y.dark).

Pure numpy: it measures frames from any source (a real camera, :func:`lenssim.pipeline.noise.expose`,
a render), and :func:`simulate_pairs` makes the frames of the simulated sensor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lenssim.pipeline.noise import QUANTISATION_VARIANCE_DN2, SensorNoise, expose

__all__ = [
    "LINEAR_FRACTION",
    "PhotonTransfer",
    "photon_transfer",
    "simulate_pairs",
    "temporal_mean_variance",
]

#: Upper end of the range fitted for K, as a fraction of the saturation signal (EMVA 1288).
LINEAR_FRACTION = 0.7

Pair = tuple[ArrayLike, ArrayLike]


def temporal_mean_variance(frame_a: ArrayLike, frame_b: ArrayLike) -> tuple[float, float]:
    """Mean and temporal variance of one pixel from two frames of the same exposure.

    Parameters
    ----------
    frame_a, frame_b : array_like
        Two frames (DN) of the same uniform field, same shape.

    Returns
    -------
    mean_dn : float
        μ_y = ½ (mean A + mean B).
    variance_dn2 : float
        σ_y² = ½ var(A − B), the temporal variance of a single frame in DN².

    Notes
    -----
    EMVA 1288 release 4.0 Linear [1]_, section 6 (the photon transfer method):

    .. math:: \\sigma_y^2 = \\frac{1}{2N} \\sum_{i=1}^{N}
              \\left[(y_{A,i} - y_{B,i}) - (\\mu_A - \\mu_B)\\right]^2

    The difference cancels the spatial non-uniformity (identical in both frames) and doubles the
    temporal variance, hence the ½. Its relative standard error is √(2/N) for N pixels.

    References
    ----------
    .. [1] EMVA Standard 1288, *Standard for Characterization of Image Sensors and Cameras*,
       release 4.0 Linear, 2021.

    Examples
    --------
    >>> temporal_mean_variance([[10.0, 12.0]], [[12.0, 10.0]])
    (11.0, 2.0)
    """
    a = np.asarray(frame_a, dtype=np.float64)
    b = np.asarray(frame_b, dtype=np.float64)
    if a.shape != b.shape or a.size < 2:
        raise ValueError(f"the two frames must have the same shape, got {a.shape} and {b.shape}")
    diff = a - b
    return float(0.5 * (a.mean() + b.mean())), float(0.5 * np.mean((diff - diff.mean()) ** 2))


@dataclass(frozen=True)
class PhotonTransfer:
    """Result of :func:`photon_transfer`; per-exposure arrays are indexed like the input.

    Attributes
    ----------
    exposure_s : ndarray
        Exposure times in seconds.
    mean_dn : ndarray
        Dark-subtracted mean signal μ_y − μ_y.dark in DN.
    variance_dn2 : ndarray
        Dark-subtracted temporal variance σ_y² − σ_y.dark² in DN².
    dark_mean_dn, dark_variance_dn2 : ndarray
        μ_y.dark and σ_y.dark² of the dark pair used for each exposure.
    snr : ndarray
        Measured SNR = (μ_y − μ_y.dark) / σ_y, with σ_y² the total temporal variance.
    fit_mask : ndarray of bool
        The exposures used for the gain fit (signal up to 70 % of the saturation signal).
    gain_dn_per_e : float
        System gain K: slope of variance against mean over ``fit_mask``.
    gain_offset_dn2 : float
        Intercept of that line (zero for an ideal sensor).
    read_noise_e : float
        Temporal dark noise σ_d in electrons, √(σ_y.dark² − σ_q²)/K, from the dark pair of the
        shortest exposure (so it includes that exposure's dark-current shot noise).
    dark_current_e_per_s : float
        Slope of the dark mean against exposure time, divided by K (NaN when every exposure time
        is the same).
    saturation_index : int
        Index of the exposure with the largest temporal variance: EMVA 1288's saturation point.
    saturation_mean_dn : float
        The dark-subtracted mean there. It lies a few noise standard deviations below the clip
        level, because clipping removes variance before the mean stops rising (about 2.8 % below
        it for 4000 DN of signal at K = 0.25 DN/e⁻).
    clip_level_dn : float
        The brightest dark-subtracted mean of the series: the level where the output stops
        rising (full well or ADC maximum) when ``saturated`` is true.
    saturated : bool
        Whether the brightest exposure is saturated: its variance has collapsed to under 10 % of
        the largest variance.
    """

    exposure_s: NDArray[np.float64]
    mean_dn: NDArray[np.float64]
    variance_dn2: NDArray[np.float64]
    dark_mean_dn: NDArray[np.float64]
    dark_variance_dn2: NDArray[np.float64]
    snr: NDArray[np.float64]
    fit_mask: NDArray[np.bool_]
    gain_dn_per_e: float
    gain_offset_dn2: float
    read_noise_e: float
    dark_current_e_per_s: float
    saturation_index: int
    saturation_mean_dn: float
    clip_level_dn: float
    saturated: bool

    @property
    def mean_electrons(self) -> NDArray[np.float64]:
        """Dark-subtracted mean signal in electrons, μ_e = (μ_y − μ_y.dark)/K."""
        return self.mean_dn / self.gain_dn_per_e

    @property
    def saturation_capacity_e(self) -> float:
        """EMVA 1288 saturation capacity in electrons: ``saturation_mean_dn / K``."""
        return self.saturation_mean_dn / self.gain_dn_per_e

    @property
    def clip_level_e(self) -> float:
        """The clip level in electrons: ``clip_level_dn / K``."""
        return self.clip_level_dn / self.gain_dn_per_e


def _pairs(pairs: Sequence[Pair], what: str) -> list[tuple[float, float]]:
    out = []
    for i, pair in enumerate(pairs):
        if len(pair) != 2:
            raise ValueError(f"{what}[{i}] must be a pair of frames (A, B)")
        out.append(temporal_mean_variance(*pair))
    return out


def photon_transfer(
    flat_pairs: Sequence[Pair],
    dark_pairs: Sequence[Pair],
    exposures_s: ArrayLike,
    linear_fraction: float = LINEAR_FRACTION,
    quantisation_variance_dn2: float = QUANTISATION_VARIANCE_DN2,
) -> PhotonTransfer:
    """Photon-transfer analysis of flat-field and dark frame pairs (EMVA 1288 linear model).

    Parameters
    ----------
    flat_pairs : sequence of (A, B)
        For each exposure, two frames (DN) of the same uniform illumination; at least three
        exposures, from dark to beyond saturation for a saturation measurement.
    dark_pairs : sequence of (A, B)
        Two dark frames per exposure (same length as ``flat_pairs``), or a single pair used for
        every exposure.
    exposures_s : array_like
        Exposure time of each flat pair in seconds (equal times when the irradiance was varied
        instead).
    linear_fraction : float, optional
        Fit K on the exposures whose signal is at most this fraction of the saturation signal
        (EMVA 1288: 0.7).
    quantisation_variance_dn2 : float, optional
        σ_q² subtracted from the dark variance for the read noise: 1/12 DN² for a rounding ADC.

    Returns
    -------
    PhotonTransfer
        Per-exposure means, variances and SNR, and the fitted gain, read noise, dark current and
        saturation.

    Notes
    -----
    With μ_y, σ_y² from :func:`temporal_mean_variance` for the flat pair and μ_y.dark,
    σ_y.dark² for the dark pair of the same exposure, EMVA 1288 release 4.0 Linear [1]_:

    .. math::
        \\sigma_y^2 - \\sigma_{y.dark}^2 &= K (\\mu_y - \\mu_{y.dark})
            \\quad \\text{(least squares over } \\mu_y - \\mu_{y.dark} \\le 0.7\\,
            \\mu_{y.sat}) \\\\
        \\sigma_d &= \\sqrt{\\sigma_{y.dark}^2 - \\sigma_q^2} \\,/\\, K \\\\
        \\mathrm{SNR} &= (\\mu_y - \\mu_{y.dark}) / \\sigma_y

    The saturation point μ_y.sat is the exposure of largest temporal variance, the standard's
    definition. The dark current is the slope of μ_y.dark against exposure time over K.

    The 1/12 DN² quantisation variance (Sheppard's correction) is exact only for a temporal
    noise of at least about 1 DN; at σ = 0.5 DN (2 e⁻ read noise at K = 0.25 DN/e⁻) the variance
    of a rounded Gaussian centred on an integer is 0.3254 DN², not 0.25 + 1/12 = 0.3333, which
    biases σ_d by about −1.6 %.

    References
    ----------
    .. [1] EMVA Standard 1288, *Standard for Characterization of Image Sensors and Cameras*,
       release 4.0 Linear, 2021, sections 2 and 6.

    Examples
    --------
    >>> params = SensorNoise()
    >>> t = np.linspace(0.02, 1.3, 40)
    >>> flats, darks = simulate_pairs(params.saturation_e, t, (64, 64), params,
    ...                               np.random.default_rng(3))
    >>> ptc = photon_transfer(flats, darks, t)
    >>> round(ptc.gain_dn_per_e, 2), ptc.saturated, round(ptc.clip_level_dn)
    (0.25, True, 4031)
    """
    exposures_s = np.asarray(exposures_s, dtype=np.float64).reshape(-1)
    flats = _pairs(flat_pairs, "flat_pairs")
    darks = _pairs(dark_pairs, "dark_pairs")
    n = len(flats)
    if n < 3:
        raise ValueError(f"at least three exposures are needed, got {n}")
    if exposures_s.size != n:
        raise ValueError(f"exposures_s has {exposures_s.size} entries for {n} flat pairs")
    if np.any(~np.isfinite(exposures_s)) or np.any(exposures_s < 0):
        raise ValueError("exposures_s must be finite and non-negative")
    if len(darks) == 1:
        darks = darks * n
    elif len(darks) != n:
        raise ValueError(f"dark_pairs must hold one pair or {n} pairs, got {len(darks)}")
    if not 0 < linear_fraction <= 1:
        raise ValueError(f"linear_fraction must lie in (0, 1], got {linear_fraction}")

    flat_mean, flat_var = np.array(flats).T
    dark_mean, dark_var = np.array(darks).T
    mean_dn = flat_mean - dark_mean
    variance_dn2 = flat_var - dark_var
    with np.errstate(divide="ignore", invalid="ignore"):
        snr = mean_dn / np.sqrt(flat_var)

    # EMVA 1288: saturation at the largest temporal variance; fit the line below 70 % of it.
    sat = int(np.argmax(variance_dn2))
    fit_mask = mean_dn <= linear_fraction * mean_dn[sat]
    if np.count_nonzero(fit_mask) < 2:
        raise ValueError(
            "fewer than two exposures lie below "
            f"{linear_fraction:.0%} of saturation: add exposures in the linear range"
        )
    gain, offset = np.polyfit(mean_dn[fit_mask], variance_dn2[fit_mask], 1)

    shortest = int(np.argmin(exposures_s))
    dark_noise_var_dn2 = dark_var[shortest] - quantisation_variance_dn2
    read_noise_e = float(np.sqrt(max(dark_noise_var_dn2, 0.0)) / gain)
    if np.ptp(exposures_s) > 0:
        dark_current_e_per_s = float(np.polyfit(exposures_s, dark_mean, 1)[0] / gain)
    else:
        dark_current_e_per_s = float("nan")

    brightest = int(np.argmax(mean_dn))
    saturated = bool(flat_var[brightest] - dark_var[brightest] < 0.1 * variance_dn2[sat])
    return PhotonTransfer(
        exposure_s=exposures_s,
        mean_dn=mean_dn,
        variance_dn2=variance_dn2,
        dark_mean_dn=dark_mean,
        dark_variance_dn2=dark_var,
        snr=snr,
        fit_mask=fit_mask,
        gain_dn_per_e=float(gain),
        gain_offset_dn2=float(offset),
        read_noise_e=read_noise_e,
        dark_current_e_per_s=dark_current_e_per_s,
        saturation_index=sat,
        saturation_mean_dn=float(mean_dn[sat]),
        clip_level_dn=float(mean_dn[brightest]),
        saturated=saturated,
    )


def simulate_pairs(
    electron_rate_e_per_s: float,
    exposures_s: ArrayLike,
    shape_hw: tuple[int, int],
    params: SensorNoise,
    rng: np.random.Generator,
) -> tuple[list[tuple[NDArray, NDArray]], list[tuple[NDArray, NDArray]]]:
    """Flat-field and dark frame pairs of the simulated sensor for a photon-transfer series.

    Parameters
    ----------
    electron_rate_e_per_s : float
        Photoelectrons per second per pixel of the uniform field (η·μ_p / t).
    exposures_s : array_like
        Exposure times in seconds.
    shape_hw : tuple of int
        Frame size (height, width); the pixel count sets the statistical precision.
    params : SensorNoise
        Sensor parameters.
    rng : numpy.random.Generator
        Drawn in the order: for each exposure, flat A, flat B, dark A, dark B.

    Returns
    -------
    flat_pairs, dark_pairs : list of (ndarray, ndarray)
        One pair of each per exposure, frames from :func:`lenssim.pipeline.noise.expose`.

    Examples
    --------
    >>> flats, darks = simulate_pairs(1000.0, [0.1, 0.2], (8, 8), SensorNoise(),
    ...                               np.random.default_rng(0))
    >>> len(flats), flats[0][0].shape
    (2, (8, 8))
    """
    if not electron_rate_e_per_s >= 0:
        raise ValueError(f"electron_rate_e_per_s must be non-negative, got {electron_rate_e_per_s}")
    flats, darks = [], []
    dark_e = np.zeros(shape_hw)
    for t in np.asarray(exposures_s, dtype=np.float64).reshape(-1):
        light_e = np.full(shape_hw, electron_rate_e_per_s * t)
        flats.append((expose(light_e, t, params, rng), expose(light_e, t, params, rng)))
        darks.append((expose(dark_e, t, params, rng), expose(dark_e, t, params, rng)))
    return flats, darks
