"""Fraunhofer diffraction by the camera's aperture: point-spread kernels and image convolution.

The sensor irradiance that Mitsuba renders is geometric optics: a pinhole of finite size blurs a
point into the hole's shadow, but light does not spread. This module adds diffraction as a
post-process: the image is convolved with the far-field (Fraunhofer) point-spread function (PSF)
of the actual aperture, evaluated at the image distance v, one kernel per colour channel at that
channel's wavelength.

Units follow the argument names: lengths in millimetres (``*_mm``), wavelengths in nanometres
(``*_nm``), kernel sizes in pixels (``*_px``), angles in degrees (``*_deg``). Pure numpy and
scipy: importable without mitsuba or drjit.

Conventions (pinned by ``tests/optics/test_diffraction.py``):

- Pupil and sensor coordinates share the camera frame's lateral axes, x right and y down (OpenCV).
  Angles such as ``rotation_deg`` are measured from +x toward +y, which is clockwise on the screen.
- A kernel ``psf`` has odd size (2R + 1) x (2R + 1); ``psf[R + dy, R + dx]`` is the fraction of a
  pixel's energy that lands on the pixel displaced by dx columns (right) and dy rows (down). The
  images use the same layout (row index = y, column index = x, pixel (0, 0) top left).
- The aperture's shape (circle, inscribed polygon, or a mask spanning the square circumscribing
  the aperture circle, rows along y and columns along x, holding the intensity transmission T in
  [0, 1]) is an :class:`~lenssim.optics.aperture.Aperture`, the same object the camera renders.
  `aperture_psf` and `diffract_image` take one; `psf_aperture` and `apply_diffraction` build one
  from a diameter, blades, rotation and mask.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal, special

from lenssim.optics import analytic
from lenssim.optics.analytic import airy_first_zero_radius_mm
from lenssim.optics.aperture import Aperture
from lenssim.units import MM_PER_NM

__all__ = [
    "DEFAULT_OVERSAMPLE",
    "MAX_RADIUS_PX",
    "MIN_RADIUS_PX",
    "RADIUS_FIRST_ZEROS",
    "RGB_WAVELENGTHS_NM",
    "aperture_polygon_vertices",
    "aperture_psf",
    "apply_diffraction",
    "convolve_image",
    "default_psf_radius_px",
    "diffract_image",
    "fresnel_pinhole_profile",
    "psf_airy",
    "psf_aperture",
    "psf_fresnel_pinhole",
]

#: The R, G and B channels' wavelengths, nm (defined in :mod:`lenssim.optics.analytic`).
RGB_WAVELENGTHS_NM = analytic.RGB_WAVELENGTHS_NM

#: Default kernel half-width, in Airy first-zero radii 1.22 lambda v / d.
RADIUS_FIRST_ZEROS = 8.0
#: Smallest default kernel half-width, in pixels (a 7 x 7 kernel).
MIN_RADIUS_PX = 3
#: Largest default kernel half-width, in pixels (a 513 x 513 kernel): bounds time and memory.
MAX_RADIUS_PX = 256
#: Sub-samples per pixel side used to integrate the PSF over each pixel.
DEFAULT_OVERSAMPLE = 5

# Pupil cells across the aperture for circles and polygons, and per lambda v / D of kernel width.
# The coverage-weighted (grey) rim differs from the sharp one in a band one cell wide, whose far
# field grows as (pi f delta)^2 with the pupil frequency f: 12 cells per unit keep f delta <= 1/24
# at the kernel's edge (under 2 % of the faint tail there), the bounds keep the cost in check.
_MIN_PUPIL_SAMPLES = 128
_MAX_PUPIL_SAMPLES = 512
_PUPIL_SAMPLES_PER_KERNEL_UNIT = 12.0

FloatArray = NDArray[np.float64]


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def _check_oversample(oversample: int) -> int:
    n = operator.index(oversample)
    if n < 1:
        raise ValueError(f"oversample must be >= 1, got {n}")
    return n


def aperture_polygon_vertices(diameter_mm: float, blades: int, rotation_deg: float) -> FloatArray:
    """Vertices of a bladed aperture: the regular polygon inscribed in the aperture circle.

    Parameters
    ----------
    diameter_mm : float
        Diameter D of the circle the polygon is inscribed in (the nominal aperture), in mm.
    blades : int
        Number of blades n: 0 for a circular aperture, otherwise n >= 3.
    rotation_deg : float
        Angle of the first vertex, in degrees, measured from +x toward +y (camera frame: x right,
        y down, so positive angles turn clockwise on the screen).

    Returns
    -------
    numpy.ndarray
        Shape (n, 2): the vertices (x, y) in mm, centred on the optical axis, in order of
        increasing angle. A circle (``blades == 0``) has no vertices: shape (0, 2).

    Raises
    ------
    ValueError
        If ``blades`` is 1, 2 or negative, or the diameter is not positive.

    Notes
    -----
    Vertex k sits at angle theta_k = rotation + 360 k / n on the circle of radius D/2:

    (x_k, y_k) = (D/2) (cos theta_k, sin theta_k).

    The edges are at distance (the apothem) a = (D/2) cos(pi/n) from the centre and the area is
    (n/2) (D/2)^2 sin(2 pi / n).

    This is ``Aperture(diameter_mm, blades, rotation_deg).vertices_mm``
    (:class:`~lenssim.optics.aperture.Aperture`), with a positive diameter required.

    References
    ----------
    H. S. M. Coxeter, *Regular Polytopes*, 3rd ed. (1973), section 2.1 (regular polygons).

    Examples
    --------
    >>> v = aperture_polygon_vertices(2.0, 4, 0.0)
    >>> print(np.round(v, 6) + 0.0)
    [[ 1.  0.]
     [ 0.  1.]
     [-1.  0.]
     [ 0. -1.]]
    >>> aperture_polygon_vertices(2.0, 0, 0.0).shape
    (0, 2)
    """
    d = _positive("diameter_mm", diameter_mm)
    return Aperture(d, blades, rotation_deg).vertices_mm


def default_psf_radius_px(
    pixel_pitch_mm: float,
    image_distance_mm: float,
    aperture_diameter_mm: float,
    wavelength_nm: float,
) -> int:
    """Default half-width of a diffraction kernel.

    Parameters
    ----------
    pixel_pitch_mm : float
        Pixel pitch p on the sensor, in mm.
    image_distance_mm : float
        Aperture-to-sensor distance v, in mm.
    aperture_diameter_mm : float
        Aperture diameter d (the circumscribed circle for a polygon or mask), in mm.
    wavelength_nm : float
        Wavelength lambda, in nm.

    Returns
    -------
    int
        R in pixels: the kernel is (2R + 1) x (2R + 1).

    Notes
    -----
    R = min(MAX_RADIUS_PX, max(MIN_RADIUS_PX, ceil(8 r0 / p))), r0 = 1.22 lambda v / d the Airy
    first-zero radius. The Airy pattern's encircled energy converges slowly: with
    x = pi d r / (lambda v),

    EE(x) = 1 - J0(x)^2 - J1(x)^2 ~ 1 - 2 / (pi x),

    so 8 first-zero radii (x = 30.7) hold 97.9 % of the energy and 99.5 % would need about 33
    (x = 127), a kernel of thousands of pixels for a pinhole. The kernels are normalised to sum 1
    instead: the truncated tail's energy is redistributed over the kernel in proportion to its
    values, and what is lost is a faint halo beyond 8 rings.

    References
    ----------
    M. Born and E. Wolf, *Principles of Optics*, 7th ed., section 8.5.2 (encircled energy of the
    Airy pattern, Rayleigh's formula).

    Examples
    --------
    >>> default_psf_radius_px(0.005, 50.0, 0.3, 540.0)
    176
    >>> default_psf_radius_px(0.005, 50.0, 25.0, 540.0)
    3
    """
    p = _positive("pixel_pitch_mm", pixel_pitch_mm)
    r0_mm = float(airy_first_zero_radius_mm(wavelength_nm, image_distance_mm, aperture_diameter_mm))
    # The 1e-9 guards ceil against the rounding of an exact product (8.0000000001 -> 9).
    radius = int(np.ceil(RADIUS_FIRST_ZEROS * r0_mm / p - 1e-9))
    return int(min(MAX_RADIUS_PX, max(MIN_RADIUS_PX, radius)))


def _subpixel_offsets_px(radius_px: int, oversample: int) -> FloatArray:
    # Centres of the oversample sub-samples of pixels -R..R, in pixels from the kernel centre.
    n = (2 * radius_px + 1) * oversample
    return (np.arange(n) + 0.5) / oversample - radius_px - 0.5


def _bin_pixels(fine: FloatArray, oversample: int) -> FloatArray:
    # Sum each oversample x oversample block: the integral over the pixel (up to a constant).
    n = fine.shape[0] // oversample
    return fine.reshape(n, oversample, n, oversample).sum(axis=(1, 3))


def _resolve_radius(
    radius_px: int | None, pixel_pitch_mm: float, v_mm: float, d_mm: float, lam_nm: float
) -> int:
    if radius_px is None:
        return default_psf_radius_px(pixel_pitch_mm, v_mm, d_mm, lam_nm)
    r = operator.index(radius_px)
    if r < 0:
        raise ValueError(f"radius_px must be >= 0, got {r}")
    return r


def psf_airy(
    pixel_pitch_mm: float,
    image_distance_mm: float,
    aperture_diameter_mm: float,
    wavelength_nm: float,
    radius_px: int | None = None,
    oversample: int = DEFAULT_OVERSAMPLE,
) -> FloatArray:
    """Pixel-integrated Airy pattern: the diffraction kernel of a circular aperture.

    Parameters
    ----------
    pixel_pitch_mm : float
        Pixel pitch p on the sensor, in mm.
    image_distance_mm : float
        Aperture-to-sensor distance v, in mm.
    aperture_diameter_mm : float
        Aperture (hole) diameter d, in mm.
    wavelength_nm : float
        Wavelength lambda, in nm.
    radius_px : int, optional
        Kernel half-width R in pixels; default `default_psf_radius_px` (8 first-zero radii,
        between 3 and 256 px).
    oversample : int, optional
        Sub-samples per pixel side for the pixel integral (default 5). Raise it when the
        first-zero radius 1.22 lambda v / d is below about one pixel, where 5 x 5 point samples
        resolve the core coarsely.

    Returns
    -------
    numpy.ndarray
        Kernel of shape (2R + 1, 2R + 1), centred, summing to 1 (see the layout in the module
        docstring).

    Notes
    -----
    Fraunhofer diffraction by a circular hole of diameter d, observed at distance v:

    I(r) = I0 [2 J1(x) / x]^2,  x = pi d r / (lambda v),

    with J1 the Bessel function of the first kind; its first zero is at x = j_{1,1} = 3.8317,
    r0 = (j_{1,1}/pi) lambda v / d = 1.2197 lambda v / d. Each pixel value is the mean of I over
    an oversample x oversample grid of sub-sample centres in that pixel (the midpoint rule for the
    pixel's integral), and the kernel is divided by its sum, so the tail beyond R is redistributed
    (see `default_psf_radius_px`).

    References
    ----------
    G. B. Airy, "On the diffraction of an object-glass with circular aperture", *Trans. Camb.
    Phil. Soc.* 5, 283-291 (1835); M. Born and E. Wolf, *Principles of Optics*, 7th ed., section
    8.5.2; J. W. Goodman, *Introduction to Fourier Optics*, 3rd ed., section 4.4.2.

    Examples
    --------
    >>> k = psf_airy(0.002, 50.0, 0.3, 540.0, radius_px=40)
    >>> k.shape, round(float(k.sum()), 12)
    ((81, 81), 1.0)
    >>> bool(k[40, 40] == k.max())
    True
    """
    p = _positive("pixel_pitch_mm", pixel_pitch_mm)
    v = _positive("image_distance_mm", image_distance_mm)
    d = _positive("aperture_diameter_mm", aperture_diameter_mm)
    lam = _positive("wavelength_nm", wavelength_nm)
    os_ = _check_oversample(oversample)
    radius = _resolve_radius(radius_px, p, v, d, lam)

    # The sub-sample offsets are symmetric about 0: evaluate one quadrant (s >= 0) and mirror it.
    s_px = _subpixel_offsets_px(radius, os_)
    n = s_px.size
    n_neg = n // 2
    s_mm = s_px[n_neg:] * p
    x = (np.pi * d / (lam * MM_PER_NM * v)) * np.hypot(s_mm[:, None], s_mm[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        quadrant = 2.0 * special.j1(x) / x
    if n % 2:
        # An odd count puts a sub-sample exactly at r = 0, where 2 J1(x)/x -> 1.
        quadrant[0, 0] = 1.0
    np.square(quadrant, out=quadrant)
    fine = np.empty((n, n))
    fine[n_neg:, n_neg:] = quadrant
    # s[i] = -s[n - 1 - i]: row (column) i is a copy of row (column) n - 1 - i.
    fine[:n_neg, n_neg:] = fine[n - 1 : n - 1 - n_neg : -1, n_neg:]
    fine[:, :n_neg] = fine[:, n - 1 : n - 1 - n_neg : -1]
    kernel = _bin_pixels(fine, os_) if os_ > 1 else fine
    return kernel / kernel.sum()


def _coverage(sdf_mm: FloatArray, cell_mm: float) -> FloatArray:
    # Area fraction of a pupil cell inside the aperture from the signed distance of its centre to
    # the rim (negative inside): exact for a straight edge crossing the cell along a grid axis,
    # and an area-preserving ramp for others.
    return np.clip(0.5 - sdf_mm / cell_mm, 0.0, 1.0)


def _pupil_amplitude(aperture: Aperture, n_samples: int) -> FloatArray:
    if aperture.mask is not None:
        # Intensity transmission T, field amplitude sqrt(T) (the renderer samples rays by T).
        return np.sqrt(aperture.mask)
    cell = aperture.diameter_mm / n_samples
    c = (np.arange(n_samples) + 0.5) * cell - aperture.radius_mm
    return _coverage(aperture.signed_distance_mm(c[None, :], c[:, None]), cell)


def _dft_matrix(freq_per_mm: FloatArray, n_cells: int, extent_mm: float) -> NDArray[np.complex128]:
    # Exact Fourier transform of a row of n_cells uniform cells spanning [-extent/2, extent/2]:
    # sum_k a_k exp(-2 pi i f xi_k) * cell * sinc(f cell) (the sinc is one cell's transform).
    cell = extent_mm / n_cells
    xi = (np.arange(n_cells) + 0.5) * cell - 0.5 * extent_mm
    phase = np.exp(-2j * np.pi * freq_per_mm[:, None] * xi[None, :])
    return phase * (cell * np.sinc(freq_per_mm * cell))[:, None]


def aperture_psf(
    aperture: Aperture,
    pixel_pitch_mm: float,
    image_distance_mm: float,
    wavelength_nm: float,
    oversample: int = DEFAULT_OVERSAMPLE,
    radius_px: int | None = None,
) -> FloatArray:
    """Pixel-integrated Fraunhofer PSF of an aperture: |Fourier transform of the pupil|^2.

    Parameters
    ----------
    aperture : Aperture
        The aperture (circle, polygon or mask) of positive diameter D, in mm.
    pixel_pitch_mm : float
        Pixel pitch p on the sensor, in mm.
    image_distance_mm : float
        Aperture-to-sensor distance v, in mm.
    wavelength_nm : float
        Wavelength lambda, in nm.
    oversample : int, optional
        Sub-samples per pixel side for the pixel integral (default 5).
    radius_px : int, optional
        Kernel half-width R in pixels; default `default_psf_radius_px` with d = D.

    Returns
    -------
    numpy.ndarray
        Kernel of shape (2R + 1, 2R + 1), centred, summing to 1.

    Notes
    -----
    In the Fraunhofer (far-field, paraxial) approximation the field on the sensor at distance v
    behind a pupil of amplitude transmission P(xi, eta) is, up to a phase and a constant,

    U(x, y) = FT[P](f_x, f_y),  f_x = x / (lambda v),  f_y = y / (lambda v),

    I(x, y) = |U(x, y)|^2,

    so a sensor offset x corresponds to the pupil spatial frequency f_x = x / (lambda v). P is real,
    so I(x, y) = I(-x, -y): the PSF has the pupil's rotational symmetry and is centrosymmetric
    besides (a hexagon gives a 6-fold star; an odd n-gon a 2n-fold one), and the inversion of the
    image through the hole does not change it. Bright spikes run perpendicular to the edges: for a
    polygon with a vertex at angle r they point at r + 180/n + k 360/n degrees (and opposite).

    The pupil is sampled on a grid of N x N uniform cells spanning the circumscribing square
    (128 <= N <= 512, 12 per lambda v / D of kernel width; a cell holds the area fraction inside
    the rim), or on the mask's own cells with amplitude sqrt(T). Its transform is evaluated
    exactly, cell by cell, at the oversample x oversample sub-sample centres of every pixel:

    U(x_m, y_l) = sum_{k, j} P_{jk} exp(-2 pi i (f_m xi_k + g_l eta_j)) d_xi sinc(f_m d_xi)
    d_eta sinc(g_l d_eta),

    a product of two small matrices with the pupil (the matrix Fourier transform of Soummer et al.
    2007). It equals the zero-padded FFT of the pupil resampled onto the sensor grid, without the
    padding (which would need lambda v oversample / (p d_xi) samples per side, 10^4 for a pinhole)
    and without interpolation error. The sinc factor makes it the exact transform of the
    piecewise-constant pupil, which also suppresses the grid's aliases at f = 1/d_xi. The sub-sample
    intensities are summed per pixel and the kernel normalised to 1 (see `psf_airy`).

    References
    ----------
    J. W. Goodman, *Introduction to Fourier Optics*, 3rd ed., sections 4.2-4.4 (Fraunhofer
    diffraction, rectangular and circular apertures); R. Soummer, L. Pueyo, A. Sivaramakrishnan and
    R. J. Vanderbei, "Fast computation of Lyot-style coronagraph propagation", *Opt. Express*
    15(24), 15935-15951 (2007) (matrix Fourier transform).

    Examples
    --------
    >>> k = aperture_psf(Aperture(0.3, blades=6), 0.002, 50.0, 540.0, radius_px=30, oversample=3)
    >>> k.shape, round(float(k.sum()), 12)
    ((61, 61), 1.0)
    >>> bool(np.allclose(k, k[::-1, ::-1]))
    True
    """
    p = _positive("pixel_pitch_mm", pixel_pitch_mm)
    v = _positive("image_distance_mm", image_distance_mm)
    lam = _positive("wavelength_nm", wavelength_nm)
    d = _positive("aperture_diameter_mm", aperture.diameter_mm)
    os_ = _check_oversample(oversample)
    radius = _resolve_radius(radius_px, p, v, d, lam)

    lam_v_mm2 = lam * MM_PER_NM * v
    # Kernel width in units of lambda v / D; see _PUPIL_SAMPLES_PER_KERNEL_UNIT.
    kernel_width_units = (2 * radius + 1) * p * d / lam_v_mm2
    n_pupil = int(
        np.clip(
            np.ceil(_PUPIL_SAMPLES_PER_KERNEL_UNIT * kernel_width_units),
            _MIN_PUPIL_SAMPLES,
            _MAX_PUPIL_SAMPLES,
        )
    )
    pupil = _pupil_amplitude(aperture, n_pupil)

    freq = _subpixel_offsets_px(radius, os_) * p / lam_v_mm2
    a_y = _dft_matrix(freq, pupil.shape[0], d)
    a_x = _dft_matrix(freq, pupil.shape[1], d)
    field = a_y @ (pupil @ a_x.T)
    kernel = _bin_pixels(field.real**2 + field.imag**2, os_)
    return kernel / kernel.sum()


def psf_aperture(
    pixel_pitch_mm: float,
    image_distance_mm: float,
    wavelength_nm: float,
    aperture_diameter_mm: float,
    blades: int = 0,
    rotation_deg: float = 0.0,
    mask: ArrayLike | None = None,
    oversample: int = DEFAULT_OVERSAMPLE,
    radius_px: int | None = None,
) -> FloatArray:
    """Pixel-integrated Fraunhofer PSF of a circle, polygon or mask given by its numbers.

    ``Aperture(aperture_diameter_mm, blades, rotation_deg, mask)`` passed to `aperture_psf`; see
    there for the model.

    Parameters
    ----------
    pixel_pitch_mm : float
        Pixel pitch p on the sensor, in mm.
    image_distance_mm : float
        Aperture-to-sensor distance v, in mm.
    wavelength_nm : float
        Wavelength lambda, in nm. (Note the order: before the diameter, unlike `psf_airy`; pass
        both by keyword.)
    aperture_diameter_mm : float
        Diameter D of the aperture circle, in mm: the circle itself, the circle a polygon is
        inscribed in, or the side of the square a mask spans.
    blades : int, optional
        0 (default) for a circle, n >= 3 for the regular polygon of `aperture_polygon_vertices`.
    rotation_deg : float, optional
        Angle of the polygon's first vertex from +x toward +y, in degrees.
    mask : array_like, optional
        2-D intensity transmission T in [0, 1] spanning the square of side D circumscribing the
        aperture circle, rows along y (top row at y = -D/2), columns along x. Exclusive with
        ``blades``.
    oversample : int, optional
        Sub-samples per pixel side for the pixel integral (default 5).
    radius_px : int, optional
        Kernel half-width R in pixels; default `default_psf_radius_px` with d = D.

    Returns
    -------
    numpy.ndarray
        Kernel of shape (2R + 1, 2R + 1), centred, summing to 1.

    Examples
    --------
    >>> k = psf_aperture(0.002, 50.0, 540.0, 0.3, blades=6, radius_px=30, oversample=3)
    >>> k.shape, round(float(k.sum()), 12)
    ((61, 61), 1.0)
    >>> bool(np.allclose(k, k[::-1, ::-1]))
    True
    """
    d = _positive("aperture_diameter_mm", aperture_diameter_mm)
    aperture = Aperture(d, blades, rotation_deg, mask)
    return aperture_psf(
        aperture, pixel_pitch_mm, image_distance_mm, wavelength_nm, oversample=oversample, radius_px=radius_px
    )


def _check_kernel(psf: ArrayLike) -> FloatArray:
    k = np.asarray(psf, dtype=np.float64)
    if k.ndim != 2 or k.shape[0] % 2 == 0 or k.shape[1] % 2 == 0:
        raise ValueError(f"a PSF must be a 2-D array of odd sizes, got shape {k.shape}")
    return k


def convolve_image(image: ArrayLike, psf: ArrayLike | Sequence[ArrayLike]) -> FloatArray:
    """Convolve an image with a PSF, energy-preserving and without darkening the border.

    Parameters
    ----------
    image : array_like
        H x W or H x W x C image (linear values, e.g. irradiance in W/m^2).
    psf : array_like or sequence of array_like
        One 2-D kernel of odd sizes for every channel, or a sequence of C kernels, one per
        channel. Kernels should sum to 1 (the functions of this module return such kernels).

    Returns
    -------
    numpy.ndarray
        Same shape as ``image``; float32 input stays float32, everything else becomes float64.

    Notes
    -----
    out(y, x) = sum_{dy, dx} psf[R_y + dy, R_x + dx] img(y - dy, x - dx),

    computed by FFT (``scipy.signal.fftconvolve``, mode "valid") on the image extended by
    mirror reflection ("symmetric", the border pixel repeated) by the kernel's half-widths. The
    mirror extension is a reflecting (Neumann) boundary: a uniform image stays uniform up to
    round-off, the border included, and light that a kernel spreads past the border comes back.
    With a kernel summing to 1 the total is conserved exactly for content farther than the
    kernel's half-width from the border, and everywhere for kernels mirror-symmetric about both
    axes (circles; polygons with a vertex on an axis) that are smaller than the image.

    References
    ----------
    W. H. Press et al., *Numerical Recipes*, 3rd ed., section 13.1 (convolution by FFT, end
    effects and padding); R. C. Gonzalez and R. E. Woods, *Digital Image Processing*, 4th ed.,
    section 3.4 (border handling by mirroring).

    Examples
    --------
    >>> img = np.ones((6, 5))
    >>> out = convolve_image(img, np.full((3, 3), 1.0 / 9.0))
    >>> bool(np.allclose(out, 1.0, atol=1e-12))
    True
    """
    img = np.asarray(image)
    out_dtype = np.float32 if img.dtype == np.float32 else np.float64
    img = img.astype(np.float64, copy=False)
    if img.ndim not in (2, 3):
        raise ValueError(f"image must be H x W or H x W x C, got shape {img.shape}")
    planes = [img] if img.ndim == 2 else [img[..., c] for c in range(img.shape[2])]

    if isinstance(psf, np.ndarray) or not isinstance(psf, Sequence):
        kernels = [_check_kernel(psf)] * len(planes)
    elif len(psf) > 0 and np.ndim(psf[0]) == 2:
        kernels = [_check_kernel(k) for k in psf]
        if len(kernels) != len(planes):
            raise ValueError(f"{len(kernels)} kernels for {len(planes)} channels")
    else:
        kernels = [_check_kernel(psf)] * len(planes)

    result = []
    for plane, k in zip(planes, kernels, strict=True):
        ry, rx = k.shape[0] // 2, k.shape[1] // 2
        padded = np.pad(plane, ((ry, ry), (rx, rx)), mode="symmetric")
        result.append(signal.fftconvolve(padded, k, mode="valid"))
    out = result[0] if img.ndim == 2 else np.stack(result, axis=-1)
    return out.astype(out_dtype, copy=False)


def diffract_image(
    image_rgb: ArrayLike,
    aperture: Aperture,
    pixel_pitch_mm: float,
    image_distance_mm: float,
    wavelengths_nm: Sequence[float] = RGB_WAVELENGTHS_NM,
) -> FloatArray:
    """Diffract a rendered sensor image through the camera's aperture, channel by channel.

    Parameters
    ----------
    image_rgb : array_like
        H x W x C sensor irradiance (C = len(wavelengths_nm)); an H x W image is accepted with
        a single wavelength.
    aperture : Aperture
        The camera's aperture (circle, polygon or mask), of positive diameter D in mm; a
        :class:`~lenssim.camera.geometry.CameraGeometry` holds it as ``geom.aperture``.
    pixel_pitch_mm : float
        Pixel pitch p, in mm.
    image_distance_mm : float
        Aperture-to-sensor distance v, in mm (the focal length for a lens focused at infinity).
    wavelengths_nm : sequence of float, optional
        Wavelength of each channel, in nm; default `RGB_WAVELENGTHS_NM` (R, G, B).

    Returns
    -------
    numpy.ndarray
        The diffracted image, same shape (and float32 if the input is float32).

    Notes
    -----
    Channel c is convolved (`convolve_image`) with the PSF at lambda_c: `psf_airy` for a circular
    aperture, `aperture_psf` (|FT of the pupil|^2) for a polygon or a mask. This is the
    shift-invariant, paraxial Fraunhofer approximation: one PSF for the whole field, evaluated at
    the image distance v,

    I_c(x, y) = (E_c * PSF_{lambda_c})(x, y),  PSF(x) = |FT[P](x / (lambda v))|^2,

    valid when the aperture is far smaller than v and the field angles are small. Behind a lens
    focused on the sensor the lens's phase cancels the Fresnel term and the pattern at v is the
    Fraunhofer one; behind a bare pinhole it needs a Fresnel number N_F = (D/2)^2 / (lambda v)
    below about 1, which Rayleigh's optimum d = 1.9 sqrt(lambda v) just meets (N_F = 0.90), so
    near it the computed PSF is the far-field idealisation of the near-field pattern. Off axis the
    pupil is foreshortened by cos(theta) radially, its distance grows to v / cos(theta) and the
    sensor is tilted by theta to the chief ray, which widens the true PSF by 1 / cos^3(theta)
    radially and 1 / cos(theta) tangentially; that is ignored. A channel is treated as
    monochromatic at its wavelength. The kernel half-width defaults to `default_psf_radius_px` but
    never exceeds the larger image side (light spread farther would only be reflected back).

    References
    ----------
    J. W. Goodman, *Introduction to Fourier Optics*, 3rd ed., sections 4.2 and 6.1 (Fraunhofer
    diffraction; space-invariant imaging by the amplitude spread function); M. Young, "Pinhole
    optics", *Applied Optics* 10(12), 2763-2767 (1971).

    Examples
    --------
    >>> img = np.zeros((41, 41, 3))
    >>> img[20, 20] = 1.0
    >>> out = diffract_image(img, Aperture(0.3), 0.01, 50.0, wavelengths_nm=(610.0, 540.0, 465.0))
    >>> print(np.round(out.sum(axis=(0, 1)), 9))
    [1. 1. 1.]
    >>> bool(out[20, 20, 0] < out[20, 20, 2])  # red spreads more than blue
    True
    """
    img = np.asarray(image_rgb)
    wavelengths = [float(w) for w in wavelengths_nm]
    n_channels = 1 if img.ndim == 2 else img.shape[-1] if img.ndim == 3 else -1
    if n_channels != len(wavelengths):
        raise ValueError(
            f"image of shape {img.shape} has {n_channels} channels but "
            f"{len(wavelengths)} wavelengths were given"
        )
    d = _positive("aperture_diameter_mm", aperture.diameter_mm)
    largest_side = max(img.shape[0], img.shape[1])
    kernels = []
    for lam in wavelengths:
        radius = min(
            default_psf_radius_px(pixel_pitch_mm, image_distance_mm, d, lam),
            largest_side,
        )
        if aperture.kind == "circle":
            k = psf_airy(pixel_pitch_mm, image_distance_mm, d, lam, radius)
        else:
            k = aperture_psf(aperture, pixel_pitch_mm, image_distance_mm, lam, radius_px=radius)
        kernels.append(k)
    return convolve_image(img, kernels if img.ndim == 3 else kernels[0])


def apply_diffraction(
    image_rgb: ArrayLike,
    pixel_pitch_mm: float,
    image_distance_mm: float,
    aperture_diameter_mm: float,
    blades: int = 0,
    rotation_deg: float = 0.0,
    mask: ArrayLike | None = None,
    wavelengths_nm: Sequence[float] = RGB_WAVELENGTHS_NM,
) -> FloatArray:
    """Diffract a rendered sensor image through an aperture given by its numbers.

    ``Aperture(aperture_diameter_mm, blades, rotation_deg, mask)`` passed to `diffract_image`; see
    there for the model.

    Parameters
    ----------
    image_rgb : array_like
        H x W x C sensor irradiance (C = len(wavelengths_nm)); an H x W image is accepted with
        a single wavelength.
    pixel_pitch_mm : float
        Pixel pitch p, in mm.
    image_distance_mm : float
        Aperture-to-sensor distance v, in mm (the focal length for a lens focused at infinity).
    aperture_diameter_mm : float
        Aperture diameter D, in mm (circle, circumscribed circle of the polygon, or mask side).
    blades : int, optional
        0 (default) for a circle, n >= 3 for a regular polygon.
    rotation_deg : float, optional
        Angle of the polygon's first vertex from +x toward +y, in degrees.
    mask : array_like, optional
        Intensity transmission of the aperture (see `psf_aperture`); exclusive with ``blades``.
    wavelengths_nm : sequence of float, optional
        Wavelength of each channel, in nm; default `RGB_WAVELENGTHS_NM` (R, G, B).

    Returns
    -------
    numpy.ndarray
        The diffracted image, same shape (and float32 if the input is float32).

    Examples
    --------
    >>> img = np.zeros((41, 41, 3))
    >>> img[20, 20] = 1.0
    >>> out = apply_diffraction(img, 0.01, 50.0, 0.3, wavelengths_nm=(610.0, 540.0, 465.0))
    >>> print(np.round(out.sum(axis=(0, 1)), 9))
    [1. 1. 1.]
    >>> bool(out[20, 20, 0] < out[20, 20, 2])  # red spreads more than blue
    True
    """
    d = _positive("aperture_diameter_mm", aperture_diameter_mm)
    aperture = Aperture(d, blades, rotation_deg, mask)
    return diffract_image(image_rgb, aperture, pixel_pitch_mm, image_distance_mm, wavelengths_nm)


def fresnel_pinhole_profile(
    r_mm: ArrayLike, hole_diameter_mm: float, image_distance_mm: float, wavelength_nm: float, n_rho: int = 600
) -> FloatArray:
    """Irradiance behind a circular hole lit by a plane wave, at distance v, as a function of r.

    Parameters
    ----------
    r_mm : array_like
        Radial distances on the film, mm.
    hole_diameter_mm, image_distance_mm, wavelength_nm : float
        Hole diameter d, hole-to-film distance v, wavelength λ.
    n_rho : int
        Midpoint quadrature points over the hole's radius.

    Returns
    -------
    ndarray
        |U(r)|² relative to the incident irradiance (1 far outside any diffraction: a clear
        aperture's geometric shadow reads 1).

    Notes
    -----
    Fresnel (paraxial near-field) diffraction of a circular aperture of radius a = d/2:

    .. math:: U(r) = \\frac{2\\pi}{\\lambda v} \\int_0^a e^{i\\pi\\rho^2/(\\lambda v)}
              J_0(2\\pi r\\rho/(\\lambda v))\\, \\rho\\, d\\rho,

    which holds both the geometric shadow (Fresnel number N = a²/(λv) ≫ 1) and the Airy
    pattern (N ≪ 1). On axis |U(0)|² = 4 sin²(πN/2), brightest at N = 1; the light collected
    is ∝ a², so the image of a point is most concentrated (peak / total) where
    tan(πN/2) = πN, N = 0.742, d = 1.72·√(λv), and brightest at d = 2·√(λv): Rayleigh's
    1.9·√(λv) (N = 0.90) lies between. Born & Wolf, *Principles of Optics*, §8.8; Rayleigh,
    *Phil. Mag.* 31 (1891) 87.

    Examples
    --------
    >>> lam_v = 540e-6 * 50.0
    >>> d = 2 * np.sqrt(lam_v)  # N = 1: on-axis irradiance 4× the incident one
    >>> round(float(fresnel_pinhole_profile([0.0], d, 50.0, 540.0)[0]), 3)
    4.0
    """
    from scipy.special import j0

    a = 0.5 * _positive("hole_diameter_mm", hole_diameter_mm)
    lam_v = (
        _positive("wavelength_nm", wavelength_nm)
        * MM_PER_NM
        * _positive("image_distance_mm", image_distance_mm)
    )
    rho = (np.arange(n_rho) + 0.5) / n_rho * a
    weights = np.exp(1j * np.pi * rho**2 / lam_v) * rho * (a / n_rho)
    r = np.atleast_1d(np.asarray(r_mm, dtype=np.float64))
    field = (2 * np.pi / lam_v) * (j0(2 * np.pi * np.outer(r.ravel(), rho) / lam_v) @ weights)
    return (np.abs(field) ** 2).reshape(r.shape)


def psf_fresnel_pinhole(
    pixel_pitch_mm: float,
    image_distance_mm: float,
    hole_diameter_mm: float,
    wavelength_nm: float,
    radius_px: int | None = None,
    oversample: int = 3,
) -> FloatArray:
    """The Fresnel PSF of a pinhole (a far point's image: shadow and diffraction together).

    Normalised to sum 1 over an odd kernel; pixel-integrated with ``oversample``² sub-samples.
    The default radius covers the geometric shadow and 8 Airy first-zero radii, whichever is
    larger, plus 2 px, capped at :data:`MAX_RADIUS_PX`.
    """
    pitch = _positive("pixel_pitch_mm", pixel_pitch_mm)
    if radius_px is None:
        airy = float(airy_first_zero_radius_mm(wavelength_nm, image_distance_mm, hole_diameter_mm))
        radius_px = int(
            min(MAX_RADIUS_PX, np.ceil(max(0.5 * hole_diameter_mm, RADIUS_FIRST_ZEROS * airy) / pitch) + 2)
        )
    offsets = _subpixel_offsets_px(int(radius_px), _check_oversample(oversample))
    gx, gy = np.meshgrid(offsets, offsets)
    r_mm = np.hypot(gx, gy) * pitch
    # Tabulate the radial profile finely, then interpolate (the 2-D evaluation would be slow).
    r_tab = np.linspace(0.0, float(r_mm.max()) + pitch, 4 * (2 * int(radius_px) + 1) * oversample)
    prof = fresnel_pinhole_profile(r_tab, hole_diameter_mm, image_distance_mm, wavelength_nm)
    kernel = _bin_pixels(np.interp(r_mm, r_tab, prof), oversample)
    return kernel / kernel.sum()
