"""The shared input checks: non-finite values are rejected, huge finite ones (whose sum overflows) are not."""

import numpy as np
import pytest

from explauto_bimanual._validation import all_finite, check_array


def test_all_finite_survives_an_overflowing_sum():
    big = np.array([1e308, 1e308, -1e308])  # the sum overflows to inf, every value is finite
    assert all_finite(big)
    np.testing.assert_array_equal(check_array(big, "x"), big)
    assert all_finite(np.zeros(0)) and all_finite(np.eye(3))
    for bad in ([1.0, np.nan], [np.inf, -np.inf], [[0.0], [-np.inf]]):
        assert not all_finite(np.array(bad))
        with pytest.raises(ValueError, match="'x' parameter of f must be a finite array"):
            check_array(bad, "x", owner="f")
