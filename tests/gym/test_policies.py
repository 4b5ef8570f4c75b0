"""The scripted policy: one episode to success per id and object; its inverse kinematics; its interface."""

import gymnasium
import numpy as np
import pytest
from gymnasium.wrappers import FlattenObservation

import explauto_bimanual.gym  # noqa: F401  (registers the ids)
from explauto_bimanual.environments import BimanualTorso
from explauto_bimanual.environments.specs import make_object
from explauto_bimanual.gym import JointTracking, Policy, ReachEnv, ScriptedPolicy
from explauto_bimanual.gym.policies import arm_inverse_kinematics, object_boundary


def play(env, policy, seed):
    """One episode; (success, steps)."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps += 1
        if terminated or truncated:
            return info["is_success"], steps


#: (id, kwargs, a seed the scripted policy solves): every id, every object, both action types
EPISODES = [
    ("explauto_bimanual/PegInHole-v0", {"obj": "box"}, 0),
    ("explauto_bimanual/PegInHole-v0", {"obj": "circle"}, 0),
    ("explauto_bimanual/PegInHole-v0", {"obj": "triangle"}, 6),
    ("explauto_bimanual/PegInHole-v0", {"obj": "box", "action_type": "absolute"}, 0),
    ("explauto_bimanual/PullTowardBody-v0", {"obj": "box"}, 0),
    ("explauto_bimanual/PullTowardBody-v0", {"obj": "circle"}, 0),
    ("explauto_bimanual/PullTowardBody-v0", {"obj": "triangle", "observation_type": "dict"}, 0),
    ("explauto_bimanual/Reach-v0", {}, 0),
    ("explauto_bimanual/Reach-v0", {"action_type": "absolute"}, 0),
]


@pytest.mark.parametrize("env_id, kwargs, seed", EPISODES,
                         ids=["%s-%s" % (e[0].split("/")[1], "-".join(map(str, e[1].values()))) for e in EPISODES])
def test_the_scripted_policy_plays_an_episode_to_success(env_id, kwargs, seed):
    env = gymnasium.make(env_id, **kwargs)
    policy = ScriptedPolicy(env)
    assert isinstance(policy, Policy)
    success, steps = play(env, policy, seed)
    assert success and steps < env.spec.max_episode_steps
    # the same seed again: the same episode (the policy draws nothing, its state restarts with reset())
    assert play(env, policy, seed) == (success, steps)


def test_the_policy_reads_flattened_dict_observations():
    env = FlattenObservation(gymnasium.make("explauto_bimanual/Reach-v0", observation_type="dict"))
    assert play(env, ScriptedPolicy(env), 0)[0]


@pytest.mark.parametrize("action_type, tolerance", [("delta", 1e-3), ("absolute", 0.01)])
def test_joint_tracking_brings_the_joints_to_the_wanted_angles_in_one_step(action_type, tolerance):
    env = ReachEnv(action_type=action_type)
    q = env.observation_dict(env.reset(seed=0)[0])["joints"].astype(float)
    wanted = q + np.array([-0.1, -0.15, -0.1, 0.1, 0.15, 0.1])  # from rest: inside the limits, free of contacts
    obs = env.step(JointTracking(env)(wanted, q))[0]
    np.testing.assert_allclose(env.observation_dict(obs)["joints"], wanted, atol=tolerance)
    far = JointTracking(env)(q + 10.0, q)  # beyond one command: the action box's edge
    assert far.dtype == np.float32 and np.all(far == 1.0)


def test_inverse_kinematics_reaches_nearby_points_within_the_limits():
    """From a posture 0.3 rad from a solution per joint (the policy asks for short waypoints)."""
    robot = BimanualTorso()
    rng = np.random.default_rng(0)
    arm, sl = robot.world.arms[0], robot.world.arm_slices[0]
    lo, hi = np.array(arm.joint_mins), np.array(arm.joint_maxs)
    for _ in range(50):
        q = robot.rest_angles()
        q[sl] = rng.uniform(lo, hi)
        target = robot.forward_kinematics(q)[0]
        start = np.clip(q[sl] + rng.uniform(-0.3, 0.3, 3), lo, hi)
        found = arm_inverse_kinematics(arm.base, arm.lengths, lo, hi, start, target, iterations=100)
        assert np.all(found >= lo) and np.all(found <= hi)
        q[sl] = found
        assert np.linalg.norm(robot.forward_kinematics(q)[0] - target) < 1e-3
    # out of reach: the nearest reachable point, the arm stretched toward it
    far = arm_inverse_kinematics(arm.base, arm.lengths, lo, hi, [0.0, 0.0, 0.0], (-0.4, 9.0))
    np.testing.assert_allclose(far, 0.0, atol=1e-6)


@pytest.mark.parametrize("kind", ["box", "circle", "triangle"])
def test_the_outline_lies_on_the_object_with_outward_normals(kind):
    spec = make_object(kind)
    points, normals = object_boundary(spec)
    assert len(points) >= 90
    np.testing.assert_allclose(np.hypot(*normals.T), 1.0)
    assert np.all(np.einsum("ij,ij->i", points, normals) > 0)  # outward: away from the centre of mass
    if kind == "circle":
        np.testing.assert_allclose(np.hypot(*points.T), spec.size)
    else:  # on the edges: the polygon's support in each normal's direction
        v = np.asarray(spec.vertices())
        np.testing.assert_allclose(np.einsum("ij,ij->i", points, normals), np.max(normals @ v.T, axis=1))


def test_bad_policy_arguments_are_refused_by_name():
    with pytest.raises(TypeError, match="'env' parameter of ScriptedPolicy"):
        ScriptedPolicy(gymnasium.make("CartPole-v1"))
    with pytest.raises(ValueError, match=r"'hand_step' parameter of ScriptedPolicy .*-1"):
        ScriptedPolicy(ReachEnv(), hand_step=-1)
    with pytest.raises(ValueError, match="'observation' parameter of ReachEnv.observation_dict"):
        ScriptedPolicy(ReachEnv())(np.zeros(3))
    with pytest.raises(ValueError, match=r"'gain' parameter of JointTracking .*0"):
        JointTracking(ReachEnv(), gain=0)
