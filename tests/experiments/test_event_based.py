"""Event-Based Learning: Algorithm 2 on events, thresholds, observer mode, object play."""

import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso, Event
from explauto_bimanual.experiments import AbsoluteGoalBabbling, EventBasedLearning, EventLearner


def make_event(sip=6, context=(0, 7), kind="speed_up", p=None, v=None):
    p = np.zeros((8, 2)) if p is None else np.asarray(p, dtype=float)
    v = np.zeros((8, 2)) if v is None else np.asarray(v, dtype=float)
    return Event(10, sip, kind, tuple(context), p, v, np.zeros(8), np.array([0.0, 1.2, 0.0]))


def test_updates_only_above_threshold_and_each_causal_pair():
    learner = EventLearner(8, targets=(6,), triples_for=(6,), th_error=0.05, random_state=0)
    p = np.zeros((8, 2))
    p[0], p[6], p[7] = (0.5, 1.2), (0.0, 1.2), (-0.35, 0.85)
    v = np.zeros((8, 2))
    v[0], v[6], v[7] = (-0.9, 0.0), (-0.3, 0.0), (-0.3, 0.0)
    e = make_event(p=p, v=v)
    assert learner.learn_event(e) == 3  # f_6_0, f_6_7 and f_6_0_7
    assert learner.sizes() == {"f_6_0": 1, "f_6_7": 1, "f_6_0_7": 1}
    assert learner.learn_event(e) == 0  # no prediction error: nothing stored
    v2 = v.copy()
    v2[6] = (-0.3, 0.02)  # error 0.02 < 0.05
    assert learner.learn_event(make_event(p=p, v=v2)) == 0
    v3 = v.copy()
    v3[6] = (0.2, 0.2)  # a different outcome: above threshold
    assert learner.learn_event(make_event(p=p, v=v3)) == 3
    assert learner.sizes()["f_6_0"] == 2
    # events of non-target SIPs and excluded kinds are ignored
    assert learner.learn_event(make_event(sip=3, context=(0,), p=p, v=v3)) == 0
    only = EventLearner(8, event_kinds=("touch",), random_state=0)
    assert only.learn_event(make_event(p=p, v=v)) == 0
    assert learner.n_events == 4 and learner.n_updates == 6


def test_reachability_deposits_follow_the_policy():
    p = np.zeros((8, 2))
    p[0], p[6] = (0.5, 1.2), (0.0, 1.2)
    v = np.zeros((8, 2))
    v[0], v[6] = (-0.9, 0.0), (-0.3, 0.0)
    causal = EventLearner(8, targets=(6,), map_policy="causal", random_state=0)
    causal.learn_event(make_event(context=(0,), p=p, v=v))
    assert causal.reach[0].occupancy((0.5, 1.2)) == pytest.approx(1.0) and causal.reach[6].empty
    event = EventLearner(8, targets=(6,), map_policy="event", random_state=0)
    event.learn_event(make_event(context=(0,), p=p, v=v))
    assert event.reach[6].occupancy((0.0, 1.2)) == pytest.approx(1.0) and event.reach[0].empty


def test_observer_learns_from_another_experiments_motion():
    xp = AbsoluteGoalBabbling("box", random_state=0, eval_every=0)
    learner = EventLearner(8, targets=(6, 7), random_state=0).attach(xp.env.robot)
    xp.run(60)
    learner.detach()
    assert learner.n_events > 0
    assert any(k.startswith("f_6_") for k in learner.sizes())


def test_object_play_learns_the_object_maps():
    xp = EventBasedLearning("circle", random_state=0, eval_every=150, n_tests=300, triples_for=(), n_neighbors=3)
    xp.run(301)
    errors = [float(np.mean(e)) for e in xp.log.eval_errors]
    assert errors[-1] < 0.8 * errors[0]
    sizes = xp.learner.sizes()
    assert sizes["f_6_0"] > 20 and sizes["f_6_3"] > 20
    maps = xp.learner.reach
    assert not maps[0].empty and not maps[3].empty  # the hands' maps, where they caused motion


def test_event_kinds_and_robot_consistency():
    robot = BimanualTorso(obj="box")
    with pytest.raises(ValueError, match="'map_policy' parameter"):
        EventLearner(8, map_policy="random")
    with pytest.raises(ValueError, match="'targets' parameter"):
        EventLearner(8, targets=(9,))
    learner = EventLearner(robot.sensor.n_sips, random_state=0)
    learner.attach(robot)
    robot.delta([0.5] * 6)
    assert learner.n_events > 0
    learner.detach()


def test_from_settings():
    from explauto.experiment import make_settings

    from explauto_bimanual.experiments import BehaviorBasedBabbling
    from explauto_bimanual.experiments.base import ExperimentConfigError

    xp = EventBasedLearning.from_settings(make_settings("bimanual_torso", "goal", "random", "context_nn",
                                                        environment_config="triangle"), random_state=0,
                                          eval_every=0, reacher_samples=500)
    assert xp.get_params()["obj"] == "triangle"
    with pytest.raises(ExperimentConfigError, match="with an object"):
        EventBasedLearning.from_settings(make_settings("bimanual_torso", "goal", "random", "context_nn"))
    bbb = BehaviorBasedBabbling.from_settings(
        make_settings("bimanual_torso", "goal", "context_discretized_progress", "context_nn",
                      environment_config="circle_delta", interest_model_config="greedy"),
        random_state=0, eval_every=0, pretrain_iterations=10, reacher_samples=500)
    assert bbb.obj == "circle" and bbb.im.eps_random == 0.0


def test_sensing_is_the_authors_by_default_and_the_papers_words_as_an_option():
    from explauto_bimanual.environments.sensing import SensorConfig
    from explauto_bimanual.experiments.event_based import SENSING

    assert SensorConfig(**SENSING["authors"]) == SensorConfig.original()
    xp = EventBasedLearning("box", random_state=0, eval_every=0, n_tests=5, reacher_samples=500)
    assert xp.sensing == "authors" and xp.robot.sensor.config == SensorConfig.original()
    text = EventBasedLearning("box", sensing="text", random_state=0, eval_every=0, n_tests=5, reacher_samples=500)
    assert text.robot.sensor.config == SensorConfig()
    seen = {"authors": [], "text": []}
    for name, experiment in (("authors", xp), ("text", text)):
        experiment.robot.add_listener(lambda traj, name=name: seen[name].extend(traj.events))
        experiment.run(12)
    # the authors': speed onsets only, contexts of arm SIPs (haptic > 0.3); the text's: every kind, any SIP
    assert seen["authors"] and {e.kind for e in seen["authors"]} == {"speed_up"}
    assert all(set(e.context) <= set(range(6)) for e in seen["authors"])
    assert len({e.kind for e in seen["text"]}) > 1 and any(set(e.context) - set(range(6)) for e in seen["text"])
    with pytest.raises(ValueError, match="'sensing'"):
        EventBasedLearning("box", sensing="code", n_tests=5, reacher_samples=500)
