"""`exploiting`: a block of noise-free queries, each model's mode put back after."""

import numpy as np
import pytest

from explauto_bimanual.sensorimotor_models import AbsoluteMap, exploiting


def _trained(seed):
    f = AbsoluteMap([-1.0] * 3, [1.0] * 3, n_sips=1, sigma_explo_ratio=0.1, random_state=seed)
    rng = np.random.default_rng(seed)
    for m in rng.uniform(-1, 1, (50, 3)):
        f.update(m, m[:2] * 0.5)
    return f


def test_queries_inside_are_the_exploit_answers_and_draw_nothing():
    f, g = _trained(0), _trained(0)
    g.mode = "exploit"
    goal = np.array([0.1, -0.2])
    before = f.model.rng.bit_generator.state
    with exploiting(f):
        assert f.mode == "exploit"
        inside = f.inverse(goal)
    assert f.model.rng.bit_generator.state == before  # no draw from the model's generator
    np.testing.assert_array_equal(inside, g.inverse(goal))
    assert f.mode == "explore"
    explored = f.inverse(goal)  # back in explore mode: the noise is there again
    assert not np.array_equal(explored, inside)


def test_every_mode_is_put_back_also_on_error():
    a, b = _trained(1), _trained(2)
    b.mode = "exploit"
    with pytest.raises(RuntimeError, match="inside"):
        with exploiting(a, b):
            assert (a.mode, b.mode) == ("exploit", "exploit")
            raise RuntimeError("inside")
    assert (a.mode, b.mode) == ("explore", "exploit")
    with exploiting(a, a):  # the same model twice gets its own first mode back
        pass
    assert a.mode == "explore"
