"""Two of the paper's claims measured on a finished study's saved maps (analysis layer; no simulation).

* "only few 50 tuples are necessary to start to observe consistent bimanual
  affordances" (section 5.3): :func:`tuple_consistency` compares the bimanual
  affordance gradient (Fig. 7a-c: the hands' movements the bimanual map's
  inverse gives for an object motion, on the figure's grid and goals) of the
  map's first ``n`` tuples with that of the whole map;
* what the bimanual map learned to do (:func:`motion_coverage`: how many of
  its tuples move the object away from the body, toward it, sideways), which
  limits what a controller on it can do;
* Fig. 6, "no rotation is predicted for the circular object":
  :func:`two_point_rotation` is the mean predicted rotation of the two-point
  map's gradient AG_6,7,0, queried as Fig. 6 queries it.

:func:`measure_study` takes both from a study folder's ``stages/`` files;
:func:`explauto_bimanual.multiseed.summarize` puts them in ``summary.json``
over seeds.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from explauto_bimanual import affordances as A

__all__ = ["CONSISTENCY_SIZES", "FIG6_QUERIES", "FIG7_GOALS", "FIG7_GRID", "first_tuples", "measure_study",
           "motion_coverage", "tuple_consistency", "two_point_rotation"]

#: Fig. 7a-c's grid of object positions: the authors' (notebook 07-RobotObjectTwoArmsAG), x values and y values.
FIG7_GRID = ((-0.5, 0.0, 0.5), (0.5, 1.0, 1.5))

#: Fig. 7a-c's panels: the wanted object motion (per action) and its name.
FIG7_GOALS = (((0.0, 0.15), "up (away from the torso)"), ((0.0, -0.15), "down (toward the torso)"),
              ((-0.15, 0.0), "left"), ((0.15, 0.0), "right"))
_FIG7_MOTIONS = tuple(goal for goal, _ in FIG7_GOALS)

#: The map sizes :func:`measure_study` compares with the whole map (the paper's claim is about 50).
CONSISTENCY_SIZES = (10, 25, 50, 100, 200, 500, 1000)

#: Where Fig. 6's panels query the two-point gradients: per body, the object's pose and the radius of the
#: incidence points (the mobile pusher's map was learned around (0, 1.3)).
FIG6_QUERIES = {"torso": ((0.0, 1.0, 0.0), 0.5), "pusher": ((0.0, 1.3, 0.0), 0.6)}


def first_tuples(sensory_map: Any, n: int) -> Any:
    """A copy of ``sensory_map`` holding only its first ``n`` tuples (the map as it was after ``n`` updates),
    in exploit mode."""
    from explauto_bimanual._validation import check_int

    if not sensory_map.size():
        raise ValueError("The 'sensory_map' parameter of first_tuples must hold tuples. Got an empty map instead.")
    n = check_int(n, "n", low=1, high=sensory_map.size(), owner="first_tuples")
    copy = type(sensory_map)(**sensory_map._init_args())
    arrays, meta = sensory_map.get_state()
    rows = arrays["rows"][:n]
    # explauto's bootstrap flag: a sensory value other than the first one among these tuples
    first_s = arrays["first_s"]
    bootstrapped = bool(np.any(rows[:, len(rows[0]) - len(first_s):] != first_s))
    copy.set_state(dict(arrays, rows=rows), dict(meta, bootstrapped_s=bootstrapped))
    copy.mode = "exploit"
    return copy


def _hand_moves(bimanual_map: Any, positions: np.ndarray, goals: Sequence[Any]) -> np.ndarray:
    """(G * P, 4): both hands' movements (left x, y, right x, y) for every goal at every grid position."""
    return np.concatenate([np.c_[bg["left"], bg["right"]] for bg in
                           (A.bimanual_gradient(bimanual_map, positions, goal) for goal in goals)])


def _cosines(a: np.ndarray, b: np.ndarray, min_norm: float = 1e-9) -> np.ndarray:
    """Row-wise cosine of ``a`` and ``b`` (0 where either row is below ``min_norm``)."""
    na, nb = np.linalg.norm(a, axis=-1), np.linalg.norm(b, axis=-1)
    ok = (na > min_norm) & (nb > min_norm)
    return np.where(ok, np.sum(a * b, axis=-1) / np.where(ok, na * nb, 1.0), 0.0)


def tuple_consistency(bimanual_map: Any, sizes: Sequence[int] = CONSISTENCY_SIZES,
                      grid: Sequence[Sequence[float]] = FIG7_GRID,
                      goals: Sequence[Any] = _FIG7_MOTIONS) -> dict[str, Any]:
    """How well the bimanual affordance gradient of the map's first ``n`` tuples agrees with the whole map's.

    The agreement is the mean cosine, over Fig. 7a-c's grid positions and goals, between the two hands'
    movements (one 4-vector per query) of the truncated map's inverse and of the whole map's (1: the same
    movements). ``chance`` is the agreement of a map that answers every query with a stored tuple drawn at
    random (the mean cosine of every stored tuple's hand movements with the whole map's answer), and
    ``half`` that of the map's first half, for reference.

    Returns
    -------
    dict
        ``tuples`` (the whole map's size), ``sizes`` (those of ``sizes`` below it), ``agreement`` (one value
        per size), ``half`` and ``chance``.
    """
    xs, ys = np.meshgrid(*grid)
    positions = np.c_[xs.ravel(), ys.ravel()]
    whole = first_tuples(bimanual_map, bimanual_map.size())
    reference = _hand_moves(whole, positions, goals)
    n = bimanual_map.size()
    used = [int(s) for s in sizes if s < n]
    agreement = [float(np.mean(_cosines(_hand_moves(first_tuples(bimanual_map, s), positions, goals), reference)))
                 for s in used]
    half = float(np.mean(_cosines(_hand_moves(first_tuples(bimanual_map, max(1, n // 2)), positions, goals),
                                  reference)))
    stored = np.asarray(bimanual_map.tuples()["actuator_vel"], dtype=float)  # (n, 4): left and right hand moves
    chance = float(np.mean(_cosines(stored[None, :, :], reference[:, None, :])))
    return {"tuples": n, "sizes": used, "agreement": agreement, "half": half, "chance": chance}


def two_point_rotation(two_point_map: Any, spec: Any, pose: Sequence[float] = FIG6_QUERIES["torso"][0],
                       radius: float = FIG6_QUERIES["torso"][1]) -> dict[str, Any]:
    """The rotation Fig. 6 draws, as one number: AG_6,7,j queried as the figure queries it (20 pushes toward the
    centre from ``radius`` away, at the map's median actuator speed, every direction drawn).

    Returns ``rotation`` (the mean absolute predicted angular velocity), ``speed`` (the mean predicted speed of
    the object centre) and ``relative`` (``rotation * |s7 - s6| / speed``: how far the marker turns about the
    centre for each unit the centre moves; 0 when nothing moves).
    """
    ag = A.two_point_gradient(two_point_map, pose, marker=spec.marker, marker_rotates=spec.marker_rotates,
                              radius=radius)
    assert ag.rotation is not None  # a two-point map's gradient has rotations
    rotation = float(np.mean(np.abs(ag.rotation)))
    speed = float(np.mean(np.linalg.norm(ag.effect, axis=-1)))
    arm = float(np.linalg.norm(spec.marker))
    return {"rotation": rotation, "speed": speed, "relative": rotation * arm / speed if speed > 0 else 0.0,
            "directions": len(ag.rotation)}


def motion_coverage(bimanual_map: Any, threshold: float = 0.05) -> dict[str, float]:
    """What the bimanual map holds: the fractions of its tuples whose object displacement per action goes away
    from the body (``dy > threshold``), toward it (``dy < -threshold``) and sideways (``|dx| > threshold``)."""
    v = np.asarray(bimanual_map.tuples()["target_vel"], dtype=float).reshape(-1, 2)
    if not len(v):
        return {"away": float("nan"), "toward": float("nan"), "sideways": float("nan")}
    return {"away": float(np.mean(v[:, 1] > threshold)), "toward": float(np.mean(v[:, 1] < -threshold)),
            "sideways": float(np.mean(np.abs(v[:, 0]) > threshold))}


def measure_study(folder: str | os.PathLike, objects: Sequence[str]) -> dict[str, Any]:
    """The measures from a study folder's saved maps: ``{"consistency": {obj: ...}, "coverage": {obj: ...},
    "fig6": {obj: {"torso": ..., "pusher": ...}}}`` for every object whose maps are there (stages ``bimanual``,
    ``events`` and ``pusher``)."""
    from explauto_bimanual.environments import make_object
    from explauto_bimanual.experiments import EventLearner
    from explauto_bimanual.sensorimotor_models import SensoryMap

    folder = os.fspath(folder)
    out: dict[str, Any] = {"consistency": {}, "coverage": {}, "fig6": {}}
    for obj in objects:
        bimanual = _load(SensoryMap.load, os.path.join(folder, "stages", "bimanual", "bimanual_%s.npz" % obj))
        if bimanual is not None and bimanual.size():
            out["consistency"][obj] = tuple_consistency(bimanual)
            out["coverage"][obj] = motion_coverage(bimanual)
        spec = make_object(obj)
        for who, stage in (("torso", "events"), ("pusher", "pusher")):
            learner = _load(EventLearner.load, os.path.join(folder, "stages", stage, "learner_%s.npz" % obj))
            tp = None if learner is None else learner.two_points.get(0)
            if tp is not None and tp.size():
                out["fig6"].setdefault(obj, {})[who] = two_point_rotation(tp, spec, *FIG6_QUERIES[who])
    return out


def _load(load: Any, path: str) -> Any:
    """``load(path)``, or None when the file is absent or not a readable map (the measure is then left out)."""
    from explauto_bimanual._io import FileFormatError

    if not os.path.exists(path):
        return None
    try:
        return load(path)
    except (FileFormatError, ValueError, OSError):
        return None
