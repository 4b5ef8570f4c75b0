"""Robots: a physics world + the SIP sensor + the original's motor controllers.

:class:`BimanualTorso` is what the Explauto environments, the learning
algorithms and the analyses drive. It owns a :class:`~.physics.TorsoWorld`
and a :class:`~.sensing.SIPSensor`, updated once per physics step (the
original updated its sensors twice per frame in one loop and not at all in
another; see ``docs/fidelity.md``).

Motor commands (defaults from the original code):

* :meth:`BimanualTorso.goto` -- absolute: proportional position control,
  ``speed_i = -K_i (angle_i - target_i)`` with ``K = (7, 14, 14)``, until the
  summed absolute error of an arm is below 0.05 rad, or its joints have moved
  less than 0.01 (summed displacement norm) over the last 15 steps, or 500
  steps have passed;
* :meth:`BimanualTorso.delta` -- delta: joint speeds ``12 * dm``,
  ``dm`` in [-1, 1]^n, for 10 steps, then braked (speed 0) for 15 steps (25 in all);
* :meth:`BimanualTorso.rest` -- the rest posture (shoulders spread outward).

Both accept one arm or both. Targets outside the joint limits and ``dm``
outside [-1, 1] are clipped; NaN, infinities, wrong lengths and non-numeric
values raise ``ValueError``/``TypeError`` and leave the robot unchanged.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from explauto_bimanual._validation import check_array, check_choice, check_int, check_real

from .physics import (
    BODIES,
    LINK_LENGTH_RANGE,
    OBJECTS,
    ArmSpec,
    ContactBlock,
    PusherWorld,
    TorsoWorld,
    WorldState,
    human_arm,
)
from .sensing import SensorConfig, SIPSensor, SIPSpec, Trajectory

__all__ = ["ArmSpec", "BimanualTorso", "ControlConfig", "GotoResult", "MobilePusher", "RobotState"]


def _settling_test(angles, group_pairs, group_targets, cc, reasons):
    """``settled(t)``: the original's go-to stopping rule, run before each step ``t``; True ends the move.

    Per group (arm) of commanded joints, as ``errorMinWorldLoop``: the group
    is done once the sum of its ``|angle - target|`` is <= ``goto_tolerance``
    ('converged') or the sum of its last ``goto_stall_steps`` per-step joint
    displacement norms is <= ``goto_stall_tolerance`` ('stalled'; the
    history is seeded with ones); the move ends when every group is done.
    ``reasons`` (one entry per group) receives each group's reason.

    Joint ``j``'s angle is ``a[c] - a[p]`` for ``(c, p)`` in ``group_pairs``
    (``a[c]`` when ``p == -1``) with ``a = angles()``. The function is
    straight-line Python generated for these joints (as ``namedtuple`` and
    ``dataclasses`` generate theirs; only integer indices enter the source):
    it runs before every step of every absolute move, and loops and list
    comprehensions cost 2-3x more there. Sums run left to right; the window
    sum is kept incrementally and recomputed exactly (``math.fsum``) when it
    comes within 1e-9 of the threshold.
    """
    key = tuple(tuple(pairs) for pairs in group_pairs)
    factory = _SETTLING_FACTORIES.get(key)
    if factory is None:
        factory = _SETTLING_FACTORIES[key] = _settling_factory(key)
    window = cc.goto_stall_steps
    # the running window sums drift by far less than 1e-9; a sum this close to the threshold is redone exactly
    return factory(angles, math.sqrt, math.fsum, [[1.0] * window for _ in group_pairs],
                   [float(window)] * len(group_pairs), reasons, window, cc.goto_tolerance,
                   cc.goto_stall_tolerance, cc.goto_stall_tolerance + 1e-9,
                   *[float(v) for targets in group_targets for v in targets])


_SETTLING_FACTORIES = {}  # compiled settling tests by joint structure (compiling costs ~0.3 ms)


def _settling_factory(group_pairs):
    """Compile the factory of :func:`_settling_test` for one joint structure (see there)."""
    nonlocals, body, target_names = [], [], []
    for g, pairs in enumerate(group_pairs):
        n = len(pairs)
        qs = ["q%d_%d" % (g, i) for i in range(n)]
        ps = ["p%d_%d" % (g, i) for i in range(n)]
        ts = ["t%d_%d" % (g, i) for i in range(n)]
        target_names += ts
        nonlocals += ["act%d" % g] + ps
        terms = ["a[%d]" % c if p < 0 else "a[%d] - a[%d]" % (c, p) for c, p in pairs]
        body += ["    if act%d:" % g]
        body += ["        %s = %s" % (q, e) for q, e in zip(qs, terms)]
        body += ["        if t:"]
        body += ["            d%d = %s - %s" % (i, q, p) for i, (q, p) in enumerate(zip(qs, ps))]
        body += ["            mv = sqrt(%s)" % " + ".join("d%d * d%d" % (i, i) for i in range(n)),
                 "            h = hist[%d]" % g,
                 "            s = sums[%d] = sums[%d] + mv - h[k]" % (g, g),
                 "            h[k] = mv",
                 "            if %s <= tol:" % " + ".join("abs(%s - %s)" % (q, tn) for q, tn in zip(qs, ts)),
                 "                reasons[%d] = 'converged'" % g,
                 "                act%d = False" % g,
                 "                left -= 1",
                 "            elif s <= near:",
                 "                s = sums[%d] = fsum(h)" % g,
                 "                if s <= stall_tol:",
                 "                    reasons[%d] = 'stalled'" % g,
                 "                    act%d = False" % g,
                 "                    left -= 1"]
        body += ["        %s = %s" % (p, q) for p, q in zip(ps, qs)]
    src = "\n".join(
        ["def factory(angles, sqrt, fsum, hist, sums, reasons, window, tol, stall_tol, near, %s):"
         % ", ".join(target_names)]
        + ["    act%d = True" % g for g in range(len(group_pairs))]
        + ["    %s = 0.0" % p for p in nonlocals if p.startswith("p")]
        + ["    left = %d" % len(group_pairs),
           "    def settled(t):",
           "        nonlocal left, %s" % ", ".join(nonlocals),
           "        a = angles()",
           "        k = t % window"]
        + ["    " + line for line in body]
        + ["        return t > 0 and left == 0",
           "    return settled"])
    namespace = {}
    exec(compile(src, "<goto settling test>", "exec"), namespace)  # noqa: S102 - generated from ints only
    return namespace["factory"]


@dataclasses.dataclass(frozen=True)
class ControlConfig:
    """Motor-control constants (the original code's).

    ``position_control`` chooses how :meth:`BimanualTorso.goto` and
    :meth:`~BimanualTorso.track` run the original's P-control
    (motor speed ``-K_i (angle_i - target_i)``, torque-limited):

    * ``'servo'`` (default): Chipmunk evaluates it inside every step (a
      gear-joint servo per joint, see :meth:`TorsoWorld.engage_servos`), from
      the angle after the step's position update, as Box2D's motor saw it;
      Python only runs the settling test;
    * ``'python'``: Python sets the motor speeds before each step from the
      angles it read after the previous one (one velocity update older);
      what this package did before the servos; absolute moves take about
      twice as long.
    """

    goto_tolerance: float = 0.05
    goto_stall_steps: int = 15
    goto_stall_tolerance: float = 0.01
    goto_max_steps: int = 500
    goto_sequential: bool = False
    position_control: str = "servo"
    delta_speed_gain: float = 12.0
    delta_hold_steps: int = 10
    delta_total_steps: int = 25
    dm_limit: float = 1.0

    def __post_init__(self):
        o = "ControlConfig"
        check_real(self.goto_tolerance, "goto_tolerance", low=0.0, owner=o)
        check_int(self.goto_stall_steps, "goto_stall_steps", low=1, high=100000, owner=o)
        check_real(self.goto_stall_tolerance, "goto_stall_tolerance", low=0.0, owner=o)
        check_int(self.goto_max_steps, "goto_max_steps", low=1, high=10**7, owner=o)
        check_choice(self.position_control, "position_control", ("servo", "python"), owner=o)
        check_real(self.delta_speed_gain, "delta_speed_gain", low=0.0, owner=o)
        check_int(self.delta_hold_steps, "delta_hold_steps", low=0, high=10**6, owner=o)
        check_int(self.delta_total_steps, "delta_total_steps", low=1, high=10**6, owner=o)
        if self.delta_hold_steps > self.delta_total_steps:
            raise ValueError("ControlConfig needs delta_hold_steps <= delta_total_steps. Got %d and %d instead."
                             % (self.delta_hold_steps, self.delta_total_steps))
        check_real(self.dm_limit, "dm_limit", low=0.0, low_inclusive=False, owner=o)


@dataclasses.dataclass(frozen=True)
class GotoResult:
    """Outcome of :meth:`BimanualTorso.goto`."""

    steps: int
    error: float  # summed |angle - target| over the commanded joints at the end
    reason: str  # 'converged', 'stalled' or 'max_steps' (the worst arm)


@dataclasses.dataclass
class RobotState:
    """A robot snapshot: world state + sensor state."""

    world: WorldState
    sensor: dict

    def copy(self):
        return RobotState(self.world.copy(), {k: np.array(v, copy=True) for k, v in self.sensor.items()})

    def to_arrays(self, prefix=""):
        out = self.world.to_arrays(prefix + "world.")
        for k, v in self.sensor.items():
            out[prefix + "sensor." + k] = np.asarray(v)
        return out

    @classmethod
    def from_arrays(cls, arrays, prefix=""):
        sensor = {k[len(prefix) + 7:]: np.array(v) for k, v in arrays.items() if k.startswith(prefix + "sensor.")}
        return cls(WorldState.from_arrays(arrays, prefix + "world."), sensor)

    def equals(self, other):
        return self.world.equals(other.world) and self.sensor.keys() == other.sensor.keys() and all(
            np.array_equal(self.sensor[k], other.sensor[k], equal_nan=True) for k in self.sensor)


class _Robot:
    """Shared machinery: the per-step loop, lazy sensing, snapshots, event listeners.

    Sensing is lazy: the world loop only records body poses and contacts;
    the SIP signals and events are computed, in order and in large vectorised
    blocks, when something reads them (:meth:`observe`, :attr:`events`,
    :attr:`last_trajectory`, :meth:`snapshot`...), when an event listener is
    registered, or when ``max_pending_steps`` steps are waiting. Results do not
    depend on when that happens.
    """

    world: TorsoWorld | PusherWorld
    sensor: SIPSensor
    max_pending_steps = 2000

    def _init_robot(self):
        self._pending = []
        self._pending_steps = 0
        self._command_start = self.world.steps + 1
        self._command_parts = []
        self._listeners = []

    def _run(self, n_steps, before_step=None, stop=None, at=None):
        """Run the world loop (see :meth:`PhysicsWorld.run`); returns the number of steps taken."""
        steps, poses, contacts = self.world.run(n_steps, before_step, stop, at)
        if len(steps):
            self._pending.append((steps, poses, contacts))
            self._pending_steps += len(steps)
            if self._pending_steps >= self.max_pending_steps or self._listeners:
                self._sync()
        return len(steps)

    def _sync(self):
        """Process every pending block through the sensor."""
        if not self._pending:
            return
        blocks = self._pending
        self._pending = []
        self._pending_steps = 0
        if len(blocks) == 1:
            steps, poses, contacts = blocks[0]
        else:
            steps = np.concatenate([b[0] for b in blocks])
            poses = np.concatenate([b[1] for b in blocks])
            contacts = ContactBlock.concatenate([b[2] for b in blocks])
        traj = self.sensor.process(steps, poses, contacts)
        start = self._command_start
        if traj.steps[-1] >= start:
            k = int(np.searchsorted(traj.steps, start))
            self._command_parts.append(_slice_trajectory(traj, k))
        for listener in self._listeners:
            listener(traj)

    def _begin_command(self):
        self._command_start = self.world.steps + 1
        self._command_parts = []

    def add_listener(self, listener):
        """Call ``listener(trajectory)`` with every sensed block, in order (e.g. event-based learners).

        While a listener is registered sensing is processed after every command.
        """
        if not callable(listener):
            raise TypeError("The 'listener' parameter of add_listener must be callable. Got %r instead." % (listener,))
        self._sync()
        self._listeners.append(listener)

    def remove_listener(self, listener):
        self._sync()
        self._listeners.remove(listener)

    @property
    def last_trajectory(self):
        """Per-step sensing of the last command (a :class:`~.sensing.Trajectory`, or None)."""
        self._sync()
        return Trajectory.concatenate(self._command_parts)

    def observe(self):
        """Current :class:`~.sensing.Observation`; its ``events`` are those of the last command."""
        self._sync()
        obs = self.sensor.observation()
        return dataclasses.replace(obs, events=self.events)

    @property
    def events(self):
        """Events of the last command (a tuple of :class:`~.sensing.Event`)."""
        self._sync()
        return tuple(e for part in self._command_parts for e in part.events)

    def sip_positions(self):
        """Current SIP positions (n_sips, 2), computed from the world directly (no sensing needed)."""
        return self.sensor.sip_positions(self.world.body_poses())

    def idle(self, n_steps):
        """Let the world run ``n_steps`` with the current motor settings."""
        n = check_int(n_steps, "n_steps", low=0, high=10**7, owner="%s.idle" % type(self).__name__)
        self._begin_command()
        if n:
            self._run(n)
        return n

    def snapshot(self):
        """A :class:`RobotState` of world + sensor; see :meth:`PhysicsWorld.snapshot`."""
        self._sync()
        return RobotState(self.world.snapshot(), self.sensor.get_state())

    def restore(self, state):
        """Return to a :class:`RobotState` from :meth:`snapshot` (pending sensing is processed first)."""
        if not isinstance(state, RobotState):
            raise TypeError("The 'state' parameter of %s.restore must be a RobotState. Got %r instead."
                            % (type(self).__name__, state))
        self._sync()
        self.world.restore(state.world)
        self.sensor.set_state(state.sensor)
        self._begin_command()

    def reset_sensing(self):
        """Reset the sensor (velocity history, haptics, event detectors), as when the original moved the object."""
        self._sync()
        self.sensor.reset()
        positions = self.sensor.sip_positions(self.world.body_poses())
        self.sensor.positions = positions
        self.sensor._history[:] = positions[None]
        self.sensor.object_pose = self.world.object_pose()

    def set_object_pose(self, pose):
        """Teleport the object; haptics and velocity history restart (as the original's ``setObjPos``)."""
        self._sync()
        self.world.set_object_pose(pose)
        self.reset_sensing()

    def object_pose(self):
        return self.world.object_pose()

    def __getstate__(self):
        self._sync()
        state = self.__dict__.copy()
        state["_listeners"] = []
        return state


def _slice_trajectory(traj, k):
    if k == 0:
        return traj
    first = traj.steps[k] if k < len(traj.steps) else np.inf
    events = traj.events
    events = events.since(first) if hasattr(events, "since") else tuple(e for e in events if e.step >= first)
    return Trajectory(traj.steps[k:], traj.body_poses[k:], traj.positions[k:], traj.velocities[k:],
                      traj.haptics[k:], events)


class BimanualTorso(_Robot):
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
        Passed to :class:`~.physics.TorsoWorld` (``dt``, ``n_substeps``,
        ``iterations``, ``gravity``, ``friction``, ``link_damping``,
        ``object_damping``, ``angular_damping``, ``motor_max_force``,
        ``self_collisions``, ``walls``, ``torso``).

    SIPs: per arm, its end-effector, then the distal end of each link from the
    hand to the shoulder (s0 left end-effector, s1 left wrist, s2 left elbow,
    s3..s5 the same for the right arm), then s6 the object centre and s7 its
    marker (box/triangle corner, circle lateral point).
    """

    def __init__(self, body="human", *, obj=None, object_pose=(0.0, 1.3, 0.0), arms=None, sensor_config=None,
                 control_config=None, initial_angles=None, **world_kwargs):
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
        names = []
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
            oi = w.object_index
            spec = w.object_spec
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
        self._others_cache = {}
        self._init_robot()
        self.reset_sensing()

    # ------------------------------------------------------------------ helpers
    @property
    def n_joints(self):
        return self.world.n_joints

    @property
    def joint_mins(self):
        return self.world.joint_mins.copy()

    @property
    def joint_maxs(self):
        return self.world.joint_maxs.copy()

    def joint_angles(self):
        """Relative joint angles (left m0..m2, right m3..m5)."""
        return self.world.joint_angles()

    def _joints_for(self, arm, owner):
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

    def _others(self, joints):
        key = tuple(joints.tolist())
        cache = self._others_cache
        if key not in cache:
            cache[key] = np.setdiff1d(np.arange(self.n_joints), joints)
        return cache[key]

    def _arm_groups(self, joints):
        groups = []
        for sl in self.world.arm_slices:
            g = [j for j in joints if sl.start <= j < sl.stop]
            if g:
                groups.append(np.array(g))
        return groups

    def rest_angles(self):
        return self.world.rest_angles()

    # ------------------------------------------------------------------ commands
    def goto(self, targets, arm=None):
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

    def _goto_groups(self, groups, tgt, joints):
        """Run the P-control toward ``tgt`` until the original's settling rule ends the move.

        With ``position_control='servo'`` Chipmunk servos run the control and
        Python only the settling test before each step; with ``'python'`` the
        motor speeds are also set from Python before each step.
        """
        cc = self.control
        world = self.world
        others = self._others(joints)
        world.set_motor_speeds(np.zeros(len(others)), others)
        angles, pairs = world.joint_angle_terms()
        reasons = ["max_steps"] * len(groups)
        # joints are sorted and each group is a contiguous run of them
        starts = np.searchsorted(joints, [g[0] for g in groups]).tolist()
        tl = tgt.tolist()
        settled = _settling_test(angles, [[pairs[int(j)] for j in g] for g in groups],
                                 [tl[a:a + len(g)] for a, g in zip(starts, groups)], cc, reasons)
        if cc.position_control == "servo":
            world.engage_servos(joints, tgt)
            try:
                n = self._run(cc.goto_max_steps, settled)
            finally:
                world.release_servos()
        else:
            neg_gains = -world.p_gains[joints]
            set_speeds = world.motor_setter(joints)
            all_joints = len(joints) == world.n_joints  # joints are sorted and distinct: then no selection
            joint_angles = world.joint_angles

            def control(t):
                if settled(t):
                    return True
                a = joint_angles()
                set_speeds(neg_gains * ((a if all_joints else a[joints]) - tgt))
                return False

            n = self._run(cc.goto_max_steps, control)
        world.stop()
        final = np.abs(self.joint_angles()[joints] - tgt).sum()
        reason = "max_steps" if "max_steps" in reasons else "stalled" if "stalled" in reasons else "converged"
        return GotoResult(n, float(final), reason)

    def track(self, targets, n_steps, arm=None):
        """Proportional position control toward ``targets`` for exactly ``n_steps`` steps (no settling test).

        The building block of online behaviours (reflexes) that change their
        targets every few steps. Returns the number of steps taken.
        """
        owner = "BimanualTorso.track"
        joints = self._joints_for(arm, owner)
        tgt = check_array(targets, "targets", shape=(len(joints),), owner=owner)
        n = check_int(n_steps, "n_steps", low=0, high=10**7, owner=owner)
        tgt = np.clip(tgt, self.world.joint_mins[joints], self.world.joint_maxs[joints])
        world = self.world
        self._begin_command()
        if not n:
            world.stop()
            return 0
        if self.control.position_control == "servo":
            world.engage_servos(joints, tgt)
            try:
                steps = self._run(n)
            finally:
                world.release_servos()
        else:
            neg_gains = -world.p_gains[joints]
            set_speeds = world.motor_setter(joints)

            def control(t):
                set_speeds(neg_gains * (world.joint_angles()[joints] - tgt))
                return False

            steps = self._run(n, control)
        world.stop()
        return steps

    def delta(self, dm, arm=None):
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

    def rest(self, exact=True):
        """Go to the rest posture: teleported (``exact=True``) or driven with :meth:`goto`."""
        if exact:
            self._sync()
            self.world.set_joint_angles(self.world.rest_angles())
            self._begin_command()
            self.reset_sensing()
            return None
        return self.goto(self.world.rest_angles())

    def set_joint_angles(self, angles):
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

    def forward_kinematics(self, angles):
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

    def end_effectors(self):
        """(n_arms, 2) end-effector positions (s0, s3)."""
        pos = self.sensor.sip_positions(self.world.body_poses())
        return np.array([pos[sl.start] for sl in self.arm_sip_slices])


class MobilePusher(_Robot):
    """An e-puck-like disc that pushes the object from any direction (paper's Fig. 2, Fig. 6 right).

    SIPs: p0 the pusher centre, then (with an object) its centre and marker,
    with the same velocity/haptic/event definitions as the torso.

    Commands: :meth:`goto` (absolute: drive to a position with a proportional
    velocity controller, settle within ``tolerance``), :meth:`delta` (velocity
    ``speed_gain * dm`` for ``hold`` steps, braked for the rest of ``total``).
    """

    def __init__(self, *, obj="box", object_pose=(0.0, 1.3, 0.0), radius=0.2, start=(0.0, 0.3), max_force=1000.0,
                 speed_gain=5.0, position_gain=10.0, max_speed=3.0, hold_steps=10, total_steps=25,
                 goto_tolerance=0.01, goto_max_steps=1000, sensor_config=None, **world_kwargs):
        o = "MobilePusher"
        self.speed_gain = check_real(speed_gain, "speed_gain", low=0.0, owner=o)
        self.position_gain = check_real(position_gain, "position_gain", low=0.0, low_inclusive=False, owner=o)
        self.max_speed = check_real(max_speed, "max_speed", low=0.0, low_inclusive=False, owner=o)
        self.hold_steps = check_int(hold_steps, "hold_steps", low=0, high=10**6, owner=o)
        self.total_steps = check_int(total_steps, "total_steps", low=1, high=10**6, owner=o)
        if self.hold_steps > self.total_steps:
            raise ValueError("MobilePusher needs hold_steps <= total_steps. Got %d and %d instead."
                             % (self.hold_steps, self.total_steps))
        self.goto_tolerance = check_real(goto_tolerance, "goto_tolerance", low=0.0, owner=o)
        self.goto_max_steps = check_int(goto_max_steps, "goto_max_steps", low=1, high=10**7, owner=o)
        if isinstance(obj, str) and obj != "none":
            check_choice(obj, "obj", OBJECTS + ("none",), owner=o)
        self.world = PusherWorld(obj=obj, object_pose=object_pose, radius=radius, start=start, max_force=max_force,
                                 **world_kwargs)
        w = self.world
        sips = [SIPSpec("pusher", w.pusher_index, (0.0, 0.0), True, "pusher")]
        if w.has_object:
            oi = w.object_index
            sips.append(SIPSpec("object_centre", oi, (0.0, 0.0), True, "object"))
            sips.append(SIPSpec("object_marker", oi, w.object_spec.marker, w.object_spec.marker_rotates, "object"))
        self.sip_names = tuple(s.name for s in sips)
        self.sip_labels = ("p0",) + tuple("s%d" % i for i in range(1, len(sips)))
        self.object_sips = tuple(range(1, len(sips)))
        cfg = sensor_config if sensor_config is not None else SensorConfig()
        self.sensor = SIPSensor(sips, cfg, object_body=w.object_index if w.has_object else None)
        self._init_robot()
        self.reset_sensing()

    def position(self):
        return self.world.pusher_position()

    def set_position(self, position):
        """Teleport the pusher (at rest); sensing restarts."""
        self._sync()
        self.world.set_pusher_position(position)
        self._begin_command()
        self.reset_sensing()

    def delta(self, dm):
        """Move at velocity ``speed_gain * dm`` (dm in [-1, 1]^2) for ``hold_steps``, then brake."""
        d = check_array(dm, "dm", shape=(2,), owner="MobilePusher.delta")
        d = np.clip(d, -1.0, 1.0)
        self._begin_command()
        self.world.set_velocity(self.speed_gain * d)
        if self.hold_steps:
            self._run(self.hold_steps)
        self.world.stop()
        if self.total_steps > self.hold_steps:
            self._run(self.total_steps - self.hold_steps)

    def push(self, velocity, n_steps):
        """Drive at ``velocity`` (units/s) for ``n_steps`` steps, then brake (no extra steps)."""
        v = check_array(velocity, "velocity", shape=(2,), owner="MobilePusher.push")
        n = check_int(n_steps, "n_steps", low=1, high=10**7, owner="MobilePusher.push")
        self._begin_command()
        self.world.set_velocity(v)
        self._run(n)
        self.world.stop()

    def goto(self, target):
        """Drive to ``target`` (x, y) with a proportional velocity controller; returns a GotoResult."""
        tgt = check_array(target, "target", shape=(2,), owner="MobilePusher.goto")
        world = self.world
        self._begin_command()

        def before(t):
            err = tgt - world.pusher_position()
            v = self.position_gain * err
            speed = np.linalg.norm(v)
            if speed > self.max_speed:
                v *= self.max_speed / speed
            world.set_velocity(v)

        def stop(t):
            return np.linalg.norm(tgt - world.pusher_position()) <= self.goto_tolerance

        n = self._run(self.goto_max_steps, before, stop)
        world.stop()
        err = float(np.linalg.norm(tgt - world.pusher_position()))
        return GotoResult(n, err, "converged" if err <= self.goto_tolerance else "max_steps")

