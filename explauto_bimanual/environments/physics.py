"""Pure physics: the pymunk worlds (torso with two arms, mobile pusher), no sensing, no drawing.

Everything is top-down on a table: gravity is (almost) zero and every dynamic
body is heavily damped, as in the authors' pyBox2D world. Defaults are the
original code's constants (see ``docs/fidelity.md`` and
``shared/reference/original-implementation-facts.md`` §1-§2):

========================  ==============================================
time step                 1/500 s, ``n_substeps`` pymunk steps per step
solver iterations         40
gravity                   (0, -0.001)
friction, elasticity      0.3, 0
linear damping            70 (objects, first links), 500 (other links)
angular damping           50 (every body)
motor torque              1000
arena                     x in [-3, 3], y in [-0.8, 4.8] (four walls)
========================  ==============================================

Damping follows Box2D 2.3, ``v <- v / (1 + h c)`` per step, per body, for the
linear and angular velocity separately. pymunk only has a global damping, so
before every step each body gets the force ``m v (d - 1) / h`` and torque
``I w (d_a - 1) / h`` (d = 1 / (1 + h c)), written for all bodies at once
through pymunk's batch API (a plain loop when unavailable). pymunk integrates
them with the velocities, before solving the joints and contacts, so the
solved velocities stay consistent with the constraints, exactly as with
Box2D's damping. (Scaling velocities after the step instead would integrate
positions with velocities that violate the joints: the arms come apart.)

Each world owns its own ``pymunk.Space`` (no globals). :meth:`PhysicsWorld.snapshot`
returns a :class:`WorldState` (plain arrays, savable to npz) and
:meth:`PhysicsWorld.restore` rebuilds the space from one. ``snapshot()``
rebuilds the live space from the state it returns, too, so the world after a
snapshot and the world after any later ``restore`` of it are bit-identical:
pymunk's solver caches (contact persistence, warm starting) are not part of
the state and are cleared in both.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import math
import operator
import weakref
from typing import Any

import numpy as np
import pymunk

from explauto_bimanual._validation import check_array, check_choice, check_int, check_real

try:  # pymunk >= 7.4: fast batched get/set of body state
    import pymunk.batch as _batch

    _HAVE_BATCH = hasattr(_batch, "get_body_layout") and hasattr(_batch, "set_space_bodies")
except ImportError:  # pragma: no cover - depends on the installed pymunk
    _batch = None
    _HAVE_BATCH = False

try:  # direct access to Chipmunk, bypassing pymunk's Python property layer
    from pymunk._chipmunk import lib as _cp_lib

    def _set_motor_rate(handle, rate):
        _cp_lib.cpSimpleMotorSetRate(handle, rate)

    _raw_set_motor_rate = _cp_lib.cpSimpleMotorSetRate
    _cp_remove = (_cp_lib.cpSpaceRemoveConstraint, _cp_lib.cpSpaceRemoveShape, _cp_lib.cpSpaceRemoveBody)
    _cp_constraint_ops = (_cp_lib.cpSpaceAddConstraint, _cp_lib.cpSpaceRemoveConstraint, _cp_lib.cpConstraintGetSpace,
                          _cp_lib.cpGearJointSetPhase)

    def _motor_handle(motor):
        return motor._constraint

    def _space_step_fn(space):
        step = _cp_lib.cpSpaceStep

        def fast_step(h):
            # the C pointer is read from the Space at each call: holding it would keep the C space alive
            # past its Python Space and bodies (see _detach_space)
            step(space._space, h)

        return fast_step
except (ImportError, AttributeError):  # pragma: no cover - other pymunk builds

    def _set_motor_rate(handle, rate):
        handle.rate = rate

    _raw_set_motor_rate = _set_motor_rate
    _cp_remove = None
    _cp_constraint_ops = None

    def _motor_handle(motor):
        return motor

    def _space_step_fn(space):
        return space.step


__all__ = [
    "ArmSpec",
    "BODIES",
    "ContactBlock",
    "OBJECTS",
    "ObjectSpec",
    "PhysicsWorld",
    "PusherWorld",
    "TorsoWorld",
    "WALLS",
    "WorldState",
]

PI = math.pi

#: The four arena walls: (centre, half-extents), torso at the origin.
WALLS = (
    ((0.0, -1.0), (3.0, 0.2)),
    ((0.0, 5.0), (3.0, 0.2)),
    ((-3.2, 2.0), (0.2, 2.8)),
    ((3.2, 2.0), (0.2, 2.8)),
)
#: Inner free arena (x_min, x_max, y_min, y_max).
ARENA = (-3.0, 3.0, -0.8, 4.8)

#: Bounds of the physical parameters a user may set: beyond them Chipmunk's solver diverges or asserts
#: (the original's values are well inside: links 0.5-0.7, gravity 0.001, pusher radius 0.2).
LINK_LENGTH_RANGE = (0.05, 3.0)
MAX_GRAVITY = 100.0
MAX_PUSHER_RADIUS = 1.0
OBJECT_SIZE_RANGE = (0.05, 2.0)

#: Collision group shared by the torso, the arm bases and the first links (Box2D group -1).
_GROUP_TORSO = 1

# Category bits, used by sensing/drawing to tell shapes apart.
CAT_STATIC = 0b0001
CAT_ARM = 0b0010
CAT_OBJECT = 0b0100
CAT_PUSHER = 0b1000


@dataclasses.dataclass(frozen=True)
class ArmSpec:
    """Geometry, limits and gains of one planar arm of revolute joints.

    Links are stacked along +y from ``base`` at zero angles; joint ``i``'s angle
    is relative to link ``i-1`` (the static base for ``i = 0``), positive
    counter-clockwise.
    """

    base: tuple[float, float]
    lengths: tuple[float, ...]
    joint_mins: tuple[float, ...]
    joint_maxs: tuple[float, ...]
    width_ratio: float = 0.2
    gains: tuple[float, ...] | None = None

    def __post_init__(self):
        n = len(self.lengths)
        if n < 1:
            raise ValueError("The 'lengths' parameter of ArmSpec must have at least one link. Got %r instead."
                             % (self.lengths,))
        for name in ("joint_mins", "joint_maxs"):
            if len(getattr(self, name)) != n:
                raise ValueError("The %r parameter of ArmSpec must have one entry per link (%d). Got %r instead."
                                 % (name, n, getattr(self, name)))
        for length in self.lengths:
            check_real(length, "lengths", low=LINK_LENGTH_RANGE[0], high=LINK_LENGTH_RANGE[1], owner="ArmSpec")
        check_real(self.width_ratio, "width_ratio", low=0.0, low_inclusive=False, high=1.0, owner="ArmSpec")
        if any(lo >= hi for lo, hi in zip(self.joint_mins, self.joint_maxs)):
            raise ValueError("ArmSpec joint limits must satisfy joint_mins < joint_maxs. Got %r and %r instead."
                             % (self.joint_mins, self.joint_maxs))
        if self.gains is not None and len(self.gains) != n:
            raise ValueError("The 'gains' parameter of ArmSpec must have one entry per link (%d). Got %r instead."
                             % (n, self.gains))

    @property
    def n_joints(self):
        return len(self.lengths)

    @property
    def p_gains(self):
        """Proportional position gains: the original's 14 / max(1, 2 - i) (7, 14, 14, ...)."""
        if self.gains is not None:
            return tuple(float(g) for g in self.gains)
        return tuple(14.0 / max(1, 2 - i) for i in range(self.n_joints))

    @property
    def reach(self):
        return float(sum(self.lengths))

    def with_lengths(self, lengths):
        """The same arm with other link lengths (e.g. a longer forearm)."""
        return dataclasses.replace(self, lengths=tuple(float(v) for v in lengths))


def human_lengths(n_links=3, first=1 / 1.5, shrink=1.1):
    """The original's "human" links: 1/1.5, then each 1.1 times shorter."""
    return tuple(first / shrink**i for i in range(n_links))


HUMAN_LENGTHS = human_lengths()


def lateralised_limits(side, n_links=3):
    """The original's lateralised joint limits (radians) for ``side`` 'left' or 'right'."""
    mins, maxs = [], []
    for i in range(n_links):
        if i == 0:
            lo, hi = -0.4 * PI, 0.4 * PI
        elif i < n_links - 1:
            lo, hi = (-0.87 * PI, 0.0) if side == "left" else (0.0, 0.87 * PI)
        else:
            lo, hi = (-0.87 * PI, 0.2 * PI) if side == "left" else (-0.2 * PI, 0.87 * PI)
        mins.append(lo)
        maxs.append(hi)
    return tuple(mins), tuple(maxs)


def human_arm(side, lengths=HUMAN_LENGTHS, torso_x=0.0, torso_y=0.0):
    """The paper's arm on ``side`` ('left' or 'right') of a torso at (torso_x, torso_y)."""
    check_choice(side, "side", ("left", "right"), owner="human_arm")
    lo, hi = lateralised_limits(side, len(lengths))
    base = (torso_x - 0.4, torso_y) if side == "left" else (torso_x + 0.4, torso_y)
    return ArmSpec(base=base, lengths=tuple(float(v) for v in lengths), joint_mins=lo, joint_maxs=hi)


def _long_forearm_lengths():
    lengths = list(HUMAN_LENGTHS)
    lengths[1] *= 1.5
    return tuple(lengths)


#: Named bodies: name -> link lengths of both arms.
BODIES = {
    "human": HUMAN_LENGTHS,
    "long_forearm": _long_forearm_lengths(),
}


@dataclasses.dataclass(frozen=True)
class ObjectSpec:
    """A pushable object.

    ``kind`` is 'box' (``size`` = side), 'circle' (``size`` = radius) or
    'triangle' (``size`` = base = height, isosceles, apex up). The body origin
    is the centre of mass (the centroid, for the triangle a third of the height
    above the base): Chipmunk turns a body about its centre of gravity, and
    only a body whose centre of gravity is its origin reads back exactly the
    pose it was given. ``marker`` is the second object SIP (s7): a corner for
    box and triangle (the bottom-left one), rotating with the object; for the
    circle a lateral point at (-radius, 0) in *world* axes (it does not
    rotate, as in the original's "laterals" mode), unless ``marker_rotates``
    is set.
    """

    kind: str
    size: float
    marker: tuple[float, float]
    marker_rotates: bool = True
    density: float = 1.0

    def __post_init__(self):
        check_choice(self.kind, "kind", OBJECTS, owner="ObjectSpec")
        check_real(self.size, "size", low=OBJECT_SIZE_RANGE[0], high=OBJECT_SIZE_RANGE[1], owner="ObjectSpec")
        check_real(self.density, "density", low=0.0, low_inclusive=False, high=1e3, owner="ObjectSpec")
        marker = check_array(self.marker, "marker", shape=(2,), owner="ObjectSpec")
        if np.abs(marker).max() > 2 * self.size:
            raise ValueError("The 'marker' parameter of ObjectSpec must lie on the object (within %g of its centre). "
                             "Got %r instead." % (2 * self.size, self.marker))

    def vertices(self):
        """Polygon vertices in body coordinates (None for the circle)."""
        if self.kind == "box":
            h = self.size / 2
            return [(-h, -h), (h, -h), (h, h), (-h, h)]
        if self.kind == "triangle":
            h, third = self.size / 2, self.size / 3  # the centroid lies a third of the height above the base
            return [(-h, -third), (0.0, 2 * third), (h, -third)]
        return None


def make_object(kind, size=None, marker_rotates=None):
    """The original objects: box side 0.70, circle radius 0.45, triangle base/height 0.9."""
    check_choice(kind, "object", tuple(OBJECTS), owner="make_object")
    if size is None:
        size = {"box": 0.70, "circle": 0.45, "triangle": 0.9}[kind]
    size = check_real(size, "object_size", low=OBJECT_SIZE_RANGE[0], high=OBJECT_SIZE_RANGE[1], owner="make_object")
    if kind == "box":
        return ObjectSpec("box", size, (-size / 2, -size / 2), True if marker_rotates is None else marker_rotates)
    if kind == "triangle":
        return ObjectSpec("triangle", size, (-size / 2, -size / 3),
                          True if marker_rotates is None else marker_rotates)
    return ObjectSpec("circle", size, (-size, 0.0), False if marker_rotates is None else marker_rotates)


OBJECTS = ("box", "circle", "triangle")


@dataclasses.dataclass
class WorldState:
    """The dynamic state of a world: enough to rebuild it exactly.

    Arrays are indexed by dynamic body (see ``PhysicsWorld.body_names``).
    """

    poses: np.ndarray  # (n_bodies, 3) x, y, angle
    velocities: np.ndarray  # (n_bodies, 3) vx, vy, angular velocity
    motor_rates: np.ndarray  # (n_motors,)
    steps: int
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)

    def copy(self):
        return WorldState(self.poses.copy(), self.velocities.copy(), self.motor_rates.copy(), int(self.steps),
                          {k: np.array(v, copy=True) for k, v in self.extra.items()})

    def to_arrays(self, prefix="world."):
        out = {prefix + "poses": self.poses, prefix + "velocities": self.velocities,
               prefix + "motor_rates": self.motor_rates, prefix + "steps": np.array(self.steps)}
        for k, v in self.extra.items():
            out[prefix + "extra." + k] = np.asarray(v)
        return out

    @classmethod
    def from_arrays(cls, arrays, prefix="world."):
        extra = {k[len(prefix) + 6:]: np.array(v) for k, v in arrays.items() if k.startswith(prefix + "extra.")}
        state = [np.array(arrays[prefix + k], dtype=float) for k in ("poses", "velocities", "motor_rates")]
        steps = np.asarray(arrays[prefix + "steps"])
        # (saved states come from files: refuse what pymunk would take silently or assert on)
        if not all(np.isfinite(a).all() for a in state) or steps.shape != () or steps.dtype.kind not in "iu" \
                or steps < 0:
            raise ValueError("WorldState.from_arrays: poses, velocities and motor rates must be finite and steps a "
                             "non-negative int. Got steps %r." % (steps,))
        return cls(*state, int(steps), extra)

    def equals(self, other):
        """Bit-for-bit equality."""
        return (np.array_equal(self.poses, other.poses) and np.array_equal(self.velocities, other.velocities)
                and np.array_equal(self.motor_rates, other.motor_rates) and self.steps == other.steps
                and self.extra.keys() == other.extra.keys()
                and all(np.array_equal(self.extra[k], other.extra[k]) for k in self.extra))


class PhysicsWorld:
    """Base class: a pymunk space with walls, an optional object and damping.

    Subclasses add their actuators in :meth:`_build_actuators` and describe
    them through ``body_names``, ``motors`` and ``damping``.
    """

    def __init__(self, *, obj=None, object_pose=(0.0, 1.3, 0.0), dt=1 / 500, n_substeps=1, iterations=40,
                 gravity=(0.0, -0.001), friction=0.3, object_damping=70.0, angular_damping=50.0, walls=True,
                 collision_slop=0.005, contact_correction=0.2, batch_io=True):
        owner = type(self).__name__
        self._prefer_batch = bool(batch_io)
        self.collision_slop = check_real(collision_slop, "collision_slop", low=0.0, owner=owner)
        self.contact_correction = check_real(contact_correction, "contact_correction", low=0.0, high=1.0,
                                             low_inclusive=False, high_inclusive=False, owner=owner)
        self.dt = check_real(dt, "dt", low=0.0, low_inclusive=False, high=0.1, owner=owner)
        self.n_substeps = check_int(n_substeps, "n_substeps", low=1, high=1000, owner=owner)
        self.iterations = check_int(iterations, "iterations", low=1, high=10000, owner=owner)
        self.gravity = tuple(float(v) for v in check_array(gravity, "gravity", shape=(2,), owner=owner))
        if np.hypot(*self.gravity) > MAX_GRAVITY:
            raise ValueError("The 'gravity' parameter of %s must have a norm of at most %g (the original's is "
                             "0.001). Got %r instead." % (owner, MAX_GRAVITY, self.gravity))
        self.friction = check_real(friction, "friction", low=0.0, owner=owner)
        self.object_damping = check_real(object_damping, "object_damping", low=0.0, owner=owner)
        self.angular_damping = check_real(angular_damping, "angular_damping", low=0.0, owner=owner)
        self.walls = bool(walls)
        if obj is None or isinstance(obj, ObjectSpec):
            self.object_spec = obj
        elif isinstance(obj, str):
            self.object_spec = None if obj == "none" else make_object(obj)
        else:
            raise TypeError("The 'obj' parameter of %s must be None, 'none', one of %s or an ObjectSpec. "
                            "Got %r instead." % (owner, list(OBJECTS), obj))
        self._initial_object_pose = tuple(check_array(object_pose, "object_pose", shape=(3,), owner=owner))
        if self.walls and self.object_spec is not None:
            _check_in_arena(self._initial_object_pose, "object_pose", owner)
        self.body_names = []
        self._steps = 0
        self._build(None)

    # ------------------------------------------------------------------ build
    @property
    def has_object(self):
        return self.object_spec is not None

    @property
    def substep_dt(self):
        return self.dt / self.n_substeps

    def _new_body(self, name, linear_damping, angular_damping, body_type=pymunk.Body.DYNAMIC):
        body = pymunk.Body(body_type=body_type)
        self._bodies.append(body)
        if self._building_names:
            self.body_names.append(name)
        h = self.substep_dt
        if body_type == pymunk.Body.DYNAMIC:
            self._lin_factor.append(1.0 / (1.0 + h * linear_damping))
            self._ang_factor.append(1.0 / (1.0 + h * angular_damping))
        else:
            self._lin_factor.append(1.0)
            self._ang_factor.append(1.0)
        return body

    def _build(self, state):
        old = self.__dict__.get("_finalizer")
        if old is not None:
            old()  # the previous space, detached now, in this thread (see _detach_space)
        space = pymunk.Space()
        try:
            self._build_space(space, state)
        except BaseException:
            # interrupted (Ctrl-C) or refused half-way: detach the partial space now; the world stays
            # unusable until the next restore, which rebuilds it whole (restore checks the state against
            # the world's fixed body and motor counts, not the partial lists)
            _detach_space(space, tuple(self.__dict__.get("_servos", ())))
            self._finalizer = None
            raise

    def _build_space(self, space, state):
        space.iterations = self.iterations
        space.gravity = self.gravity
        space.damping = 1.0
        space.collision_slop = self.collision_slop
        # Fraction of an overlap left after one second: Chipmunk's default
        # (0.9^60) corrects ~1% per 2 ms step, far softer than Box2D's 0.2 per
        # step; the arms' 1000-torque motors then push links through each other.
        space.collision_bias = (1.0 - self.contact_correction) ** (1.0 / self.substep_dt)
        self._space = space
        self._building_names = not self.body_names
        self._bodies = []
        self._lin_factor = []
        self._ang_factor = []
        self._motors = []
        self._object_body = None
        self._object_shape = None
        static = space.static_body
        if self.walls:
            for centre, half in WALLS:
                shape = _box_shape(static, half, centre)
                shape.friction = self.friction
                shape.filter = pymunk.ShapeFilter(categories=CAT_STATIC)
                space.add(shape)
        self._build_actuators(space)
        self._motor_handles = [_motor_handle(m) for m in self._motors]
        self._fast_step = _space_step_fn(space)
        if self.object_spec is not None:
            body = self._new_body("object", self.object_damping, self.angular_damping)
            _set_pose(body, self._initial_object_pose)
            shape = _object_shape(body, self.object_spec)
            shape.density = self.object_spec.density
            shape.friction = self.friction
            shape.filter = pymunk.ShapeFilter(categories=CAT_OBJECT)
            space.add(body, shape)
            self._object_body = body
            self._object_shape = shape
        self._building_names = False
        self._lin_factor = np.array(self._lin_factor)
        self._ang_factor = np.array(self._ang_factor)
        self._setup_batch()
        if state is not None:
            self._apply_state(state)
        self._io.refresh()
        self._n_motors = len(self._motors)
        self._finalizer = weakref.finalize(self, _detach_space, space, tuple(self.__dict__.get("_servos", ())))
        self._finalizer.atexit = False

    def _build_actuators(self, space):  # pragma: no cover - abstract
        raise NotImplementedError

    def _setup_batch(self):
        """Set up body I/O: pymunk's batch API when available, plain attribute access otherwise."""
        io = None
        if _HAVE_BATCH and self._prefer_batch:
            try:
                io = _BatchIO(self._space, self._bodies, self._lin_factor, self._ang_factor, self._object_body,
                             self.substep_dt)
            except Exception:  # pragma: no cover - unexpected pymunk internals
                io = None
        if io is None:
            io = _PlainIO(self._space, self._bodies, self._lin_factor, self._ang_factor, self._object_body,
                          self.substep_dt)
        self._io = io

    # ------------------------------------------------------------------ state
    def _read_poses(self):
        return np.array([(b.position.x, b.position.y, b.angle) for b in self._bodies], dtype=float).reshape(-1, 3)

    def _read_velocities(self):
        return np.array([(b.velocity.x, b.velocity.y, b.angular_velocity) for b in self._bodies],
                        dtype=float).reshape(-1, 3)

    @property
    def steps(self):
        """Number of world steps taken since construction."""
        return self._steps

    @property
    def n_bodies(self):
        return len(self._bodies)

    def body_poses(self):
        """(n_bodies, 3) array of x, y, angle of every dynamic body (a copy)."""
        return self._last_poses.copy()

    def body_velocities(self):
        """(n_bodies, 3) array of vx, vy, angular velocity (a copy)."""
        return self._read_velocities()

    def snapshot(self):
        """Return the world's :class:`WorldState` (and canonicalise the live world to it)."""
        state = WorldState(self._read_poses(), self._read_velocities(),
                           np.array([-m.rate for m in self._motors], dtype=float), self._steps)
        state.extra.update(self._extra_state())
        self._build(state)
        return state.copy()

    def restore(self, state):
        """Rebuild the world from a :class:`WorldState` returned by :meth:`snapshot`."""
        if not isinstance(state, WorldState):
            raise TypeError("The 'state' parameter of %s.restore must be a WorldState. Got %r instead."
                            % (type(self).__name__, state))
        n, n_motors = len(self.body_names), self._n_motors
        if state.poses.shape != (n, 3) or state.velocities.shape != (n, 3) or \
                state.motor_rates.shape != (n_motors,):
            raise ValueError("The 'state' parameter of %s.restore has shapes poses %s, velocities %s, motor_rates %s; "
                             "this world needs (%d, 3), (%d, 3), (%d,)" % (
                                 type(self).__name__, state.poses.shape, state.velocities.shape,
                                 state.motor_rates.shape, n, n, n_motors))
        if not (np.all(np.isfinite(state.poses)) and np.all(np.isfinite(state.velocities))
                and np.all(np.isfinite(state.motor_rates))) or state.steps < 0:
            raise ValueError("The 'state' parameter of %s.restore must hold finite poses, velocities and motor rates "
                             "and a non-negative step count" % type(self).__name__)
        self._build(state.copy())

    def _apply_state(self, state):
        for body, pose, vel in zip(self._bodies, state.poses, state.velocities):
            _set_pose(body, pose)
            body.velocity = (float(vel[0]), float(vel[1]))
            body.angular_velocity = float(vel[2])
        for motor, rate in zip(self._motors, state.motor_rates):
            motor.rate = -float(rate)
        self._steps = int(state.steps)
        self._load_extra_state(state.extra)
        self._space.reindex_static()
        for body in self._bodies:
            self._space.reindex_shapes_for_body(body)

    def _extra_state(self):
        return {}

    def _load_extra_state(self, extra):
        pass

    # ------------------------------------------------------------------ object
    def object_pose(self):
        """(x, y, angle) of the object's body origin, or None without object."""
        if self._object_body is None:
            return None
        b = self._object_body
        return np.array([b.position.x, b.position.y, b.angle])

    def set_object_pose(self, pose):
        """Teleport the object to ``pose`` = (x, y, angle) and stop it."""
        if self._object_body is None:
            raise RuntimeError("this world has no object (obj=None)")
        owner = "%s.set_object_pose" % type(self).__name__
        x, y, a = check_array(pose, "pose", shape=(3,), owner=owner)
        if self.walls:
            _check_in_arena((x, y, a), "pose", owner)
        b = self._object_body
        _set_pose(b, (x, y, a))
        b.velocity = (0.0, 0.0)
        b.angular_velocity = 0.0
        self._space.reindex_shapes_for_body(b)
        self._io.refresh()

    @property
    def object_index(self):
        """Index of the object among the dynamic bodies (None without object)."""
        return None if self._object_body is None else self._bodies.index(self._object_body)

    # ------------------------------------------------------------------ step
    @property
    def _last_poses(self):
        return self._io.poses()

    def step(self, n=1):
        """Advance ``n`` world steps (each ``n_substeps`` pymunk steps, with damping)."""
        self.run(n)

    def run(self, n_steps, before_step=None, stop=None, at=None):
        """Step up to ``n_steps`` times, recording every step; the core loop of every command.

        ``before_step(t)`` runs before step ``t`` (controllers set motor speeds
        there) and ends the loop, without stepping, when it returns True;
        ``stop(t)``, run after step ``t``, ends it when it returns True;
        ``at`` maps step indices to callables run (without arguments) before
        those steps only: open-loop schedules without a call on every step.

        Returns
        -------
        steps : (T,) int array
            World step index after each step.
        poses : (T, n_bodies, 3) array
            x, y, angle of every dynamic body after each step.
        contacts : ContactBlock
            The object's contact points after each step (a sequence of T
            ``(k_t, 2)`` arrays, stored flat).
        """
        io = self._io
        space = self._space
        if space._bodies_to_check:
            # pymunk's Space.step validates newly added bodies before calling
            # cpSpaceStep; the loops below call cpSpaceStep directly (these
            # worlds have no callbacks and no deferred additions/removals), so
            # let pymunk run its checks once on a zero-length step.
            space.step(0.0)
        # (no force is left behind: Chipmunk clears forces and torques after integrating them)
        t = io.loop(n_steps, before_step, stop, self.n_substeps, self.substep_dt, self._fast_step, at)
        self._steps += t
        steps = np.arange(self._steps - t + 1, self._steps + 1, dtype=np.int64)
        poses, contacts = io.recorded(t)
        return steps, poses, contacts

    # ------------------------------------------------------------------ contacts
    def object_contacts(self):
        """World coordinates (k, 2) of the current contact points of the object.

        Contacts with any partner (arm links, walls, torso, pusher) count, as in
        the original's haptic signal (the midpoint of the two shapes' contact
        points). Empty without object or contact.
        """
        return self._io.contacts()

    def max_penetration(self, roles=("arm", "object", "pusher")):
        """Deepest current overlap (>= 0) between a shape of ``roles`` and any other colliding shape."""
        jointed = set()
        for c in self._space.constraints:
            if not c.collide_bodies:
                jointed.add((id(c.a), id(c.b)))
                jointed.add((id(c.b), id(c.a)))
        worst = 0.0
        for shape in self._space.shapes:
            if getattr(shape, "_eb_role", "wall") not in roles:
                continue
            for info in self._space.shape_query(shape):
                other = info.shape
                if (id(shape.body), id(other.body)) in jointed:
                    continue
                if other.filter.group and other.filter.group == shape.filter.group:
                    continue
                for p in info.contact_point_set.points:
                    worst = max(worst, -p.distance)
        return worst

    # ------------------------------------------------------------------ drawing
    def geometry(self):
        """Static description of every shape, for renderers (no pymunk types).

        Returns a list of dicts with ``body`` (index into the dynamic bodies, or
        -1 for static), ``kind`` ('poly' or 'circle'), ``vertices`` (body-local,
        for polygons) or ``radius``/``offset`` (circles) and ``role``
        ('wall', 'torso', 'arm', 'object', 'pusher').
        """
        out = []
        index = {id(b): i for i, b in enumerate(self._bodies)}
        for shape in self._space.shapes:
            body = shape.body
            i = index.get(id(body), -1)
            role = getattr(shape, "_eb_role", "wall")
            if isinstance(shape, pymunk.Circle):
                out.append(dict(body=i, kind="circle", radius=shape.radius, offset=tuple(shape.offset), role=role))
            else:
                out.append(dict(body=i, kind="poly", vertices=[tuple(v) for v in shape.get_vertices()], role=role))
        return out

    # ------------------------------------------------------------------ pickling
    def __getstate__(self):
        # Canonicalise the live world as snapshot() does, so that the original
        # and every unpickled copy continue bit-identically.
        snapshot = self.snapshot()
        state = {k: v for k, v in self.__dict__.items() if k not in self._RUNTIME}
        state["_snapshot"] = snapshot
        return state

    #: Attributes rebuilt from scratch by ``_build`` (pymunk objects, caches).
    _RUNTIME = frozenset(("_space", "_bodies", "_motors", "_motor_handles", "_fast_step", "_io", "_object_body",
                          "_object_shape", "_links", "_control", "_pusher", "_lin_factor", "_ang_factor",
                          "_building_names", "_finalizer", "_servos", "_constraint_list", "_motor_slots",
                          "_engaged"))

    def __setstate__(self, state):
        snapshot = state.pop("_snapshot")
        self.__dict__.update(state)
        self._build(snapshot)


def _check_in_arena(pose, name, owner):
    xmin, xmax, ymin, ymax = ARENA
    x, y = pose[0], pose[1]
    if not (xmin < x < xmax and ymin < y < ymax):
        raise ValueError("The %r parameter of %s must lie inside the arena x in (%g, %g), y in (%g, %g). Got %r "
                         "instead." % (name, owner, xmin, xmax, ymin, ymax, tuple(float(v) for v in pose)))


def _set_pose(body, pose):
    """Put ``body``'s origin at (x, y) with ``angle``.

    The angle goes first: Chipmunk turns a body about its centre of gravity,
    so setting it after the position would move the origin of a body whose
    centre of gravity is not its origin.
    """
    body.angle = float(pose[2])
    body.position = (float(pose[0]), float(pose[1]))


def _detach_space(space, servos=()):
    """Take every constraint, shape and body out of a pymunk ``space``, in that order.

    ``servos`` are constraints the world may have added to the space at the
    C level (engaged position servos, see :meth:`TorsoWorld.engage_servos`);
    those still attached are taken out first.

    A replaced or dropped world is cyclic garbage (pymunk's bodies and shapes
    reference each other), and the garbage collector frees its members in any
    order, in whatever thread triggers it (e.g. a Dask or tornado thread).
    Chipmunk objects still linked to each other are then freed while their
    partners may already be gone, which can abort the process (Chipmunk
    assertions). Detached first, each object's free touches only itself.
    """
    try:
        if servos:
            _detach_servos(space, servos)
        constraints, shapes, bodies = list(space.constraints), list(space.shapes), list(space.bodies)
        if _cp_remove is not None:
            # straight to Chipmunk (a tenth of the cost of Space.remove): the Python Space is discarded, so
            # its own bookkeeping does not matter; the C objects are unlinked from the space and each other
            cp = space._space
            get_space = _cp_constraint_ops[2]
            for c in constraints:
                if get_space(c._constraint) == cp:  # (a motor is out while its servo is engaged)
                    _cp_remove[0](cp, c._constraint)
            for sh in shapes:
                _cp_remove[1](cp, sh._shape)
            for b in bodies:
                _cp_remove[2](cp, b._body)
        else:  # pragma: no cover - other pymunk builds
            if constraints:
                space.remove(*constraints)
            if shapes:
                space.remove(*shapes)
            if bodies:
                space.remove(*bodies)
    except Exception:  # pragma: no cover - at interpreter shutdown pymunk may already be torn down
        pass


def _detach_servos(space, servos):
    """Remove the C-level-attached ``servos`` from ``space`` (no-op for those not attached)."""
    if _cp_constraint_ops is not None:
        _, remove, get_space, _ = _cp_constraint_ops
        cp = space._space
        for c in servos:
            if get_space(c._constraint) == cp:
                remove(cp, c._constraint)
    else:  # pragma: no cover - other pymunk builds
        attached = [c for c in servos if c in space.constraints]
        if attached:
            space.remove(*attached)


def _servo_error_bias(gain, h):
    """Chipmunk ``error_bias`` making a constraint's correction speed ``gain * error`` for steps of ``h``.

    Chipmunk corrects an error ``e`` at the speed ``(1 - error_bias**h) e / h``;
    ``error_bias = (1 - gain h)**(1 / h)`` makes that ``gain * e`` (full
    correction in one step when ``gain h >= 1``).
    """
    return max(0.0, 1.0 - gain * h) ** (1.0 / h)


def _box_shape(body, half, centre=(0.0, 0.0)):
    hx, hy = half
    cx, cy = centre
    return pymunk.Poly(body, [(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)])


def _object_shape(body, spec):
    if spec.kind == "circle":
        shape = pymunk.Circle(body, spec.size)
    else:
        shape = pymunk.Poly(body, spec.vertices())
    shape._eb_role = "object"
    return shape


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
    initial_angles : array-like, optional
        Initial joint angles (default: :meth:`rest_angles`).
    dt, n_substeps, iterations, gravity, friction, object_damping, angular_damping, walls
        See :class:`PhysicsWorld`.

    Every joint has a pivot, a rotary limit and a torque-limited motor (speed
    control, :meth:`set_motor_speeds`), plus a position servo that can take
    the motor's place (:meth:`engage_servos`): the original's P-control run by
    Chipmunk inside each step.
    """

    def __init__(self, arms=None, *, obj=None, object_pose=(0.0, 1.3, 0.0), link_damping=(70.0, 500.0),
                 motor_max_force=1000.0, self_collisions=True, torso=True, initial_angles=None, **kwargs):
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
        parents = []
        for sl in self.arm_slices:
            parents.extend([-1] + list(range(sl.start, sl.stop - 1)))
        self._parents = np.array(parents)
        self._parent_index = np.maximum(self._parents, 0)
        self._has_parent = self._parents >= 0
        if initial_angles is None:
            initial_angles = self.rest_angles()
        self._initial_angles = self._check_angles(initial_angles, "initial_angles", "TorsoWorld")
        super().__init__(obj=obj, object_pose=object_pose, **kwargs)

    def rest_angles(self):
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

    def _check_angles(self, angles, name, owner):
        arr = check_array(angles, name, shape=(self.n_joints,), owner=owner)
        return np.clip(arr, self.joint_mins, self.joint_maxs)

    def _build_actuators(self, space):
        static = space.static_body
        torso_filter = pymunk.ShapeFilter(group=_GROUP_TORSO, categories=CAT_STATIC)
        if self.torso:
            for dx in (-0.2, 0.2):
                shape = _box_shape(static, (0.2, 0.4 / 1.8), (dx, 0.0))
                shape.friction = self.friction
                shape.filter = torso_filter
                shape._eb_role = "torso"
                space.add(shape)
        self._links = []
        self._servos = []
        self._constraint_list = []  # in the order added: the order Chipmunk solves them in
        self._motor_slots = []  # position of each joint's motor in _constraint_list
        self._engaged = None
        h = self.substep_dt
        gains = self.p_gains
        angles = self._initial_angles
        for k, arm in enumerate(self.arms):
            base = arm.base
            shape = _box_shape(static, (0.1, 0.1), base)
            shape.filter = torso_filter
            shape.friction = self.friction
            shape._eb_role = "torso"
            space.add(shape)
            prev, prev_len = static, None
            phi = 0.0
            joint = np.array(base, dtype=float)
            for i, length in enumerate(arm.lengths):
                damping = self.link_damping[0] if i == 0 else self.link_damping[1]
                side = "left" if k == 0 else ("right" if k == 1 else "arm%d" % k)
                body = self._new_body("%s_link%d" % (side, i), damping, self.angular_damping)
                phi += float(angles[self.arm_slices[k]][i])
                direction = np.array([-math.sin(phi), math.cos(phi)])
                _set_pose(body, (*(joint + direction * length / 2), phi))
                w = length * arm.width_ratio
                shape = _box_shape(body, (w / 2, length / 2))
                shape.density = 1.0
                shape.friction = self.friction
                if i == 0 or not self.self_collisions:
                    shape.filter = pymunk.ShapeFilter(group=_GROUP_TORSO, categories=CAT_ARM)
                else:
                    shape.filter = pymunk.ShapeFilter(categories=CAT_ARM)
                shape._eb_role = "arm"
                space.add(body, shape)
                anchor_prev = tuple(base) if prev is static else (0.0, prev_len / 2)
                pivot = pymunk.PivotJoint(prev, body, anchor_prev, (0.0, -length / 2))
                limit = pymunk.RotaryLimitJoint(prev, body, arm.joint_mins[i], arm.joint_maxs[i])
                motor = pymunk.SimpleMotor(prev, body, 0.0)
                motor.max_force = self.motor_max_force
                for c in (pivot, limit, motor):
                    c.collide_bodies = False
                # Correct joint and limit errors as firmly as overlaps (see collision_bias).
                pivot.error_bias = limit.error_bias = space.collision_bias
                # Solved in Box2D's order for a revolute joint (motor, limit, point): the limit has the last
                # word over the motor in every iteration, so a motor (or a servo) squeezing an object against
                # the torso cannot drive its joint past the limit.
                space.add(motor, limit, pivot)
                self._motor_slots.append(len(self._constraint_list))
                self._constraint_list.extend((motor, limit, pivot))
                self._motors.append(motor)
                # The position servo that replaces the motor during position control (engage_servos):
                # Chipmunk corrects its error (relative angle - phase) at the speed gain * error with at most
                # the motor's torque, i.e. the original's P-control, motorSpeed = -K (angle - target), in C.
                servo = pymunk.GearJoint(prev, body, 0.0, 1.0)
                servo.max_force = self.motor_max_force
                servo.error_bias = _servo_error_bias(float(gains[len(self._servos)]), h)
                servo.collide_bodies = False
                self._servos.append(servo)
                self._links.append(body)
                joint = joint + direction * length
                prev, prev_len = body, length

    # ------------------------------------------------------------------ joints
    def joint_angles(self):
        """Relative joint angles (n_joints,), left arm first."""
        a = self._io.angles()[: self.n_joints]
        return a - np.where(self._has_parent, a[self._parent_index], 0.0)

    def joint_angle_reader(self):
        """A fast ``f()`` listing the current joint angles as Python floats; for control loops.

        The values of :meth:`joint_angles`. Valid until the space is rebuilt
        (:meth:`snapshot`, :meth:`restore`), also inside :meth:`run`.
        """
        angles, pairs = self.joint_angle_terms()

        def read():
            a = angles()
            a.append(0.0)  # index -1: the torso's angle
            return [a[c] - a[p] for c, p in pairs]

        return read

    def joint_angle_terms(self):
        """``(angles, pairs)`` for code that reads joint angles every step.

        ``angles()`` lists the current angle of every body row (also inside
        :meth:`run`) and joint ``j``'s angle is ``angles()[c] - angles()[p]``
        for ``(c, p) = pairs[j]``, or ``angles()[c]`` when ``p`` is -1 (a
        joint on the torso). Valid until the space is rebuilt.
        """
        angles, rows = self._io.angle_reader()
        child = [int(r) for r in rows[: self.n_joints]]
        pairs = [(c, child[p] if p >= 0 else -1) for c, p in zip(child, self._parents.tolist())]
        return angles, pairs

    def motor_setter(self, joints=None):
        """A fast ``f(speeds)`` setting the motor speeds of ``joints`` (all by default); for control loops.

        Same effect as :meth:`set_motor_speeds`, with the handles looked up once.
        """
        handles = list(self._motor_handles) if joints is None else [self._motor_handles[int(j)] for j in joints]
        set_rate = _raw_set_motor_rate

        def set_speeds(speeds):
            for h, v in zip(handles, speeds.tolist()):
                set_rate(h, -v)

        return set_speeds

    def engage_servos(self, joints, targets):
        """Hand ``joints`` to native position servos toward ``targets`` (relative angles, radians).

        Each servo is the original's proportional position control,
        motor speed ``-K_i (angle_i - target_i)`` with the motor's torque limit,
        evaluated by Chipmunk inside every step (a gear joint whose error bias
        gives the correction speed ``K_i * error``). It takes the place of the
        joint's motor in the solver's constraint order, so the world steps the
        same number of constraints. Stepping then needs no controller call.
        Call :meth:`release_servos` to put the motors back. Targets are not
        clipped here (see :meth:`BimanualTorso.goto`).
        """
        owner = "TorsoWorld.engage_servos"
        js = [int(j) for j in np.asarray(joints).ravel()]
        if not js or len(set(js)) != len(js) or min(js) < 0 or max(js) >= self.n_joints:
            raise ValueError("The 'joints' parameter of %s must be distinct joint indices in [0, %d). Got %r instead."
                             % (owner, self.n_joints, joints))
        tgt = check_array(targets, "targets", shape=(len(js),), owner=owner)
        self.release_servos()
        order = list(self._constraint_list)
        for j, a in zip(js, tgt.tolist()):
            order[self._motor_slots[j]] = self._servos[j]
            if _cp_constraint_ops is not None:
                _cp_constraint_ops[3](self._servos[j]._constraint, a)
            else:  # pragma: no cover - other pymunk builds
                self._servos[j].phase = a
        self._replace_constraints(self._constraint_list, order)
        self._engaged = (self._space, order)

    def release_servos(self):
        """Put the motors back in place of any engaged servos (no-op when none is engaged)."""
        engaged = self._engaged
        if engaged is None:
            return
        self._engaged = None
        space, order = engaged
        if space is self._space:
            self._replace_constraints(order, self._constraint_list)
        # else: the space was rebuilt meanwhile (the old one was detached with its servos)

    @property
    def servos_engaged(self):
        """Joints whose servo is engaged (an empty tuple when the motors drive every joint)."""
        if self._engaged is None or self._engaged[0] is not self._space:
            return ()
        order = self._engaged[1]
        return tuple(j for j, slot in enumerate(self._motor_slots) if order[slot] is self._servos[j])

    def _replace_constraints(self, old, new):
        """Swap the space's constraint sequence ``old`` for ``new``, keeping Chipmunk's solving order.

        Only the suffix from the first differing slot is touched. Chipmunk
        deletes a constraint by moving its array's last entry into the gap;
        while the whole old suffix goes, that only moves suffix entries (taken
        from the end backwards, each removal is a pop). The common prefix stays
        in place and the new suffix is appended in order: the same array as
        removing and re-adding everything.
        Adding and removing reset no constraint state; the order of the bodies'
        constraint lists changes, and Chipmunk only uses those for sleeping and
        for order-free "are these bodies jointed" tests.
        """
        if _cp_constraint_ops is not None:
            add, remove = _cp_constraint_ops[0], _cp_constraint_ops[1]
            cp = self._space._space
            k = 0
            n = min(len(old), len(new))
            while k < n and old[k] is new[k]:
                k += 1
            for c in reversed(old[k:]):
                remove(cp, c._constraint)
            for c in new[k:]:
                add(cp, c._constraint)
        else:  # pragma: no cover - other pymunk builds (pymunk's own bookkeeping)
            self._space.remove(*old)
            self._space.add(*new)

    def set_motor_speeds(self, speeds, joints=None):
        """Set the joints' motor speeds (rad/s, Box2D sign: positive = counter-clockwise)."""
        set_rate = _set_motor_rate
        handles = self._motor_handles
        if joints is None:
            for h, s in zip(handles, speeds.tolist() if isinstance(speeds, np.ndarray) else speeds):
                set_rate(h, -s)
        else:
            js = joints.tolist() if isinstance(joints, np.ndarray) else joints
            for j, s in zip(js, speeds.tolist() if isinstance(speeds, np.ndarray) else speeds):
                set_rate(handles[j], -s)

    def motor_speeds(self):
        return np.array([-m.rate for m in self._motors])

    def stop(self):
        """Brake every joint (motor speed 0)."""
        set_rate = _set_motor_rate
        for h in self._motor_handles:
            set_rate(h, 0.0)

    def set_joint_angles(self, angles):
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
                _set_pose(body, (*(joint + direction * length / 2), phi))
                body.velocity = (0.0, 0.0)
                body.angular_velocity = 0.0
                self._space.reindex_shapes_for_body(body)
                joint = joint + direction * length
                j += 1
        self.stop()
        self._io.refresh()

    def link_ends(self, poses=None):
        """World positions (n_joints, 2) of each link's distal end for given body poses."""
        poses = self._last_poses if poses is None else poses
        lengths = np.array([v for a in self.arms for v in a.lengths])
        p = poses[: self.n_joints]
        return p[:, :2] + (lengths / 2)[:, None] * np.stack([-np.sin(p[:, 2]), np.cos(p[:, 2])], axis=1)


class PusherWorld(PhysicsWorld):
    """A freely moving e-puck-like disc that pushes the object from any direction.

    The disc is dynamic (radius ``radius``, density 1, heavily damped like the
    objects) and is dragged by a kinematic control body through a pivot joint
    of bounded force (``max_force``), so it pushes with bounded force and is
    stopped by walls and the object. It does not rotate.

    Parameters
    ----------
    radius : float
        Disc radius (0.2).
    start : (x, y)
        Initial position (0, 0.3).
    max_force : float
        Maximum drive force (1000).
    """

    def __init__(self, *, obj="box", object_pose=(0.0, 1.3, 0.0), radius=0.2, start=(0.0, 0.3), max_force=1000.0,
                 **kwargs):
        self.radius = check_real(radius, "radius", low=0.0, low_inclusive=False, high=MAX_PUSHER_RADIUS,
                                 owner="PusherWorld")
        self.max_force = check_real(max_force, "max_force", low=0.0, low_inclusive=False, high=1e6,
                                    owner="PusherWorld")
        self._start = tuple(check_array(start, "start", shape=(2,), owner="PusherWorld"))
        if kwargs.get("walls", True):
            _check_in_arena(self._start, "start", "PusherWorld")
        super().__init__(obj=obj, object_pose=object_pose, **kwargs)

    def _build_actuators(self, space):
        control = self._new_body("pusher_control", 0.0, 0.0, body_type=pymunk.Body.KINEMATIC)
        control.position = self._start
        space.add(control)
        body = self._new_body("pusher", self.object_damping, self.angular_damping)
        body.position = self._start
        shape = pymunk.Circle(body, self.radius)
        shape.density = 1.0
        shape.friction = self.friction
        shape.filter = pymunk.ShapeFilter(categories=CAT_PUSHER)
        shape._eb_role = "pusher"
        space.add(body, shape)
        pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = self.max_force
        gear = pymunk.GearJoint(control, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = 1e6
        space.add(pivot, gear)
        self._control = control
        self._pusher = body

    @property
    def pusher_index(self):
        return self._bodies.index(self._pusher)

    def pusher_position(self):
        return np.array(self._pusher.position)

    def set_velocity(self, velocity):
        """Drive the disc at ``velocity`` (vx, vy) units/s."""
        v = check_array(velocity, "velocity", shape=(2,), owner="PusherWorld.set_velocity")
        self._control.velocity = (float(v[0]), float(v[1]))

    def stop(self):
        self._control.velocity = (0.0, 0.0)

    def set_pusher_position(self, position):
        """Teleport the disc (and its control body) to ``position``, at rest."""
        p = check_array(position, "position", shape=(2,), owner="PusherWorld.set_pusher_position")
        if self.walls:
            _check_in_arena(p, "position", "PusherWorld.set_pusher_position")
        for b in (self._control, self._pusher):
            b.position = (float(p[0]), float(p[1]))
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
            self._space.reindex_shapes_for_body(b)
        self._io.refresh()

    def motor_speeds(self):
        return np.array(self._control.velocity)


class _PlainIO:
    """Body I/O through pymunk's attribute API (fallback; slower).

    Damping is applied as a force (and torque) ``m v (d - 1) / h`` set before
    each step: pymunk integrates it with the velocities, before the constraint
    solve, which turns ``v`` into ``v d`` exactly as Box2D's damping does.
    """

    def __init__(self, space, bodies, lin, ang, object_body, h):
        self._bodies = bodies
        self._object_body = object_body
        self._coef = [(b.mass * (kl - 1.0) / h if kl != 1.0 else 0.0, b.moment * (ka - 1.0) / h if ka != 1.0 else 0.0)
                      for b, kl, ka in zip(bodies, lin, ang)]
        self._state = np.zeros((len(bodies), 6))  # x, y, angle, vx, vy, w
        self._buf = None

    def refresh(self):
        st = self._state
        for i, b in enumerate(self._bodies):
            p, v = b.position, b.velocity
            st[i] = (p.x, p.y, b.angle, v.x, v.y, b.angular_velocity)

    def set_forces(self):
        for b, (cl, ca), row in zip(self._bodies, self._coef, self._state):
            if cl:
                b.force = (cl * row[3], cl * row[4])
            if ca:
                b.torque = ca * row[5]

    def poses(self):
        return self._state[:, :3].copy()

    def angles(self):
        return self._state[:, 2]

    def angle_reader(self):
        """(f, rows): ``f()`` lists every body's current angle (also inside a loop); ``rows[i]`` is body i's."""
        return self._state[:, 2].tolist, np.arange(len(self._bodies))

    def loop(self, n, before, stop, nsub, h, step, at=None):
        self._buf = buf = np.empty((n, len(self._bodies), 3))
        self._contacts = contacts = []
        self.refresh()
        t = 0
        while t < n:
            if at is not None and t in at:
                at[t]()
            if before is not None and before(t):
                break
            for _ in range(nsub):
                self.set_forces()
                step(h)
                self.refresh()
            buf[t] = self._state[:, :3]
            contacts.append(self.contacts() if self._object_body is not None else _NO_CONTACTS)
            t += 1
            if stop is not None and stop(t - 1):
                break
        return t

    def recorded(self, t):
        return self._buf[:t], ContactBlock.from_arrays(self._contacts[:t])

    def contacts(self):
        body = self._object_body
        if body is None:
            return np.zeros((0, 2))
        points = []

        def collect(arbiter):
            for cp in arbiter.contact_point_set.points:
                a, b = cp.point_a, cp.point_b
                points.append(((a.x + b.x) / 2, (a.y + b.y) / 2))

        body.each_arbiter(collect)
        return np.array(points, dtype=float).reshape(-1, 2)


_NO_CONTACTS = np.zeros((0, 2))
_NO_CONTACTS.flags.writeable = False
_NO_STEPS = np.zeros(0, dtype=np.int64)
_NO_STEPS.flags.writeable = False
_EMPTY_BLOCKS = {}


class ContactBlock(collections.abc.Sequence):
    """The object's contact points over ``T`` consecutive steps, stored flat.

    A sequence of ``T`` read-only ``(k_t, 2)`` arrays (``block[t]`` are the
    points after step ``t`` of the block), kept as one ``(K, 2)`` array
    :attr:`points` with the block step :attr:`step_index` ``(K,)`` of each
    point, sorted by step, so that vectorised consumers (the sensor's haptics)
    never split it into per-step arrays.
    """

    __slots__ = ("points", "step_index", "n_steps", "_bounds")

    def __init__(self, points, step_index, n_steps):
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        step_index = np.asarray(step_index, dtype=np.int64)
        if len(step_index) != len(points) or (len(step_index) and (
                step_index[0] < 0 or step_index[-1] >= n_steps or np.any(np.diff(step_index) < 0))):
            raise ValueError("ContactBlock needs one step index in [0, %d) per point, sorted; got %d points and "
                             "step indices %r" % (n_steps, len(points), step_index))
        self._set(points.copy(), step_index.copy(), int(n_steps))

    def _set(self, points, step_index, n_steps):
        points.flags.writeable = False
        step_index.flags.writeable = False
        self.points = points
        self.step_index = step_index
        self.n_steps = n_steps
        self._bounds = None
        return self

    @classmethod
    def _trusted(cls, points, step_index, n_steps):
        """Internal constructor: arrays already (K, 2) float and sorted (K,) int64, owned by the block."""
        return cls.__new__(cls)._set(points, step_index, n_steps)

    @classmethod
    def empty(cls, n_steps):
        """A block of ``n_steps`` steps without contacts (shared: blocks are immutable)."""
        block = _EMPTY_BLOCKS.get(n_steps)
        if block is None:
            block = cls.__new__(cls)
            block.points, block.step_index, block.n_steps, block._bounds = _NO_CONTACTS, _NO_STEPS, int(n_steps), None
            if len(_EMPTY_BLOCKS) < 1024:
                _EMPTY_BLOCKS[n_steps] = block
        return block

    @classmethod
    def from_arrays(cls, contacts):
        """From a sequence of per-step ``(k_t, 2)`` arrays (a ContactBlock is returned as is)."""
        if isinstance(contacts, ContactBlock):
            return contacts
        contacts = list(contacts)
        lens = np.fromiter(map(len, contacts), dtype=np.int64, count=len(contacts))
        if not lens.any():
            return cls.empty(len(contacts))
        pts = np.concatenate([np.asarray(c, dtype=float).reshape(-1, 2) for c in contacts if len(c)])
        return cls._trusted(pts, np.repeat(np.arange(len(contacts), dtype=np.int64), lens), len(contacts))

    @classmethod
    def concatenate(cls, blocks):
        """One block of consecutive blocks (sequences of per-step arrays or ContactBlocks)."""
        blocks = [cls.from_arrays(b) for b in blocks]
        if len(blocks) == 1:
            return blocks[0]
        offsets = np.cumsum([0] + [b.n_steps for b in blocks])
        with_points = [(b, o) for b, o in zip(blocks, offsets[:-1].tolist()) if len(b.points)]
        if not with_points:
            return cls.empty(int(offsets[-1]))
        return cls._trusted(np.concatenate([b.points for b, _ in with_points]),
                            np.concatenate([b.step_index + o for b, o in with_points]), int(offsets[-1]))

    def counts(self):
        """Number of contact points after each step, ``(T,)``."""
        return np.bincount(self.step_index, minlength=self.n_steps)

    def __len__(self):
        return self.n_steps

    def __getitem__(self, t):
        if isinstance(t, slice):
            return ContactBlock.from_arrays([self[i] for i in range(*t.indices(self.n_steps))])
        n = self.n_steps
        i = operator.index(t)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("ContactBlock index %r out of range for %d steps" % (t, n))
        if not len(self.points):
            return _NO_CONTACTS
        if self._bounds is None:
            self._bounds = np.searchsorted(self.step_index, np.arange(n + 1))
        return self.points[self._bounds[i]:self._bounds[i + 1]]

    def __repr__(self):
        return "ContactBlock(%d steps, %d points)" % (self.n_steps, len(self.points))


class _BatchIO:
    """Body and contact I/O through pymunk's batch API, with reused buffers.

    Per step, one ``cpSpaceEachBody`` call writes the damping forces and
    torques (see :class:`_PlainIO`), one reads every body's velocities into a
    fixed contiguous array (the next damping forces are one contiguous
    multiply away) and one appends every body's pose to the command's
    recording buffer, so nothing is copied in Python. Both reads go through
    float arrays owned here (``pmFloatArray`` structs over numpy memory, sized
    so that pymunk never reallocates them).
    """

    #: floats of slack past the end of every array handed to pymunk: its push reallocates when
    #: ``num`` comes within 2 of ``max``
    _SLACK = 8

    def __init__(self, space, bodies, lin, ang, object_body, h):
        B = _batch
        ffi, lib = B.ffi, B.lib
        self._lib = lib
        self._ffi = ffi
        # Keep the Space object, never its C pointer alone: a C space outliving
        # its Python Space and bodies was freed later with dangling members
        # (Chipmunk aborted: "space locked" / "removed twice"). The pointer is
        # read from the Space at each call; see also _detach_space.
        self._space = space
        self._get_fn = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        self._set_fn = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")
        pose_flags = B.BodyFields.POSITION | B.BodyFields.ANGLE
        vel_flags = B.BodyFields.VELOCITY | B.BodyFields.ANGULAR_VELOCITY
        set_flags = B.BodyFields.FORCE | B.BodyFields.TORQUE
        pl, vl, sl = B.get_body_layout(pose_flags), B.get_body_layout(vel_flags), B.get_body_layout(set_flags)
        pos, ang_c = pl[B.BodyFields.POSITION][0], pl[B.BodyFields.ANGLE][0]  # (pymunk 7.4: angle first)
        self._pose_cols = np.array([pos, pos + 1, ang_c])
        self._ang_col = ang_c
        if (pl.float_stride != 3 or sorted((pos, pos + 1, ang_c)) != [0, 1, 2]
                or (vl.float_stride, vl[B.BodyFields.VELOCITY][0], vl[B.BodyFields.ANGULAR_VELOCITY][0]) != (3, 0, 2)
                or (sl.float_stride, sl[B.BodyFields.FORCE][0], sl[B.BodyFields.TORQUE][0]) != (3, 0, 2)):
            raise RuntimeError("unexpected pymunk batch layout")
        # Body order: read the ids once.
        ids_buf = B.Buffer()
        B.get_space_bodies(space, B.BodyFields.BODY_ID, ids_buf)
        ids = list(memoryview(ids_buf.int_buf()).cast("P"))
        n_rows = len(ids)
        self._n_rows = n_rows
        self._n3 = 3 * n_rows
        index = {b.id: i for i, b in enumerate(bodies)}
        rows = np.full(len(bodies), -1)
        coef = np.zeros((n_rows, 3))
        for row, body_id in enumerate(ids):
            if body_id in index:
                i = index[body_id]
                rows[i] = row
                b = bodies[i]
                if lin[i] != 1.0:
                    coef[row, 0:2] = b.mass * (lin[i] - 1.0) / h
                if ang[i] != 1.0:
                    coef[row, 2] = b.moment * (ang[i] - 1.0) / h
        if (rows < 0).any():
            raise RuntimeError("a world body is missing from the space")
        self._rows = rows
        self._identity_rows = bool(np.array_equal(rows, np.arange(len(rows))))
        self._coef = coef
        self._no_ints = ffi.new("pmIntArray *")  # never written: no integer field is read or set
        self._no_ints_mem = ffi.new("uintptr_t[]", self._SLACK)
        self._no_ints.arr = self._no_ints_mem
        self._no_ints.max = self._SLACK
        # current state: pose and velocity of every body row
        self._pose_mem = np.zeros(self._n3 + self._SLACK)
        self._pose = self._pose_mem[: self._n3].reshape(n_rows, 3)
        self._vel_mem = np.zeros(self._n3 + self._SLACK)
        self._vel = self._vel_mem[: self._n3].reshape(n_rows, 3)
        self._pose_fa, self._pose_data = self._reader(pose_flags, self._pose_mem)
        self._vel_fa, self._vel_data = self._reader(vel_flags, self._vel_mem)
        self._pose_home = self._pose_fa.arr
        self._set_array = np.zeros(self._n3 + self._SLACK)
        self._set_out = self._set_array[: self._n3].reshape(n_rows, 3)
        self._set_fa, self._set_data = self._reader(set_flags, self._set_array)
        self._rec = None  # the recording buffer while a loop runs
        self._object_id = None if object_body is None else object_body.id
        if object_body is not None:
            af = B.ArbiterFields
            arb_flags = af.BODY_A_ID | af.BODY_B_ID | af.CONTACT_COUNT | af.POINT_A_1 | af.POINT_B_1 | af.POINT_A_2 \
                | af.POINT_B_2
            alay = B.get_arbiter_layout(arb_flags)
            if (alay.float_stride, alay.int_stride) != (8, 3) or alay[af.CONTACT_COUNT][0] != 2:
                raise RuntimeError("unexpected pymunk arbiter layout")
            self._arb_buf = B.Buffer()
            self._arb_data = ffi.new("pmBatchedData *")
            self._arb_data.fields = arb_flags.value
            self._arb_data.floatArray = self._arb_buf._float_arr
            self._arb_data.intArray = self._arb_buf._int_arr
            self._arb_fn = ffi.addressof(lib, "pmSpaceArbiterIteratorFuncBatched")
            # live queries (object_contacts(), also from callbacks inside a loop) have buffers of their own
            self._live_arb_buf = B.Buffer()
            self._live_arb_data = ffi.new("pmBatchedData *")
            self._live_arb_data.fields = arb_flags.value
            self._live_arb_data.floatArray = self._live_arb_buf._float_arr
            self._live_arb_data.intArray = self._live_arb_buf._int_arr
        self._buf = None
        self._arb_ints = self._arb_floats = None
        self._marks = []
        self.refresh()

    def _reader(self, flags, mem):
        """A ``pmBatchedData`` whose float array is this object's, over the numpy array ``mem``."""
        ffi = self._ffi
        fa = ffi.new("pmFloatArray *")
        fa.arr = ffi.cast("cpFloat *", ffi.from_buffer(mem))
        fa.max = len(mem)
        fa.num = 0
        data = ffi.new("pmBatchedData *")
        data.fields = flags.value
        data.floatArray = fa
        data.intArray = self._no_ints
        return fa, data

    def _check(self):
        if self._pose_fa.num != self._n3 or self._vel_fa.num != self._n3:
            raise RuntimeError("pymunk's space has a different number of bodies than this world")  # pragma: no cover

    def refresh(self):
        self._read()
        self._check()

    def _read(self):
        each_body, cp = self._lib.cpSpaceEachBody, self._space._space
        self._pose_fa.num = 0
        each_body(cp, self._get_fn, self._pose_data)
        self._vel_fa.num = 0
        each_body(cp, self._get_fn, self._vel_data)

    def _current_pose(self):
        """(n_rows, 3) current poses: the last recorded row while a loop runs, else the fixed array."""
        rec = self._rec
        if rec is not None:
            k = self._pose_fa.num
            if k:
                return rec[k - self._n3:k].reshape(self._n_rows, 3)
        return self._pose

    def poses(self):
        return self._current_pose()[self._rows[:, None], self._pose_cols[None, :]]

    def angles(self):
        return self._current_pose()[self._rows, self._ang_col]

    def angle_reader(self):
        """(f, rows): ``f()`` lists every body row's current angle (also inside a loop); ``rows[i]`` is body i's."""
        fa, n3, a, home = self._pose_fa, self._n3, self._ang_col, self._pose[:, self._ang_col]

        def angles():
            rec = self._rec
            k = fa.num
            return home.tolist() if rec is None or not k else rec[k - n3 + a:k:3].tolist()

        return angles, self._rows

    def loop(self, n, before, stop, nsub, h, step, at=None):
        """The world loop with every per-step operation inlined (hot path)."""
        self._read()
        ffi = self._ffi
        rec = np.empty(n * self._n3 + self._SLACK)
        pfa = self._pose_fa
        pfa.arr = ffi.cast("cpFloat *", ffi.from_buffer(rec))
        pfa.max = len(rec)
        pfa.num = 0
        self._rec = rec
        self._marks = marks = []  # after each step: the arbiter buffer's int count (3 per arbiter)
        lib = self._lib
        each_body = lib.cpSpaceEachBody
        cp_step = lib.cpSpaceStep
        ptr = self._space._space
        get_fn, set_fn, set_data = self._get_fn, self._set_fn, self._set_data
        pose_data, vel_data = self._pose_data, self._vel_data
        vfa, sfa = self._vel_fa, self._set_fa
        vel, coef, out = self._vel, self._coef, self._set_out
        multiply = np.multiply
        track = self._object_id is not None
        if track:
            # every step's arbiters are appended to pymunk's own arbiter buffer (which it may grow) and
            # copied out once after the loop
            each_arb = lib.cpSpaceEachCachedArbiter
            arb_fn, arb_data = self._arb_fn, self._arb_data
            afa = self._arb_buf._float_arr
            aia = self._arb_buf._int_arr
            afa.num = 0
            aia.num = 0
            mark = marks.append
        has_at, has_before, has_stop = at is not None, before is not None, stop is not None
        extra = range(nsub - 1)  # substeps before the last one of each step
        t = 0
        try:
            for i in range(n):
                if has_at and i in at:
                    at[i]()
                if has_before and before(i):
                    break
                for _ in extra:
                    multiply(vel, coef, out=out)  # damping forces from the current velocities
                    sfa.num = 0
                    each_body(ptr, set_fn, set_data)
                    cp_step(ptr, h)
                    vfa.num = 0
                    each_body(ptr, get_fn, vel_data)
                multiply(vel, coef, out=out)
                sfa.num = 0
                each_body(ptr, set_fn, set_data)
                cp_step(ptr, h)
                vfa.num = 0
                each_body(ptr, get_fn, vel_data)
                each_body(ptr, get_fn, pose_data)  # appends this step's poses to the recording
                if track:
                    each_arb(ptr, arb_fn, arb_data)
                    mark(aia.num)
                t = i + 1
                if has_stop and stop(i):
                    break
        finally:
            # back to the fixed pose array, holding the last recorded poses
            done = pfa.num // self._n3
            self._rec = None
            if done:
                self._pose[...] = rec[(done - 1) * self._n3:done * self._n3].reshape(self._n_rows, 3)
            pfa.arr = self._pose_home
            pfa.max = len(self._pose_mem)
            pfa.num = self._n3
        self._buf = rec[: t * self._n3].reshape(t, self._n_rows, 3)
        sfa.num = self._n3
        if track:
            n_int = aia.num
            self._arb_ints = np.frombuffer(ffi.buffer(aia.arr, 8 * n_int)[:], dtype=np.uint64).reshape(-1, 3) \
                if n_int else None
            self._arb_floats = np.frombuffer(ffi.buffer(afa.arr, 8 * afa.num)[:], dtype=np.float64).reshape(-1, 8) \
                if n_int else None
            afa.num = 0
            aia.num = 0
        return t

    def recorded(self, t):
        raw = self._buf[:t]
        if self._identity_rows:
            poses = raw[:, :, self._pose_cols] if self._n_rows == len(self._rows) else \
                raw[:, : len(self._rows), self._pose_cols]
        else:
            poses = raw[:, self._rows[:, None], self._pose_cols[None, :]]
        if self._object_id is None or self._arb_ints is None:
            return poses, ContactBlock.empty(t)
        per_step = np.diff(np.array(self._marks[:t], dtype=np.int64), prepend=0) // 3
        step_of = np.repeat(np.arange(t, dtype=np.int64), per_step)
        return poses, self._contact_block(t, self._arb_ints, self._arb_floats, step_of)

    def _contact_block(self, t, ints, floats, step_of):
        """The object's contact points (midpoints of each contact's two points), sorted by step."""
        oid = self._object_id
        mask = ((ints[:, 0] == oid) | (ints[:, 1] == oid)) & (ints[:, 2] > 0)
        if not mask.any():
            return ContactBlock.empty(t)
        sel = floats[mask]
        count = ints[mask, 2]
        steps = step_of[mask]
        p1 = (sel[:, 0:2] + sel[:, 2:4]) / 2
        p2 = (sel[:, 4:6] + sel[:, 6:8]) / 2
        two = count >= 2
        if not two.any():  # steps are sorted already
            return ContactBlock._trusted(p1, steps.astype(np.int64), t)
        pts = np.concatenate([p1, p2[two]], axis=0)
        pst = np.concatenate([steps, steps[two]])
        order = np.argsort(pst, kind="stable")  # per step: every first point, then every second point
        return ContactBlock._trusted(pts[order], pst[order].astype(np.int64), t)

    def contacts(self):
        if self._object_id is None:
            return np.zeros((0, 2))
        buf = self._live_arb_buf
        buf._float_arr.num = 0
        buf._int_arr.num = 0
        self._lib.cpSpaceEachCachedArbiter(self._space._space, self._arb_fn, self._live_arb_data)
        n = buf._int_arr.num // 3
        if n == 0:
            return np.zeros((0, 2))
        ffi = self._ffi
        ints = np.frombuffer(ffi.buffer(buf._int_arr.arr, 24 * n)[:], dtype=np.uint64).reshape(n, 3)
        floats = np.frombuffer(ffi.buffer(buf._float_arr.arr, 64 * n)[:], dtype=np.float64).reshape(n, 8)
        return np.array(self._contact_block(1, ints, floats, np.zeros(n, dtype=np.int64))[0])
