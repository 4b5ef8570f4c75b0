"""Affordance gradients (paper §2.7, §3.2-3.3; Figs. 5-7), their ground truth, and motor equivalence.

An affordance gradient AG_ij is a sensory map read as a vector field around an
object: for every direction u (``n_directions`` around the object), the
actuator SIP j is placed at the incidence point ``p_obj + radius u`` moving
towards the centre (velocity ``-speed u``), and the map predicts the velocity
of the target SIP i (e.g. the object centre s6), with the *certainty* of the
prediction: the distance from the query to the nearest stored input (small =
certain; the paper's normalised distance by default).

* :func:`affordance_gradient` -- AG_ij from a two-SIP map (forward);
* :func:`pair_gradient` -- AG_ijk from a three-SIP map (two actuators side by side);
* :func:`two_point_gradient` -- two object SIPs (s6, s7): displacement and rotation (Fig. 6);
* :func:`inverse_gradient` -- the inverse query: where and how to act for a wanted motion;
* :func:`bimanual_gradient` -- the bimanual map's inverse over a grid of object positions (Fig. 7);
* :func:`probe_gradient` -- the ground truth: the same pushes executed on a snapshot of the world;
* :func:`motor_equivalence` -- which actuators can produce a wanted object motion (§3.2.2);
* :func:`toward_body_fraction`, :func:`away_from_body_fraction`, :func:`body_direction_counts` -- how many
  confident directions of an AG move the object toward / away from the torso (Fig. 5's claim);
* :func:`plot_gradient`, :func:`plot_bimanual_gradient`, :func:`plot_object_outline` -- the figures.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from explauto_bimanual._validation import check_array, check_choice, check_int, check_real
from explauto_bimanual.sensorimotor_models import exploiting

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from explauto_bimanual.environments import ObjectSpec
    from explauto_bimanual.sensorimotor_models import SensoryMap

__all__ = [
    "AUTHORS_AG_CUTOFF",
    "AUTHORS_AG_QUERY",
    "FIG5_POSITIONS",
    "AffordanceGradient",
    "affordance_gradient",
    "away_from_body_fraction",
    "bimanual_gradient",
    "body_direction_counts",
    "direction_agreement",
    "inverse_gradient",
    "motor_equivalence",
    "pair_gradient",
    "plot_bimanual_gradient",
    "plot_gradient",
    "plot_object_outline",
    "predict_probes",
    "probe_gradient",
    "toward_body_fraction",
    "two_point_gradient",
]

#: The authors' single-actuator AG query of Fig. 5 (notebook 07-RobotObjectArmByArm), as keyword arguments of
#: :func:`affordance_gradient`: incidence points at 0.5 from the object centre in 20 directions, the actuator
#: moving toward the centre at speed 0.05, certainty = the raw (not normalised) nearest-neighbour distance.
AUTHORS_AG_QUERY: dict[str, Any] = {"radius": 0.5, "n_directions": 20, "speed": 0.05, "normalized": False}

#: The authors' certainty cut-off for :data:`AUTHORS_AG_QUERY`: a direction is drawn (confident) when its raw
#: distance to the nearest stored input is d <= 1.
AUTHORS_AG_CUTOFF = 1.0

#: Object poses of Fig. 5's single-actuator AGs: the paper's caption puts the object at (0, 1.5), the authors'
#: notebook drew it at (0, 1) (and at (0, 0.5) and (0.5, 1)).
FIG5_POSITIONS: dict[str, tuple[float, float, float]] = {"paper_position": (0.0, 1.5, 0.0),
                                                        "code_position": (0.0, 1.0, 0.0)}


@dataclasses.dataclass
class AffordanceGradient:
    """A vector field of effects around an object.

    Attributes
    ----------
    object_pose : (3,) array
    directions : (K,) angles of the incidence directions
    incidence : (K, 2) actuator positions
    actuator_velocity : (K, 2)
    effect : (K, 2) target SIP velocity (predicted, or measured for a probe)
    certainty : (K,) distance of each query to the nearest stored input (0 for probes)
    rotation : (K,) rotation of the object (rad per unit of velocity scale), or None
    second_effect : (K, 2) velocity of the second target SIP (two-point maps), or None
    label : str
    """

    object_pose: np.ndarray
    directions: np.ndarray
    incidence: np.ndarray
    actuator_velocity: np.ndarray
    effect: np.ndarray
    certainty: np.ndarray
    rotation: np.ndarray | None = None
    second_effect: np.ndarray | None = None
    label: str = ""

    def confident(self, cutoff: float) -> np.ndarray:
        """Mask of directions whose certainty distance is at most ``cutoff``."""
        return self.certainty <= cutoff

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-able values (arrays as lists)."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in dataclasses.asdict(self).items()}


def _directions(n: int) -> np.ndarray:
    n = check_int(n, "n_directions", low=1, high=10**5, owner="affordance_gradient")
    return 2 * np.pi * np.arange(n) / n


def _unit(a: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(a), np.sin(a)], axis=1)


def _default_speed(sensory_map: SensoryMap) -> float:
    """Median actuator speed among the map's tuples (queries stay within the data)."""
    t = sensory_map.tuples()
    v = t["actuator_vel"].reshape(len(t["actuator_vel"]), -1, 2)
    if not len(v):
        raise ValueError("the map is empty: learn it first")
    return float(np.median(np.linalg.norm(v, axis=2)))


def _object_pose(object_pose: ArrayLike) -> np.ndarray:
    pose = check_array(object_pose, "object_pose", owner="affordance_gradient")
    if pose.shape == (2,):
        pose = np.r_[pose, 0.0]
    if pose.shape != (3,):
        raise ValueError("The 'object_pose' parameter must be (x, y) or (x, y, angle). Got %r instead." % (pose,))
    return pose


def affordance_gradient(sensory_map: SensoryMap, object_pose: ArrayLike, *, radius: float = 0.5,
                        n_directions: int = 20, speed: float | None = None, normalized: bool = True,
                        label: str | None = None) -> AffordanceGradient:
    """AG_ij of a two-SIP map (one actuator, one target): the predicted effect of pushes from every direction.

    Parameters
    ----------
    sensory_map : SensoryMap
        A :func:`~explauto_bimanual.sensorimotor_models.TwoSIPMap` (f_ij).
    object_pose : (x, y) or (x, y, angle)
        Where the target SIP (the object centre) is.
    radius : float
        Distance of the incidence points from the object centre (0.5).
    n_directions : int
        Number of directions (20).
    speed : float, optional
        Actuator speed (default: the median speed in the map's data).
    normalized : bool
        Certainty as the normalised (True, the paper) or raw (the code) distance.
    """
    pose = _object_pose(object_pose)
    if len(sensory_map.actuators) != 1 or len(sensory_map.targets) < 1:
        raise ValueError("affordance_gradient needs a one-actuator map (TwoSIPMap or TwoPointMap)")
    radius = check_real(radius, "radius", low=0.0, low_inclusive=False, owner="affordance_gradient")
    a = _directions(n_directions)
    u = _unit(a)
    speed = _default_speed(sensory_map) if speed is None else check_real(speed, "speed", low=0.0,
                                                                        owner="affordance_gradient")
    incidence = pose[:2] + radius * u
    vel = -speed * u
    targets = _target_positions(sensory_map, pose)
    pred, alpha = sensory_map.predict(actuator_vel=vel, target_pos=targets, actuator_pos=incidence)
    cert = sensory_map.certainty(actuator_vel=vel, target_pos=targets, actuator_pos=incidence, normalized=normalized)
    pred = np.asarray(pred).reshape(len(a), -1, 2)
    rotation = None
    second = None
    if pred.shape[1] >= 2:
        second = pred[:, 1]
        rotation = _rotation(targets.reshape(-1, 2), pred[:, 0], pred[:, 1])
    if alpha is not None:
        rotation = np.asarray(alpha, dtype=float).reshape(len(a))
    return AffordanceGradient(pose, a, incidence, vel, pred[:, 0], np.asarray(cert, dtype=float), rotation, second,
                              label or "AG_%d,%d" % (sensory_map.targets[0], sensory_map.actuators[0]))


def _target_positions(sensory_map: SensoryMap, pose: np.ndarray, marker: Any = None, marker_rotates: bool = True
                      ) -> np.ndarray:
    """Target SIP positions for a map: the object centre, and for two-point maps the marker."""
    n = len(sensory_map.targets)
    if n == 1:
        return pose[:2].copy()
    if marker is None:
        marker = getattr(sensory_map, "marker", (-0.35, -0.35))
        marker_rotates = getattr(sensory_map, "marker_rotates", True)
    c, s = (np.cos(pose[2]), np.sin(pose[2])) if marker_rotates else (1.0, 0.0)
    m = np.array([c * marker[0] - s * marker[1], s * marker[0] + c * marker[1]])
    return np.concatenate([pose[:2], pose[:2] + m])


def _rotation(targets: np.ndarray, v_centre: np.ndarray, v_marker: np.ndarray) -> np.ndarray:
    """Angular velocity from two points of a rigid body: (r x (v_marker - v_centre)) / |r|^2."""
    r = targets[1] - targets[0]
    dv = v_marker - v_centre
    return (r[0] * dv[:, 1] - r[1] * dv[:, 0]) / max(float(r @ r), 1e-12)


def two_point_gradient(two_point_map: SensoryMap, object_pose: ArrayLike, *, marker: ArrayLike,
                       marker_rotates: bool = True, radius: float = 0.5, n_directions: int = 20,
                       speed: float | None = None, normalized: bool = True) -> AffordanceGradient:
    """AG with rotation from a two-point map f_{6,7,j} (paper Fig. 6 left).

    ``marker`` is s7's offset in the object frame (see
    ``explauto_bimanual.environments.make_object``); the rotation of each
    push is derived from the predicted velocities of s6 and s7.
    """
    pose = _object_pose(object_pose)
    radius = check_real(radius, "radius", low=0.0, low_inclusive=False, owner="two_point_gradient")
    a = _directions(n_directions)
    u = _unit(a)
    speed = _default_speed(two_point_map) if speed is None else float(speed)
    incidence = pose[:2] + radius * u
    vel = -speed * u
    targets = _target_positions(two_point_map, pose, marker, marker_rotates)
    pred, _ = two_point_map.predict(actuator_vel=vel, target_pos=targets, actuator_pos=incidence)
    cert = two_point_map.certainty(actuator_vel=vel, target_pos=targets, actuator_pos=incidence,
                                   normalized=normalized)
    pred = np.asarray(pred).reshape(len(a), 2, 2)
    rotation = _rotation(targets.reshape(2, 2), pred[:, 0], pred[:, 1])
    return AffordanceGradient(pose, a, incidence, vel, pred[:, 0], np.asarray(cert, dtype=float), rotation,
                              pred[:, 1], "AG_6,7,%d" % two_point_map.actuators[0])


def pair_gradient(three_map: SensoryMap, object_pose: ArrayLike, *, radius: float = 0.5, spread: float = np.pi / 4,
                  n_directions: int = 20, speed: float | None = None, normalized: bool = True) -> AffordanceGradient:
    """AG_ijk of a three-SIP map: both actuators push towards the centre, ``spread`` apart around each direction."""
    pose = _object_pose(object_pose)
    if len(three_map.actuators) != 2:
        raise ValueError("pair_gradient needs a two-actuator map (ThreeSIPMap)")
    a = _directions(n_directions)
    u = _unit(a)
    speed = _default_speed(three_map) if speed is None else float(speed)
    pj = pose[:2] + radius * _unit(a + spread / 2)
    pk = pose[:2] + radius * _unit(a - spread / 2)
    vel = -speed * u
    pos = np.stack([pj, pk], axis=1)
    vels = np.stack([vel, vel], axis=1)
    pred, _ = three_map.predict(actuator_vel=vels, target_pos=pose[:2], actuator_pos=pos)
    cert = three_map.certainty(actuator_vel=vels, target_pos=pose[:2], actuator_pos=pos, normalized=normalized)
    pred = np.asarray(pred).reshape(len(a), -1, 2)
    return AffordanceGradient(pose, a, (pj + pk) / 2, vel, pred[:, 0], np.asarray(cert, dtype=float),
                              label="AG_%d,%d,%d" % ((three_map.targets[0],) + three_map.actuators))


def inverse_gradient(sensory_map: SensoryMap, object_pose: ArrayLike, *, magnitude: float = 0.2,
                     n_directions: int = 16, normalized: bool = True) -> AffordanceGradient:
    """Inverse queries: for wanted target velocities in every direction, where and how the actuator must move.

    Returns an :class:`AffordanceGradient` whose ``effect`` are the wanted
    velocities and ``incidence``/``actuator_velocity`` the inferred actions.
    """
    pose = _object_pose(object_pose)
    a = _directions(n_directions)
    wanted = magnitude * _unit(a)
    targets = _target_positions(sensory_map, pose)
    if len(sensory_map.targets) > 1:
        raise ValueError("inverse_gradient needs a one-target map")
    pos, vel = sensory_map.inverse(target_pos=targets, target_vel=wanted)
    pos = np.asarray(pos).reshape(len(a), -1, 2)[:, 0]
    vel = np.asarray(vel).reshape(len(a), -1, 2)[:, 0]
    cert = sensory_map.inverse_certainty(target_pos=targets, target_vel=wanted, normalized=normalized)
    return AffordanceGradient(pose, a, pos, vel, wanted, np.asarray(cert, dtype=float),
                              label="inverse AG_%d,%d" % (sensory_map.targets[0], sensory_map.actuators[0]))


def bimanual_gradient(bimanual_map: SensoryMap, positions: ArrayLike, goal: ArrayLike, *, alpha: float = 0.0,
                      normalized: bool = True) -> dict[str, np.ndarray]:
    """The bimanual map's inverse on a grid (Fig. 7a-b): hand movements for object motion ``goal`` at each position.

    The map is queried in ``'exploit'`` mode (what it learned, without its exploration noise; its mode is put
    back after). Returns a dict with ``positions`` (G, 2), ``left``/``right`` (G, 2) hand displacements and
    ``certainty`` (G,).
    """
    P = check_array(positions, "positions", shape=(None, 2), owner="bimanual_gradient")
    g = check_array(goal, "goal", shape=(2,), owner="bimanual_gradient")
    goals = np.broadcast_to(g, P.shape)
    alphas = np.full(len(P), float(alpha))
    with exploiting(bimanual_map):
        _, hands = bimanual_map.inverse(target_pos=P, target_vel=goals, alpha=alphas)
    hands = np.asarray(hands).reshape(len(P), 2, 2)
    cert = bimanual_map.inverse_certainty(target_pos=P, target_vel=goals, alpha=alphas, normalized=normalized)
    return {"positions": P, "goal": g, "left": hands[:, 0], "right": hands[:, 1], "certainty": np.asarray(cert)}


# ---------------------------------------------------------------------- ground truth
def probe_gradient(robot: Any, object_pose: ArrayLike, *, actuator: str = "pusher", radius: float | None = None,
                   n_directions: int = 20, speed: float = 3.0, n_steps: int = 60, reacher: Any = None
                   ) -> AffordanceGradient:
    """The ground truth of an AG: each push executed on a copy of the world.

    For every direction the world is restored to the same snapshot (object at
    ``object_pose``), the actuator is placed at the incidence point and pushes
    towards the object's centre; the measured effect is the object's velocity
    signal at its first movement event (or its mean velocity if none fired),
    and its rotation.

    Parameters
    ----------
    robot : MobilePusher or BimanualTorso
        Restored afterwards. For hand pushes the arms start at rest; directions
        where the arm would overlap the object are left as NaN (unreachable).
    actuator : 'pusher', 'left' or 'right'
        The pusher disc, or the torso's left/right end-effector.
    radius : float, optional
        Incidence distance (default: just outside the object for the pusher,
        0.5 for a hand).
    speed : float
        Pusher speed in units/s (the hands move with the position controller).
    n_steps : int
        Steps of each push.
    reacher : AbsoluteMap, optional
        The arm's g^abs for hand pushes (default: built from forward kinematics).
    """
    actuator = check_choice(actuator, "actuator", ("pusher", "left", "right"), owner="probe_gradient")
    pose = _object_pose(object_pose)
    a = _directions(n_directions)
    u = _unit(a)
    base = robot.snapshot()
    if actuator != "pusher":
        robot.rest()  # the other arm out of the way, at its rest posture
    robot.set_object_pose(pose)
    start = robot.snapshot()
    effects = np.full((len(a), 2), np.nan)
    rotation = np.full(len(a), np.nan)
    incidence = np.zeros((len(a), 2))
    act_vel = -speed * u
    target = robot.sensor.sips.index(next(s for s in robot.sensor.sips if s.name == "object_centre"))
    source = 0 if actuator in ("pusher", "left") else robot.arm_sip_slices[1].start
    if actuator == "pusher":
        extent = _object_extent(robot.world.object_spec)
        r = extent + robot.world.radius + 0.02 if radius is None else float(radius)
        for k in range(len(a)):
            robot.restore(start)
            p = pose[:2] + r * u[k]
            incidence[k] = p
            robot.set_position(p)
            robot.push(-speed * u[k], n_steps)
            effects[k], rotation[k], state = _measured(robot, target, source, pose)
            if state is not None:
                incidence[k], act_vel[k] = state
    else:
        from explauto_bimanual.experiments.behaviors import arm_reacher

        arm = 0 if actuator == "left" else 1
        reacher = arm_reacher(robot, actuator, 6000, 0) if reacher is None else reacher
        sl = robot.world.arm_slices[arm]
        r = 0.5 if radius is None else float(radius)
        for k in range(len(a)):
            robot.restore(start)
            p = pose[:2] + r * u[k]
            incidence[k] = p
            q = robot.joint_angles().copy()
            q[sl] = reacher.inverse(p)
            robot.set_joint_angles(q)
            if robot.world.max_penetration() > 1e-3:
                continue  # the arm would overlap the object: no push from this direction
            robot.reset_sensing()
            q_goal = q.copy()
            q_goal[sl] = reacher.inverse(pose[:2] - 0.2 * u[k])
            robot.track(q_goal, n_steps)
            effects[k], rotation[k], state = _measured(robot, target, source, pose)
            if state is not None:
                incidence[k], act_vel[k] = state
    robot.restore(base)
    return AffordanceGradient(pose, a, incidence, act_vel, effects, np.zeros(len(a)), rotation,
                              label="probe %s" % actuator)


def predict_probes(sensory_map: SensoryMap, probe: AffordanceGradient, normalized: bool = True
                   ) -> AffordanceGradient:
    """The map's predictions for the actuator states a probe actually produced (incidence, velocity at onset).

    Compare with ``probe.effect`` (e.g. :func:`direction_agreement`) to validate a learned AG.
    """
    ok = np.isfinite(probe.effect).all(axis=1)
    pose = probe.object_pose
    targets = _target_positions(sensory_map, pose)
    effect = np.full_like(probe.effect, np.nan)
    cert = np.full(len(probe.effect), np.nan)
    if ok.any():
        pred, _ = sensory_map.predict(actuator_vel=probe.actuator_velocity[ok], target_pos=targets,
                                      actuator_pos=probe.incidence[ok])
        effect[ok] = np.asarray(pred).reshape(int(ok.sum()), -1, 2)[:, 0]
        cert[ok] = sensory_map.certainty(actuator_vel=probe.actuator_velocity[ok], target_pos=targets,
                                         actuator_pos=probe.incidence[ok], normalized=normalized)
    return AffordanceGradient(pose, probe.directions, probe.incidence, probe.actuator_velocity, effect, cert,
                              label="predicted " + probe.label)


def _object_extent(spec: ObjectSpec) -> float:
    if spec.kind == "circle":
        return spec.size
    if spec.kind == "box":
        return spec.size / 2 * np.sqrt(2)
    return spec.size / 2 * np.sqrt(2)


def _measured(robot: Any, target: int, source: int, pose0: np.ndarray
              ) -> tuple[np.ndarray, float, tuple[np.ndarray, np.ndarray] | None]:
    """(object velocity at its movement onset, rotation, (actuator position, velocity) at that onset or None)."""
    traj = robot.last_trajectory
    if traj is None:
        return np.zeros(2), 0.0, None
    onsets = [e for e in traj.events if e.sip == target and e.kind == "speed_up"]
    rotation = float(robot.object_pose()[2] - pose0[2])
    if onsets:
        e = onsets[0]
        return np.asarray(e.velocities[target], dtype=float), rotation, (e.positions[source].copy(),
                                                                        e.velocities[source].copy())
    return np.asarray(traj.velocities[:, target].mean(axis=0), dtype=float), rotation, None


def direction_agreement(predicted: ArrayLike, measured: ArrayLike, min_norm: float = 1e-3) -> float:
    """Mean cosine between predicted and measured effect directions where both are non-negligible."""
    p = np.asarray(predicted, dtype=float)
    m = np.asarray(measured, dtype=float)
    npn = np.linalg.norm(p, axis=1)
    nm = np.linalg.norm(m, axis=1)
    ok = (npn > min_norm) & (nm > min_norm) & np.isfinite(nm)
    if not ok.any():
        return float("nan")
    return float(np.mean(np.sum(p[ok] * m[ok], axis=1) / (npn[ok] * nm[ok])))


# ---------------------------------------------------------------------- toward / away from the body
def body_direction_counts(ag: AffordanceGradient, min_norm: float = 1e-3, cutoff: float = AUTHORS_AG_CUTOFF
                          ) -> dict[str, int]:
    """Count the confident directions of ``ag`` whose object motion points toward or away from the torso.

    The torso is below the objects (its shoulders at y = 0, the objects at
    y > 0), so "toward the body" is a motion with negative y. A direction k
    is

    * *confident* when its effect is finite (not an unreachable probe) and
      ``ag.certainty[k] <= cutoff`` (:meth:`AffordanceGradient.confident`);
    * *toward* the body when it is confident, ``effect[k, 1] < 0`` and
      ``|effect[k]| > min_norm``;
    * *away* from the body when it is confident, ``effect[k, 1] > 0`` and
      ``|effect[k]| > min_norm``.

    Confident directions with a negligible effect (norm at most ``min_norm``:
    the object does not move) are neither toward nor away.

    Parameters
    ----------
    ag : AffordanceGradient
        Its ``effect`` is the target SIP's velocity (e.g. the object centre s6).
    min_norm : float
        Effects of at most this norm (velocity units) count as no motion.
    cutoff : float
        The certainty cut-off, in the units of ``ag.certainty``: 1 for the raw
        distances of :data:`AUTHORS_AG_QUERY` (the authors' d <= 1); a
        normalised-distance AG needs its own cut-off.

    Returns
    -------
    dict
        ``{"confident": n, "toward": n_toward, "away": n_away}``.
    """
    min_norm = check_real(min_norm, "min_norm", low=0.0, owner="body_direction_counts")
    cutoff = check_real(cutoff, "cutoff", low=0.0, owner="body_direction_counts")
    effect = np.asarray(ag.effect, dtype=float)
    if effect.ndim != 2 or effect.shape[1] != 2 or len(effect) != len(ag.certainty):
        raise ValueError("The 'ag' parameter of body_direction_counts must have (K, 2) effects and (K,) "
                         "certainties. Got %r and %r instead." % (effect.shape, np.shape(ag.certainty)))
    confident = np.isfinite(effect).all(axis=1) & ag.confident(cutoff)
    moving = confident & (np.linalg.norm(np.nan_to_num(effect), axis=1) > min_norm)
    return {"confident": int(confident.sum()), "toward": int((moving & (effect[:, 1] < 0)).sum()),
            "away": int((moving & (effect[:, 1] > 0)).sum())}


def toward_body_fraction(ag: AffordanceGradient, min_norm: float = 1e-3, cutoff: float = AUTHORS_AG_CUTOFF
                         ) -> float:
    """The fraction of the confident directions of ``ag`` that move the object toward the body (v_y < 0).

    ``toward / confident`` of :func:`body_direction_counts` (see there for
    what is counted and for the parameters): the denominator holds every
    confident direction, including those with a negligible effect. NaN when
    no direction is confident. The paper (Fig. 5) says pushes of the left
    wrist and elbow (s1, s2) never bring the object toward the body, and the
    hand (s0) does not bring it fully down.
    """
    c = body_direction_counts(ag, min_norm, cutoff)
    return c["toward"] / c["confident"] if c["confident"] else float("nan")


def away_from_body_fraction(ag: AffordanceGradient, min_norm: float = 1e-3, cutoff: float = AUTHORS_AG_CUTOFF
                            ) -> float:
    """The fraction of the confident directions of ``ag`` that move the object away from the body (v_y > 0).

    ``away / confident`` of :func:`body_direction_counts`; NaN when no
    direction is confident.
    """
    c = body_direction_counts(ag, min_norm, cutoff)
    return c["away"] / c["confident"] if c["confident"] else float("nan")


# ---------------------------------------------------------------------- motor equivalence
def motor_equivalence(maps: Mapping[int, SensoryMap], object_pose: ArrayLike, goal_velocity: ArrayLike, *,
                      tolerance: float = 0.1, normalized: bool = True) -> list[dict[str, Any]]:
    """Which actuators can produce the object velocity ``goal_velocity`` (paper §3.2.2).

    For each map f_{i,j} (``maps``: {j: SensoryMap}) the inverse gives where
    and how actuator j should move; the forward prediction of that action is
    compared with the goal. Returns a list of dicts sorted by error, with
    ``achieves = error <= tolerance``: the alternative motor programmes.
    """
    pose = _object_pose(object_pose)
    g = check_array(goal_velocity, "goal_velocity", shape=(2,), owner="motor_equivalence")
    out = []
    for j, f in sorted(maps.items()):
        if f.size() == 0:
            continue
        targets = _target_positions(f, pose)
        pos, vel = f.inverse(target_pos=targets, target_vel=g)
        pos = np.asarray(pos).reshape(-1, 2)[0]
        vel = np.asarray(vel).reshape(-1, 2)[0]
        pred, _ = f.predict(actuator_vel=vel, target_pos=targets, actuator_pos=pos)
        pred = np.asarray(pred).reshape(-1, 2)[0]
        err = float(np.linalg.norm(pred - g))
        cert = float(np.asarray(f.inverse_certainty(target_pos=targets, target_vel=g,
                                                     normalized=normalized)).ravel()[0])
        out.append(dict(actuator=int(j), position=pos, velocity=vel, predicted=pred, error=err, certainty=cert,
                        achieves=err <= tolerance))
    return sorted(out, key=lambda d: d["error"])


# ---------------------------------------------------------------------- plots
def plot_object_outline(ax: Axes, spec: ObjectSpec | None, pose: ArrayLike, **kwargs: Any) -> None:
    """Draw the outline of the object ``spec`` at ``pose`` (x, y, angle) on ``ax`` (nothing when ``spec`` is None).

    ``kwargs`` go to the matplotlib patch (default: not filled, black edge).
    """
    from matplotlib.patches import Circle, Polygon

    if spec is None:
        return
    pose = np.asarray(pose, dtype=float)
    kwargs.setdefault("fill", False)
    kwargs.setdefault("edgecolor", "k")
    if spec.kind == "circle":
        ax.add_patch(Circle((pose[0], pose[1]), spec.size, **kwargs))
        return
    v = np.asarray(spec.vertices())
    c, s = np.cos(pose[2]), np.sin(pose[2])
    pts = np.stack([pose[0] + c * v[:, 0] - s * v[:, 1], pose[1] + s * v[:, 0] + c * v[:, 1]], 1)
    ax.add_patch(Polygon(pts, closed=True, **kwargs))


def plot_gradient(ax: Axes, ag: AffordanceGradient, *, object_spec: ObjectSpec | None = None, scale: float = 1.0,
                  cutoff: float | None = None, certainty_scale: float = 0.3, rotation_scale: float = 1.0,
                  color: Any = "tab:blue", second_color: Any = "tab:orange", title: str | None = None) -> Axes:
    """Draw an AG like the paper's Figs. 5-6: effect arrows from the incidence points, certainty circles
    (bigger = less certain), rotation rings (green +, blue -), and the object outline."""
    from matplotlib.patches import Circle

    ok = np.isfinite(ag.effect).all(axis=1)
    if cutoff is not None:
        ok &= ag.certainty <= cutoff
    plot_object_outline(ax, object_spec, ag.object_pose)
    p, e = ag.incidence[ok], ag.effect[ok] * scale
    ax.quiver(p[:, 0], p[:, 1], e[:, 0], e[:, 1], angles="xy", scale_units="xy", scale=1.0, color=color,
              width=0.006)
    if ag.second_effect is not None:
        e2 = ag.second_effect[ok] * scale
        ax.quiver(p[:, 0], p[:, 1], e2[:, 0], e2[:, 1], angles="xy", scale_units="xy", scale=1.0, color=second_color,
                  alpha=0.6, width=0.005)
    for k in np.flatnonzero(ok):
        if ag.certainty[k] > 0:
            ax.add_patch(Circle(ag.incidence[k], certainty_scale * ag.certainty[k], fill=False, color="0.6", lw=0.6))
        if ag.rotation is not None and np.isfinite(ag.rotation[k]) and abs(ag.rotation[k]) > 1e-3:
            ax.add_patch(Circle(ag.incidence[k], min(0.25, rotation_scale * abs(ag.rotation[k])), fill=False,
                                color="tab:green" if ag.rotation[k] > 0 else "tab:purple", lw=1.2))
    ax.plot(*ag.object_pose[:2], "k+")
    ax.set_aspect("equal")
    r = np.max(np.linalg.norm(ag.incidence - ag.object_pose[:2], axis=1)) + 0.4
    ax.set_xlim(ag.object_pose[0] - r, ag.object_pose[0] + r)
    ax.set_ylim(ag.object_pose[1] - r, ag.object_pose[1] + r)
    ax.set_title(title or ag.label, fontsize=9)
    return ax


def plot_bimanual_gradient(ax: Axes, bg: Mapping[str, np.ndarray], *, object_spec: ObjectSpec | None = None,
                           scale: float = 2.0, title: str | None = None) -> Axes:
    """Draw the bimanual AG (Fig. 7a-b): the object's wanted motion and the two hands' movements at each position."""
    P = bg["positions"]
    for k, p in enumerate(P):
        plot_object_outline(ax, object_spec, np.r_[p, 0.0], edgecolor="0.7")
        ax.annotate("", xy=p + scale * bg["goal"], xytext=p, arrowprops=dict(arrowstyle="->", color="k", lw=1.2))
        for side, offset, color in (("left", -0.12, "tab:blue"), ("right", 0.12, "tab:red")):
            d = bg[side][k] * scale
            q = p + np.array([offset, 0.0])
            ax.quiver(q[0], q[1], d[0], d[1], angles="xy", scale_units="xy", scale=1.0, color=color, width=0.006)
    ax.set_aspect("equal")
    ax.set_title(title or "bimanual AG, goal %s" % np.round(bg["goal"], 2), fontsize=9)
    return ax
