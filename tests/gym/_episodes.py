"""Playing one episode of a policy, shared by the policy tests."""

import numpy as np


def play(env, policy, seed):
    """One episode from ``env.reset(seed=seed)``: ``(success, actions)``, the actions as one array."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    actions = []
    while True:
        a = policy(obs)
        actions.append(a)
        obs, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            return bool(info["is_success"]), np.array(actions)
