"""lenssim.io.png.percentile_linear is numpy's default percentile, bit for bit.

The preview's exposure (``preview_scale``) used ``np.percentile(..., overwrite_input=True)``,
whose first call imports numpy.ma (7-12 ms of a small render, issue 11 §2); percentile_linear
repeats numpy's 'linear' steps (Hyndman & Fan 1996, method 7: v = (n - 1) p / 100, then a linear
interpolation between the order statistics floor(v) and floor(v) + 1). The two must agree to the
last bit, and leave the array holding the same values, on arrays of every size from 1 up, with
ties, zeros of both signs, negative values and constant arrays, at many percentiles.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.io.png import percentile_linear, preview_scale

PERCENTILES = (0, 0.0, 1.0, 12.5, 33.3, 50, 50.0, 66.7, 90.0, 99.0, 99.9, 99.99, 100, 100.0)


def _cases(rng):
    for n in range(1, 70):
        yield rng.random(n)
        yield rng.integers(0, 4, n).astype(np.float64)  # many ties
        yield rng.normal(size=n) * 10.0 ** rng.integers(-30, 30)
    for n in (101, 1000, 3072, 4097, 10_000):
        yield rng.exponential(size=n)
        yield np.round(rng.random(n), 2)
    yield np.zeros(17)
    yield np.array([-0.0, 0.0, -0.0, 1.0])
    yield np.full(9, 3.25)
    yield rng.random((48, 64))  # 2-D, as the mosaic's luminance


def test_percentile_linear_equals_numpy_bit_for_bit():
    rng = np.random.default_rng(20261216)
    compared = 0
    for values in _cases(rng):
        for p in PERCENTILES:
            ours_in, numpy_in = values.copy(), values.copy()
            ours = percentile_linear(ours_in, p)
            expected = float(np.percentile(numpy_in, p, overwrite_input=True))
            assert np.float64(ours).tobytes() == np.float64(expected).tobytes(), (values, p, ours, expected)
            assert np.array_equal(np.sort(ours_in, axis=None), np.sort(values, axis=None))
            compared += 1
    for _ in range(2000):  # random sizes and percentiles
        n = int(rng.integers(1, 500))
        values = rng.random(n) if rng.random() < 0.5 else rng.integers(-3, 3, n).astype(np.float64)
        p = float(rng.random() * 100.0)
        ours = percentile_linear(values.copy(), p)
        expected = float(np.percentile(values.copy(), p, overwrite_input=True))
        assert np.float64(ours).tobytes() == np.float64(expected).tobytes(), (values, p)
        compared += 1
    print(f"{compared} comparisons with np.percentile, all bit-identical")


@pytest.mark.parametrize(
    "values, p",
    [
        (np.arange(10, dtype=np.float32), 99.0),  # another dtype
        (np.arange(10.0), np.float64(99.0)),  # a numpy scalar percentile
        (np.arange(20.0)[::2], 50.0),  # not contiguous
        ([1.0, 2.0, 5.0], 75.0),  # not an array
    ],
)
def test_other_inputs_go_to_numpy_itself(values, p):
    expected = float(np.percentile(np.array(values), p))
    assert percentile_linear(values, p) == expected


def test_preview_scale_is_the_one_over_numpys_percentile():
    rng = np.random.default_rng(7)
    for shape in ((1, 1, 3), (3, 5, 3), (48, 64, 3), (120, 7, 3)):
        image = rng.exponential(size=shape)
        luminance = image @ np.array([0.2126, 0.7152, 0.0722])
        expected = 1.0 / float(np.percentile(luminance, 99.0))
        assert preview_scale(image) == expected
