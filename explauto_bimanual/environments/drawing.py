"""Drawing (matplotlib): the world with its SIPs, velocity arrows and haptic markers, and animations.

Imported only when drawing; the simulation never imports this module. It
works from plain data (``world.geometry()``, body poses, SIP signals), like
pymunk's separate debug-draw backends.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from explauto_bimanual._io import _umask

if TYPE_CHECKING:
    from matplotlib.animation import AbstractMovieWriter, FuncAnimation
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

    from .robot import Robot
    from .sensing import Trajectory

__all__ = ["animate", "draw_robot", "draw_world", "save_animation"]

_COLORS = {"wall": "#7f7f7f", "torso": "#4d4d4d", "arm": "#3b6ea5", "object": "#d98c2b", "pusher": "#5a9e4b"}
_SIP_COLORS = {"arm": "#1f3b73", "object": "#8c3b0c", "pusher": "#2f5f27"}


def _transform(vertices: npt.ArrayLike, pose: Sequence[float] | np.ndarray) -> np.ndarray:
    v = np.asarray(vertices, dtype=float)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.stack([pose[0] + c * v[:, 0] - s * v[:, 1], pose[1] + s * v[:, 0] + c * v[:, 1]], axis=1)


def draw_world(ax: Axes, geometry: Iterable[Mapping[str, Any]], poses: npt.ArrayLike, *,
               sip_positions: npt.ArrayLike | None = None, velocities: npt.ArrayLike | None = None,
               haptics: npt.ArrayLike | None = None, sip_labels: Sequence[str] | None = None,
               sip_groups: Sequence[str] | None = None, velocity_scale: float = 1.0, show_walls: bool = True,
               target: Mapping[str, Any] | None = None, alpha: float = 1.0,
               limits: str | Sequence[float] = "arena") -> Axes:
    """Draw shapes at ``poses`` plus optional SIP markers, velocity arrows and haptic rings.

    Parameters
    ----------
    ax : matplotlib Axes
    geometry : list of dict
        From ``PhysicsWorld.geometry()``.
    poses : (n_bodies, 3) array
    sip_positions, velocities : (n_sips, 2) arrays, optional
    haptics : (n_sips,) array, optional
        Drawn as rings whose size grows with the haptic signal.
    sip_labels : sequence of str, optional
    sip_groups : sequence of str, optional
        'arm', 'object' or 'pusher' per SIP (marker colour).
    target : dict, optional
        ``{'geometry': [...], 'pose': (x, y, angle)}`` of a ghost target (drawn dashed).
    limits : 'arena', 'auto' or (xmin, xmax, ymin, ymax)
    """
    from matplotlib.patches import Circle, Polygon

    poses = np.asarray(poses, dtype=float)
    for shape in geometry:
        role = shape.get("role", "wall")
        if role == "wall" and not show_walls:
            continue
        pose = (0.0, 0.0, 0.0) if shape["body"] < 0 else poses[shape["body"]]
        color = _COLORS.get(role, "#999999")
        if shape["kind"] == "circle":
            centre = _transform([shape.get("offset", (0.0, 0.0))], pose)[0]
            ax.add_patch(Circle(centre, shape["radius"], facecolor=color, edgecolor="k", lw=0.6, alpha=alpha))
            # a radius line shows rotation
            tip = _transform([(shape["radius"], 0.0)], pose)[0]
            ax.plot([centre[0], tip[0]], [centre[1], tip[1]], color="k", lw=0.6, alpha=alpha)
        else:
            ax.add_patch(Polygon(_transform(shape["vertices"], pose), closed=True, facecolor=color, edgecolor="k",
                                 lw=0.6, alpha=alpha))
    if target is not None:
        for shape in target["geometry"]:
            pose = target["pose"]
            if shape["kind"] == "circle":
                centre = _transform([shape.get("offset", (0.0, 0.0))], pose)[0]
                ax.add_patch(Circle(centre, shape["radius"], fill=False, ls="--", edgecolor="k", lw=1.0))
            else:
                ax.add_patch(Polygon(_transform(shape["vertices"], pose), closed=True, fill=False, ls="--",
                                     edgecolor="k", lw=1.0))
    if sip_positions is not None:
        p = np.asarray(sip_positions)
        groups = sip_groups if sip_groups is not None else ["arm"] * len(p)
        colors = [_SIP_COLORS.get(g, "k") for g in groups]
        if haptics is not None:
            h = np.asarray(haptics)
            touching = h > 0.01
            if touching.any():
                ax.scatter(p[touching, 0], p[touching, 1], s=40 + 400 * h[touching], facecolors="none",
                           edgecolors="#c0392b", linewidths=1.2, zorder=4)
        ax.scatter(p[:, 0], p[:, 1], c=colors, s=18, zorder=5)
        if velocities is not None:
            v = np.asarray(velocities) * velocity_scale
            moving = np.linalg.norm(v, axis=1) > 1e-6
            if moving.any():
                ax.quiver(p[moving, 0], p[moving, 1], v[moving, 0], v[moving, 1], angles="xy", scale_units="xy",
                          scale=1.0, color="#2c7a2c", width=0.004, zorder=6)
        if sip_labels is not None:
            for (x, y), label in zip(p, sip_labels):
                ax.annotate(label, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7, zorder=7)
    ax.set_aspect("equal")
    if limits == "arena":
        ax.set_xlim(-3.3, 3.3)
        ax.set_ylim(-1.3, 5.3)
    elif not isinstance(limits, str):
        ax.set_xlim(limits[0], limits[1])
        ax.set_ylim(limits[2], limits[3])
    elif limits != "auto":
        raise ValueError("The 'limits' parameter of draw_world must be 'arena', 'auto' or (xmin, xmax, ymin, ymax). "
                         "Got %r instead." % (limits,))
    return ax


def draw_robot(ax: Axes, robot: Robot, *, labels: bool = True, velocities: bool = True, haptics: bool = True,
               velocity_scale: float = 1.0, **kwargs: Any) -> Axes:
    """Draw a robot (``BimanualTorso`` or ``MobilePusher``) in its current state."""
    obs = robot.observe()
    groups = [s.group for s in robot.sensor.sips]
    return draw_world(ax, robot.world.geometry(), robot.world.body_poses(), sip_positions=obs.positions,
                      velocities=obs.velocities if velocities else None, haptics=obs.haptics if haptics else None,
                      sip_labels=robot.sip_labels if labels else None, sip_groups=groups,
                      velocity_scale=velocity_scale, **kwargs)


def animate(robot: Robot, trajectory: Trajectory | None, *, every: int = 5, velocity_scale: float = 1.0,
            figsize: tuple[float, float] = (5, 5), title: str | None = None, target: Mapping[str, Any] | None = None,
            limits: str | Sequence[float] = "arena") -> FuncAnimation:
    """A ``matplotlib.animation.FuncAnimation`` of a recorded trajectory of ``robot``.

    Its figure is a bare ``matplotlib.figure.Figure`` (not registered with pyplot), so
    no backend is needed and nothing stays open; display it with ``to_jshtml()``.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.figure import Figure

    if trajectory is None or len(trajectory.steps) == 0:
        raise ValueError("The 'trajectory' parameter of animate must hold at least one step.")
    geometry = robot.world.geometry()
    groups = [s.group for s in robot.sensor.sips]
    frames = list(range(0, len(trajectory.steps), max(1, int(every))))
    fig = Figure(figsize=figsize)
    ax = fig.add_subplot()

    def draw(k: int) -> list[Artist]:
        # the last frame's artists go, the axes stay: clearing them would rebuild every tick at every frame
        for artist in [*ax.patches, *ax.lines, *ax.collections, *ax.texts]:
            artist.remove()
        ax.ignore_existing_data_limits = True  # limits='auto' fits this frame's artists only, as after a clear
        i = frames[k]
        draw_world(ax, geometry, trajectory.body_poses[i], sip_positions=trajectory.positions[i],
                   velocities=trajectory.velocities[i], haptics=trajectory.haptics[i], sip_groups=groups,
                   velocity_scale=velocity_scale, target=target, limits=limits)
        ax.set_title(title or "step %d" % trajectory.steps[i], fontsize=9)
        return []

    return FuncAnimation(fig, draw, frames=len(frames), blit=False)


def save_animation(robot: Robot, trajectory: Trajectory | None, path: str | os.PathLike[str], *, fps: int = 20,
                   every: int = 5, **kwargs: Any) -> str | os.PathLike[str]:
    """Write a trajectory as a GIF (Pillow) or MP4 (needs ffmpeg), chosen by ``path``'s suffix."""
    from matplotlib import animation

    ext = os.path.splitext(path)[1].lower()
    if ext not in (".gif", ".mp4"):
        raise ValueError("The 'path' parameter of save_animation must end in .gif or .mp4. Got %r instead." % path)
    anim = animate(robot, trajectory, every=every, **kwargs)
    writer: AbstractMovieWriter
    if ext == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        if not animation.FFMpegWriter.isAvailable():
            raise RuntimeError("MP4 export needs ffmpeg on the PATH; write a .gif instead.")
        writer = animation.FFMpegWriter(fps=fps)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    # a unique temporary name (two processes may write the same path); it keeps the suffix, which picks the format
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix="-" + os.path.basename(path), dir=directory)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600; the result gets the usual mode
    try:
        anim.save(tmp, writer=writer)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
