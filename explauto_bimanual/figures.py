"""The study's figures of metrics and learned maps, and :func:`make_figures` (presentation layer).

Everything here reads a study's output folder -- ``metrics.json`` (which
:class:`~explauto_bimanual.study.Study` writes from the stages' ``done.json``
files) and the ``.npz`` artefacts under ``stages/`` -- and never runs an
experiment, so the figures of a finished or half-finished study can be redrawn
with :func:`make_figures`; a figure whose files are absent is skipped. The
figures of the robot itself (Figs. 4a-c, 8 and the animation) are in
:mod:`explauto_bimanual.episode_figures`; the report's text in
:mod:`explauto_bimanual.reporting`. Figures are drawn on
``matplotlib.figure.Figure`` objects (no pyplot, no backend to choose).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from explauto_bimanual import episode_figures as E
from explauto_bimanual._study_folder import StudyFolder
from explauto_bimanual.claim_measures import FIG6_QUERIES, FIG7_GOALS, FIG7_GRID
from explauto_bimanual.task_stages import CONTROLLER_LABELS

__all__ = ["FIGURES", "make_figures", "plot_curve_band", "plot_sweep"]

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


def _event_learner(path: str) -> Any:
    from explauto_bimanual.experiments import EventLearner

    return EventLearner.load(path) if os.path.exists(path) else None


def _fig_reachability(study: StudyFolder) -> str | None:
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
    return study.save(fig, "fig3_reachability.png")


def _moving_average(values: Sequence[float], window: int = 20) -> np.ndarray:
    """Trailing mean over up to ``window`` values: the smoothing of the authors' Fig. 4 curves (notebook 01)."""
    from explauto_bimanual.experiments import sliding_mean

    return sliding_mean(values, window)


def _fig_learning_curves(study: StudyFolder) -> str | None:
    m = study.metrics
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
    ab = m.get("absolute_map")
    if ab and ab.get("eval_at"):
        authors = ab.get("authors")
        if authors and authors.get("eval_at"):
            x = authors["eval_at"]
            axes[0].fill_between(x, authors["min"], authors["max"], alpha=0.2, label="min-max over their goals")
            line, = axes[0].plot(x, authors["mean"], lw=0.5, alpha=0.5)
            axes[0].plot(x, _moving_average(authors["mean"]), color=line.get_color(),
                         label="authors' test goals (occupancy maps), 20-evaluation mean")
        axes[0].plot(ab["eval_at"], ab["mean"], "--", label="ours: fixed reachable goals")
        axes[0].set_title("Fig. 4d: absolute map, goal babbling (%d tuples)" % ab["tuples"], fontsize=10)
        axes[0].set_xlabel("goals")
        axes[0].set_ylabel("squared error")
        axes[0].legend(fontsize=8)
    dm = m.get("delta_maps")
    if dm and dm.get("eval_at"):
        authors = dm.get("authors")
        if authors and authors.get("absolute"):
            line, = axes[1].plot(authors["eval_at"], authors["absolute"], lw=0.5, alpha=0.5)
            axes[1].plot(authors["eval_at"], _moving_average(authors["absolute"]), color=line.get_color(),
                         label="authors' test goals (s, uniform Δs), 20-evaluation mean")
        for key, label in (("absolute", "ours: fixed reachable goals"), ("context", "ours: delta goals in context"),
                           ("forward", "ours: forward prediction")):
            if dm.get(key):
                axes[1].plot(dm["eval_at"], dm[key], "--", label=label)
        axes[1].set_title("Fig. 4e: delta map, Context Goal Babbling (%d tuples)" % dm["tuples"], fontsize=10)
        axes[1].set_xlabel("delta goals")
        axes[1].set_ylabel("error (norm)")
        axes[1].legend(fontsize=8)
    fig.tight_layout()
    return study.save(fig, "fig4_learning_curves.png")


def _fig_events(study: StudyFolder) -> str | None:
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
    return study.save(fig, "fig_event_learning.png")



#: Fig. 7a-c's arrows are this many times the displacements they stand for.
_FIG7_SCALE = 1.5


def _fig7_panel(ax: Axes, bimanual: Any, spec: Any, goal: tuple[float, float], name: str, obj: str) -> None:
    """One panel of Fig. 7a-c: the hands' movements the bimanual map's inverse gives for ``goal`` on the grid.

    The wanted object motion is the same at every position: it is drawn once, in the panel's corner. The object
    is outlined once, at the grid's centre, for scale (outlines at every position would overlap: the grid's
    spacing is below the object's size); a cross marks each queried position, the left hand's arrow starts
    left of it, the right hand's right of it.
    """
    from explauto_bimanual import affordances as A

    xs, ys = np.meshgrid(*FIG7_GRID)
    positions = np.c_[xs.ravel(), ys.ravel()]
    bg = A.bimanual_gradient(bimanual, positions, goal)
    A.plot_object_outline(ax, spec, np.r_[positions[len(positions) // 2], 0.0], edgecolor="0.75", ls=":", lw=1.0)
    ax.plot(positions[:, 0], positions[:, 1], "+", color="0.3", ms=7)
    for side, offset, color in (("left", -0.12, "tab:blue"), ("right", 0.12, "tab:red")):
        d = bg[side] * _FIG7_SCALE
        ax.quiver(positions[:, 0] + offset, positions[:, 1], d[:, 0], d[:, 1], angles="xy", scale_units="xy",
                  scale=1.0, color=color, width=0.007)
    corner = np.array([-0.75, 1.72]) - _FIG7_SCALE * np.minimum(np.asarray(goal), 0.0)
    ax.annotate("", xy=corner + _FIG7_SCALE * np.asarray(goal), xytext=corner,
                arrowprops=dict(arrowstyle="->", color="k", lw=1.5))
    ax.text(-0.42, 1.72, "object motion", fontsize=7, va="center")
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylim(-0.05, 1.95)
    ax.set_title("%s %s" % (obj, name), fontsize=9)
    ax.tick_params(labelsize=7)


def _fig_bimanual(study: StudyFolder) -> str | None:
    """Fig. 7: (a-c) the hands' movements to move the object up, down, left and right, queried from the bimanual
    map on the authors' grid of object positions; (d) the bimanual map's learning curves."""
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
    fig = Figure(figsize=(15, 8.4))
    grid = fig.add_gridspec(2, 4, height_ratios=(1.1, 1.0))
    for k, (goal, name) in enumerate(FIG7_GOALS):
        _fig7_panel(fig.add_subplot(grid[0, k]), bimanual, spec, goal, name, obj)
    curves = [fig.add_subplot(grid[1, :2]), fig.add_subplot(grid[1, 2:])]
    for o in study.objects:
        e = bb.get(o)
        if e and e.get("eval_at"):
            curves[0].plot(e["eval_at"], e["mse"], label=o)
            line, = curves[1].plot(e["eval_at"], e["angle"], "--", label="%s: ours (fixed grasp)" % o)
            authors = e.get("authors_eval") or {}
            if authors.get("curve"):
                curves[1].plot(authors["at"], authors["curve"], color=line.get_color(),
                               label="%s: authors' (in-episode, 100-entry mean)" % o)
    curves[0].set_title("bimanual map: squared error of <ds6, alpha> (16 directions)", fontsize=9)
    curves[1].set_title("Fig. 7d: angle between goal and object motion (rad)", fontsize=9)
    for ax in curves:
        ax.set_xlabel("behaviour-based goals")
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 7a-c: the hands' movements (blue left, red right) the bimanual map gives for the object "
                 "motion drawn black, at each object position (+); arrows %g x the displacements" % _FIG7_SCALE,
                 fontsize=10)
    fig.tight_layout()
    return study.save(fig, "fig7_bimanual.png")


def _fig_tasks(study: StudyFolder) -> str | None:
    t = study.metrics.get("tasks")
    if not t:
        return None
    objs = [o for o in study.objects if o in t]
    if not objs:
        return None
    authors = study.metrics.get("peg_in_hole_authors", {})
    panels = [("d = 0.2 (ours)", {o: t[o]["peg_in_hole"] for o in objs})]
    if all(o in authors for o in objs):
        panels.insert(0, ("d = 0.4 (the authors' placement)", {o: authors[o] for o in objs}))
    fig = Figure(figsize=(5.2 * len(panels), 3.6))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    x = np.arange(len(objs))
    for ax, (title, pegs) in zip(axes, panels):
        bars = [(label, [(pegs[o].get(key) or {}).get("success_rate", np.nan) for o in objs])
                for key, label in CONTROLLER_LABELS if any(key in pegs[o] for o in objs)]
        width = 0.8 / len(bars)
        for k, (label, values) in enumerate(bars):
            ax.bar(x - 0.4 + width * (k + 0.5), values, width, label=label)
        ax.set_xticks(x, objs)
        ax.set_ylim(0, 1)
        ax.set_ylabel("success rate")
        n = pegs[objs[0]]["bimanual"].get("n", 0) if objs else 0
        ax.set_title("peg-in-hole, %s: %d targets per object" % (title, n), fontsize=9)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return study.save(fig, "fig_task_success.png")


def _fig_transfer(study: StudyFolder) -> str | None:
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
    return study.save(fig, "fig_transfer.png")


def _fig5_positions() -> list[tuple[float, float, float]]:
    """Fig. 5's object poses: the paper's (0, 1.5), the authors' code's (0, 1), then the other AG positions."""
    from explauto_bimanual.affordances import FIG5_POSITIONS
    from explauto_bimanual.stages import AG_POSITIONS

    out: list[tuple[float, float, float]] = []
    for pos in (*FIG5_POSITIONS.values(), *AG_POSITIONS):
        if pos not in out:
            out.append(pos)
    return out


def _fig_affordance_gradients(study: StudyFolder) -> str | None:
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
    return study.save(fig, "fig5_affordance_gradients.png")


def _fig_objects_vs_pusher(study: StudyFolder) -> str | None:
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
        panels = ((learners[obj], *FIG6_QUERIES["torso"], "torso %s: AG_6,7,0 (%d tuples)"),
                  (pushers[obj], *FIG6_QUERIES["pusher"], "mobile pusher %s (%d tuples)"))
        for c, (learner, pose, radius, title) in enumerate(panels):
            tp = None if learner is None else learner.two_points.get(0)
            if tp is None or not tp.size():
                axes[r, c].set_axis_off()
                continue
            ag = A.two_point_gradient(tp, pose, marker=spec.marker, marker_rotates=spec.marker_rotates, radius=radius)
            title = title % (obj, tp.size())
            A.plot_gradient(axes[r, c], ag, object_spec=spec, scale=2.0, rotation_scale=0.5, title=title)
    fig.tight_layout()
    return study.save(fig, "fig6_objects_vs_pusher.png")


#: The figures :func:`make_figures` draws, in order: (name, function of the study folder returning the path
#: drawn, or None when its files are absent; ``animation_guided`` draws one GIF per object and returns the first's).
FIGURES: tuple[tuple[str, Callable[[StudyFolder], str | None]], ...] = (
    ("fig3", _fig_reachability), ("fig4abc", E.fig_reaching), ("fig4", _fig_learning_curves),
    ("events", _fig_events), ("fig5", _fig_affordance_gradients), ("fig6", _fig_objects_vs_pusher),
    ("fig7", _fig_bimanual), ("fig8", E.fig_peg_in_hole), ("fig8_pull", E.fig_pull_toward),
    ("animation", E.animation_peg_in_hole), ("animation_guided", E.animation_guided), ("tasks", _fig_tasks),
    ("transfer", _fig_transfer))


def make_figures(out: str | os.PathLike) -> dict[str, str]:
    """Draw into ``out/figures`` every figure the study folder ``out``'s finished stages allow; returns
    ``{name: path}`` (names of :data:`FIGURES`)."""
    study = StudyFolder(out)
    os.makedirs(study.path("figures"), exist_ok=True)
    drawn = {}
    for name, draw in FIGURES:
        path = draw(study)
        if path is not None:
            drawn[name] = path
    return drawn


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

