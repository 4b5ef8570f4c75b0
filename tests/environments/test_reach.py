"""The measured sensory bounds hold what the environments' SIPs reach, and not much more."""

import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorsoEnvironment, MobilePusherEnvironment
from explauto_bimanual.environments.reach import AUTHORS_DS, AUTHORS_X, AUTHORS_Y
from explauto_bimanual.experiments._build import build_environment


def _outcomes(env, n, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        m = rng.uniform(env.conf.m_mins, env.conf.m_maxs)
        if env.mode == "delta":
            m[: len(m) // 2] = env.current_motor_position  # from where the last command left the robot
        out.append(env.update(m, reset=False))
    return np.array(out)


@pytest.mark.parametrize("kw", [dict(), dict(arm="left"), dict(obj="box"), dict(body="long_forearm")])
def test_absolute_outcomes_lie_in_the_measured_bounds_and_span_most_of_them(kw):
    env = BimanualTorsoEnvironment(**kw, random_state=0)
    s = _outcomes(env, 60)
    lo, hi = env.conf.s_mins, env.conf.s_maxs
    assert np.all(s >= lo) and np.all(s <= hi), (s.min(0), lo, s.max(0), hi)
    hands = slice(0, 2 * (1 if kw.get("arm") else 2))
    span = (s.max(0) - s.min(0))[hands] / (hi - lo)[hands]
    assert np.all(span > 0.5), span  # 60 random postures already cover over half of each hand bound
    authors = BimanualTorsoEnvironment(**kw, sensory_bounds="authors")
    # the authors' bounds are much larger: three quarters or more of the area they span per hand is out of reach
    area = np.prod((hi - lo)[:2]) / np.prod((authors.conf.s_maxs - authors.conf.s_mins)[:2])
    assert area < 0.3


@pytest.mark.parametrize("obj", ["none", "box"])
def test_delta_displacements_lie_in_the_measured_bounds(obj):
    env = BimanualTorsoEnvironment(mode="delta", obj=obj, random_state=0)
    s = _outcomes(env, 60)
    n = env.conf.s_ndims // 2
    ds, bound = s[:, n:], env.conf.s_maxs[n:]
    assert np.all(np.abs(ds) <= bound), (np.abs(ds).max(0), bound)
    assert np.all(np.abs(ds[:, :4]).max(0) > 0.3 * bound[:4])  # the hands' bounds are not loose by much
    np.testing.assert_array_equal(env.conf.s_mins[n:], -bound)
    assert np.all(s[:, :n] >= env.conf.s_mins[:n]) and np.all(s[:, :n] <= env.conf.s_maxs[:n])


def test_pusher_outcomes_lie_in_the_measured_bounds():
    env = MobilePusherEnvironment(random_state=0)
    s = _outcomes(env, 60)
    assert np.all(s >= env.conf.s_mins) and np.all(s <= env.conf.s_maxs)
    n = env.conf.s_ndims // 2
    assert np.abs(s[:, n:n + 2]).max() > 0.5 * env.conf.s_maxs[n]  # the pusher's own displacement bound


def test_authors_bounds_and_the_experiments_use_them():
    env = BimanualTorsoEnvironment(mode="delta", obj="box", sensory_bounds="authors")
    n = env.conf.s_ndims // 2
    np.testing.assert_array_equal(env.conf.s_mins[:n], np.tile([AUTHORS_X[0], AUTHORS_Y[0]], n // 2))
    np.testing.assert_array_equal(env.conf.s_maxs[n:], np.full(n, AUTHORS_DS))
    for name, config in (("bimanual_torso", "delta"), ("bimanual_torso", "box"), ("mobile_pusher", "default")):
        built = build_environment(name, config)
        assert built.sensory_bounds == "authors"
        assert built.conf.s_maxs[0] == AUTHORS_X[1]
    with pytest.raises(ValueError, match="sensory_bounds"):
        BimanualTorsoEnvironment(sensory_bounds="tight")
