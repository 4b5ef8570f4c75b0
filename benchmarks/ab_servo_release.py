"""Iterations per second with the servo release applied lazily (the code) or at once, in the same process.

    python -m benchmarks.ab_servo_release [--experiment bbb|ebl] [--chunks 16]

Two copies of the same experiment (same seed). In the second, every torso
world swaps its constraints back as soon as ``release_servos`` is called,
which is what the lazy release saves. They advance in alternating chunks;
the result is the median over chunks of the eager / lazy time ratio. This is
the measurement behind the lazy-release row of ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable
from typing import Any

from explauto_bimanual.environments.torso_world import TorsoWorld


def _experiments() -> dict[str, tuple[Callable[[], Any], int]]:
    from explauto_bimanual.experiments import BehaviorBasedBabbling, EventBasedLearning

    return {"bbb": (lambda: BehaviorBasedBabbling("box", pretrain_iterations=300, random_state=0, eval_every=0,
                                                  progress=False), 10),
            "ebl": (lambda: EventBasedLearning("box", random_state=0, eval_every=0, progress=False), 30)}


def _eager(world: TorsoWorld) -> None:
    """Make ``world`` swap the constraints back at every release."""
    def release() -> None:
        TorsoWorld.release_servos(world)
        if world._release_pending:
            world._set_engaged(frozenset())
    world.release_servos = release  # type: ignore[method-assign]


def _build(make: Callable[[], Any], lazy: bool) -> Any:
    before = {id(o) for o in gc.get_objects() if isinstance(o, TorsoWorld)}
    xp = make()
    if not lazy:
        for o in gc.get_objects():
            if isinstance(o, TorsoWorld) and id(o) not in before:
                _eager(o)
    return xp


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.ab_servo_release")
    parser.add_argument("--experiment", choices=["bbb", "ebl"], default="bbb")
    parser.add_argument("--chunks", type=int, default=16)
    args = parser.parse_args(argv)
    make, per_chunk = _experiments()[args.experiment]
    xps = {"lazy": _build(make, True), "eager": _build(make, False)}
    times: dict[str, list[float]] = {k: [] for k in xps}
    for c in range(args.chunks):
        for k in (("lazy", "eager") if c % 2 == 0 else ("eager", "lazy")):
            t = time.perf_counter()
            xps[k].run((c + 1) * per_chunk)  # run(n): n iterations in total
            times[k].append(time.perf_counter() - t)
    ratio = statistics.median([a / b for a, b in zip(times["eager"], times["lazy"])])
    rates = {k: round(per_chunk / statistics.median(v), 1) for k, v in times.items()}
    print("%s: eager / lazy median chunk-time ratio %.3f; iterations/s %s" % (args.experiment, ratio, rates))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
