"""``lens.coating_losses``: Fresnel transmission at every surface of a lens_system camera.

docs/physics.md, "Real lens systems". The camera multiplies each ray's weight by the unpolarised
Fresnel transmittance T = 1 − (R_s + R_p)/2 of every surface it crosses, for the ray's own
wavelength's indices (lenssim.optics.lens_trace.fresnel_transmittance). Checked against the
closed form at normal incidence, against Mitsuba's own ``mi.fresnel`` (an independent
implementation) at oblique incidence, and in a render against the traced transmittance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lenssim.optics import lens_trace as lt
from lenssim.optics.analytic import RGB_WAVELENGTHS_NM
from lenssim.optics.prescription import load_lens

SHIPPED = (
    "double_gauss_50mm",
    "cooke_triplet_50mm",
    "wide_angle_22mm",
    "telephoto_250mm",
    "plano_convex_50mm",
    "achromat_100mm",
)
#: float64 rounding of a product of ~20 factors near 1.
FLOAT64_REL = 1e-12


def _normal_incidence_closed_form(indices) -> float:
    """∏ᵢ (1 − ((nᵢ₋₁ − nᵢ)/(nᵢ₋₁ + nᵢ))²), n₋₁ = 1 (air): the normal-incidence Fresnel
    reflectance R = ((n₁ − n₂)/(n₁ + n₂))² (Hecht, *Optics*, 5th ed., eq. 4.67), unpolarised
    and lossless, at every surface the axial ray crosses."""
    out, before = 1.0, 1.0
    for after in indices:
        out *= 1.0 - ((before - after) / (before + after)) ** 2
        before = after
    return out


@pytest.mark.parametrize("name", SHIPPED)
def test_axial_ray_transmittance_is_the_normal_incidence_product(name):
    """The tracer's Fresnel product for the on-axis ray (the code path the camera runs) equals
    the closed form, at each RGB stand-in wavelength and in both directions of travel."""
    cam = lt.lens_camera(load_lens(name), coating_losses=True)
    one = np.ones(1)
    for wl in RGB_WAVELENGTHS_NM:
        idx = cam.indices_at(wl)
        expected = _normal_incidence_closed_form(idx)
        *_, alive, forward = lt.trace_real(
            lt.NUMPY_OPS,
            cam.surfaces,
            idx,
            0 * one,
            0 * one,
            -10 * one,
            0 * one,
            0 * one,
            one,
            one > 0,
            fresnel=True,
        )
        *_, alive_r, backward = lt.trace_real(
            lt.NUMPY_OPS,
            cam.surfaces,
            idx,
            0 * one,
            0 * one,
            cam.sensor_z_mm * one,
            0 * one,
            0 * one,
            -one,
            one > 0,
            reverse=True,
            fresnel=True,
        )
        assert alive[0] and alive_r[0]
        for got in (float(forward[0]), float(backward[0])):
            assert got == pytest.approx(expected, rel=FLOAT64_REL)
    t_ref = cam.axial_transmittance()
    print(f"{name}: axial transmittance {t_ref:.5f} at {cam.reference_wavelength_nm} nm")
    assert t_ref == pytest.approx(_normal_incidence_closed_form(cam.indices), rel=FLOAT64_REL)
    assert cam.record(36.0, 24.0)["coating_losses"] is True
    assert cam.record(36.0, 24.0)["axial_transmittance"] == t_ref


#: Mitsuba's scalar variants compute in float32 (ε = 6e-8): its reflectance carries ~1e-7 of
#: rounding, and near the critical angle its cos θₜ = √(1 − sin²θᵢ/η²) inherits the few-ε absolute
#: error of the radicand as ~ε/cos θₜ (R varies with cos θₜ by O(1)): bound 1e-6 + 1e-6/cos θₜ.
MITSUBA_ABS = 1e-6


def test_fresnel_transmittance_matches_mitsuba_at_oblique_incidence():
    """1 − mi.fresnel(cos θᵢ, η) (Mitsuba 3's unpolarised dielectric Fresnel reflectance,
    ``include/mitsuba/render/fresnel.h``, η = n₂/n₁) against lenssim's T at 0–89° from air into
    glass and from glass into air below the critical angle."""
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    worst = 0.0
    for n1, n2 in ((1.0, 1.5168), (1.0, 1.9), (1.7552, 1.0), (1.5168, 1.0), (1.62, 1.48)):
        mu = n1 / n2
        for theta_deg in np.linspace(0.0, 89.0, 90):
            cos_i = math.cos(math.radians(theta_deg))
            kappa = 1.0 - mu * mu * (1.0 - cos_i * cos_i)
            if kappa <= 0.0:  # total internal reflection: the camera's ray is dead
                continue
            cos_t = math.sqrt(kappa)
            mine = float(lt.fresnel_transmittance(cos_i, cos_t, mu))
            r, *_ = mi.fresnel(cos_i, n2 / n1)
            err = abs(mine - (1.0 - float(r)))
            worst = max(worst, err / (MITSUBA_ABS + MITSUBA_ABS / cos_t))
            # the formula itself: T(θᵢ) for a ray one way equals T(θₜ) the other way (Stokes)
            back = float(lt.fresnel_transmittance(cos_t, cos_i, 1.0 / mu))
            assert back == pytest.approx(mine, rel=1e-12)
    print(f"largest |T − (1 − R_mitsuba)| / bound = {worst:.2f}")
    assert worst < 1.0


#: The on-axis render: a 16 × 16 film 1.2 mm wide at the sensor centre (75 µm pixels), a
#: uniform sky L = 1, the Double Gauss at f/2.
SPP = 64
#: z quantile of the comparison: 4σ (two-sided false alarm 6e-5 per channel).
Z = 4.0


def _traced_pupil_transmittance(cam: lt.LensCamera, wavelength_nm: float, grid: int = 256) -> float:
    """T_eff = ∫ cos⁴θ T dA / ∫ cos⁴θ dA over the rear-plane points whose rays from the film
    centre pass the lens: the irradiance-weighted mean transmittance of the on-axis pixel's beam
    (the measurement equation of lens_trace.film_irradiance_factor with each ray's Fresnel
    product), traced with numpy."""
    rear = cam.surfaces[-1]
    half = 1.5 * rear.semi_diameter_mm
    g = (np.arange(grid) + 0.5) / grid * 2.0 * half - half
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    d = rear.z_mm - cam.sensor_z_mm
    length = np.sqrt(gx * gx + gy * gy + d * d)
    *_, alive, trans = lt.trace_real(
        lt.NUMPY_OPS,
        cam.surfaces,
        cam.indices_at(wavelength_nm),
        0 * gx,
        0 * gx,
        np.full_like(gx, cam.sensor_z_mm),
        gx / length,
        gy / length,
        d / length,
        np.ones(gx.shape, bool),
        reverse=True,
        fresnel=True,
    )
    w = np.where(alive, (d / length) ** 4, 0.0)
    return float(np.sum(w * trans) / np.sum(w))


def test_render_on_axis_irradiance_ratio_is_the_traced_transmittance(variant):
    """E(coated)/E(uncoated) at the film centre, per channel, equals T_eff of the traced beam.

    Both renders use the same seed, so they trace the same rays (the losses only scale
    weights): pixel i's ratio rᵢ = Σ w T / Σ w is the weight-averaged transmittance of its own
    rays, an estimate of T_eff (ratio-estimator bias O(Var T/spp), negligible). The 256 pixels
    are independent, so the mean ratio's standard error is s_r/√256; the test allows Z = 4 of it.
    """
    from lenssim.api import render
    from lenssim.scene.loader import scene_from_data

    def scene(coated: bool) -> dict:
        return {
            "name": "coating",
            "render": {"spp": SPP, "seed": 3, "integrator": "direct"},
            "camera": {
                "model": "lens_system",
                "lens": {"file": "double_gauss_50mm", "coating_losses": coated},
                "sensor": {"width_mm": 1.2, "resolution": [16, 16]},
                "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
            },
            "objects": [],
            "lights": [{"type": "constant", "radiance": 1.0}],
        }

    coated_scene = scene_from_data(scene(True))
    img_c = render(coated_scene, variant=variant).image.astype(np.float64)
    img_u = render(scene_from_data(scene(False)), variant=variant).image.astype(np.float64)
    cam = coated_scene.geometry().lens
    assert cam.coating_losses
    ratio = img_c / img_u  # every pixel has light in every channel at 64 spp
    for k, wl in enumerate(RGB_WAVELENGTHS_NM):
        r = ratio[..., k].ravel()
        mean, se = float(r.mean()), float(r.std(ddof=1) / math.sqrt(r.size))
        t_eff = _traced_pupil_transmittance(cam, wl)
        t_axis = cam.axial_transmittance(wl)
        print(
            f"{wl:g} nm: rendered E ratio {mean:.5f} ± {se:.1e}, traced beam T_eff {t_eff:.5f}, "
            f"axial ray {t_axis:.5f}"
        )
        assert abs(mean - t_eff) < Z * se + 1e-6  # 1e-6: float32 weights
