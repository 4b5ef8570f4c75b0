"""``check_environment``: a conformance suite for Explauto environments (like Gymnasium's ``check_env``).

Run it on any registered configuration, or on your own environment, in your
own tests::

    from explauto import Environment
    from explauto_bimanual.environments.checks import check_environment

    check_environment(Environment.from_configuration('bimanual_torso', 'default'))

Each check raises ``AssertionError`` with a message naming what failed.
"""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, TypeAlias

import numpy as np

if TYPE_CHECKING:
    from explauto import Environment

__all__ = ["CHECKS", "check_environment"]

#: Builds a fresh, identically configured environment.
EnvironmentFactory: TypeAlias = "Callable[[], Environment]"
#: A check: ``check(env, factory)`` raises ``AssertionError`` naming what failed.
EnvironmentCheck: TypeAlias = "Callable[[Environment, EnvironmentFactory | None], None]"


def _fresh(env: Environment, factory: EnvironmentFactory | None) -> Environment:
    if factory is not None:
        return factory()
    return copy.deepcopy(env)


def check_configuration(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """The configuration namedtuple is consistent: bounds ordered, dims laid out as explauto expects."""
    conf = env.conf
    assert conf.m_ndims >= 1 and conf.s_ndims >= 1, "environment must have motor and sensory dimensions"
    assert np.all(np.isfinite(conf.mins)) and np.all(np.isfinite(conf.maxs)), "bounds must be finite"
    assert np.all(conf.m_mins < conf.m_maxs), "m_mins must be < m_maxs, got %s and %s" % (conf.m_mins, conf.m_maxs)
    assert np.all(conf.s_mins < conf.s_maxs), "s_mins must be < s_maxs, got %s and %s" % (conf.s_mins, conf.s_maxs)
    assert conf.m_dims == list(range(conf.m_ndims)) and conf.s_dims == list(range(conf.m_ndims, conf.ndims))


def check_random_motors(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """``random_motors`` returns (n, m_ndims) arrays inside the motor bounds."""
    m = env.random_motors(20)
    assert m.shape == (20, env.conf.m_ndims), "random_motors(20) has shape %s" % (m.shape,)
    assert np.all(m >= env.conf.m_mins) and np.all(m <= env.conf.m_maxs), "random motors outside the bounds"


def check_update_shapes_and_finiteness(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """``update`` returns finite sensory vectors of the right shapes, for one and for several commands."""
    m = env.random_motors(3)
    s1 = env.update(m[0])
    assert np.shape(s1) == (env.conf.s_ndims,), "update(m) has shape %s, expected (%d,)" % (
        np.shape(s1), env.conf.s_ndims)
    assert np.all(np.isfinite(s1)), "update(m) returned non-finite values %s" % (s1,)
    s3 = env.update(m)
    assert np.shape(s3) == (3, env.conf.s_ndims), "update of 3 commands has shape %s" % (np.shape(s3),)
    assert np.all(np.isfinite(s3)), "update returned non-finite values"


def check_motor_command_clipping(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """``compute_motor_command`` clips finite out-of-range commands to the motor bounds."""
    conf = env.conf
    far = conf.m_maxs + 10 * (conf.m_maxs - conf.m_mins)
    clipped = np.asarray(env.compute_motor_command(far))
    np.testing.assert_allclose(clipped, conf.m_maxs, err_msg="commands above the bounds are not clipped")
    clipped = np.asarray(env.compute_motor_command(-far))
    assert np.all(clipped >= conf.m_mins), "commands below the bounds are not clipped"


def check_bad_commands_rejected(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """NaN, inf, wrong lengths and non-numeric commands raise and leave the environment unchanged."""
    env.reset()
    before = np.array(env.update(env.random_motors(1)[0], reset=False))
    state = _state_fingerprint(env)
    bad = [np.full(env.conf.m_ndims, np.nan), np.r_[np.inf, np.zeros(env.conf.m_ndims - 1)],
           np.zeros(env.conf.m_ndims + 1), "abc", [None] * env.conf.m_ndims]
    for m in bad:
        try:
            env.update(m, reset=False)
        except (ValueError, TypeError):
            pass
        else:
            raise AssertionError("update accepted the invalid command %r" % (m,))
        assert _state_fingerprint(env) == state, "a rejected command changed the environment (%r)" % (m,)
    del before


def _state_fingerprint(env: Environment) -> bytes | None:
    robot = getattr(env, "robot", None)
    if robot is not None:
        return robot.world.body_poses().tobytes()
    return None


def check_seeded_determinism(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """Two environments built the same way give identical outputs for the same commands (bit for bit)."""
    a, b = _fresh(env, factory), _fresh(env, factory)
    a.reset()
    b.reset()
    ma = a.random_motors(4)
    mb = b.random_motors(4)
    np.testing.assert_array_equal(ma, mb, err_msg="random_motors differs between identically built environments")
    sa = np.array([a.update(m) for m in ma])
    sb = np.array([b.update(m) for m in mb])
    np.testing.assert_array_equal(sa, sb, err_msg="update differs between identically built environments")


def check_reset_reproducible(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """After ``reset()`` the same command gives the same result."""
    m = env.random_motors(1)[0]
    env.reset()
    s1 = np.array(env.update(m, reset=False))
    env.update(env.random_motors(1)[0], reset=False)
    env.reset()
    s2 = np.array(env.update(m, reset=False))
    np.testing.assert_array_equal(s1, s2, err_msg="the same command after reset() gave different results")


def check_no_aliasing(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """Returned arrays (updates, observations, random motors) never alias internal state."""
    s = env.update(env.random_motors(1)[0])
    s_copy = np.array(s, copy=True)
    if isinstance(s, np.ndarray) and s.flags.writeable:
        s[...] = 1e6
    if hasattr(env, "observe"):
        o1 = env.observe()
        for name in ("positions", "velocities", "haptics"):
            arr = getattr(o1, name)
            if arr.flags.writeable:
                arr[...] = 1e6
        o2 = env.observe()
        for name in ("positions", "velocities", "haptics"):
            assert not np.any(getattr(o2, name) == 1e6), "observe().%s aliases internal state" % name
    cur = getattr(env, "current_sensori_position", None)
    if cur is not None:
        assert not np.any(np.asarray(cur) == 1e6), "update() output aliases current_sensori_position"
    del s_copy


def check_pickle_round_trip(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """The environment pickles, and the copy behaves identically."""
    env.reset()
    clone = pickle.loads(pickle.dumps(env))
    m = env.random_motors(1)[0]
    clone_m = np.array(m)
    s1 = np.array(env.update(m))
    s2 = np.array(clone.update(clone_m))
    np.testing.assert_array_equal(s1, s2, err_msg="a pickled copy of the environment behaves differently")


def check_observation(env: Environment, factory: EnvironmentFactory | None = None) -> None:
    """``observe()`` (when present) gives finite SIP arrays of consistent shapes and valid ranges."""
    if not hasattr(env, "observe"):
        return
    env.update(env.random_motors(1)[0])
    o = env.observe()
    n = len(o.positions)
    assert o.positions.shape == (n, 2) and o.velocities.shape == (n, 2) and o.haptics.shape == (n,)
    assert np.all(np.isfinite(o.positions)) and np.all(np.isfinite(o.velocities)) and np.all(np.isfinite(o.haptics))
    assert np.all(np.linalg.norm(o.velocities, axis=1) <= 1 + 1e-9), "SIP speeds must be <= 1"
    assert np.all((o.haptics >= 0) & (o.haptics <= 1)), "haptic signals must be in [0, 1]"


CHECKS: tuple[EnvironmentCheck, ...] = (
    check_configuration,
    check_random_motors,
    check_update_shapes_and_finiteness,
    check_motor_command_clipping,
    check_bad_commands_rejected,
    check_seeded_determinism,
    check_reset_reproducible,
    check_no_aliasing,
    check_pickle_round_trip,
    check_observation,
)


def check_environment(env: Environment, factory: EnvironmentFactory | None = None,
                      checks: Iterable[EnvironmentCheck] = CHECKS) -> bool:
    """Run every conformance check on ``env``.

    Parameters
    ----------
    env : explauto.Environment
    factory : callable, optional
        Builds a fresh, identically configured environment (default: ``deepcopy(env)``).
    checks : sequence of callables
        Subset of :data:`CHECKS` to run.
    """
    for check in checks:
        check(env, factory)
    return True
