"""The sensor chain on rendered images: CFA layout, electrons, photon transfer, exposure.

The checks (CFA layout, hand-computed electrons within 0.5 %, doubling the exposure, EMVA 1288
photon transfer with K 2 %, read noise 5 %, saturation 1 %, SNR 3 %, auto exposure) are defined
once, in ``lenssim/validation/registry/sensor.py``, and run both here and by ``lenssim validate``;
these tests assert that every record passed and print what was measured (``pytest -s``). The
seed and RGB-illuminant tests below are not analytic-vs-render comparisons and stay here.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.sensor import CFA_PATTERNS, flat_scene


@pytest.mark.parametrize("pattern", list(CFA_PATTERNS))
def test_pure_primaries_light_only_their_own_sites(render_scene, pattern):
    """Pattern names read the top-left 2×2 block row by row (RGGB: R at (0, 0), B at (1, 1))."""
    assert_passed(run_check(f"sensor.cfa[{pattern}]", render_scene))


def test_flat_field_gives_the_hand_computed_electrons(render_scene):
    """Hand computation: E = πL·sin²α = 0.0473849 W/m², 46 373 photons, 27 824 e⁻ (0.5 %)."""
    assert_passed(run_check("sensor.electrons", render_scene))


def test_doubling_the_exposure_doubles_the_signal(render_scene):
    assert_passed(run_check("sensor.doubling-exposure", render_scene))


def test_photon_transfer_of_rendered_flat_fields(render_scene):
    """EMVA 1288 photon transfer on frame pairs of a rendered flat field, 12 exposures."""
    assert_passed(run_check("sensor.photon-transfer", render_scene))


def test_same_seed_same_raw_other_seed_other_noise(render_scene):
    a = render_scene(flat_scene(1.0, noise=True, exposure_s=0.001))
    b = render_scene(flat_scene(1.0, noise=True, exposure_s=0.001))
    c = render_scene(flat_scene(1.0, noise=True, exposure_s=0.001), "render.seed=4")
    assert np.array_equal(a.sensor.raw_dn, b.sensor.raw_dn)
    assert not np.array_equal(a.sensor.raw_dn, c.sensor.raw_dn)


def test_auto_exposure_of_a_rendered_flat_field_meets_its_rule(render_scene):
    """``exposure_s: auto``: 99th-percentile charge at half the saturation; twice the radiance,
    half the exposure."""
    assert_passed(run_check("sensor.auto-exposure", render_scene))


#: RGB variants: Mitsuba turns a tabulated spectrum into linear sRGB with its own integration,
#: the white balance predicts it with colour-science's (ASTM E308 5 nm weights, then the sRGB
#: matrix). Not noise (noise off, a constant environment renders exactly): the two integrations
#: differ, measured 0.07 % for A and D50, 0.4 % for the peaked FL2; without the illuminant's own
#: white response the white under A read (2.23, 1, 0.28).
RGB_ILLUMINANT_TOL = 0.01


@pytest.mark.parametrize("illuminant", ["A", "D50", "FL2"])
def test_rgb_variant_white_under_an_illuminant_balanced_for_it_is_white(render_scene, illuminant):
    data = flat_scene(
        {"illuminant": illuminant, "scale": 1.0},
        cfa="none",
        exposure_s=0.002,
        spp=4,
        dark_current_e_per_s=0.0,
    )
    data["pipeline"] = {
        "demosaic": "bilinear",
        "white_balance": {"method": "illuminant", "illuminant": illuminant},
    }
    res = render_scene(data)
    srgb = res.sensor.srgb_linear.reshape(-1, 3).mean(0)
    rendered = res.image.reshape(-1, 3).mean(0)
    print(
        f"\n{illuminant}: rendered RGB {np.round(rendered / rendered[1], 4)}, "
        f"output {np.round(srgb / srgb[1], 4)}"
    )
    np.testing.assert_allclose(srgb / srgb[1], 1.0, atol=RGB_ILLUMINANT_TOL)
    assert np.abs(rendered / rendered[1] - 1).max() > 10 * RGB_ILLUMINANT_TOL  # the light is coloured
