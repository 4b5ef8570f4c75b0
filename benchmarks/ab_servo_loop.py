"""The grasp reflex as one servo loop (the code) or as a ``track`` command per frame, in the same process.

    python -m benchmarks.ab_servo_loop [--experiment bbb|tasks] [--chunks 16]

Two copies of the same work (same seed): in the second, the reflex runs the loop that
:meth:`~explauto_bimanual.environments.BimanualTorso.servo_loop` documents as its equivalent (a ``track``
command per frame, which validates, engages and releases the servos at every frame). ``bbb`` and ``tasks``
are the work of ``benchmarks.ab_glance``. Both give the same results (checked here too); the result is the
median over chunks of the per-frame / servo-loop time ratio. This is the measurement behind the servo-loop row
of ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import statistics
import types
from typing import Any

from benchmarks.ab_glance import alternate


def _per_frame_run(self: Any, max_frames: int = 90, ini_far: float | None = None,
                   until_grasp: bool = True) -> tuple[int, bool]:
    ini = self.ini_far if ini_far is None else float(ini_far)
    robot = self.robot
    frames = 0
    obs = robot.glance()
    while frames < max_frames:
        robot.track(self.targets(obs, ini), self.control_period)
        frames += 1
        obs = robot.glance()
        if until_grasp and frames > self.min_frames and self.grasped(obs):
            return frames, True
    return frames, self.grasped(obs)


def _bbb(per_frame: bool) -> Any:
    from explauto_bimanual.experiments import BehaviorBasedBabbling

    xp = BehaviorBasedBabbling("box", pretrain_iterations=300, random_state=0, eval_every=0, progress=False)
    if per_frame:
        xp.reflex.run = types.MethodType(_per_frame_run, xp.reflex)
    return xp


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.ab_servo_loop")
    parser.add_argument("--experiment", choices=["bbb", "tasks"], default="bbb")
    parser.add_argument("--chunks", type=int, default=16)
    args = parser.parse_args(argv)
    times, same = alternate({"servo_loop": _bbb(False), "per_frame": _bbb(True)}, args.experiment, args.chunks)
    ratio = statistics.median([p / s for p, s in zip(times["per_frame"], times["servo_loop"])])
    print("%s: per-frame / servo-loop median chunk-time ratio %.3f (chunk seconds: servo loop %.2f, per frame %.2f);"
          " same results: %s" % (args.experiment, ratio, statistics.median(times["servo_loop"]),
                                 statistics.median(times["per_frame"]), same))
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
