"""The torso's tasks as Gymnasium environments: peg-in-hole, pull toward the body, reaching.

Each task is a :class:`~.base.TorsoTaskEnv` (the robot, its action and observation spaces, stepping and
rendering, in :mod:`.base`); a task sets the target, the reward and the success test.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from explauto_bimanual._validation import check_array, check_choice, check_real
from explauto_bimanual.controllers import wrap_angle
from explauto_bimanual.environments.reach import torso_bounds
from explauto_bimanual.environments.robots import BimanualTorso
from explauto_bimanual.environments.specs import ARENA, OBJECTS
from explauto_bimanual.tasks import random_targets

from .base import ACTION_TYPES, OBSERVATION_TYPES, ObsType, TorsoTaskEnv

__all__ = ["ACTION_TYPES", "OBSERVATION_TYPES", "ObsType", "PegInHoleEnv", "PullTowardBodyEnv", "ReachEnv",
           "TorsoTaskEnv"]


def _object_choice(obj: object, owner: str) -> str:
    if not isinstance(obj, str):
        raise TypeError("The 'obj' parameter of %s must be one of %s. Got %r instead." % (owner, list(OBJECTS), obj))
    return check_choice(obj, "obj", OBJECTS, owner=owner)


class _ObjectTaskEnv(TorsoTaskEnv):
    """Bring the object to a target pose (peg-in-hole, pull toward the body)."""

    def __init__(self, obj: str, *, pos_tol: float, angle_tol: float | None, angle_weight: float,
                 **kwargs: Any) -> None:
        owner = type(self).__name__
        obj = _object_choice(obj, owner)
        self.obj = obj
        self.pos_tol = check_real(pos_tol, "pos_tol", low=0.0, low_inclusive=False, owner=owner)
        self.angle_weight = check_real(angle_weight, "angle_weight", low=0.0, owner=owner)
        #: whether the object's angle counts: asked for (``angle_tol`` given) and seen (not the circle, whose
        #: rotation the robot does not sense)
        self.rotation_visible = angle_tol is not None and obj != "circle"
        self.angle_tol = math.inf if angle_tol is None else check_real(angle_tol, "angle_tol", low=0.0,
                                                                          low_inclusive=False, owner=owner)
        super().__init__(obj, **kwargs)

    def _target_space(self, robot: BimanualTorso) -> tuple[np.ndarray, np.ndarray]:
        x0, x1, y0, y1 = ARENA
        return np.array([x0, y0, -np.pi]), np.array([x1, y1, np.pi])

    def _evaluate(self, robot: BimanualTorso) -> tuple[float, bool, dict[str, Any]]:
        pose = robot.object_pose()
        assert pose is not None  # these tasks always have an object
        pos_err = float(np.hypot(self._target[0] - pose[0], self._target[1] - pose[1]))
        ang_err = abs(float(wrap_angle(float(self._target[2] - pose[2])))) if self.rotation_visible else 0.0
        success = pos_err < self.pos_tol and ang_err < self.angle_tol
        shaped = -pos_err - self.angle_weight * ang_err
        return shaped, success, {"position_error": pos_err, "angle_error": ang_err}

    def _pose_option(self, options: Mapping[str, Any], key: str) -> np.ndarray | None:
        if key not in options:
            return None
        owner = "%s.reset" % type(self).__name__
        pose = check_array(options[key], "options[%r]" % key, shape=(3,), owner=owner)
        x0, x1, y0, y1 = ARENA
        if not (x0 <= pose[0] <= x1 and y0 <= pose[1] <= y1):
            raise ValueError("The 'options[%r]' parameter of %s must be a pose (x, y, angle) inside the arena "
                             "x in [%g, %g], y in [%g, %g]. Got %r instead." % (key, owner, x0, x1, y0, y1, pose))
        return pose

    def _check_options(self, options: Mapping[str, Any]) -> None:
        unknown = sorted(set(options) - {"start", "target"}, key=str)
        if unknown:
            raise ValueError("The 'options' parameter of %s.reset takes the keys 'start' and 'target' only. Got %r "
                             "instead." % (type(self).__name__, unknown))


class PegInHoleEnv(_ObjectTaskEnv):
    """Peg-in-hole (the paper's Fig. 8): push the object to a target pose with the two hands.

    The robot starts at rest; the object at a start pose and the target drawn by the authors' rule
    (:func:`explauto_bimanual.tasks.random_targets`): ``r`` uniform in ``[-target_range, target_range]^2``,
    target ``(0, 1.2) + r``, start ``(0, 1.2) - 2 r``, both at angle 0 (a displacement of ``3 r``).

    Registered as ``explauto_bimanual/PegInHole-v0`` (``max_episode_steps=250``).

    Parameters
    ----------
    obj : {'box', 'circle', 'triangle'}, default='box'
    action_type : {'delta', 'absolute'}, default='delta'
        See the module docstring.
    observation_type : {'box', 'dict'}, default='box'
    render_mode : {None, 'human', 'rgb_array'}, default=None
    target_range : float in [0, 0.4], default=0.2
        Half-width ``d`` of the draw of ``r`` (0.2: this package's tasks; 0.4: the authors', whose starts
        reach down to y = 0.4, where the object may overlap the torso: the contact solver pushes it out
        in the first steps, as in the study's episodes with that placement).
    pos_tol : float, default=0.1
        Success needs the object's centre within ``pos_tol`` of the target's (as :mod:`explauto_bimanual.tasks`).
    angle_tol : float, default=0.1
        ... and, for the box and the triangle, its angle within ``angle_tol`` rad; the circle's angle is
        ignored (its rotation is not sensed).
    angle_weight : float, default=1.0
        Weight of the angle error (rad) against the position error in the reward.
    success_bonus : float, default=10.0
    render_size : int, default=400

    Action space
    ------------
    ``Box(-1, 1, (6,), float32)``: one value per joint, left shoulder, elbow, wrist, then right;
    ``'delta'``: the joint speed command (times the robot's ``dm_limit``, 1); ``'absolute'``: the target
    angle, -1 the joint's minimum, +1 its maximum. Actions beyond [-1, 1] are clipped; NaN, infinities and
    wrong shapes raise ``ValueError``.

    Observation space
    -----------------
    A ``Dict`` of ``float32`` boxes, in this order (the flat ``Box(52,)`` concatenates them, each
    flattened row by row):

    ==============  =======  ==========================================================================
    key             shape    content and bounds
    ==============  =======  ==========================================================================
    positions       (8, 2)   SIPs s0..s7 (x, y): left end-effector, wrist, elbow, right end-effector,
                             wrist, elbow, object centre, object marker (box/triangle corner, circle's
                             lateral point); arm SIPs within the bounding box of their reach over the
                             joint limits padded by 0.05 (:func:`~explauto_bimanual.environments.reach.
                             torso_bounds`), object SIPs within the arena x in [-3, 3], y in [-0.8, 4.8]
    velocities      (8, 2)   SIP velocities, ``5 (p_t - p_{t-7})`` rescaled to norm <= 1: in [-1, 1]
    haptics         (8,)     haptic signals in [0, 1] (1: an object contact at the SIP)
    joints          (6,)     joint angles (rad) within the joint limits padded by 0.05
    object_pose     (3,)     object x, y (arena) and angle wrapped into [-pi, pi]
    target          (3,)     target x, y (arena) and angle in [-pi, pi]
    ==============  =======  ==========================================================================

    Values are clipped to these bounds before the cast to ``float32``; the joint limits and the walls keep
    them inside in practice (fuzzing found joints at most 0.038 rad past their limits).

    Rewards
    -------
    ``-(position_error + angle_weight * angle_error)`` every step (the angle term for the box and the
    triangle only), plus ``success_bonus`` on the step that reaches success.

    Episode end
    -----------
    ``terminated`` on success (position and, where visible, angle within tolerance); ``truncated`` by the
    ``TimeLimit`` of the registration (250 steps: the world time of :func:`explauto_bimanual.tasks.peg_in_hole`'s
    40 actions, each a grasp reflex of up to 120 world steps and a 25-step delta command, plus its initial
    grasp of up to 480 steps). ``info`` holds ``is_success``, ``position_error`` and ``angle_error``.

    Reset options
    -------------
    ``{"start": (x, y, angle), "target": (x, y, angle)}`` (either or both) replace the drawn poses, e.g.
    to play the pairs of :func:`~explauto_bimanual.tasks.random_targets` given to the learned controllers.
    """

    task = "peg_in_hole"

    def __init__(self, obj: str = "box", *, action_type: str = "delta", observation_type: str = "box",
                 render_mode: str | None = None, target_range: float = 0.2, pos_tol: float = 0.1,
                 angle_tol: float = 0.1, angle_weight: float = 1.0, success_bonus: float = 10.0,
                 render_size: int = 400) -> None:
        self.target_range = check_real(target_range, "target_range", low=0.0, high=0.4, owner=type(self).__name__)
        super().__init__(obj, pos_tol=pos_tol, angle_tol=angle_tol, angle_weight=angle_weight,
                         action_type=action_type, observation_type=observation_type, render_mode=render_mode,
                         success_bonus=success_bonus, render_size=render_size)

    def _new_task(self, robot: BimanualTorso, options: Mapping[str, Any]) -> np.ndarray:
        self._check_options(options)
        start, target = random_targets(1, self.np_random, d=self.target_range)[0]
        given_start, given_target = self._pose_option(options, "start"), self._pose_option(options, "target")
        start = start if given_start is None else given_start
        target = target if given_target is None else given_target
        robot.set_object_pose(start)
        return target


class PullTowardBodyEnv(_ObjectTaskEnv):
    """Pull the object toward the torso (the paper's "pull toward" affordance).

    The robot starts at rest, the object at ``start`` (by default the fixed pose of
    :func:`explauto_bimanual.tasks.pull_toward_body`, (0, 1.6, 0)), moved by an offset uniform in
    ``[-start_range, start_range]^2`` drawn from ``self.np_random`` (none by default); the target is the
    start moved ``distance`` toward the torso (-y). Only the position counts: the angle is not asked for.

    Registered as ``explauto_bimanual/PullTowardBody-v0`` (``max_episode_steps=200``).

    Parameters
    ----------
    obj : {'box', 'circle', 'triangle'}, default='box'
    action_type : {'delta', 'absolute'}, default='delta'
    observation_type : {'box', 'dict'}, default='box'
    render_mode : {None, 'human', 'rgb_array'}, default=None
    start : (x, y, angle), default=(0, 1.6, 0)
        Inside x in [-1, 1], y in [1.1, 2.2] (so that the target lies between the hands and the torso).
    start_range : float in [0, 0.3], default=0.0
    distance : float in (0, 0.6], default=0.5
    pos_tol : float, default=0.1
    success_bonus : float, default=10.0
    render_size : int, default=400

    Spaces
    ------
    As :class:`PegInHoleEnv`'s (the ``target``'s angle is the start's, and is not asked for).

    Rewards
    -------
    ``-position_error`` every step, plus ``success_bonus`` on the step that reaches success.

    Episode end
    -----------
    ``terminated`` when the object's centre is within ``pos_tol`` of the target; ``truncated`` by the
    ``TimeLimit`` (200 steps: :func:`explauto_bimanual.tasks.pull_toward_body`'s 30 actions counted as for
    :class:`PegInHoleEnv`). ``info`` holds ``is_success``, ``position_error`` and ``angle_error`` (0).

    Reset options
    -------------
    ``{"start": (x, y, angle)}`` replaces the start (the target follows it); ``{"target": ...}`` sets the
    target directly.
    """

    task = "pull_toward_body"

    def __init__(self, obj: str = "box", *, action_type: str = "delta", observation_type: str = "box",
                 render_mode: str | None = None, start: ArrayLike = (0.0, 1.6, 0.0), start_range: float = 0.0,
                 distance: float = 0.5, pos_tol: float = 0.1, success_bonus: float = 10.0,
                 render_size: int = 400) -> None:
        owner = type(self).__name__
        s = check_array(start, "start", shape=(3,), owner=owner)
        if not (-1.0 <= s[0] <= 1.0 and 1.1 <= s[1] <= 2.2):
            raise ValueError("The 'start' parameter of %s must be a pose (x, y, angle) with x in [-1, 1] and y in "
                             "[1.1, 2.2]. Got %r instead." % (owner, start))
        self.start = s
        self.start_range = check_real(start_range, "start_range", low=0.0, high=0.3, owner=owner)
        self.distance = check_real(distance, "distance", low=0.0, low_inclusive=False, high=0.6, owner=owner)
        super().__init__(obj, pos_tol=pos_tol, angle_tol=None, angle_weight=0.0, action_type=action_type,
                         observation_type=observation_type, render_mode=render_mode, success_bonus=success_bonus,
                         render_size=render_size)

    def _new_task(self, robot: BimanualTorso, options: Mapping[str, Any]) -> np.ndarray:
        self._check_options(options)
        start = self.start.copy()
        if self.start_range > 0:
            start[:2] += self.np_random.uniform(-self.start_range, self.start_range, 2)
        given_start, given_target = self._pose_option(options, "start"), self._pose_option(options, "target")
        start = start if given_start is None else given_start
        target = start - np.array([0.0, self.distance, 0.0]) if given_target is None else given_target
        robot.set_object_pose(start)
        return target


class ReachEnv(TorsoTaskEnv):
    """Reaching: bring both hands (the end-effectors s0 and s3) to target points, no object.

    The robot starts at rest; the targets are the end-effectors of a posture drawn uniformly within the
    joint limits from ``self.np_random``, redrawn until its links overlap nothing (no arm through the
    other, the torso or a wall), so both targets can be reached at once.

    Registered as ``explauto_bimanual/Reach-v0`` (``max_episode_steps=40``).

    Parameters
    ----------
    action_type : {'delta', 'absolute'}, default='delta'
    observation_type : {'box', 'dict'}, default='box'
    render_mode : {None, 'human', 'rgb_array'}, default=None
    pos_tol : float, default=0.1
        Success needs each hand within ``pos_tol`` of its target.
    success_bonus : float, default=10.0
    render_size : int, default=400

    Action space
    ------------
    As :class:`PegInHoleEnv`'s.

    Observation space
    -----------------
    As :class:`PegInHoleEnv`'s without the object (the flat ``Box(40,)``): ``positions`` (6, 2) and
    ``velocities`` (6, 2) of the arm SIPs s0..s5, ``haptics`` (6,) (always 0: there is no object to touch),
    ``joints`` (6,), then ``target`` (2, 2): the left hand's target (x, y), then the right hand's, within
    the bounds of the end-effectors.

    Rewards
    -------
    ``-(left_error + right_error)`` (the hands' distances to their targets) every step, plus
    ``success_bonus`` on the step that reaches success.

    Episode end
    -----------
    ``terminated`` when both hands are within ``pos_tol``; ``truncated`` by the ``TimeLimit`` (40 steps:
    twice the world time of one absolute go-to of the robot, which settles within 500 world steps, the
    move of the paper's reaching evaluation). ``info`` holds ``is_success``, ``left_error`` and
    ``right_error``.

    Reset options
    -------------
    ``{"target": [[xl, yl], [xr, yr]]}`` replaces the drawn targets.
    """

    task = "reach"
    _max_draws = 10000

    def __init__(self, *, action_type: str = "delta", observation_type: str = "box", render_mode: str | None = None,
                 pos_tol: float = 0.1, success_bonus: float = 10.0, render_size: int = 400) -> None:
        self.pos_tol = check_real(pos_tol, "pos_tol", low=0.0, low_inclusive=False, owner=type(self).__name__)
        super().__init__(None, action_type=action_type, observation_type=observation_type, render_mode=render_mode,
                         success_bonus=success_bonus, render_size=render_size)

    def _hands(self, robot: BimanualTorso) -> list[int]:
        return [sl.start for sl in robot.arm_sip_slices]

    def _target_space(self, robot: BimanualTorso) -> tuple[np.ndarray, np.ndarray]:
        lo, hi, _ = torso_bounds(robot, self._hands(robot))
        return lo, hi

    def _new_task(self, robot: BimanualTorso, options: Mapping[str, Any]) -> np.ndarray:
        owner = "%s.reset" % type(self).__name__
        unknown = sorted(set(options) - {"target"}, key=str)
        if unknown:
            raise ValueError("The 'options' parameter of %s takes the key 'target' only. Got %r instead."
                             % (owner, unknown))
        if "target" in options:
            target = check_array(options["target"], "options['target']", shape=(2, 2), owner=owner)
            lo, hi = self._bounds["target"]
            if np.any(target < lo) or np.any(target > hi):
                raise ValueError("The \"options['target']\" parameter of %s must lie within the hands' reach %s.."
                                 "%s. Got %r instead." % (owner, lo.tolist(), hi.tolist(), target.tolist()))
            return target
        rng = self.np_random
        for _ in range(self._max_draws):
            q = rng.uniform(self._q_lo, self._q_hi)
            robot.set_joint_angles(q)
            if robot.world.max_penetration(("arm",)) <= 0.0:
                break
        else:  # pragma: no cover - one posture in six is free
            raise RuntimeError("ReachEnv found no free posture in %d draws" % self._max_draws)
        target = robot.forward_kinematics(q)[self._hands(robot)]
        robot.restore(self._initial)
        return target

    def _evaluate(self, robot: BimanualTorso) -> tuple[float, bool, dict[str, Any]]:
        ee = robot.end_effectors()
        err = np.hypot(*(ee - self._target).T)
        left, right = float(err[0]), float(err[1])
        success = left < self.pos_tol and right < self.pos_tol
        return -(left + right), success, {"left_error": left, "right_error": right}

    def _ghost(self, robot: BimanualTorso) -> dict[str, Any]:
        circles = [{"kind": "circle", "radius": self.pos_tol, "offset": (float(x), float(y))} for x, y in self._target]
        return {"geometry": circles, "pose": (0.0, 0.0, 0.0)}
