"""``camera.diffraction``: the rendered irradiance convolved with the aperture's PSF.

A tiny far point imaged through a 0.05 mm pinhole at v = 50 mm: its geometric image is a disc
of diameter d·(z + v)/z ≈ 0.05 mm = 5 px, far inside the Airy pattern whose first dark ring has
radius 1.22·λ·v/d (0.659 mm = 66 px at 540 nm, the green channel). Measured from the
azimuthally averaged green profile around the centroid, its first minimum refined by a parabola;
tolerance 2 % (issue 3; the 5 px disc moves the minimum by ≲ (5/66)²/8 ≈ 0.1 %). Energy: the
image sums before and after the convolution agree within 0.5 % (issue 3; the convolution pads
by reflection, so light is not lost at the border). Each channel uses its own wavelength
(610, 540, 465 nm), so the red ring is wider than the blue one by 610/465.

Pinhole-size sweep: Rayleigh (Phil. Mag. 31, 1891): the best pinhole is d ≈ 1.9·√(vλ), the hole
of about the first Fresnel zone. "Sharpest" is his criterion: the most concentrated image of a
point, peak irradiance / total light. With ``diffraction: fresnel`` (the exact paraxial
near-field PSF of the hole) the concentration is 4·sin²(πN/2)/N in the Fresnel number
N = d²/(4λv), largest at tan(πN/2) = πN: N = 0.742, d = 1.72·√(vλ), 9 % below Rayleigh's.
Tolerance 15 % (issue 3) against Rayleigh, and 3 % against the closed form (5-point sweep,
parabola through the top three). Quick runs keep the ring's settings (its position is set by
the PSF, not by the 64 spp) and sweep only the three sizes 0.8, 0.9, 1.0 × Rayleigh's: the optimum
(0.905 ×) lies between them, so they are the top three the full sweep fits its parabola through
and the quick estimate is the full run's, with the same tolerances; the full sweep's outer
points (0.7, 1.1 ×) add the check that the optimum lies inside a wider sweep.
"""

from __future__ import annotations

import weakref

import numpy as np

from lenssim.optics import analytic
from lenssim.validation.registry import Check, add, compare, say

HOLE_MM, V_MM, PITCH_MM, N = 0.05, 50.0, 0.01, 257
WAVELENGTHS_NM = (610.0, 540.0, 465.0)
TEST = "tests/physics/test_pinhole_diffraction.py"
AREA = "Diffraction"


def point_scene(diffraction: bool) -> dict:
    return {
        "render": {"spp": 64, "seed": 8, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": N * PITCH_MM, "resolution": [N, N]},
            "focal_length_mm": V_MM,
            "aperture_diameter_mm": HOLE_MM,
            "diffraction": diffraction,
        },
        "objects": [{"type": "sphere", "center": [0, 0, 20.0], "radius": 0.004, "emission": 1e5}],
    }


def first_ring_radius_px(img2d):
    v, u = np.indices(img2d.shape)
    cu, cv = (img2d * u).sum() / img2d.sum(), (img2d * v).sum() / img2d.sum()
    r = np.hypot(u - cu, v - cv)
    bins = np.arange(0, 120, 1.0)
    idx = np.digitize(r.ravel(), bins)
    prof = np.array([img2d.ravel()[idx == i].mean() for i in range(1, len(bins))])
    centres = 0.5 * (bins[1:] + bins[:-1])
    i = int(np.argmin(prof[20:100])) + 20  # the first minimum lies far outside the 5 px core
    y0, y1, y2 = prof[i - 1 : i + 2]
    return centres[i] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)


def airy_ring_and_energy(render, quick):
    plain = render(point_scene(False))
    diff = render(point_scene(True))
    energy = diff.image.sum(axis=(0, 1)) / plain.image.sum(axis=(0, 1))
    radii = [first_ring_radius_px(diff.image[..., c].astype(float)) for c in range(3)]
    expected = [
        float(analytic.airy_first_zero_radius_mm(lam, V_MM, HOLE_MM)) / PITCH_MM for lam in WAVELENGTHS_NM
    ]
    say(
        f"first dark ring R, G, B: {np.round(radii, 2)} px vs 1.22 λv/d = {np.round(expected, 2)} px; "
        f"energy ratio {np.round(energy, 5)}"
    )
    records = [
        compare(
            f"first dark ring radius, {'RGB'[c]} ({WAVELENGTHS_NM[c]:g} nm)",
            radii[c],
            analytic=expected[c],
            tolerance=0.02,
            unit="px",
        )
        for c in (1, 0, 2)
    ]
    records += [
        compare(
            f"energy after / before diffraction, {'RGB'[c]}",
            energy[c],
            analytic=1.0,
            tolerance=0.005,
            formula="Σ image before = Σ image after",
        )
        for c in range(3)
    ]
    return records


def sweep_scene(hole_mm: float) -> dict:
    return {
        "render": {"spp": 16, "seed": 2, "integrator": "direct"},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 160 * 0.002, "resolution": [160, 160]},
            "focal_length_mm": V_MM,
            "aperture_diameter_mm": hole_mm,
            "diffraction": "fresnel",
        },
        # far point, its geometric image through the hole's centre < 1 px
        "objects": [{"type": "sphere", "center": [0, 0, 30.0], "radius": 0.001, "emission": 1e6}],
    }


#: Pinhole diameters of the sweep, in units of Rayleigh's 1.9·√(vλ) (quick: the top three).
FRACTIONS = (0.7, 0.8, 0.9, 1.0, 1.1)
QUICK_FRACTIONS = (0.8, 0.9, 1.0)


#: ``render`` callable → {hole_mm: green image}. Keyed weakly by the callable itself, not by its
#: ``id``: an entry goes when its renderer is collected, so a new renderer (another variant)
#: that happens to reuse the address never receives the old one's images.
_SWEEP: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _sweep_image(render, hole_mm: float) -> np.ndarray:
    """The green channel of :func:`sweep_scene` (once per ``render`` callable and diameter: the
    quick sweep's sizes are the full sweep's, so a test running both renders each once). A
    callable that cannot be weakly referenced renders every time."""
    try:
        images = _SWEEP.setdefault(render, {})
    except TypeError:
        images = {}
    if hole_mm not in images:
        images[hole_mm] = render(sweep_scene(hole_mm)).image[..., 1].astype(float)
    return images[hole_mm]


def pinhole_size_sweep(render, quick):
    lam_mm = 540e-6
    d_rayleigh = float(analytic.rayleigh_pinhole_diameter_mm(V_MM, 540.0))
    fractions = np.array(QUICK_FRACTIONS if quick else FRACTIONS)
    conc, totals = [], []
    for f in fractions:
        img = _sweep_image(render, float(f) * d_rayleigh)
        conc.append(img.max() / img.sum())
        totals.append(img.sum())
    conc = np.array(conc)
    i = int(np.argmax(conc))
    inside = 0 < i < len(fractions) - 1
    j = min(max(i, 1), len(fractions) - 2)
    y0, y1, y2 = conc[j - 1 : j + 2]
    step = fractions[1] - fractions[0]
    best = (fractions[j] + 0.5 * step * (y0 - y2) / (y0 - 2 * y1 + y2)) * d_rayleigh
    closed_form = 2 * np.sqrt(0.742 * lam_mm * V_MM)
    ref = int(np.argmin(np.abs(fractions - 1.0)))  # Rayleigh's own diameter
    area_scaling = np.array(totals) / (fractions**2) / (totals[ref] / fractions[ref] ** 2)
    say(
        f"sharpest pinhole {best:.4f} mm = {best / np.sqrt(lam_mm * V_MM):.3f}·√(vλ): "
        f"{100 * (best / d_rayleigh - 1):+.1f} % from Rayleigh's {d_rayleigh:.4f} mm, "
        f"{100 * (best / closed_form - 1):+.1f} % from the closed form; light ∝ d² within "
        f"{100 * np.abs(area_scaling - 1).max():.2f} %"
    )
    return [
        compare(
            "sharpest pinhole vs the closed form 1.72·√(vλ) (N = 0.742)",
            best,
            analytic=closed_form,
            tolerance=0.03,
            unit="mm",
            formula="max 4·sin²(πN/2)/N, N = d²/(4λv)",
        ),
        compare(
            "sharpest pinhole vs Rayleigh's 1.9·√(vλ)",
            best,
            analytic=d_rayleigh,
            tolerance=0.15,
            unit="mm",
            formula="d ≈ 1.9·√(vλ)",
        ),
        compare("the optimum lies inside the sweep", float(inside), tolerance=0.5, kind="above"),
        compare(
            f"total light ∝ d², worst of {len(fractions)}",
            np.abs(area_scaling - 1).max(),
            tolerance=0.01,
            kind="below",
            formula="Σ E ∝ d²",
        ),
    ]


add(
    Check(
        name="diffraction.airy-ring",
        area=AREA,
        quantity="rendered Airy ring (0.05 mm pinhole), R, G, B, and diffraction energy",
        formula="r = 1.22 λv/d",
        source="Airy (1835); Born & Wolf §8.5; analytic.airy_first_zero_radius_mm",
        tolerance="2 % (issue 3; the 5 px geometric core moves the minimum ≲ 0.1 %); energy 0.5 %",
        test=TEST,
        fn=airy_ring_and_energy,
    )
)
add(
    Check(
        name="diffraction.pinhole-size",
        area=AREA,
        quantity="pinhole-size sweep with `diffraction: fresnel`, most concentrated point image",
        formula="Rayleigh d ≈ 1.9·√(vλ); closed form 1.72·√(vλ) (N = 0.742)",
        source="Rayleigh, Phil. Mag. 31 (1891); analytic.rayleigh_pinhole_diameter_mm",
        tolerance="3 % against the closed form, 15 % against Rayleigh (issue 3); light ∝ d² within 1 %",
        test=TEST,
        fn=pinhole_size_sweep,
        quick="the three sizes 0.8–1.0 × Rayleigh's (the top three the full sweep's parabola goes "
        "through: the same estimate and tolerances); the full run sweeps 0.7–1.1 ×",
    )
)
