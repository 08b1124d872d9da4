"""The lens_system camera in every Mitsuba variant: scalar_rgb / scalar_spectral against llvm_ad_*.

lenssim falls back to ``scalar_rgb`` where no usable libLLVM exists (lenssim/rendering/variant.py),
so a lens_system scene must render there too. The plugin's real-ray step is one function for
numpy, drjit arrays and (scalar variants) Python floats (lenssim/optics/lens_trace.py); these
tests check that the scalar camera generates the same rays as the vectorised one and that a
scalar render agrees with an llvm render within Monte Carlo noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

SCENE = {
    "name": "lens_variants",
    "render": {"spp": 16, "seed": 0, "integrator": "path", "max_depth": 3},
    "camera": {
        "model": "lens_system",
        "lens": {"file": "double_gauss_50mm"},
        "focus_distance_m": 2.0,
        "sensor": {"width_mm": 36.0, "resolution": [32, 24]},
        "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
    },
    # An off-centre checkerboard under a uniform sky: a mirrored, shifted or mis-weighted image
    # changes the block means below by far more than the noise.
    "objects": [
        {
            "type": "rectangle",
            "center": [0.25, 0.1, 2.0],
            "size": [1.0, 0.8],
            "normal": [0, 0, -1],
            "reflectance": {"checkerboard": {"squares": [4, 4], "colors": [0.9, 0.05]}},
        }
    ],
    "lights": [{"type": "constant", "radiance": 1.0}],
}

#: Camera rays compared between a scalar and a JIT variant for the same samples.
RAY_SAMPLES = 400
#: The scalar variants compute the ray in Python floats (float64) up to the float32 ray, the JIT
#: variants in float32 throughout: through 11 surfaces (a few tens of float32 operations each,
#: ε = 6e-8, mostly well conditioned) the direction and the weight differ by ~1e-6 relative
#: (measured); 1e-4 leaves two orders of margin and still fails for any wrong term (the smallest
#: lens term, a glass surface's 1 − μ, is 0.3; one pixel of film position is 1e-3 of the frame).
FLOAT32_REL = 1e-4
#: A ray grazing a clear aperture may be alive in one arithmetic and dead in the other: the
#: fraction of rays within ~1e-5 mm of an edge (semi-diameters ≥ 15 mm) is below 1e-4 per surface.
EDGE_MISMATCH = 0.01


def _loaded():
    from lenssim.scene.loader import scene_from_data

    return scene_from_data(SCENE)


def _sensor(variant: str, loaded):
    import mitsuba as mi

    from lenssim.camera import plugin
    from lenssim.scene import to_mitsuba

    mi.set_variant(variant)
    plugin.register()
    return mi.load_dict(to_mitsuba.sensor_dict(loaded.geometry(), loaded, 1))


def _samples(n: int):
    rng = np.random.default_rng(11)
    return rng.uniform(size=(5, n))


def _jit_rays(variant: str, loaded, s):
    import drjit as dr
    import mitsuba as mi

    sensor = _sensor(variant, loaded)
    ray, spec = sensor.sample_ray(
        0.0,
        mi.Float(s[0]),
        mi.Point2f(mi.Float(s[1]), mi.Float(s[2])),
        mi.Point2f(mi.Float(s[3]), mi.Float(s[4])),
    )
    o, d = np.asarray(ray.o, dtype=float), np.asarray(ray.d, dtype=float)
    w = np.asarray(spec, dtype=float).reshape(dr.size_v(mi.Spectrum), -1)
    wl = np.asarray(ray.wavelengths, dtype=float) if mi.is_spectral else None
    return o.reshape(3, -1), d.reshape(3, -1), w, wl


def _scalar_rays(variant: str, loaded, s):
    import mitsuba as mi

    sensor = _sensor(variant, loaded)
    o, d, w, wl = [], [], [], []
    for j in range(s.shape[1]):
        ray, spec = sensor.sample_ray(
            0.0, float(s[0, j]), mi.Point2f(s[1, j], s[2, j]), mi.Point2f(s[3, j], s[4, j])
        )
        o.append(list(ray.o))
        d.append(list(ray.d))
        w.append([float(x) for x in spec])
        if mi.is_spectral:
            wl.append([float(x) for x in ray.wavelengths])
    t = np.asarray
    return t(o).T, t(d).T, t(w).T, t(wl).T if wl else None


@pytest.mark.parametrize("kind", ["rgb", "spectral"])
def test_scalar_variant_generates_the_jit_variants_rays(variant, kind):
    """For the same 400 (wavelength, film, pupil) samples, ``scalar_{kind}`` and ``llvm_ad_{kind}``
    return the same camera rays and weights: float32 agreement (FLOAT32_REL), the same rays
    blocked up to those grazing an aperture edge (EDGE_MISMATCH)."""
    del variant  # the fixture skips where drjit's LLVM backend is unusable
    loaded = _loaded()
    s = _samples(RAY_SAMPLES)
    o_j, d_j, w_j, wl_j = _jit_rays(f"llvm_ad_{kind}", loaded, s)
    o_s, d_s, w_s, wl_s = _scalar_rays(f"scalar_{kind}", loaded, s)
    alive_j, alive_s = w_j.sum(axis=0) > 0, w_s.sum(axis=0) > 0
    both = alive_j & alive_s
    mismatch = float(np.mean(alive_j != alive_s))
    scale_o = np.abs(o_j).max()
    err_o = float(np.abs(o_s - o_j)[:, both].max() / scale_o)
    err_d = float(np.abs(d_s - d_j)[:, both].max())
    err_w = float((np.abs(w_s - w_j).sum(axis=0)[both] / w_j.sum(axis=0)[both]).max())
    print(
        f"{kind}: {both.sum()} of {RAY_SAMPLES} rays alive in both, {mismatch:.3%} differ in "
        f"liveness; largest relative differences: origin {err_o:.1e}, direction {err_d:.1e}, "
        f"weight {err_w:.1e}"
    )
    assert both.sum() > 0.4 * RAY_SAMPLES
    assert mismatch <= EDGE_MISMATCH
    assert max(err_o, err_d, err_w) < FLOAT32_REL
    if kind == "spectral":
        assert np.allclose(wl_s, wl_j, rtol=1e-6)
        # one wavelength per ray: every weight but the first is zero in both variants
        assert not np.any(w_s[1:]) and not np.any(w_j[1:])


#: Blocks of the 32 × 24 image (8 × 6 px each, 48 pixels) whose mean difference is tested.
BLOCK = (8, 6)


def _block_t(diff: np.ndarray) -> np.ndarray:
    """Student's t of each block's mean pixel difference (per channel)."""
    h, w, c = diff.shape
    bw, bh = BLOCK
    blocks = diff.reshape(h // bh, bh, w // bw, bw, c).transpose(0, 2, 1, 3, 4).reshape(-1, bh * bw, c)
    n = blocks.shape[1]
    sd = blocks.std(axis=1, ddof=1)
    return blocks.mean(axis=1) / (sd / math.sqrt(n))


def test_scalar_rgb_render_agrees_with_llvm_within_monte_carlo_noise(variant):
    """A 32 × 24, 16 spp render of the Double Gauss in scalar_rgb against llvm_ad_rgb.

    Monte Carlo argument: every pixel is an independent estimate in each variant (different random
    numbers: the two samplers are seeded differently), so the pixel differences dᵢ = Sᵢ − Aᵢ are
    independent with mean 0 where the two cameras agree, whatever each pixel's variance. A
    block's mean difference over its n = 48 pixels divided by its standard error s_d/√n follows
    Student's t with n − 1 = 47 degrees of freedom (heteroscedastic dᵢ: approximately, by the
    central limit theorem). 16 blocks × 3 channels = 48 tests: the bound is the two-sided t
    quantile at a family-wise false-alarm rate of 1e-3 (Bonferroni: 1e-3/48 per test), |t| < 4.73.
    A mirrored or shifted image, a wrong channel weight (the one-channel-per-ray factor 3) or a
    wrong pupil area moves the block means by tens of standard errors.
    """
    from scipy import stats

    from lenssim.api import render

    loaded = _loaded()
    img_jit = render(loaded, variant=variant).image.astype(np.float64)
    img_scalar = render(loaded, variant="scalar_rgb").image.astype(np.float64)
    t = _block_t(img_scalar - img_jit)
    tests = t.size
    bound = float(stats.t.isf(0.5e-3 / tests, BLOCK[0] * BLOCK[1] - 1))
    ratio = img_scalar.mean(axis=(0, 1)) / img_jit.mean(axis=(0, 1))
    print(
        f"scalar_rgb / llvm_ad_rgb image mean per channel {np.round(ratio, 4).tolist()}; "
        f"largest |t| of {tests} block means {np.abs(t).max():.2f} (bound {bound:.2f})"
    )
    assert np.abs(t).max() < bound


def test_blocked_rays_of_zero_length_leave_the_image_unchanged(variant, monkeypatch):
    """The camera gives a ray the lens blocked (weight 0) no length, so that the integrator traces
    no path for it. The other rays draw the same samples either way (the wavefront's sampler
    advances every lane alike), so the image must be bit-identical to one where blocked rays fly
    as far as any other (and carry their zero weight into the scene)."""
    from lenssim.api import render
    from lenssim.camera import plugin

    loaded = _loaded()
    short = render(loaded, variant=variant).image
    monkeypatch.setattr(plugin, "_BLOCKED_RAY_MAXT", plugin._RAY_MAXT)
    long = render(loaded, variant=variant).image
    print(f"largest difference {np.abs(short - long).max():.1e} (mean {short.mean():.4f})")
    assert np.array_equal(short, long)


@pytest.mark.parametrize("lens", ["double_gauss_50mm", "wide_angle_22mm"])
def test_jit_exit_pupil_table_equals_the_numpy_table(variant, lens):
    """The camera traces its exit-pupil table with drjit in JIT variants (float32, one kernel)
    and with numpy in the scalar ones (float64, the table that
    tests/optics/test_lens_trace.py proves contains every passing ray). The two may differ only
    where a grazing ray flips between passing and not: by one grid cell at a box edge."""
    import mitsuba as mi

    from lenssim.camera import plugin
    from lenssim.optics import lens_trace as lt
    from lenssim.optics.prescription import load_lens

    mi.set_variant(variant)
    cam = lt.lens_camera(load_lens(lens), focus_distance_m=2.0)
    sets = [list(cam.indices_at(w)) for w in (610.0, 540.0, 465.0)]
    r_max = 21.7
    jit = plugin._exit_pupil_bounds(cam.surfaces, sets, cam.sensor_z_mm, r_max, scalar=False)
    ref = lt.exit_pupil_bounds(cam.surfaces, sets, cam.sensor_z_mm, r_max)
    cell = 3.0 * cam.surfaces[-1].semi_diameter_mm / lt.PUPIL_BOUND_GRID
    diff = np.abs(jit - ref)
    print(
        f"{lens}: {np.count_nonzero(diff)} of {diff.size} box edges differ, "
        f"largest {diff.max() / cell:.2f} cells"
    )
    assert np.all(diff <= cell * (1 + 1e-9))
    assert np.count_nonzero(diff) <= 0.02 * diff.size
