"""Sensor noise and digitisation: the EMVA 1288 linear camera model.

A pixel that expects μ_e photoelectrons in an exposure of t seconds reads out, in digital numbers
(DN),

    y = round(K · (min(n_p + n_d, full_well) + n_r) + black_level),  clipped to [0, 2^bits − 1],

with n_p ~ Poisson(μ_e) (shot noise), n_d ~ Poisson(dark_current · t) (dark-current electrons),
n_r ~ Normal(0, σ_r) (read noise, in electrons referred to the input) and K the system gain in DN
per electron. Its mean and variance below saturation are the EMVA 1288 linear model
(docs/physics.md, "Sensor and colour"):

    μ_y = K (μ_e + μ_d) + black_level,    σ_y² = K² (σ_d² + μ_e) + σ_q²,

where σ_d² = σ_r² + μ_d is the total temporal dark noise in e² and σ_q² = 1/12 DN² the
quantisation noise of a rounding ADC.

Every random draw comes from the :class:`numpy.random.Generator` passed in, in a fixed order
(shot, dark, read), so that the same generator state gives the same raw frame.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "POISSON_CAP_SIGMAS",
    "QUANTISATION_VARIANCE_DN2",
    "SensorNoise",
    "expected_dn",
    "expose",
    "expose_counted",
    "poisson_cap_e",
    "snr_emva1288",
]

#: Shot and dark means are capped at :func:`poisson_cap_e`, k = 12 "sigmas" above the full well.
POISSON_CAP_SIGMAS = 12.0

#: Variance of the rounding error of an ideal ADC, in DN²: a uniform error on [−½, ½).
QUANTISATION_VARIANCE_DN2 = 1.0 / 12.0


@dataclass(frozen=True)
class SensorNoise:
    """Parameters of the EMVA 1288 linear sensor model.

    Parameters
    ----------
    full_well_e : float
        Full-well capacity in electrons: the collected charge (signal + dark) saturates here.
    read_noise_e : float
        Standard deviation σ_r of the read noise, in electrons (input-referred).
    dark_current_e_per_s : float
        Mean dark current in electrons per second per pixel.
    gain_dn_per_e : float
        System gain K in digital numbers per electron (the inverse of the "e⁻/DN" conversion
        factor often quoted for cameras).
    adc_bits : int
        ADC resolution; the output is clipped to [0, 2**adc_bits − 1].
    black_level_dn : float
        Offset added before digitisation, in DN, so that negative read-noise excursions of a dark
        pixel are not clipped away.

    Raises
    ------
    ValueError
        On construction (and from :meth:`validate`) when a field is out of range; the message
        names the field.

    Examples
    --------
    >>> SensorNoise().max_dn
    4095
    >>> SensorNoise(read_noise_e=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: read_noise_e must be non-negative, got -1.0
    """

    full_well_e: float = 30000.0
    read_noise_e: float = 2.0
    dark_current_e_per_s: float = 1.0
    gain_dn_per_e: float = 0.25
    adc_bits: int = 12
    black_level_dn: float = 64.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the first field that is out of range.

        Every field must be finite and non-negative; ``full_well_e`` and ``gain_dn_per_e`` must be
        positive (a zero would make every pixel read the black level); ``adc_bits`` must be an
        integer in 1–32; ``black_level_dn`` must not exceed the largest digital number.
        """
        for name in (
            "full_well_e",
            "read_noise_e",
            "dark_current_e_per_s",
            "gain_dn_per_e",
            "black_level_dn",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not np.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
            if value < 0:
                raise ValueError(f"{name} must be non-negative, got {value}")
        for name in ("full_well_e", "gain_dn_per_e"):
            if getattr(self, name) == 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        bits = self.adc_bits
        if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or not 1 <= bits <= 32:
            raise ValueError(f"adc_bits must be an integer in 1-32, got {bits!r}")
        if self.black_level_dn > self.max_dn:
            raise ValueError(
                f"black_level_dn must not exceed the ADC maximum {self.max_dn} DN, got {self.black_level_dn}"
            )

    @property
    def max_dn(self) -> int:
        """Largest digital number the ADC can output, 2**adc_bits − 1."""
        return 2 ** int(self.adc_bits) - 1

    @property
    def saturation_e(self) -> float:
        """Collected electrons at which the output saturates: full well or ADC maximum, first.

        The ADC clips at (max_dn − black_level_dn) / K electrons; whichever limit is lower is the
        sensor's saturation capacity.
        """
        adc_limit_e = (self.max_dn - self.black_level_dn) / self.gain_dn_per_e
        return float(min(self.full_well_e, adc_limit_e))

    def as_dict(self) -> dict[str, float | int]:
        """The fields as a plain dict (for ``meta.json``)."""
        return asdict(self)


def _mean_electrons(mean_electrons: ArrayLike) -> NDArray[np.float64]:
    mu = np.asarray(mean_electrons, dtype=np.float64)
    if not np.all(np.isfinite(mu)):
        raise ValueError("mean_electrons must be finite")
    if np.any(mu < 0):
        raise ValueError("mean_electrons must be non-negative")
    return mu


def _dark_electrons(exposure_s: ArrayLike, params: SensorNoise) -> NDArray[np.float64]:
    t = np.asarray(exposure_s, dtype=np.float64)
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError(f"exposure_s must be finite and non-negative, got {exposure_s}")
    return params.dark_current_e_per_s * t


def expected_dn(mean_electrons: ArrayLike, exposure_s: float, params: SensorNoise) -> NDArray[np.float64]:
    """Noise-free digital signal: the clipped mean, not rounded.

    Parameters
    ----------
    mean_electrons : array_like
        Expected photoelectrons μ_e per pixel for this exposure (any shape).
    exposure_s : float
        Exposure time in seconds (for the dark current).
    params : SensorNoise
        Sensor parameters.

    Returns
    -------
    ndarray of float64
        ``clip(K · min(μ_e + μ_d, full_well) + black_level, 0, max_dn)`` in DN, where
        μ_d = dark_current · t.

    Notes
    -----
    Below saturation this is the EMVA 1288 mean μ_y = K(μ_e + μ_d) + black level exactly. Near a
    clip level it is the clip of the mean, which exceeds the mean of the clipped noisy signal by
    up to about K·σ: a noise-free render is an expectation image, not a noisy frame averaged.

    Examples
    --------
    >>> expected_dn([0.0, 1000.0, 1e6], 0.0, SensorNoise())
    array([  64.,  314., 4095.])
    """
    mu = _mean_electrons(mean_electrons)
    collected_e = np.minimum(mu + _dark_electrons(exposure_s, params), params.full_well_e)
    dn = params.gain_dn_per_e * collected_e + params.black_level_dn
    return np.clip(dn, 0.0, params.max_dn)


def poisson_cap_e(full_well_e: float, k: float = POISSON_CAP_SIGMAS) -> float:
    """The largest Poisson mean drawn: N_fw + k·√N_fw + k² electrons.

    Notes
    -----
    numpy's Poisson sampler refuses means above about 1e19, which a finite but extreme exposure
    (``exposure_s: 1e12`` on a bright scene) reaches. Above the full well the collected charge is
    min(n, N_fw), so a mean μ can be replaced by any c ≤ μ for which n ~ Poisson(c) falls below
    N_fw with negligible probability. With c = N_fw + k√N_fw + k², c − N_fw ≥ k√c, and the
    Chernoff bound of the Poisson lower tail, P(n ≤ c − t) ≤ exp(−t²/(2c)), gives
    P(n < N_fw) ≤ exp(−k²/2) = 5e-32 for k = 12: such a pixel reads exactly the full well, as it
    would with the true mean, in any frame ever drawn. The mean is capped, not the draw replaced
    by a Gaussian, so a pixel below saturation keeps its exact Poisson statistics.

    The frame is unchanged *in distribution*, not draw for draw: numpy's Poisson sampler consumes
    a varying number of random numbers per value, so capping one saturated pixel shifts the draws
    of the pixels after it. A seeded frame with pixels above the cap therefore differs, pixel by
    pixel, from one drawn without the cap (as by lenssim before the cap existed); frames without
    such pixels are identical.

    Examples
    --------
    >>> poisson_cap_e(10000.0)
    11344.0
    """
    return float(full_well_e + k * np.sqrt(full_well_e) + k * k)


def expose_counted(
    mean_electrons: ArrayLike,
    exposure_s: float,
    params: SensorNoise,
    rng: np.random.Generator,
    noise: bool = True,
) -> tuple[NDArray[np.float64], dict[str, int | float]]:
    """:func:`expose`, and how many pixels were clipped at the full well and at the ADC maximum.

    Returns
    -------
    dn : ndarray of float64
        As :func:`expose` (the same draws from ``rng``).
    saturation : dict
        ``full_well_px``: pixels whose collected charge reached the full well;
        ``adc_max_px``: pixels at the ADC's largest code 2**adc_bits − 1; and both as fractions
        of all pixels (``full_well_fraction``, ``adc_max_fraction``).

    Examples
    --------
    >>> dn, sat = expose_counted([10.0, 1e9], 0.0, SensorNoise(), np.random.default_rng(0))
    >>> sat["full_well_px"], sat["adc_max_px"], sat["full_well_fraction"]
    (1, 1, 0.5)
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), got {type(rng)}"
        )
    params.validate()
    mu = _mean_electrons(mean_electrons)
    dark_e = _dark_electrons(exposure_s, params)
    if not noise:
        dn = expected_dn(mu, exposure_s, params)
        at_full_well = mu + dark_e >= params.full_well_e
    else:
        cap = poisson_cap_e(params.full_well_e)  # see poisson_cap_e: same distribution
        shot_e = rng.poisson(np.minimum(mu, cap))
        dark_draw_e = rng.poisson(np.minimum(dark_e, cap), size=mu.shape)
        read_e = rng.normal(0.0, params.read_noise_e, size=mu.shape)
        charge_e = shot_e + dark_draw_e
        at_full_well = charge_e >= params.full_well_e
        collected_e = np.minimum(charge_e, params.full_well_e)
        analog_dn = params.gain_dn_per_e * (collected_e + read_e) + params.black_level_dn
        dn = np.clip(np.round(analog_dn), 0.0, params.max_dn)
    total = max(int(np.size(dn)), 1)
    full_well_px = int(np.count_nonzero(at_full_well))
    adc_max_px = int(np.count_nonzero(dn >= params.max_dn))
    return dn, {
        "full_well_px": full_well_px,
        "adc_max_px": adc_max_px,
        "full_well_fraction": full_well_px / total,
        "adc_max_fraction": adc_max_px / total,
    }


def expose(
    mean_electrons: ArrayLike,
    exposure_s: float,
    params: SensorNoise,
    rng: np.random.Generator,
    noise: bool = True,
) -> NDArray[np.float64]:
    """One raw frame in digital numbers from the expected photoelectrons of each pixel.

    Parameters
    ----------
    mean_electrons : array_like
        Expected photoelectrons μ_e per pixel for this exposure, for example the mosaic of
        :func:`lenssim.pipeline.cfa.mosaic` applied to
        :func:`lenssim.pipeline.electrons.electrons_from_spectral_irradiance`.
    exposure_s : float
        Exposure time in seconds (for the dark current; the light is already in μ_e).
    params : SensorNoise
        Sensor parameters.
    rng : numpy.random.Generator
        The only source of randomness, drawn in the order shot noise, dark electrons, read noise.
    noise : bool, optional
        ``False`` returns :func:`expected_dn`: the noise-free, unrounded expectation.

    Returns
    -------
    ndarray of float64
        Digital numbers, integers stored as float64, in [0, 2**adc_bits − 1], same shape as
        ``mean_electrons``.

    Notes
    -----
    The EMVA 1288 linear model [1]_, drawn pixel by pixel:

    .. math::
        n_e &= \\min(\\mathrm{Poisson}(\\mu_e) + \\mathrm{Poisson}(\\mu_d),\\ N_\\mathrm{fw}) \\\\
        y &= \\mathrm{clip}(\\mathrm{round}(K (n_e + n_r) + y_0),\\ 0,\\ 2^b - 1),
        \\quad n_r \\sim \\mathcal{N}(0, \\sigma_r^2)

    The full-well clip acts on the collected charge, before the read noise is added: the charge
    cannot exceed the well (nor fall below zero), but the readout chain adds its noise to
    whatever charge is there, and the black level y₀ keeps the negative excursions of a dark
    pixel representable. Clipping after the read noise would truncate half of a dark pixel's
    distribution at zero and bias both the dark level and the measured read noise. Below
    saturation, mean and variance are μ_y = K(μ_e + μ_d) + y₀ and
    σ_y² = K²(σ_r² + μ_d + μ_e) + 1/12 DN². Means far above the full well are capped before the
    Poisson draw (:func:`poisson_cap_e`), which leaves the output's distribution unchanged and lets
    any finite exposure through.

    References
    ----------
    .. [1] EMVA Standard 1288, *Standard for Characterization of Image Sensors and Cameras*,
       release 4.0 Linear, 2021, section 2 (linear signal and noise model).

    Examples
    --------
    >>> params = SensorNoise()
    >>> dn = expose(np.full((64, 64), 1000.0), 0.01, params, np.random.default_rng(1))
    >>> bool(np.all(dn == np.round(dn))), round(float(dn.mean()))
    (True, 314)
    """
    return expose_counted(mean_electrons, exposure_s, params, rng, noise)[0]


def snr_emva1288(
    mean_electrons: ArrayLike,
    params: SensorNoise,
    exposure_s: ArrayLike = 0.0,
) -> NDArray[np.float64]:
    """Signal-to-noise ratio of the EMVA 1288 linear model, below saturation.

    Parameters
    ----------
    mean_electrons : array_like
        Mean photoelectrons μ_e = η·μ_p (pass η times the photon count to use photons).
    params : SensorNoise
        Sensor parameters (read noise, dark current, gain).
    exposure_s : array_like, optional
        Exposure time in seconds (broadcast with ``mean_electrons``); the dark-current shot
        noise μ_d = dark_current·t adds to the dark noise σ_d². The default 0 gives the
        read-noise-only dark noise.

    Returns
    -------
    ndarray
        SNR = (μ_y − μ_y.dark) / σ_y, dimensionless.

    Notes
    -----
    EMVA 1288 release 4.0 Linear [1]_, section 2 (signal-to-noise ratio), with σ_q² = 1/12 DN²:

    .. math:: \\mathrm{SNR} = \\frac{\\mu_e}{\\sqrt{\\sigma_d^2 + \\mu_e + \\sigma_q^2 / K^2}},
              \\qquad \\sigma_d^2 = \\sigma_r^2 + \\mu_d

    It is the variant with the quantisation term (the standard's full formula, not the
    ``σ_q → 0`` approximation), and it ignores saturation: above the saturation capacity the
    measured SNR departs from it.

    References
    ----------
    .. [1] EMVA Standard 1288, release 4.0 Linear, 2021, section 2.

    Examples
    --------
    At 10 000 e⁻ the shot noise dominates, SNR ≈ √μ_e:

    >>> round(float(snr_emva1288(10000.0, SensorNoise())), 2)
    99.97
    """
    mu = _mean_electrons(mean_electrons)
    dark_var_e2 = params.read_noise_e**2 + _dark_electrons(exposure_s, params)
    quant_var_e2 = QUANTISATION_VARIANCE_DN2 / params.gain_dn_per_e**2
    return mu / np.sqrt(dark_var_e2 + mu + quant_var_e2)
