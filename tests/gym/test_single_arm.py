"""The single-arm controller as a policy: episodes to success, reproducible, the maps untouched, bad input refused."""

import gymnasium
import numpy as np
import pytest

import explauto_bimanual.gym  # noqa: F401  (registers the ids)
from explauto_bimanual.experiments import EventBasedLearning
from explauto_bimanual.gym import Policy, ReachEnv
from explauto_bimanual.gym.learned import SingleArmPolicy

from ._episodes import play

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

PEG = "explauto_bimanual/PegInHole-v0"
PULL = "explauto_bimanual/PullTowardBody-v0"


@pytest.fixture(scope="module")
def ebl():
    """Event-Based Learning on the circle, 1500 reaches (about 10-20 s), built once for the module."""
    e = EventBasedLearning("circle", random_state=0, eval_every=0, progress=False)
    e.run(1500)
    return e


def map_state(ebl):
    models = [f.model for f in ebl.learner.pairs.values()]
    return ([np.array(m.store.data, copy=True) for m in models], [f.mode for f in ebl.learner.pairs.values()],
            [repr(m._rng.bit_generator.state) for m in models])


#: The single arm is a weak baseline: on episode seeds 0-15 it solves seed 14 in every configuration below (and
#: 15 with absolute actions), nothing else; the test checks that it can play a solvable episode to success.
@pytest.mark.parametrize("kwargs, seed", [({"obj": "circle"}, 14), ({"obj": "circle", "action_type": "absolute"}, 15),
                                          ({"obj": "circle", "observation_type": "dict"}, 14)])
def test_single_arm_plays_to_success(ebl, kwargs, seed):
    env = gymnasium.make(PEG, **kwargs)
    policy = SingleArmPolicy(env, ebl)
    assert isinstance(policy, Policy)
    success, actions = play(env, policy, seed)
    assert success, len(actions)
    assert np.all(np.abs(actions) <= 1.0)


def test_phases_push_with_one_arm_and_rest_the_other(ebl):
    env = gymnasium.make(PEG, obj="circle")
    policy = SingleArmPolicy(env, ebl)
    obs, _ = env.reset(seed=4)
    policy.reset()
    seen = []
    for _ in range(40):
        obs, *_ = env.step(policy(obs))
        seen.append((policy._phase, policy._wanted.copy()))
    phases = [p for p, _ in seen]
    assert {"rest", "approach", "push"} <= set(phases)
    rest = env.unwrapped.robot.world.rest_angles()
    slices = env.unwrapped.robot.world.arm_slices
    for phase, wanted in seen:
        if phase == "rest":
            assert np.array_equal(wanted, rest)
        else:  # one arm moves, the other stays at rest
            assert sum(not np.array_equal(wanted[sl], rest[sl]) for sl in slices) == 1


def test_same_seed_same_actions_and_maps_unchanged(ebl):
    before = map_state(ebl)
    robot_before = (ebl.robot.joint_angles().copy(), ebl.robot.object_pose().copy())
    env = gymnasium.make(PEG, obj="circle")
    runs = [play(env, SingleArmPolicy(env, ebl), 4)[1] for _ in range(2)]
    assert runs[0].shape == runs[1].shape and np.array_equal(runs[0], runs[1])
    pull = gymnasium.make(PULL, obj="circle")
    _, actions = play(pull, SingleArmPolicy(pull, ebl, push_speed=0.3, push_steps=3), 0)
    assert len(actions) > 0
    after = map_state(ebl)
    assert after[1:] == before[1:]
    assert all(np.array_equal(a, b) for a, b in zip(after[0], before[0]))
    assert np.array_equal(ebl.robot.joint_angles(), robot_before[0])
    assert np.array_equal(ebl.robot.object_pose(), robot_before[1])


def test_bad_input(ebl):
    env = gymnasium.make(PEG, obj="circle")
    with pytest.raises(ValueError, match="'env'.*PegInHole or PullTowardBody"):
        SingleArmPolicy(ReachEnv(), ebl)
    with pytest.raises(TypeError, match="'ebl'.*EventBasedLearning"):
        SingleArmPolicy(env, object())
    with pytest.raises(ValueError, match="'ebl'.*'box'"):
        SingleArmPolicy(gymnasium.make(PEG, obj="box"), ebl)
    with pytest.raises(ValueError, match="'reachers'.*pair"):
        SingleArmPolicy(env, ebl, reachers=(ebl.reachers[0],))
    with pytest.raises(ValueError, match="'push_speed'"):
        SingleArmPolicy(env, ebl, push_speed=0.0)
    with pytest.raises(ValueError, match="'push_steps'"):
        SingleArmPolicy(env, ebl, push_steps=0)
    with pytest.raises(ValueError, match="'tolerance'"):
        SingleArmPolicy(env, ebl, tolerance=float("nan"))
    untrained = EventBasedLearning("circle", random_state=0, eval_every=0, progress=False, reacher_samples=200,
                                   n_tests=1)
    with pytest.raises(ValueError, match="'ebl'.*must be trained"):
        SingleArmPolicy(env, untrained)
