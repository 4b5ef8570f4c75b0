"""The grasp reflex's placement ('sides', the authors'; 'behind', ours) on small Behavior-Based Babbling runs.

    python -m benchmarks.reflex_placement [--objects box,circle,triangle] [--placements sides,behind]

For each object and placement: a ``BehaviorBasedBabbling(obj, pretrain_iterations=1200, random_state=0,
reflex_placement=P)`` run of 250 iterations, then

* peg-in-hole with the guided controller (40 actions, per-target seeds ``[0, i]``) on the same 20 targets
  ``tasks.random_targets(20, np.random.default_rng(0))`` (d = 0.2), its success rate over all targets and
  over those to be pushed away from the torso (dy > 0.1) or towards it (dy < -0.1);
* the bimanual map's share of tuples whose object moved away (Δy > 0.05) or towards the torso (Δy < -0.05);
* the reflex's drift: from each target's start pose, the object's displacement during the first grasp
  from rest and its y change over 5 release / re-grasp cycles (the regrasp of every action), and how often
  a grasp (both haptics at ``grasp_haptic``) was reached; the y change also for the starts near the torso
  (y < 1.1: every push-away target starts there, since start = (0, 1.2) - 2 r and target = (0, 1.2) + r)
  and far from it (y > 1.3).

Prints a table and writes ``benchmarks/results/reflex_placement.json`` (``--out``).

    python -m benchmarks.reflex_placement --study DIR[,DIR...] [--objects triangle] [--placements sides,behind]

measures instead at the scale of each study ``DIR`` (only its ``study.json`` is read: the scale, seed and
objects): Behaviour-Based Babbling built as its ``bimanual`` stage builds it (pretraining, iterations,
reacher samples, the object's seed, the evaluations: the authors' run inside the episodes), then the guided
controller as the task stages run it (see :func:`measure_study`; with ``sides`` the study's own episodes)
on the study's targets of both placements (d = 0.4, the authors'; d = 0.2, ours), with the success rates
over the targets above their start (pushed away from the torso) and below it. No drift. Writes
``benchmarks/results/reflex_placement_study.json`` unless ``--out`` says otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np

from explauto_bimanual import tasks as T
from explauto_bimanual.experiments import BehaviorBasedBabbling

OBJECTS = ("box", "circle", "triangle")
PLACEMENTS = ("sides", "behind")
#: |dy| of a target beyond which it counts as a push away (dy > 0) or a pull towards the torso (dy < 0).
DY = 0.1
#: Start poses nearer the torso than this (y) or farther than FAR_Y, for the drift's split.
NEAR_Y, FAR_Y = 1.1, 1.3


def drift(bbb: BehaviorBasedBabbling, starts: list[np.ndarray], cycles: int = 5) -> dict[str, Any]:
    """The reflex's effect on the object from each start pose (the robot's state is restored afterwards)."""
    robot, reflex = bbb.robot, bbb.reflex
    saved = robot.snapshot()
    first, regrasp, grasped, regrasped = [], [], 0, 0
    try:
        for start in starts:
            T._place(robot, start)  # the task episodes' start
            _, ok = reflex.run(max_frames=240)
            p0 = robot.object_pose()
            assert p0 is not None
            grasped += ok
            first.append(p0[:2] - start[:2])
            for _ in range(cycles):
                reflex.run(max_frames=6, ini_far=0.6, until_grasp=False)
                regrasped += reflex.run(max_frames=90)[1]
            p1 = robot.object_pose()
            assert p1 is not None
            regrasp.append(float(p1[1] - p0[1]))
    finally:
        robot.restore(saved)
    f, r = np.array(first), np.array(regrasp)
    y = np.array([s[1] for s in starts])
    near, far = y < NEAR_Y, y > FAR_Y
    return {"first_grasp_rate": grasped / len(starts), "regrasp_rate": regrasped / (cycles * len(starts)),
            "first_grasp_dy_mean": float(f[:, 1].mean()),
            "first_grasp_shift_mean": float(np.linalg.norm(f, axis=1).mean()),
            "regrasp_dy_mean": float(r.mean()), "regrasp_abs_dy_mean": float(np.abs(r).mean()),
            "regrasp_dy_near": float(r[near].mean()) if near.any() else None, "n_near": int(near.sum()),
            "regrasp_dy_far": float(r[far].mean()) if far.any() else None, "n_far": int(far.sum()),
            "cycles": cycles}


def measure(obj: str, placement: str, n_targets: int = 20, pretrain: int = 1200, iterations: int = 250,
            max_actions: int = 40) -> dict[str, Any]:
    t0 = time.perf_counter()
    bbb = BehaviorBasedBabbling(obj, pretrain_iterations=pretrain, random_state=0, eval_every=0, progress=False,
                                reflex_placement=placement)
    bbb.run(iterations)
    t_learn = time.perf_counter() - t0
    dv = np.asarray(bbb.bimanual.tuples()["target_vel"], dtype=float).reshape(-1, 2)
    pairs = T.random_targets(n_targets, np.random.default_rng(0))
    t1 = time.perf_counter()
    results = [T.peg_in_hole(bbb, s, g, controller="guided", max_actions=max_actions,
                             random_state=np.random.default_rng([0, i])) for i, (s, g) in enumerate(pairs)]
    t_tasks = time.perf_counter() - t1
    dy = np.array([g[1] - s[1] for s, g in pairs])
    ok = np.array([r.success for r in results], dtype=float)
    away, toward = dy > DY, dy < -DY
    t2 = time.perf_counter()
    d = drift(bbb, [s for s, _ in pairs])
    return {"object": obj, "placement": placement, "tuples": bbb.bimanual.size(),
            "tuples_away": float(np.mean(dv[:, 1] > 0.05)), "tuples_toward": float(np.mean(dv[:, 1] < -0.05)),
            "success": float(ok.mean()), "n": len(pairs),
            "success_away": float(ok[away].mean()) if away.any() else None, "n_away": int(away.sum()),
            "success_toward": float(ok[toward].mean()) if toward.any() else None, "n_toward": int(toward.sum()),
            "position_error_mean": float(np.mean([r.position_error for r in results])),
            "drift": d, "seconds": {"learn": t_learn, "tasks": t_tasks, "drift": time.perf_counter() - t2}}


def measure_study(study: str, obj: str, placement: str) -> dict[str, Any]:
    """:func:`measure`'s learning at the scale of the study ``study`` (its ``study.json``), then its task episodes.

    The map and the delta maps are learned as stage ``bimanual`` learns them; the episodes run on a
    BehaviorBasedBabbling rebuilt from them as the task stages rebuild theirs
    (``task_stages._trained_bbb``: its reachers drawn from the study's seed), with ``placement``'s reflex. For
    ``'sides'`` the episodes are then the study's own (the same success rates as its ``metrics.json``).
    """
    import dataclasses
    import tempfile

    from benchmarks.controllers import PLACEMENTS as STUDY_PLACEMENTS
    from benchmarks.controllers import _pairs, study_context
    from explauto_bimanual import task_stages
    from explauto_bimanual.stages import AUTHORS_EVAL_EVERY, AUTHORS_EVAL_MAGNITUDE

    ctx = study_context(study)
    c = ctx.cfg
    t0 = time.perf_counter()
    xp = BehaviorBasedBabbling(obj, pretrain_iterations=c["cgb_arm"], random_state=ctx.seed + ctx.objects.index(obj),
                               eval_every=max(1, c["bbb"][obj] // 8), authors_eval_every=AUTHORS_EVAL_EVERY,
                               authors_eval_magnitude=AUTHORS_EVAL_MAGNITUDE, reacher_samples=c["reacher_samples"],
                               progress=False, reflex_placement=placement)
    xp.run(c["bbb"][obj])
    dv = np.asarray(xp.bimanual.tuples()["target_vel"], dtype=float).reshape(-1, 2)
    out: dict[str, Any] = {"object": obj, "placement": placement, "seed": ctx.seed, "scale": ctx.scale,
                           "tuples": xp.bimanual.size(), "tuples_away": float(np.mean(dv[:, 1] > 0.05)),
                           "tuples_toward": float(np.mean(dv[:, 1] < -0.05)),
                           "seconds": {"learn": time.perf_counter() - t0}}
    with tempfile.TemporaryDirectory() as tmp:
        maps = os.path.join(tmp, "stages", "bimanual")
        os.makedirs(maps)
        xp.bimanual.save(os.path.join(maps, "bimanual_%s.npz" % obj))
        for arm, model in xp.delta_models.items():
            model.save(os.path.join(maps, "delta_%s_%s.npz" % (obj, arm)))
        bbb = task_stages._trained_bbb(dataclasses.replace(ctx, out=tmp), obj, reflex_placement=placement)
    for name, d, tag in STUDY_PLACEMENTS:
        t1 = time.perf_counter()
        pairs = _pairs(ctx, obj, d)
        results = task_stages.seeded_episodes(bbb, "guided", c["task_actions"], [ctx.seed, tag], pairs)
        ok = np.array([r.success for r in results], dtype=float)
        away = np.array([g[1] > s[1] for s, g in pairs])
        out[name] = {"d": d, "success": float(ok.mean()), "n": len(pairs),
                     "success_away": float(ok[away].mean()) if away.any() else None, "n_away": int(away.sum()),
                     "success_toward": float(ok[~away].mean()) if (~away).any() else None,
                     "n_toward": int((~away).sum()),
                     "position_error_mean": float(np.mean([r.position_error for r in results])),
                     "angle_error_mean": float(np.mean([r.angle_error for r in results]))}
        out["seconds"][name] = time.perf_counter() - t1
    return out


def _study_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per object, placement and target placement: the success rate's mean and 95 % interval over the seeds, and
    the counts of solved targets above and below their start."""
    from explauto_bimanual.multiseed import ci95

    out: dict[str, Any] = {}
    for key in sorted({(r["object"], r["placement"]) for r in rows}):
        group = [r for r in rows if (r["object"], r["placement"]) == key]
        for name in ("d04", "d02"):
            mean, ci = ci95([r[name]["success"] for r in group])
            out["%s.%s.%s" % (key[0], key[1], name)] = {
                "seeds": [r["seed"] for r in group], "per_seed": [r[name]["success"] for r in group],
                "mean": mean, "ci95": ci,
                "solved_away": int(sum(round(r[name]["success_away"] * r[name]["n_away"]) for r in group
                                       if r[name]["success_away"] is not None)),
                "n_away": int(sum(r[name]["n_away"] for r in group)),
                "solved_toward": int(sum(round(r[name]["success_toward"] * r[name]["n_toward"]) for r in group
                                         if r[name]["success_toward"] is not None)),
                "n_toward": int(sum(r[name]["n_toward"] for r in group))}
    return out


def _study_main(args: argparse.Namespace) -> int:
    rows = []
    print("| seed | object | placement | tuples Δy > 0.05 / < -0.05 | placement of targets | success | targets "
          "above their start (n) | below (n) |")
    print("|---|---|---|---|---|---|---|---|")
    for study in args.study.split(","):
        for obj in args.objects.split(","):
            for placement in args.placements.split(","):
                r = measure_study(study, obj, placement)
                rows.append(r)
                for name in ("d04", "d02"):
                    m = r[name]
                    print("| %d | %s | %s | %.3f / %.3f | d = %.1f | %.2f | %s (%d) | %s (%d) |" % (
                        r["seed"], obj, placement, r["tuples_away"], r["tuples_toward"], m["d"], m["success"],
                        _fmt(m["success_away"]), m["n_away"], _fmt(m["success_toward"]), m["n_toward"]), flush=True)
    summary = _study_summary(rows)
    for key, v in summary.items():
        print("%s: %.3f %s over seeds %s; above their start %d / %d, below %d / %d" % (
            key, v["mean"], v["ci95"], v["seeds"], v["solved_away"], v["n_away"], v["solved_toward"], v["n_toward"]))
    from benchmarks.controllers import save_json
    save_json(args.out or os.path.join(os.path.dirname(__file__), "results", "reflex_placement_study.json"),
              {"config": {"studies": [os.path.abspath(s) for s in args.study.split(",")], "controller": "guided"},
               "summary": summary, "rows": rows})
    return 0


def _fmt(v: float | None) -> str:
    return "-" if v is None else "%.2f" % v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--objects", default=",".join(OBJECTS))
    ap.add_argument("--placements", default=",".join(PLACEMENTS))
    ap.add_argument("--targets", type=int, default=20)
    ap.add_argument("--pretrain", type=int, default=1200)
    ap.add_argument("--iterations", type=int, default=250)
    ap.add_argument("--study", default=None, help="study folders, comma-separated: their study.json's scale, seed "
                    "and objects (--targets, --pretrain and --iterations are then the study's)")
    ap.add_argument("--out", default=None, help="the results file (default: benchmarks/results/"
                    "reflex_placement.json, with --study reflex_placement_study.json)")
    args = ap.parse_args(argv)
    if args.study:
        return _study_main(args)
    args.out = args.out or os.path.join(os.path.dirname(__file__), "results", "reflex_placement.json")
    rows = []
    print("| object | placement | success | dy > 0.1 (n) | dy < -0.1 (n) | tuples Δy > 0.05 / < -0.05 | "
          "first grasp dy | y change over 5 regrasps: mean / mean abs / starts y < 1.1 / y > 1.3 | "
          "grasp / regrasp rate |")
    print("|---|---|---|---|---|---|---|---|---|")
    for obj in args.objects.split(","):
        for placement in args.placements.split(","):
            r = measure(obj, placement, args.targets, args.pretrain, args.iterations)
            rows.append(r)
            d = r["drift"]
            print("| %s | %s | %.2f | %s (%d) | %s (%d) | %.3f / %.3f | %+.3f | %+.3f / %.3f / %s / %s | "
                  "%.2f / %.2f |" % (
                      obj, placement, r["success"], _fmt(r["success_away"]), r["n_away"], _fmt(r["success_toward"]),
                      r["n_toward"], r["tuples_away"], r["tuples_toward"], d["first_grasp_dy_mean"],
                      d["regrasp_dy_mean"], d["regrasp_abs_dy_mean"], _fmt(d["regrasp_dy_near"]),
                      _fmt(d["regrasp_dy_far"]), d["first_grasp_rate"], d["regrasp_rate"]), flush=True)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump({"config": {"pretrain_iterations": args.pretrain, "iterations": args.iterations,
                              "targets": args.targets, "d": 0.2, "controller": "guided", "max_actions": 40,
                              "random_state": 0, "dy_threshold": DY}, "rows": rows}, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
