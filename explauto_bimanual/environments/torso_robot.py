"""The paper's robot: a fixed torso with two arms and an object, its SIPs and the original's motor commands.

Motor commands (defaults from the original code):

* :meth:`BimanualTorso.goto` -- absolute: proportional position control,
  ``speed_i = -K_i (angle_i - target_i)`` with ``K = (7, 14, 14)``, until the
  summed absolute error of an arm is below 0.05 rad, or its joints have moved
  less than 0.01 (summed displacement norm) over the last 15 steps, or 500
  steps have passed (:class:`SettlingRule`);
* :meth:`BimanualTorso.track` -- the same control for a fixed number of steps;
* :meth:`BimanualTorso.delta` -- delta: joint speeds ``12 * dm``,
  ``dm`` in [-1, 1]^n, for 10 steps, then braked (speed 0) for 15 steps (25 in all);
* :meth:`BimanualTorso.rest` -- the rest posture (shoulders spread outward).

All accept one arm or both. Targets outside the joint limits and ``dm``
outside [-1, 1] are clipped; NaN, infinities, wrong lengths and non-numeric
values raise ``ValueError``/``TypeError`` and leave the robot unchanged.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from explauto_bimanual._validation import check_array, check_choice, check_int, check_real

from .robot import GotoResult, Robot
from .sensing import Glance, SensorConfig, SIPSensor, SIPSpec
from .specs import BODIES, LINK_LENGTH_RANGE, OBJECTS, ArmSpec, human_arm
from .torso_world import TorsoWorld

__all__ = ["BimanualTorso", "ControlConfig", "SettlingRule"]


@dataclasses.dataclass(frozen=True)
class ControlConfig:
    """Motor-control constants (the original code's).

    Absolute moves (:meth:`BimanualTorso.goto`, :meth:`~BimanualTorso.track`)
    run the original's P-control, motor speed ``-K_i (angle_i - target_i)``
    with the motor's torque limit, evaluated by Chipmunk inside every step
    (a gear-joint servo per joint, see :meth:`TorsoWorld.engage_servos`) from
    the angle Box2D's motor saw, the one after the step's position update.
    """

    goto_tolerance: float = 0.05
    goto_stall_steps: int = 15
    goto_stall_tolerance: float = 0.01
    goto_max_steps: int = 500
    goto_sequential: bool = False
    delta_speed_gain: float = 12.0
    delta_hold_steps: int = 10
    delta_total_steps: int = 25
    dm_limit: float = 1.0

    def __post_init__(self) -> None:
        o = "ControlConfig"
        check_real(self.goto_tolerance, "goto_tolerance", low=0.0, owner=o)
        check_int(self.goto_stall_steps, "goto_stall_steps", low=1, high=100000, owner=o)
        check_real(self.goto_stall_tolerance, "goto_stall_tolerance", low=0.0, owner=o)
        check_int(self.goto_max_steps, "goto_max_steps", low=1, high=10**7, owner=o)
        check_real(self.delta_speed_gain, "delta_speed_gain", low=0.0, owner=o)
        check_int(self.delta_hold_steps, "delta_hold_steps", low=0, high=10**6, owner=o)
        check_int(self.delta_total_steps, "delta_total_steps", low=1, high=10**6, owner=o)
        if self.delta_hold_steps > self.delta_total_steps:
            raise ValueError("ControlConfig needs delta_hold_steps <= delta_total_steps. Got %d and %d instead."
                             % (self.delta_hold_steps, self.delta_total_steps))
        check_real(self.dm_limit, "dm_limit", low=0.0, low_inclusive=False, owner=o)


class SettlingRule:
    """The original's go-to stopping rule (``errorMinWorldLoop``), called before each step ``t``.

    Per group (arm) of commanded joints, the group is done once the sum of
    its ``|angle - target|`` is <= ``goto_tolerance`` (reason 'converged') or
    the sum of its last ``goto_stall_steps`` per-step joint displacement norms
    is <= ``goto_stall_tolerance`` ('stalled'; the history starts as ones);
    ``rule(t)`` is True (the move ends) once every group is done, and
    :attr:`reasons` holds each group's reason ('max_steps' while not done).
    The window sum is kept incrementally and recomputed exactly
    (``math.fsum``) when it comes within 1e-9 of the threshold, so the
    decision is the exact sum's.
    """

    def __init__(self, joint_angles: Callable[[], np.ndarray], groups: Sequence[Iterable[int]],
                 targets: Sequence[Sequence[float]], control: ControlConfig) -> None:
        self._angles = joint_angles
        self._groups = [[int(j) for j in g] for g in groups]
        self._targets = [[float(v) for v in t] for t in targets]
        self._window = control.goto_stall_steps
        self._tol = control.goto_tolerance
        self._stall_tol = control.goto_stall_tolerance
        self._near = control.goto_stall_tolerance + 1e-9  # the running sums drift by far less than 1e-9
        n = len(self._groups)
        self._history = [[1.0] * self._window for _ in range(n)]
        self._sums = [float(self._window)] * n
        self._previous: list[list[float] | None] = [None] * n
        self._active = [True] * n
        self.reasons = ["max_steps"] * n

    def __call__(self, t: int) -> bool:
        a = self._angles().tolist()
        k = t % self._window
        for g, joints in enumerate(self._groups):
            if not self._active[g]:
                continue
            q = [a[j] for j in joints]
            prev = self._previous[g]
            self._previous[g] = q
            if prev is None:
                continue
            moved = math.sqrt(sum((qi - pi) * (qi - pi) for qi, pi in zip(q, prev)))
            hist = self._history[g]
            s = self._sums[g] = self._sums[g] + moved - hist[k]
            hist[k] = moved
            if sum(abs(qi - ti) for qi, ti in zip(q, self._targets[g])) <= self._tol:
                self.reasons[g] = "converged"
                self._active[g] = False
            elif s <= self._near:
                s = self._sums[g] = math.fsum(hist)
                if s <= self._stall_tol:
                    self.reasons[g] = "stalled"
                    self._active[g] = False
        return t > 0 and not any(self._active)


class BimanualTorso(Robot):
    """The paper's robot: a fixed torso with two 3-joint arms and an object, with its 8 SIPs.

    Parameters
    ----------
    body : {'human', 'long_forearm'} or sequence of float, default='human'
        Link lengths of both arms: a named body or explicit lengths (any
        number of links).
    obj : {'none', 'box', 'circle', 'triangle'} or None, default=None
        The object on the table.
    object_pose : (x, y, angle), default=(0, 1.3, 0)
    arms : sequence of ArmSpec, optional
        Full control over the arms (overrides ``body``).
    sensor_config : SensorConfig, optional
    control_config : ControlConfig, optional
    initial_angles : array-like, optional
        Default: the rest posture.
    **world_kwargs
        Passed to :class:`~.torso_world.TorsoWorld` (``dt``, ``n_substeps``,
        ``iterations``, ``gravity``, ``friction``, ``friction_mixing``, ``link_damping``,
        ``object_damping``, ``angular_damping``, ``motor_max_force``,
        ``self_collisions``, ``walls``, ``torso``).

    SIPs: per arm, its end-effector, then the distal end of each link from the
    hand to the shoulder (s0 left end-effector, s1 left wrist, s2 left elbow,
    s3..s5 the same for the right arm), then s6 the object centre and s7 its
    marker (box/triangle corner, circle lateral point).
    """

    world: TorsoWorld

    def __init__(self, body: str | Sequence[float] = "human", *, obj: str | None = None,
                 object_pose: npt.ArrayLike = (0.0, 1.3, 0.0), arms: Sequence[ArmSpec] | None = None,
                 sensor_config: SensorConfig | None = None, control_config: ControlConfig | None = None,
                 initial_angles: npt.ArrayLike | None = None, **world_kwargs: Any) -> None:
        if arms is None:
            if isinstance(body, str):
                check_choice(body, "body", tuple(BODIES), owner="BimanualTorso")
                lengths = BODIES[body]
            else:
                lengths = tuple(float(v) for v in check_array(body, "body", shape=(None,), owner="BimanualTorso"))
                lo, hi = LINK_LENGTH_RANGE
                if not 1 <= len(lengths) <= 10 or min(lengths) < lo or max(lengths) > hi:
                    raise ValueError("The 'body' parameter of BimanualTorso must be one of %s or 1 to 10 link "
                                     "lengths in [%g, %g]. Got %r instead." % (sorted(BODIES), lo, hi, body))
            arms = (human_arm("left", lengths), human_arm("right", lengths))
        if isinstance(obj, str) and obj != "none":
            check_choice(obj, "obj", OBJECTS + ("none",), owner="BimanualTorso")
        self.body = body
        self.control = ControlConfig() if control_config is None else control_config
        if not isinstance(self.control, ControlConfig):
            raise TypeError("The 'control_config' parameter of BimanualTorso must be a ControlConfig. Got %r instead."
                            % (self.control,))
        self.world = TorsoWorld(arms, obj=obj, object_pose=object_pose, initial_angles=initial_angles,
                                **world_kwargs)
        w = self.world
        sips = []
        start = 0
        for k, arm in enumerate(w.arms):
            side = "left" if k == 0 else "right" if k == 1 else "arm%d" % k
            if arm.n_joints == 3:
                labels = ["end_effector", "wrist", "elbow"]
            else:
                labels = ["end_effector"] + ["link%d_end" % i for i in range(arm.n_joints - 2, -1, -1)]
            for rank, i in enumerate(range(arm.n_joints - 1, -1, -1)):
                sips.append(SIPSpec("%s_%s" % (side, labels[rank]), start + i, (0.0, arm.lengths[i] / 2), True,
                                    "arm"))
            start += arm.n_joints
        self.arm_sips = tuple(range(len(sips)))
        if w.has_object:
            oi, spec = w.object_index, w.object_spec
            assert oi is not None and spec is not None  # has_object
            sips.append(SIPSpec("object_centre", oi, (0.0, 0.0), True, "object"))
            sips.append(SIPSpec("object_marker", oi, spec.marker, spec.marker_rotates, "object"))
        self.object_sips = tuple(range(len(self.arm_sips), len(sips)))
        names = [s.name for s in sips]
        self.sip_names = tuple(names)
        self.sip_labels = tuple("s%d" % i for i in range(len(sips)))
        cfg = sensor_config if sensor_config is not None else SensorConfig()
        self.sensor = SIPSensor(sips, cfg, object_body=w.object_index if w.has_object else None)
        # Arm SIP indices per arm: end-effector first.
        self.arm_sip_slices = []
        start = 0
        for arm in w.arms:
            self.arm_sip_slices.append(slice(start, start + arm.n_joints))
            start += arm.n_joints
        self._others_cache: dict[tuple[int, ...], np.ndarray] = {}
        self._init_robot()
        self.reset_sensing()

    # ------------------------------------------------------------------ helpers
    @property
    def n_joints(self) -> int:
        return self.world.n_joints

    @property
    def joint_mins(self) -> np.ndarray:
        return self.world.joint_mins.copy()

    @property
    def joint_maxs(self) -> np.ndarray:
        return self.world.joint_maxs.copy()

    def joint_angles(self) -> np.ndarray:
        """Relative joint angles (left m0..m2, right m3..m5)."""
        return self.world.joint_angles()

    def _joints_for(self, arm: str | int | None, owner: str) -> np.ndarray:
        if arm is None or arm == "both":
            return np.arange(self.n_joints)
        names = {"left": 0, "right": 1}
        if isinstance(arm, str):
            check_choice(arm, "arm", ("left", "right", "both"), owner=owner)
            k = names[arm]
        else:
            k = check_int(arm, "arm", low=0, high=len(self.world.arms) - 1, owner=owner)
        sl = self.world.arm_slices[k]
        return np.arange(sl.start, sl.stop)

    def _others(self, joints: np.ndarray) -> np.ndarray:
        key = tuple(joints.tolist())
        cache = self._others_cache
        if key not in cache:
            cache[key] = np.setdiff1d(np.arange(self.n_joints), joints)
        return cache[key]

    def _arm_groups(self, joints: np.ndarray) -> list[np.ndarray]:
        groups = []
        for sl in self.world.arm_slices:
            g = [j for j in joints if sl.start <= j < sl.stop]
            if g:
                groups.append(np.array(g))
        return groups

    def rest_angles(self) -> np.ndarray:
        return self.world.rest_angles()

    # ------------------------------------------------------------------ commands
    def goto(self, targets: npt.ArrayLike, arm: str | int | None = None) -> GotoResult:
        """Drive joints to target angles with the original's position control.

        Parameters
        ----------
        targets : array-like
            Target angles for the commanded joints: ``n_joints`` values for
            ``arm=None``/``'both'``, one arm's for ``'left'``/``'right'``.
            Clipped to the joint limits.
        arm : {None, 'both', 'left', 'right'} or int

        Returns
        -------
        GotoResult
        """
        owner = "BimanualTorso.goto"
        joints = self._joints_for(arm, owner)
        tgt = check_array(targets, "targets", shape=(len(joints),), owner=owner)
        tgt = np.clip(tgt, self.world.joint_mins[joints], self.world.joint_maxs[joints])
        cc = self.control
        self._begin_command()
        groups = self._arm_groups(joints)
        if cc.goto_sequential:
            results = [self._goto_groups([g], tgt[np.isin(joints, g)], joints=g) for g in groups]
            steps = sum(r.steps for r in results)
            err = float(sum(r.error for r in results))
            reasons = [r.reason for r in results]
            reason = "max_steps" if "max_steps" in reasons else "stalled" if "stalled" in reasons else "converged"
            return GotoResult(steps, err, reason)
        return self._goto_groups(groups, tgt, joints=joints)

    def _goto_groups(self, groups: list[np.ndarray], tgt: np.ndarray, joints: np.ndarray) -> GotoResult:
        """Run the P-control toward ``tgt`` until the original's settling rule ends the move."""
        cc = self.control
        world = self.world
        others = self._others(joints)
        world.set_motor_speeds(np.zeros(len(others)), others)
        # joints are sorted and each group is a contiguous run of them
        starts = np.searchsorted(joints, [g[0] for g in groups]).tolist()
        tl = tgt.tolist()
        settled = SettlingRule(world.joint_angles, groups, [tl[a:a + len(g)] for a, g in zip(starts, groups)], cc)
        n = self._position_control(joints, tgt, cc.goto_max_steps, settled)
        final = np.abs(self.joint_angles()[joints] - tgt).sum()
        reasons = settled.reasons
        reason = "max_steps" if "max_steps" in reasons else "stalled" if "stalled" in reasons else "converged"
        return GotoResult(n, float(final), reason)

    def _position_control(self, joints: np.ndarray, tgt: np.ndarray, n_steps: int,
                          settled: Callable[[int], bool] | None = None) -> int:
        """Servo ``joints`` toward ``tgt`` for up to ``n_steps`` steps (until ``settled(t)``), then brake."""
        world = self.world
        world.engage_servos(joints, tgt)
        try:
            n = self._run(n_steps, settled)
        finally:
            world.release_servos()
        world.stop()
        return n

    def track(self, targets: npt.ArrayLike, n_steps: int, arm: str | int | None = None) -> int:
        """Proportional position control toward ``targets`` for exactly ``n_steps`` steps (no settling test).

        The building block of online behaviours (reflexes) that change their
        targets every few steps. Returns the number of steps taken.
        """
        owner = "BimanualTorso.track"
        joints = self._joints_for(arm, owner)
        tgt = check_array(targets, "targets", shape=(len(joints),), owner=owner)
        n = check_int(n_steps, "n_steps", low=0, high=10**7, owner=owner)
        tgt = np.clip(tgt, self.world.joint_mins[joints], self.world.joint_maxs[joints])
        self._begin_command()
        if not n:
            self.world.stop()
            return 0
        return self._position_control(joints, tgt, n)

    def servo_loop(self, policy: Callable[[Glance], npt.ArrayLike], period: int, max_frames: int,
                   stop: Callable[[int, Glance], bool] | None = None) -> tuple[int, Glance]:
        """Closed-loop position control of every joint: new targets from what the robot sees every ``period`` steps.

        Each frame, ``policy(glance)`` gives the joint targets (one per joint,
        clipped to the limits) for the next ``period`` steps of proportional
        position control; then :meth:`glance` is read and ``stop(frames,
        glance)``, when given, ends the loop by returning True. The world moves
        exactly as under the loop ::

            glance = robot.glance()
            for frames in range(1, max_frames + 1):
                robot.track(policy(glance), period)
                glance = robot.glance()
                if stop is not None and stop(frames, glance):
                    break

        step for step, but as one command (its :attr:`events` and
        :attr:`last_trajectory` cover every frame) and without engaging the
        servos anew at every frame. This is the grasp reflex's loop.
        ``policy`` and ``stop`` read the glance; they must not command or
        restore the robot (that releases the servos: the next frame raises
        ``RuntimeError``).

        Returns ``(frames, glance)``: the frames run and the last glance. With
        ``max_frames=0`` nothing runs. Bad targets from the first frame raise
        before anything has changed; from a later frame, after the frames
        before it ran (the servos are then released and the joints braked).
        """
        owner = "BimanualTorso.servo_loop"
        if not callable(policy):
            raise TypeError("The 'policy' parameter of %s must be callable (glance -> joint targets). Got %r "
                            "instead." % (owner, policy))
        if stop is not None and not callable(stop):
            raise TypeError("The 'stop' parameter of %s must be callable (frames, glance -> bool) or None. Got %r "
                            "instead." % (owner, stop))
        period = check_int(period, "period", low=1, high=10**7, owner=owner)
        max_frames = check_int(max_frames, "max_frames", low=0, high=10**7 // period, owner=owner)
        world = self.world
        joints = np.arange(self.n_joints)
        glance = self.glance()
        if not max_frames:
            return 0, glance

        def targets(glance: Glance) -> np.ndarray:
            tgt = check_array(policy(glance), "policy(glance)", shape=(self.n_joints,), owner=owner)
            return np.clip(tgt, world.joint_mins, world.joint_maxs)

        tgt = targets(glance)
        self._begin_command()
        world.engage_servos(joints, tgt)
        frames = 0
        try:
            while True:
                self._run(period)
                frames += 1
                glance = self.glance()
                if (stop is not None and stop(frames, glance)) or frames == max_frames:
                    break
                world.retarget_servos(joints, targets(glance))
        finally:
            world.release_servos()
            world.stop()
        return frames, glance

    def delta(self, dm: npt.ArrayLike, arm: str | int | None = None) -> None:
        """Delta motor command: joint speeds ``gain * dm`` for ``hold`` steps, then braked.

        Parameters
        ----------
        dm : array-like
            One value per commanded joint, clipped to [-dm_limit, dm_limit].
        arm : {None, 'both', 'left', 'right'} or int

        Use :meth:`observe` afterwards for the sensing (its ``events`` are
        this command's).
        """
        owner = "BimanualTorso.delta"
        joints = self._joints_for(arm, owner)
        d = check_array(dm, "dm", shape=(len(joints),), owner=owner)
        cc = self.control
        d = np.minimum(np.maximum(d, -cc.dm_limit), cc.dm_limit)  # np.clip, without its Python wrapper
        world = self.world
        speeds = cc.delta_speed_gain * d
        others = self._others(joints)
        hold = cc.delta_hold_steps
        self._begin_command()
        if len(others):
            world.set_motor_speeds(np.zeros(len(others)), others)
        if hold:
            world.set_motor_speeds(speeds, joints)
        # open loop: speeds for `hold` steps, then braked; no controller call on every step
        self._run(cc.delta_total_steps, at={hold: world.stop})
        if hold >= cc.delta_total_steps:  # (otherwise the schedule braked already)
            world.stop()

    def rest(self, exact: bool = True) -> GotoResult | None:
        """Go to the rest posture: teleported (``exact=True``) or driven with :meth:`goto`."""
        if exact:
            self._sync()
            self.world.set_joint_angles(self.world.rest_angles())
            self._begin_command()
            self.reset_sensing()
            return None
        return self.goto(self.world.rest_angles())

    def set_joint_angles(self, angles: npt.ArrayLike) -> None:
        """Teleport the arms to ``angles`` (clipped to the limits), at rest; sensing restarts.

        Nothing checks that the new posture is free: arms teleported into each
        other, the object or a wall are pushed apart by the contact solver at the
        next step, as violently as they overlap (``world.max_penetration()``
        tells), and arms teleported across each other are then driven through
        one another by their motors.
        """
        self._sync()
        self.world.set_joint_angles(angles)
        self._begin_command()
        self.reset_sensing()

    def forward_kinematics(self, angles: npt.ArrayLike) -> np.ndarray:
        """Arm SIP positions (n_arm_sips, 2) for joint ``angles``, computed analytically (no physics).

        Same order as the SIPs (per arm: end-effector, ..., first link end).
        """
        q = check_array(angles, "angles", shape=(self.n_joints,), owner="BimanualTorso.forward_kinematics")
        out = []
        for arm, sl in zip(self.world.arms, self.world.arm_slices):
            phi = np.cumsum(q[sl])
            lengths = np.asarray(arm.lengths)
            ends = np.asarray(arm.base) + np.cumsum(lengths[:, None] * np.stack([-np.sin(phi), np.cos(phi)], 1), 0)
            out.extend(ends[::-1])
        return np.array(out)

    def end_effectors(self) -> np.ndarray:
        """(n_arms, 2) end-effector positions (s0, s3)."""
        pos = self.sensor.sip_positions(self.world.body_poses())
        return np.array([pos[sl.start] for sl in self.arm_sip_slices])


