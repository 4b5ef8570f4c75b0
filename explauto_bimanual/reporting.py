"""Figures and ``report.md`` of a study folder (presentation layer), drawn from what its stages saved.

Everything here reads a study's output folder -- ``metrics.json`` (which
:class:`~explauto_bimanual.study.Study` writes from the stages' ``done.json``
files) and the ``.npz`` artefacts under ``stages/`` -- and never runs an
experiment, so the figures and report of a finished or half-finished study can
be redrawn with :func:`make_figures` and :func:`write_report`. Figures are drawn
on ``matplotlib.figure.Figure`` objects (no pyplot, no backend to choose).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from explauto_bimanual._io import atomic_write_text, load_json

__all__ = ["PAPER", "make_figures", "make_report", "plot_curve_band", "plot_sweep", "write_report"]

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


class _Folder:
    """A study folder as the figures read it: its path, ``metrics.json`` and objects."""

    def __init__(self, out: str | os.PathLike) -> None:
        self.out = os.fspath(out)
        self.metrics = load_json(self.path("metrics.json"), what="a study's metrics (metrics.json)")
        self.objects = list(self.metrics.get("objects", []))

    def path(self, *parts: str) -> str:
        return os.path.join(self.out, *parts)


def plot_curve_band(ax: Axes, x: Sequence[float], curves: Any, label: str | None = None, color: Any = None,
                    band: str = "ci95") -> Any:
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


def _save(fig: Figure, study: _Folder, name: str) -> str:
    path = study.path("figures", name)
    fig.savefig(path, dpi=90)
    return path


def _event_learner(path: str) -> Any:
    from explauto_bimanual.experiments import EventLearner

    return EventLearner.load(path) if os.path.exists(path) else None


def _fig_reachability(study: _Folder) -> str | None:
    learner = _event_learner(study.path("stages", "events", "learner_%s.npz" % study.objects[0]))
    if learner is None:
        return None
    fig = Figure(figsize=(16, 3.6))
    axes = fig.subplots(1, 5)
    learner.reach.plot(axes, titles={(0, 3): "end-effectors s0, s3", (1, 4): "wrists s1, s4",
                                     (2, 5): "elbows s2, s5", (6,): "object centre s6", (7,): "object marker s7"})
    for ax in axes:
        ax.set_xlim(-3, 3)
        ax.set_ylim(-1.0, 3.5)
    fig.suptitle("Fig. 3: reachability maps from event-based learning (%s)" % study.objects[0])
    fig.tight_layout()
    return _save(fig, study, "fig3_reachability.png")


def _fig_learning_curves(study: _Folder) -> str | None:
    m = study.metrics
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
    ab = m.get("absolute_map")
    if ab and ab.get("eval_at"):
        authors = ab.get("authors")
        if authors and authors.get("eval_at"):
            x = authors["eval_at"]
            axes[0].plot(x, authors["mean"], label="authors' test goals (occupancy maps)")
            axes[0].fill_between(x, authors["min"], authors["max"], alpha=0.2, label="min-max over their goals")
        axes[0].plot(ab["eval_at"], ab["mean"], "--", label="ours: fixed reachable goals")
        axes[0].set_title("Fig. 4d: absolute map, goal babbling (%d tuples)" % ab["tuples"], fontsize=10)
        axes[0].set_xlabel("goals")
        axes[0].set_ylabel("squared error")
        axes[0].legend(fontsize=8)
    dm = m.get("delta_maps")
    if dm and dm.get("eval_at"):
        authors = dm.get("authors")
        if authors and authors.get("absolute"):
            axes[1].plot(authors["eval_at"], authors["absolute"], label="authors' test goals (s, uniform Δs)")
        for key, label in (("absolute", "ours: fixed reachable goals"), ("context", "ours: delta goals in context"),
                           ("forward", "ours: forward prediction")):
            if dm.get(key):
                axes[1].plot(dm["eval_at"], dm[key], "--", label=label)
        axes[1].set_title("Fig. 4e: delta map, Context Goal Babbling (%d tuples)" % dm["tuples"], fontsize=10)
        axes[1].set_xlabel("delta goals")
        axes[1].set_ylabel("error (norm)")
        axes[1].legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, study, "fig4_learning_curves.png")


def _fig_events(study: _Folder) -> str | None:
    ev = study.metrics.get("events")
    if not ev:
        return None
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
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


def _fig_bimanual(study: _Folder) -> str | None:
    from explauto_bimanual import affordances as A
    from explauto_bimanual.environments import make_object
    from explauto_bimanual.sensorimotor_models import SensoryMap

    bb = study.metrics.get("bimanual")
    if not bb:
        return None
    obj = study.objects[0]
    path = study.path("stages", "bimanual", "bimanual_%s.npz" % obj)
    if not os.path.exists(path):
        return None
    bimanual = SensoryMap.load(path)
    spec = make_object(obj)
    fig = Figure(figsize=(18, 4.4))
    axes = fig.subplots(1, 4)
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
            line, = axes[3].plot(e["eval_at"], e["angle"], "--", label="%s: ours (fixed grasp)" % o)
            authors = e.get("authors_eval") or {}
            if authors.get("curve"):
                axes[3].plot(authors["at"], authors["curve"], color=line.get_color(),
                             label="%s: authors' (in-episode, 100-entry mean)" % o)
    axes[2].set_title("bimanual map: squared error of <ds6, alpha> (16 directions)", fontsize=9)
    axes[3].set_title("Fig. 7d: angle between goal and object motion (rad)", fontsize=9)
    for ax in axes[2:]:
        ax.set_xlabel("behaviour-based goals")
        ax.legend()
    fig.tight_layout()
    return _save(fig, study, "fig7_bimanual.png")


def _fig_tasks(study: _Folder) -> str | None:
    t = study.metrics.get("tasks")
    if not t:
        return None
    objs = [o for o in study.objects if o in t]
    fig = Figure(figsize=(6, 3.6))
    ax = fig.subplots()
    x = np.arange(len(objs))
    authors = study.metrics.get("peg_in_hole_authors", {})
    bars = [("bimanual, d = 0.2 (ours)", [t[o]["peg_in_hole"]["bimanual"]["success_rate"] for o in objs]),
            ("single arm, d = 0.2", [t[o]["peg_in_hole"]["single_arm"]["success_rate"] for o in objs])]
    if all(o in authors for o in objs):
        bars += [("bimanual, d = 0.4 (authors')", [authors[o]["bimanual"]["success_rate"] for o in objs]),
                 ("single arm, d = 0.4", [authors[o]["single_arm"]["success_rate"] for o in objs])]
    width = 0.8 / len(bars)
    for k, (label, values) in enumerate(bars):
        ax.bar(x - 0.4 + width * (k + 0.5), values, width, label=label)
    ax.set_xticks(x, objs)
    ax.set_ylim(0, 1)
    ax.set_ylabel("success rate")
    n = t[objs[0]]["peg_in_hole"]["bimanual"].get("n", 0) if objs else 0
    ax.set_title("peg-in-hole: %d random targets per object and placement" % n, fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, study, "fig_task_success.png")


def _fig_transfer(study: _Folder) -> str | None:
    tr = study.metrics.get("transfer")
    if not tr:
        return None
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, 2)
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


def _fig5_positions() -> list[tuple[float, float, float]]:
    """Fig. 5's object poses: the paper's (0, 1.5), the authors' code's (0, 1), then the other AG positions."""
    from explauto_bimanual.affordances import FIG5_POSITIONS
    from explauto_bimanual.stages import AG_POSITIONS

    out: list[tuple[float, float, float]] = []
    for pos in (*FIG5_POSITIONS.values(), *AG_POSITIONS):
        if pos not in out:
            out.append(pos)
    return out


def _fig_affordance_gradients(study: _Folder) -> str | None:
    """Fig. 5: AG_6,j of the torso for j = 0..3 at the paper's, the code's and the other AG object positions
    (the box's maps, else the first object's), queried as the authors did (speed 0.05, raw distance, d <= 1 drawn).

    Each panel's title gives how many of its drawn (confident) directions move the object toward the body.
    """
    from explauto_bimanual import affordances as A
    from explauto_bimanual.environments import make_object

    if "affordances" not in study.metrics:
        return None
    obj = "box" if "box" in study.objects else study.objects[0]
    learner = _event_learner(study.path("stages", "events", "learner_%s.npz" % obj))
    if learner is None:
        return None
    spec = make_object(obj)
    positions = _fig5_positions()
    fig = Figure(figsize=(13, 3.3 * len(positions)))
    axes = fig.subplots(len(positions), 4, squeeze=False)
    for r, pos in enumerate(positions):
        for j in range(4):
            ax = axes[r, j]
            f = learner.pairs.get((6, j))
            if f is None or f.size() == 0:
                ax.text(0.5, 0.5, "f_6,%d: no tuples" % j, ha="center", va="center", transform=ax.transAxes)
                ax.set_axis_off()
                continue
            ag = A.affordance_gradient(f, pos, **A.AUTHORS_AG_QUERY)
            c = A.body_direction_counts(ag)
            A.plot_gradient(ax, ag, object_spec=spec, scale=2.0, cutoff=A.AUTHORS_AG_CUTOFF,
                            title="AG_6,%d at (%g, %g), %d tuples\ntoward body: %d of %d confident"
                            % (j, pos[0], pos[1], f.size(), c["toward"], c["confident"]))
    fig.suptitle("%s: arrows = 2 x predicted object velocity, circles = 0.3 x distance to the nearest "
                 "tuple (only d <= 1 drawn); the torso is below (y = 0)" % obj, fontsize=10)
    fig.tight_layout()
    return _save(fig, study, "fig5_affordance_gradients.png")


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


def _fig_objects_vs_pusher(study: _Folder) -> str | None:
    """Fig. 6: per object, the torso's two-point AG (rotations) next to the mobile pusher's."""
    from explauto_bimanual import affordances as A
    from explauto_bimanual.environments import make_object

    if "affordances" not in study.metrics:
        return None
    learners = {o: _event_learner(study.path("stages", "events", "learner_%s.npz" % o)) for o in study.objects}
    pushers = {o: _event_learner(study.path("stages", "pusher", "learner_%s.npz" % o)) for o in study.objects}
    fig = Figure(figsize=(8, 3.6 * len(study.objects)))
    axes = fig.subplots(len(study.objects), 2, squeeze=False)
    for r, obj in enumerate(study.objects):
        spec = make_object(obj)
        panels = ((learners[obj], (0.0, 1.0, 0.0), 0.5, "torso %s: AG_6,7,0 (%d tuples)"),
                  (pushers[obj], (0.0, 1.3, 0.0), 0.6, "mobile pusher %s (%d tuples)"))
        for c, (learner, pose, radius, title) in enumerate(panels):
            tp = None if learner is None else learner.two_points.get(0)
            if tp is None or not tp.size():
                axes[r, c].set_axis_off()
                continue
            ag = A.two_point_gradient(tp, pose, marker=spec.marker, marker_rotates=spec.marker_rotates, radius=radius)
            title = title % (obj, tp.size())
            A.plot_gradient(axes[r, c], ag, object_spec=spec, scale=2.0, rotation_scale=0.5, title=title)
    fig.tight_layout()
    return _save(fig, study, "fig6_objects_vs_pusher.png")


def _episode(study: _Folder) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
    from explauto_bimanual.stages import load_episode

    path = study.path("stages", "tasks", "episode.npz")
    if "tasks" not in study.metrics or not os.path.exists(path):
        return None
    return load_episode(path)


def _fig_peg_in_hole(study: _Folder) -> str | None:
    """Fig. 8: the object's poses after each action of the peg-in-hole episode, and its target (dashed)."""
    from matplotlib import colormaps

    from explauto_bimanual.affordances import plot_object_outline
    from explauto_bimanual.environments import make_object

    episode = _episode(study)
    if episode is None:
        return None
    arrays, meta = episode
    spec, path = make_object(meta["obj"]), arrays["path"]
    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    for k, pose in enumerate(path):
        plot_object_outline(ax, spec, pose, edgecolor=colormaps["viridis"](k / max(1, len(path) - 1)), lw=0.8)
    plot_object_outline(ax, spec, arrays["target"], edgecolor="k", ls="--", lw=1.5)
    ax.plot(path[:, 0], path[:, 1], "-", color="0.4", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlim(-1.6, 1.6)
    ax.set_ylim(-0.2, 2.6)
    ax.set_title("peg-in-hole: %d actions, %s (error %.2f)" % (meta["actions"],
                                                              "success" if meta["success"] else "not reached",
                                                              meta["position_error"]), fontsize=9)
    return _save(fig, study, "fig8_peg_in_hole.png")


def _animation_peg_in_hole(study: _Folder) -> str | None:
    """The peg-in-hole episode as a GIF, drawn on a torso rebuilt with the episode's object."""
    from explauto_bimanual.environments import BimanualTorso, Trajectory
    from explauto_bimanual.environments.drawing import save_animation

    episode = _episode(study)
    if episode is None or not episode[1]["trajectory"]:
        return None
    arrays, meta = episode
    robot = BimanualTorso(obj=meta["obj"])
    trajectory = Trajectory(arrays["steps"], arrays["body_poses"], arrays["positions"], arrays["velocities"],
                            arrays["haptics"], ())
    shape = [dict(g, body=-1) for g in robot.world.geometry() if g.get("role") == "object"]
    path = study.path("figures", "peg_in_hole.gif")
    save_animation(robot, trajectory, path, every=12, fps=15,
                   target={"geometry": shape, "pose": arrays["target"]}, limits=(-2.2, 2.2, -0.6, 2.6))
    return path


_FIGURES: tuple[tuple[str, Callable[[_Folder], str | None]], ...] = (
    ("fig3", _fig_reachability), ("fig4", _fig_learning_curves), ("events", _fig_events),
    ("fig5", _fig_affordance_gradients), ("fig6", _fig_objects_vs_pusher), ("fig7", _fig_bimanual),
    ("fig8", _fig_peg_in_hole), ("animation", _animation_peg_in_hole), ("tasks", _fig_tasks),
    ("transfer", _fig_transfer))


def make_figures(out: str | os.PathLike) -> dict[str, str]:
    """Draw into ``out/figures`` every figure the study folder ``out``'s finished stages allow; returns
    ``{name: path}``."""
    study = _Folder(out)
    os.makedirs(study.path("figures"), exist_ok=True)
    drawn = {}
    for name, draw in _FIGURES:
        path = draw(study)
        if path is not None:
            drawn[name] = path
    return drawn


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


def _image(study: _Folder, name: str, caption: str) -> list[str]:
    path = study.path("figures", name)
    return ["![%s](figures/%s)" % (caption, name), ""] if os.path.exists(path) else []


def _machine() -> str:
    import platform

    return "%s, %d cores, Python %s" % (platform.machine() or "?", os.cpu_count() or 1, platform.python_version())


def make_report(out: str | os.PathLike) -> str:
    """The text of ``report.md`` of the study folder ``out``: our numbers next to the paper's, stage times, figures."""
    study = _Folder(out)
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
                         % (_first_last(dm["authors"].get("absolute")), PAPER["fig4e_delta_norm_error"]))
        lines.append("| delta map, error on fixed reachable test goals (ours, norm) | %s | - |"
                     % _first_last(dm.get("absolute")))
        lines.append("| delta map, error on delta goals in context (ours, norm) | %s | - |"
                     % _first_last(dm.get("context")))
    if ab:
        lines.append("| absolute map tuples | %s | %s |" % (ab.get("tuples"), PAPER["absolute_map_tuples"]))
        if ab.get("authors"):
            lines.append("| Fig. 4d absolute map, squared error on the authors' test goals | %s | %s |"
                         % (_first_last(ab["authors"].get("mean")), PAPER["fig4d_absolute_squared_error"]))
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
            if ae.get("n"):
                lines.append("| %s: Fig. 7d angle error (rad), authors' protocol (in-episode, logged while both "
                             "hands touch; first -> last 100 of %d entries from %d evaluation actions) | %s -> %s | "
                             "%s |" % (obj, ae["n"], ae["attempted"], _fmt(ae["first"]), _fmt(ae["final"]),
                                       PAPER["bimanual_angle_error"] if obj == "box" else "-"))
            lines.append("| %s: bimanual angle error (rad), ours (16 goals from one fixed grasp) | %s | - |"
                         % (obj, _first_last(bb[obj].get("angle"))))
    lines.append("")
    tasks = m.get("tasks", {})
    if tasks:
        lines += ["## Tasks", "", "Success: object within 0.1 of the target position and 0.1 rad of its angle "
                  "(angle ignored for the circle) within the action budget.", "",
                  "Targets: displacement 3 r, r uniform in [-d, d]^2 (the authors' rule); d = 0.2 is ours, "
                  "d = 0.4 the authors'.", "",
                  "| object | peg-in-hole bimanual, d = 0.2 | single arm, d = 0.2 | bimanual, d = 0.4 (authors') | "
                  "single arm, d = 0.4 | pull toward body: bimanual | single arm |", "|---|---|---|---|---|---|---|"]
        authors = m.get("peg_in_hole_authors", {})
        for obj in study.objects:
            t = tasks.get(obj)
            if not t:
                continue
            bi, si = t["peg_in_hole"]["bimanual"], t["peg_in_hole"]["single_arm"]
            pb, ps = t["pull_toward"]["bimanual"], t["pull_toward"]["single_arm"]
            a = authors.get(obj)
            rates = "%s of %d | %s of %d" % (_fmt(a["bimanual"]["success_rate"], 2), a["bimanual"]["n"],
                                             _fmt(a["single_arm"]["success_rate"], 2),
                                             a["single_arm"].get("n", 0)) if a else "- | -"
            lines.append("| %s | %s of %d (mean position error %s) | %s of %d (%s) | %s | %s | %s |" % (
                obj, _fmt(bi["success_rate"], 2), bi["n"], _fmt(bi.get("mean_position_error")),
                _fmt(si["success_rate"], 2), si.get("n", 0), _fmt(si.get("mean_position_error")), rates,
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
        if name == "fig5_affordance_gradients.png" and os.path.exists(study.path("figures", name)):
            lines += _fig5_summary(m, study.objects)
    return "\n".join(lines)


def write_report(out: str | os.PathLike) -> str:
    """Write ``out/report.md`` (:func:`make_report`) atomically; returns its path."""
    path = os.path.join(os.fspath(out), "report.md")
    atomic_write_text(path, make_report(out))
    return path


def plot_sweep(summary: dict[str, dict[str, Any]], path: str, title: str | None = None) -> str:
    """Mean learning curve per configuration of a sweep with its 95 % confidence band (PNG at ``path``)."""
    fig = Figure(figsize=(6.5, 4))
    ax = fig.subplots()
    for config, s in summary.items():
        if s["eval_at"]:
            plot_curve_band(ax, s["eval_at"], s["curves"], label="%s (%d seeds)" % (config, len(s["seeds"])))
    ax.set_xlabel("iterations (evaluated before iteration t, as explauto)")
    ax.set_ylabel("evaluation error")
    ax.set_title(title or "sweep: mean and 95 % confidence band", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path
