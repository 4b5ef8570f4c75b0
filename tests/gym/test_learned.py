"""The learned controllers as policies: an episode to success, reproducible, the maps untouched, bad input refused."""

import types

import gymnasium
import numpy as np
import pytest

import explauto_bimanual.gym  # noqa: F401  (registers the ids)
from explauto_bimanual.experiments import BehaviorBasedBabbling
from explauto_bimanual.gym import Policy, ReachEnv
from explauto_bimanual.gym.learned import LearnedPolicy
from tests._trained import trained_box_bbb

from ._episodes import play

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

PEG = "explauto_bimanual/PegInHole-v0"
PULL = "explauto_bimanual/PullTowardBody-v0"


@pytest.fixture(scope="module")
def bbb():
    """:func:`tests._trained.trained_box_bbb`, built once for the module."""
    return trained_box_bbb()


def map_state(bbb):
    """Every learned map's tuples, modes, the bimanual map's size and the maps' generators' states."""
    maps = [bbb.bimanual] + list(bbb.delta_models.values())
    models = [getattr(m, "model", m) for m in maps]
    data = [np.array(m.store.data, copy=True) for m in models]
    return data, [m.mode for m in maps], bbb.bimanual.size(), [repr(m._rng.bit_generator.state) for m in models]


@pytest.mark.parametrize("env_id, kwargs, seed", [
    (PEG, {"obj": "box", "target_range": 0.1, "action_type": "absolute"}, 0),
    (PEG, {"obj": "box", "action_type": "absolute"}, 0),
    (PULL, {"obj": "box", "action_type": "absolute"}, 0),
    (PEG, {"obj": "box"}, 3),
    (PULL, {"obj": "box", "observation_type": "dict"}, 0),
])
def test_guided_plays_to_success(bbb, env_id, kwargs, seed):
    env = gymnasium.make(env_id, **kwargs)
    policy = LearnedPolicy(env, bbb, "guided", random_state=0)
    assert isinstance(policy, Policy)
    success, actions = play(env, policy, seed)
    assert success, len(actions)


def test_same_seed_same_actions_and_maps_unchanged(bbb):
    before = map_state(bbb)
    robot_before = (bbb.robot.joint_angles().copy(), bbb.robot.object_pose().copy())
    env = gymnasium.make(PEG, obj="box", target_range=0.1, action_type="absolute")
    runs = [play(env, LearnedPolicy(env, bbb, "guided", random_state=3), 1)[1] for _ in range(2)]
    assert runs[0].shape == runs[1].shape and np.array_equal(runs[0], runs[1])
    # reset(seed=...) reseeds the policy's generator: the same episode again from one policy
    policy = LearnedPolicy(env, bbb, "guided", random_state=3)
    obs, _ = env.reset(seed=1)
    policy.reset(seed=5)
    first = [policy(obs) for _ in range(30)]
    policy.reset(seed=5)
    again = [policy(obs) for _ in range(30)]
    assert np.array_equal(np.array(first), np.array(again))
    # the paper's controller on the delta action type, executed through the delta motor maps
    env_d = gymnasium.make(PEG, obj="box", target_range=0.1)
    paper = LearnedPolicy(env_d, bbb, "paper")
    assert paper.execution == "delta"
    _, actions = play(env_d, paper, 2)
    assert len(actions) > 0 and np.all(np.abs(actions) <= 1.0)
    after = map_state(bbb)
    assert after[1:] == before[1:]
    assert all(np.array_equal(a, b) for a, b in zip(after[0], before[0]))
    # the bbb's own robot is neither read for the actions nor moved: the environments have their own
    assert np.array_equal(bbb.robot.joint_angles(), robot_before[0])
    assert np.array_equal(bbb.robot.object_pose(), robot_before[1])


def test_guided_policy_feeds_its_execution_model_and_forgets_it_at_reset(bbb):
    env = gymnasium.make(PEG, obj="box", action_type="absolute")
    policy = LearnedPolicy(env, bbb, "guided", random_state=0)
    obs, _ = env.reset(seed=3)
    policy.reset()
    hands = [sl.start for sl in env.unwrapped.robot.arm_sip_slices]
    checked, began, chosen = 0, None, None
    for _ in range(400):
        d = env.unwrapped.observation_dict(obs)
        now = np.concatenate([d["positions"][hands[0]], d["positions"][hands[1]]])
        n, acting, done = len(policy._guided.hand_moves), policy._phase == "act", policy._done
        action = policy(obs)
        if len(policy._guided.hand_moves) > n:
            # an act phase ended at this observation: its record is the moves chosen when it began and the hands'
            # displacement from the observation it began at to this one
            assert np.array_equal(policy._guided.hand_moves[n][:4], chosen)
            assert np.allclose(policy._guided.hand_moves[n][4:], now - began)
            checked += 1
        if policy._phase == "act" and (not acting or policy._done < done or len(policy._guided.hand_moves) > n):
            began, chosen = now, policy._moves.copy()  # an act phase began at this observation
        obs, _, terminated, truncated, _ = env.step(action)
        if checked >= 2 or terminated or truncated:
            break
    assert checked >= 1
    assert np.abs(np.array(policy._guided.hand_moves)[:, 4:]).sum() > 0
    policy.reset()
    assert policy._guided.hand_moves == []


def test_grasp_targets_are_the_reflex_rule(bbb):
    env = gymnasium.make(PEG, obj="box", observation_type="dict")
    policy = LearnedPolicy(env, bbb, "guided", random_state=0)
    obs, _ = env.reset(seed=4)
    rng = np.random.default_rng(0)
    for haptic in (0.0, 0.5, 0.95):
        d = env.unwrapped.observation_dict(obs)
        d["haptics"] = np.full_like(d["haptics"], haptic)
        d["positions"] = d["positions"] + rng.normal(0.0, 0.05, d["positions"].shape)
        ns = types.SimpleNamespace(object_pose=d["object_pose"], positions=d["positions"], haptics=d["haptics"])
        assert np.allclose(policy.grasp_targets(d), bbb.reflex.targets(ns, bbb.reflex.ini_far))


def test_bad_input(bbb):
    env = gymnasium.make(PEG, obj="box")
    with pytest.raises(ValueError, match="'env'.*PegInHole or PullTowardBody"):
        LearnedPolicy(ReachEnv(), bbb)
    with pytest.raises(TypeError, match="'env'"):
        LearnedPolicy("PegInHole", bbb)
    with pytest.raises(TypeError, match="'bbb'.*BehaviorBasedBabbling"):
        LearnedPolicy(env, object())
    with pytest.raises(ValueError, match="'bbb'.*'circle'"):
        LearnedPolicy(gymnasium.make(PEG, obj="circle"), bbb)
    with pytest.raises(ValueError, match="'controller'"):
        LearnedPolicy(env, bbb, "oracle")
    with pytest.raises(ValueError, match="'execution'.*action_type='delta'"):
        LearnedPolicy(gymnasium.make(PEG, obj="box", action_type="absolute"), bbb, "paper", execution="delta")
    with pytest.raises(ValueError, match="'guided_params'.*'step'"):
        LearnedPolicy(env, bbb, guided_params={"step": 0.2})
    with pytest.raises(ValueError, match="'n_random'"):
        LearnedPolicy(env, bbb, guided_params={"n_random": -1})
    with pytest.raises(ValueError, match="'grasp_steps'"):
        LearnedPolicy(env, bbb, grasp_steps=-1)
    untrained = BehaviorBasedBabbling("box", pretrain_iterations=50, random_state=0, eval_every=0, progress=False)
    with pytest.raises(ValueError, match="'bbb'.*must be trained"):
        LearnedPolicy(env, untrained)
