"""Iterations per second of the three algorithms at realistic sizes, and where the time goes.

Each algorithm is warmed up to a realistic model size, then a window of
iterations is timed and profiled (cProfile); time is attributed by source file:

* physics: pymunk and the world modules of ``environments/`` (``world.py``, ``torso_world.py``,
  ``pusher_world.py``, ``body_io.py``, ``batch_io.py``);
* sensing: ``environments/sensing.py`` (SIP signals, haptics, events);
* model queries: ``sensorimotor_models``, ``interest_models``, scipy's kd-trees;
* control/other: everything else (controllers, reflex, experiment logic, numpy glue).
"""

from __future__ import annotations

import cProfile
import pstats
import time

from explauto_bimanual.experiments import BehaviorBasedBabbling, ContextGoalBabbling, EventBasedLearning

_PHYSICS = tuple("environments/%s.py" % m for m in ("world", "torso_world", "pusher_world", "body_io", "batch_io"))


def _category(filename):
    f = filename.replace("\\", "/")
    if "pymunk" in f or f.endswith(_PHYSICS) or "cpSpace" in f or "_chipmunk" in f:
        return "physics"
    if f.endswith("environments/sensing.py"):
        return "sensing"
    if "sensorimotor_models" in f or "interest_models" in f or "scipy/spatial" in f or "cKDTree" in f \
            or "_ckdtree" in f:
        return "models"
    return "other"


def _profile(fn):
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    stats = pstats.Stats(prof)
    shares = {"physics": 0.0, "sensing": 0.0, "models": 0.0, "other": 0.0}
    for (filename, _, name), (_, _, tottime, _, _) in stats.stats.items():
        key = filename if filename != "~" else name
        shares[_category(key)] += tottime
    total = sum(shares.values()) or 1.0
    return {k: v / total for k, v in shares.items()}


def run(quick=False):
    cases = [
        ("ContextGoalBabbling", lambda: ContextGoalBabbling(random_state=0, eval_every=0, progress=False),
         300 if quick else 2000, 200 if quick else 500),
        ("EventBasedLearning", lambda: EventBasedLearning("box", random_state=0, eval_every=0, progress=False),
         50 if quick else 300, 30 if quick else 100),
        ("BehaviorBasedBabbling", lambda: BehaviorBasedBabbling("box", random_state=0, eval_every=0, progress=False,
                                                                pretrain_iterations=300 if quick else 2500),
         20 if quick else 150, 20 if quick else 60),
    ]
    rows = []
    print("%-24s %10s %12s %9s %9s %9s %9s" % ("algorithm", "warm-up", "iter/s", "physics", "sensing", "models",
                                               "other"))
    for name, make, warm, window in cases:
        xp = make()
        xp.run(warm)
        t0 = time.perf_counter()
        xp.run(warm + window)
        rate = window / (time.perf_counter() - t0)
        shares = _profile(lambda xp=xp, n=warm + 2 * window: xp.run(n))
        rows.append(dict(algorithm=name, warmup_iterations=warm, iterations_per_second=rate, **shares))
        print("%-24s %10d %12.1f %8.0f%% %8.0f%% %8.0f%% %8.0f%%" % (name, warm, rate, 100 * shares["physics"],
                                                                    100 * shares["sensing"], 100 * shares["models"],
                                                                    100 * shares["other"]))
    return rows


if __name__ == "__main__":
    run()
