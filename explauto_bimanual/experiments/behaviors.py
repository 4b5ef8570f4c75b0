"""Pre-wired behaviours (the reactive layer): arm reaching and the bimanual grasp reflex.

* :func:`arm_reacher` -- a per-arm absolute inverse model g^abs (end-effector
  position -> joint angles) as an :class:`~explauto_bimanual.sensorimotor_models.AbsoluteMap`,
  either learned elsewhere or built from the arm's forward kinematics (an
  innate body schema, used by the play and reflex behaviours);
* :class:`GraspReflex` -- the ReactiveBehaviorLoop of Behavior-Based Babbling
  (paper Algorithm 3, line 11; the authors' grasp reflex): both hands approach
  the object from the sides and keep light haptic contact; or, with
  ``placement='behind'`` (ours), both rest on its torso-facing side, so that
  moving them away from the torso pushes the object away.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from explauto_bimanual import _kernels
from explauto_bimanual._validation import check_choice, check_int, check_real
from explauto_bimanual.sensorimotor_models import AbsoluteMap

__all__ = ["GraspReflex", "arm_reacher"]


def arm_reacher(robot: Any, arm: str, n_samples: int = 6000, seed: int = 0) -> AbsoluteMap:
    """An AbsoluteMap from arm ``arm``'s joint angles to its end-effector, sampled from forward kinematics.

    Joint configurations are uniform within the limits; those folding the
    end-effector back onto the arm's own links are kept (they are valid
    configurations). Queries return the stored configuration whose end-effector
    is nearest to the goal.
    """
    k = 0 if arm in ("left", 0) else 1
    sl = robot.world.arm_slices[k]
    lo, hi = robot.joint_mins[sl], robot.joint_maxs[sl]
    rng = np.random.default_rng(seed)
    reacher = AbsoluteMap(lo, hi, n_sips=1, random_state=seed)
    q_full = robot.rest_angles()
    ee = robot.arm_sip_slices[k].start
    samples = lo + (hi - lo) * rng.random((check_int(n_samples, "n_samples", low=1, high=10**7,
                                                     owner="arm_reacher"), len(lo)))
    for q in samples:
        q_full[sl] = q
        reacher.update(q, robot.forward_kinematics(q_full)[ee])
    reacher.mode = "exploit"
    return reacher


class GraspReflex:
    """Both hands to the object's sides (the authors' reflex) or behind it, keeping light contact.

    Every ``control_period`` steps, for each arm (left sign -1, right +1), with
    ``placement='sides'`` (the authors' rule)::

        ini = ini_far; d = min(|ee - (c + sign (ini_far, 0))|, 2) / 1.9
        if h_ee > backoff_haptic:  ini *= 2.5       # strong contact: back off
        if d < 0.1 and h_ee < 0.05: ini -= 2 d       # close but not touching: squeeze
        target = (c_x + sign (ini + d), c_y)          # c: object centre

    and with ``placement='behind'`` (ours) the same rule along y, at the
    object's torso-facing side (the torso is at the origin, below the
    objects), each hand ``spread`` from the centre in x::

        g = c + (sign spread, -ini_far)                         # the hand's resting point
        ini = ini_far; d = min(|ee - g|, 2) / 1.9
        if h_ee > backoff_haptic:  ini *= 2.5                   # the same back-off
        if d < 0.1 and h_ee < 0.05: ini -= d                    # close, not touching: aim at g itself
        if |ee_x - g_x| > UNDER_TOLERANCE:  target = (g_x, c_y - (ini + clearance))   # get under it first
        else:                               target = (g_x, c_y - (ini + d))           # then come up to it

    A hand that is not yet under its point moves there ``clearance`` below the
    near face before it rises, so that it does not sweep along the object's
    side into place. The sides' squeeze presses ``d`` into the object against
    the other hand; behind it, with no hand on the far side, it would push
    the object away at every grasp, so a close hand aims at its resting point.

    ``ini_far`` is the distance in y from the centre to where the
    end-effector rests: the near face at ``x = c_x ± spread`` plus the last
    link's half width, since at the objects' distance from the torso the
    reachable postures bring the last link in under the face, close to
    horizontal, and it touches with its upper side. Moving both hands away
    from the torso then pushes the object away. Nothing holds the object from
    the far side, and near the torso (y below ~1.1) there is little room
    under it (see ``docs/fidelity.md``).

    Each arm is driven (proportional control) to ``reacher.inverse(target)``.
    Both rules use the world's axes, not the object's angle.

    Parameters
    ----------
    robot : BimanualTorso
    reachers : (AbsoluteMap, AbsoluteMap)
        Left and right g^abs (see :func:`arm_reacher`).
    ini_far : float
        Target distance of the hands from the object centre: in x for 'sides' (0.35: the box's half side), in y
        for 'behind' (see above).
    control_period : int
        Physics steps between target updates (the original: 1; 2 by default).
    grasp_haptic : float
        Both end-effector haptics must reach this for a grasp (0.85; the original 0.9 cannot be reached
        here: the contact point lies on the side of the link, 0.055 from its end-effector SIP).
    min_frames : int, default=10
        Frames before :meth:`run` may stop at a grasp.
    backoff_haptic : float, optional
        A hand backs off (``ini_far * 2.5``) above this haptic. The original backs off above 0.9, its grasp
        threshold; here the grasp threshold too by default, the same contact that the original's 0.9 meant
        (0.9 can never fire here, see ``grasp_haptic``).
    placement : {'sides', 'behind'}, default='sides'
        Where the hands hold the object: on its left and right sides, squeezing (the authors' reflex), or both
        on its torso-facing side (ours: the other reflex the paper's discussion asks for, to push objects away
        and to hold the triangle by its flat base instead of its slanted sides).
    spread : float, optional
        'behind' only: each hand's x offset from the object centre; default ``0.6 * ini_far``. Hands less than
        the haptic radius (0.5) apart sense each other's contacts; :class:`~.BehaviorBasedBabbling` uses 0.7
        of the object's half width.
    clearance : float, default=0.15
        'behind' only: how far below its resting point a hand moves in under the object.
    """

    #: The placements :class:`GraspReflex` knows.
    PLACEMENTS = ("sides", "behind")
    #: 'behind': a hand within this x distance of its resting point is under it (and comes up to it).
    UNDER_TOLERANCE = 0.08

    def __init__(self, robot: Any, reachers: Sequence[AbsoluteMap], ini_far: float = 0.35,
                 control_period: int = 2, grasp_haptic: float = 0.85, min_frames: int = 10,
                 backoff_haptic: float | None = None, placement: str = "sides", spread: float | None = None,
                 clearance: float | None = None) -> None:
        owner = "GraspReflex"
        self.robot = robot
        self.reachers = tuple(reachers)
        self.ini_far = check_real(ini_far, "ini_far", low=0.0, owner=owner)
        self.control_period = check_int(control_period, "control_period", low=1, high=1000, owner=owner)
        self.grasp_haptic = check_real(grasp_haptic, "grasp_haptic", low=0.0, high=1.0, owner=owner)
        self.backoff_haptic = self.grasp_haptic if backoff_haptic is None else check_real(
            backoff_haptic, "backoff_haptic", low=0.0, high=1.0, owner=owner)
        self.min_frames = check_int(min_frames, "min_frames", low=0, high=10**6, owner=owner)
        self.placement = check_choice(placement, "placement", self.PLACEMENTS, owner=owner)
        if self.placement == "sides":
            for name, value in (("spread", spread), ("clearance", clearance)):
                if value is not None:
                    raise ValueError("The %r parameter of %s is for placement='behind' only (the sides' hands "
                                     "rest at the centre's height). Got %s=%r with placement='sides'."
                                     % (name, owner, name, value))
            self.spread = 0.0
            self.clearance = 0.0
        else:
            self.spread = 0.6 * self.ini_far if spread is None else check_real(spread, "spread", low=0.0,
                                                                                 owner=owner)
            self.clearance = 0.15 if clearance is None else check_real(clearance, "clearance", low=0.0,
                                                                         owner=owner)
        self.left_ee = robot.arm_sip_slices[0].start
        self.right_ee = robot.arm_sip_slices[1].start
        self._ees = np.array([self.left_ee, self.right_ee])
        self._kernel_targets = np.zeros(4)  # the end-effector targets of the compiled rule's last call

    def targets(self, obs: Any, ini_far: float, joints: Any = None) -> np.ndarray:
        """Joint targets (6,) of both arms for an observation or a glance (its ``object_pose``, ``positions`` and
        ``haptics``); joints the rule does not set keep ``joints`` (default: the robot's current angles)."""
        return self._targets(obs, ini_far, joints, self._lookups())

    def _lookups(self) -> tuple[Any, ...] | None:
        """What the compiled rule reads of the reachers (:meth:`.AbsoluteMap.inverse_lookup`), or None where the
        numpy code runs (no kernels, or a reacher that is not a plain nearest-neighbour lookup of an arm's joints)."""
        if "reflex" not in _kernels.ENABLED:
            return None
        # (a reacher may be any object with an inverse, or a subclass's: then the numpy code asks it)
        left, right = (r.inverse_lookup() if type(r) is AbsoluteMap else None for r in self.reachers[:2])
        slices = self.robot.world.arm_slices[:2]
        if (left is None or right is None or not np.array_equal(left[1], right[1])
                or not np.array_equal(left[2], right[2]) or len(left[1]) != 2
                or any(sl.stop - sl.start != len(left[2]) for sl in slices)):
            return None
        starts = np.array([sl.start for sl in slices])
        return left[0], right[0], left[1], left[2], starts, min(left[3], right[3])

    def _targets(self, obs: Any, ini_far: float, joints: Any, lookups: tuple[Any, ...] | None) -> np.ndarray:
        q = (self.robot.joint_angles() if joints is None else np.asarray(joints, dtype=float)).copy()
        behind = self.placement == "behind"
        if lookups is not None and self._compiled(obs, ini_far, q, lookups):
            return q
        # the reference (the kernel computes the same, bit for bit)
        c = obs.object_pose[:2]
        for k, (ee, sign) in enumerate(((self.left_ee, -1.0), (self.right_ee, 1.0))):
            p = obs.positions[ee]
            h = obs.haptics[ee]
            g = c + (np.array([sign * self.spread, -ini_far]) if behind else np.array([sign * ini_far, 0.0]))
            d = min(float(np.linalg.norm(p - g)), 2.0) / 1.9
            ini = ini_far
            if h > self.backoff_haptic:
                ini *= 2.5
            if d < 0.1 and h < 0.05:
                # 'sides' presses in by d against the other hand; 'behind' has no counter-hand: it aims at g itself
                ini -= d if behind else 2 * d
            if not behind:
                target = np.array([c[0] + sign * (ini + d), c[1]])
            elif abs(p[0] - g[0]) > self.UNDER_TOLERANCE:
                target = np.array([g[0], c[1] - (ini + self.clearance)])
            else:
                target = np.array([g[0], c[1] - (ini + d)])
            sl = self.robot.world.arm_slices[k]
            q[sl] = self.reachers[k].inverse(target)
        return q

    def _compiled(self, obs: Any, ini_far: float, q: np.ndarray, lookups: tuple[Any, ...]) -> bool:
        """:meth:`targets` by the compiled rule into ``q``; False where the numpy code must answer (inputs of
        other shapes or types, which the kernel does not check, or a target it leaves to the reference)."""
        pos, hap, pose = obs.positions, obs.haptics, obs.object_pose
        n = self.robot.sensor.n_sips
        # float64 throughout, as the robot's glances and observations are (other dtypes round otherwise in numpy)
        if not (type(pos) is np.ndarray and pos.dtype == np.float64 and pos.shape == (n, 2)
                and type(hap) is np.ndarray and hap.dtype == np.float64 and hap.shape == (n,)
                and type(pose) is np.ndarray and pose.dtype == np.float64 and pose.shape == (3,)
                and isinstance(ini_far, float) and q.shape == (self.robot.n_joints,)):
            return False
        rows_left, rows_right, s_cols, m_cols, starts, bound = lookups
        return _kernels.reflex_targets(float(pose[0]), float(pose[1]), pos, hap, self._ees, float(ini_far),
                                       self.backoff_haptic, self.placement == "behind", self.spread, self.clearance,
                                       self.UNDER_TOLERANCE, rows_left, rows_right, s_cols, m_cols, starts, bound, q,
                                       self._kernel_targets)

    def grasped(self, obs: Any) -> bool:
        """Whether both end-effectors touch (haptic at least ``grasp_haptic``)."""
        return bool(obs.haptics[self.left_ee] >= self.grasp_haptic and obs.haptics[self.right_ee] >= self.grasp_haptic)

    def run(self, max_frames: int = 90, ini_far: float | None = None, until_grasp: bool = True) -> tuple[int, bool]:
        """Run the reflex; returns ``(frames, grasped)`` (a frame = ``control_period`` steps).

        Stops at a grasp (both hands touching after ``min_frames``) when
        ``until_grasp``, or after ``max_frames``. The reachers must not change
        during a run (the compiled rule reads them as the run starts).
        """
        owner = "GraspReflex.run"
        max_frames = check_int(max_frames, "max_frames", low=0, high=10**7 // self.control_period, owner=owner)
        ini = self.ini_far if ini_far is None else check_real(ini_far, "ini_far", low=0.0, owner=owner)

        def grasped_early(frames: int, glance: Any) -> bool:
            return until_grasp and frames > self.min_frames and self.grasped(glance)

        lookups = self._lookups()  # the reachers do not change during the run
        # the rule reads a glance per frame: the robot's sensing stays lazy
        frames, glance = self.robot.servo_loop(lambda glance: self._targets(glance, ini, None, lookups),
                                               self.control_period, max_frames, grasped_early)
        return frames, self.grasped(glance)
