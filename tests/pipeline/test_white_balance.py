"""White balance gains: a neutral reads R = G = B afterwards, and green keeps gain 1."""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.pipeline.white_balance import NoLightError, apply_gains, gains_from_illuminant, gains_gray_world


def test_illuminant_gains_make_the_white_neutral_with_green_unchanged():
    white = np.array([0.31, 0.62, 0.45])
    gains = gains_from_illuminant(white)
    assert gains[1] == 1.0
    np.testing.assert_allclose(apply_gains(white, gains), 0.62)


def test_gray_world_undoes_a_colour_cast_of_a_grey_scene():
    rng = np.random.default_rng(0)
    grey = rng.uniform(0.1, 0.9, size=(32, 32, 1)) * np.ones(3)
    cast = np.array([1.6, 1.0, 0.7])
    gains = gains_gray_world(grey * cast)
    np.testing.assert_allclose(gains, 1.0 / cast)
    np.testing.assert_allclose(apply_gains(grey * cast, gains), grey)


def test_gray_world_ignores_non_finite_pixels():
    img = np.ones((4, 4, 3)) * [0.2, 0.4, 0.8]
    img[0, 0] = np.nan
    np.testing.assert_allclose(gains_gray_world(img), [2.0, 1.0, 0.5])


def test_gains_broadcast_over_any_leading_shape():
    assert apply_gains(np.ones((2, 3, 4, 3)), [1.0, 2.0, 3.0]).shape == (2, 3, 4, 3)


@pytest.mark.parametrize(
    ("gains", "message"),
    [([1.0, 1.0], "three components"), ([1.0, 0.0, 1.0], "positive"), ([1.0, np.inf, 1.0], "finite")],
)
def test_bad_gains_are_rejected(gains, message):
    with pytest.raises(ValueError, match=message):
        apply_gains(np.ones((2, 2, 3)), gains)


def test_a_white_with_a_dead_channel_has_no_gains():
    with pytest.raises(ValueError, match="positive in every channel"):
        gains_from_illuminant([0.5, 1.0, 0.0])
    with pytest.raises(ValueError, match="three channels"):
        gains_gray_world(np.ones((4, 4)))


def test_gray_world_on_a_black_image_names_the_dark_channels_instead_of_dividing_by_zero():
    with pytest.raises(NoLightError, match=r"the image is black \(mean R, G, B ≤ 0\)"):
        gains_gray_world(np.zeros((4, 4, 3)))
    img = np.zeros((4, 4, 3))
    img[..., 1] = 0.5
    with pytest.raises(NoLightError, match=r"mean R, B ≤ 0"):
        gains_gray_world(img)
    assert issubclass(NoLightError, ValueError)
