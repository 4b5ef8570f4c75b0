"""Policies for the torso's Gymnasium environments: the interface, and a scripted controller that learns nothing.

A policy is called with one observation of its environment and returns one action; :meth:`Policy.reset`
starts an episode (call it after every ``env.reset``)::

    env = gymnasium.make("explauto_bimanual.gym:explauto_bimanual/PegInHole-v0", obj="box")
    policy = ScriptedPolicy(env)
    obs, info = env.reset(seed=0)
    policy.reset()
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break

:class:`ScriptedPolicy` knows the body (the arms' geometry, read once from the environment, the
innate body schema of :func:`explauto_bimanual.experiments.behaviors.arm_reacher`) and the object's
size, and sees nothing but the observation: it solves inverse kinematics on the arms' forward
kinematics and turns the wanted joint angles into the environment's actions (proportional tracking).
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from explauto_bimanual._validation import check_real

from .base import ObsType, TorsoTaskEnv

__all__ = ["JointTracking", "Policy", "ScriptedPolicy", "arm_inverse_kinematics", "object_boundary"]


@runtime_checkable
class Policy(Protocol):
    """What the benchmarks and tests call: ``policy(obs) -> action``, ``policy.reset()`` at each episode."""

    def __call__(self, observation: ObsType) -> np.ndarray: ...

    def reset(self) -> None: ...


def _unwrapped(env: Any, owner: str) -> TorsoTaskEnv:
    base = getattr(env, "unwrapped", env)
    if not isinstance(base, TorsoTaskEnv):
        raise TypeError("The 'env' parameter of %s must be one of explauto_bimanual.gym's environments (or one "
                        "wrapped by Gymnasium). Got %r instead." % (owner, env))
    return base


def arm_inverse_kinematics(base: ArrayLike, lengths: ArrayLike, lo: ArrayLike, hi: ArrayLike, q0: ArrayLike,
                           target: ArrayLike, *, iterations: int = 30, damping: float = 0.05) -> np.ndarray:
    """Joint angles of a planar arm putting its end-effector at ``target``, near ``q0``.

    Damped least squares (``dq = J^T (J J^T + damping^2 I)^-1 e``) from ``q0``, each iterate clipped to
    the joint limits ``[lo, hi]``: the solution the arm reaches by the smallest move, and the nearest
    reachable point when ``target`` is out of reach. The arm's links start at ``base``, joint ``i``'s angle
    is relative to link ``i - 1`` and a zero angle points along +y (as :class:`~.specs.ArmSpec`).
    """
    b = np.asarray(base, dtype=float)
    length = np.asarray(lengths, dtype=float)
    low, high = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    goal = np.asarray(target, dtype=float)
    q = np.clip(np.asarray(q0, dtype=float), low, high)
    lam2 = damping * damping
    for _ in range(iterations):
        phi = np.cumsum(q)
        s, c = np.sin(phi), np.cos(phi)
        e = goal - (b + np.array([-(length * s).sum(), (length * c).sum()]))
        if e @ e < 1e-12:
            break
        # column j: the end-effector's motion per unit of joint j, the sum over the links from j on
        jac = np.stack([np.cumsum((-length * c)[::-1])[::-1], np.cumsum((-length * s)[::-1])[::-1]])
        jjt = jac @ jac.T
        jjt[0, 0] += lam2
        jjt[1, 1] += lam2
        q = np.clip(q + jac.T @ np.linalg.solve(jjt, e), low, high)
    return q


def object_boundary(spec: Any, n: int = 96) -> tuple[np.ndarray, np.ndarray]:
    """``(points, normals)``, each ``(m, 2)``: points on the outline of object ``spec`` and their outward normals.

    In the object's frame. The circle: ``n`` points evenly spaced; a polygon: points along each edge away
    from its corners (a hand on a corner slips off), about ``n`` in all.
    """
    vertices = spec.vertices()
    if vertices is None:
        a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        normals = np.stack([np.cos(a), np.sin(a)], 1)
        return spec.size * normals, normals
    v = np.asarray(vertices, dtype=float)
    per_edge = max(2, n // len(v))
    t = np.linspace(0.2, 0.8, per_edge)
    point_list, normal_list = [], []
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        d = b - a
        normal = np.array([d[1], -d[0]]) / float(np.hypot(*d))
        if normal @ (a + b) < 0:  # outward: away from the centre of mass, the frame's origin
            normal = -normal
        point_list.append(a + t[:, None] * d)
        normal_list.append(np.tile(normal, (per_edge, 1)))
    return np.concatenate(point_list), np.concatenate(normal_list)


class JointTracking:
    """The action of an environment that brings the joints to wanted angles in one step (proportional tracking).

    ``tracking(wanted, joints)`` covers ``gain`` times the joint error ``wanted - joints`` in one command:
    for ``action_type='delta'``, the joint speed command (a delta command turns a joint by at most
    ``12 * 10 * dt`` rad, about 0.24); for ``'absolute'``, target angles beyond the wanted ones by the
    factor ``1 / (1 - exp(-K T))`` that the position servo (gain ``K``, ``T`` the command's 0.05 s) falls
    short by; clipped to the action box [-1, 1]. Controllers that think in joint angles (inverse
    kinematics, the grasp reflex's targets) act through it on either action type.

    Parameters
    ----------
    env : one of this package's environments, wrapped or not
    gain : float in (0, 10], default=1.0
    """

    def __init__(self, env: Any, gain: float = 1.0) -> None:
        base = _unwrapped(env, "JointTracking")
        self.gain = check_real(gain, "gain", low=0.0, low_inclusive=False, high=10.0, owner="JointTracking")
        self.action_type = base.action_type
        robot = base.robot
        world, control = robot.world, robot.control
        self._lo, self._hi = robot.joint_mins, robot.joint_maxs
        self._turn = control.delta_speed_gain * control.dm_limit * control.delta_hold_steps * world.dt
        # the position servo closes 1 - exp(-K T) of a joint's error in one command of T = 25 steps
        self._lead = 1.0 / (1.0 - np.exp(-world.p_gains * control.delta_total_steps * world.dt))

    def __call__(self, wanted: ArrayLike, joints: ArrayLike) -> np.ndarray:
        w, q = np.asarray(wanted, dtype=float), np.asarray(joints, dtype=float)
        if self.action_type == "absolute":
            command = q + self.gain * self._lead * (w - q)
            a = 2.0 * (command - self._lo) / (self._hi - self._lo) - 1.0
        else:
            a = self.gain * (w - q) / self._turn
        return np.clip(a, -1.0, 1.0).astype(np.float32)


class ScriptedPolicy:
    """A controller without learning: inverse kinematics and proportional tracking, as the environment's actions.

    **Reaching**: each hand moves toward its target along a straight line, at most ``hand_step`` per
    step. **Object tasks** (peg-in-hole, pull toward the body): each hand, on its own side of the object
    (the left hand left of the centre, the right hand right of it), takes the point of the object's
    outline where pressing moves the object best along the goal, ``u`` the unit vector toward the
    target, and squeezes it: the point maximising ``f . u + 0.5 f . i`` among those the arm reaches, where
    ``f`` is the direction pressing the outline there pushes (its inward normal) and ``i`` points from the
    hand's side toward the object (+x for the left hand). Both hands first go to ``clearance`` outside
    their points (around the object when it lies in the way); once both are there, each presses
    ``squeeze`` inside its point and the pair moves by the remaining error clipped to ``object_step``
    and turns about the object's centre by the remaining angle clipped to ``angle_step`` (box and
    triangle in peg-in-hole): pushed from behind, or carried between the hands where no point behind it
    is within reach. A hand more than ``regrasp`` from its point sends both back to the approach.

    The wanted hand points become joint angles by :func:`arm_inverse_kinematics` from the current ones,
    then the environment's actions by :class:`JointTracking` (``gain``), for either action type.

    Parameters
    ----------
    env : one of this package's environments, wrapped or not
        Read once: its task, the arms' geometry, the object's shape, the action type and the
        observation layout. The policy reads nothing else of the environment afterwards.
    hand_step : float, default=0.15
    object_step : float, default=0.1
    angle_step : float, default=0.15
    clearance : float, default=0.12
    squeeze : float, default=0.06
    regrasp : float, default=0.35
    gain : float, default=1.0
    """

    def __init__(self, env: Any, *, hand_step: float = 0.15, object_step: float = 0.1, angle_step: float = 0.15,
                 clearance: float = 0.12, squeeze: float = 0.06, regrasp: float = 0.35, gain: float = 1.0) -> None:
        owner = "ScriptedPolicy"
        base = _unwrapped(env, owner)
        self.env = base
        self.hand_step = check_real(hand_step, "hand_step", low=0.0, low_inclusive=False, owner=owner)
        self.object_step = check_real(object_step, "object_step", low=0.0, low_inclusive=False, owner=owner)
        self.angle_step = check_real(angle_step, "angle_step", low=0.0, owner=owner)
        self.clearance = check_real(clearance, "clearance", low=0.0, owner=owner)
        self.squeeze = check_real(squeeze, "squeeze", low=0.0, owner=owner)
        self.regrasp = check_real(regrasp, "regrasp", low=0.0, low_inclusive=False, owner=owner)
        self.gain = check_real(gain, "gain", low=0.0, low_inclusive=False, high=10.0, owner=owner)
        robot = base.robot
        world = robot.world
        self._arms = [(np.array(a.base, dtype=float), np.array(a.lengths, dtype=float),
                       np.array(a.joint_mins, dtype=float), np.array(a.joint_maxs, dtype=float), sl)
                      for a, sl in zip(world.arms, world.arm_slices)]
        self._reach = [float(np.sum(a.lengths)) for a in world.arms]
        self._hands = [sl.start for sl in robot.arm_sip_slices]
        self._tracking = JointTracking(base, self.gain)
        spec = world.object_spec
        if spec is not None:
            self._outline, self._normals = object_boundary(spec)
        # the hands turn the object when its angle counts (box and triangle in peg-in-hole)
        self._turns = spec is not None and spec.kind != "circle" and bool(getattr(base, "rotation_visible", False))
        self._grasp: list[int] | None = None  # each hand's outline point, while pressing

    def reset(self) -> None:
        """Start an episode: back to the approach."""
        self._grasp = None

    def __call__(self, observation: ObsType) -> np.ndarray:
        obs = self.env.observation_dict(observation)
        hands = obs["positions"][self._hands]
        if self.env.task == "reach":
            goals = list(obs["target"])
        else:
            goals = self._object_goals(obs, hands)
        q = obs["joints"]
        wanted = q.copy()
        for (base, lengths, lo, hi, sl), hand, goal in zip(self._arms, hands, goals):
            step = goal - hand
            norm = float(np.hypot(*step))
            waypoint = goal if norm <= self.hand_step else hand + step * (self.hand_step / norm)
            wanted[sl] = arm_inverse_kinematics(base, lengths, lo, hi, q[sl], waypoint)
        return self._tracking(wanted, q)

    def _frame(self, angle: float, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The outline's points and normals in the world for the object at ``centre``, turned by ``angle``."""
        c, s = math.cos(angle), math.sin(angle)
        rot = np.array([[c, -s], [s, c]])
        return centre + self._outline @ rot.T, self._normals @ rot.T

    def _scores(self, points: np.ndarray, normals: np.ndarray, centre: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(2, m) each hand's score of each outline point, -inf where it may not press (see the class docstring)."""
        push = -normals
        arm = points - centre
        # along the goal, and through the centre (no turning); then, per hand, toward the object from its side
        common = push @ u - 0.2 * np.abs(arm[:, 0] * push[:, 1] - arm[:, 1] * push[:, 0])
        out = np.empty((2, len(points)))
        for k, side in enumerate((-1.0, 1.0)):
            score = common - 0.5 * side * push[:, 0]
            approach = points + self.clearance * normals
            # within reach, and above the shoulders, where the arms have room to get there
            reachable = (np.hypot(*(approach - self._arms[k][0]).T) < self._reach[k] - 0.05) & \
                (approach[:, 1] > self._arms[k][0][1] + 0.55)
            mine = side * arm[:, 0] > 0.15  # each hand on its own side, the two apart
            allowed = mine & reachable if (mine & reachable).any() else mine
            out[k] = np.where(allowed, score, -np.inf)
        return out

    def _around(self, hand: np.ndarray, goal: np.ndarray, points: np.ndarray, normals: np.ndarray,
                centre: np.ndarray) -> np.ndarray:
        """``goal``, or a point on the way around the object when the straight way to it crosses the object."""
        margin = 0.5 * self.clearance
        path = hand + np.linspace(0.0, 1.0, 12)[:, None] * (goal - hand)
        # inside the object grown by `margin`: within `margin` of every outline sample's tangent (convex)
        depth = np.max(np.einsum("ij,kj->ki", normals, path) - np.einsum("ij,ij->i", normals, points), axis=1)
        if np.all(depth >= margin) or depth[0] < margin:
            return goal
        angles = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
        a_hand = math.atan2(hand[1] - centre[1], hand[0] - centre[0])
        a_goal = math.atan2(goal[1] - centre[1], goal[0] - centre[0])
        turn = (a_goal - a_hand + math.pi) % (2.0 * math.pi) - math.pi
        a = a_hand + max(-0.6, min(0.6, turn))
        i = int(np.argmin(np.abs((angles - a + math.pi) % (2.0 * math.pi) - math.pi)))
        return points[i] + self.clearance * normals[i]

    def _object_goals(self, obs: dict[str, np.ndarray], hands: np.ndarray) -> list[np.ndarray]:
        pose, target = obs["object_pose"], obs["target"]
        centre = pose[:2].copy()
        angle = float(pose[2])
        error = target[:2] - centre
        norm = float(np.hypot(*error))
        u = error / norm if norm > 1e-9 else np.zeros(2)
        points, normals = self._frame(angle, centre)
        scores = self._scores(points, normals, centre, u)
        best = [int(np.argmax(row)) for row in scores]
        if self._grasp is not None:
            # regrasp when the hands strayed from their points, or when together they press against the goal
            # (the object passed its target)
            approach = [points[i] + self.clearance * normals[i] for i in self._grasp]
            strayed = max(float(np.hypot(*(h - a))) for h, a in zip(hands, approach)) > self.regrasp
            backward = -float(np.sum(normals[self._grasp] @ u)) < -0.5 and best != self._grasp
            if strayed or backward:
                self._grasp = None
        chosen = best if self._grasp is None else self._grasp
        approach = [points[i] + self.clearance * normals[i] for i in chosen]
        if self._grasp is None and max(float(np.hypot(*(h - a))) for h, a in zip(hands, approach)) < \
                0.5 * self.clearance:
            self._grasp = chosen
        if self._grasp is None:
            return [self._around(h, a, points, normals, centre) for h, a in zip(hands, approach)]
        shift = error if norm <= self.object_step else error * (self.object_step / norm)
        turn = 0.0
        if self._turns:
            d = (float(target[2]) - angle + math.pi) % (2.0 * math.pi) - math.pi
            turn = max(-self.angle_step, min(self.angle_step, d))
        points, normals = self._frame(angle + turn, centre + shift)
        # the hands squeeze as much as their pressing directions oppose each other: on opposite faces (the box's
        # sides) the squeeze carries the object by friction and pushes it nowhere; on faces that meet (the
        # triangle's sides, a circle off its equator) it would drive the object on by itself, past its target,
        # so there the hands push by following the shift and barely squeeze; and less near the target
        net = float(np.hypot(*(normals[chosen[0]] + normals[chosen[1]])))
        depth = self.squeeze * min(1.0, norm / self.object_step) * max(0.0, 1.0 - net)
        return [points[i] - depth * normals[i] for i in chosen]
