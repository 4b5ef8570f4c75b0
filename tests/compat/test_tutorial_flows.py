"""The flows of Explauto's central tutorials, through explauto's own API only, on its arm and on ours.

Explauto's ``notebook/`` folder: ``setting_basic_experiment`` (settings, an
experiment, its learning curve), ``comparing_motor_goal_stategies`` (motor vs
goal babbling), ``running_experiment_pool`` (a pool with learning curves),
``learning_with_sensorimotor_context`` (``mdmsds``) and
``learning_with_environment_context`` (``mcs``). Each flow runs on
``simple_arm`` and on every configuration this package registers, with only
``import explauto_bimanual`` added. Delta configurations that explauto would
reset before every command, or wrap in a second ``ContextEnvironment``, are
refused with an error that says what to use instead.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from explauto import Experiment, ExperimentPool, InterestModel, SensorimotorModel  # noqa: E402
from explauto.environment import environments  # noqa: E402
from explauto.environment.context_environment import ContextEnvironment  # noqa: E402
from explauto.experiment import make_settings  # noqa: E402

import explauto_bimanual  # noqa: E402,F401

OURS = [(env, cfg) for env in ("bimanual_torso", "mobile_pusher") for cfg in sorted(environments[env][1])]
TARGETS = [("simple_arm", "low_dimensional")] + OURS


def _config(env, cfg):
    return environments[env][1][cfg]


def _mode(env, cfg):
    return _config(env, cfg).get("mode", "delta" if env == "mobile_pusher" else "absolute")


def _reset_each_command(env, cfg):
    """Our delta configurations that explauto's Experiment would reset before every command."""
    return env != "simple_arm" and _mode(env, cfg) == "delta" and not _config(env, cfg).get("choose_m")


RUNNABLE = [t for t in TARGETS if not _reset_each_command(*t)]
REFUSED = [t for t in TARGETS if _reset_each_command(*t)]
ABSOLUTE = [("simple_arm", "low_dimensional")] + [t for t in OURS if _mode(*t) == "absolute"]
DELTA = [t for t in OURS if _mode(*t) == "delta"]


def _ids(targets):
    return ["%s-%s" % t for t in targets]


@pytest.fixture(autouse=True)
def _seed_global_numpy():
    np.random.seed(0)  # explauto's stock models draw from numpy's global state


# ---------------------------------------------------------------- setting_basic_experiment, comparing strategies
@pytest.mark.parametrize("babbling", ["motor", "goal"])
@pytest.mark.parametrize("target", RUNNABLE, ids=_ids(RUNNABLE))
def test_basic_experiment_and_its_learning_curve(target, babbling):
    env, cfg = target
    settings = make_settings(environment=env, babbling_mode=babbling, interest_model="random",
                             sensorimotor_model="nearest_neighbor", environment_config=cfg)
    xp = Experiment.from_settings(settings)
    testcases = environments[env][2](cfg, n_samples=4)
    xp.evaluate_at([4, 12], testcases)
    xp.run()
    assert len(xp.log.eval_errors) == 2 and np.all(np.isfinite(xp.log.eval_errors))
    sensori = np.array(xp.log.logs["sensori"])
    assert sensori.shape[1] == xp.env.conf.s_ndims and len(sensori) >= 12
    # every outcome's first SIP differs: no configuration silently starts each command from one state
    assert np.all(np.std(sensori[:, :2], axis=0) > 1e-3), np.std(sensori, axis=0)
    fig, ax = plt.subplots()
    xp.log.plot_learning_curve(ax)
    xp.log.scatter_plot(ax, [("sensori", [0, 1])], color="green")
    plt.close(fig)


@pytest.mark.parametrize("target", REFUSED, ids=_ids(REFUSED))
def test_delta_configuration_reset_before_every_command_is_refused(target):
    env, cfg = target
    settings = make_settings(env, "goal", "random", "nearest_neighbor", environment_config=cfg)
    with pytest.raises(ValueError, match=r"resets the environment before every command.*Use 'delta_choose_m'"):
        Experiment.from_settings(settings)


@pytest.mark.parametrize("target", DELTA, ids=_ids(DELTA))
def test_delta_configuration_with_explauto_context_mode_is_refused(target):
    env, cfg = target
    context_mode = dict(mode="mdmsds", choose_m=False, rest_position=[0.0] * 6, dm_bounds=[[-0.1] * 6, [0.1] * 6],
                        ds_bounds=[[-0.1] * 4, [0.1] * 4])
    settings = make_settings(env, "goal", "random", "nearest_neighbor", environment_config=cfg,
                             context_mode=context_mode)
    with pytest.raises(ValueError, match=r"delta configuration, \(m, dm\) -> \(s, ds\) already.*absolute"):
        Experiment.from_settings(settings)


# ---------------------------------------------------------------- running_experiment_pool
@pytest.mark.slow
def test_experiment_pool_learning_curves_over_every_runnable_configuration():
    pool = ExperimentPool.from_settings_product(environments=RUNNABLE, babblings=["goal", "motor"],
                                                interest_models=[("random", "default")],
                                                sensorimotor_models=[("nearest_neighbor", "default")],
                                                evaluate_at=[3, 6])
    logs = pool.run(processes=2, use_thread=True)
    assert logs.shape == (2 * len(RUNNABLE), 1)
    fig, ax = plt.subplots()
    for log in pool.logs:
        assert len(log.eval_errors) == 2 and np.all(np.isfinite(log.eval_errors))
        ax.plot(log.eval_at, np.mean(log.eval_errors, axis=1))
    plt.close(fig)


# ---------------------------------------------------------------- learning_with_sensorimotor_context (mdmsds)
def _mdmsds(env, cfg, choose_m):
    cls = environments[env][0]
    plain = cls(**_config(env, cfg))
    m_rest = [0.0] * plain.conf.m_ndims if env == "simple_arm" else list(plain.current_motor_position)
    return dict(mode="mdmsds", choose_m=choose_m, rest_position=m_rest,
                dm_bounds=[[-0.2] * plain.conf.m_ndims, [0.2] * plain.conf.m_ndims],
                ds_bounds=[[-0.2] * plain.conf.s_ndims, [0.2] * plain.conf.s_ndims])


@pytest.mark.parametrize("choose_m", [False, True])
@pytest.mark.parametrize("target", ABSOLUTE, ids=_ids(ABSOLUTE))
def test_sensorimotor_context_tutorial(target, choose_m):
    env, cfg = target
    context_mode = _mdmsds(env, cfg, choose_m)
    environment = ContextEnvironment(environments[env][0], _config(env, cfg), context_mode)
    n_m, n_s = environment.conf.m_ndims // 2, environment.conf.s_ndims // 2
    sm_model = SensorimotorModel.from_configuration(environment.conf, "nearest_neighbor", "default")
    for dm in environment.random_dm(n=12):
        m = environment.current_motor_position
        sds = environment.update(np.hstack((m, dm)), reset=False)
        sm_model.update(np.hstack((m, dm)), sds)
    assert sm_model.size() == 12
    m, s = environment.current_motor_position, environment.current_sensori_position
    sds = sm_model.predict_given_context(np.hstack((m, [0.1] * n_m)), s, list(range(n_s)))
    assert np.shape(sds) == (2 * n_s,) and np.all(np.isfinite(sds))
    im_model = InterestModel.from_configuration(environment.conf, environment.conf.s_dims, "discretized_progress")
    ds = im_model.sample_given_context(list(s), list(range(n_s)))
    assert np.shape(ds) == (n_s,)
    # and the same through make_settings / Experiment.from_settings
    settings = make_settings(env, "goal", "discretized_progress", "nearest_neighbor", environment_config=cfg,
                             context_mode=context_mode)
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([4, 10], np.hstack((np.tile(s, (3, 1)), np.random.uniform(-0.1, 0.1, (3, n_s)))))
    xp.run()
    assert len(xp.log.eval_errors) == 2 and xp.log.counts["perception"] >= 10


@pytest.mark.parametrize("target", DELTA, ids=_ids(DELTA))
def test_our_delta_configurations_are_the_tutorials_mdmsds_environment(target):
    """A delta configuration takes the tutorial's (m, dm) and returns its (s, ds), without ContextEnvironment."""
    env, cfg = target
    environment = environments[env][0](**_config(env, cfg), random_state=0)
    n_m, n_s = environment.conf.m_ndims // 2, environment.conf.s_ndims // 2
    sm_model = SensorimotorModel.from_configuration(environment.conf, "nearest_neighbor", "default")
    for mdm in environment.random_motors(n=10):
        m = environment.current_motor_position
        mdm = np.hstack((m if not _config(env, cfg).get("choose_m") else mdm[:n_m], mdm[n_m:]))
        sds = environment.update(mdm, reset=False)
        sm_model.update(mdm, sds)
    s = environment.current_sensori_position
    sds = sm_model.predict_given_context(np.hstack((environment.current_motor_position, [0.1] * n_m)), s,
                                         list(range(n_s)))
    assert np.shape(sds) == (2 * n_s,) and np.all(np.isfinite(sds))


# ---------------------------------------------------------------- learning_with_environment_context (mcs)
WITH_OBJECT = [t for t in ABSOLUTE if t[0] != "simple_arm" and _config(*t).get("obj", "none") != "none"]


@pytest.mark.parametrize("target", WITH_OBJECT, ids=_ids(WITH_OBJECT))
def test_environment_context_tutorial(target):
    """The object's position is our robot's environment context (explauto's ``mcs`` mode)."""
    env, cfg = target
    context_mode = dict(mode="mcs", reset_iterations=10, context_n_dims=2,
                        context_sensory_bounds=[[-3.0, -0.8], [3.0, 4.8]])
    environment = ContextEnvironment(environments[env][0], _config(env, cfg), context_mode)
    start = environment.get_current_context()
    assert len(start) == 2
    im_model = InterestModel.from_configuration(environment.conf, environment.conf.s_dims, "random")
    sm_model = SensorimotorModel.from_configuration(environment.conf, "nearest_neighbor", "default")
    n_m = environment.conf.m_ndims
    in_dims, out_dims = list(range(n_m, n_m + environment.conf.s_ndims)), list(range(n_m))
    for m in environment.random_motors(n=6):
        sm_model.update(m, environment.update(m, reset=False))
    contexts = []
    for i in range(12):
        if i % context_mode["reset_iterations"] == 0:
            environment.reset()
        context = environment.get_current_context()
        contexts.append(context)
        s_g = list(im_model.sample_given_context(context, range(context_mode["context_n_dims"])))
        m = sm_model.infer(in_dims, out_dims, context + s_g)
        s = environment.update(m, reset=False)
        sm_model.update(m, s)
        im_model.update(np.hstack((m, context, s_g)), np.hstack((m, s)))
    assert np.allclose(contexts[0], start) and np.allclose(contexts[10], start)  # reset puts the object back
    settings = make_settings(env, "goal", "random", "nearest_neighbor", environment_config=cfg,
                             context_mode=context_mode)
    xp = Experiment.from_settings(settings)
    assert xp.env.conf.s_ndims == 2 + environments[env][0](**_config(env, cfg)).conf.s_ndims
