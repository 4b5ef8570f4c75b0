"""Context Goal Babbling and the absolute goal-babbling baseline."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from explauto.experiment import make_settings  # noqa: E402

from explauto_bimanual.experiments import AbsoluteGoalBabbling, ContextGoalBabbling, ExperimentConfigError  # noqa


def mean_errors(xp):
    return [float(np.mean(e)) for e in xp.log.eval_errors]


def test_context_goal_babbling_learns_the_delta_map():
    xp = ContextGoalBabbling(random_state=0, eval_every=50, n_tests=15)
    xp.run(301)
    errors = mean_errors(xp)
    assert len(errors) == 7
    assert errors[-1] < 0.4 * errors[0]  # the authors' (s, ds) evaluation
    assert xp.sm.size() == 301
    assert xp.log.counts["choice"] == 301 and xp.log.counts["motor"] == 301
    assert len(xp.log.logs["eval_context"]) == 7 and len(xp.log.logs["eval_forward"]) == 7
    # explauto's own plotting works on the log
    fig, ax = plt.subplots(1, 3)
    xp.log.plot_learning_curve(ax[0])
    xp.log.scatter_plot(ax[1], (("sensori", [0, 1]),))
    xp.log.scatter_plot(ax[2], (("choice", [4, 5]),))
    plt.close(fig)


def test_absolute_goals_follow_the_schedule():
    xp = ContextGoalBabbling(random_state=1, eval_every=0, p_abs=0.25, schedule="fixed", n_bootstrap=2)
    xp.run(40)
    n_abs = len(xp.log.logs["absolute_goal"])
    assert n_abs == 2 + sum(1 for step in range(3, 41) if step % 4 == 1)  # bootstrap, then one every 4
    random = ContextGoalBabbling(random_state=1, eval_every=0, p_abs=0.0, n_bootstrap=3)
    random.run(30)
    assert len(random.log.logs["absolute_goal"]) == 3


@pytest.mark.parametrize("config", ["delta_left", "delta_right"])
def test_per_arm_delta_maps(config):
    xp = ContextGoalBabbling(config, random_state=2, eval_every=0)
    xp.run(30)
    assert xp.sm.conf.m_ndims == 6 and xp.sm.conf.s_ndims == 4
    assert xp.abs_map.size() > 0


def test_from_settings_with_registered_names():
    settings = make_settings("bimanual_torso", "goal", "context_discretized_progress", "context_nn",
                             environment_config="delta", sensorimotor_model_config="default")
    xp = ContextGoalBabbling.from_settings(settings, random_state=0, eval_every=10)
    xp.run(21)
    assert len(xp.log.eval_errors) == 3
    with pytest.raises(ExperimentConfigError, match="bimanual_torso"):
        ContextGoalBabbling.from_settings(make_settings("simple_arm", "goal", "random", "nearest_neighbor"))


def test_absolute_goal_babbling_baseline():
    xp = AbsoluteGoalBabbling(random_state=0, eval_every=40, n_tests=10)
    xp.run(161)
    errors = mean_errors(xp)
    assert errors[-1] < 0.5 * errors[0]
    fig, ax = plt.subplots()
    xp.log.plot_learning_curve(ax)
    xp.log.scatter_plot(ax, (("sensori", [0, 1]),))
    plt.close(fig)


def test_th_error_stops_the_run():
    ref = ContextGoalBabbling(random_state=0, eval_every=10)
    ref.run(101)
    errors = mean_errors(ref)
    th = (errors[0] + min(errors[1:])) / 2
    first_below = next(k for k, e in enumerate(errors) if e < th)
    xp = ContextGoalBabbling(random_state=0, eval_every=10, th_error=th)
    xp.run(1000)
    assert xp.stopped_reason == "th_error"
    assert xp.current_step == ref.log.eval_at[first_below]


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(environment_config="nope"), ExperimentConfigError, "unknown configuration 'nope'"),
    (dict(environment_config="default"), ExperimentConfigError, "delta-mode"),
    (dict(sensorimotor_model=("nope", "default")), ExperimentConfigError, "unknown sensorimotor model"),
    (dict(interest_model=("context_discretized_progress", "nope")), ExperimentConfigError, "unknown configuration"),
    (dict(interest_model=("tree", "default")), ExperimentConfigError, "cannot sample given a context"),
    (dict(p_abs=1.5), ValueError, "'p_abs' parameter"),
    (dict(th_error=-1.0), ValueError, "'th_error' parameter"),
    (dict(evaluation="visual"), ValueError, "'evaluation' parameter"),
    (dict(random_state="x"), TypeError, "'random_state' parameter"),
])
def test_bad_configurations(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ContextGoalBabbling(**kwargs)


def test_absolute_baseline_rejects_delta_configs():
    with pytest.raises(ExperimentConfigError, match="absolute"):
        AbsoluteGoalBabbling("delta")


def test_reach_examples_restore_everything_and_replay_the_commands():
    """Fig. 4a-c's examples: reaching leaves the run as it was (a run reaching halfway logs what one that does not
    logs), and each example is its command replayed from rest."""
    from explauto_bimanual.environments import testcases

    xp, ref = (AbsoluteGoalBabbling(random_state=3, eval_every=10, n_tests=3) for _ in range(2))
    xp.run(20)
    goals = testcases("default", n_samples=3, seed=11)
    before, size, mode = xp.env.robot.snapshot(), xp.sm.size(), xp.sm.mode
    out = xp.reach(goals)
    assert out["goals"].shape == out["reached"].shape == (3, 4) and out["commands"].shape == (3, 6)
    assert out["body_poses"].shape == (3, len(xp.env.robot.world.body_poses()), 3)
    assert np.array_equal(out["goals"], goals)
    assert np.array_equal(xp.env.robot.snapshot().world.poses, before.world.poses)
    assert xp.sm.size() == size and xp.sm.mode == mode
    again = xp.reach(goals)
    for key in out:
        np.testing.assert_array_equal(again[key], out[key], err_msg=key)
    for k, m in enumerate(out["commands"]):
        np.testing.assert_array_equal(ref.env.update(m, reset=True, log=False), out["reached"][k])
        np.testing.assert_array_equal(ref.env.robot.world.body_poses(), out["body_poses"][k])
    xp.run(40)  # (to 40 iterations in all)
    ref.env.reset()
    ref.run(40)
    assert xp.log.eval_errors == ref.log.eval_errors and xp.sm.size() == ref.sm.size()


def test_reach_bad_input():
    xp = AbsoluteGoalBabbling(random_state=0, eval_every=0)
    with pytest.raises(ValueError, match="map is empty"):
        xp.reach([[0.0, 1.0, 0.5, 1.0]])
    xp.run(5)
    with pytest.raises(ValueError, match="'goals'"):
        xp.reach(np.zeros((0, 4)))
    with pytest.raises(ValueError, match="'goals'"):
        xp.reach([[0.0, 1.0]])
