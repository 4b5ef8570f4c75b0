"""Success rate, mean return and mean episode length of policies on the Gymnasium environments, on the same seeds.

    python -m benchmarks.gym_policies [--seeds 20] [--policy scripted] [--action-type delta --action-type absolute]
                                      [--bbb-iterations 250] [--ebl-iterations 1500] [--out FILE]

Every policy plays one episode per seed (seeds 0 .. n-1, so every policy meets the same tasks) on every
id and object, through ``gymnasium.make`` (its ``TimeLimit``: the registered budget). A policy is a
factory ``make(env) -> policy`` in :data:`POLICIES`; a policy is called as ``policy(obs) -> action``
and ``policy.reset()`` starts each episode (:class:`explauto_bimanual.gym.Policy`). The table is the
numbers an RL agent has to beat; results go to ``--out`` (default ``benchmarks/results/gym_policies.json``).

The learned policies (``guided``, ``paper``: :class:`explauto_bimanual.gym.learned.LearnedPolicy`) need a
trained :class:`~explauto_bimanual.experiments.BehaviorBasedBabbling`: with ``--bbb-iterations N`` (N > 0)
one is trained per object, once, ``BehaviorBasedBabbling(obj, pretrain_iterations=1200, random_state=0)``
then ``run(N)`` (about 20-60 s each for N = 250: a small bbb, far from the study's); they play the object
tasks only (not Reach). Without it (the default) they are skipped. The single-arm policy (``single_arm``:
:class:`explauto_bimanual.gym.learned.SingleArmPolicy`) needs a trained
:class:`~explauto_bimanual.experiments.EventBasedLearning` for its hand maps: with ``--ebl-iterations N``
one is trained per object, ``EventBasedLearning(obj, random_state=0)`` then ``run(N)`` (about 12 s for
N = 1500); it plays the object tasks only too.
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
from explauto_bimanual.gym.learned import LearnedPolicy, SingleArmPolicy

#: the babbling iterations of the learned policies' bbb (``--bbb-iterations``; 0: no learned policies)
BBB_ITERATIONS = 0
#: the reaches of the single-arm policy's ebl (``--ebl-iterations``; 0: no single-arm policy)
EBL_ITERATIONS = 0
_BBBS: dict[str, Any] = {}
_EBLS: dict[str, Any] = {}


def trained_bbb(obj: str) -> Any:
    """The small bbb of ``obj`` the learned policies use, trained at its first use (see the module)."""
    if BBB_ITERATIONS <= 0:
        raise ValueError("the learned policies need --bbb-iterations N with N > 0 (the bbb's training)")
    if obj not in _BBBS:
        from explauto_bimanual.experiments import BehaviorBasedBabbling

        bbb = BehaviorBasedBabbling(obj, pretrain_iterations=1200, random_state=0, eval_every=0, progress=False)
        bbb.run(BBB_ITERATIONS)
        _BBBS[obj] = bbb
    return _BBBS[obj]


def trained_ebl(obj: str) -> Any:
    """The ebl of ``obj`` whose hand maps the single-arm policy uses, trained at its first use (see the module)."""
    if EBL_ITERATIONS <= 0:
        raise ValueError("the single-arm policy needs --ebl-iterations N with N > 0 (the ebl's training)")
    if obj not in _EBLS:
        from explauto_bimanual.experiments import EventBasedLearning

        ebl = EventBasedLearning(obj, random_state=0, eval_every=0, progress=False)
        ebl.run(EBL_ITERATIONS)
        _EBLS[obj] = ebl
    return _EBLS[obj]


#: name -> factory(env) -> policy
POLICIES: dict[str, Callable[[Any], Policy]] = {
    "scripted": lambda env: ScriptedPolicy(env),
    "guided": lambda env: LearnedPolicy(env, trained_bbb(env.unwrapped.obj), "guided", random_state=0),
    "paper": lambda env: LearnedPolicy(env, trained_bbb(env.unwrapped.obj), "paper", random_state=0),
    "single_arm": lambda env: SingleArmPolicy(env, trained_ebl(env.unwrapped.obj)),
}
#: the policies that learn (a bbb's or an ebl's maps), and play the object tasks only
LEARNED = ("guided", "paper", "single_arm")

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


def markdown(rows: list[dict]) -> str:
    """The success rates of ``rows`` as a markdown table: a row per id, object and option, a column per policy
    ("delta / absolute" where both action types were played; "-" where a policy did not play)."""
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    table: dict[tuple, dict[str, dict[str, float]]] = {}
    for r in rows:
        option = ", ".join("%s=%s" % (k, v) for k, v in r.items() if k in ("target_range", "start_range")) or "-"
        key = (r["id"].split("/")[1], r.get("obj", "-"), option)
        table.setdefault(key, {}).setdefault(r["policy"], {})[r["action_type"]] = r["success_rate"]
    lines = ["| id | object | option | " + " | ".join(policies) + " |", "|---" * (3 + len(policies)) + "|"]
    for key, cells in table.items():
        shown = [" / ".join("%.2f" % v for v in cells[p].values()) if p in cells else "-" for p in policies]
        lines.append("| %s | %s | %s | " % key + " | ".join(shown) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.gym_policies")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--policy", action="append", choices=sorted(POLICIES))
    parser.add_argument("--action-type", action="append", choices=["delta", "absolute"])
    parser.add_argument("--bbb-iterations", type=int, default=0,
                        help="train a small bbb per object with this many iterations for the learned policies")
    parser.add_argument("--ebl-iterations", type=int, default=0,
                        help="train an ebl per object with this many reaches for the single-arm policy")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "gym_policies.json"))
    args = parser.parse_args(argv)
    global BBB_ITERATIONS, EBL_ITERATIONS
    BBB_ITERATIONS, EBL_ITERATIONS = args.bbb_iterations, args.ebl_iterations
    available = {"guided": BBB_ITERATIONS > 0, "paper": BBB_ITERATIONS > 0, "single_arm": EBL_ITERATIONS > 0}
    for name in args.policy or []:
        if not available.get(name, True):
            parser.error("--policy %s needs --%s-iterations N (N > 0)"
                         % (name, "ebl" if name == "single_arm" else "bbb"))
    names = args.policy or [n for n in sorted(POLICIES) if available.get(n, True)]
    rows = []
    print("%-10s %-20s %-9s %-18s %-9s %8s %12s %8s" % ("policy", "id", "object", "option", "actions", "success",
                                                       "mean return", "length"))
    for name in names:
        for action_type in args.action_type or ["delta"]:
            for env_id, kwargs in CONFIGS:
                if name in LEARNED and env_id == "explauto_bimanual/Reach-v0":
                    continue
                row = evaluate(name, env_id, dict(kwargs, action_type=action_type), range(args.seeds))
                rows.append(row)
                option = ", ".join("%s=%s" % kv for kv in kwargs.items() if kv[0] != "obj") or "-"
                print("%-10s %-20s %-9s %-18s %-9s %8.2f %12.1f %8.1f" % (
                    name, env_id.split("/")[1], kwargs.get("obj", "-"), option, action_type, row["success_rate"],
                    row["mean_return"], row["mean_length"]), flush=True)
    with open(args.out, "w") as f:
        json.dump(rows, f, indent=2)
    print()
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
