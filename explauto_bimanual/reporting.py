"""Figures and ``report.md`` of a :class:`~explauto_bimanual.study.Study` (presentation layer).

Everything here reads what the study's stages saved (``stages/*/done.json`` metrics and
the ``.npz`` maps) and never runs an experiment, so a report can be redrawn from a
finished or half-finished study directory with :func:`make_figures` / :func:`make_report`.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["make_figures", "make_report", "plot_curve_band"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_curve_band(ax, x, curves, label=None, color=None, band="ci95"):
    """Mean of ``curves`` (n_runs, n_points) with a band: 'ci95' (normal approx.), 'std' or 'minmax'."""
    c = np.asarray(curves, dtype=float)
    if c.ndim == 1:
        c = c[None]
    mean = np.nanmean(c, axis=0)
    if band == "minmax":
        lo, hi = np.nanmin(c, axis=0), np.nanmax(c, axis=0)
    else:
        sd = np.nanstd(c, axis=0, ddof=1) if len(c) > 1 else np.zeros_like(mean)
        width = 1.96 * sd / np.sqrt(len(c)) if band == "ci95" else sd
        lo, hi = mean - width, mean + width
    (line,) = ax.plot(x, mean, label=label, color=color)
    ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.25, lw=0)
    return line


def _save(fig, study, name):
    path = study._path("figures", name)
    fig.savefig(path, dpi=90)
    _plt().close(fig)
    return path


def _fig_reachability(study):
    from explauto_bimanual.study import _load_learner

    path = study._path("stages", "events", "learner_%s.npz" % study.objects[0])
    if not os.path.exists(path):
        return None
    learner = _load_learner(path)
    plt = _plt()
    fig, axes = plt.subplots(1, 5, figsize=(16, 3.6))
    learner.reach.plot(axes, titles={(0, 3): "end-effectors s0, s3", (1, 4): "wrists s1, s4",
                                     (2, 5): "elbows s2, s5", (6,): "object centre s6", (7,): "object marker s7"})
    for ax in axes:
        ax.set_xlim(-3, 3)
        ax.set_ylim(-1.0, 3.5)
    fig.suptitle("Fig. 3: reachability maps from event-based learning (%s)" % study.objects[0])
    fig.tight_layout()
    return _save(fig, study, "fig3_reachability.png")


def _fig_learning_curves(study):
    m = study.metrics
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    ab = m.get("absolute_map")
    if ab and ab.get("eval_at"):
        x = ab["eval_at"]
        axes[0].plot(x, ab["mean"], label="mean")
        axes[0].fill_between(x, ab["min"], ab["max"], alpha=0.25, label="min-max over test goals")
        axes[0].set_title("Fig. 4d: absolute map, goal babbling (%d tuples)" % ab["tuples"], fontsize=10)
        axes[0].set_xlabel("goals")
        axes[0].set_ylabel("squared error")
        axes[0].legend()
    dm = m.get("delta_maps")
    if dm and dm.get("eval_at"):
        x = dm["eval_at"]
        for key, label in (("absolute", "absolute goals (authors' evaluation)"), ("context", "delta goals in context"),
                           ("forward", "forward prediction")):
            if dm.get(key):
                axes[1].plot(x, dm[key], label=label)
        axes[1].set_title("Fig. 4e: delta map, Context Goal Babbling (%d tuples)" % dm["tuples"], fontsize=10)
        axes[1].set_xlabel("delta goals")
        axes[1].set_ylabel("error (norm)")
        axes[1].legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, study, "fig4_learning_curves.png")


def _fig_events(study):
    ev = study.metrics.get("events")
    if not ev:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for obj in study.objects:
        e = ev.get(obj)
        if not e:
            continue
        if e.get("eval_at"):
            axes[0].plot(e["eval_at"], e["heldout_error"], label=obj)
        if e.get("prequential_error"):
            axes[1].plot(np.linspace(0, 1, len(e["prequential_error"])), e["prequential_error"], label=obj)
    axes[0].set_title("event-based learning: held-out prediction error", fontsize=10)
    axes[0].set_xlabel("reaches")
    axes[1].set_title("prequential error of the object maps (per tenth of the run)", fontsize=10)
    axes[1].set_xlabel("fraction of the run")
    for ax in axes:
        ax.set_ylabel("squared error of <s_i, ds_i>")
        ax.legend()
    fig.tight_layout()
    return _save(fig, study, "fig_event_learning.png")


def _fig_bimanual(study):
    from explauto_bimanual import affordances as A
    from explauto_bimanual.environments import make_object
    from explauto_bimanual.sensorimotor_models.mappings import _Map

    bb = study.metrics.get("bimanual")
    if not bb:
        return None
    obj = study.objects[0]
    path = study._path("stages", "bimanual", "bimanual_%s.npz" % obj)
    if not os.path.exists(path):
        return None
    bimanual = _Map.load(path)
    spec = make_object(obj)
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.4))
    xs, ys = np.meshgrid([-0.6, 0.0, 0.6], [0.9, 1.5])
    positions = np.c_[xs.ravel(), ys.ravel()]
    for ax, (goal, name) in zip(axes[:2], (((0.0, 0.15), "up"), ((0.0, -0.15), "down (toward the body)"))):
        bg = A.bimanual_gradient(bimanual, positions, goal)
        A.plot_bimanual_gradient(ax, bg, object_spec=spec, scale=2.0,
                                 title="Fig. 7: hands (blue left, red right) to move the %s %s" % (obj, name))
        ax.set_xlim(-1.5, 1.5)
        ax.set_ylim(0.2, 2.3)
    for o in study.objects:
        e = bb.get(o)
        if e and e.get("eval_at"):
            axes[2].plot(e["eval_at"], e["mse"], label=o)
            axes[3].plot(e["eval_at"], e["angle"], label=o)
    axes[2].set_title("bimanual map: squared error of <ds6, alpha> (16 directions)", fontsize=9)
    axes[3].set_title("angle between goal and object motion (rad)", fontsize=9)
    for ax in axes[2:]:
        ax.set_xlabel("behaviour-based goals")
        ax.legend()
    fig.tight_layout()
    return _save(fig, study, "fig7_bimanual.png")


def _fig_tasks(study):
    t = study.metrics.get("tasks")
    if not t:
        return None
    plt = _plt()
    objs = [o for o in study.objects if o in t]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    x = np.arange(len(objs))
    bi = [t[o]["peg_in_hole"]["bimanual"]["success_rate"] for o in objs]
    single = [t[o]["peg_in_hole"]["single_arm"]["success_rate"] for o in objs]
    ax.bar(x - 0.2, bi, 0.4, label="bimanual (learned maps)")
    ax.bar(x + 0.2, single, 0.4, label="single arm baseline")
    ax.set_xticks(x, objs)
    ax.set_ylim(0, 1)
    ax.set_ylabel("success rate")
    n = t[objs[0]]["peg_in_hole"]["bimanual"].get("n", 0) if objs else 0
    ax.set_title("peg-in-hole: %d random targets per object" % n, fontsize=10)
    ax.legend()
    fig.tight_layout()
    return _save(fig, study, "fig_task_success.png")


def _fig_transfer(study):
    tr = study.metrics.get("transfer")
    if not tr:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    mo = tr["motor"]
    axes[0].bar(range(3), [mo["human_map_on_human_body"], mo["human_map_on_long_forearm"],
                           mo["relearned_on_long_forearm"]], color=["tab:green", "tab:red", "tab:blue"])
    axes[0].set_xticks(range(3), ["human map,\nhuman body", "human map,\nlong forearm",
                                  "relearned,\nlong forearm"])
    axes[0].set_title("motor (delta) map: error on absolute goals", fontsize=10)
    se = tr["sensory"]
    axes[1].bar(range(3), [se["human_maps_on_human_events"], se["human_maps_on_long_forearm_events"],
                           se["no_map_baseline"]], color=["tab:green", "tab:blue", "0.6"])
    axes[1].set_xticks(range(3), ["human events", "long-forearm\nevents", "no map\n(predict 0)"])
    axes[1].set_title("object (sensory) maps learned on the human body", fontsize=10)
    fig.tight_layout()
    return _save(fig, study, "fig_transfer.png")


def make_figures(study):
    """Draw every figure the study's finished stages allow; returns ``{name: path}``."""
    out = {}
    for name, fn in (("fig3", _fig_reachability), ("fig4", _fig_learning_curves), ("events", _fig_events),
                     ("fig7", _fig_bimanual), ("tasks", _fig_tasks), ("transfer", _fig_transfer)):
        path = fn(study)
        if path is not None:
            out[name] = path
    return out


def _fmt(v, digits=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        return "n/a" if np.isnan(v) else "%.*f" % (digits, v)
    return str(v)


def _first_last(curve):
    if not curve:
        return "-"
    return "%.3f -> %.3f" % (curve[0], curve[-1])


def _image(study, name, caption):
    path = study._path("figures", name)
    return ["![%s](figures/%s)" % (caption, name), ""] if os.path.exists(path) else []


def _machine():
    import platform

    return "%s, %d cores, Python %s" % (platform.machine() or "?", os.cpu_count() or 1, platform.python_version())


def make_report(study, metrics):
    """``report.md``: our numbers next to the paper's, stage timings and the figures."""
    from explauto_bimanual.study import PAPER

    m = metrics
    lines = ["# explauto-bimanual study (scale `%s`, seed %d)" % (study.scale, study.seed), ""]
    total = sum(float(v) for v in m.get("stage_seconds", {}).values())
    lines += ["Total stage time: **%.1f s** (%.1f min) on this machine (%s); the authors report %s."
              % (total, total / 60, _machine(), PAPER["ebl_time"]), ""]
    lines += ["| quantity | ours | paper |", "|---|---|---|"]
    dm, ab = m.get("delta_maps", {}), m.get("absolute_map", {})
    if dm:
        lines.append("| two-arm delta map tuples (CGB goals) | %s | %s |"
                     % (dm.get("tuples"), PAPER["delta_map_tuples"]))
        lines.append("| per-arm delta map tuples | %s / %s | - |" % (dm.get("tuples_left"), dm.get("tuples_right")))
        lines.append("| Fig. 4e delta map, error on absolute goals (norm) | %s | %s |"
                     % (_first_last(dm.get("absolute")), PAPER["fig4e_delta_norm_error"]))
        lines.append("| delta map, error on delta goals in context (norm) | %s | - |" % _first_last(dm.get("context")))
    if ab:
        lines.append("| absolute map tuples | %s | %s |" % (ab.get("tuples"), PAPER["absolute_map_tuples"]))
        lines.append("| Fig. 4d absolute map, mean squared error | %s | %s |"
                     % (_first_last(ab.get("mean")), PAPER["fig4d_absolute_squared_error"]))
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
            lines.append("| %s: bimanual angle error (rad) | %s | %s |"
                         % (obj, _first_last(bb[obj].get("angle")), PAPER["bimanual_angle_error"] if obj == "box"
                            else "-"))
    lines.append("")
    tasks = m.get("tasks", {})
    if tasks:
        lines += ["## Tasks", "", "Success: object within 0.1 of the target position and 0.1 rad of its angle "
                  "(angle ignored for the circle) within the action budget.", "",
                  "| object | peg-in-hole bimanual | peg-in-hole single arm | pull toward body: bimanual | "
                  "single arm |", "|---|---|---|---|---|"]
        for obj in study.objects:
            t = tasks.get(obj)
            if not t:
                continue
            bi, si = t["peg_in_hole"]["bimanual"], t["peg_in_hole"]["single_arm"]
            pb, ps = t["pull_toward"]["bimanual"], t["pull_toward"]["single_arm"]
            lines.append("| %s | %s of %d (mean position error %s) | %s of %d (%s) | %s | %s |" % (
                obj, _fmt(bi["success_rate"], 2), bi["n"], _fmt(bi.get("mean_position_error")),
                _fmt(si["success_rate"], 2), si.get("n", 0), _fmt(si.get("mean_position_error")),
                "success" if pb["success"] else "error %.2f" % pb["position_error"],
                "-" if ps is None else ("success" if ps["success"] else "error %.2f" % ps["position_error"])))
        lines.append("")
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
    lines += ["## Figures", ""]
    for name, caption in (("fig3_reachability.png", "reachability maps"),
                          ("fig4_learning_curves.png", "learning curves"),
                          ("fig_event_learning.png", "event-based learning"),
                          ("fig5_affordance_gradients.png", "affordance gradients"),
                          ("fig6_objects_vs_pusher.png", "objects vs pusher"),
                          ("fig7_bimanual.png", "bimanual affordances"),
                          ("fig8_peg_in_hole.png", "peg-in-hole episode"),
                          ("peg_in_hole.gif", "peg-in-hole animation"),
                          ("fig_task_success.png", "task success"),
                          ("fig_transfer.png", "body change")):
        lines += _image(study, name, caption)
    return "\n".join(lines)
