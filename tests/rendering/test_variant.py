"""Variant choice and the LLVM fallback; the camera in scalar and spectral variants."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from lenssim.optics import analytic
from lenssim.rendering import variant as variant_mod


def test_auto_falls_back_to_scalar_with_one_line_warning(monkeypatch):
    monkeypatch.setattr(variant_mod, "llvm_backend_works", lambda: False)
    monkeypatch.setattr(variant_mod, "cuda_backend_works", lambda: False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert variant_mod.resolve_variant("auto") == "scalar_rgb"
    assert len(caught) == 1
    msg = str(caught[0].message)
    assert "\n" not in msg and "libllvm19" in msg and "DRJIT_LIBLLVM_PATH" in msg


def test_explicit_llvm_variant_falls_back_too(monkeypatch):
    monkeypatch.setattr(variant_mod, "llvm_backend_works", lambda: False)
    with pytest.warns(RuntimeWarning, match="falling back to scalar_spectral"):
        assert variant_mod.resolve_variant("llvm_ad_spectral") == "scalar_spectral"


def test_unknown_variant_is_rejected():
    with pytest.raises(ValueError, match="unknown Mitsuba variant"):
        variant_mod.resolve_variant("llvm_ad_rgba")


def test_auto_prefers_llvm_when_it_works(variant):
    assert variant_mod.resolve_variant("auto") in ("llvm_ad_rgb", "cuda_ad_rgb")
    assert variant_mod.resolve_variant("spectral") in ("llvm_ad_spectral", "cuda_ad_spectral")


def _uniform(resolution, spp):
    return {
        "render": {"spp": spp, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 0.5, "resolution": resolution},
            "focal_length_mm": 50.0,
            "f_number": 2.0,
            "focus_distance_m": 5.0,
        },
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


@pytest.mark.parametrize("name", ["scalar_rgb", "llvm_ad_spectral"])
def test_camera_gives_on_axis_irradiance_in_other_variants(render_scene, name):
    """E = πL·sin²α on axis (docs/physics.md) in scalar and spectral variants too.

    In a spectral variant the film turns the flat unit spectrum into RGB that is not exactly
    (1, 1, 1) (an equal-energy white seen in sRGB), so L is taken from a radiance-mode render
    of the same scene there. Tolerance 1 %; the 4σ Monte Carlo error of the mean, estimated from
    the render, is checked to be below it (scalar: 8×8 px × 64 spp; spectral: 16×16 × 64)."""
    scene = _uniform([8, 8] if name == "scalar_rgb" else [16, 16], 64)
    res = render_scene(scene, variant_override=name)
    assert res.variant == name
    g = res.geometry
    # Same seed, same sample sequence: the radiance render sees the same wavelengths, so the
    # per-pixel ratio cancels the spectral sampling noise.
    radiance = render_scene(scene, "camera.radiometry=radiance", variant_override=name).image
    expected = analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)
    img = res.image.astype(float) / radiance
    mean, sem = img.mean(), img.std(ddof=1) / np.sqrt(img.size)
    print(f"{name}: E/L = {mean:.5f}, π·sin²α = {expected:.5f}")
    assert 4 * sem < 0.01 * expected
    assert mean == pytest.approx(expected, rel=0.01)
