"""What stepping through Gymnasium costs over commanding the robot directly, measured in the same process.

    python -m benchmarks.gym_overhead [--steps 400] [--rounds 9] [--id explauto_bimanual/PegInHole-v0]

The same delta commands (uniform in [-1, 1]^6, fixed seed) run from the same start four ways, in
interleaved rounds so that load from other processes falls on each alike:

* **gym.make**: ``env.step(a)`` on the environment ``gymnasium.make`` returns (with its ``TimeLimit``,
  ``OrderEnforcing`` and ``PassiveEnvChecker`` wrappers), what an RL library steps;
* **unwrapped**: ``env.unwrapped.step(a)``;
* **robot + observe**: ``robot.delta(a)`` then ``robot.observe()`` and ``robot.joint_angles()`` on a
  :class:`~explauto_bimanual.environments.BimanualTorso`: the same command and the same sensing read,
  without the environment (this is the baseline of the issue's 1.3x);
* **robot delta only**: ``robot.delta(a)`` alone; the robot's sensing is lazy and is then processed in
  blocks of up to 2000 steps, never per command (shown for reference).

The table gives microseconds per step (median over rounds) and each way's ratio to **robot + observe**
(median over rounds of the ratio within a round). Timing only: nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable

import gymnasium
import numpy as np

import explauto_bimanual.gym  # noqa: F401  (registers the ids)
from explauto_bimanual.environments import BimanualTorso


def _ways(env_id: str, kwargs: dict, actions: np.ndarray) -> dict[str, Callable[[], None]]:
    env = gymnasium.make(env_id, max_episode_steps=len(actions) + 1, **kwargs)
    base = env.unwrapped
    base.reset(seed=0)
    start = base.robot.snapshot()  # the episode's start: the robot ways begin there too
    robot = BimanualTorso(obj=kwargs.get("obj"))

    def through_make() -> None:
        env.reset(seed=0)
        for a in actions:
            env.step(a)

    def unwrapped() -> None:
        base.reset(seed=0)
        for a in actions:
            base.step(a)

    def robot_observe() -> None:
        robot.restore(start)
        for a in actions:
            robot.delta(a)
            robot.observe()
            robot.joint_angles()

    def robot_only() -> None:
        robot.restore(start)
        for a in actions:
            robot.delta(a)
        robot.observe()

    # the ways run the same world steps: the environment and the robot end in the same state
    through_make()
    robot_only()
    if not robot.snapshot().world.equals(base.robot.snapshot().world):
        raise RuntimeError("the environment and the robot ran different steps")
    return {"gym.make": through_make, "unwrapped": unwrapped, "robot + observe": robot_observe,
            "robot delta only": robot_only}


def run(env_id: str = "explauto_bimanual/PegInHole-v0", steps: int = 400, rounds: int = 9) -> list[dict]:
    kwargs = {"obj": "box"} if "Reach" not in env_id else {}
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 6)).astype(np.float32)
    ways = _ways(env_id, kwargs, actions)
    for fn in ways.values():  # warm-up (first allocations)
        fn()
    times: dict[str, list[float]] = {name: [] for name in ways}
    for _ in range(rounds):
        for name, fn in ways.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    baseline = times["robot + observe"]
    rows = []
    for name, ts in times.items():
        rows.append({"way": name, "id": env_id, "steps": steps, "rounds": rounds,
                     "us_per_step": 1e6 * statistics.median(ts) / steps,
                     "ratio_to_robot_observe": statistics.median(t / b for t, b in zip(ts, baseline))})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.gym_overhead")
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--id", default="explauto_bimanual/PegInHole-v0")
    args = parser.parse_args(argv)
    rows = run(args.id, args.steps, args.rounds)
    print("%-18s %12s %10s" % ("way", "us/step", "ratio"))
    for r in rows:
        print("%-18s %12.1f %10.3f" % (r["way"], r["us_per_step"], r["ratio_to_robot_observe"]))
    out = os.path.join(os.path.dirname(__file__), "results", "gym_overhead.json")
    with open(out, "w") as f:
        json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
