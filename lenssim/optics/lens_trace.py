"""Sequential ray tracing through a lens prescription: paraxial first-order data and real rays.

The lens frame (``docs/physics.md``, Real lens systems): the optical axis is z, light travels
toward +z (object side first), the first vertex is at z = 0 and surface i's vertex at
zᵢ = Σ_{j<i} t_j (thicknesses in mm). Radii follow the Zemax / CODE V sign convention
(R > 0: centre of curvature on the image side); the sag of a conic plus even asphere is

    z(ρ) = c ρ / (1 + √(1 − (1 + k) c² ρ)) + A4 ρ² + A6 ρ³ + …,   ρ = x² + y²,  c = 1/R.

Two traces:

* paraxial (y, n u): refraction n'u' = n u − y φ with φ = (n' − n) c, transfer y' = y + t u'.
  First-order data (EFL, BFL, pupils, f-number, field of view) and focusing come from it.
* real rays: exact intersection with each surface (closed form for a conic, Newton's method for
  an even asphere), Snell's law in vector form, rays outside a semi-diameter (clear aperture) or
  totally internally reflected are dead.

The real-ray step (:func:`real_surface_step`) takes an ``ops`` namespace (``sqrt``, ``select``,
``maximum``, ``copysign``) and otherwise plain arithmetic, so that numpy (:data:`NUMPY_OPS`: the tests, the
exit-pupil bounds) and drjit (the camera plugin, ``lenssim/camera/plugin.py``) run one and the same
code, in every Mitsuba variant (scalar variants pass Python floats through the same drjit
functions). Surface constants reach it as Python floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

#: numpy's versions of the four operations the real-ray step needs (drjit: dr.sqrt, dr.select,
#: dr.maximum, dr.copysign).
NUMPY_OPS = SimpleNamespace(sqrt=np.sqrt, select=np.where, maximum=np.maximum, copysign=np.copysign)

#: Newton iterations for an even asphere, started from the base conic's exact intersection.
#: Convergence is quadratic; with the shipped aspheres the residual |z − sag(ρ)| after 8 steps is
#: below 1e-9 mm in float64 (pinned in tests/optics/test_lens_trace.py), far below float32's
#: resolution at a lens's scale (1e-5 mm at 100 mm).
ASPHERE_NEWTON_ITERATIONS = 8

#: Fraunhofer lines (nm): F (hydrogen), d (helium), C (hydrogen); the d line is the default
#: reference wavelength of first-order data.
WAVELENGTH_F_NM = 486.1327
WAVELENGTH_D_NM = 587.5618
WAVELENGTH_C_NM = 656.2725


@dataclass(frozen=True)
class TraceSurface:
    """One refracting surface as the tracer needs it (all Python floats).

    Attributes
    ----------
    z_mm : float
        The vertex's position on the axis (lens frame: first vertex at 0, +z toward the image).
    curvature_per_mm : float
        c = 1/R (0 for a flat surface).
    conic : float
        Conic constant k (0 sphere, −1 paraboloid).
    aspheric : tuple of float
        Even-asphere coefficients A4, A6, … (mm^(1−2j)).
    semi_diameter_mm : float
        Clear aperture radius; a ray hitting the surface farther from the axis is dead.
    stop : bool
        The aperture stop.
    """

    z_mm: float
    curvature_per_mm: float
    conic: float = 0.0
    aspheric: tuple[float, ...] = ()
    semi_diameter_mm: float = math.inf
    stop: bool = False


def trace_surfaces(
    surfaces, stop_index: int | None = None, stop_semi_diameter_mm: float | None = None
) -> tuple[TraceSurface, ...]:
    """Vertex positions and curvatures of a prescription's surfaces (object side first).

    Parameters
    ----------
    surfaces : sequence
        Objects with ``radius_mm`` (0: flat), ``thickness_mm`` (None or 0 for the last),
        ``semi_diameter_mm``, ``conic``, ``aspheric`` and ``stop``
        (:class:`lenssim.optics.prescription.Surface`).
    stop_index : int, optional
        The stop (``LensPrescription.stop_index()``); default: the surface flagged ``stop``.
    stop_semi_diameter_mm : float, optional
        Replaces the stop's semi-diameter (f-number scaling).

    Examples
    --------
    >>> S = SimpleNamespace
    >>> s = trace_surfaces([S(radius_mm=50.0, thickness_mm=5.0, semi_diameter_mm=10.0, conic=0.0,
    ...                       aspheric=(), stop=False),
    ...                     S(radius_mm=0.0, thickness_mm=None, semi_diameter_mm=10.0, conic=0.0,
    ...                       aspheric=(), stop=True)])
    >>> [(x.z_mm, x.curvature_per_mm) for x in s]
    [(0.0, 0.02), (5.0, 0.0)]
    """
    out = []
    z = 0.0
    for i, s in enumerate(surfaces):
        r = float(s.radius_mm)
        sd = float(s.semi_diameter_mm) if s.semi_diameter_mm else math.inf
        is_stop = bool(getattr(s, "stop", False)) if stop_index is None else i == stop_index
        if is_stop and stop_semi_diameter_mm is not None:
            sd = float(stop_semi_diameter_mm)
        out.append(
            TraceSurface(
                z_mm=z,
                curvature_per_mm=0.0 if r == 0.0 else 1.0 / r,
                conic=float(getattr(s, "conic", 0.0) or 0.0),
                aspheric=tuple(float(a) for a in (getattr(s, "aspheric", ()) or ())),
                semi_diameter_mm=sd,
                stop=is_stop,
            )
        )
        z += float(s.thickness_mm or 0.0)
    return tuple(out)


# --------------------------------------------------------------------------------------------
# Paraxial trace and first-order data
# --------------------------------------------------------------------------------------------


def paraxial_trace(surfaces, indices, y0: float, u0: float, n0: float = 1.0):
    """Trace one paraxial ray (height y, slope u) through every surface.

    Parameters
    ----------
    surfaces : sequence of TraceSurface
    indices : sequence of float
        Refractive index after each surface (``LensPrescription.indices``).
    y0 : float
        Ray height at the first vertex (mm).
    u0 : float
        Slope in object space (dy/dz).
    n0 : float
        Object-space index.

    Returns
    -------
    ys, us : list of float
        Height at each surface and slope after it.

    Notes
    -----
    n'u' = n u − y (n' − n) c, then y_{i+1} = y_i + (z_{i+1} − z_i) u'_i (Welford, *Aberrations
    of Optical Systems*, ch. 2; ``docs/physics.md``).

    Examples
    --------
    >>> s = [TraceSurface(0.0, 1 / 50.0), TraceSurface(5.0, 0.0)]
    >>> ys, us = paraxial_trace(s, [1.5, 1.0], 1.0, 0.0)
    >>> print(round(-1.0 / us[-1], 6))  # a plano-convex lens: f = R/(n − 1) = 100 mm
    100.0
    """
    ys, us = [], []
    y, nu, n = float(y0), float(n0) * float(u0), float(n0)
    for i, s in enumerate(surfaces):
        if i > 0:
            y = y + (s.z_mm - surfaces[i - 1].z_mm) * (nu / n)
        n2 = float(indices[i])
        nu = nu - y * (n2 - n) * s.curvature_per_mm
        n = n2
        ys.append(y)
        us.append(nu / n)
    return ys, us


@dataclass(frozen=True)
class FirstOrder:
    """Paraxial first-order data of a lens at one wavelength (mm; image space in air).

    Positions: the entrance pupil from the first vertex, the exit pupil from the last vertex,
    both positive toward the image (rayoptics' ``enp_dist`` and ``exp_dist``).
    """

    efl_mm: float
    bfl_mm: float
    entrance_pupil_position_mm: float
    entrance_pupil_diameter_mm: float
    exit_pupil_position_mm: float
    exit_pupil_diameter_mm: float
    total_track_mm: float

    @property
    def f_number(self) -> float:
        """Paraxial f-number for an object at infinity, EFL / D_entrance pupil."""
        return self.efl_mm / self.entrance_pupil_diameter_mm


def stop_index(surfaces) -> int:
    """The index of the aperture stop (the surface flagged ``stop``)."""
    for i, s in enumerate(surfaces):
        if s.stop:
            return i
    raise ValueError("the prescription has no aperture stop")


def first_order(surfaces, indices, n0: float = 1.0) -> FirstOrder:
    """EFL, BFL and the pupils from two paraxial rays.

    Notes
    -----
    Ray a: y = 1, u = 0 (from infinity): f' = −1/u'_k, BFL = −y_k/u'_k. Ray b: y = 0, u = 1 at
    the first vertex. The chief ray (through the stop's centre, height 0 there) is
    y₁ = −y_b,s/y_a,s with u = 1; it crosses the axis in object space at the entrance pupil,
    z = −y₁, and in image space at the exit pupil, z = −y_k/u_k. The pupil radii follow from the
    Lagrange invariant between the chief ray and the marginal ray (through the stop's edge):
    r = n_s u_s r_s / (n u) at a pupil, where the chief ray's height is 0.
    """
    ys_a, us_a = paraxial_trace(surfaces, indices, 1.0, 0.0, n0)
    ys_b, us_b = paraxial_trace(surfaces, indices, 0.0, 1.0, n0)
    k = len(surfaces) - 1
    n_img = float(indices[k])
    if us_a[k] == 0.0:  # an afocal system: the ray from infinity leaves parallel to the axis
        from lenssim.optics.prescription import LensError

        raise LensError(
            "the system has no optical power (infinite focal length: a ray from infinity leaves "
            "parallel to the axis); expected an imaging lens with at least one curved surface"
        )
    efl = -1.0 / us_a[k]  # image space in air: f' = −y₁/u'_k with y₁ = 1
    bfl = -ys_a[k] / us_a[k]
    s = stop_index(surfaces)
    y1 = -ys_b[s] / ys_a[s]
    ys_c, us_c = paraxial_trace(surfaces, indices, y1, 1.0, n0)
    n_s = float(indices[s])
    lagrange = n_s * us_c[s] * surfaces[s].semi_diameter_mm
    enp_pos = -y1
    enp_r = lagrange / (n0 * 1.0)
    exp_pos = -ys_c[k] / us_c[k]
    exp_r = lagrange / (n_img * us_c[k])
    return FirstOrder(
        efl_mm=efl,
        bfl_mm=bfl,
        entrance_pupil_position_mm=enp_pos,
        entrance_pupil_diameter_mm=2.0 * abs(enp_r),
        exit_pupil_position_mm=exp_pos,
        exit_pupil_diameter_mm=2.0 * abs(exp_r),
        total_track_mm=surfaces[k].z_mm - surfaces[0].z_mm,
    )


def stop_semi_diameter_for_f_number(surfaces, indices, f_number: float) -> float:
    """The stop's semi-diameter that gives the paraxial f-number EFL/D_EP = N.

    The entrance pupil is the stop's paraxial image: its diameter is proportional to the stop's.
    """
    fo = first_order(surfaces, indices)
    s = stop_index(surfaces)
    d_target = fo.efl_mm / float(f_number)
    return surfaces[s].semi_diameter_mm * d_target / fo.entrance_pupil_diameter_mm


def image_distance_mm(surfaces, indices, object_distance_mm: float, n0: float = 1.0) -> float:
    """Paraxial image distance behind the last vertex for an axial object point.

    ``object_distance_mm`` is counted from the entrance pupil toward the object (positive, may be
    ``inf``): the camera's pose puts the entrance pupil at the camera centre.

    Examples
    --------
    >>> s = [TraceSurface(0.0, 1 / 50.0), TraceSurface(5.0, 0.0, stop=True)]
    >>> print(round(image_distance_mm(s, [1.5, 1.0], math.inf), 6))  # BFL = f − t/n
    96.666667
    """
    if math.isinf(object_distance_mm):
        ys, us = paraxial_trace(surfaces, indices, 1.0, 0.0, n0)
    else:
        enp = first_order(surfaces, indices, n0).entrance_pupil_position_mm
        z_obj = enp - float(object_distance_mm)
        ys, us = paraxial_trace(surfaces, indices, -z_obj, 1.0, n0)
    return -ys[-1] / us[-1]


def chief_ray_image_height_per_slope_mm(surfaces, indices, sensor_distance_mm: float) -> float:
    """Paraxial image height on the sensor per unit object-space slope of the chief ray (mm).

    The chief ray of a world point at (X, Z) from the entrance pupil has slope −X/Z toward the
    lens and meets the sensor at −X/Z times this (inverted): it is the distance of the
    equivalent pinhole (the camera's K), and sets the paraxial field of view.
    """
    ys_a, _ = paraxial_trace(surfaces, indices, 1.0, 0.0)
    ys_b, _ = paraxial_trace(surfaces, indices, 0.0, 1.0)
    s = stop_index(surfaces)
    y1 = -ys_b[s] / ys_a[s]
    ys, us = paraxial_trace(surfaces, indices, y1, 1.0)
    return ys[-1] + sensor_distance_mm * us[-1]


# --------------------------------------------------------------------------------------------
# Real rays
# --------------------------------------------------------------------------------------------


def _sag_and_slope(ops, rho, surf: TraceSurface):
    """Sag z(ρ), its derivative dz/dρ, and whether ρ lies inside the conic's domain."""
    c, k = surf.curvature_per_mm, surf.conic
    arg = 1.0 - (1.0 + k) * c * c * rho
    ok = arg >= 0.0
    root = ops.sqrt(ops.maximum(arg, 0.0))
    z = c * rho / (1.0 + root)
    dz = 0.5 * c / ops.maximum(root, 1e-12)
    rho_j = rho  # ρ^(j−1) for A_{2j}, j = 2, 3, …
    for j, a in enumerate(surf.aspheric, start=2):
        z = z + a * rho_j * rho
        dz = dz + (j * a) * rho_j
        rho_j = rho_j * rho
    return z, dz, ok


def _clear_rho_max(surf: TraceSurface) -> float:
    """The largest ρ = x² + y² a live ray may hit: the clear aperture, and the base conic's domain
    1 − (1 + k) c² ρ ≥ 0 (where its sag is defined), as one Python float."""
    rho_max = surf.semi_diameter_mm * surf.semi_diameter_mm
    q = (1.0 + surf.conic) * surf.curvature_per_mm * surf.curvature_per_mm
    return min(rho_max, 1.0 / q) if q > 0.0 else rho_max


def fresnel_transmittance(cos_i, cos_t, mu):
    """Unpolarised Fresnel power transmittance T = 1 − (R_s + R_p)/2 at one surface.

    Parameters
    ----------
    cos_i, cos_t : float or array_like
        Cosines of the angles of incidence and refraction (≥ 0).
    mu : float or array_like
        n₁/n₂ along the ray's travel.

    Returns
    -------
    float or array_like

    Notes
    -----
    Fresnel's amplitude coefficients divided through by n₂ (Born & Wolf, *Principles of Optics*,
    §1.5.2): r_s = (μ cos θᵢ − cos θₜ)/(μ cos θᵢ + cos θₜ), r_p = (cos θᵢ − μ cos θₜ)/(cos θᵢ +
    μ cos θₜ); R = |r|², and an unpolarised ray transmits T = 1 − (R_s + R_p)/2 (no absorption).
    T is the same for either direction of travel across the surface (Stokes' relations), so the
    camera may apply it to rays traced from the film. At normal incidence
    T = 1 − ((n₁ − n₂)/(n₁ + n₂))².

    Examples
    --------
    >>> print(round(fresnel_transmittance(1.0, 1.0, 1.0 / 1.5), 6))  # air to glass, normal: 1 − 0.04
    0.96
    """
    a, b = mu * cos_i, mu * cos_t
    rs = (a - cos_t) / (a + cos_t)
    rp = (cos_i - b) / (cos_i + b)
    return 1.0 - 0.5 * (rs * rs + rp * rp)


def real_surface_step(ops, px, py, pz, dx, dy, dz, alive, surf: TraceSurface, n1, n2, fresnel=False):
    """Intersect one surface exactly and refract: the ray's new point, direction and liveness.

    Parameters
    ----------
    ops : namespace
        ``sqrt``, ``select``, ``maximum`` and ``copysign`` for the array type (:data:`NUMPY_OPS`,
        or drjit's).
    px, py, pz : array_like
        Ray origin, lens frame (mm).
    dx, dy, dz : array_like
        Unit direction (either sense along z: the plugin traces from the film toward the object).
    alive : array_like of bool
    surf : TraceSurface
    n1, n2 : float or array_like
        Indices before and after the surface along the ray's travel. Only μ = n₁/n₂ enters
        (pass ``n1=μ, n2=1.0`` to spare a per-ray division).
    fresnel : bool
        Also return the surface's unpolarised Fresnel transmittance (:func:`fresnel_transmittance`).

    Returns
    -------
    px, py, pz, dx, dy, dz, alive[, transmittance]

    Notes
    -----
    The ray is first moved to the vertex plane (t₀ = (z_v − p_z)/d_z). A conic
    c(x² + y² + (1 + k) z²) − 2z = 0 then gives A t² + B t + C = 0 with
    A = c(dx² + dy² + (1 + k) dz²) (= c for a sphere: |d| = 1), B = 2(c(x dx + y dy) − dz),
    C = c(x² + y²); the root on the vertex's sheet is t = C/q, q = −(B + sign(B)√(B² − 4AC))/2
    (stable, finite as c → 0, and the same point for either direction of travel). An even asphere
    refines it by Newton's method on f(t) = z(t) − sag(ρ(t)), f′ = d_z − 2 sag′(ρ)(x dx + y dy)
    (:data:`ASPHERE_NEWTON_ITERATIONS`). The normal is the conic's gradient,
    (−c x, −c y, 1 − c(1 + k) z), which for a sphere is already a unit vector on the surface
    (its squared length is 1 + c(c(ρ + z²) − 2z) = 1), or (−2x sag′, −2y sag′, 1) normalised for
    an asphere; (0, 0, 1) for a plane. Snell in vector form (``docs/physics.md``): μ = n₁/n₂,
    cos θᵢ = −N·d, κ = 1 − μ²(1 − cos²θᵢ), d′ = μ d + (μ cos θᵢ − sign(cos θᵢ)√κ) N (the sign
    turns N to face the incoming ray); κ < 0 is total internal reflection. The clear aperture and
    the conic's domain are one comparison of ρ with a constant. Dead rays keep finite numbers
    (square roots of clamped arguments). Where μ is the Python float 1 (air to air: the stop),
    the direction is unchanged and no refraction is computed.
    """
    sel = ops.select
    t0 = (surf.z_mm - pz) / dz
    x = px + t0 * dx
    y = py + t0 * dy
    c, k = surf.curvature_per_mm, surf.conic
    if c != 0.0:
        if k == 0.0:
            a_q = c
        else:
            a_q = c * (dx * dx + dy * dy + (1.0 + k) * dz * dz)
        b_q = 2.0 * (c * (x * dx + y * dy) - dz)
        c_q = c * (x * x + y * y)
        disc = b_q * b_q - 4.0 * a_q * c_q
        alive = alive & (disc >= 0.0)
        root = ops.sqrt(ops.maximum(disc, 0.0))
        q = -0.5 * (b_q + ops.copysign(root, b_q))
        nonzero = q != 0.0
        t = sel(nonzero, c_q / sel(nonzero, q, 1.0), 0.0)
    else:
        t = None
    if surf.aspheric:
        for _ in range(ASPHERE_NEWTON_ITERATIONS):
            xt, yt = x + t * dx, y + t * dy
            sag, slope, _ok = _sag_and_slope(ops, xt * xt + yt * yt, surf)
            f = t * dz - sag
            fp = dz - 2.0 * slope * (xt * dx + yt * dy)
            t = t - f / fp
    if t is None:  # a plane: the vertex plane is the surface
        z = surf.z_mm
    else:
        x = x + t * dx
        y = y + t * dy
        zl = t * dz  # z − z_v
        z = surf.z_mm + zl
    rho = x * x + y * y
    alive = alive & (rho <= _clear_rho_max(surf))
    mu = n1 if isinstance(n2, float) and n2 == 1.0 else n1 / n2
    if isinstance(mu, float) and mu == 1.0:
        # Air to air: no refraction, and nothing reflected.
        out = (x, y, z, dx, dy, dz, alive)
        return (*out, 1.0) if fresnel else out
    # Surface normal (unit; either orientation: the sign in Snell's law below turns it).
    if t is None:
        nx = ny = 0.0
        nz = 1.0
        cos_i = -dz
    else:
        if surf.aspheric:
            _sag, slope, _ok = _sag_and_slope(ops, rho, surf)
            nx, ny = -2.0 * slope * x, -2.0 * slope * y
            inv = 1.0 / ops.sqrt(nx * nx + ny * ny + 1.0)
            nx, ny, nz = nx * inv, ny * inv, inv
        elif k == 0.0:
            nx, ny, nz = -c * x, -c * y, 1.0 - c * zl
        else:
            nx, ny, nz = -c * x, -c * y, 1.0 - (c * (1.0 + k)) * zl
            inv = 1.0 / ops.sqrt(nx * nx + ny * ny + nz * nz)
            nx, ny, nz = nx * inv, ny * inv, nz * inv
        cos_i = -(nx * dx + ny * dy + nz * dz)
    kappa = 1.0 - mu * mu * (1.0 - cos_i * cos_i)
    alive = alive & (kappa >= 0.0)
    cos_t = ops.sqrt(ops.maximum(kappa, 0.0))
    g = mu * cos_i - ops.copysign(cos_t, cos_i)
    if t is None:
        dx, dy, dz = mu * dx, mu * dy, mu * dz + g
    else:
        dx, dy, dz = mu * dx + g * nx, mu * dy + g * ny, mu * dz + g * nz
    out = (x, y, z, dx, dy, dz, alive)
    if not fresnel:
        return out
    return (*out, fresnel_transmittance(ops.copysign(cos_i, 1.0), cos_t, mu))


def surface_ratios(indices, reverse=False, n0=1.0):
    """μ = n₁/n₂ at each surface along the direction of travel (surface order).

    ``indices`` as for :func:`trace_real`: Python floats, or per-channel/per-ray values; a Python
    float 1 where the media on both sides are the same (the stop in air).
    """
    out = []
    for i, after in enumerate(indices):
        before = n0 if i == 0 else indices[i - 1]
        n1, n2 = (after, before) if reverse else (before, after)
        out.append(n1 / n2)
    return out


def trace_real(
    ops,
    surfaces,
    indices,
    px,
    py,
    pz,
    dx,
    dy,
    dz,
    alive=True,
    reverse=False,
    n0=1.0,
    record=None,
    ratios=None,
    fresnel=False,
):
    """Trace real rays through every surface (object side first, or from the image side).

    Parameters
    ----------
    ops : namespace
        :data:`NUMPY_OPS` or drjit's (see :func:`real_surface_step`).
    surfaces : sequence of TraceSurface
    indices : sequence of (float or array_like)
        Index after each surface (per ray where the wavelength differs between rays). Ignored
        where ``ratios`` is given.
    px, py, pz, dx, dy, dz : array_like
        Start point (mm, lens frame) and unit direction.
    alive : bool or array_like of bool
    reverse : bool
        Trace from the image side (last surface first) toward the object.
    n0 : float
        Object-space index.
    record : list, optional
        Receives (x, y, z) at every surface in the order traced.
    ratios : sequence, optional
        μ = n₁/n₂ per surface (surface order) for this direction of travel
        (:func:`surface_ratios`); the camera precomputes them per channel, sparing a division
        per ray and surface.
    fresnel : bool
        Also return the product of the surfaces' Fresnel transmittances.

    Returns
    -------
    px, py, pz, dx, dy, dz, alive[, transmittance]
        After the last surface traced.
    """
    m = len(surfaces)
    if ratios is None:
        ratios = surface_ratios(indices, reverse, n0)
    order = range(m - 1, -1, -1) if reverse else range(m)
    trans = 1.0
    for i in order:
        out = real_surface_step(
            ops, px, py, pz, dx, dy, dz, alive, surfaces[i], ratios[i], 1.0, fresnel=fresnel
        )
        px, py, pz, dx, dy, dz, alive = out[:7]
        if fresnel:
            trans = trans * out[7]
        if record is not None:
            record.append((px, py, _like(pz, px)))
    out = (px, py, _like(pz, px), dx, dy, dz, alive)
    return (*out, trans) if fresnel else out


def _like(z, x):
    """A plane's z (a Python float inside the trace) as an array shaped like x."""
    return z + 0.0 * x if isinstance(z, float) else z


# --------------------------------------------------------------------------------------------
# Exit-pupil bounds (pbrt-v4 RealisticCamera::BoundExitPupil)
# --------------------------------------------------------------------------------------------

#: Film-radius intervals of the exit-pupil bound table, and the grid traced per interval.
PUPIL_BOUND_INTERVALS = 64
PUPIL_BOUND_GRID = 64
PUPIL_BOUND_FILM_POINTS = 4


def exit_pupil_bounds(
    surfaces,
    index_sets,
    sensor_z_mm: float,
    film_radius_max_mm: float,
    intervals: int = PUPIL_BOUND_INTERVALS,
    grid: int = PUPIL_BOUND_GRID,
    film_points: int = PUPIL_BOUND_FILM_POINTS,
    backend=None,
) -> np.ndarray:
    """Bounding boxes, on the rear vertex plane, of the rays from the film that pass the lens.

    Parameters
    ----------
    surfaces : sequence of TraceSurface
    index_sets : sequence of index lists
        One per wavelength the renderer uses (the union of their bounds is kept).
    sensor_z_mm : float
        The film plane's z (lens frame).
    film_radius_max_mm : float
        The largest film radius (half the sensor diagonal).
    backend : namespace, optional
        Where the rays are traced: ``ops`` (as :data:`NUMPY_OPS`), ``arange(n)`` (ray numbers
        0 … n − 1 as unsigned integers), ``to_float`` (integers to floats), ``scalar(x)`` (a
        per-call constant, float or int: drjit's opaque scalars, so that one compiled kernel
        serves every chunk and wavelength), ``chunk`` (intervals per call) and optionally
        ``compact`` (numpy only: drop the dead rays after each surface). The camera passes
        drjit's LLVM arrays, which trace the table's rays in parallel; default numpy, 4
        intervals per call, compacted.

    Returns
    -------
    bounds : ndarray, shape (intervals, 4)
        (x_min, x_max, y_min, y_max) for film points (r, 0) with r in interval i of
        [0, film_radius_max_mm]; all zeros where no ray passes.

    Notes
    -----
    As pbrt-v4's ``RealisticCamera::BoundExitPupil`` (Pharr, Jakob & Humphreys, *PBR*, 4th ed.,
    §5.3.3): film points along +x across the interval, a grid of targets over 1.5× the rear
    element's square on its vertex plane, each ray traced to the object side; the box of the
    targets that pass, grown by two grid cells so that the sampled area contains every ray that
    can pass. The camera rotates a box to its film point's azimuth (the lens is rotationally
    symmetric). Each ray is numbered (interval, film point, target row, target column) and built
    from its number, so the backend needs no input arrays; backends differ only in the rounding
    of a ray that grazes a clear aperture.
    """
    if backend is None:
        backend = SimpleNamespace(
            ops=NUMPY_OPS,
            arange=np.arange,
            to_float=lambda a: a.astype(np.float64),
            scalar=lambda x: x,
            chunk=4,
            compact=True,
        )
    ops = backend.ops
    rear = surfaces[-1]
    half = 1.5 * min(rear.semi_diameter_mm, 1e6)
    cell = 2.0 * half / grid
    targets = (np.arange(grid) + 0.5) * cell - half
    n_grid = grid * grid
    dz_rear = rear.z_mm - sensor_z_mm
    # μ per surface and wavelength; a ratio other than 1 is a per-call constant (one kernel).
    ratio_sets = [
        [mu if mu == 1.0 else backend.scalar(mu) for mu in surface_ratios(idx, reverse=True)]
        for idx in index_sets
    ]
    out = np.zeros((intervals, 4))
    chunk = int(backend.chunk)
    # Film radii r_j = j·r_max/(intervals·steps), steps = film_points − 1: interval i takes
    # j = i·steps … (i + 1)·steps, so neighbouring intervals share their end points (traced once).
    steps = film_points - 1
    for first in range(0, intervals, chunk):
        count = min(chunk, intervals - first)
        radii = count * steps + 1
        i = backend.arange(radii * n_grid)
        sample = i // n_grid  # film radius within the chunk
        g = i - sample * n_grid
        row = g // grid
        col = g - row * grid
        film = sample + backend.scalar(first * steps)  # the film radius's number j
        fr = backend.to_float(film) * (film_radius_max_mm / (intervals * steps))
        tx = (backend.to_float(col) + 0.5) * cell - half
        ty = (backend.to_float(row) + 0.5) * cell - half
        vx = tx - fr
        inv = 1.0 / ops.sqrt(vx * vx + ty * ty + dz_rear * dz_rear)
        hit = np.zeros(radii * n_grid, dtype=bool)
        for ratios in ratio_sets:
            ray = (fr, 0.0, sensor_z_mm, vx * inv, ty * inv, dz_rear * inv)
            if getattr(backend, "compact", False):
                hit |= _passes_compacted(surfaces, ratios, ray)
                continue
            *_, alive = trace_real(ops, surfaces, None, *ray, True, reverse=True, ratios=ratios)
            hit |= np.asarray(alive, dtype=bool)
        # Per interval: which target columns (x) and rows (y) any of its film points reach.
        by_radius = hit.reshape(radii, grid, grid)
        passed = np.stack([by_radius[j * steps : j * steps + film_points].any(axis=0) for j in range(count)])
        cols, rows = passed.any(axis=1), passed.any(axis=2)
        for j in range(count):
            if cols[j].any():
                cx, cy = np.flatnonzero(cols[j]), np.flatnonzero(rows[j])
                out[first + j] = (
                    targets[cx[0]] - 2 * cell,
                    targets[cx[-1]] + 2 * cell,
                    targets[cy[0]] - 2 * cell,
                    targets[cy[-1]] + 2 * cell,
                )
    return out


def _passes_compacted(surfaces, ratios, ray) -> np.ndarray:
    """Which numpy rays from the film pass every surface, dropping the dead after each surface
    (about two thirds of the table's targets miss the rear element: numpy then traces a third)."""
    px, py, pz, dx, dy, dz = (np.broadcast_to(np.asarray(a, dtype=np.float64), ray[0].shape) for a in ray)
    keep = np.arange(px.size)
    for i in range(len(surfaces) - 1, -1, -1):
        px, py, pz, dx, dy, dz, alive = real_surface_step(
            NUMPY_OPS, px, py, pz, dx, dy, dz, True, surfaces[i], ratios[i], 1.0
        )
        alive = np.broadcast_to(alive, keep.shape)
        keep = keep[alive]
        px, py, pz, dx, dy, dz = (a[alive] if np.ndim(a) else a for a in (px, py, pz, dx, dy, dz))
    hit = np.zeros(ray[0].shape, dtype=bool)
    hit[keep] = True
    return hit


# --------------------------------------------------------------------------------------------
# A focused lens camera
# --------------------------------------------------------------------------------------------

#: The RGB variants' stand-in wavelengths (nm) for the R, G, B channels
#: (lenssim.optics.diffraction.RGB_WAVELENGTHS_NM; docs/physics.md).
SPECTRAL_TABLE_NM = (360.0, 830.0, 2.0)


@dataclass(frozen=True)
class LensCamera:
    """A prescription set up as a camera: stop scaled, focused, with its first-order data.

    Attributes
    ----------
    prescription : LensPrescription
        The lens with its stop scaled to the f-number asked for.
    surfaces : tuple of TraceSurface
        The tracer's surfaces (lens frame, first vertex at z = 0).
    reference_wavelength_nm : float
    indices : tuple of float
        Index after each surface at the reference wavelength.
    first_order : FirstOrder
        At the reference wavelength.
    sensor_distance_mm : float
        Last vertex to sensor.
    focus_distance_m : float or None
        The object distance (from the entrance pupil) in paraxial focus; None when the sensor
        distance was set directly.
    working_f_number : float
        1/(2 n′ |u′|) of the paraxial marginal ray from the axial object at the focus distance
        (from infinity when the sensor was placed directly).
    pinhole_distance_mm : float
        Image height on the sensor per unit object slope of the chief ray (the equivalent
        pinhole's distance, which sets K and the paraxial field of view).
    coating_losses : bool
        The camera weighs each ray by every surface's Fresnel transmittance
        (:func:`fresnel_transmittance`; ``lens.coating_losses``).
    """

    prescription: object
    surfaces: tuple[TraceSurface, ...]
    reference_wavelength_nm: float
    indices: tuple[float, ...]
    first_order: FirstOrder
    sensor_distance_mm: float
    focus_distance_m: float | None
    working_f_number: float
    pinhole_distance_mm: float
    coating_losses: bool = False

    @property
    def sensor_z_mm(self) -> float:
        """The film plane's z in the lens frame."""
        return self.surfaces[-1].z_mm + self.sensor_distance_mm

    @property
    def entrance_pupil_z_mm(self) -> float:
        """The entrance pupil's z in the lens frame: the camera centre."""
        return self.first_order.entrance_pupil_position_mm

    def axial_transmittance(self, wavelength_nm: float | None = None) -> float:
        """Fresnel transmittance of the on-axis ray through every surface (uncoated lens).

        The ray along the axis meets each surface at normal incidence, so it is
        ∏ᵢ (1 − ((nᵢ₋₁ − nᵢ)/(nᵢ₋₁ + nᵢ))²) over the surfaces (:func:`fresnel_transmittance`
        at cos θ = 1), at the reference wavelength by default.
        """
        idx = self.indices if wavelength_nm is None else self.indices_at(wavelength_nm)
        out = 1.0
        for mu in surface_ratios(idx):
            out *= float(fresnel_transmittance(1.0, 1.0, mu))
        return out

    def indices_at(self, wavelength_nm: float) -> tuple[float, ...]:
        """Index after each surface at one wavelength (Python floats)."""
        return tuple(float(n) for n in self.prescription.indices(float(wavelength_nm)))

    def field_of_view_deg(self, width_mm: float, height_mm: float) -> tuple[float, float]:
        """Paraxial full field of view across the sensor's width and height (degrees)."""
        v = abs(self.pinhole_distance_mm)
        return (
            math.degrees(2.0 * math.atan(0.5 * width_mm / v)),
            math.degrees(2.0 * math.atan(0.5 * height_mm / v)),
        )

    def record(self, width_mm: float, height_mm: float) -> dict:
        """The ``lens`` record of ``lenssim info`` and meta.json (docs/outputs.md)."""
        fo = self.first_order
        p = self.prescription
        return {
            "name": getattr(p, "name", ""),
            "source": getattr(p, "source", ""),
            "reference_wavelength_nm": self.reference_wavelength_nm,
            "efl_mm": fo.efl_mm,
            "bfl_mm": fo.bfl_mm,
            "sensor_distance_mm": self.sensor_distance_mm,
            "focus_distance_m": None
            if self.focus_distance_m is None or math.isinf(self.focus_distance_m)
            else self.focus_distance_m,
            "entrance_pupil": {
                "position_mm": fo.entrance_pupil_position_mm,
                "diameter_mm": fo.entrance_pupil_diameter_mm,
            },
            "exit_pupil": {
                "position_mm": fo.exit_pupil_position_mm,
                "diameter_mm": fo.exit_pupil_diameter_mm,
            },
            "f_number": fo.f_number,
            "working_f_number": self.working_f_number,
            "field_of_view_deg": list(self.field_of_view_deg(width_mm, height_mm)),
            "total_track_mm": fo.total_track_mm,
            "coating_losses": self.coating_losses,
            "axial_transmittance": self.axial_transmittance() if self.coating_losses else 1.0,
            "surfaces": p.describe(self.reference_wavelength_nm),
        }

    def plugin_data(self, rgb_wavelengths_nm) -> dict:
        """What the camera plugin needs, as plain Python numbers (JSON-serialisable)."""
        lo, hi, step = SPECTRAL_TABLE_NM
        grid = np.arange(lo, hi + 0.5 * step, step)
        table = np.asarray(self.prescription.indices(grid), dtype=float)  # (surfaces, wavelengths)
        return {
            "surfaces": [
                {
                    "z_mm": s.z_mm,
                    "curvature_per_mm": s.curvature_per_mm,
                    "conic": s.conic,
                    "aspheric": list(s.aspheric),
                    "semi_diameter_mm": s.semi_diameter_mm,
                    "stop": s.stop,
                }
                for s in self.surfaces
            ],
            "sensor_z_mm": self.sensor_z_mm,
            "entrance_pupil_z_mm": self.entrance_pupil_z_mm,
            "rgb_indices": [list(self.indices_at(w)) for w in rgb_wavelengths_nm],
            "spectral_grid_nm": [lo, hi, step],
            "spectral_indices": table.tolist(),
            "coating_losses": self.coating_losses,
        }


def lens_camera(
    prescription,
    f_number: float | None = None,
    focus_distance_m: float | None = None,
    sensor_distance_mm: float | None = None,
    reference_wavelength_nm: float = WAVELENGTH_D_NM,
    coating_losses: bool = False,
) -> LensCamera:
    """Scale the stop, focus, and compute the first-order data of a lens camera.

    Parameters
    ----------
    prescription : LensPrescription
    f_number : float, optional
        Paraxial f-number EFL/D_EP at the reference wavelength; the stop's semi-diameter is scaled
        to give it (default: the prescription's stop).
    focus_distance_m : float, optional
        Object distance from the entrance pupil brought to paraxial focus (``inf`` allowed);
        default infinity unless ``sensor_distance_mm`` is given.
    sensor_distance_mm : float, optional
        Last vertex to sensor, set directly.
    reference_wavelength_nm : float
        Wavelength of the first-order data (d line).
    coating_losses : bool
        Fresnel transmission losses at every surface in the camera (``lens.coating_losses``).
    """
    from lenssim.units import MM_PER_M

    wl = float(reference_wavelength_nm)
    idx = tuple(float(n) for n in prescription.indices(wl))
    s_i = int(prescription.stop_index())
    surfaces = trace_surfaces(prescription.surfaces, stop_index=s_i)
    if f_number is not None:
        sd = stop_semi_diameter_for_f_number(surfaces, idx, float(f_number))
        prescription = prescription.scaled_stop(sd)
        surfaces = trace_surfaces(prescription.surfaces, stop_index=s_i)
    fo = first_order(surfaces, idx)
    if sensor_distance_mm is not None:
        v = float(sensor_distance_mm)
        s_mm = math.inf
        focus_m = None
    else:
        focus_m = math.inf if focus_distance_m is None else float(focus_distance_m)
        s_mm = focus_m * MM_PER_M
        v = image_distance_mm(surfaces, idx, s_mm)
    # Working f-number: the marginal ray from the axial object point through the pupil's edge.
    r_ep = 0.5 * fo.entrance_pupil_diameter_mm
    if math.isinf(s_mm):
        _, us = paraxial_trace(surfaces, idx, r_ep, 0.0)
    else:
        u0 = r_ep / s_mm
        _, us = paraxial_trace(surfaces, idx, (s_mm - fo.entrance_pupil_position_mm) * u0, u0)
    n_img = idx[-1]
    working = 1.0 / (2.0 * n_img * abs(us[-1]))
    return LensCamera(
        prescription=prescription,
        surfaces=surfaces,
        reference_wavelength_nm=wl,
        indices=idx,
        first_order=fo,
        sensor_distance_mm=v,
        focus_distance_m=focus_m,
        working_f_number=working,
        pinhole_distance_mm=chief_ray_image_height_per_slope_mm(surfaces, idx, v),
        coating_losses=bool(coating_losses),
    )


def film_irradiance_factor(
    surfaces, indices, sensor_z_mm: float, film_radius_mm: float, grid: int = 256
) -> float:
    """E/L at a film point: ∫ cos⁴θ / d² dA over the rear-plane points whose rays pass the lens.

    Parameters
    ----------
    surfaces : sequence of TraceSurface
    indices : sequence of float
    sensor_z_mm : float
        The film plane's z (lens frame).
    film_radius_mm : float
        The film point (r, 0).
    grid : int
        Quadrature points per side over 1.5× the rear element's square.

    Returns
    -------
    float
        The projected solid angle (sr) of the exit pupil seen from the film point, vignetting by
        every clear aperture included: a scene of uniform radiance L gives E = L times this.

    Notes
    -----
    The measurement equation of the camera (``docs/physics.md``, Radiometry): dω cos θ =
    cos⁴θ dA / d², d the film-to-rear-plane distance, integrated by the midpoint rule over the
    points whose real rays reach the object side. On axis, for a small aperture, it tends to
    π sin²θ′ of the image-space marginal ray.
    """
    rear = surfaces[-1]
    half = 1.5 * rear.semi_diameter_mm
    g = (np.arange(grid) + 0.5) / grid * 2.0 * half - half
    gx, gy = np.meshgrid(g, g, indexing="xy")
    gx, gy = gx.ravel(), gy.ravel()
    d = rear.z_mm - sensor_z_mm
    vx, vy = gx - film_radius_mm, gy
    length = np.sqrt(vx * vx + vy * vy + d * d)
    *_, alive = trace_real(
        NUMPY_OPS,
        surfaces,
        indices,
        np.full_like(gx, film_radius_mm),
        np.zeros_like(gx),
        np.full_like(gx, sensor_z_mm),
        vx / length,
        vy / length,
        d / length,
        np.ones(gx.shape, dtype=bool),
        reverse=True,
    )
    cos4 = (d / length) ** 4
    cell = (2.0 * half / grid) ** 2
    return float(np.sum(np.where(alive, cos4, 0.0)) * cell / (d * d))


def paraxial_blur_diameter_mm(cam: LensCamera, object_distance_mm) -> np.ndarray:
    """Paraxial blur-disc diameter on the sensor of an axial point at a distance from the pupil.

    Notes
    -----
    The marginal ray from the point (distance S from the entrance pupil) through the pupil's edge,
    y₁ = (S − z_EP)·u₀ with u₀ = r_EP/S, traced paraxially; the blur diameter is twice its height
    on the sensor, 2|y_k + v·u_k|. It is zero at the focus distance and, for a thin lens with its
    stop at the lens, equals the thin-lens circle of confusion A·v·|1/S₁ − 1/S₂|
    (``docs/physics.md``, Thin lens). Aberrations are not included (the render has them).

    """
    fo = cam.first_order
    r_ep = 0.5 * fo.entrance_pupil_diameter_mm
    s = np.atleast_1d(np.asarray(object_distance_mm, dtype=float))
    out = np.empty_like(s)
    for i, dist in enumerate(s):
        u0 = r_ep / dist
        ys, us = paraxial_trace(cam.surfaces, cam.indices, (dist - fo.entrance_pupil_position_mm) * u0, u0)
        out[i] = 2.0 * abs(ys[-1] + cam.sensor_distance_mm * us[-1])
    return out.reshape(np.shape(object_distance_mm))


#: Rays per side of the square grid over the paraxial entrance pupil that :func:`axial_beam`
#: traces (those inside the pupil's circle: 812 of 33² = 1089).
AXIAL_BEAM_GRID = 33


@dataclass(frozen=True)
class AxialBeam:
    """The real on-axis beam of a lens camera (:func:`axial_beam`).

    Attributes
    ----------
    rays : int
        Rays traced (a square grid inside the paraxial entrance pupil).
    passing : int
        Those that pass every clear aperture and reach the sensor plane at a finite point.
    lost : tuple of int
        Rays lost at each surface (not intersecting it, outside its clear aperture, totally
        internally reflected, or not finite).
    paraxial_fraction : float
        The share of the entrance pupil's area that the paraxial marginal ray says passes every
        clear aperture: min(1, minᵢ sdᵢ/|yᵢ|)², yᵢ its height at surface i (a lens opened beyond
        its design, f_number below what its elements pass, loses the rest by design).
    """

    rays: int
    passing: int
    lost: tuple[int, ...]
    paraxial_fraction: float = 1.0

    @property
    def relative(self) -> float:
        """fraction / paraxial_fraction: the real beam against the paraxial one."""
        return self.fraction / self.paraxial_fraction if self.paraxial_fraction > 0.0 else 0.0

    @property
    def fraction(self) -> float:
        """passing / rays."""
        return self.passing / self.rays if self.rays else 0.0

    @property
    def worst_surface(self) -> int:
        """The surface that loses the most rays."""
        return int(np.argmax(self.lost))


def axial_beam(cam: LensCamera, grid: int = AXIAL_BEAM_GRID) -> AxialBeam:
    """Trace the real rays from the axial object point at the focus distance (a parallel beam
    from infinity) through a square grid inside the paraxial entrance pupil, at the reference
    wavelength, counting where they are lost.

    A designed lens passes (nearly) all of them (the stop, scaled to the f-number by the paraxial
    marginal ray, is what bounds the axial beam); a surface that the paraxial trace cannot see (a
    huge aspheric term acts only beyond the axis) loses them, and the image is black or nearly so.
    """
    fo = cam.first_order
    r_ep = 0.5 * fo.entrance_pupil_diameter_mm
    g = ((np.arange(grid) + 0.5) / grid * 2.0 - 1.0) * r_ep
    gx, gy = (a.ravel() for a in np.meshgrid(g, g, indexing="xy"))
    inside = gx * gx + gy * gy <= r_ep * r_ep
    gx, gy = gx[inside], gy[inside]
    z_ep = fo.entrance_pupil_position_mm
    focus = cam.focus_distance_m
    if focus is None or math.isinf(focus):
        dx, dy, dz = np.zeros_like(gx), np.zeros_like(gx), np.ones_like(gx)
    else:
        from lenssim.units import MM_PER_M

        s_mm = float(focus) * MM_PER_M  # the source sits s_mm in front of the entrance pupil
        norm = np.sqrt(gx * gx + gy * gy + s_mm * s_mm)
        dx, dy, dz = gx / norm, gy / norm, s_mm / norm
    px, py, pz = gx, gy, np.full_like(gx, z_ep)  # straight in air up to the first surface
    u0 = 0.0 if focus is None or math.isinf(focus) else r_ep / s_mm
    ys, _ = paraxial_trace(cam.surfaces, cam.indices, r_ep - z_ep * u0, u0)
    scale = min([1.0] + [s.semi_diameter_mm / abs(y) for s, y in zip(cam.surfaces, ys, strict=True) if y])
    ratios = surface_ratios(cam.indices)
    alive = np.ones(gx.shape, dtype=bool)
    lost = []
    with np.errstate(all="ignore"):
        for i, surf in enumerate(cam.surfaces):
            px, py, pz, dx, dy, dz, now = real_surface_step(
                NUMPY_OPS, px, py, pz, dx, dy, dz, alive, surf, ratios[i], 1.0
            )
            now = np.asarray(now, dtype=bool) & np.isfinite(px) & np.isfinite(py) & np.isfinite(dz)
            now &= np.isfinite(dx) & np.isfinite(dy)
            lost.append(int(np.count_nonzero(alive & ~now)))
            alive = now
        t = (cam.sensor_z_mm - pz) / dz
        x, y = px + t * dx, py + t * dy
        alive &= (dz > 0.0) & np.isfinite(x) & np.isfinite(y)
    return AxialBeam(
        rays=int(gx.size), passing=int(np.count_nonzero(alive)), lost=tuple(lost), paraxial_fraction=scale**2
    )


def spot_diagram_mm(cam: LensCamera, source_mm, indices=None, grid: int = 201, margin: float = 1.5):
    """Where the rays from a point source land on the sensor: an exact spot diagram.

    Parameters
    ----------
    cam : LensCamera
    source_mm : sequence of 3 float
        The point source in the lens frame (mm; far in front: z ≪ 0).
    indices : sequence of float, optional
        Index after each surface (default: at the reference wavelength).
    grid : int
        Rays per side of a square grid on the entrance-pupil plane, ``margin`` × the paraxial
        pupil's radius (oblique beams pass beside the paraxial pupil: pupil aberration).

    Returns
    -------
    x, y : ndarray
        Sensor-plane intersections (lens frame, mm) of the rays that pass every clear aperture;
        each carries the same power (a distant source fills the pupil plane uniformly).
    """
    idx = cam.indices if indices is None else indices
    fo = cam.first_order
    half = margin * 0.5 * fo.entrance_pupil_diameter_mm
    g = (np.arange(grid) + 0.5) / grid * 2.0 * half - half
    gx, gy = (a.ravel() for a in np.meshgrid(g, g, indexing="xy"))
    sx, sy, sz = (float(v) for v in source_mm)
    vx, vy, vz = gx - sx, gy - sy, np.full_like(gx, fo.entrance_pupil_position_mm - sz)
    norm = np.sqrt(vx * vx + vy * vy + vz * vz)
    # Start the rays on a plane just before the first vertex (exact: they are straight in air).
    z0 = (
        min(cam.surfaces[0].z_mm, fo.entrance_pupil_position_mm)
        - 1.0
        - max(s.semi_diameter_mm for s in cam.surfaces)
    )
    t = (z0 - sz) / (vz / norm)
    px, py = sx + t * vx / norm, sy + t * vy / norm
    x, y, z, dx, dy, dz, alive = trace_real(
        NUMPY_OPS,
        cam.surfaces,
        idx,
        px,
        py,
        np.full_like(gx, z0),
        vx / norm,
        vy / norm,
        vz / norm,
        np.ones(gx.shape, dtype=bool),
    )
    t = (cam.sensor_z_mm - z) / dz
    return (x + t * dx)[alive], (y + t * dy)[alive]
