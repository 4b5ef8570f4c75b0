"""Comparing experiments' learned state (everything ``get_state`` holds but the log)."""

import numpy as np


def model_arrays(xp):
    """The arrays of ``xp.get_state()`` without the log's."""
    arrays, _ = xp.get_state()
    return {k: v for k, v in arrays.items() if not k.startswith("log/")}


def assert_same_models(a_xp, b_xp):
    """The two experiments hold bit-identical models, robots and generators."""
    a, b = model_arrays(a_xp), model_arrays(b_xp)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
