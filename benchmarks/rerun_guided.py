"""The guided controller's entries of a finished study, measured again with this code, into a copy of the study.

    python -m benchmarks.rerun_guided --study DIR --out NEWDIR [--check 2]

A change of the guided controller changes only its own entries of the task stages: its peg-in-hole
episodes on both placements (``tasks.<obj>.peg_in_hole.guided``, d = 0.2, and
``peg_in_hole_authors.<obj>.guided``, d = 0.4), its pull toward the body and the episode its animation
shows (``tasks.<obj>.guided_animation_episode``, not recorded here). This re-measures those on the maps the
study saved, with the targets and generators the stages use (:mod:`explauto_bimanual.task_stages`), and
writes ``NEWDIR/metrics.json`` (every other entry the study's own, and ``guided_rerun`` naming what was
re-measured) with links to the study's ``stages`` (whose maps :func:`~explauto_bimanual.multiseed.summarize`
reads), so that ``multiseed.summarize`` over such copies gives the summary of the study with the new
controller. It costs the guided controller's episodes only (the study's whole task stages also run the
paper's, single-arm, scripted and oracle controllers).

``--check K`` first replays the first K targets of every object and placement with the controller that made
the study (``GuidedController(**check_params)``, ``--check-params``: ``{}`` for a study made with this code,
``{"execution_model": false}`` for one made before the execution model, such as the five-seed run of commit
2af2712) and stops unless they equal the study's stored episodes: the harness reproduces the study's own
episodes before it measures new ones. A study made with the contact friction of 0.09 (up to commit ee59f04)
never passes it with this code's worlds (0.3): its maps were learned in another world, and new episodes on
them would mix the two.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
from typing import Any

import numpy as np

from benchmarks.controllers import study_context
from explauto_bimanual import controllers as C
from explauto_bimanual import task_stages
from explauto_bimanual import tasks as T
from explauto_bimanual._io import atomic_write_text
from explauto_bimanual.stages import StageContext, to_json

#: (metrics key, d, the stage's generator of targets, the stage's seed tag of the controllers' generators)
PLACEMENTS = (("tasks", 0.2, lambda seed: np.random.default_rng(seed), 5),
              ("peg_in_hole_authors", 0.4, lambda seed: np.random.default_rng([seed, 4]), 7))


def _plain(obj: Any) -> Any:
    """``obj`` as the study's JSON holds it (lists and Python numbers)."""
    return json.loads(json.dumps(obj, default=to_json))


def _pairs(ctx: StageContext, obj: str, d: float, rng: np.random.Generator) -> list[Any]:
    return [T.random_targets(ctx.cfg["task_targets"], rng, d=d) for _ in ctx.objects][ctx.objects.index(obj)]


def _episode(bbb: Any, controller: C.Controller, budget: int, pair: Any) -> T.TaskResult:
    start, target = pair
    return T.peg_in_hole(bbb, start, target, controller=controller, max_actions=budget)


def _stored(metrics: dict[str, Any], key: str, obj: str) -> dict[str, Any]:
    return metrics["tasks"][obj]["peg_in_hole"]["guided"] if key == "tasks" else metrics[key][obj]["guided"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", required=True, help="a finished study folder")
    ap.add_argument("--out", required=True, help="the folder of the copy (created)")
    ap.add_argument("--check", type=int, default=2, help="targets replayed with the study's controller first")
    ap.add_argument("--check-params", default="{}",
                    help="GuidedController parameters of the controller that made the study (JSON)")
    args = ap.parse_args(argv)
    ctx = study_context(args.study)
    metrics = json.load(open(os.path.join(args.study, "metrics.json")))
    seed, budget = ctx.seed, ctx.cfg["task_actions"]
    old = json.loads(args.check_params)
    for obj in ctx.objects:
        bbb, _ = task_stages._task_models(ctx, obj)
        for key, d, targets, tag in PLACEMENTS:
            pairs = _pairs(ctx, obj, d, targets(seed))
            stored = _stored(metrics, key, obj)["results"]
            for i in range(min(args.check, len(pairs))):
                again = _episode(bbb, C.GuidedController(random_state=np.random.default_rng([seed, tag, i]), **old),
                                 budget, pairs[i]).to_dict()
                if _plain(again) != stored[i]:
                    raise SystemExit("%s %s d=%.1f target %d: the replay %s differs from the study's %s"
                                     % (args.study, obj, d, i, _plain(again), stored[i]))
            new = T.summarize_results(task_stages.seeded_episodes(bbb, "guided", budget, [seed, tag], pairs))
            if key == "tasks":
                metrics["tasks"][obj]["peg_in_hole"]["guided"] = _plain(new)
                i = task_stages._first_success(new["results"])
                metrics["tasks"][obj]["guided_animation_episode"] = _plain(
                    task_stages.seeded_episode(bbb, "guided", budget, [seed, tag], pairs, i).to_dict())
                metrics["tasks"][obj]["pull_toward"]["guided"] = _plain(T.pull_toward_body(
                    bbb, max_actions=budget, controller="guided", random_state=np.random.default_rng([seed, 6])
                ).to_dict())
            else:
                metrics[key][obj]["guided"] = _plain(new)
            print("%s %s d=%.1f guided %.2f" % (args.study, obj, d, new["success_rate"]), flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip() or None
    metrics["guided_rerun"] = {"from": os.path.abspath(args.study), "commit": commit, "checked_targets": args.check,
                               "checked_with": old, "guided_params": C.GuidedController().get_params(),
                               "entries": ["tasks.<obj>.peg_in_hole.guided", "peg_in_hole_authors.<obj>.guided",
                                           "tasks.<obj>.pull_toward.guided", "tasks.<obj>.guided_animation_episode"]}
    os.makedirs(args.out, exist_ok=True)
    for name in ("stages", "study.json"):
        link = os.path.join(args.out, name)
        if not os.path.lexists(link):
            os.symlink(os.path.abspath(os.path.join(args.study, name)), link)
    atomic_write_text(os.path.join(args.out, "metrics.json"), json.dumps(metrics, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
