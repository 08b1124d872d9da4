"""Demosaicing a rendered photograph: CPSNR of bilinear, Malvar 2004 and Menon 2007 against the
noise-free full-colour render (issue 4, §3 "Demosaicing").

The checks (the render is the photograph at one texel per pixel, > 34 dB; balancing the mosaic
first gains Malvar and Menon ≥ 0.8 dB and keeps Menon > Malvar + 0.3 dB > bilinear + 3 dB), their
set-up, measured table and the reasons for their margins are defined once, in
``lenssim/validation/registry/demosaic.py``, and run both here and by ``lenssim validate``; these
tests assert that every record passed and print what was measured (``pytest -s``). The last test
checks the chain's order of operations on the same render and stays here.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.pipeline.cfa import mosaic
from lenssim.pipeline.demosaic import demosaic
from lenssim.pipeline.white_balance import apply_gains, apply_gains_mosaic
from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.demosaic import PATTERN, rendered

pytest.importorskip(
    "skimage.data",
    reason="scikit-image (the astronaut photograph) is not installed: pip install scikit-image",
)


def test_the_render_is_the_photograph_at_one_texel_per_pixel(render_scene):
    assert_passed(run_check("demosaic.render-is-the-photograph", render_scene))


def test_balancing_the_mosaic_first_gains_malvar_and_menon_0_8_db_and_keeps_the_order(render_scene):
    assert_passed(run_check("demosaic.cpsnr-order", render_scene))


def test_the_chain_balances_the_mosaic_before_it_demosaics(render_scene):
    # What the CPSNR test scores is what the chain computed: with noise and dark current off, the
    # raw frame above black is K times the CFA-sampled electrons, and camera_rgb is the demosaic
    # of that mosaic with each site multiplied by its channel's gain (a manual reference
    # pipeline), not the balanced demosaic of the unbalanced mosaic.
    res, camera, _, _ = rendered(render_scene)
    raw = res.sensor.raw_dn - camera.sensor.black_level_dn
    expected = camera.sensor.gain * mosaic(res.sensor.electrons, PATTERN)
    np.testing.assert_allclose(raw, expected, rtol=1e-12, atol=1e-9)
    gains = np.asarray(res.sensor.info["white_balance"]["gains"])
    balanced, n_clipped = apply_gains_mosaic(raw, PATTERN, gains)
    assert n_clipped == 0 and res.sensor.info["white_balance"]["highlight_clip"]["sites_clipped"] == 0
    np.testing.assert_allclose(res.sensor.camera_rgb, demosaic(balanced, PATTERN, "menon2007"), rtol=1e-12)
    reversed_order = apply_gains(demosaic(raw, PATTERN, "menon2007"), gains)
    assert not np.allclose(res.sensor.camera_rgb, reversed_order, rtol=1e-6)
    assert res.sensor.info["demosaiced_white_balanced"] is True
    assert res.sensor.info["pipeline_order"] == [
        "black_level",
        "white_balance",
        "demosaic",
        "color_correction",
        "chromatic_adaptation",
        "output_encoding",
    ]
