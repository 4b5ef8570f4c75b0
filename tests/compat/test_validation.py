"""The shared input checks: non-finite values are rejected, huge finite ones (whose sum overflows) are not."""

import warnings

import numpy as np
import pytest

from explauto_bimanual._validation import all_finite, check_array


def test_all_finite_survives_an_overflowing_sum():
    big = np.array([1e308, 1e308, -1e308])  # the sum overflows to inf, every value is finite
    assert all_finite(big)
    np.testing.assert_array_equal(check_array(big, "x"), big)
    assert all_finite(np.zeros(0)) and all_finite(np.eye(3))
    for bad in ([1.0, np.nan], [np.inf, -np.inf], [[0.0], [-np.inf]]):
        with warnings.catch_warnings():
            # +inf and -inf in one vector cancel to NaN in the fast path's scaled sum: numpy may warn on the
            # way to the rejection
            warnings.simplefilter("ignore", RuntimeWarning)
            assert not all_finite(np.array(bad))
            with pytest.raises(ValueError, match="'x' parameter of f must be a finite array"):
                check_array(bad, "x", owner="f")


@pytest.mark.parametrize("n", [1, 2, 6, 12, 33, 64, 65, 1000, 40000])
def test_all_finite_of_vectors_equals_the_elementwise_test(n):
    # 1-D float64 vectors take a scaled-sum shortcut: it must agree with np.isfinite everywhere, and valid
    # vectors, however large, must not raise floating-point warnings
    rng = np.random.default_rng(n)
    for bad in (np.nan, np.inf, -np.inf):
        for pos in sorted({0, n // 2, n - 1} | set(range(min(n, 40)))):
            x = rng.normal(size=n)
            x[pos] = bad
            assert not all_finite(x)
    for scale in (1e-320, 1e-160, 1.0, 1e150, 1e300, 1e308):
        x = np.clip(rng.normal(size=n), -1.7, 1.7) * scale
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert all_finite(x)
            assert all_finite(np.full(n, 1.7976931348623157e308))
            assert all_finite(np.full(n, -1.7976931348623157e308))
    assert not all_finite(np.full(n, np.nan))
