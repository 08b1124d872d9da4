"""The sequential tracer (lenssim/optics/lens_trace.py): single real rays against rayoptics.

docs/physics.md, "Real lens systems": single real rays from lenssim's real-ray step (the same
function the camera plugin runs on drjit arrays) compared with rayoptics' real-ray trace for every
shipped lens and an even asphere; the aspheric Newton step, total internal reflection, clear
apertures, exit-pupil bounds, focusing and the glass table. The first-order data (every shipped
lens and rayoptics' own ``US00583336-2-scaled.zmx``) and the third-order spherical aberration
against rayoptics are defined once, in ``lenssim/validation/registry/lens_system.py``
(``lens_system.first-order[...]``, ``lens_system.seidel[...]``), and asserted by
tests/physics/test_lens_system.py.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from lenssim.optics import lens_trace as lt
from lenssim.optics.prescription import load_lens
from lenssim.validation.oracles.rayoptics_oracle import build_model
from lenssim.validation.registry.lens_system import SHIPPED_LENSES

pytest.importorskip("rayoptics")

SHIPPED = SHIPPED_LENSES  # every file in lenssim/lenses/

#: Real rays: 1e-6 mm on every surface (the issue's bound). Both solve the same intersections in
#: float64 (≈1e-14 mm of round-off at a lens's scale).
REAL_RAY_MM = 1e-6


def _unclipped(cam: lt.LensCamera) -> tuple[lt.TraceSurface, ...]:
    """The surfaces without clear apertures (the oracle's trace does not enforce them)."""
    return tuple(
        lt.TraceSurface(s.z_mm, s.curvature_per_mm, s.conic, s.aspheric, math.inf, s.stop)
        for s in cam.surfaces
    )


def _rays(cam: lt.LensCamera, rng: np.random.Generator, count: int):
    """Rays from 20 mm in front of the first vertex through the entrance pupil, up to ±10°."""
    fo = cam.first_order
    r_ep = 0.5 * fo.entrance_pupil_diameter_mm
    for _ in range(count):
        rho, phi = r_ep * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
        tx, ty = np.tan(np.radians(rng.uniform(-10.0, 10.0, 2)))
        z0 = -20.0
        target = np.array([rho * math.cos(phi), rho * math.sin(phi), fo.entrance_pupil_position_mm])
        d = np.array([tx, ty, 1.0])
        d /= np.linalg.norm(d)
        p = target - d * (target[2] - z0) / d[2]
        yield p, d


def _aspheric_singlet():
    """An even-asphere singlet (conic and A4…A8 on the front face), none of the shipped lenses has one."""
    from lenssim.optics.glass import material
    from lenssim.optics.prescription import LensPrescription, Surface

    return LensPrescription(
        surfaces=(
            Surface(
                30.0, 6.0, 12.0, material("N-BK7"), conic=-0.6, aspheric=(-2e-6, 1e-9, -3e-12), stop=True
            ),
            Surface(-120.0, 0.0, 12.0),
        ),
        name="asphere",
        source="test",
    )


@pytest.mark.parametrize("name", [*SHIPPED, "asphere"])
def test_real_rays_match_rayoptics_on_every_surface(name):
    """Every intersection point of 12 real rays within 1e-6 mm of rayoptics' real-ray trace."""
    lens = _aspheric_singlet() if name == "asphere" else load_lens(name)
    cam = lt.lens_camera(lens)
    oracle = build_model(lens)
    surfaces = _unclipped(cam)
    rng = np.random.default_rng(7)
    worst, traced = 0.0, 0
    for p, d in _rays(cam, rng, 12):
        ref = oracle.trace_real_ray(p, d)
        rec: list = []
        *_, alive = lt.trace_real(
            lt.NUMPY_OPS,
            surfaces,
            cam.indices,
            *([np.array([v]) for v in (*p, *d)]),
            np.array([True]),
            record=rec,
        )
        if ref is None or not alive[0]:
            assert ref is None and not alive[0], "one tracer lost a ray the other kept"
            continue
        mine = np.array([[x[0], y[0], z[0]] for x, y, z in rec])
        worst = max(worst, float(np.abs(mine - ref["points_mm"]).max()))
        traced += 1
    print(f"{name}: {traced} rays, largest difference {worst:.2e} mm")
    assert traced >= 6
    assert worst < REAL_RAY_MM


def test_even_asphere_newton_reaches_the_surface():
    """The Newton iteration ends on the asphere: |z − sag(ρ)| < 1e-9 mm after the fixed count."""
    s = lt.TraceSurface(0.0, 1 / 30.0, conic=-0.8, aspheric=(2e-5, -3e-8, 1e-11), semi_diameter_mm=15.0)
    rng = np.random.default_rng(3)
    n = 200
    px, py = rng.uniform(-10, 10, n), rng.uniform(-10, 10, n)
    dx, dy = rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n)
    dz = np.sqrt(1 - dx * dx - dy * dy)
    x, y, z, *_ = lt.real_surface_step(
        lt.NUMPY_OPS, px, py, np.full(n, -5.0), dx, dy, dz, np.ones(n, bool), s, 1.0, 1.5
    )
    rho = x * x + y * y
    c, k = s.curvature_per_mm, s.conic
    sag = c * rho / (1 + np.sqrt(1 - (1 + k) * c * c * rho))
    sag += sum(a * rho ** (j + 2) for j, a in enumerate(s.aspheric))
    residual = float(np.abs(z - sag).max())
    print(f"largest |z − sag| = {residual:.1e} mm")
    assert residual < 1e-9


def test_total_internal_reflection_and_clear_apertures_kill_rays():
    """κ < 0 at a glass–air surface (θ beyond asin(1/n)) and a hit outside the semi-diameter."""
    flat = lt.TraceSurface(0.0, 0.0, semi_diameter_mm=5.0)
    angle = np.radians([30.0, 45.0])  # critical angle for n = 1.5: 41.8°
    dx, dz = np.sin(angle), np.cos(angle)
    *_, alive = lt.real_surface_step(
        lt.NUMPY_OPS,
        np.zeros(2),
        np.zeros(2),
        np.full(2, -1.0),
        dx,
        np.zeros(2),
        dz,
        np.ones(2, bool),
        flat,
        1.5,
        1.0,
    )
    assert alive.tolist() == [True, False]
    *_, alive = lt.real_surface_step(
        lt.NUMPY_OPS,
        np.array([4.9, 5.1]),
        np.zeros(2),
        np.full(2, -1.0),
        np.zeros(2),
        np.zeros(2),
        np.ones(2),
        np.ones(2, bool),
        flat,
        1.0,
        1.5,
    )
    assert alive.tolist() == [True, False]


@pytest.mark.parametrize("name", ["double_gauss_50mm", "wide_angle_22mm"])
def test_exit_pupil_bounds_contain_every_ray_that_passes(name):
    """Rays from film points to anywhere on the rear plane that pass the lens land inside the
    bound of their film radius (rotated to their azimuth): sampling only the bound loses nothing."""
    cam = lt.lens_camera(load_lens(name))
    r_max = 21.6
    bounds = lt.exit_pupil_bounds(cam.surfaces, [cam.indices], cam.sensor_z_mm, r_max)
    rng = np.random.default_rng(5)
    n = 200000
    r = rng.uniform(0, r_max, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    fx, fy = r * np.cos(phi), r * np.sin(phi)
    half = 1.6 * cam.surfaces[-1].semi_diameter_mm
    tx, ty = rng.uniform(-half, half, n), rng.uniform(-half, half, n)
    wz = cam.surfaces[-1].z_mm - cam.sensor_z_mm
    wx, wy = tx - fx, ty - fy
    norm = np.sqrt(wx * wx + wy * wy + wz * wz)
    *_, alive = lt.trace_real(
        lt.NUMPY_OPS,
        cam.surfaces,
        cam.indices,
        fx,
        fy,
        np.full(n, cam.sensor_z_mm),
        wx / norm,
        wy / norm,
        wz / norm,
        np.ones(n, bool),
        reverse=True,
    )
    # Into the frame of the film point (r, 0).
    bx = np.cos(phi) * tx + np.sin(phi) * ty
    by = -np.sin(phi) * tx + np.cos(phi) * ty
    i = np.minimum((r / r_max * len(bounds)).astype(int), len(bounds) - 1)
    b = bounds[i]
    inside = (bx >= b[:, 0]) & (bx <= b[:, 1]) & (by >= b[:, 2]) & (by <= b[:, 3])
    print(f"{name}: {alive.sum()} of {n} rays pass; {np.sum(alive & ~inside)} outside their bound")
    assert alive.sum() > 300
    assert not np.any(alive & ~inside)


def test_focusing_puts_the_paraxial_image_on_the_sensor():
    """Gaussian imaging through the whole lens: an axial object at S from the entrance pupil
    images at the solved sensor distance (a paraxial ray from it reaches the axis there)."""
    cam = lt.lens_camera(load_lens("double_gauss_50mm"), focus_distance_m=2.0)
    fo = cam.first_order
    u0 = 1e-3
    y1 = (2000.0 - fo.entrance_pupil_position_mm) * u0
    ys, us = lt.paraxial_trace(cam.surfaces, cam.indices, y1, u0)
    assert abs(ys[-1] + us[-1] * cam.sensor_distance_mm) < 1e-9
    # and the thin-lens estimate, v ≈ f·S/(S − f) measured from the principal plane, is close
    assert cam.sensor_distance_mm > fo.bfl_mm


def test_conic_and_sphere_normals_are_the_surface_gradient():
    """The step's normals without the sag's slope: a sphere's (−cx, −cy, 1 − cz) is a unit vector
    on the surface, a conic's is normalised; both equal the sag-slope normal (−2x·sag′, −2y·sag′,
    1)/|·| that an asphere uses (checked through the refracted direction, to float64 rounding)."""
    rng = np.random.default_rng(4)
    n = 500
    px, py = rng.uniform(-8, 8, n), rng.uniform(-8, 8, n)
    dx, dy = rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n)
    dz = np.sqrt(1 - dx * dx - dy * dy)
    start = (px, py, np.full(n, -5.0), dx, dy, dz, np.ones(n, bool))
    for k in (0.0, -0.6, 1.5):
        s = lt.TraceSurface(0.0, 1 / 25.0, conic=k, semi_diameter_mm=12.0)
        # The same surface as an "asphere" with a zero A4 takes the Newton + sag-slope path.
        a = lt.TraceSurface(0.0, 1 / 25.0, conic=k, aspheric=(0.0,), semi_diameter_mm=12.0)
        x1, y1, z1, ex, ey, ez, alive = lt.real_surface_step(lt.NUMPY_OPS, *start, s, 1.0, 1.6)
        x2, y2, z2, fx, fy, fz, alive2 = lt.real_surface_step(lt.NUMPY_OPS, *start, a, 1.0, 1.6)
        assert np.array_equal(alive, alive2) and alive.sum() > 100
        err = max(float(np.abs(u - v)[alive].max()) for u, v in ((ex, fx), (ey, fy), (ez, fz)))
        print(f"k = {k}: largest direction difference {err:.1e}")
        assert err < 1e-12
        assert np.allclose(ex * ex + ey * ey + ez * ez, 1.0, rtol=1e-13, atol=0)


def test_fresnel_product_does_not_change_the_rays():
    """``fresnel=True`` only adds the transmittance: the traced rays are the same."""
    cam = lt.lens_camera(load_lens("double_gauss_50mm"))
    rng = np.random.default_rng(2)
    n = 300
    px, py = rng.uniform(-10, 10, n), rng.uniform(-10, 10, n)
    args = (px, py, np.full(n, -20.0), np.zeros(n), np.zeros(n), np.ones(n), np.ones(n, bool))
    plain = lt.trace_real(lt.NUMPY_OPS, cam.surfaces, cam.indices, *args)
    *rays, trans = lt.trace_real(lt.NUMPY_OPS, cam.surfaces, cam.indices, *args, fresnel=True)
    for u, v in zip(plain, rays, strict=True):
        assert np.array_equal(u, v)
    alive = plain[-1]
    assert alive.sum() > 50 and np.all((trans[alive] > 0.5) & (trans[alive] < 1.0))


# ---- the glass table the camera's indices come from (lenssim/optics/glass.py) ----------------


def test_glass_table_indices_equal_opticalglass_for_the_shipped_lenses():
    """Every catalogue glass of the shipped lenses: the glass table's index (formula and
    coefficients read from opticalglass once) equals opticalglass's own ``calc_rindex`` from
    360 to 830 nm, to float64 rounding."""
    from lenssim.optics import glass

    wl = np.linspace(360.0, 830.0, 48)
    worst, count = 0.0, 0
    for name in SHIPPED:
        for s in load_lens(name).surfaces:
            m = s.material
            if not isinstance(m, glass.CatalogGlass):
                continue
            assert isinstance(m.medium, glass._TableMedium), "the render should not hold opticalglass"
            # opticalglass's own medium (its catalogue read here, its pandas warnings silenced)
            ref = np.asarray(glass._catalog(m.catalog).create_glass(m.name, m.catalog).calc_rindex(wl))
            worst = max(worst, float(np.abs(m.index(wl) / ref - 1.0).max()))
            count += 1
    print(f"{count} catalogue glass surfaces; largest relative difference {worst:.1e}")
    assert count >= 10 and worst < 1e-14


def test_loading_a_lens_scene_imports_neither_pandas_nor_opticalglass():
    """The Double Gauss scene's glasses come from the glass table: the loading process never
    imports pandas or opticalglass (their catalogues held ~80 MB until the process ended)."""
    import subprocess

    root = Path(__file__).resolve().parents[2]
    code = (
        "import sys; from lenssim.scene.loader import load_scene; "
        f"g = load_scene({str(root / 'scenes' / 'double_gauss.yaml')!r}).geometry(); "
        "print(g.lens.first_order.efl_mm, 'pandas' in sys.modules, 'opticalglass' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    efl, pandas, og = out.stdout.split()
    print(f"EFL {float(efl):.4f} mm; pandas imported: {pandas}, opticalglass imported: {og}")
    assert (pandas, og) == ("False", "False")
