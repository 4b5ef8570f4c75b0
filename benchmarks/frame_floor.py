"""What a grasp-reflex frame costs, against the part of it that no batching across episodes could share.

    python -m benchmarks.frame_floor [--object box] [--frames 150] [--rounds 15]

A reflex frame (:meth:`~explauto_bimanual.environments.BimanualTorso.servo_loop` under
:class:`~explauto_bimanual.experiments.GraspReflex`) is, per robot: two physics steps with their recording
and the servos retargeted (the world's own work), then the glance (SIP positions, haptics) and the rule
with its two reacher lookups (numpy on a few numbers). A design that ran many episodes in lockstep could
compute the second half for all of them in one set of numpy calls; the first half stays per robot. This
measures both halves on the same frames: the reflex from rest as the tasks' initial grasp starts it
(``until_grasp=False``, a fixed number of frames), then the same joint targets replayed with only the
stepping, recording and retargeting. The ratio is the most any such redesign could buy on reflex frames.
Medians of ``--rounds`` alternating rounds; the numbers are for ``docs/benchmarks.md``, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np


def _bbb(obj: str) -> Any:
    from explauto_bimanual.experiments import BehaviorBasedBabbling

    return BehaviorBasedBabbling(obj, pretrain_iterations=300, random_state=0, eval_every=0, progress=False)


def _setup(robot: Any, state: Any) -> None:
    """The world rebuilt from ``state``, then the task episodes' start (:func:`explauto_bimanual.tasks._place`:
    rest, the object placed, the world rebuilt again), so that every round starts from the same world."""
    from explauto_bimanual import tasks

    robot.restore(state)
    tasks._place(robot, np.array([0.0, 1.3, 0.0]))


def full_frames(bbb: Any, state: Any, frames: int) -> tuple[float, list[np.ndarray], np.ndarray]:
    """Seconds per frame of the reflex, the joint targets it set at each frame and the joint angles after."""
    robot, reflex = bbb.robot, bbb.reflex
    _setup(robot, state)
    targets: list[np.ndarray] = []
    rule = reflex.targets

    def recorded(obs: Any, ini_far: float, joints: Any = None) -> np.ndarray:
        q = rule(obs, ini_far, joints)
        targets.append(q.copy())
        return q

    reflex.targets = recorded  # an instance attribute over the method, removed below
    try:
        t0 = time.perf_counter()
        n, _ = reflex.run(max_frames=frames, until_grasp=False)
        dt = time.perf_counter() - t0
    finally:
        del reflex.targets
    return dt / n, targets, robot.joint_angles().copy()


def world_frames(bbb: Any, state: Any, targets: list[np.ndarray], period: int) -> tuple[float, np.ndarray]:
    """Seconds per frame of the same targets with only the stepping, recording and servo retargeting, and the
    joint angles after."""
    robot = bbb.robot
    world = robot.world
    joints = np.arange(robot.n_joints)
    targets = [np.clip(q, world.joint_mins, world.joint_maxs) for q in targets]  # as the servo loop clips them
    _setup(robot, state)
    # servo_loop's own loop (a command, the servos engaged once, retargeted per frame) without the glance and the
    # rule; main checks that the arms end where the reflex left them
    robot._begin_command()
    world.engage_servos(joints, targets[0])
    try:
        t0 = time.perf_counter()
        for q in targets[1:]:
            robot._run(period)
            world.retarget_servos(joints, q)
        robot._run(period)
        dt = time.perf_counter() - t0
    finally:
        world.release_servos()
        world.stop()
    robot.observe()  # the pending sensing processed, as the reflex's command ends
    return dt / len(targets), robot.joint_angles().copy()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--object", default="box", choices=("box", "circle", "triangle"))
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args(argv)
    bbb = _bbb(args.object)
    state = bbb.robot.snapshot()
    full, world, same = [], [], True
    for _ in range(args.rounds):
        f, targets, q_full = full_frames(bbb, state, args.frames)
        w, q_world = world_frames(bbb, state, targets, bbb.reflex.control_period)
        full.append(f)
        world.append(w)
        same &= bool(np.array_equal(q_full, q_world))
    f, w = statistics.median(full), statistics.median(world)
    print("the replay moved the arms exactly as the reflex did: %s" % same)
    if not same:
        print("the replay is not the reflex's frames: its times do not measure their per-robot part")
        return 1
    print("reflex frame %.1f us; its stepping, recording and retargeting alone %.1f us (%.0f %%); "
          "ratio %.2f" % (1e6 * f, 1e6 * w, 100 * w / f, f / w))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
