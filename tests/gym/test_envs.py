"""The Gymnasium environments: Gymnasium's checker, spaces, seeding, wrappers, rendering, closing, bad input."""

import gc
import os
import subprocess
import sys
import warnings
import weakref

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.wrappers import FlattenObservation, RecordEpisodeStatistics

import explauto_bimanual.gym as egym
from explauto_bimanual.gym import PegInHoleEnv, PullTowardBodyEnv, ReachEnv

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

#: every registered id with the objects it takes
CONFIGS = [("explauto_bimanual/PegInHole-v0", {"obj": o}) for o in ("box", "circle", "triangle")] + \
    [("explauto_bimanual/PullTowardBody-v0", {"obj": o}) for o in ("box", "circle", "triangle")] + \
    [("explauto_bimanual/Reach-v0", {})]
OPTIONS = [{"observation_type": o, "action_type": a} for o in ("box", "dict") for a in ("delta", "absolute")]


def _ids(configs):
    return ["%s-%s" % (i.split("/")[1], kw.get("obj", "")) for i, kw in configs]


def test_every_registered_id_is_one_of_ours_with_its_budget():
    ours = {k: v for k, v in gymnasium.registry.items() if k.startswith("explauto_bimanual/")}
    assert sorted(ours) == sorted(egym.ENV_IDS)
    assert {k: v.max_episode_steps for k, v in ours.items()} == {k: v[1] for k, v in egym.ENV_IDS.items()}
    assert {i for i, _ in CONFIGS} == set(egym.ENV_IDS)


@pytest.mark.parametrize("env_id, kwargs", CONFIGS, ids=_ids(CONFIGS))
@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: "%s-%s" % (o["observation_type"], o["action_type"]))
def test_check_env_passes_without_a_warning(env_id, kwargs, options, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # check_env makes the 'human' mode too: an off-screen window
    # the render modes once per id and object (they do not depend on the options)
    full = options == OPTIONS[0]
    env = gymnasium.make(env_id, **kwargs, **options)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=not full)
    env.close()


@pytest.mark.parametrize("env_id, kwargs", CONFIGS, ids=_ids(CONFIGS))
def test_the_same_seed_gives_the_same_trajectory_bit_for_bit(env_id, kwargs):
    actions = np.random.default_rng(0).uniform(-1, 1, (30, 6)).astype(np.float32)

    def play(env, seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            obs, reward, terminated, truncated, info = env.step(a)
            out.append((obs, reward, terminated, truncated, info))
        return out, env.unwrapped.robot.snapshot()

    a, b = gymnasium.make(env_id, **kwargs), gymnasium.make(env_id, **kwargs)
    first, state = play(a, 5)
    play(a, 6)  # another episode in between: its contacts and solver caches must not leak into the next
    again, state_again = play(a, 5)
    fresh, state_fresh = play(b, 5)
    for other in (again, fresh):
        assert len(other) == len(first)
        assert all(data_equivalence(x, y, exact=True) for x, y in zip(first, other))
    assert state.equals(state_again) and state.equals(state_fresh)
    if "Pull" not in env_id:  # (the pull starts from a fixed pose by default)
        other_seed, _ = play(b, 7)
        assert not np.array_equal(other_seed[0], first[0])  # the seed draws the task


def test_the_pull_starts_at_the_fixed_pose_unless_a_start_range_is_asked_for():
    env = PullTowardBodyEnv()
    obs = [env.observation_dict(env.reset(seed=s)[0]) for s in (0, 1)]
    assert np.array_equal(obs[0]["object_pose"], np.float32([0.0, 1.6, 0.0]))
    assert np.array_equal(obs[0]["target"], obs[1]["target"])
    np.testing.assert_allclose(obs[0]["target"], [0.0, 1.1, 0.0], atol=1e-6)
    ranged = PullTowardBodyEnv(start_range=0.2)
    a, b = (ranged.observation_dict(ranged.reset(seed=s)[0]) for s in (0, 1))
    assert not np.array_equal(a["object_pose"], b["object_pose"])
    np.testing.assert_allclose(a["target"] - a["object_pose"], [0.0, -0.5, 0.0], atol=1e-6)


def test_peg_in_hole_draws_its_poses_by_the_tasks_rule():
    env = PegInHoleEnv(obj="box", target_range=0.4)
    for seed in range(5):
        o = env.observation_dict(env.reset(seed=seed)[0])
        r = o["target"][:2] - np.array([0.0, 1.2])
        assert np.all(np.abs(r) <= 0.4 + 1e-6)
        np.testing.assert_allclose(o["object_pose"][:2], np.array([0.0, 1.2]) - 2 * r, atol=1e-5)
        assert o["target"][2] == 0 and o["object_pose"][2] == 0
    # the reset options replace the draw
    o = env.observation_dict(env.reset(seed=0, options={"start": (0.3, 1.4, 0.2), "target": (-0.2, 1.0, 0.5)})[0])
    np.testing.assert_allclose(o["object_pose"], [0.3, 1.4, 0.2], atol=1e-6)
    np.testing.assert_allclose(o["target"], [-0.2, 1.0, 0.5], atol=1e-6)


def test_reach_targets_come_from_free_postures_within_the_hands_bounds():
    env = ReachEnv()
    lo, hi = env.observation_space.low, env.observation_space.high
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        target = env.observation_dict(obs)["target"]
        sl = env._slices["target"]
        assert np.all(lo[sl] <= obs[sl]) and np.all(obs[sl] <= hi[sl])
        assert target.shape == (2, 2) and target[0, 0] < target[1, 0] + 1.0
    # the robot is back at rest after the draw, with no overlap left from the drawn posture
    assert np.array_equal(env.robot.joint_angles(), env.robot.rest_angles())
    assert env.robot.world.max_penetration() == 0.0


def test_rewards_termination_and_info_follow_the_docstrings():
    env = gymnasium.make("explauto_bimanual/PegInHole-v0", obj="box", success_bonus=3.0)
    obs, info = env.reset(seed=0)
    assert set(info) == {"is_success", "position_error", "angle_error"} and info["is_success"] is False
    obs, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
    assert reward == pytest.approx(-(info["position_error"] + info["angle_error"]))
    assert not terminated and not truncated
    # put the object on its target: success, the bonus, terminated
    u = env.unwrapped
    target = u.observation_dict(obs)["target"].astype(float)
    env.reset(seed=0, options={"start": target + np.array([0.03, 0.0, 0.05]), "target": target})
    obs, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
    assert info["is_success"] and terminated and not truncated
    assert reward == pytest.approx(3.0 - info["position_error"] - info["angle_error"])
    # the circle's angle and the pull's angle do not count
    for env_id in ("explauto_bimanual/PegInHole-v0", "explauto_bimanual/PullTowardBody-v0"):
        e = gymnasium.make(env_id, obj="circle" if "Peg" in env_id else "box")
        e.reset(seed=0, options={"start": (0.0, 1.3, 2.0), "target": (0.0, 1.3, 0.0)})
        _, reward, terminated, _, info = e.step(np.zeros(6, np.float32))
        assert terminated and info["angle_error"] == 0.0
    reach = gymnasium.make("explauto_bimanual/Reach-v0")
    _, info = reach.reset(seed=0)
    _, reward, _, _, info = reach.step(np.zeros(6, np.float32))
    assert set(info) == {"is_success", "left_error", "right_error"}
    assert reward == pytest.approx(-(info["left_error"] + info["right_error"]))


def test_time_limit_truncates_at_the_registered_budget():
    env = gymnasium.make("explauto_bimanual/Reach-v0")
    env.reset(seed=0)
    results = [env.step(np.zeros(6, np.float32)) for _ in range(40)]  # the arms stay at rest: no success
    assert [r[3] for r in results] == [False] * 39 + [True]
    assert not any(r[2] for r in results)
    short = gymnasium.make("explauto_bimanual/PegInHole-v0", max_episode_steps=3)
    short.reset(seed=0)
    assert [short.step(np.zeros(6, np.float32))[3] for _ in range(3)] == [False, False, True]


def test_record_episode_statistics_and_flatten_observation():
    env = RecordEpisodeStatistics(gymnasium.make("explauto_bimanual/PegInHole-v0", obj="triangle",
                                                 max_episode_steps=6))
    env.reset(seed=1)
    rewards = []
    for _ in range(6):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        rewards.append(reward)
    assert truncated and info["episode"]["l"] == 6
    assert info["episode"]["r"] == pytest.approx(sum(rewards))
    # the flat Box is the Dict flattened in its order
    flat = FlattenObservation(gymnasium.make("explauto_bimanual/PullTowardBody-v0", observation_type="dict"))
    box = gymnasium.make("explauto_bimanual/PullTowardBody-v0")
    assert flat.observation_space == box.observation_space
    actions = np.random.default_rng(1).uniform(-1, 1, (10, 6)).astype(np.float32)
    a, _ = flat.reset(seed=2)
    b, _ = box.reset(seed=2)
    assert np.array_equal(a, b)
    for action in actions:
        assert np.array_equal(flat.step(action)[0], box.step(action)[0])
    named = box.unwrapped.observation_dict(b)
    assert list(named) == ["positions", "velocities", "haptics", "joints", "object_pose", "target"]
    assert named["positions"].shape == (8, 2) and named["joints"].shape == (6,)


def test_observation_dict_reads_flat_and_dict_observations_alike():
    box, d = PegInHoleEnv(obj="circle"), PegInHoleEnv(obj="circle", observation_type="dict")
    a, b = box.observation_dict(box.reset(seed=3)[0]), d.observation_dict(d.reset(seed=3)[0])
    assert list(a) == list(b) and all(np.array_equal(a[k], b[k]) for k in a)
    np.testing.assert_allclose(a["positions"], box.robot.sip_positions(), atol=1e-6)
    np.testing.assert_allclose(a["joints"], box.robot.joint_angles(), atol=1e-6)


@pytest.mark.parametrize("env_id, kwargs", [CONFIGS[2], CONFIGS[-1]], ids=_ids([CONFIGS[2], CONFIGS[-1]]))
def test_rgb_array_frames_show_the_scene(env_id, kwargs):
    env = gymnasium.make(env_id, render_mode="rgb_array", render_size=120, **kwargs)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (120, 120, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # walls, arms, object or targets: not blank
    env.step(np.ones(6, np.float32))
    assert not np.array_equal(env.render(), frame)  # the arms moved
    env.close()


def test_human_rendering_draws_in_the_live_viewer(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gymnasium.make("explauto_bimanual/Reach-v0", render_mode="human", render_size=64)
    env.reset(seed=0)
    viewer = env.unwrapped._viewer
    assert viewer is not None and viewer.frames >= 1
    frames = viewer.frames
    env.step(np.ones(6, np.float32))
    assert viewer.frames > frames  # the command's frames, then the step's
    assert env.render() is None
    env.close()
    assert viewer.closed and env.unwrapped._viewer is None


def test_close_releases_the_world():
    env = gymnasium.make("explauto_bimanual/PegInHole-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    world = weakref.ref(env.unwrapped.robot.world)
    env.close()
    env.close()  # idempotent
    gc.collect()
    assert world() is None
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.zeros(6, np.float32))
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()


def test_nothing_is_imported_or_registered_before_it_is_asked_for():
    """`import explauto_bimanual` leaves Gymnasium alone; the module-prefixed id needs no import of ours."""
    code = """
import sys
import explauto_bimanual
assert "gymnasium" not in sys.modules and "explauto_bimanual.gym" not in sys.modules
import gymnasium
assert not any(k.startswith("explauto_bimanual/") for k in gymnasium.registry)
env = gymnasium.make("explauto_bimanual.gym:explauto_bimanual/PegInHole-v0", obj="box")
env.reset(seed=0)
env.step(env.action_space.sample())
lazy = ["explauto_bimanual.environments.drawing", "explauto_bimanual.environments.viewer", "pygame"]
assert not [m for m in lazy if m in sys.modules], [m for m in lazy if m in sys.modules]
env.close()
print("ok")
"""
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


BAD_KWARGS = [
    (PegInHoleEnv, {"obj": "sphere"}, ValueError, "obj", "'sphere'"),
    (PegInHoleEnv, {"obj": None}, TypeError, "obj", "None"),
    (PullTowardBodyEnv, {"obj": 3}, TypeError, "obj", "3"),
    (PegInHoleEnv, {"action_type": "joint"}, ValueError, "action_type", "'joint'"),
    (ReachEnv, {"observation_type": "image"}, ValueError, "observation_type", "'image'"),
    (ReachEnv, {"render_mode": "video"}, ValueError, "render_mode", "'video'"),
    (PegInHoleEnv, {"target_range": 1.0}, ValueError, "target_range", "1.0"),
    (PegInHoleEnv, {"pos_tol": 0.0}, ValueError, "pos_tol", "0.0"),
    (PegInHoleEnv, {"angle_tol": np.nan}, ValueError, "angle_tol", "nan"),
    (PegInHoleEnv, {"angle_weight": -1.0}, ValueError, "angle_weight", "-1.0"),
    (ReachEnv, {"success_bonus": "10"}, TypeError, "success_bonus", "'10'"),
    (ReachEnv, {"render_size": 5}, ValueError, "render_size", "5"),
    (PullTowardBodyEnv, {"start": (0.0, 3.5, 0.0)}, ValueError, "start", "3.5"),
    (PullTowardBodyEnv, {"start": (0.0, 1.6)}, ValueError, "start", "1.6"),
    (PullTowardBodyEnv, {"start_range": 2.0}, ValueError, "start_range", "2.0"),
    (PullTowardBodyEnv, {"distance": -0.5}, ValueError, "distance", "-0.5"),
]


@pytest.mark.parametrize("cls, kwargs, error, name, value", BAD_KWARGS,
                         ids=["%s-%s" % (c[0].__name__, next(iter(c[1]))) for c in BAD_KWARGS])
def test_bad_constructor_arguments_are_refused_by_name_and_value(cls, kwargs, error, name, value):
    with pytest.raises(error) as info:
        cls(**kwargs)
    message = str(info.value)
    assert "'%s'" % name in message and value in message and cls.__name__ in message


def test_bad_kwargs_through_make_keep_their_message():
    with pytest.raises(ValueError, match=r"'obj' parameter of PegInHoleEnv must be one of .*'sphere'"):
        gymnasium.make("explauto_bimanual/PegInHole-v0", obj="sphere")


@pytest.mark.parametrize("action, error", [
    (np.full(6, np.nan), ValueError), (np.zeros(5), ValueError), (np.zeros((2, 6)), ValueError),
    (["0.5"] * 6, TypeError), ("fast", TypeError)])
def test_bad_actions_are_refused_and_change_nothing(action, error):
    env = PegInHoleEnv()
    env.reset(seed=0)
    before = env.robot.snapshot()
    with pytest.raises(error, match="'action' parameter of PegInHoleEnv.step"):
        env.step(action)
    assert env.robot.snapshot().equals(before)


def test_actions_beyond_the_box_are_clipped():
    a, b = PegInHoleEnv(), PegInHoleEnv()
    a.reset(seed=0)
    b.reset(seed=0)
    assert np.array_equal(a.step(np.full(6, 5.0))[0], b.step(np.ones(6))[0])


@pytest.mark.parametrize("cls, options, error, name", [
    (PegInHoleEnv, {"goal": (0, 1, 0)}, ValueError, "options"),
    (PegInHoleEnv, {"start": (0.0, 9.0, 0.0)}, ValueError, "options['start']"),
    (PullTowardBodyEnv, {"target": (0.0, 1.0)}, ValueError, "options['target']"),
    (ReachEnv, {"target": [[50.0, 0.0], [1.0, 1.0]]}, ValueError, "options['target']"),
    (ReachEnv, {"start": (0, 1, 0)}, ValueError, "options"),
    (ReachEnv, ["target"], TypeError, "options"),
])
def test_bad_reset_options_are_refused_by_name(cls, options, error, name):
    env = cls()
    with pytest.raises(error) as info:
        env.reset(seed=0, options=options)
    assert name in str(info.value) and "%s.reset" % cls.__name__ in str(info.value)


def test_observation_dict_refuses_foreign_observations():
    env = ReachEnv()
    with pytest.raises(ValueError, match="'observation' parameter of ReachEnv.observation_dict"):
        env.observation_dict(np.zeros(52))
    with pytest.raises(ValueError, match="keys"):
        env.observation_dict({"positions": np.zeros((6, 2))})
