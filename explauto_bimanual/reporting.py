"""``report.md`` of a study folder (presentation layer): our numbers beside the paper's, with the figures.

Everything here reads a study's output folder -- ``metrics.json`` (which
:class:`~explauto_bimanual.study.Study` writes from the stages' ``done.json``
files) and the files under ``stages/`` -- and never runs an experiment, so the
figures and report of a finished or half-finished study can be redrawn with
:func:`make_figures` and :func:`write_report`. Every figure of the report has a
caption saying what the paper's figure shows and what ours shows, in this
study's numbers where there are numbers. The figures are drawn by
:mod:`explauto_bimanual.figures` and :mod:`explauto_bimanual.episode_figures`
(:func:`make_figures`, :func:`plot_curve_band` and :func:`plot_sweep` are
importable from here too).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from explauto_bimanual._io import atomic_write_text
from explauto_bimanual._study_folder import StudyFolder
from explauto_bimanual.episode_figures import ANIMATION_EVERY, ANIMATION_MAX_FRAMES
from explauto_bimanual.figures import make_figures, plot_curve_band, plot_sweep
from explauto_bimanual.task_stages import CONTROLLER_LABELS

__all__ = ["PAPER", "REPORT_FIGURES", "REPORT_OBJECT_FIGURES", "make_figures", "make_report", "plot_curve_band",
           "plot_sweep", "write_report"]

#: Numbers reported in (or read from) the paper and the authors' data, for the report.
PAPER = {
    "delta_map_tuples": 2501,
    "absolute_map_tuples": "1816-1950 (per arm)",
    "f_6_0": 8553, "f_6_1": 1146, "f_6_2": 567, "f_6_3": 7404,
    "bimanual_tuples": 5720,
    "fig4d_absolute_squared_error": "0.7 -> 0.15",
    "fig4e_delta_norm_error": "1.37 -> 1.05",
    "bimanual_angle_error": "1.15 -> 0.6-0.7 rad",
    "ebl_time": "about 3 h on a quad-core i7 laptop (the object models)",
}


_FIG5_WHERE = (("paper_position", "(0, 1.5)"), ("code_position", "(0, 1)"))


def _fig5_row(entries: dict[str, Any], where: str) -> tuple[list[str], str, bool]:
    """One object and position of Fig. 5's read-out: the s0-s2 cells 'toward of n', s1/s2 away, claim shown?

    The paper's claim (s1 and s2 only push the object away from the body) counts as shown when at least 80 % of
    the confident directions of both s1 and s2 move the object away (v_y > 0).
    """
    cells, away, shown = [], [], True
    for j in range(3):
        e = entries.get("s%d" % j, {})
        n = e.get("confident_" + where, 0)
        cells.append("%s of %d" % (_fmt(e.get(where), 2), n) if n else "no confident direction")
        if j:
            a = e.get("away_" + where)
            away.append("-" if a is None else "%.2f" % a)
            shown = shown and a is not None and a >= 0.8
    return cells, " / ".join(away), shown


def _fig5_caption(m: dict[str, Any], objects: Sequence[str]) -> list[str]:
    """Report table on Fig. 5's claim: s1 and s2 push the object only away from the body; s0 not fully down."""
    tb = m.get("affordances", {}).get("toward_body")
    if not tb:
        return []
    lines = ["Fig. 5 (authors' AG query: 20 directions, incidence at 0.5, speed 0.05, confident = raw distance "
             "d <= 1): fraction of the confident directions whose predicted object motion points toward the body "
             "(v_y < 0), of n confident. The paper says the left wrist and elbow (s1, s2) only push the object "
             "away and the hand (s0) cannot pull it fully down; counted as shown when at least 80 % of the "
             "confident directions of both s1 and s2 move the object away (v_y > 0).", "",
             "| object | object at | s0 toward | s1 toward | s2 toward | s1 / s2 away | paper's claim |",
             "|---|---|---|---|---|---|---|"]
    for obj in objects:
        if not tb.get(obj):
            continue
        for where, label in _FIG5_WHERE:
            cells, away, shown = _fig5_row(tb[obj], where)
            lines.append("| %s | %s | %s | %s | %s | %s | %s |" % (obj, label, *cells, away,
                                                                  "shown" if shown else "not shown"))
    lines.append("")
    return lines


def _fig5_summary(m: dict[str, Any], objects: Sequence[str]) -> list[str]:
    """The caption line under Fig. 5: its object's toward-the-body fractions and whether the paper's claim shows."""
    tb = m.get("affordances", {}).get("toward_body")
    obj = "box" if "box" in objects else (objects[0] if objects else None)
    if not tb or obj is None or not tb.get(obj):
        return []
    parts = []
    for where, label in _FIG5_WHERE:
        cells, away, shown = _fig5_row(tb[obj], where)
        parts.append("at %s toward the body: s0 %s, s1 %s, s2 %s; s1 / s2 away %s: paper's claim %s"
                     % (label, *cells, away, "shown" if shown else "not shown"))
    return ["*Fig. 5 (%s): fraction of confident directions (d <= 1) moving the object toward the body -- %s.*"
            % (obj, "; ".join(parts)), ""]


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "n/a" if np.isnan(v) else "%.*f" % (digits, v)
    return str(v)


def _first_last(curve: Sequence[float] | None) -> str:
    if not curve:
        return "-"
    return "%.3f -> %.3f" % (curve[0], curve[-1])


def _machine() -> str:
    import platform

    return "%s, %d cores, Python %s" % (platform.machine() or "?", os.cpu_count() or 1, platform.python_version())


def _authors_ends(curve: Sequence[float] | None) -> str:
    """``'first -> last (falls by p %)'`` of a curve of the authors' Fig. 4 protocol, each end the mean of
    :data:`~explauto_bimanual.multiseed.AUTHORS_SMOOTHING` evaluations as their notebook smoothed them."""
    from explauto_bimanual.stages import curve_ends

    ends = None if not curve else curve_ends(curve, AUTHORS_SMOOTHING)
    if curve is None or ends is None:
        return "-"
    first, last = ends
    change = "" if first == 0 else "; %s by %.0f %%" % ("falls" if last < first else "rises",
                                                      abs(100 * (last - first) / first))
    return "%.3f -> %.3f (means of %d evaluations%s)" % (first, last, min(AUTHORS_SMOOTHING, len(curve) // 2),
                                                        change)


#: Evaluations averaged at each end of the authors' Fig. 4d/4e curves (their notebook's 20-point smoothing;
#: the same as :data:`explauto_bimanual.multiseed.AUTHORS_SMOOTHING`).
AUTHORS_SMOOTHING = 20


def _drop(curve: Sequence[float] | None) -> str:
    """``'first -> last (falls by p %)'`` of a curve (or rises), '-' without one."""
    if not curve:
        return "-"
    first, last = float(curve[0]), float(curve[-1])
    change = "" if first == 0 else " (%s by %.0f %%)" % ("falls" if last < first else "rises",
                                                       abs(100 * (last - first) / first))
    return "%.3f -> %.3f%s" % (first, last, change)


def _caption(paper: str, ours: str) -> list[str]:
    return ["*Paper:* %s *Ours:* %s" % (paper, ours), ""]


def _first_object(study: StudyFolder) -> str:
    return study.objects[0] if study.objects else "-"


def _cap_reachability(study: StudyFolder) -> list[str]:
    obj = _first_object(study)
    e = study.metrics.get("events", {}).get(obj, {})
    return _caption("Fig. 3, the occupancy maps of the SIPs after exploration (a Gaussian added at every event "
                    "that caused an update): hands, wrists, elbows, object centre and marker.",
                    "the %s's maps from %s reaches with %s events. Qualitative: look for the hands' maps covering "
                    "the space in front of the torso and shrinking from the hands to the elbows."
                    % (obj, e.get("reaches", "-"), e.get("events", "-")))


def _cap_reaching(study: StudyFolder) -> list[str]:
    from explauto_bimanual.artefacts import load_reaching

    path = study.path("stages", "absolute_map", "reaching.npz")
    if not os.path.exists(path):  # a figure left from an earlier run: no numbers to give
        return _caption("Fig. 4a-c, examples of bimanual reaching.", "the reaching examples' file is missing.")
    arrays, _ = load_reaching(path)
    errors = np.sum((arrays["reached"] - arrays["goals"]) ** 2, axis=1)
    ab = study.metrics.get("absolute_map", {})
    return _caption("Fig. 4a-c, examples of bimanual reaching: targets and end positions of the absolute map, "
                    "errors dashed (no number).",
                    "%d goal pairs (s0, s3), each the outcome of a random command from rest (so reachable), "
                    "reached with the trained map (%s tuples): squared errors %s (the evaluation's final mean on "
                    "the fixed reachable goals: %s)." % (len(errors), ab.get("tuples", "-"),
                                                        ", ".join("%.3f" % e for e in errors),
                                                        _fmt((ab.get("mean") or [None])[-1])))


def _cap_learning_curves(study: StudyFolder) -> list[str]:
    ab, dm = study.metrics.get("absolute_map", {}), study.metrics.get("delta_maps", {})
    return _caption("Fig. 4d, the absolute map's squared error on the authors' test goals falls %s (-79 %%); "
                    "Fig. 4e, the delta map's error (norm over (s, Δs)) %s (-23 %%)."
                    % (PAPER["fig4d_absolute_squared_error"], PAPER["fig4e_delta_norm_error"]),
                    "Fig. 4d on the authors' test goals %s (fixed reachable goals, first and last evaluation: %s); "
                    "Fig. 4e on the authors' test goals %s (fixed reachable goals: %s). The first evaluation is "
                    "the one before any tuple." % (_authors_ends((ab.get("authors") or {}).get("mean")),
                                                   _drop(ab.get("mean")),
                                                   _authors_ends((dm.get("authors") or {}).get("absolute")),
                                                   _drop(dm.get("absolute"))))


def _cap_events(study: StudyFolder) -> list[str]:
    cells = ["%s %s (predicting no motion: %s)" % (o, _drop(e.get("heldout_error")), _fmt(e.get("zero_baseline")))
             for o, e in study.metrics.get("events", {}).items() if isinstance(e, dict) and o in study.objects]
    return _caption("no figure (§3.2 gives the object maps' tuple counts only).",
                    "held-out prediction error of the object maps: %s." % ("; ".join(cells) or "-"))


def _cap_affordance_gradients(study: StudyFolder) -> list[str]:
    return _caption("Fig. 5, AG_6,j of the hand, wrist, elbow and right hand: no push of the hand (s0) brings "
                    "the object fully down, and the wrist and elbow (s1, s2) only push it away from the body.",
                    "the counts of toward-the-body directions are in each panel's title; the paper's claim is "
                    "judged below.") + _fig5_summary(study.metrics, study.objects)


def _cap_objects_vs_pusher(study: StudyFolder) -> list[str]:
    return _caption("Fig. 6, s0's two-point AGs (displacements of s6 and s7, rotation circles) of the box, "
                    "circle and triangle beside the mobile robot's, which are smoother and more symmetric; no "
                    "rotation is predicted for the circle.",
                    "qualitative (no number tested): look for rotation rings on the box and triangle but not "
                    "on the circle, and for the pusher's fields being more regular than the torso's.")


def _cap_bimanual(study: StudyFolder) -> list[str]:
    obj = _first_object(study)
    bb = study.metrics.get("bimanual", {}).get(obj, {})
    ae = bb.get("authors_eval") or {}
    n = ae.get("n", 0)
    authors = "%s -> %s (means of the first and last %d of %d entries)" % (
        _fmt(ae.get("first")), _fmt(ae.get("final")), ae.get("ends_of", min(ae.get("window", 100), n)), n) \
        if ae.get("first") is not None else "-"
    pull = ((study.metrics.get("tasks", {}).get(obj) or {}).get("pull_toward") or {}).get("bimanual")
    return _caption("Fig. 7a-c, the hands' movements that move the object toward/away from the torso and "
                    "left/right, queried from the bimanual map on a grid of object positions; with both hands "
                    "the pull toward the body becomes available. Fig. 7d, the angle between goal and object "
                    "motion falls %s (authors' in-episode protocol)." % PAPER["bimanual_angle_error"],
                    "%s, %s tuples: Fig. 7d by the authors' protocol %s, on our fixed grasp %s. Pull toward the "
                    "body with the bimanual map (0.5 toward the torso, the functional test of the down panel): "
                    "the %s %s." % (obj, bb.get("tuples", "-"), authors, _drop(bb.get("angle")), obj,
                                    _outcome(pull)))


def _outcome(episode: dict[str, Any] | None) -> str:
    if not episode:
        return "-"
    if episode["success"]:
        return "reached its target in %d actions (position error %.2f)" % (episode["actions"],
                                                                          episode["position_error"])
    return "ended %.2f from its target after %d actions" % (episode["position_error"], episode["actions"])


def _rate(summary: dict[str, Any] | None) -> str:
    if not summary or not summary.get("n"):
        return "-"
    return "%s of %d" % (_fmt(summary["success_rate"], 2), summary["n"])


def _limits(peg: dict[str, Any]) -> str:
    """The guided controller against the oracle's one-step look-ahead, target by target (the oracle's targets)."""
    guided, oracle = peg.get("guided") or {}, peg.get("oracle") or {}
    both = list(zip(guided.get("results") or [], oracle.get("results") or []))
    if not both:
        return "-"
    only_oracle = sum(b["success"] and not a["success"] for a, b in both)
    only_guided = sum(a["success"] and not b["success"] for a, b in both)
    neither = sum(not a["success"] and not b["success"] for a, b in both)
    return ("of %d targets: %d solved by the look-ahead only (the learned prediction failed), %d by neither "
            "(the reflex, the hand moves or the one-step horizon), %d by guided only"
            % (len(both), only_oracle, neither, only_guided))


def _tasks_section(study: StudyFolder, tasks: dict[str, Any], authors: dict[str, Any]) -> list[str]:
    """The report's peg-in-hole table (every controller, both target placements) and pull-toward table."""
    lines = ["## Tasks", "", "Success: object within 0.1 of the target position and 0.1 rad of its angle "
             "(angle ignored for the circle) within the action budget. Targets: displacement 3 r, r uniform in "
             "[-d, d]^2 (the authors' rule); d = 0.4 is the authors' placement, d = 0.2 ours. Controllers "
             "(`explauto_bimanual.controllers`): the paper's greedy inverse of the bimanual map through the delta "
             "maps; the single arm (a two-SIP map); guided (model-predictive on the learned bimanual map, hands "
             "by position control); scripted (both hands along the goal, no learned map); the oracle (a one-step "
             "look-ahead in the simulator over 32 candidate moves: it uses the simulator, not the maps; on the "
             "first targets only).", "",
             "| object | placement | " + " | ".join(t for _, t in CONTROLLER_LABELS) + " | guided vs the oracle |",
             "|---|---|" + "---|" * (len(CONTROLLER_LABELS) + 1)]
    for obj in study.objects:
        for placement, peg in (("d = 0.4 (authors')", authors.get(obj)), ("d = 0.2 (ours)",
                                                                          (tasks.get(obj) or {}).get("peg_in_hole"))):
            if peg:
                lines.append("| %s | %s | %s | %s |" % (obj, placement, " | ".join(
                    _rate(peg.get(k)) for k, _ in CONTROLLER_LABELS), _limits(peg)))
    lines += ["", "| object | pull toward the body (0.5): paper's greedy | single arm | guided |", "|---|---|---|---|"]
    for obj in study.objects:
        pull = (tasks.get(obj) or {}).get("pull_toward")
        if pull:
            lines.append("| %s | %s |" % (obj, " | ".join(
                "-" if pull.get(k) is None else ("success" if pull[k]["success"] else
                                                 "error %.2f" % pull[k]["position_error"])
                for k in ("bimanual", "single_arm", "guided"))))
    return lines + [""]


def _cap_peg_in_hole(study: StudyFolder) -> list[str]:
    obj, tasks = _first_object(study), study.metrics.get("tasks", {})
    bi = (tasks.get(obj) or {}).get("peg_in_hole", {}).get("bimanual", {})
    authors = study.metrics.get("peg_in_hole_authors", {}).get(obj, {}).get("bimanual", {})
    return _caption("Fig. 8, an arbitrary sequence of actions in the peg-in-hole task (no success rate given).",
                    "the first successful of the %s's episodes (the first if none succeeded): the object %s. "
                    "Bimanual success rate %s of %s targets (d = 0.2), %s of %s on the authors' placement (d = 0.4)."
                    % (obj, _outcome(tasks.get("animation_episode")), _fmt(bi.get("success_rate"), 2),
                       bi.get("n", "-"), _fmt(authors.get("success_rate"), 2), authors.get("n", "-")))


def _cap_pull_toward(study: StudyFolder) -> list[str]:
    obj = _first_object(study)
    pull = (study.metrics.get("tasks", {}).get(obj) or {}).get("pull_toward") or {}
    start, target = ((pull.get("bimanual") or {}).get(k) or [np.nan] * 2 for k in ("start", "target"))
    return _caption("the text's Fig. 8, a sequence of actions for a \"pull toward the agent\" target position "
                    "(drawn with the arms).",
                    "the %s pulled with the bimanual map from (%g, %g) to (%g, %g), toward the torso: it %s "
                    "(single arm: %s)." % (obj, start[0], start[1], target[0], target[1],
                                           _outcome(pull.get("bimanual")), _outcome(pull.get("single_arm"))))


_ANIMATION_FRAMES = ("a frame every %d physics steps (every more of them for a long episode: at most %d frames)"
                     % (ANIMATION_EVERY, ANIMATION_MAX_FRAMES))


def _cap_animation(study: StudyFolder) -> list[str]:
    return _caption("no animation.", "the peg-in-hole episode of Fig. 8 above, %s." % _ANIMATION_FRAMES)


def _cap_guided(study: StudyFolder, obj: str) -> list[str]:
    tasks = study.metrics.get("tasks", {}).get(obj) or {}
    episode = tasks.get("guided_animation_episode")
    guided = (tasks.get("peg_in_hole") or {}).get("guided") or {}
    if not episode:
        which = "the guided controller's recorded peg-in-hole episode of the %s" % obj
    elif episode["success"]:
        which = "the guided controller's first successful peg-in-hole episode of the %s" % obj
    else:
        which = "none of the guided controller's peg-in-hole episodes of the %s succeeded: its first one" % obj
    return _caption("no such figure (its controller is this package's).",
                    "%s (d = 0.2), %s: the object %s. Guided success rate %s."
                    % (which, _ANIMATION_FRAMES, _outcome(episode), _rate(guided)))


def _cap_tasks(study: StudyFolder) -> list[str]:
    tasks, authors = study.metrics.get("tasks", {}), study.metrics.get("peg_in_hole_authors", {})
    cells = ["%s %s / %s / %s" % (o, _fmt((authors.get(o, {}).get("bimanual") or {}).get("success_rate"), 2),
                                  _fmt((authors.get(o, {}).get("guided") or {}).get("success_rate"), 2),
                                  _fmt((t["peg_in_hole"].get("guided") or {}).get("success_rate"), 2))
             for o, t in tasks.items() if o in study.objects]
    return _caption("no success rate (the bimanual control of §3.3 is shown by example only).",
                    "peg-in-hole success rates of every controller on both placements; the paper's greedy "
                    "controller / the guided one at d = 0.4, the guided one at d = 0.2: %s."
                    % ("; ".join(cells) or "-"))


def _cap_transfer(study: StudyFolder) -> list[str]:
    tr = study.metrics.get("transfer", {})
    mo, se = tr.get("motor", {}), tr.get("sensory", {})
    return _caption("no figure; §2 says that with a longer segment the motor maps must be relearned and the "
                    "sensory maps need not.",
                    "the human delta map's error on absolute goals is %s on the human body and %s on the long "
                    "forearm (relearned there: %s); the human object maps' error is %s on human events and %s on "
                    "long-forearm events (predicting no motion: %s)." % (
                        _fmt(mo.get("human_map_on_human_body")), _fmt(mo.get("human_map_on_long_forearm")),
                        _fmt(mo.get("relearned_on_long_forearm")), _fmt(se.get("human_maps_on_human_events")),
                        _fmt(se.get("human_maps_on_long_forearm_events")), _fmt(se.get("no_map_baseline"))))


#: The report's figures in order: (file under ``figures/``, alt text, caption lines of the study folder).
REPORT_FIGURES: tuple[tuple[str, str, Callable[[StudyFolder], list[str]]], ...] = (
    ("fig3_reachability.png", "reachability maps", _cap_reachability),
    ("fig4abc_reaching.png", "bimanual reaching", _cap_reaching),
    ("fig4_learning_curves.png", "learning curves", _cap_learning_curves),
    ("fig_event_learning.png", "event-based learning", _cap_events),
    ("fig5_affordance_gradients.png", "affordance gradients", _cap_affordance_gradients),
    ("fig6_objects_vs_pusher.png", "objects vs pusher", _cap_objects_vs_pusher),
    ("fig7_bimanual.png", "bimanual affordances", _cap_bimanual),
    ("fig8_peg_in_hole.png", "peg-in-hole episode", _cap_peg_in_hole),
    ("fig8_pull_toward.png", "pull toward the agent", _cap_pull_toward),
    ("peg_in_hole.gif", "peg-in-hole animation", _cap_animation),
    ("fig_task_success.png", "task success", _cap_tasks),
    ("fig_transfer.png", "body change", _cap_transfer))

#: The report's figures drawn per object: (the figure of :data:`REPORT_FIGURES` they follow, file under
#: ``figures/`` and alt text with ``%s`` for the object, caption lines of the study folder and object).
REPORT_OBJECT_FIGURES: tuple[tuple[str, str, str, Callable[[StudyFolder, str], list[str]]], ...] = (
    ("peg_in_hole.gif", "guided_%s.gif", "guided peg-in-hole animation of the %s", _cap_guided),)


def make_report(out: str | os.PathLike) -> str:
    """The text of ``report.md`` of the study folder ``out``: our numbers next to the paper's, stage times, figures."""
    study = StudyFolder(out)
    m = study.metrics
    lines = ["# explauto-bimanual study (scale `%s`, seed %s)" % (m.get("scale"), m.get("seed")), ""]
    total = sum(float(v) for v in m.get("stage_seconds", {}).values())
    lines += ["Total stage time: **%.1f s** (%.1f min) on this machine (%s); the authors report %s."
              % (total, total / 60, _machine(), PAPER["ebl_time"])]
    if "total_seconds_this_run" in m:
        lines.append("The last run took %.1f s (%.1f min) of wall time on %s process(es)%s."
                     % (m["total_seconds_this_run"], m["total_seconds_this_run"] / 60, m.get("n_jobs", 1),
                        " shared with %s other seed(s)" % m["shared_with"] if m.get("shared_with") else ""))
    lines.append("")
    lines += ["A number beside the paper's is measured by the authors' protocol (their test goals, logging filters "
              "and target placement, `docs/fidelity.md`); this package's own measures have rows of their own, "
              "with no paper number.", ""]
    lines += ["| quantity | ours | paper |", "|---|---|---|"]
    dm, ab = m.get("delta_maps", {}), m.get("absolute_map", {})
    if dm:
        lines.append("| two-arm delta map tuples (CGB goals) | %s | %s |"
                     % (dm.get("tuples"), PAPER["delta_map_tuples"]))
        lines.append("| per-arm delta map tuples | %s / %s | - |" % (dm.get("tuples_left"), dm.get("tuples_right")))
        if dm.get("authors"):
            lines.append("| Fig. 4e delta map, error on the authors' test goals (norm over (s, Δs)) | %s | %s |"
                         % (_authors_ends(dm["authors"].get("absolute")), PAPER["fig4e_delta_norm_error"]))
        lines.append("| delta map, error on fixed reachable test goals (ours, norm) | %s | - |"
                     % _first_last(dm.get("absolute")))
        lines.append("| delta map, error on delta goals in context (ours, norm) | %s | - |"
                     % _first_last(dm.get("context")))
    if ab:
        lines.append("| absolute map tuples | %s | %s |" % (ab.get("tuples"), PAPER["absolute_map_tuples"]))
        if ab.get("authors"):
            lines.append("| Fig. 4d absolute map, squared error on the authors' test goals | %s | %s |"
                         % (_authors_ends(ab["authors"].get("mean")), PAPER["fig4d_absolute_squared_error"]))
        lines.append("| absolute map, squared error on fixed reachable test goals (ours) | %s | - |"
                     % _first_last(ab.get("mean")))
    ev = m.get("events", {})
    for obj in study.objects:
        sizes = ev.get(obj, {}).get("sizes", {})
        if obj == "box":
            for key in ("f_6_0", "f_6_1", "f_6_2", "f_6_3"):
                lines.append("| box object map %s tuples | %s | %s |" % (key, sizes.get(key, "-"), PAPER[key]))
        if ev.get(obj):
            lines.append("| %s: reaches / events / map updates | %s / %s / %s | - |"
                         % (obj, ev[obj]["reaches"], ev[obj]["events"], ev[obj]["updates"]))
            lines.append("| %s: held-out error of the object maps (contact events; predicting no motion: %s) | %s "
                         "-> %s | - |" % (obj, _fmt(ev[obj].get("zero_baseline")),
                                          _first_last(ev[obj].get("heldout_error")).split(" -> ")[0],
                                          _fmt(ev[obj].get("heldout_final"))))
    bb = m.get("bimanual", {})
    for obj in study.objects:
        if bb.get(obj):
            paper = PAPER["bimanual_tuples"] if obj == "box" else "-"
            lines.append("| %s: bimanual map tuples | %s | %s |" % (obj, bb[obj]["tuples"], paper))
            ae = bb[obj].get("authors_eval") or {}
            if ae.get("first") is not None:
                lines.append("| %s: Fig. 7d angle error (rad), authors' protocol (in-episode, logged while both "
                             "hands touch; means of the first -> last %d of %d entries from %d evaluation actions) "
                             "| %s -> %s | %s |" % (obj, ae.get("ends_of", ae.get("window", 100)), ae["n"],
                                                     ae["attempted"], _fmt(ae["first"]), _fmt(ae["final"]),
                                       PAPER["bimanual_angle_error"] if obj == "box" else "-"))
            lines.append("| %s: bimanual angle error (rad), ours (16 goals from one fixed grasp) | %s | - |"
                         % (obj, _first_last(bb[obj].get("angle"))))
    lines.append("")
    tasks = m.get("tasks", {})
    if tasks:
        lines += _tasks_section(study, tasks, m.get("peg_in_hole_authors", {}))
    aff = m.get("affordances", {})
    if aff:
        lines += ["## Affordance gradients against executed pushes", "",
                  "Mean cosine between the predicted and the measured object displacement over probe directions "
                  "(1 = same direction).", "", "| object | left hand (AG_6,0) | right hand (AG_6,3) | mobile pusher |",
                  "|---|---|---|---|"]
        for obj, row in aff.get("validation", {}).items():
            lines.append("| %s | %s | %s | %s |" % (obj, _fmt(row.get("hand_left")), _fmt(row.get("hand_right")),
                                                   _fmt(row.get("pusher"))))
        lines += ["", "Motor equivalence (box at (0, 1)): actuators whose map predicts the goal object velocity:", ""]
        for e in aff.get("motor_equivalence", []):
            lines.append("- goal %s: %s" % (tuple(e["goal"]), ", ".join("s%s" % a for a in e["achieving"]) or "none"))
        lines.append("")
        lines += _fig5_caption(m, study.objects)
    tr = m.get("transfer")
    if tr:
        mo, se = tr["motor"], tr["sensory"]
        lines += ["## Body change: a longer forearm", "",
                  "| | error |", "|---|---|",
                  "| human delta map on the human body (absolute goals) | %s |" % _fmt(mo["human_map_on_human_body"]),
                  "| human delta map on the long-forearm body | %s |" % _fmt(mo["human_map_on_long_forearm"]),
                  "| delta map relearned on the long forearm (%d goals) | %s |"
                  % (mo["relearn_iterations"], _fmt(mo["relearned_on_long_forearm"])),
                  "| human object maps on human events | %s |" % _fmt(se["human_maps_on_human_events"]),
                  "| human object maps on long-forearm events | %s |" % _fmt(se["human_maps_on_long_forearm_events"]),
                  "| no map (predict no motion) on long-forearm events | %s |" % _fmt(se["no_map_baseline"]),
                  "| AG_6,3 (learned on the human body) vs pushes of the human arm | %s |"
                  % _fmt(tr.get("ag_agreement_human")),
                  "| AG_6,3 (learned on the human body) vs pushes of the long forearm | %s |"
                  % _fmt(tr["ag_agreement_long_forearm"]),
                  ""]
    lines += ["## Stage times", "", "| stage | seconds |", "|---|---|"]
    for name, sec in m.get("stage_seconds", {}).items():
        lines.append("| %s | %.1f |" % (name, sec))
    lines.append("")
    lines += ["## Figures", "", "Under each figure: what the paper's figure shows, and what ours shows (in this "
              "study's numbers where the figure's claim has a number; otherwise what to look at).", ""]
    for name, alt, caption in REPORT_FIGURES:
        if study.exists("figures", name):
            lines += ["![%s](figures/%s)" % (alt, name), ""] + caption(study)
        for _, per_object, object_alt, object_caption in (f for f in REPORT_OBJECT_FIGURES if f[0] == name):
            for obj in study.objects:
                if study.exists("figures", per_object % obj):
                    lines += ["![%s](figures/%s)" % (object_alt % obj, per_object % obj), ""] + \
                        object_caption(study, obj)
    return "\n".join(lines)


def write_report(out: str | os.PathLike) -> str:
    """Write ``out/report.md`` (:func:`make_report`) atomically; returns its path."""
    path = os.path.join(os.fspath(out), "report.md")
    atomic_write_text(path, make_report(out))
    return path

