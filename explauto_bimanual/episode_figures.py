"""Figures of the robot itself, drawn from the body poses a study's stages recorded (presentation layer).

- Fig. 4a-c (:func:`fig_reaching`): goal pairs of the end-effectors reached with the learned absolute map,
  the arms at the posture reached, targets as crosses and the errors dashed
  (``stages/absolute_map/reaching.npz``);
- Fig. 8 (:func:`fig_peg_in_hole`): the object's poses along the peg-in-hole episode
  (``stages/tasks/episode.npz``), and its animation (:func:`animation_peg_in_hole`);
- per object, the guided controller's recorded peg-in-hole episode as an animation (:func:`animation_guided`,
  ``stages/tasks/guided_episode_<obj>.npz``; the paper has no such figure);
- Fig. 8 as the paper's "pull toward the agent" sequence (:func:`fig_pull_toward`): snapshots of the torso,
  arms and object along the recorded pull (``stages/tasks/pull_episode.npz``).

Each function takes the study folder and returns the path it drew, or None when the files it needs are
absent (a study made before they existed, or a stage not yet run). The arms and objects are drawn by
:func:`~explauto_bimanual.environments.drawing.draw_world` on ``matplotlib.figure.Figure`` objects.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from explauto_bimanual._study_folder import StudyFolder

__all__ = ["animation_guided", "animation_peg_in_hole", "fig_peg_in_hole", "fig_pull_toward", "fig_reaching",
           "snapshot_indices"]

#: Colours of the left and right end-effectors' targets and errors.
_SIDES = (("s0 (left hand)", "tab:blue"), ("s3 (right hand)", "tab:red"))


def fig_reaching(study: StudyFolder) -> str | None:
    """Fig. 4a-c: per goal pair, the arms at the posture the absolute map reached, targets (crosses), reached
    positions (dots) and their errors (dashed)."""
    from explauto_bimanual.artefacts import load_reaching
    from explauto_bimanual.environments.drawing import draw_world

    if "absolute_map" not in study.metrics or not study.exists("stages", "absolute_map", "reaching.npz"):
        return None
    arrays, meta = load_reaching(study.path("stages", "absolute_map", "reaching.npz"))
    goals, reached = arrays["goals"], arrays["reached"]
    n = len(goals)
    # every panel shows the torso and what its arms reach: the bodies' centres, targets and ends, with a margin
    points = np.vstack([arrays["body_poses"][:, :, :2].reshape(-1, 2), goals.reshape(-1, 2),
                        reached.reshape(-1, 2), [(0.0, -0.3)]])
    lo, hi = points.min(axis=0) - 0.7, points.max(axis=0) + 0.7
    fig = Figure(figsize=(3.6 * n, 3.8))
    axes = np.atleast_1d(fig.subplots(1, n))
    for k, ax in enumerate(axes):
        draw_world(ax, meta["geometry"], arrays["body_poses"][k], show_walls=False, alpha=0.8,
                   limits=(lo[0], hi[0], lo[1], hi[1]))
        for j, (label, color) in enumerate(_SIDES):
            g, r = goals[k, 2 * j:2 * j + 2], reached[k, 2 * j:2 * j + 2]
            ax.plot([g[0], r[0]], [g[1], r[1]], "--", color=color, lw=1.2)
            ax.plot(*g, "x", color=color, ms=10, mew=2.2, label="target " + label)
            ax.plot(*r, "o", color=color, ms=5, mfc="none", mew=1.5, label="reached")
        error = float(np.sum((reached[k] - goals[k]) ** 2))
        ax.set_title("(%s) squared error %.3f" % ("abcdefgh"[k % 8], error), fontsize=9)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Fig. 4a-c: bimanual reaching with the learned absolute map: target (x), end position (o), "
                 "error (dashed)", fontsize=10)
    fig.tight_layout()
    return study.save(fig, "fig4abc_reaching.png")


def _episode(study: StudyFolder, name: str) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
    """The episode file ``stages/tasks/<name>`` (None when the stage has not run or the file is absent)."""
    from explauto_bimanual.artefacts import load_episode

    if "tasks" not in study.metrics or not study.exists("stages", "tasks", name):
        return None
    return load_episode(study.path("stages", "tasks", name))


def _outcome(meta: dict[str, Any]) -> str:
    return "%d actions, %s (position error %.2f)" % (meta["actions"], "success" if meta["success"] else
                                                     "target not reached", meta["position_error"])


def fig_peg_in_hole(study: StudyFolder) -> str | None:
    """Fig. 8: the object's poses after each action of the peg-in-hole episode, and its target (dashed)."""
    from matplotlib import colormaps

    from explauto_bimanual.affordances import plot_object_outline
    from explauto_bimanual.environments import make_object

    episode = _episode(study, "episode.npz")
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
    return study.save(fig, "fig8_peg_in_hole.png")


def snapshot_indices(n_steps: int, n_frames: int) -> np.ndarray:
    """``n_frames`` (at most ``n_steps``) distinct step indices spread evenly from the first step to the last."""
    if n_steps < 1 or n_frames < 1:
        raise ValueError("snapshot_indices: n_steps=%r and n_frames=%r must both be at least 1"
                         % (n_steps, n_frames))
    return np.unique(np.round(np.linspace(0, n_steps - 1, min(n_frames, n_steps))).astype(int))


def _robot_and_target(meta: dict[str, Any], target: np.ndarray) -> tuple[Any, dict[str, Any]]:
    """A torso rebuilt with the episode's object (its shapes place the recorded poses) and the dashed target."""
    from explauto_bimanual.environments import BimanualTorso

    robot = BimanualTorso(obj=meta["obj"])
    shape = [dict(g, body=-1) for g in robot.world.geometry() if g.get("role") == "object"]
    return robot, {"geometry": shape, "pose": target}


def fig_pull_toward(study: StudyFolder, n_frames: int = 6) -> str | None:
    """Fig. 8 as in the paper: ``n_frames`` snapshots of the bimanual "pull toward the agent" episode (torso, arms,
    object, the hands' contacts ringed, the target dashed)."""
    from explauto_bimanual.environments.drawing import draw_world

    episode = _episode(study, "pull_episode.npz")
    if episode is None or not episode[1]["trajectory"]:
        return None
    arrays, meta = episode
    robot, target = _robot_and_target(meta, arrays["target"])
    geometry, groups = robot.world.geometry(), [s.group for s in robot.sensor.sips]
    frames = snapshot_indices(len(arrays["steps"]), n_frames)
    fig = Figure(figsize=(3.2 * len(frames), 3.4))
    axes = np.atleast_1d(fig.subplots(1, len(frames)))
    start = int(arrays["steps"][0])
    for ax, i in zip(axes, frames):
        draw_world(ax, geometry, arrays["body_poses"][i], sip_positions=arrays["positions"][i],
                   haptics=arrays["haptics"][i], sip_groups=groups, target=target, show_walls=False,
                   limits=(-2.0, 2.0, -0.6, 2.6))
        ax.set_title("step %d" % (int(arrays["steps"][i]) - start), fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle("Fig. 8: bimanual pull of the %s toward the agent, from (%g, %g) to the dashed target: %s"
                 % (meta["obj"], arrays["start"][0], arrays["start"][1], _outcome(meta)), fontsize=10)
    fig.tight_layout()
    return study.save(fig, "fig8_pull_toward.png")


#: An animation draws a frame every ``ANIMATION_EVERY`` physics steps, or every more of them for a long episode,
#: so that it has at most ``ANIMATION_MAX_FRAMES`` frames (16 s at 15 frames per second): a failed 40-action
#: episode of about 8 000 steps would otherwise take 670 frames, 45 s to watch and most of a report's drawing time.
ANIMATION_EVERY = 12
ANIMATION_MAX_FRAMES = 240


def animation_every(n_steps: int) -> int:
    """The physics steps between two frames of the animation of an ``n_steps``-step episode."""
    return max(ANIMATION_EVERY, -(-int(n_steps) // ANIMATION_MAX_FRAMES))


def _animation(study: StudyFolder, episode_file: str, gif: str) -> str | None:
    """The recorded episode ``stages/tasks/<episode_file>`` as ``figures/<gif>``, a frame every
    :func:`animation_every` physics steps, drawn on a torso rebuilt with the episode's object; None when the file
    is absent or holds no recording."""
    from explauto_bimanual.environments import Trajectory
    from explauto_bimanual.environments.drawing import save_animation

    episode = _episode(study, episode_file)
    if episode is None or not episode[1]["trajectory"]:
        return None
    arrays, meta = episode
    robot, target = _robot_and_target(meta, arrays["target"])
    trajectory = Trajectory(arrays["steps"], arrays["body_poses"], arrays["positions"], arrays["velocities"],
                            arrays["haptics"], ())
    path = study.path("figures", gif)
    save_animation(robot, trajectory, path, every=animation_every(len(arrays["steps"])), fps=15, target=target,
                   limits=(-2.2, 2.2, -0.6, 2.6))
    return path


def animation_peg_in_hole(study: StudyFolder) -> str | None:
    """The peg-in-hole episode of Fig. 8 (the paper's controller) as ``figures/peg_in_hole.gif``."""
    return _animation(study, "episode.npz", "peg_in_hole.gif")


def animation_guided(study: StudyFolder) -> str | None:
    """Per object of the study, its recorded guided peg-in-hole episode (``stages/tasks/guided_episode_<obj>.npz``:
    the guided controller's first successful one, the first if none succeeded) as ``figures/guided_<obj>.gif``;
    returns the first GIF's path (None when no object has a recorded guided episode)."""
    paths = [_animation(study, "guided_episode_%s.npz" % obj, "guided_%s.gif" % obj) for obj in study.objects]
    return next((p for p in paths if p is not None), None)
