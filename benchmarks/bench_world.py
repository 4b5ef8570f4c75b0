"""Delta commands and absolute moves per second, against bare stepping of the same pymunk space.

For each command type the same commands run from the same snapshot three ways,
interleaved and repeated, in one process:

* **ours**: ``BimanualTorso.delta`` / ``.goto`` (control, damping, recording,
  sensing of every step: SIP positions, velocities, haptics, events);
* **physics**: the same steps through ``TorsoWorld.run`` (damping and
  recording, no control logic, no sensing);
* **bare**: a plain loop of ``space.step(dt)`` over the same space, the same
  number of steps, with the motor rates set through pymunk's public API
  (no damping, no recording, no sensing).

Ratios are ours / bare and physics / bare (reported, not targets), each the
median over rounds of the ratio measured within one round.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from explauto_bimanual.environments import BimanualTorso, BimanualTorsoEnvironment


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run(quick: bool = False) -> list[dict]:
    n_delta = 100 if quick else 400
    n_goto = 20 if quick else 60
    repeats = 3 if quick else 9
    rng = np.random.default_rng(0)
    robot = BimanualTorso(obj="box")
    robot.goto([0.9, -0.6, -0.4, -0.9, 0.6, 0.4])
    start = robot.snapshot()
    world = robot.world
    dms = rng.uniform(-1, 1, (n_delta, 6))
    targets = rng.uniform(world.joint_mins, world.joint_maxs, (n_goto, 6))

    def ours_delta():
        robot.restore(start)
        for dm in dms:
            robot.delta(dm)
        robot.observe()

    def physics_delta():
        robot.restore(start)
        for dm in dms:
            world.set_motor_speeds(12 * dm)

            def before(t, w=world):
                if t == 10:
                    w.stop()

            world.run(25, before)

    def bare_delta():
        robot.restore(start)
        space = world.space
        motors = world._motors
        for dm in dms:
            for m, v in zip(motors, dm):
                m.rate = -12.0 * float(v)
            for _ in range(10):
                space.step(world.dt)
            for m in motors:
                m.rate = 0.0
            for _ in range(15):
                space.step(world.dt)

    # absolute moves: count the steps ours takes, then step the bare space as many times
    robot.restore(start)
    goto_steps = [robot.goto(t).steps for t in targets]
    total_goto_steps = int(sum(goto_steps))

    def ours_goto():
        robot.restore(start)
        for t in targets:
            robot.goto(t)
        robot.observe()

    def bare_goto():
        robot.restore(start)
        space = world.space
        for m in world._motors:
            m.rate = 1.0
        for _ in range(total_goto_steps):
            space.step(world.dt)

    env = BimanualTorsoEnvironment(mode="delta", obj="box", random_state=0)
    cmds = env.random_motors(n_delta)

    def env_delta():
        env.reset()
        for m in cmds:
            env.update(m, reset=False)

    variants = [("ours_delta", ours_delta), ("physics_delta", physics_delta), ("bare_delta", bare_delta),
                ("ours_goto", ours_goto), ("bare_goto", bare_goto), ("env_delta", env_delta)]
    for _, fn in variants:
        fn()  # warm-up
    # round robin: every repeat runs each variant once, so that drifts of the machine's speed hit all alike
    times = {name: [] for name, _ in variants}
    for _ in range(repeats):
        for name, fn in variants:
            times[name].append(_median_time(fn, 1))
    results = {name: float(np.median(t)) for name, t in times.items()}

    def ratio(a, b):  # median over rounds of the ratio within a round: robust to the machine's speed drifts
        return float(np.median(np.array(times[a]) / np.array(times[b])))

    rows = [
        dict(benchmark="delta command (25 steps)", per_second=n_delta / results["ours_delta"],
             bare_per_second=n_delta / results["bare_delta"],
             ratio_vs_bare=ratio("ours_delta", "bare_delta"),
             physics_ratio_vs_bare=ratio("physics_delta", "bare_delta")),
        dict(benchmark="absolute move (mean %.0f steps)" % (total_goto_steps / n_goto),
             per_second=n_goto / results["ours_goto"], bare_per_second=n_goto / results["bare_goto"],
             ratio_vs_bare=ratio("ours_goto", "bare_goto"), physics_ratio_vs_bare=None),
        dict(benchmark="explauto env.update, delta mode", per_second=n_delta / results["env_delta"],
             bare_per_second=n_delta / results["bare_delta"],
             ratio_vs_bare=ratio("env_delta", "bare_delta"), physics_ratio_vs_bare=None),
    ]
    print("%-36s %12s %12s %10s %12s" % ("benchmark", "ours/s", "bare/s", "ours/bare", "physics/bare"))
    for r in rows:
        print("%-36s %12.0f %12.0f %10.2f %12s" % (
            r["benchmark"], r["per_second"], r["bare_per_second"], r["ratio_vs_bare"],
            "-" if r["physics_ratio_vs_bare"] is None else "%.2f" % r["physics_ratio_vs_bare"]))
    steps_per_s = 25 * n_delta / results["ours_delta"]
    print("ours: %.0f simulated steps/s = %.1fx real time (dt = 2 ms)" % (steps_per_s, steps_per_s * world.dt))
    return rows


if __name__ == "__main__":
    run()
