"""The study over several seeds: one study per seed, in parallel, then means with 95 % confidence intervals.

``explauto-bimanual study --seeds 0-4 --out DIR`` runs
:func:`~explauto_bimanual.study.run_study` for each seed into ``DIR/seed_N``
as one graph of jobs (:mod:`explauto_bimanual.jobs`: processes on this machine,
``n_jobs``; with ``scheduler='tcp://host:8786'`` on a Dask cluster, as :mod:`.sweep`). Each
seed's study resumes on its own (``resume=True`` continues the seeds that were
interrupted and skips the finished ones). Then :func:`summarize` reads every
seed's ``metrics.json`` and writes

``DIR/summary.json``
    ``{"scale": ..., "seeds": [...], "metrics": {name: {"mean": x, "ci95": [lo, hi],
    "per_seed": [...], "paper": y or [lo, hi] or null, "protocol": "ours" | "authors"}}}``;
    ``name`` is a dotted path such as ``peg_in_hole.box.paper.success`` (see
    :data:`METRICS` for every name and what it reads); ``ci95`` is the mean
    plus and minus Student's t quantile (0.975, n - 1) times the standard error
    over seeds (null for one seed); ``per_seed`` follows ``seeds``; ``paper``
    is the paper's number where it gives one; ``protocol`` says whether the
    number is measured by the authors' protocol or by this package's.
``DIR/summary.md``
    the same as a table.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from explauto_bimanual._io import atomic_write_text, load_json

__all__ = ["METRICS", "ci95", "claims", "claims_table", "metric_names", "run_seeds", "summarize"]

Metrics = dict[str, Any]


def _path(*keys: str) -> Callable[[Metrics], Any]:
    def read(m: Metrics) -> Any:
        for k in keys:
            m = m[k]
        return m
    return read


def _first(*keys: str) -> Callable[[Metrics], Any]:
    return lambda m: _path(*keys)(m)[0]


def _last(*keys: str) -> Callable[[Metrics], Any]:
    return lambda m: _path(*keys)(m)[-1]


#: Evaluations the authors' notebook 01 averaged over (a 20-point moving average of Figs. 4d/4e).
AUTHORS_SMOOTHING = 20


def _smoothed(end: int, *keys: str) -> Callable[[Metrics], Any]:
    """The first (``end=0``) or last (``end=-1``) of :func:`curve_ends` over :data:`AUTHORS_SMOOTHING` values."""
    def read(m: Metrics) -> Any:
        from explauto_bimanual.stages import curve_ends

        ends = curve_ends(_path(*keys)(m), AUTHORS_SMOOTHING)
        return None if ends is None else ends[0 if end == 0 else 1]
    return read


def _metrics() -> dict[str, tuple[Callable[[Metrics], Any], Any, str]]:
    """name -> (reader of a seed's metrics.json, the paper's number, protocol)."""
    out: dict[str, tuple[Callable[[Metrics], Any], Any, str]] = {
        "delta_map.tuples": (_path("delta_maps", "tuples"), 2501, "authors"),
        # the authors' test goals, their curves' 20-evaluation smoothing at each end
        "fig4d.error.first": (_smoothed(0, "absolute_map", "authors", "mean"), 0.7, "authors"),
        "fig4d.error.final": (_smoothed(-1, "absolute_map", "authors", "mean"), 0.15, "authors"),
        "fig4e.error.first": (_smoothed(0, "delta_maps", "authors", "absolute"), 1.37, "authors"),
        "fig4e.error.final": (_smoothed(-1, "delta_maps", "authors", "absolute"), 1.05, "authors"),
        "fig4d_reachable.error.first": (_first("absolute_map", "mean"), None, "ours"),
        "fig4d_reachable.error.final": (_last("absolute_map", "mean"), None, "ours"),
        "fig4e_reachable.error.first": (_first("delta_maps", "absolute"), None, "ours"),
        "fig4e_reachable.error.final": (_last("delta_maps", "absolute"), None, "ours"),
        "transfer.motor.human_map_on_long_forearm": (
            _path("transfer", "motor", "human_map_on_long_forearm"), None, "ours"),
        "transfer.motor.relearned_on_long_forearm": (
            _path("transfer", "motor", "relearned_on_long_forearm"), None, "ours"),
        "transfer.sensory.human_maps_on_long_forearm_events": (
            _path("transfer", "sensory", "human_maps_on_long_forearm_events"), None, "ours"),
        "transfer.ag_agreement_long_forearm": (_path("transfer", "ag_agreement_long_forearm"), None, "ours"),
        "seconds.stages": (lambda m: sum(m["stage_seconds"].values()), None, "ours"),
    }
    paper_tuples = {"f_6_0": 8553, "f_6_1": 1146, "f_6_2": 567, "f_6_3": 7404}
    for obj in ("box", "circle", "triangle"):
        for j in range(4):
            f = "f_6_%d" % j
            out["object_map.%s.tuples.%s" % (obj, f)] = (
                _path("events", obj, "sizes", f), paper_tuples[f] if obj == "box" else None, "authors")
        out["object_map.%s.heldout_error.final" % obj] = (_path("events", obj, "heldout_final"), None, "ours")
        out["bimanual.%s.tuples" % obj] = (_path("bimanual", obj, "tuples"), 5720 if obj == "box" else None,
                                           "authors")
        out["fig7d.%s.angle_error.first" % obj] = (_path("bimanual", obj, "authors_eval", "first"),
                                                   1.15 if obj == "box" else None, "authors")
        out["fig7d.%s.angle_error.final" % obj] = (_path("bimanual", obj, "authors_eval", "final"),
                                                   [0.6, 0.7] if obj == "box" else None, "authors")
        # (the authors logged 2880 with their own schedule; ours interleaves one evaluation per 2 actions)
        out["fig7d.%s.logged_entries" % obj] = (_path("bimanual", obj, "authors_eval", "n"), None, "ours")
        out["fig7_fixed_grasp.%s.angle_error.first" % obj] = (_first("bimanual", obj, "angle"), None, "ours")
        out["fig7_fixed_grasp.%s.angle_error.final" % obj] = (_last("bimanual", obj, "angle"), None, "ours")
        # peg-in-hole: ``peg_in_hole`` on the authors' target placement (d = 0.4), ``peg_in_hole_d02`` on ours;
        # the controllers (explauto_bimanual.controllers): ``paper`` (the greedy inverse of the bimanual map),
        # ``single_arm``, ``guided`` (model-predictive on the learned map), ``scripted`` (no map) and ``oracle``
        # (simulator look-ahead, on the first ``oracle_targets`` targets)
        for how, key in (("paper", "bimanual"), ("single_arm", "single_arm"), ("guided", "guided"),
                         ("scripted", "scripted"), ("oracle", "oracle")):
            out["peg_in_hole.%s.%s.success" % (obj, how)] = (
                _path("peg_in_hole_authors", obj, key, "success_rate"), None, "authors")
            out["peg_in_hole_d02.%s.%s.success" % (obj, how)] = (
                _path("tasks", obj, "peg_in_hole", key, "success_rate"), None, "ours")
        # what limits the guided controller, on the oracle's targets: the fraction solved by the oracle's look-ahead
        # only (the learned prediction failed), by neither (the reflex, the hand moves or the one-step horizon),
        # by guided only
        # and by direction: the guided controller's success on targets away from the body (above the start) and
        # toward it
        for side in ("away", "toward"):
            out["peg_in_hole.%s.guided.success_%s" % (obj, side)] = (
                _by_side(side, "peg_in_hole_authors", obj), None, "ours")
            out["peg_in_hole_d02.%s.guided.success_%s" % (obj, side)] = (
                _by_side(side, "tasks", obj, "peg_in_hole"), None, "ours")
        # and how its failed episodes end: stuck, less than FAILED_STUCK closer to the target than they started (the
        # object moved little, or the wrong way), or else within FAILED_NEAR of it (the action budget ran out on the
        # way there)
        for kind in ("near", "stuck"):
            out["peg_in_hole.%s.guided.failed_%s" % (obj, kind)] = (
                _failures(kind, "peg_in_hole_authors", obj), None, "ours")
            out["peg_in_hole_d02.%s.guided.failed_%s" % (obj, kind)] = (
                _failures(kind, "tasks", obj, "peg_in_hole"), None, "ours")
        for kind in ("only_oracle", "neither", "only_guided"):
            out["peg_in_hole.%s.guided_vs_oracle.%s" % (obj, kind)] = (
                _versus(kind, "peg_in_hole_authors", obj), None, "ours")
            out["peg_in_hole_d02.%s.guided_vs_oracle.%s" % (obj, kind)] = (
                _versus(kind, "tasks", obj, "peg_in_hole"), None, "ours")
        for how, key in (("paper", "bimanual"), ("single_arm", "single_arm"), ("guided", "guided")):
            out["pull_toward.%s.%s.position_error" % (obj, how)] = (
                _path("tasks", obj, "pull_toward", key, "position_error"), None, "ours")
        for who in ("hand_left", "hand_right", "pusher"):
            out["affordances.%s.%s.agreement" % (obj, who)] = (
                _path("affordances", "validation", obj, who), None, "ours")
        # Fig. 5: fraction of the confident directions of AG_6,j (authors' query) moving the object toward the
        # body; the paper states it only in words (s1, s2: none; s0: not fully down)
        for j in range(3):
            out["ag.%s.s%d.toward_body_fraction" % (obj, j)] = (
                _path("affordances", "toward_body", obj, "s%d" % j, "paper_position"), None, "authors")
            out["ag.%s.s%d.toward_body_fraction_code_position" % (obj, j)] = (
                _path("affordances", "toward_body", obj, "s%d" % j, "code_position"), None, "authors")
            out["ag.%s.s%d.away_from_body_fraction" % (obj, j)] = (
                _path("affordances", "toward_body", obj, "s%d" % j, "away_paper_position"), None, "authors")
    # measured on the saved maps by :mod:`explauto_bimanual.claim_measures` (``summarize`` adds them to each
    # seed's metrics as ``claim_measures``): the bimanual AG of the map's first n tuples against the whole
    # map's (the paper's "about 50 tuples"), and Fig. 6's predicted rotation
    from explauto_bimanual.claim_measures import CONSISTENCY_SIZES

    for obj in ("box", "circle", "triangle"):
        for n in CONSISTENCY_SIZES:
            out["bimanual.%s.ag_agreement.n%d" % (obj, n)] = (_at_size(obj, n), None, "ours")
        for key in ("half", "chance"):
            out["bimanual.%s.ag_agreement.%s" % (obj, key)] = (
                _path("claim_measures", "consistency", obj, key), None, "ours")
        for key in ("away", "toward", "sideways"):
            out["bimanual.%s.tuples_moving.%s" % (obj, key)] = (
                _path("claim_measures", "coverage", obj, key), None, "ours")
        for who in ("torso", "pusher"):
            for key in ("rotation", "relative"):
                out["fig6.%s.%s.%s" % (obj, who, key)] = (
                    _path("claim_measures", "fig6", obj, who, key), None, "ours")
    return out


def _versus(kind: str, *keys: str) -> Callable[[Metrics], Any]:
    """The fraction of the oracle's targets of a peg-in-hole summary (at ``keys``) solved by the oracle only
    (``kind='only_oracle'``), by neither or by guided only, target by target."""
    def read(m: Metrics) -> Any:
        peg = _path(*keys)(m)
        pairs = list(zip(peg["guided"]["results"], peg["oracle"]["results"]))
        if not pairs:
            return None
        wanted = {"only_oracle": (False, True), "neither": (False, False), "only_guided": (True, False)}[kind]
        return sum((g["success"], o["success"]) == wanted for g, o in pairs) / len(pairs)
    return read


def _by_side(side: str, *keys: str) -> Callable[[Metrics], Any]:
    """The guided controller's success rate on the targets of a peg-in-hole summary (at ``keys``) that lie away
    from the body (``side='away'``: the target above its start) or toward it (at or below)."""
    def read(m: Metrics) -> Any:
        results = [r for r in _path(*keys)(m)["guided"]["results"]
                   if (r["target"][1] > r["start"][1]) == (side == "away")]
        return sum(r["success"] for r in results) / len(results) if results else None
    return read


#: A failed peg-in-hole episode that is not stuck and ends within this distance of its target is "near"
#: (:func:`_failures`).
FAILED_NEAR = 0.3
#: A failed episode that ends less than this fraction of its start-to-target distance closer to the target
#: than it started is "stuck".
FAILED_STUCK = 0.2


def _failures(kind: str, *keys: str) -> Callable[[Metrics], Any]:
    """Of the guided controller's failed episodes of a peg-in-hole summary (at ``keys``), the fraction that ended
    less than :data:`FAILED_STUCK` of the start-to-target distance closer to the target than they started
    (``kind='stuck'``: the object moved little, or the wrong way), or, of the others, within :data:`FAILED_NEAR` of
    it (``'near'``); the two are exclusive. None when none failed."""
    def read(m: Metrics) -> Any:
        failed = [r for r in _path(*keys)(m)["guided"]["results"] if not r["success"]]
        if not failed:
            return None
        stuck = [r["position_error"] > (1 - FAILED_STUCK) * math.dist(r["start"][:2], r["target"][:2])
                 for r in failed]
        hits = stuck if kind == "stuck" else [not s and r["position_error"] <= FAILED_NEAR
                                              for s, r in zip(stuck, failed)]
        return sum(hits) / len(failed)
    return read


def _at_size(obj: str, n: int) -> Callable[[Metrics], Any]:
    """The agreement of ``obj``'s bimanual AG from the map's first ``n`` tuples with the whole map's."""
    def read(m: Metrics) -> Any:
        c = m["claim_measures"]["consistency"][obj]
        return c["agreement"][c["sizes"].index(n)] if n in c["sizes"] else None
    return read


#: Every metric of ``summary.json``: name -> (reader of one seed's metrics.json, paper's number, protocol).
METRICS = _metrics()


def metric_names() -> list[str]:
    return sorted(METRICS)


def ci95(values: Sequence[float]) -> tuple[float, list[float] | None]:
    """Mean and 95 % confidence interval (Student's t over the values; None for fewer than two)."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return float("nan"), None
    mean = float(np.mean(v))
    if len(v) < 2:
        return mean, None
    from scipy.stats import t

    half = float(t.ppf(0.975, len(v) - 1) * np.std(v, ddof=1) / math.sqrt(len(v)))
    return mean, [mean - half, mean + half]


def _read(reader: Callable[[Metrics], Any], metrics: Metrics) -> float | None:
    try:
        value = reader(metrics)
    except (KeyError, IndexError, TypeError):
        return None  # (a stage or object this seed's study did not run)
    if isinstance(value, bool):
        return float(value)
    return float(value) if isinstance(value, (int, float)) else None


def summarize(out: str | os.PathLike, seeds: Sequence[int]) -> dict[str, Any]:
    """Write ``summary.json`` and ``summary.md`` from the finished seeds' studies; returns the summary."""
    out = os.fspath(out)
    from explauto_bimanual.claim_measures import measure_study

    per_seed = [load_json(os.path.join(out, "seed_%d" % s, "metrics.json"), what="a seed's metrics.json")
                for s in seeds]
    for s, m in zip(seeds, per_seed):
        m["claim_measures"] = measure_study(os.path.join(out, "seed_%d" % s), m.get("objects", ()))
    scales = {m.get("scale") for m in per_seed}
    metrics = {}
    for name in metric_names():
        reader, paper, protocol = METRICS[name]
        values = [_read(reader, m) for m in per_seed]
        if all(v is None for v in values):
            continue
        mean, interval = ci95([v for v in values if v is not None])
        metrics[name] = {"mean": mean, "ci95": interval, "per_seed": values, "paper": paper, "protocol": protocol}
    summary: dict[str, Any] = {"scale": scales.pop() if len(scales) == 1 else sorted(map(str, scales)),
                               "seeds": list(seeds), "metrics": metrics}
    summary["claims"] = claims(summary)
    atomic_write_text(os.path.join(out, "summary.json"), json.dumps(summary, indent=2))
    atomic_write_text(os.path.join(out, "summary.md"), summary_table(summary))
    return summary


def _ci_text(m: dict[str, Any] | None) -> str:
    if m is None:
        return "not measured"
    if m["ci95"] is None:
        return _fmt(m["mean"])
    return "%s [%s, %s]" % (_fmt(m["mean"]), _fmt(m["ci95"][0]), _fmt(m["ci95"][1]))


def _below(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """``a`` is below ``b`` beyond their 95 % intervals (by the means for one seed)."""
    if a["ci95"] is None or b["ci95"] is None:
        return bool(a["mean"] < b["mean"])
    return bool(a["ci95"][1] < b["ci95"][0])


def _near(value: float, paper: Any) -> bool:
    """Within a quarter of the paper's value (or range) of it."""
    lo, hi = (paper, paper) if not isinstance(paper, list) else paper
    return bool(0.75 * lo <= value <= 1.25 * hi)


def _curve_claim(metrics: dict[str, Any], name: str) -> tuple[str, str]:
    first, final = metrics.get(name + ".first"), metrics.get(name + ".final")
    if first is None or final is None:
        return "not measured", "not measured"
    ours = "%s -> %s" % (_ci_text(first), _ci_text(final))
    falls = _below(final, first)
    near = _near(final["mean"], final["paper"])
    return ("reproduced" if falls and near else "partly" if falls or near else "not"), ours


def claims(summary: dict[str, Any]) -> list[dict[str, str]]:
    """The paper's claims, each judged on the seeds' summary by a fixed rule (``how`` says which).

    Each entry: ``claim``, ``paper`` (its number or words), ``ours`` (means with
    95 % CIs), ``verdict`` ('reproduced', 'partly', 'not' or 'not measured') and
    ``how``. A learning curve's claim is reproduced when the final error is
    below the first beyond their intervals and within a quarter of the paper's
    final value of it, partly when one of the two holds.
    """
    m = summary["metrics"]
    out: list[dict[str, str]] = []

    def add(claim: str, paper: str, ours: str, verdict: str, how: str) -> None:
        out.append({"claim": claim, "paper": paper, "ours": ours, "verdict": verdict, "how": how})

    f = [x for x in (m.get("object_map.box.tuples.f_6_%d" % j) for j in range(3)) if x is not None]
    if len(f) == 3:
        seeds_ok = all(a is not None and b is not None and c is not None and a > b > c
                       for a, b, c in zip(*(x["per_seed"] for x in f)))
        means_ok = f[0]["mean"] > f[1]["mean"] > f[2]["mean"]
        add("object-map tuples decrease toward the torso (box: f_6,0 > f_6,1 > f_6,2)", "8553 > 1146 > 567",
            " > ".join(_ci_text(x) for x in f), "reproduced" if seeds_ok else "partly" if means_ok else "not",
            "reproduced: ordered in every seed; partly: ordered means")
    else:
        add("object-map tuples decrease toward the torso", "8553 > 1146 > 567", "not measured", "not measured", "")
    for name, claim, paper in (("fig4d.error", "Fig. 4d: the absolute map's error falls", "0.7 -> 0.15"),
                               ("fig4e.error", "Fig. 4e: the delta map's error falls, slowly", "1.37 -> 1.05"),
                               ("fig7d.box.angle_error", "Fig. 7d: the bimanual map learns the box's motion "
                                "direction", "1.15 -> 0.6-0.7 rad")):
        verdict, ours = _curve_claim(m, name)
        add(claim, paper, ours, verdict, "final below first beyond the CIs, and within 25 % of the paper's final")
    away = [a for a in (m.get("ag.box.s%d.away_from_body_fraction" % j) for j in (1, 2)) if a is not None]
    if len(away) == 2:
        high = [a["mean"] >= 0.8 for a in away]
        half = [a["mean"] >= 0.5 for a in away]
        add("Fig. 5: the wrist and elbow (s1, s2) can only push the box away from the body", "in words",
            "away in %s / %s of the confident directions" % tuple(_ci_text(a) for a in away),
            "reproduced" if all(high) else "partly" if any(half) else "not",
            "at the paper's position (0, 1.5): reproduced if >= 0.8 for both, partly if >= 0.5 for one")
    else:
        add("Fig. 5: the wrist and elbow (s1, s2) can only push the box away from the body", "in words",
            "not measured", "not measured", "")
    toward = m.get("ag.box.s0.toward_body_fraction")
    if toward is not None:
        add("Fig. 5: the hand (s0) cannot pull the box fully down", "in words",
            "toward the body in %s of the confident directions" % _ci_text(toward),
            "reproduced" if 0 < toward["mean"] < 0.5 else "not",
            "at (0, 1.5): some directions pull it toward the body (> 0), fewer than half")
    else:
        add("Fig. 5: the hand (s0) cannot pull the box fully down", "in words", "not measured", "not measured", "")
    pull = [p for p in (m.get("pull_toward.box.%s.position_error" % how) for how in ("paper", "single_arm"))
            if p is not None]
    if len(pull) == 2:
        add("Fig. 7: pulling toward the body appears bimanually", "in words",
            "final distance to the pull target %s bimanually, %s with one arm" % tuple(_ci_text(p) for p in pull),
            "reproduced" if _below(pull[0], pull[1]) else "partly" if pull[0]["mean"] < pull[1]["mean"] else "not",
            "the bimanual error below the single arm's beyond the CIs (partly: by the means)")
    else:
        add("Fig. 7: pulling toward the body appears bimanually", "in words", "not measured", "not measured", "")
    peg = [m.get("peg_in_hole.box.%s.success" % how) for how in ("paper", "single_arm")]
    if peg[0] is not None:
        rate = peg[0]["mean"]
        add("Peg-in-hole is solved in a restricted set of cases (authors' placement, d = 0.4)", "in words",
            "box success %s (single arm %s)" % (_ci_text(peg[0]), _ci_text(peg[1])),
            "reproduced" if 0 < rate <= 0.5 else "partly" if rate > 0.5 else "not",
            "some but at most half of the targets")
    else:
        add("Peg-in-hole is solved in a restricted set of cases (authors' placement, d = 0.4)", "in words",
            "not measured", "not measured", "")
    n50, half_map, chance = _aligned(m, ["bimanual.box.ag_agreement.%s" % k for k in ("n50", "half", "chance")])
    if n50 is not None and half_map is not None and chance is not None:
        above = _below(chance, n50)
        most = n50["mean"] - chance["mean"] >= 0.5 * (half_map["mean"] - chance["mean"])
        add("About 50 tuples suffice for consistent bimanual affordances", "~50 tuples",
            "agreement of the box's bimanual AG from the first 50 tuples with the whole map's %s (half the map %s, "
            "a random tuple %s)" % (_ci_text(n50), _ci_text(half_map), _ci_text(chance)),
            "reproduced" if above and most else "partly" if above else "not",
            "mean cosine of both hands' movements over Fig. 7's grid and goals (the seeds whose map holds more than "
            "50 tuples): reproduced if above a random tuple's beyond the CIs and at least half way from it to the "
            "half map's; partly if only above")
    else:
        add("About 50 tuples suffice for consistent bimanual affordances", "~50 tuples", "not measured",
            "not measured", "needs saved bimanual maps of more than 50 tuples")
    box, relative, circle = (m.get("fig6.%s.torso.%s" % k) for k in (("box", "rotation"), ("box", "relative"),
                                                                      ("circle", "rotation")))
    if box is not None and relative is not None and circle is not None:
        seen = relative["mean"] >= 0.1 if relative["ci95"] is None else relative["ci95"][0] >= 0.1
        add("Fig. 6: the two-point map AG_6,7,0 predicts rotation for the box, none for the circle", "in words",
            "mean absolute rotation: box %s (the marker turns %s per unit the centre moves), circle %s"
            % (_ci_text(box), _ci_text(relative), _ci_text(circle)),
            "reproduced" if seen and _below(circle, box) else
            "partly" if relative["mean"] >= 0.1 and circle["mean"] < box["mean"] else "not",
            "the box's marker turns at least 0.1 per unit of the centre's motion and the circle's rotation is below "
            "the box's, both beyond the CIs (partly: by the means); the circle's s7 is the authors' lateral point, "
            "which does not turn with it, so its rotation is 0 by construction")
    else:
        add("Fig. 6: the two-point map AG_6,7,0 predicts rotation for the box, none for the circle", "in words",
            "not measured", "not measured", "needs the saved two-point maps")
    return out


def _aligned(metrics: dict[str, Any], names: Sequence[str]) -> list[dict[str, Any] | None]:
    """The summaries of ``names`` over only the seeds that have a value for every one of them (all None when a
    name is missing or no seed has them all)."""
    entries = [metrics.get(n) for n in names]
    if any(e is None for e in entries):
        return [None] * len(names)
    assert entries[0] is not None
    keep = [i for i in range(len(entries[0]["per_seed"])) if all(e["per_seed"][i] is not None for e in entries
                                                                  if e is not None)]
    if not keep:
        return [None] * len(names)
    out: list[dict[str, Any] | None] = []
    for e in entries:
        assert e is not None
        values = [e["per_seed"][i] for i in keep]
        mean, interval = ci95(values)
        out.append(dict(e, mean=mean, ci95=interval, per_seed=values))
    return out


def claims_table(summary: dict[str, Any]) -> str:
    """The claims (:func:`claims`) as a markdown table."""
    lines = ["| claim | paper | ours (mean [95 % CI] over seeds) | verdict | how judged |", "|---|---|---|---|---|"]
    for c in claims(summary):
        lines.append("| %s | %s | %s | **%s** | %s |" % (c["claim"], c["paper"], c["ours"], c["verdict"], c["how"]))
    return "\n".join(lines) + "\n"


#: The controllers of the peg-in-hole metrics, in the order of the report's table, with their column names.
_CONTROLLER_COLUMNS = (("paper", "paper's greedy"), ("single_arm", "single arm"), ("guided", "guided"),
                       ("scripted", "scripted (no map)"), ("oracle", "oracle (simulator look-ahead)"))


def controllers_table(summary: dict[str, Any]) -> str:
    """Peg-in-hole success of every controller, per object and target placement (means with 95 % CIs over the
    seeds), and what limits the guided controller on the oracle's targets; '' when no seed ran the tasks."""
    m = summary["metrics"]
    lines = ["| object | placement | " + " | ".join(t for _, t in _CONTROLLER_COLUMNS)
             + " | guided: targets away from the body / toward it | of the oracle's targets: oracle only / neither "
             "/ guided only | guided's failed episodes: ended within %g of the target / stuck (under %d %% of the "
             "way closer) |"
             % (FAILED_NEAR, round(100 * FAILED_STUCK)), "|---|---|" + "---|" * (len(_CONTROLLER_COLUMNS) + 3)]
    rows = 0
    for obj in ("box", "circle", "triangle"):
        for prefix, placement in (("peg_in_hole", "d = 0.4 (authors')"), ("peg_in_hole_d02", "d = 0.2 (ours)")):
            cells = [m.get("%s.%s.%s.success" % (prefix, obj, c)) for c, _ in _CONTROLLER_COLUMNS]
            if all(c is None for c in cells):
                continue
            limits = [m.get("%s.%s.guided_vs_oracle.%s" % (prefix, obj, k)) for k in ("only_oracle", "neither",
                                                                                      "only_guided")]
            sides = [m.get("%s.%s.guided.success_%s" % (prefix, obj, k)) for k in ("away", "toward")]
            failed = [m.get("%s.%s.guided.failed_%s" % (prefix, obj, k)) for k in ("near", "stuck")]
            lines.append("| %s | %s | %s | %s | %s | %s |" % (obj, placement, " | ".join(_ci_text(c) for c in cells),
                                                              " / ".join(_ci_text(x) for x in sides),
                                                              " / ".join(_ci_text(x) for x in limits),
                                                              " / ".join(_ci_text(x) for x in failed)))
            rows += 1
    return "\n".join(lines) + "\n" if rows else ""


def _fmt(x: Any) -> str:
    if x is None:
        return "–"
    if isinstance(x, list):
        return "%s–%s" % (_fmt(x[0]), _fmt(x[1]))
    return "%.0f" % x if abs(x) >= 100 else "%.3g" % x


def summary_table(summary: dict[str, Any]) -> str:
    """``summary.md``: every metric's mean, 95 % CI, per-seed values and the paper's number."""
    lines = ["# Study over seeds %s (scale %s)" % (", ".join(map(str, summary["seeds"])), summary["scale"]), "",
             "Mean over seeds with its 95 % confidence interval (Student's t); protocol: whose evaluation the "
             "number follows.", "",
             "| metric | mean | 95 % CI | per seed | paper | protocol |", "|---|---|---|---|---|---|"]
    for name, m in summary["metrics"].items():
        ci = "–" if m["ci95"] is None else "[%s, %s]" % (_fmt(m["ci95"][0]), _fmt(m["ci95"][1]))
        seeds = ", ".join(_fmt(v) for v in m["per_seed"])
        lines.append("| %s | %s | %s | %s | %s | %s |" % (name, _fmt(m["mean"]), ci, seeds, _fmt(m["paper"]),
                                                         m["protocol"]))
    lines += ["", "## The paper's claims", "", claims_table(summary)]
    controllers = controllers_table(summary)
    if controllers:
        lines += ["", "## Peg-in-hole by controller", "",
                  "Success rate (object within 0.1 of the target and 0.1 rad of its angle); the oracle runs on the "
                  "first targets only. The guided controller's success is split by where the target lies (above its "
                  "start: away from the body). The last column compares guided with the oracle target by target: "
                  "solved by the look-ahead only (the learned prediction fails), by neither (the reflex, the hand "
                  "moves or the one-step horizon), by guided only.", "", controllers]
    return "\n".join(lines) + "\n"


def _figures_and_report(out: str) -> str:
    from explauto_bimanual import reporting

    reporting.make_figures(out)
    return reporting.write_report(out)


def run_seeds(out: str | os.PathLike, scale: str = "quick", seeds: Sequence[int] = (0, 1, 2, 3, 4),
              n_jobs: int | None = None, resume: bool = False, force: bool = False,
              objects: Sequence[str] = ("box", "circle", "triangle"), scheduler: str | None = None) -> str:
    """Run the study for every seed (in parallel) and summarize them; returns the path of ``summary.md``.

    The parts of every seed's stages form one graph of jobs
    (:mod:`explauto_bimanual.jobs`) on ``n_jobs`` processes (None: every
    core) or, with ``scheduler``, on a Dask cluster: the cores stay busy to
    the end rather than waiting for a last seed. With ``resume``, every seed's
    study continues where it stopped (a finished one only rewrites its
    report); ``force`` starts them again.
    """
    import time
    from contextlib import ExitStack

    import joblib

    from explauto_bimanual.jobs import effective_n_jobs, run_jobs
    from explauto_bimanual.study import Study

    out = os.fspath(out)
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError("The 'seeds' parameter of run_seeds must be distinct seeds. Got %r instead." % (seeds,))
    workers = effective_n_jobs(-1 if n_jobs is None else n_jobs)
    client = None
    if scheduler is not None:  # before any folder is touched: an unreachable cluster leaves them as they were
        from explauto_bimanual.sweep import _connect

        client = _connect(scheduler, 10.0)
    os.makedirs(out, exist_ok=True)
    t0 = time.perf_counter()
    with ExitStack() as stack:
        if client is not None:
            stack.callback(client.close)
        studies = [stack.enter_context(Study(os.path.join(out, "seed_%d" % s), scale, s, resume=resume, force=force,
                                             progress=False, objects=objects, n_jobs=workers))
                   for s in seeds]
        jobs = [job for study in studies for job in study.jobs(key=study.seed)]
        if client is not None:
            run_jobs(jobs, executor=client.get_executor())
        else:
            run_jobs(jobs, workers)
        wall = time.perf_counter() - t0
        for study in studies:
            study.collect()
            study.n_jobs = workers
            study.metrics["total_seconds_this_run"] = wall
            study.metrics["shared_with"] = len(seeds) - 1
            study.write_metrics()
        calls = [joblib.delayed(_figures_and_report)(study.out) for study in studies]
        joblib.Parallel(n_jobs=min(workers, len(studies)), backend="loky")(calls)
    summarize(out, seeds)
    return os.path.join(out, "summary.md")
