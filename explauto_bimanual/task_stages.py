"""The study's task stages (:mod:`explauto_bimanual.stages`): peg-in-hole and the pull toward the body.

``tasks`` runs every controller of :mod:`explauto_bimanual.controllers` (and the
single arm) on this package's target placement (d = 0.2), pulls the object
toward the body, saves the first object's episodes for Fig. 8 and every object's
recorded guided episode for its animation;
``peg_in_hole_authors`` runs the same controllers on the authors' placement
(d = 0.4). Both read the maps the ``bimanual`` and ``events`` stages saved.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from explauto_bimanual._validation import check_int
from explauto_bimanual.artefacts import save_episode

if TYPE_CHECKING:
    from explauto_bimanual.experiments import BehaviorBasedBabbling
    from explauto_bimanual.stages import StageContext
    from explauto_bimanual.tasks import TaskResult

__all__ = ["CONTROLLER_LABELS", "TASK_CONTROLLERS", "peg_in_hole_authors", "seeded_episode", "seeded_episodes",
           "tasks"]


def _summary(result: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in result.items() if k != "results"}


def _summaries(peg: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per controller, its task summary; the guided controller's and the oracle's keep every episode's result
    (the report compares them target by target)."""
    return {k: v if k in ("guided", "oracle") else _summary(v) for k, v in peg.items()}


def _trained_bbb(study: StageContext, obj: str, **params: Any) -> BehaviorBasedBabbling:
    """A BehaviorBasedBabbling holding the bimanual and delta maps stage ``bimanual`` saved for ``obj`` (``params``:
    further constructor parameters, e.g. ``reflex_placement`` for a map learned with the other reflex)."""
    from explauto_bimanual.experiments import BehaviorBasedBabbling
    from explauto_bimanual.sensorimotor_models import SensoryMap

    d = study.path("stages", "bimanual")
    delta = {arm: os.path.join(d, "delta_%s_%s.npz" % (obj, arm)) for arm in ("left", "right")}
    trained = SensoryMap.load(os.path.join(d, "bimanual_%s.npz" % obj))
    # built with the saved map's own exploration noise (its state holds it; the tasks query it without noise)
    bbb = BehaviorBasedBabbling(obj, delta_maps=delta, random_state=study.seed, eval_every=0,
                                reacher_samples=study.cfg["reacher_samples"],
                                sigma_explo_ratio=trained.sigma_explo_ratio, progress=False, **params)
    bbb.bimanual.set_state(*trained.get_state())
    return bbb


def tasks(study: StageContext, obj: str) -> dict[str, Any]:
    """Peg-in-hole of ``obj`` by every controller (see :func:`_peg_in_hole`) and the pull toward the body (the
    paper's controller, the single arm, the guided one); the first object's episodes for Fig. 8 (``episode.npz``:
    a peg-in-hole episode of the paper's controller; ``pull_episode.npz``: its pull toward the body).

    When the scale's ``task_controllers`` include ``'guided'``, the guided controller's first successful
    peg-in-hole episode of ``obj`` (the first one if none succeeded) is run again, recorded, with the generator it
    had in the summary, so that it is that very episode: ``guided_episode_<obj>.npz``, and its result in the
    metrics as ``<obj>.guided_animation_episode``."""
    from explauto_bimanual import tasks as T

    c = study.cfg
    budget = c["task_actions"]
    # the objects' targets are consecutive draws of one generator
    rng = np.random.default_rng(study.seed)
    pairs = [T.random_targets(c["task_targets"], rng) for _ in study.objects][study.objects.index(obj)]
    bbb, maps = _task_models(study, obj)
    peg = _peg_in_hole(bbb, maps, pairs, budget, [study.seed, 5], c["oracle_targets"], c["task_controllers"])
    first = obj == study.objects[0]
    # the first object's pull is recorded for Fig. 8 (recording does not change an episode)
    pull_bi = T.pull_toward_body(bbb, max_actions=c["task_actions"], record=first)
    pull_single = T.pull_toward_body(bbb, method="single_arm", maps=maps,
                                     max_actions=c["task_actions"]) if maps else None
    pull_guided = T.pull_toward_body(bbb, max_actions=c["task_actions"], controller="guided",
                                     random_state=np.random.default_rng([study.seed, 6]))
    metrics: dict[str, Any] = {obj: {
        "peg_in_hole": dict(_summaries(peg), d=0.2),
        "pull_toward": {"bimanual": pull_bi.to_dict(),
                        "single_arm": None if pull_single is None else pull_single.to_dict(),
                        "guided": pull_guided.to_dict()}}}
    if first:
        save_episode(os.path.join(study.stage_dir("tasks"), "pull_episode.npz"), obj, pull_bi)
        # Fig. 8 and the animation show the first successful episode (see _first_success)
        start, target = pairs[_first_success(peg["bimanual"]["results"])]
        episode = T.peg_in_hole(bbb, start, target, max_actions=c["task_actions"], record=True)
        save_episode(os.path.join(study.stage_dir("tasks"), "episode.npz"), obj, episode)
        metrics["animation_episode"] = episode.to_dict()
    if "guided" in c["task_controllers"]:
        # the guided animation of obj: its first successful episode again, recorded (recording changes nothing)
        i = _first_success(peg["guided"]["results"])
        guided = seeded_episode(bbb, "guided", budget, [study.seed, 5], pairs, i, record=True)
        save_episode(os.path.join(study.stage_dir("tasks"), "guided_episode_%s.npz" % obj), obj, guided)
        metrics[obj]["guided_animation_episode"] = guided.to_dict()
    return metrics


def _first_success(results: Sequence[dict[str, Any]]) -> int:
    """The index of the first successful episode's result of ``results`` in which the controller acted (a target
    within the tolerances of its start is a success of no action); else of the first successful one; 0 when none
    succeeded."""
    return next((k for k, r in enumerate(results) if r["success"] and r["actions"] > 0),
                next((k for k, r in enumerate(results) if r["success"]), 0))


def _task_models(study: StageContext, obj: str) -> tuple[BehaviorBasedBabbling, dict[int, Any]]:
    """The trained bimanual experiment of ``obj`` and its hand maps f_6,0 / f_6,3 (for the single-arm pushes)."""
    from explauto_bimanual.experiments import EventLearner

    learner = EventLearner.load(study.path("stages", "events", "learner_%s.npz" % obj))
    return _trained_bbb(study, obj), {j: learner.pairs[(6, j)] for j in (0, 3) if (6, j) in learner.pairs}


#: The study's peg-in-hole controllers besides the paper's (``'bimanual'`` in the metrics) and the single arm.
TASK_CONTROLLERS = ("guided", "scripted", "oracle")

#: Every controller of the task stages' metrics with its name in the report and figures (``summary.json``
#: calls ``'bimanual'`` ``'paper'``).
CONTROLLER_LABELS = (("bimanual", "paper's greedy"), ("single_arm", "single arm"), ("guided", "guided"),
                     ("scripted", "scripted (no map)"), ("oracle", "oracle (look-ahead in the simulator)"))


def _peg_in_hole(bbb: BehaviorBasedBabbling, maps: dict[int, Any], pairs: list[Any], budget: int,
                 seed: list[int], oracle_targets: int, controllers: Sequence[str] = TASK_CONTROLLERS
                 ) -> dict[str, dict[str, Any]]:
    """Peg-in-hole on ``pairs`` by ``'bimanual'`` (the paper's greedy controller), ``'single_arm'`` and
    ``controllers`` (of :data:`TASK_CONTROLLERS`; the scale's ``task_controllers``); the oracle on the first
    ``oracle_targets`` pairs only (it simulates every candidate). The summaries keep each episode's result;
    target ``i`` of a seeded controller draws from ``default_rng(seed + [i])``."""
    from explauto_bimanual import tasks as T

    out = {"bimanual": T.evaluate_task(functools.partial(T.peg_in_hole, bbb, max_actions=budget), pairs),
           "single_arm": T.evaluate_task(functools.partial(T.single_arm_push, bbb, maps, max_actions=budget),
                                         pairs) if maps else {"success_rate": float("nan"), "n": 0}}
    for name in controllers:
        subset = pairs[:oracle_targets] if name == "oracle" else pairs
        out[name] = T.summarize_results(seeded_episodes(bbb, name, budget, seed, subset))
    return out


def seeded_episodes(bbb: BehaviorBasedBabbling, controller: str, budget: int, seed: list[int],
                    pairs: list[Any]) -> list[TaskResult]:
    """The peg-in-hole episodes of ``controller`` on ``pairs``, pair ``i`` drawing from ``default_rng(seed + [i])``."""
    return [seeded_episode(bbb, controller, budget, seed, pairs, i) for i in range(len(pairs))]


def seeded_episode(bbb: BehaviorBasedBabbling, controller: str, budget: int, seed: list[int], pairs: list[Any],
                   i: int, record: bool = False) -> TaskResult:
    """Episode ``i`` of :func:`seeded_episodes` (the same generator, ``default_rng(seed + [i])``): the same episode.

    Parameters
    ----------
    bbb, controller, budget, seed, pairs
        As :func:`seeded_episodes`.
    i : int
        The index of the pair in ``pairs``.
    record : bool, default=False
        Keep the episode's sensing (:func:`~explauto_bimanual.tasks.peg_in_hole`'s ``record``; it does not change
        the episode).
    """
    from explauto_bimanual import tasks as T

    i = check_int(i, "i", low=0, high=len(pairs) - 1, owner="seeded_episode")
    start, target = pairs[i]
    return T.peg_in_hole(bbb, start, target, controller=controller, max_actions=budget, record=record,
                         random_state=np.random.default_rng(seed + [i]))


def peg_in_hole_authors(study: StageContext, obj: str) -> dict[str, Any]:
    """Peg-in-hole of ``obj`` on the authors' target placement (``d = 0.4``: object-to-target displacements
    up to 1.2 per axis; stage ``tasks`` uses this package's d = 0.2), same controllers and success criterion."""
    from explauto_bimanual import tasks as T

    c = study.cfg
    rng = np.random.default_rng([study.seed, 4])  # the objects' targets are consecutive draws of this generator
    pairs = [T.random_targets(c["task_targets"], rng, d=0.4) for _ in study.objects][study.objects.index(obj)]
    peg = _peg_in_hole(*_task_models(study, obj), pairs, c["task_actions"], [study.seed, 7], c["oracle_targets"],
                       c["task_controllers"])
    return {obj: dict(_summaries(peg), d=0.4)}
