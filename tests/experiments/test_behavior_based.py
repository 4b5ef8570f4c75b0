"""Behavior-Based Babbling: the grasp reflex, the bimanual map's learning, options."""

import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso
from explauto_bimanual.experiments import GRASP_DISTANCE, BehaviorBasedBabbling, GraspReflex, arm_reacher
from explauto_bimanual.experiments.base import ExperimentConfigError


@pytest.fixture(scope="module")
def reachers():
    probe = BimanualTorso()
    return arm_reacher(probe, "left", 6000, 0), arm_reacher(probe, "right", 6000, 1)


@pytest.mark.parametrize("obj", ["box", "circle", "triangle"])
def test_reflex_reaches_two_hand_contact_from_rest(obj, reachers):
    robot = BimanualTorso(obj=obj, object_pose=(0.0, 1.2, 0.0))
    reflex = GraspReflex(robot, reachers, ini_far=GRASP_DISTANCE[obj])
    frames, grasped = reflex.run(max_frames=240)
    assert grasped, "no two-hand contact within the budget"
    o = robot.observe()
    assert o.haptics[0] >= 0.85 and o.haptics[3] >= 0.85
    assert np.linalg.norm(robot.object_pose()[:2] - [0.0, 1.2]) < 0.3  # held, not thrown away


def test_reacher_inverse_is_accurate(reachers):
    robot = BimanualTorso()
    q = robot.rest_angles()
    q[:3] = reachers[0].inverse([-0.8, 1.2])
    assert np.linalg.norm(robot.forward_kinematics(q)[0] - [-0.8, 1.2]) < 0.08


def test_behavior_based_babbling_learns_the_bimanual_map():
    """Over three seeds (one seed's curve is an anecdote: a trajectory can lose its grasp for a while)."""
    first, last, first_angle, last_angle = [], [], [], []
    for seed in range(3):
        xp = BehaviorBasedBabbling("box", random_state=seed, eval_every=60, pretrain_iterations=1500)
        xp.run(241)
        errors = [float(np.mean(e)) for e in xp.log.eval_errors]
        angles = [float(np.mean(a)) for a in xp.log.logs["eval_angle"]]
        first.append(errors[0])
        last.append(errors[-1])
        first_angle.append(angles[0])
        last_angle.append(angles[-1])
        assert xp.bimanual.size() == 241
        assert xp.log.counts["choice"] == 241
    assert np.mean(last) < 0.75 * np.mean(first)
    assert np.mean(last_angle) < np.mean(first_angle)


def test_original_options_run():
    xp = BehaviorBasedBabbling("circle", random_state=1, eval_every=0, pretrain_iterations=100,
                               hand_control="absolute", context="post", arm_mode="joint")
    xp.run(5)
    assert xp.bimanual.size() == 5


def test_bad_parameters():
    with pytest.raises(ValueError, match="'arm_mode' parameter"):
        BehaviorBasedBabbling(arm_mode="three")
    with pytest.raises(ExperimentConfigError, match="delta_maps"):
        BehaviorBasedBabbling(delta_maps={"both": "x.npz"})
    with pytest.raises(ValueError, match="'obj' parameter"):
        BehaviorBasedBabbling("sphere")
