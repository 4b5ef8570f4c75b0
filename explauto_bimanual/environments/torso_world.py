"""The paper's world: a fixed torso with arms of revolute joints, pushing one object."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pymunk

from explauto_bimanual._validation import check_array, check_real

from .contacts import ContactBlock
from .specs import CAT_ARM, CAT_STATIC, GROUP_TORSO, ArmSpec, ObjectSpec, human_arm
from .world import PhysicsWorld, box_shape, set_pose

__all__ = ["TorsoWorld"]


def servo_error_bias(gain: float, h: float) -> float:
    """Chipmunk ``error_bias`` making a constraint's correction speed ``gain * error`` for steps of ``h``.

    Chipmunk corrects an error ``e`` at the speed ``(1 - error_bias**h) e / h``;
    ``error_bias = (1 - gain h)**(1 / h)`` makes that ``gain * e`` (full
    correction in one step when ``gain h >= 1``).
    """
    return max(0.0, 1.0 - gain * h) ** (1.0 / h)


class TorsoWorld(PhysicsWorld):
    """A fixed torso with arms of revolute joints, pushing one object.

    Parameters
    ----------
    arms : sequence of ArmSpec, optional
        Default: the paper's two "human" arms (``human_arm('left')``,
        ``human_arm('right')``). Joints are numbered arm by arm (left m0..m2,
        right m3..m5).
    obj : {'box', 'circle', 'triangle', 'none'} or ObjectSpec or None
        The object; ``None``/'none' for an empty table.
    object_pose : (x, y, angle)
        Initial pose of the object (default (0, 1.3, 0)).
    link_damping : (float, float)
        Linear damping of the first link and of the other links (70, 500).
    motor_max_force : float
        Maximum motor torque (1000).
    self_collisions : bool
        Non-adjacent links and the two arms collide (True, the paper's setting).
    torso : bool
        Whether the torso's two boxes are in the world (True).
    initial_angles : array-like, optional
        Initial joint angles (default: :meth:`rest_angles`).
    **kwargs
        ``dt``, ``n_substeps``, ``iterations``, ``gravity``, ``friction``, ``friction_mixing``,
        ``object_damping``, ``angular_damping``, ``walls``, ``body_io``...:
        see :class:`~.world.PhysicsWorld`.

    Every joint has a torque-limited motor (speed control,
    :meth:`set_motor_speeds`), a rotary limit and a pivot, solved in that
    order (Box2D's for a revolute joint: the limit has the last word over the
    motor in every solver iteration, so a motor squeezing an object against
    the torso cannot drive its joint past its limit). A position servo can
    take the motor's place (:meth:`engage_servos`): the original's P-control
    run by Chipmunk inside each step.
    """

    def __init__(self, arms: Sequence[ArmSpec] | None = None, *, obj: ObjectSpec | str | None = None,
                 object_pose: npt.ArrayLike = (0.0, 1.3, 0.0), link_damping: npt.ArrayLike = (70.0, 500.0),
                 motor_max_force: float = 1000.0, self_collisions: bool = True, torso: bool = True,
                 initial_angles: npt.ArrayLike | None = None, **kwargs: Any) -> None:
        if arms is None:
            arms = (human_arm("left"), human_arm("right"))
        arms = tuple(arms)
        if not arms or not all(isinstance(a, ArmSpec) for a in arms):
            raise TypeError("The 'arms' parameter of TorsoWorld must be a non-empty sequence of ArmSpec. "
                            "Got %r instead." % (arms,))
        self.arms = arms
        ld = check_array(link_damping, "link_damping", shape=(2,), owner="TorsoWorld")
        if np.any(ld < 0):
            raise ValueError("The 'link_damping' parameter of TorsoWorld must be non-negative. Got %r instead."
                             % (tuple(ld),))
        self.link_damping = tuple(float(v) for v in ld)
        self.motor_max_force = check_real(motor_max_force, "motor_max_force", low=0.0, low_inclusive=False,
                                          owner="TorsoWorld")
        self.self_collisions = bool(self_collisions)
        self.torso = bool(torso)
        self.joint_mins = np.array([v for a in arms for v in a.joint_mins])
        self.joint_maxs = np.array([v for a in arms for v in a.joint_maxs])
        self.n_joints = len(self.joint_mins)
        self.arm_slices = []
        start = 0
        for a in arms:
            self.arm_slices.append(slice(start, start + a.n_joints))
            start += a.n_joints
        self.p_gains = np.array([g for a in arms for g in a.p_gains])
        parents: list[int] = []
        for sl in self.arm_slices:
            parents.extend([-1] + list(range(sl.start, sl.stop - 1)))
        self._parents = np.array(parents)
        self._parent_index = np.maximum(self._parents, 0)
        self._has_parent = self._parents >= 0
        if initial_angles is None:
            initial_angles = self.rest_angles()
        self._initial_angles = self._check_angles(initial_angles, "initial_angles", "TorsoWorld")
        super().__init__(obj=obj, object_pose=object_pose, **kwargs)

    def rest_angles(self) -> np.ndarray:
        """The original's ``restPosition()``: shoulders spread outward (joint 0 at +-0.4 pi), others 0.

        The first arm spreads to its joint-0 maximum, the others to their minimum.
        Joints whose limits exclude 0 get the nearest limit.
        """
        out = []
        for k, a in enumerate(self.arms):
            for i in range(a.n_joints):
                if i == 0:
                    out.append(a.joint_maxs[0] if k == 0 else a.joint_mins[0])
                else:
                    out.append(min(max(0.0, a.joint_mins[i]), a.joint_maxs[i]))
        return np.array(out)

    def _check_angles(self, angles: npt.ArrayLike, name: str, owner: str) -> np.ndarray:
        arr = check_array(angles, name, shape=(self.n_joints,), owner=owner)
        return np.clip(arr, self.joint_mins, self.joint_maxs)

    def _build_actuators(self, space: pymunk.Space) -> None:
        static = space.static_body
        torso_filter = pymunk.ShapeFilter(group=GROUP_TORSO, categories=CAT_STATIC)
        if self.torso:
            for dx in (-0.2, 0.2):
                shape = box_shape(static, (0.2, 0.4 / 1.8), (dx, 0.0))
                shape.friction = self.shape_friction
                shape.filter = torso_filter
                self._add_shape(shape, "torso")
        self._links: list[pymunk.Body] = []
        self._servos: list[pymunk.GearJoint] = []
        self._joint_constraints: list[tuple[pymunk.Constraint, ...]] = []  # per joint: motor, limit, pivot
        self._engaged: tuple[pymunk.Space, frozenset[int]] | None = None
        self._release_pending = False
        h = self.substep_dt
        angles = self._initial_angles
        for k, arm in enumerate(self.arms):
            base = arm.base
            shape = box_shape(static, (0.1, 0.1), base)
            shape.filter = torso_filter
            shape.friction = self.shape_friction
            self._add_shape(shape, "torso")
            prev, prev_len = static, 0.0
            phi = 0.0
            joint = np.array(base, dtype=float)
            side = "left" if k == 0 else ("right" if k == 1 else "arm%d" % k)
            for i, length in enumerate(arm.lengths):
                damping = self.link_damping[0] if i == 0 else self.link_damping[1]
                body = self._new_body("%s_link%d" % (side, i), damping, self.angular_damping)
                phi += float(angles[self.arm_slices[k]][i])
                direction = np.array([-math.sin(phi), math.cos(phi)])
                set_pose(body, (*(joint + direction * length / 2), phi))
                w = length * arm.width_ratio
                shape = box_shape(body, (w / 2, length / 2))
                shape.density = 1.0
                shape.friction = self.shape_friction
                if i == 0 or not self.self_collisions:
                    shape.filter = pymunk.ShapeFilter(group=GROUP_TORSO, categories=CAT_ARM)
                else:
                    shape.filter = pymunk.ShapeFilter(categories=CAT_ARM)
                self._add_shape(shape, "arm", body)
                anchor_prev = (base[0], base[1]) if prev is static else (0.0, prev_len / 2)
                pivot = pymunk.PivotJoint(prev, body, anchor_prev, (0.0, -length / 2))
                limit = pymunk.RotaryLimitJoint(prev, body, arm.joint_mins[i], arm.joint_maxs[i])
                motor = pymunk.SimpleMotor(prev, body, 0.0)
                motor.max_force = self.motor_max_force
                # Correct joint and limit errors as firmly as overlaps (see collision_bias).
                pivot.error_bias = limit.error_bias = space.collision_bias
                # The position servo that replaces the motor during position control (engage_servos):
                # Chipmunk corrects its error (relative angle - phase) at the speed gain * error with at most
                # the motor's torque, i.e. the original's P-control, motorSpeed = -K (angle - target).
                servo = pymunk.GearJoint(prev, body, 0.0, 1.0)
                servo.max_force = self.motor_max_force
                servo.error_bias = servo_error_bias(float(self.p_gains[len(self._servos)]), h)
                for c in (motor, limit, pivot, servo):
                    c.collide_bodies = False
                # Chipmunk solves constraints in the order they were added: motor, limit, pivot.
                space.add(motor, limit, pivot)
                self._joint_constraints.append((motor, limit, pivot))
                self._motors.append(motor)
                self._servos.append(servo)
                self._links.append(body)
                joint = joint + direction * length
                prev, prev_len = body, length

    # ------------------------------------------------------------------ joints
    def joint_angles(self) -> np.ndarray:
        """Relative joint angles (n_joints,), left arm first."""
        a = self._io.angles()[: self.n_joints]
        return a - np.where(self._has_parent, a[self._parent_index], 0.0)

    def joint_speeds(self) -> np.ndarray:
        """Relative joint angular velocities (n_joints,), left arm first."""
        w = self._io.angular_velocities()[: self.n_joints]
        return w - np.where(self._has_parent, w[self._parent_index], 0.0)

    def set_motor_speeds(self, speeds: npt.ArrayLike, joints: Sequence[int] | np.ndarray | None = None) -> None:
        """Set the joints' motor speeds (rad/s, Box2D sign: positive = counter-clockwise).

        ``speeds`` has one value per joint of ``joints`` (every joint by default).
        """
        values = np.asarray(speeds, dtype=float).tolist()
        motors = self._motors if joints is None else [self._motors[int(j)] for j in np.asarray(joints).ravel()]
        for motor, s in zip(motors, values):
            motor.rate = -s  # Chipmunk's rate has the opposite sign

    def motor_speeds(self) -> np.ndarray:
        return self._motor_rates()

    def stop(self) -> None:
        """Brake every joint (motor speed 0)."""
        for motor in self._motors:
            motor.rate = 0.0

    # ------------------------------------------------------------------ position servos
    def engage_servos(self, joints: npt.ArrayLike, targets: npt.ArrayLike) -> None:
        """Hand ``joints`` to native position servos toward ``targets`` (relative angles, radians).

        Each servo is the original's proportional position control, motor
        speed ``-K_i (angle_i - target_i)`` with the motor's torque limit,
        evaluated by Chipmunk inside every step (a gear joint whose error bias
        gives the correction speed ``K_i * error``), from the angle after the
        step's position update: the angle Box2D's motor saw in the original
        (Chipmunk integrates positions at the start of a step, Box2D at the
        end). It takes the motor's place in the joint's solving order (before
        the limit and the pivot). Call :meth:`release_servos` to put the
        motors back. Targets are not clipped here (see
        :meth:`~.robots.BimanualTorso.goto`).
        """
        owner = "TorsoWorld.engage_servos"
        js = [int(j) for j in np.asarray(joints).ravel()]
        if not js or len(set(js)) != len(js) or min(js) < 0 or max(js) >= self.n_joints:
            raise ValueError("The 'joints' parameter of %s must be distinct joint indices in [0, %d). Got %r instead."
                             % (owner, self.n_joints, joints))
        tgt = check_array(targets, "targets", shape=(len(js),), owner=owner)
        self.release_servos()
        for j, a in zip(js, tgt.tolist()):
            self._servos[j].phase = a
        self._set_engaged(frozenset(js))

    def retarget_servos(self, joints: npt.ArrayLike, targets: npt.ArrayLike) -> None:
        """New ``targets`` for the engaged servos of ``joints`` (the joints :meth:`engage_servos` engaged, in any
        order, with their targets in that order); nothing else changes: the servos keep driving their joints,
        with their solver state."""
        owner = "TorsoWorld.retarget_servos"
        engaged = self.servos_engaged
        if not engaged:
            raise RuntimeError("%s needs engaged servos; call engage_servos first (a command or a restore since "
                               "releases them)" % owner)
        js = [int(j) for j in np.asarray(joints).ravel()]
        if len(js) != len(engaged) or sorted(js) != list(engaged):
            raise ValueError("The 'joints' parameter of %s must be the engaged joints %s (in any order). Got %r "
                             "instead." % (owner, engaged, joints))
        tgt = check_array(targets, "targets", shape=(len(js),), owner=owner)
        for j, a in zip(js, tgt.tolist()):
            self._servos[j].phase = a

    def release_servos(self) -> None:
        """Put the motors back in place of any engaged servos (no-op when none is engaged).

        The constraints are swapped back just before the next step (or not at
        all when :meth:`engage_servos` engages the same joints first): a loop
        of short position-controlled moves, as the grasp reflex runs, then
        swaps no constraints between its moves. Nothing can step in between,
        so the world steps exactly as if they had been swapped at once.
        """
        self._release_pending = bool(self._in_space())

    @property
    def servos_engaged(self) -> tuple[int, ...]:
        """Joints whose servo is engaged (an empty tuple when the motors drive every joint)."""
        return () if self._release_pending else self._in_space()

    def _in_space(self) -> tuple[int, ...]:
        """Joints whose servo is in the space now (a release may be pending)."""
        if self._engaged is None or self._engaged[0] is not self._pymunk_space:
            return ()  # (none, or engaged in a space rebuilt since)
        return tuple(sorted(self._engaged[1]))

    def run(self, n_steps: int, before_step: Callable[[int], bool | None] | None = None,
            stop: Callable[[int], bool | None] | None = None,
            at: Mapping[int, Callable[[], Any]] | None = None) -> tuple[np.ndarray, np.ndarray, ContactBlock]:
        if self._release_pending:
            self._set_engaged(frozenset())
        return super().run(n_steps, before_step, stop, at)

    def _set_engaged(self, new: frozenset[int]) -> None:
        """Make the servos of ``new`` (and the motors of the other joints) drive their joints.

        Chipmunk solves constraints in the order they were added and removing
        one moves the last into its place; so every joint from the first one
        that changes on has its constraints removed from the end backwards
        (each removal then takes the last) and re-added in the solving order.
        Removing and adding resets no constraint's state.
        """
        old = frozenset(self._in_space())
        changed = old ^ new
        if changed:
            first = min(changed)
            space = self._pymunk_space

            def joint(j: int, engaged: frozenset[int]) -> tuple[pymunk.Constraint, ...]:
                motor, limit, pivot = self._joint_constraints[j]
                return (self._servos[j] if j in engaged else motor, limit, pivot)

            suffix = range(first, self.n_joints)
            space.remove(*reversed([c for j in suffix for c in joint(j, old)]))
            space.add(*[c for j in suffix for c in joint(j, new)])
        self._engaged = (self._pymunk_space, new) if new else None
        self._release_pending = False

    # ------------------------------------------------------------------ teleports and geometry
    def set_joint_angles(self, angles: npt.ArrayLike) -> None:
        """Teleport the arms to ``angles`` (clipped to the limits) at rest (zero velocity)."""
        angles = self._check_angles(angles, "angles", "TorsoWorld.set_joint_angles")
        j = 0
        for arm in self.arms:
            joint = np.array(arm.base, dtype=float)
            phi = 0.0
            for length in arm.lengths:
                body = self._links[j]
                phi += float(angles[j])
                direction = np.array([-math.sin(phi), math.cos(phi)])
                set_pose(body, (*(joint + direction * length / 2), phi))
                body.velocity = (0.0, 0.0)
                body.angular_velocity = 0.0
                joint = joint + direction * length
                j += 1
        self.stop()
        self._teleported(self._links)

    def link_ends(self, poses: np.ndarray | None = None) -> np.ndarray:
        """World positions (n_joints, 2) of each link's distal end for given body poses (default: current)."""
        poses = self.body_poses() if poses is None else poses
        lengths = np.array([v for a in self.arms for v in a.lengths])
        p = poses[: self.n_joints]
        return p[:, :2] + (lengths / 2)[:, None] * np.stack([-np.sin(p[:, 2]), np.cos(p[:, 2])], axis=1)
