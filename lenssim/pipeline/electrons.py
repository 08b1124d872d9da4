"""From irradiance on a pixel to photoelectrons: the capture chain, written once.

A pixel of pitch p (square, 100 % fill factor; a smaller fill factor is folded into the quantum
efficiency) exposed for t seconds to an irradiance E collects

    μ_p = E · t · A · λ / (h · c)        photons, A = p²,
    μ_e = η · μ_p                        electrons,

the EMVA 1288 linear model's photon count and quantum efficiency η (docs/physics.md, "Sensor and
colour"). For a spectral irradiance E_λ (W m⁻² nm⁻¹) both are integrated over wavelength.

Units follow the names: irradiance in W m⁻², spectral irradiance in W m⁻² nm⁻¹, exposure in
seconds, pixel pitch in micrometres, areas in square metres, wavelengths in nanometres. Pure numpy
(the constants come from :mod:`scipy.constants`, CODATA 2018, exact in the SI since 2019).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.constants import Planck, speed_of_light

from lenssim.units import M_PER_NM, M_PER_UM

__all__ = [
    "PLANCK_J_S",
    "SPEED_OF_LIGHT_M_S",
    "electrons_from_irradiance",
    "electrons_from_spectral_irradiance",
    "photon_energy_j",
    "photons_per_pixel",
    "pixel_area_m2",
]

#: Planck constant h in J s (exact in the SI since 2019).
PLANCK_J_S: float = Planck
#: Speed of light in vacuum c in m/s (exact).
SPEED_OF_LIGHT_M_S: float = speed_of_light


def photon_energy_j(wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """Energy of one photon, in joules.

    Parameters
    ----------
    wavelength_nm : array_like
        Vacuum wavelength λ in nanometres, positive.

    Returns
    -------
    ndarray
        h · c / λ in joules.

    Notes
    -----
    .. math:: E_\\gamma = \\frac{h c}{\\lambda}

    References
    ----------
    .. [1] CODATA 2018 values of h and c (exact in the SI since 2019), via :mod:`scipy.constants`.

    Examples
    --------
    >>> float(photon_energy_j(550.0))  # doctest: +ELLIPSIS
    3.6117...e-19
    """
    wavelength_nm = np.asarray(wavelength_nm, dtype=np.float64)
    if np.any(wavelength_nm <= 0):
        raise ValueError("wavelength_nm must be positive")
    return PLANCK_J_S * SPEED_OF_LIGHT_M_S / (wavelength_nm * M_PER_NM)


def pixel_area_m2(pixel_pitch_um: ArrayLike) -> NDArray[np.float64]:
    """Light-collecting area of a square pixel, in square metres.

    Parameters
    ----------
    pixel_pitch_um : array_like
        Pixel pitch p in micrometres, positive.

    Returns
    -------
    ndarray
        p² in m² (100 % fill factor: a microlens array or a smaller fill factor belongs in the
        quantum efficiency).

    Examples
    --------
    >>> print(f"{float(pixel_area_m2(5.0)):.3e}")
    2.500e-11
    """
    pixel_pitch_um = np.asarray(pixel_pitch_um, dtype=np.float64)
    if np.any(pixel_pitch_um <= 0):
        raise ValueError("pixel_pitch_um must be positive")
    return (pixel_pitch_um * M_PER_UM) ** 2


def photons_per_pixel(
    irradiance_w_m2: ArrayLike,
    exposure_s: ArrayLike,
    pixel_area_m2: ArrayLike,
    wavelength_nm: ArrayLike,
) -> NDArray[np.float64]:
    """Mean number of photons reaching a pixel during one exposure.

    Parameters
    ----------
    irradiance_w_m2 : array_like
        Irradiance E on the pixel in W m⁻² (monochromatic at ``wavelength_nm``), non-negative.
    exposure_s : array_like
        Exposure time t in seconds, non-negative.
    pixel_area_m2 : array_like
        Pixel area A in m² (see :func:`pixel_area_m2`).
    wavelength_nm : array_like
        Wavelength λ in nanometres.

    Returns
    -------
    ndarray
        μ_p, the expected photon count (a mean, not an integer draw).

    Notes
    -----
    The energy collected, E·t·A, divided by the energy of one photon, h·c/λ (EMVA 1288 [1]_,
    eq. 1):

    .. math:: \\mu_p = \\frac{E\\, t\\, A\\, \\lambda}{h c}

    References
    ----------
    .. [1] EMVA Standard 1288, *Standard for Characterization of Image Sensors and Cameras*,
       release 4.0 Linear, 2021, section 2.1.

    Examples
    --------
    0.5 W/m² for 10 ms on a 5 µm pixel at 550 nm is about 346 thousand photons:

    >>> round(float(photons_per_pixel(0.5, 0.01, 25e-12, 550.0)))
    346096
    """
    irradiance_w_m2 = np.asarray(irradiance_w_m2, dtype=np.float64)
    exposure_s = np.asarray(exposure_s, dtype=np.float64)
    if np.any(irradiance_w_m2 < 0):
        raise ValueError("irradiance_w_m2 must be non-negative")
    if np.any(exposure_s < 0):
        raise ValueError("exposure_s must be non-negative")
    return irradiance_w_m2 * exposure_s * np.asarray(pixel_area_m2) / photon_energy_j(wavelength_nm)


def electrons_from_irradiance(
    irradiance_w_m2: ArrayLike,
    exposure_s: ArrayLike,
    pixel_pitch_um: ArrayLike,
    wavelength_nm: ArrayLike,
    quantum_efficiency: ArrayLike,
) -> NDArray[np.float64]:
    """Mean photoelectrons collected by a pixel under monochromatic irradiance.

    Parameters
    ----------
    irradiance_w_m2 : array_like
        Irradiance E in W m⁻², for example a rendered irradiance image (H×W).
    exposure_s : array_like
        Exposure time t in seconds.
    pixel_pitch_um : array_like
        Pixel pitch p in micrometres (square pixel).
    wavelength_nm : array_like
        Wavelength λ in nanometres (for an RGB render: the channel's nominal wavelength).
    quantum_efficiency : array_like
        η in [0, 1], electrons per photon.

    Returns
    -------
    ndarray
        μ_e = η · μ_p, the expected electron count; the input to :func:`lenssim.pipeline.noise.expose`.

    Notes
    -----
    .. math:: \\mu_e = \\eta\\, \\frac{E\\, t\\, p^2\\, \\lambda}{h c}

    (EMVA 1288 release 4.0 [1]_, eqs. 1–2.)

    References
    ----------
    .. [1] EMVA Standard 1288, release 4.0 Linear, 2021, section 2.1.

    Examples
    --------
    >>> round(float(electrons_from_irradiance(0.5, 0.01, 5.0, 550.0, 0.6)))
    207657
    """
    quantum_efficiency = np.asarray(quantum_efficiency, dtype=np.float64)
    if np.any((quantum_efficiency < 0) | (quantum_efficiency > 1)):
        raise ValueError("quantum_efficiency must lie in [0, 1]")
    area_m2 = pixel_area_m2(pixel_pitch_um)
    return quantum_efficiency * photons_per_pixel(irradiance_w_m2, exposure_s, area_m2, wavelength_nm)


def electrons_from_spectral_irradiance(
    spectral_irradiance_w_m2_nm: ArrayLike,
    wavelengths_nm: ArrayLike,
    exposure_s: float,
    pixel_pitch_um: float,
    qe_curve: ArrayLike,
) -> NDArray[np.float64]:
    """Mean photoelectrons per channel from a spectral irradiance, integrated over wavelength.

    Parameters
    ----------
    spectral_irradiance_w_m2_nm : array_like, shape (…, n_λ)
        Spectral irradiance E_λ in W m⁻² nm⁻¹, sampled at ``wavelengths_nm`` along the last axis.
    wavelengths_nm : array_like, shape (n_λ,)
        Strictly increasing wavelengths in nanometres (need not be uniformly spaced).
    exposure_s : float
        Exposure time t in seconds.
    pixel_pitch_um : float
        Pixel pitch p in micrometres.
    qe_curve : array_like, shape (n_λ,) or (n_λ, C)
        Quantum efficiency η(λ) (electrons per photon) on the same wavelengths, one column per
        channel (for example the three colour filters); see
        :func:`lenssim.pipeline.colour_correction.quantum_efficiency_curves`.

    Returns
    -------
    ndarray, shape (…,) or (…, C)
        μ_e per channel.

    Notes
    -----
    .. math:: \\mu_e = \\frac{t\\, p^2}{h c} \\int E_\\lambda(\\lambda)\\, \\eta(\\lambda)\\,
              \\lambda \\, d\\lambda

    integrated with the trapezoidal rule on the given samples (exact for a piecewise-linear
    integrand E_λ·η·λ). With E_λ in W m⁻² nm⁻¹ and dλ in nm the integral is in W m⁻² times metres
    once λ inside it is converted to metres.

    References
    ----------
    .. [1] EMVA Standard 1288, release 4.0 Linear, 2021, section 2.1 (the monochromatic case,
       summed over wavelength).

    Examples
    --------
    A flat 1 mW m⁻² nm⁻¹ over 500–600 nm with η = 0.5 for 10 ms on a 5 µm pixel:

    >>> wl = np.linspace(500.0, 600.0, 11)
    >>> round(float(electrons_from_spectral_irradiance(np.full(11, 1e-3), wl, 0.01, 5.0,
    ...                                                np.full(11, 0.5))))
    34610
    """
    e_lambda = np.asarray(spectral_irradiance_w_m2_nm, dtype=np.float64)
    wavelengths_nm = np.asarray(wavelengths_nm, dtype=np.float64)
    qe = np.asarray(qe_curve, dtype=np.float64)
    if wavelengths_nm.ndim != 1 or wavelengths_nm.size < 2:
        raise ValueError("wavelengths_nm must be a 1-D array of at least two wavelengths")
    if np.any(np.diff(wavelengths_nm) <= 0):
        raise ValueError("wavelengths_nm must be strictly increasing")
    if np.any(wavelengths_nm <= 0):
        raise ValueError("wavelengths_nm must be positive")
    n = wavelengths_nm.size
    if e_lambda.shape[-1:] != (n,):
        raise ValueError(
            f"spectral_irradiance_w_m2_nm must have {n} samples on its last axis, got shape {e_lambda.shape}"
        )
    if qe.shape[:1] != (n,) or qe.ndim > 2:
        raise ValueError(f"qe_curve must have shape ({n},) or ({n}, C), got {qe.shape}")
    if np.any((qe < 0) | (qe > 1)):
        raise ValueError("qe_curve must lie in [0, 1]")
    if np.any(e_lambda < 0):
        raise ValueError("spectral_irradiance_w_m2_nm must be non-negative")
    if exposure_s < 0:
        raise ValueError("exposure_s must be non-negative")

    # Photons per second per m² per nm at each sample, times η: the integrand of μ_e / (t·A).
    photon_rate = wavelengths_nm * M_PER_NM / (PLANCK_J_S * SPEED_OF_LIGHT_M_S)
    weights = np.zeros(n)
    # Trapezoid weights, so that one matrix product integrates every pixel and channel at once.
    steps = np.diff(wavelengths_nm)
    weights[:-1] += steps / 2
    weights[1:] += steps / 2
    kernel = (weights * photon_rate)[:, None] * (qe if qe.ndim == 2 else qe[:, None])
    electrons = exposure_s * pixel_area_m2(pixel_pitch_um) * (e_lambda @ kernel)
    return electrons if qe.ndim == 2 else electrons[..., 0]
