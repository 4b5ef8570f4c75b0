"""Vector environments (Sync, Async with fork and spawn) step exactly as the single environments they hold."""

import functools
import multiprocessing

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

import explauto_bimanual.gym  # noqa: F401  (registers the ids for the single environments)

#: short episodes, so that the steps below cross truncations and the vector environments' autoresets
STEPS, LIMIT = 9, 4
SEEDS = [11, 12]


def _make(env_id, **kwargs):
    """An environment maker that pickles by reference to Gymnasium alone: a spawned worker imports nothing of
    ours (nor this test module) before the module-prefixed id imports explauto_bimanual.gym."""
    return functools.partial(gymnasium.make, "explauto_bimanual.gym:" + env_id, max_episode_steps=LIMIT, **kwargs)


def _single(env_id, kwargs, actions):
    """What each sub-environment should return: one env per seed, reset as the vector's next-step autoreset does."""
    out = []
    for i, seed in enumerate(SEEDS):
        env = _make(env_id, **kwargs)()
        obs, _ = env.reset(seed=seed)
        rows = [(obs, 0.0, False, False)]
        done = False
        for a in actions[:, i]:
            if done:  # the step after an episode's end resets (no seed: the env's generator goes on)
                obs, _ = env.reset()
                rows.append((obs, 0.0, False, False))
                done = False
            else:
                obs, reward, terminated, truncated, _ = env.step(a)
                rows.append((obs, reward, terminated, truncated))
                done = terminated or truncated
        env.close()
        out.append(rows)
    return out


def _vector(vec, actions):
    obs, _ = vec.reset(seed=SEEDS)
    rows = [(obs, np.zeros(len(SEEDS)), np.zeros(len(SEEDS), bool), np.zeros(len(SEEDS), bool))]
    for a in actions:
        obs, reward, terminated, truncated, _ = vec.step(a)
        rows.append((obs, reward, terminated, truncated))
    vec.close()
    return rows


def _same(vector_rows, single_rows):
    for t, (obs, reward, terminated, truncated) in enumerate(vector_rows):
        for i in range(len(SEEDS)):
            s_obs, s_reward, s_term, s_trunc = single_rows[i][t]
            if isinstance(obs, dict):
                assert all(np.array_equal(obs[k][i], s_obs[k]) for k in s_obs), (t, i)
            else:
                assert np.array_equal(obs[i], s_obs), (t, i)
            assert reward[i] == s_reward and terminated[i] == s_term and truncated[i] == s_trunc, (t, i)


CASES = [("explauto_bimanual/PegInHole-v0", {"obj": "triangle"}),
         ("explauto_bimanual/Reach-v0", {"observation_type": "dict", "action_type": "absolute"})]


@pytest.mark.parametrize("env_id, kwargs", CASES, ids=["peg-triangle", "reach-dict-absolute"])
def test_sync_vector_env_matches_single_envs(env_id, kwargs):
    actions = np.random.default_rng(3).uniform(-1, 1, (STEPS, len(SEEDS), 6)).astype(np.float32)
    vec = SyncVectorEnv([_make(env_id, **kwargs) for _ in SEEDS])
    rows = _vector(vec, actions)
    assert any(r[3].any() for r in rows)  # the steps crossed a truncation and its autoreset
    _same(rows, _single(env_id, kwargs, actions))


@pytest.mark.parametrize("context", ["fork", "spawn"])
def test_async_vector_env_matches_single_envs(context, fork_with_blas_threads_only):
    if context not in multiprocessing.get_all_start_methods():
        pytest.skip("no %r start method here" % context)
    env_id, kwargs = CASES[0]
    actions = np.random.default_rng(4).uniform(-1, 1, (STEPS, len(SEEDS), 6)).astype(np.float32)
    vec = AsyncVectorEnv([_make(env_id, **kwargs) for _ in SEEDS], context=context)
    rows = _vector(vec, actions)
    assert any(r[3].any() for r in rows)
    _same(rows, _single(env_id, kwargs, actions))
