"""The Explauto environments: conformance over every registered configuration, and stock explauto on them."""

import numpy as np
import pytest
from explauto import Environment, Experiment, ExperimentPool
from explauto.environment import environments
from explauto.experiment import make_settings

from explauto_bimanual.environments import CONFIGURATIONS, PUSHER_CONFIGURATIONS, BimanualTorsoEnvironment
from explauto_bimanual.environments.checks import CHECKS, check_environment

ALL = [("bimanual_torso", c) for c in sorted(CONFIGURATIONS)] + [("mobile_pusher", c)
                                                                 for c in sorted(PUSHER_CONFIGURATIONS)]


def make(name, config):
    cls, confs, _ = environments[name]
    return cls(**dict(confs[config], random_state=7))


@pytest.mark.parametrize("name, config", ALL)
@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_conformance(name, config, check):
    env = make(name, config)
    check(env, lambda: make(name, config))


def test_check_environment_runs_everything():
    assert check_environment(make("bimanual_torso", "default"), lambda: make("bimanual_torso", "default"))


@pytest.mark.parametrize("name, config", ALL)
def test_testcases_are_reachable_and_deterministic(name, config):
    env = Environment.from_configuration(name, config)
    tests = environments[name][2](config, n_samples=6)
    assert tests.shape == (6, env.conf.s_ndims)
    assert np.all(np.isfinite(tests))
    np.testing.assert_array_equal(tests, environments[name][2](config, n_samples=6))


def test_default_shapes_and_bounds():
    env = Environment.from_configuration("bimanual_torso", "default")
    assert (env.conf.m_ndims, env.conf.s_ndims) == (6, 4)
    np.testing.assert_allclose(env.conf.m_mins, [-1.26, -2.73, -2.73, -1.26, 0.0, -0.63])
    np.testing.assert_allclose(env.conf.m_maxs, [1.26, 0.0, 0.63, 1.26, 2.73, 2.73])
    np.testing.assert_allclose(env.conf.s_mins, [-2.21, -1.0, -1.44, -1.0], atol=0.005)  # what the hands reach
    authors = BimanualTorsoEnvironment(sensory_bounds="authors")
    np.testing.assert_allclose(authors.conf.s_mins, [-4, -1.5, -4, -1.5])
    d = Environment.from_configuration("bimanual_torso", "delta")
    assert (d.conf.m_ndims, d.conf.s_ndims) == (12, 8)
    left = Environment.from_configuration("bimanual_torso", "left_arm")
    assert (left.conf.m_ndims, left.conf.s_ndims) == (3, 2)
    box = Environment.from_configuration("bimanual_torso", "box_delta")
    assert (box.conf.m_ndims, box.conf.s_ndims) == (12, 16)


def test_absolute_update_reaches_forward_kinematics():
    env = BimanualTorsoEnvironment(random_state=0)
    m = np.array([0.6, -0.8, -0.5, -0.6, 0.8, 0.5])
    s = env.update(m)
    fk = env.robot.forward_kinematics(m)[[0, 3]].ravel()
    np.testing.assert_allclose(s, fk, atol=0.1)


def test_delta_mode_keeps_state_without_reset_and_ignores_m():
    env = BimanualTorsoEnvironment(mode="delta", random_state=0)
    dm = np.array([0.5, -0.5, 0.2, -0.4, 0.3, 0.1])
    a = env.update(np.r_[np.zeros(6), dm], reset=False)
    b = env.update(np.r_[np.ones(6), dm], reset=False)  # m part ignored (choose_m=False)
    np.testing.assert_allclose(b[:4], a[:4] + a[4:], atol=1e-12)  # s continues from the last position
    assert not np.allclose(b[:4], a[:4])
    env.reset()
    c = env.update(np.r_[np.zeros(6), dm], reset=False)
    np.testing.assert_array_equal(a, c)
    np.testing.assert_allclose(env.current_sensori_position, c[:4] + c[4:])


def test_delta_choose_m_goes_to_m_first():
    env = BimanualTorsoEnvironment(mode="delta", choose_m=True, random_state=0)
    m = np.array([0.6, -0.8, -0.5, -0.6, 0.8, 0.5])
    s = env.update(np.r_[m, np.zeros(6)])
    np.testing.assert_allclose(s[:4], env.robot.forward_kinematics(m)[[0, 3]].ravel(), atol=0.1)
    np.testing.assert_allclose(s[4:], 0.0, atol=0.01)


def test_stock_goal_babbling_runs_on_the_torso():
    np.random.seed(0)
    settings = make_settings("bimanual_torso", "goal", "discretized_progress", "nearest_neighbor")
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([2, 40, 79], settings.default_testcases[:8])
    xp.run()
    assert xp.log.counts["perception"] == 80
    errors = [np.mean(e) for e in xp.log.eval_errors]
    assert errors[-1] < errors[0]


def test_stock_mdmsds_context_mode_on_the_torso():
    np.random.seed(1)
    context_mode = dict(mode="mdmsds", choose_m=False, rest_position=[1.25, 0, 0, -1.25, 0, 0],
                        dm_bounds=[[-0.2] * 6, [0.2] * 6], ds_bounds=[[-0.5] * 4, [0.5] * 4])
    settings = make_settings("bimanual_torso", "goal", "random", "nearest_neighbor", context_mode=context_mode)
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([5, 19], np.zeros((3, 8)))
    xp.run()
    assert len(xp.log.eval_errors) == 2


def test_experiment_pool_with_processes(fork_with_blas_threads_only):
    pool = ExperimentPool.from_settings_product(
        environments=[("bimanual_torso", "left_arm"), ("mobile_pusher", "delta_choose_m")], babblings=["motor"],
        interest_models=[("random", "default")], sensorimotor_models=[("nearest_neighbor", "default")],
        evaluate_at=[3, 9])
    logs = pool.run(processes=2)
    assert logs.shape == (2, 1)
    assert all(len(log.eval_errors) == 2 for log in logs.flatten())


@pytest.mark.parametrize("kwargs, match", [
    (dict(mode="relative"), "'mode' parameter"),
    (dict(arm="third"), "'arm' parameter"),
    (dict(obj="cube"), "'obj' parameter"),
    (dict(body="giant"), "'body' parameter"),
    (dict(sips=("s9",)), "'sips' parameter"),
    (dict(m_mins=[0, 0]), "'m_mins' parameter"),
    (dict(random_state=-1), "'random_state' parameter"),
])
def test_bad_environment_parameters(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        BimanualTorsoEnvironment(**kwargs)


def test_unknown_configuration():
    with pytest.raises(KeyError):
        Environment.from_configuration("bimanual_torso", "nope")
    from explauto_bimanual.environments import testcases

    with pytest.raises(ValueError, match="'config_name' parameter"):
        testcases("nope")
