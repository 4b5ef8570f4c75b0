"""Success rate, mean return and mean episode length of policies on the Gymnasium environments, on the same seeds.

    python -m benchmarks.gym_policies [--seeds 20] [--policy scripted] [--action-type delta --action-type absolute]

Every policy plays one episode per seed (seeds 0 .. n-1, so every policy meets the same tasks) on every
id and object, through ``gymnasium.make`` (its ``TimeLimit``: the registered budget). A policy is a
factory ``make(env) -> policy`` in :data:`POLICIES`; a policy is called as ``policy(obs) -> action``
and ``policy.reset()`` starts each episode (:class:`explauto_bimanual.gym.Policy`). The table is the
numbers an RL agent has to beat; results go to ``benchmarks/results/gym_policies.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np

import explauto_bimanual.gym  # noqa: F401  (registers the ids)
from explauto_bimanual.gym import Policy, ScriptedPolicy

#: name -> factory(env) -> policy
POLICIES: dict[str, Callable[[Any], Policy]] = {
    "scripted": lambda env: ScriptedPolicy(env),
}

#: every id and object with its defaults; peg-in-hole with the authors' placement too, and the pull from
#: starts moved by up to 0.3 (by default it starts from one pose: its seeds are one episode)
OBJECTS = ("box", "circle", "triangle")
CONFIGS = [("explauto_bimanual/PegInHole-v0", {"obj": o}) for o in OBJECTS] + \
    [("explauto_bimanual/PegInHole-v0", {"obj": o, "target_range": 0.4}) for o in OBJECTS] + \
    [("explauto_bimanual/PullTowardBody-v0", {"obj": o}) for o in OBJECTS] + \
    [("explauto_bimanual/PullTowardBody-v0", {"obj": o, "start_range": 0.3}) for o in OBJECTS] + \
    [("explauto_bimanual/Reach-v0", {})]


def evaluate(policy_name: str, env_id: str, kwargs: dict, seeds: range) -> dict:
    env = gymnasium.make(env_id, **kwargs)
    policy = POLICIES[policy_name](env)
    successes, returns, lengths = [], [], []
    t0 = time.perf_counter()
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        policy.reset()
        total, steps = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += float(reward)
            steps += 1
            if terminated or truncated:
                break
        successes.append(bool(info["is_success"]))
        returns.append(total)
        lengths.append(steps)
    env.close()
    return {"policy": policy_name, "id": env_id, **kwargs, "seeds": len(seeds),
            "success_rate": float(np.mean(successes)), "mean_return": float(np.mean(returns)),
            "mean_length": float(np.mean(lengths)), "failed_seeds": [s for s, ok in zip(seeds, successes) if not ok],
            "seconds": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.gym_policies")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--policy", action="append", choices=sorted(POLICIES))
    parser.add_argument("--action-type", action="append", choices=["delta", "absolute"])
    args = parser.parse_args(argv)
    rows = []
    print("%-10s %-20s %-9s %-18s %-9s %8s %12s %8s" % ("policy", "id", "object", "option", "actions", "success",
                                                       "mean return", "length"))
    for name in args.policy or sorted(POLICIES):
        for action_type in args.action_type or ["delta"]:
            for env_id, kwargs in CONFIGS:
                row = evaluate(name, env_id, dict(kwargs, action_type=action_type), range(args.seeds))
                rows.append(row)
                option = ", ".join("%s=%s" % kv for kv in kwargs.items() if kv[0] != "obj") or "-"
                print("%-10s %-20s %-9s %-18s %-9s %8.2f %12.1f %8.1f" % (
                    name, env_id.split("/")[1], kwargs.get("obj", "-"), option, action_type, row["success_rate"],
                    row["mean_return"], row["mean_length"]), flush=True)
    out = os.path.join(os.path.dirname(__file__), "results", "gym_policies.json")
    with open(out, "w") as f:
        json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
