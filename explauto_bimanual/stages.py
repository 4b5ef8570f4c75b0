"""The stages of the study (:mod:`explauto_bimanual.study`): each runs its experiments and saves what they learned.

A stage is a function of a :class:`StageContext` (the study's folder, scale, seed...):
it writes its artefacts under ``stages/<name>/`` (the experiments' checkpoint
folders, the learned maps as ``.npz``, the task episode) and returns its metrics
(JSON-able), which the study saves as ``stages/<name>/done.json``. No stage draws:
the figures are made from these artefacts by :mod:`explauto_bimanual.reporting`.

1. ``delta_maps`` -- Context Goal Babbling of the two-arm delta map (Fig. 4e) and of
   each arm's (used by the bimanual controller);
2. ``absolute_map`` -- goal babbling of the absolute map (Fig. 4d) and examples of its reaching (Fig. 4a-c);
3. ``events`` -- Event-Based Learning during object play, per object: the object
   maps f_{6,j}, f_{7,j}, two-point maps, reachability maps (Fig. 3);
4. ``pusher`` -- systematic pushes of the mobile pusher, per object (Fig. 6 right);
5. ``affordances`` -- AGs (Figs. 5-6) validated against executed probes, motor equivalence;
6. ``bimanual`` -- Behavior-Based Babbling per object (Fig. 7);
7. ``tasks`` -- peg-in-hole and pull-toward success rates, bimanual vs single arm,
   and the episodes shown in Fig. 8 (a peg-in-hole, with its animation, and the pull toward
   the body); ``peg_in_hole_authors`` -- the same peg-in-hole on the authors' target
   placement (d = 0.4);
8. ``transfer`` -- a longer forearm: motor maps must be relearned, sensory maps hold.

A stage is done in parts (:func:`stage_parts`: one per object, or the three delta
maps), each an independent job (:mod:`explauto_bimanual.jobs`) that reads only
files of the stages it depends on (:func:`part_deps`) and saves its metrics as
``stages/<name>/parts/<part>.json``; the stage's metrics are the parts' merged.
Every part seeds its own generators, so the metrics do not depend on how many
parts run at once or in which order.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from explauto_bimanual._io import atomic_write_text, load_json
from explauto_bimanual.artefacts import EPISODE_FORMAT, load_episode, save_episode, save_reaching
from explauto_bimanual.task_stages import peg_in_hole_authors, tasks

if TYPE_CHECKING:
    from explauto_bimanual.experiments import BehaviorBasedBabbling, BimanualExperiment

__all__ = ["AG_POSITIONS", "DEPENDS", "EPISODE_FORMAT", "REACHING_EXAMPLES", "STAGES", "StageContext", "curve_ends",
           "load_episode", "part_cost", "part_deps", "run_experiment", "run_part", "run_stage", "save_episode",
           "stage_parts", "to_json"]

STAGES = ("delta_maps", "absolute_map", "events", "pusher", "affordances", "bimanual", "tasks", "peg_in_hole_authors",
          "transfer")

#: Stages done as one part per object.
PER_OBJECT = ("events", "pusher", "bimanual", "tasks", "peg_in_hole_authors")

#: The stages whose files each stage reads (Behaviour-Based Babbling also reads stage 1's
#: maps with ``bbb_delta='workspace'``).
DEPENDS: dict[str, tuple[str, ...]] = {"affordances": ("events", "pusher"), "tasks": ("bimanual", "events"),
                                       "peg_in_hole_authors": ("bimanual", "events"),
                                       "transfer": ("delta_maps", "events")}


@dataclass(frozen=True)
class StageContext:
    """What a stage needs of its study (picklable, so that parts run in worker processes).

    ``cfg`` is the scale's row of :data:`~explauto_bimanual.study.SCALES`.
    """

    out: str
    scale: str
    seed: int
    cfg: dict[str, Any] = field(hash=False)
    objects: tuple[str, ...]
    bbb_delta: str = "grasp_region"
    n_neighbors: int = 3
    progress: bool | None = None

    def path(self, *parts: str) -> str:
        """The path of ``parts`` inside the output directory."""
        return os.path.join(self.out, *parts)

    def stage_dir(self, name: str) -> str:
        """``stages/<name>`` of the output directory, created if absent: where stage ``name`` saves."""
        d = self.path("stages", name)
        os.makedirs(d, exist_ok=True)
        return d

#: The authors' in-episode evaluation of Behaviour-Based Babbling (Fig. 7d) in the study: one evaluation
#: action after every 2 training actions (the authors logged 2880 entries beside 5740 training actions), goals
#: of 0.1 per action (the authors' 0.2 in their velocity units; see docs/fidelity.md).
AUTHORS_EVAL_EVERY = 2
AUTHORS_EVAL_MAGNITUDE = 0.1

#: How many goal pairs of the end-effectors stage ``absolute_map`` reaches with the learned map for Fig. 4a-c.
REACHING_EXAMPLES = 3

#: Object positions of Fig. 5's AGs and of their validation by executed pushes.
AG_POSITIONS = ((0.0, 1.0, 0.0), (0.5, 1.0, 0.0))


def run_experiment(make: Callable[..., BimanualExperiment], directory: str, n_iter: int,
                   progress: bool | None) -> BimanualExperiment:
    """Run ``make(checkpoint_dir=directory)`` for ``n_iter`` iterations, or resume the run found in ``directory``."""
    from explauto_bimanual.experiments import BimanualExperiment

    if os.path.exists(os.path.join(directory, "config.json")):
        xp = BimanualExperiment.resume(directory, progress=progress)
    else:
        xp = make(checkpoint_dir=directory)
    xp.run(n_iter)
    return xp


def stage_parts(study: StageContext, name: str) -> tuple[str, ...]:
    """The parts stage ``name`` is done in: the objects, the delta maps' four runs, the absolute map's two, or
    ``('all',)``."""
    if name in PER_OBJECT:
        return study.objects
    return {"delta_maps": ("both", "both_authors", "left", "right"), "absolute_map": ("reachable", "authors")
            }.get(name, ("all",))


def part_deps(study: StageContext, name: str, part: str) -> list[tuple[str, str]]:
    """The ``(stage, part)`` whose files part ``part`` of stage ``name`` reads.

    A part of a per-object stage reads the same object's part of a per-object
    stage it depends on, and every part of the others.
    """
    needs = DEPENDS.get(name, ())
    if name == "bimanual" and study.bbb_delta == "workspace":
        needs = ("delta_maps",)
    out = []
    for dep in needs:
        if name in PER_OBJECT and dep in PER_OBJECT:
            out.append((dep, part))
        else:  # (the delta maps' 'both_authors' run only evaluates: nothing reads its files)
            out.extend((dep, p) for p in stage_parts(study, dep) if (dep, p) != ("delta_maps", "both_authors"))
    return out


def part_cost(study: StageContext, name: str, part: str) -> float:
    """Rough seconds of a part on a 2-core x86 machine (only orders the jobs: the longest chains start first)."""
    c = study.cfg
    per_object = {"events": 0.007 * c["ebl"].get(part, 0) if name == "events" else 0.0,
                  "pusher": 0.005 * c["pusher"],
                  "bimanual": 0.03 * c["bbb"].get(part, 0) + 0.004 * c["cgb_arm"] if name == "bimanual" else 0.0,
                  "tasks": 0.04 * c["task_targets"] * c["task_actions"],
                  "peg_in_hole_authors": 0.035 * c["task_targets"] * c["task_actions"]}
    if name in per_object:
        return per_object[name]
    return {"delta_maps": 0.006 * (c["cgb"] if part.startswith("both") else c["cgb_arm"]),
            "absolute_map": 0.01 * c["agb"],
            "affordances": 2.0, "transfer": 0.004 * c["transfer_cgb"]}[name]


def part_file(study: StageContext, name: str, part: str) -> str:
    """``stages/<name>/parts/<part>.json``: a finished part's metrics."""
    d = os.path.join(study.stage_dir(name), "parts")
    os.makedirs(d, exist_ok=True)
    return os.path.join(d, part + ".json")


def run_part(study: StageContext, name: str, part: str) -> dict[str, Any]:
    """Run part ``part`` of stage ``name``, save its metrics (:func:`part_file`, with ``seconds``), return them."""
    if part not in stage_parts(study, name):
        raise ValueError("run_part: stage %r has the parts %s; got %r" % (name, stage_parts(study, name), part))
    t0 = time.perf_counter()
    metrics = _PART_FUNCTIONS[name](study, part)
    metrics = json.loads(json.dumps(metrics, default=to_json))
    atomic_write_text(part_file(study, name, part), json.dumps(
        {"metrics": metrics, "seconds": time.perf_counter() - t0}, indent=2))
    return metrics


def load_part(study: StageContext, name: str, part: str) -> dict[str, Any] | None:
    """The saved record ``{"metrics": ..., "seconds": ...}`` of a finished part, or None."""
    path = part_file(study, name, part)
    return load_json(path, what="a stage part's metrics") if os.path.exists(path) else None


def run_stage(study: StageContext, name: str) -> dict[str, Any]:
    """Run every part of stage ``name`` (one of :data:`STAGES`) here, one after the other; returns its metrics."""
    metrics: dict[str, Any] = {}
    for part in stage_parts(study, name):
        metrics.update(run_part(study, name, part))
    return metrics


def to_json(obj: Any) -> Any:
    """``json.dumps(default=...)`` for numpy arrays and scalars."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    raise TypeError(repr(obj))


def _curve(log: Any, key: str | None = None) -> list[float]:
    errors = log.eval_errors if key is None else list(log.logs[key])
    return [float(np.mean(e)) for e in errors]


def _nanmean(values: Sequence[float]) -> float:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def _chunks(values: Sequence[float], n: int) -> list[float]:
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return []
    return [float(c.mean()) for c in np.array_split(v, min(n, len(v)))]


# ---------------------------------------------------------------------- motor maps
def delta_maps(study: StageContext, part: str) -> dict[str, Any]:
    """Part ``'both'``: the two-arm delta map with its learning curves on fixed reachable tests (ours);
    ``'both_authors'``: the same run evaluated on the authors' test goals (Fig. 4e); ``'left'``/``'right'``:
    one arm's map."""
    from explauto_bimanual.experiments import ContextGoalBabbling

    d = study.stage_dir("delta_maps")
    c = study.cfg
    if part in ("both", "both_authors"):
        goals = "reachable" if part == "both" else "authors"
        xp = run_experiment(lambda **kw: ContextGoalBabbling(
            "delta", random_state=study.seed, eval_every=c["eval_every"], n_tests=c["n_tests"], test_goals=goals,
            progress=study.progress, checkpoint_every=c["checkpoint_every"], error="norm", **kw),
            os.path.join(d, part), c["cgb"], study.progress)
        curves = {"eval_at": xp.log.eval_at, "absolute": _curve(xp.log, "eval_absolute"),
                  "context": _curve(xp.log, "eval_context"), "forward": _curve(xp.log, "eval_forward")}
        if part == "both_authors":
            return {"authors": curves}
        xp.sm.save(os.path.join(d, "delta_both.npz"))
        return {"tuples": xp.sm.size(), **curves}
    k = ("left", "right").index(part)
    arm_xp = run_experiment(lambda **kw: ContextGoalBabbling(
        "delta_" + part, random_state=study.seed + 1 + k, eval_every=0, progress=study.progress,
        checkpoint_every=c["checkpoint_every"], **kw), os.path.join(d, part), c["cgb_arm"], study.progress)
    arm_xp.sm.save(os.path.join(d, "delta_%s.npz" % part))
    return {"tuples_" + part: arm_xp.sm.size()}


def absolute_map(study: StageContext, part: str) -> dict[str, Any]:
    """Goal babbling of the absolute map (Fig. 4d): part ``'reachable'`` evaluates on fixed reachable
    goals (ours), part ``'authors'`` on the authors' goals drawn from the hands' occupancy maps.

    Part ``'reachable'`` also saves ``reaching.npz`` (Fig. 4a-c): :data:`REACHING_EXAMPLES` goal pairs
    (s0, s3), each the outcome of a random command from rest (:func:`~explauto_bimanual.environments.testcases`,
    seeded by the study's seed), reached with the trained map, with the arms' postures.
    """
    from explauto_bimanual.environments import testcases
    from explauto_bimanual.experiments import AbsoluteGoalBabbling

    d = study.stage_dir("absolute_map")
    c = study.cfg
    xp = run_experiment(lambda **kw: AbsoluteGoalBabbling(
        random_state=study.seed, eval_every=c["eval_every"], n_tests=c["n_tests"], test_goals=part,
        progress=study.progress, checkpoint_every=c["checkpoint_every"], **kw),
        os.path.join(d, "run" if part == "reachable" else part), c["agb"], study.progress)
    errors = [list(map(float, e)) for e in xp.log.eval_errors]
    curves = {"eval_at": xp.log.eval_at, "mean": [float(np.mean(e)) for e in errors],
              "min": [float(np.min(e)) for e in errors], "max": [float(np.max(e)) for e in errors]}
    if part != "reachable":
        return {"authors": curves}
    # after the metrics are read: reaching restores the robot and changes nothing they hold
    seed = int(np.random.default_rng([study.seed, 5]).integers(2**31))
    examples = xp.reach(testcases(xp.environment_config, n_samples=REACHING_EXAMPLES, seed=seed))
    save_reaching(os.path.join(d, "reaching.npz"), examples, xp.env.robot.world.geometry())
    return {"tuples": xp.sm.size(), **curves}


# ---------------------------------------------------------------------- sensory maps
def events(study: StageContext, obj: str) -> dict[str, Any]:
    from explauto_bimanual.experiments import EventBasedLearning

    d = study.stage_dir("events")
    c = study.cfg
    k = study.objects.index(obj)
    xp = run_experiment(lambda **kw: EventBasedLearning(
        obj, random_state=study.seed + k, eval_every=max(1, c["ebl"][obj] // 10), n_tests=c["ebl_tests"],
        reacher_samples=c["reacher_samples"], n_neighbors=study.n_neighbors, progress=study.progress,
        checkpoint_every=c["checkpoint_every"], **kw), os.path.join(d, obj), c["ebl"][obj], study.progress)
    xp.learner.save(os.path.join(d, "learner_%s.npz" % obj))
    return {obj: {"reaches": xp.current_step, "events": xp.learner.n_events, "updates": xp.learner.n_updates,
                  "sizes": xp.learner.sizes(), "eval_at": xp.log.eval_at, "heldout_error": _curve(xp.log),
                  "heldout_final": float(np.mean(xp.evaluate())),
                  "zero_baseline": float(np.mean([np.sum(t[5] ** 2) for t in xp.tests])),
                  "prequential_error": _chunks(xp.learner.errors, 10)}}


def pusher(study: StageContext, obj: str) -> dict[str, Any]:
    from explauto_bimanual.environments import MobilePusher
    from explauto_bimanual.experiments import EventLearner
    from explauto_bimanual.experiments.event_based import pusher_play

    d = study.stage_dir("pusher")
    k = study.objects.index(obj)
    robot = MobilePusher(obj=obj)
    learner = EventLearner(3, targets=(1, 2), two_point=(1, 2), n_neighbors=3, random_state=study.seed)
    pusher_play(robot, learner, study.cfg["pusher"], np.random.default_rng(study.seed + k))
    learner.save(os.path.join(d, "learner_%s.npz" % obj))
    return {obj: {"pushes": study.cfg["pusher"], "sizes": learner.sizes()}}


def affordances(study: StageContext, part: str = "all") -> dict[str, Any]:
    """AGs against executed pushes (hands and pusher), motor equivalence, and Fig. 5's toward-the-body read-out.

    ``metrics["toward_body"][obj]["s<j>"]`` (j = 0, 1, 2: the left hand, wrist
    and elbow) holds, for the map f_6,j queried with the authors' AG
    (:data:`~explauto_bimanual.affordances.AUTHORS_AG_QUERY`, cut-off d <= 1)
    at the paper's object position (0, 1.5) (``paper_position``) and the
    authors' code's (0, 1) (``code_position``), the fraction of the confident
    directions that move the object toward the body
    (:func:`~explauto_bimanual.affordances.toward_body_fraction`; None when
    none is confident or the map is empty), ``away_<position>`` the fraction
    away from it, ``confident_<position>`` the number of confident directions
    (``confident`` = the paper position's) and ``tuples`` the map's size.
    Figs. 5-6 are drawn by :mod:`explauto_bimanual.reporting`.
    """
    from explauto_bimanual import affordances as A
    from explauto_bimanual.environments import BimanualTorso, MobilePusher
    from explauto_bimanual.experiments import EventLearner, arm_reacher

    c = study.cfg
    learners = {o: EventLearner.load(study.path("stages", "events", "learner_%s.npz" % o)) for o in study.objects}
    pushers = {o: EventLearner.load(study.path("stages", "pusher", "learner_%s.npz" % o)) for o in study.objects}
    metrics: dict[str, Any] = {"validation": {}, "motor_equivalence": []}
    box = learners.get("box", next(iter(learners.values())))
    torso = BimanualTorso(obj="box")
    reachers = (arm_reacher(torso, "left", c["reacher_samples"], 0), arm_reacher(torso, "right",
                                                                                 c["reacher_samples"], 1))
    for obj in study.objects:
        torso = BimanualTorso(obj=obj)
        rows = {}
        for j, arm in ((0, "left"), (3, "right")):
            f = learners[obj].pairs.get((6, j))
            if f is None or f.size() == 0:
                continue
            agree = []
            for pos in AG_POSITIONS:
                probe = A.probe_gradient(torso, pos, actuator=arm, n_directions=c["probes"],
                                         reacher=reachers[0 if arm == "left" else 1])
                agree.append(A.direction_agreement(A.predict_probes(f, probe).effect, probe.effect))
            rows["hand_%s" % arm] = _nanmean(agree)
        robot = MobilePusher(obj=obj)
        f = pushers[obj].pairs.get((1, 0))
        if f is not None and f.size():
            probe = A.probe_gradient(robot, (0.0, 1.3, 0.0), n_directions=c["probes"])
            rows["pusher"] = A.direction_agreement(A.predict_probes(f, probe).effect, probe.effect)
        metrics["validation"][obj] = rows
    # Fig. 5's claim: the left wrist and elbow (s1, s2) only push the object away from the body, the hand (s0)
    # does not bring it fully down; read from the maps with the authors' AG query (no simulation)
    metrics["toward_body"] = {}
    for obj in study.objects:
        metrics["toward_body"][obj] = {}
        for j in range(3):
            f = learners[obj].pairs.get((6, j))
            entry: dict[str, Any] = {"tuples": 0 if f is None else f.size()}
            for where, pos in A.FIG5_POSITIONS.items():
                counts = {"confident": 0, "toward": 0, "away": 0}
                if f is not None and f.size():
                    counts = A.body_direction_counts(A.affordance_gradient(f, pos, **A.AUTHORS_AG_QUERY))
                n = counts["confident"]
                entry[where] = counts["toward"] / n if n else None
                entry["away_" + where] = counts["away"] / n if n else None
                entry["confident_" + where] = n
            entry["confident"] = entry["confident_paper_position"]
            metrics["toward_body"][obj]["s%d" % j] = entry
    # motor equivalence: which actuators move the box right/up at (0, 1)?
    maps = {j: box.pairs[(6, j)] for j in range(6) if (6, j) in box.pairs}
    for goal in ((0.2, 0.0), (0.0, 0.2), (0.0, -0.2)):
        eq = A.motor_equivalence(maps, (0.0, 1.0, 0.0), goal, tolerance=0.1)
        achieving = [e["actuator"] for e in eq if e["achieves"]]
        metrics["motor_equivalence"].append({"goal": goal, "achieving": achieving,
                                             "errors": {str(e["actuator"]): e["error"] for e in eq}})
    return metrics


# ---------------------------------------------------------------------- bimanual map and tasks
def bimanual(study: StageContext, obj: str) -> dict[str, Any]:
    """Behaviour-Based Babbling of ``obj``.

    The per-arm delta maps it turns hand goals into joint commands with are
    learned by Context Goal Babbling whose absolute goals come from the hand
    positions of reflex grasps (``BehaviorBasedBabbling``'s pretraining, as
    many goals as stage 1's per-arm maps): the postures BBB acts from. Stage
    1's whole-workspace maps are the option ``bbb_delta='workspace'``.
    """
    from explauto_bimanual.experiments import BehaviorBasedBabbling

    d = study.stage_dir("bimanual")
    c = study.cfg
    k = study.objects.index(obj)
    workspace = {arm: study.path("stages", "delta_maps", "delta_%s.npz" % arm) for arm in ("left", "right")}
    delta = workspace if study.bbb_delta == "workspace" else None
    xp = run_experiment(lambda **kw: BehaviorBasedBabbling(
        obj, delta_maps=delta, pretrain_iterations=c["cgb_arm"], random_state=study.seed + k,
        eval_every=max(1, c["bbb"][obj] // 8), authors_eval_every=AUTHORS_EVAL_EVERY,
        authors_eval_magnitude=AUTHORS_EVAL_MAGNITUDE, reacher_samples=c["reacher_samples"],
        progress=study.progress, checkpoint_every=c["checkpoint_every"], **kw), os.path.join(d, obj), c["bbb"][obj],
        study.progress)
    xp.bimanual.save(os.path.join(d, "bimanual_%s.npz" % obj))
    for arm, model in xp.delta_models.items():
        model.save(os.path.join(d, "delta_%s_%s.npz" % (obj, arm)))
    return {obj: {"tuples": xp.bimanual.size(), "eval_at": xp.log.eval_at, "mse": _curve(xp.log),
                  "angle": _curve(xp.log, "eval_angle"),
                  "delta_tuples": {arm: m.size() for arm, m in xp.delta_models.items()},
                  "goal_error": _chunks(list(xp.log.logs["goal_error"]), 10),
                  "authors_eval": _authors_curve(xp)}}


def curve_ends(values: Sequence[float] | np.ndarray, window: int) -> tuple[float, float] | None:
    """Means of the first and of the last ``window`` values, or of the two halves when there are fewer than
    ``2 window`` (the two never share a value); None for fewer than two values."""
    v = np.asarray(values, dtype=float)
    k = min(window, len(v) // 2)
    if k < 1:
        return None
    return float(v[:k].mean()), float(v[-k:].mean())


def _authors_curve(xp: BehaviorBasedBabbling, window: int = 100, points: int = 60) -> dict[str, Any]:
    """Fig. 7d by the authors' protocol: the 100-entry sliding mean of the logged in-episode angle errors.

    ``first``/``final``: :func:`curve_ends` of the logged angles (``ends_of``
    entries each: ``window``, or half of them when fewer than ``2 window``;
    None for fewer than 2); ``curve`` the full-window means at up to
    ``points`` entries, ``at`` the training step each window ends at;
    ``attempted`` the evaluation actions taken, ``n`` those the authors'
    filter logged.
    """
    from explauto_bimanual.experiments import sliding_mean

    angles = np.asarray([e[0] for e in xp.log.logs.get("authors_eval", [])], dtype=float)
    at = np.asarray(xp.log.logs.get("authors_eval_at", []), dtype=float)
    ends = curve_ends(angles, window)
    attempted = xp.current_step // xp.authors_eval_every if xp.authors_eval_every else 0
    out: dict[str, Any] = {"n": len(angles), "attempted": attempted, "window": window,
                           "ends_of": min(window, len(angles) // 2), "first": None if ends is None else ends[0],
                           "final": None if ends is None else ends[1], "curve": [], "at": []}
    if len(angles) >= window:
        curve = sliding_mean(angles, window, partial=False)
        idx = np.unique(np.linspace(0, len(curve) - 1, min(points, len(curve))).astype(int))
        out["curve"], out["at"] = curve[idx].tolist(), at[idx + window - 1].tolist()
    return out


# ---------------------------------------------------------------------- body change
def transfer(study: StageContext, part: str = "all") -> dict[str, Any]:
    from explauto_bimanual import affordances as A
    from explauto_bimanual.environments import BimanualTorso
    from explauto_bimanual.experiments import ContextGoalBabbling, EventBasedLearning, EventLearner, arm_reacher
    from explauto_bimanual.sensorimotor_models import ContextNearestNeighbor

    c = study.cfg
    d = study.stage_dir("transfer")
    human = ContextNearestNeighbor.load(study.path("stages", "delta_maps", "delta_both.npz"))
    # motor maps: the human body's delta map on the long-forearm body's tests, then relearned
    probe = ContextGoalBabbling("long_forearm_delta", random_state=study.seed + 7, eval_every=0,
                                n_tests=max(10, c["n_tests"]), error="norm", progress=False)
    fresh_sm = probe.sm
    probe.sm = human
    before = probe.evaluate_all()
    relearn = run_experiment(lambda **kw: ContextGoalBabbling(
        "long_forearm_delta", random_state=study.seed + 7, eval_every=0, n_tests=max(10, c["n_tests"]),
        error="norm", progress=study.progress, checkpoint_every=c["checkpoint_every"], **kw),
        os.path.join(d, "relearn"), c["transfer_cgb"], study.progress)
    after = relearn.evaluate_all()
    probe.sm = fresh_sm
    same_body = ContextGoalBabbling("delta", random_state=study.seed + 7, eval_every=0,
                                    n_tests=max(10, c["n_tests"]), error="norm", progress=False)
    same_body.sm = human
    reference = same_body.evaluate_all()
    # sensory maps: the human body's object maps on the long-forearm body's held-out events
    learner = EventLearner.load(study.path("stages", "events", "learner_box.npz"))
    long_play = EventBasedLearning("box", body="long_forearm", random_state=study.seed + 8, eval_every=0,
                                   n_tests=c["ebl_tests"], reacher_samples=c["reacher_samples"], progress=False)
    human_play = EventBasedLearning("box", random_state=study.seed + 8, eval_every=0, n_tests=c["ebl_tests"],
                                    reacher_samples=c["reacher_samples"], progress=False)
    sensory_new = float(np.mean(learner.prediction_errors(long_play.tests)))
    sensory_same = float(np.mean(learner.prediction_errors(human_play.tests)))
    no_map = float(np.mean([float(np.sum(t[5] ** 2)) for t in long_play.tests]))
    # AG validity on the new body: the human-learned f_6,3 against pushes by the long arm, and (the
    # reference) by the human arm, same poses and procedure
    f = learner.pairs.get((6, 3))
    agreement = {}
    for body in ("human", "long_forearm"):
        robot = BimanualTorso(body, obj="box")
        reacher = arm_reacher(robot, "right", c["reacher_samples"], 3)
        values = []
        for pose in ((0.5, 1.0, 0.0), (0.3, 1.3, 0.0)):
            if f is None or not f.size():
                continue
            probe_ag = A.probe_gradient(robot, pose, actuator="right", n_directions=c["probes"], reacher=reacher)
            values.append(A.direction_agreement(A.predict_probes(f, probe_ag).effect, probe_ag.effect))
        agreement[body] = _nanmean(values)
    return {"motor": {"human_map_on_human_body": float(np.mean(reference["absolute"])),
                      "human_map_on_long_forearm": float(np.mean(before["absolute"])),
                      "relearned_on_long_forearm": float(np.mean(after["absolute"])),
                      "relearn_iterations": relearn.current_step},
            "sensory": {"human_maps_on_human_events": sensory_same,
                        "human_maps_on_long_forearm_events": sensory_new, "no_map_baseline": no_map},
            "ag_agreement_long_forearm": agreement["long_forearm"], "ag_agreement_human": agreement["human"]}


_PART_FUNCTIONS: dict[str, Callable[[StageContext, str], dict[str, Any]]] = {
    "delta_maps": delta_maps, "absolute_map": absolute_map, "events": events, "pusher": pusher,
    "affordances": affordances, "bimanual": bimanual, "tasks": tasks, "peg_in_hole_authors": peg_in_hole_authors,
    "transfer": transfer}
