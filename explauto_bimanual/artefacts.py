"""The files the study's stages write for its figures beside the learned maps: task episodes, reaching examples.

Written by :mod:`explauto_bimanual.stages`, read by the figures
(:mod:`explauto_bimanual.figures`, :mod:`explauto_bimanual.episode_figures`),
both through :mod:`explauto_bimanual._io`'s npz files (format and version
checked on load, never pickle):

- ``stages/tasks/episode.npz`` and ``pull_episode.npz`` -- a recorded task
  episode (:func:`save_episode`): the object's path, start and target, and the
  sensing trajectory with every body's pose (Fig. 8, the animation);
- ``stages/absolute_map/reaching.npz`` -- goals of both end-effectors reached
  with the learned absolute map, with the arms' postures and the world's
  shapes (:func:`save_reaching`; Fig. 4a-c).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from explauto_bimanual._io import FileFormatError, expect_array, load_npz, save_npz

__all__ = ["EPISODE_FORMAT", "REACHING_FORMAT", "load_episode", "load_reaching", "save_episode", "save_reaching"]

#: Format name of a task episode (``stages/tasks/episode.npz``, ``pull_episode.npz``).
EPISODE_FORMAT = "explauto-bimanual/task-episode"

#: Format name of ``stages/absolute_map/reaching.npz`` (the reaching examples of Fig. 4a-c).
REACHING_FORMAT = "explauto-bimanual/reaching-examples"


def save_episode(path: str, obj: str, episode: Any) -> None:
    """Write a recorded :class:`~explauto_bimanual.tasks.TaskResult` of ``obj`` (:func:`load_episode` reads it)."""
    arrays = {"path": np.asarray(episode.path, dtype=float), "start": np.asarray(episode.start, dtype=float),
              "target": np.asarray(episode.target, dtype=float)}
    tr = episode.trajectory
    if tr is not None:
        arrays.update({"steps": tr.steps, "body_poses": tr.body_poses, "positions": tr.positions,
                       "velocities": tr.velocities, "haptics": tr.haptics})
    meta = {"obj": obj, "success": bool(episode.success), "actions": int(episode.actions),
            "position_error": float(episode.position_error), "angle_error": float(episode.angle_error),
            "trajectory": tr is not None}
    save_npz(path, arrays, meta, fmt=EPISODE_FORMAT, version=1)


def load_episode(path: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """``(arrays, meta)`` of a file :func:`save_episode` wrote (FileFormatError naming it if damaged)."""
    return load_npz(path, fmt=EPISODE_FORMAT, version=1)


def save_reaching(path: str, examples: Mapping[str, Any], geometry: Sequence[Mapping[str, Any]],
                  sips: Sequence[str] = ("s0", "s3")) -> None:
    """Write reaching examples (:func:`load_reaching` reads them).

    Parameters
    ----------
    path : str
    examples : dict
        ``goals``, ``reached`` (n, 2 * len(sips)), ``commands`` (n, m) and
        ``body_poses`` (n, n_bodies, 3), as
        :meth:`~explauto_bimanual.experiments.AbsoluteGoalBabbling.reach` returns.
    geometry : list of dict
        The world's shapes (``PhysicsWorld.geometry()``), which the body poses place.
    sips : sequence of str
        Names of the SIPs whose (x, y) the goals hold, in order.
    """
    arrays = {k: np.asarray(examples[k], dtype=float) for k in ("goals", "reached", "commands", "body_poses")}
    meta = {"sips": list(sips), "geometry": [dict(g) for g in geometry]}
    save_npz(path, arrays, meta, fmt=REACHING_FORMAT, version=1)


def load_reaching(path: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """``(arrays, meta)`` of a file :func:`save_reaching` wrote, its members' shapes checked.

    Raises FileFormatError naming the file if it is damaged or its members do not fit each other.
    """
    arrays, meta = load_npz(path, fmt=REACHING_FORMAT, version=1)
    sips, geometry = meta.get("sips"), meta.get("geometry")
    if not isinstance(sips, list) or not isinstance(geometry, list):
        raise FileFormatError("%r: its metadata needs the lists 'sips' and 'geometry' (of shapes)" % path)
    goals = expect_array(arrays, "goals", path, shape=(None, 2 * len(sips)))
    n = len(goals)
    out = {"goals": goals, "reached": expect_array(arrays, "reached", path, shape=(n, 2 * len(sips))),
           "commands": expect_array(arrays, "commands", path, shape=(n, None)),
           "body_poses": expect_array(arrays, "body_poses", path, shape=(n, None, 3))}
    for shape in geometry:
        if not _is_shape(shape, len(out["body_poses"][0]) if n else 0):
            raise FileFormatError("%r: %.80r in 'geometry' is no shape of the file's bodies (a dict with 'body' "
                                  "-1 or a body's index, 'kind' 'poly' with 'vertices' or 'circle' with 'radius')"
                                  % (path, shape))
    return out, meta


def _is_shape(shape: Any, n_bodies: int) -> bool:
    """Whether ``shape`` is a shape of ``PhysicsWorld.geometry()`` on one of ``n_bodies`` bodies (or static)."""
    def number(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))

    if not isinstance(shape, dict) or not isinstance(shape.get("body"), int) or isinstance(shape["body"], bool):
        return False
    if not -1 <= shape["body"] < n_bodies:
        return False
    if shape.get("kind") == "circle":
        offset = shape.get("offset", [0.0, 0.0])
        return number(shape.get("radius")) and isinstance(offset, list) and len(offset) == 2 and \
            all(map(number, offset))
    vertices = shape.get("vertices")
    return shape.get("kind") == "poly" and isinstance(vertices, list) and len(vertices) >= 3 and all(
        isinstance(v, list) and len(v) == 2 and all(map(number, v)) for v in vertices)
