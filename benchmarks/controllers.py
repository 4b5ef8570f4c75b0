"""The task controllers on a finished study's learned maps, on the study's own targets and seeds.

    python -m benchmarks.controllers --study DIR [--objects box,circle] [--controllers guided,scripted,oracle]
                                     [--oracle-targets N]

Runs the peg-in-hole code of the study's task stages (:mod:`explauto_bimanual.task_stages`: the same
targets, per-target seeds, budget and oracle subset) with the chosen controllers on the maps the
study ``DIR`` saved (stages ``bimanual`` and ``events``), on both placements (d = 0.4, the authors';
d = 0.2, ours), and prints the success rates beside the paper's controller and the single arm from the
study's ``metrics.json`` where it has them. It re-measures a study made before a controller existed
without re-running its learning. ``--oracle-targets`` runs the oracle on the first N targets instead of the
study's subset (its first targets are the study's own episodes: target ``i`` draws from its own generator).
Results go to ``benchmarks/results/controllers.json`` (``--out``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np

from explauto_bimanual import task_stages
from explauto_bimanual import tasks as T
from explauto_bimanual.stages import StageContext
from explauto_bimanual.study import OBJECTS, SCALES

PLACEMENTS = (("d04", 0.4, 7), ("d02", 0.2, 5))  # (name, d, the stage's seed tag)


def _pairs(ctx: StageContext, obj: str, d: float) -> list[Any]:
    """The targets stage ``peg_in_hole_authors`` (d = 0.4) or ``tasks`` (d = 0.2) draws for ``obj``."""
    n = ctx.cfg["task_targets"]
    rng = np.random.default_rng([ctx.seed, 4]) if d == 0.4 else np.random.default_rng(ctx.seed)
    return [T.random_targets(n, rng, d=d) for _ in ctx.objects][ctx.objects.index(obj)]


def save_json(path: str, data: Any) -> None:
    """Write a benchmark's results to ``path`` (its folder made if need be)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(data, f, indent=2)


def study_context(study: str) -> StageContext:
    """The stages' context of the finished study folder ``study`` (from its ``study.json``), without progress bars."""
    info = json.load(open(os.path.join(study, "study.json")))
    return StageContext(out=study, scale=info["scale"], seed=info["seed"], cfg=dict(SCALES[info["scale"]]),
                        objects=tuple(info.get("objects", OBJECTS)), bbb_delta=info.get("bbb_delta", "grasp_region"),
                        n_neighbors=info.get("n_neighbors", 3), progress=False)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", required=True, help="a finished study folder")
    ap.add_argument("--objects", default=None, help="comma-separated (default: the study's)")
    ap.add_argument("--controllers", default=",".join(task_stages.TASK_CONTROLLERS))
    ap.add_argument("--oracle-targets", type=int, default=None,
                    help="the oracle's targets (default: the study's scale's oracle_targets)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "controllers.json"))
    args = ap.parse_args(argv)
    ctx = study_context(args.study)
    n_oracle = ctx.cfg["oracle_targets"] if args.oracle_targets is None else args.oracle_targets
    if not 1 <= n_oracle <= ctx.cfg["task_targets"]:
        ap.error("--oracle-targets: must lie in 1..%d (the study's targets per placement), got %d"
                 % (ctx.cfg["task_targets"], n_oracle))
    objects = args.objects.split(",") if args.objects else list(ctx.objects)
    controllers = args.controllers.split(",")
    unknown = sorted(set(controllers) - set(task_stages.TASK_CONTROLLERS))
    if unknown:
        ap.error("--controllers: unknown %s (known: %s)" % (unknown, ", ".join(task_stages.TASK_CONTROLLERS)))
    metrics = json.load(open(os.path.join(args.study, "metrics.json")))
    results: dict[str, Any] = {"study": os.path.abspath(args.study), "scale": ctx.scale, "seed": ctx.seed,
                               "oracle_targets": n_oracle, "rates": {}}
    print("| object | placement | paper's greedy | single arm | " + " | ".join(controllers) + " |")
    print("|---|---|---|---|" + "---|" * len(controllers))
    for obj in objects:
        bbb, maps = task_stages._task_models(ctx, obj)
        for name, d, tag in PLACEMENTS:
            pairs = _pairs(ctx, obj, d)
            stored = (metrics.get("peg_in_hole_authors", {}).get(obj) if d == 0.4 else
                      (metrics.get("tasks", {}).get(obj) or {}).get("peg_in_hole")) or {}
            rates: dict[str, Any] = {k: (stored.get(k) or {}).get("success_rate") for k in ("bimanual", "single_arm")}
            for c in controllers:
                subset = pairs[:n_oracle] if c == "oracle" else pairs
                t0 = time.perf_counter()
                summary = T.summarize_results(task_stages.seeded_episodes(bbb, c, ctx.cfg["task_actions"],
                                                                          [ctx.seed, tag], subset))
                rates[c] = summary["success_rate"]
                rates[c + "_n"] = summary["n"]
                ok = np.array([r["success"] for r in summary["results"]], dtype=bool)
                away = np.array([g[1] > s[1] for s, g in subset])  # targets above their start: push away
                rates[c + "_away"] = [int(ok[away].sum()), int(away.sum())]  # [solved, of]
                rates[c + "_toward"] = [int(ok[~away].sum()), int((~away).sum())]
                rates[c + "_seconds"] = time.perf_counter() - t0
            results["rates"]["%s.%s" % (obj, name)] = rates
            print("| %s | %s | %s |" % (obj, name, " | ".join(
                "-" if rates.get(k) is None else "%.2f" % rates[k] for k in ["bimanual", "single_arm"] + controllers)),
                flush=True)
    save_json(args.out, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
