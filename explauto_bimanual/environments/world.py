"""The base of the pymunk worlds: a space with walls, an optional object, damping, snapshots, the step loop.

Everything is top-down on a table: gravity is (almost) zero and every dynamic
body is heavily damped, as in the authors' pyBox2D world. Defaults are the
original code's constants (see ``docs/fidelity.md`` and
``shared/reference/original-implementation-facts.md`` §1-§2):

========================  ==============================================
time step                 1/500 s, ``n_substeps`` pymunk steps per step
solver iterations         40
gravity                   (0, -0.001)
friction, elasticity      0.3, 0 (per contact, mixed as Box2D does)
linear damping            70 (objects, first links), 500 (other links)
angular damping           50 (every body)
motor torque              1000
arena                     x in [-3, 3], y in [-0.8, 4.8] (four walls)
========================  ==============================================

Damping is Box2D's per-body damping, applied as forces (see :mod:`.body_io`).

A contact's friction is Box2D's mix of its two shapes' coefficients, their
geometric mean, so 0.3 between any two bodies as in the original. Chipmunk
multiplies the two coefficients instead (0.3 * 0.3 = 0.09), so each shape
gets ``sqrt(friction)``; ``friction_mixing='chipmunk'`` gives the shapes
``friction`` itself (contacts of 0.09).

Each world owns its own ``pymunk.Space`` (no globals). :meth:`PhysicsWorld.snapshot`
returns a :class:`~.state.WorldState` (plain arrays, savable to npz) and
:meth:`PhysicsWorld.restore` rebuilds the space from one. ``snapshot()``
rebuilds the live space from the state it returns, too, so the world after a
snapshot and the world after any later ``restore`` of it are bit-identical:
pymunk's solver caches (contact persistence, warm starting) are not part of
the state and are cleared in both.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pymunk

from explauto_bimanual._validation import check_array, check_choice, check_int, check_real

from .batch_io import BatchBodyIO
from .body_io import BodyIO, PlainBodyIO
from .chipmunk_io import ChipmunkBodyIO
from .contacts import ContactBlock
from .specs import ARENA, CAT_OBJECT, CAT_STATIC, MAX_GRAVITY, OBJECTS, WALLS, ObjectSpec, make_object
from .state import WorldState

__all__ = ["BODY_IO", "FRICTION_MIXING", "PhysicsWorld", "box_shape", "check_in_arena", "set_pose"]

#: How a contact's friction comes from its two shapes' (see PhysicsWorld's ``friction_mixing``).
FRICTION_MIXING = ("box2d", "chipmunk")

#: the body I/O classes by name (see PhysicsWorld's ``body_io``)
BODY_IO: dict[str, Callable[[pymunk.Space, Sequence[pymunk.Body], np.ndarray, np.ndarray, pymunk.Body | None, float],
                            BodyIO]] = {"chipmunk": ChipmunkBodyIO, "batch": BatchBodyIO, "plain": PlainBodyIO}


class PhysicsWorld:
    """Base class: a pymunk space with walls, an optional object and damping.

    Subclasses add their actuators in :meth:`_build_actuators` and describe
    them through ``body_names``, ``_motors`` and the damping of their bodies
    (:meth:`_new_body`).

    ``body_io`` chooses how bodies are read and written around each pymunk
    step: ``'chipmunk'`` (the default) through Chipmunk's C functions
    (:class:`~.chipmunk_io.ChipmunkBodyIO`), ``'batch'`` through pymunk's
    public batch functions (:class:`~.batch_io.BatchBodyIO`), ``'plain'``
    through its per-body attributes (:class:`~.body_io.PlainBodyIO`, the
    reference); all give the same trajectories.

    ``friction`` is the friction of every contact with ``friction_mixing=
    'box2d'`` (the default: Box2D's geometric mean of the shapes'
    coefficients, as in the authors' world; every shape gets
    ``sqrt(friction)`` since Chipmunk multiplies them); with ``'chipmunk'``
    every shape gets ``friction`` and a contact ``friction ** 2``.
    """

    def __init__(self, *, obj: ObjectSpec | str | None = None, object_pose: npt.ArrayLike = (0.0, 1.3, 0.0),
                 dt: float = 1 / 500, n_substeps: int = 1, iterations: int = 40,
                 gravity: npt.ArrayLike = (0.0, -0.001), friction: float = 0.3, object_damping: float = 70.0,
                 angular_damping: float = 50.0, walls: bool = True, collision_slop: float = 0.005,
                 contact_correction: float = 0.2, body_io: str = "chipmunk", friction_mixing: str = "box2d") -> None:
        owner = type(self).__name__
        self.body_io = check_choice(body_io, "body_io", tuple(BODY_IO), owner=owner)
        self.friction_mixing = check_choice(friction_mixing, "friction_mixing", FRICTION_MIXING, owner=owner)
        self.collision_slop = check_real(collision_slop, "collision_slop", low=0.0, owner=owner)
        self.contact_correction = check_real(contact_correction, "contact_correction", low=0.0, high=1.0,
                                             low_inclusive=False, high_inclusive=False, owner=owner)
        self.dt = check_real(dt, "dt", low=0.0, low_inclusive=False, high=0.1, owner=owner)
        self.n_substeps = check_int(n_substeps, "n_substeps", low=1, high=1000, owner=owner)
        self.iterations = check_int(iterations, "iterations", low=1, high=10000, owner=owner)
        gx, gy = check_array(gravity, "gravity", shape=(2,), owner=owner)
        self.gravity = (float(gx), float(gy))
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
            check_in_arena(self._initial_object_pose, "object_pose", owner)
        self.body_names: list[str] = []
        self._steps = 0
        self._build(None)

    # ------------------------------------------------------------------ build
    @property
    def shape_friction(self) -> float:
        """The friction coefficient every shape gets: Chipmunk gives a contact the product of its two shapes',
        Box2D their geometric mean, so ``sqrt(friction)`` makes every contact ``friction`` ('box2d')."""
        return float(np.sqrt(self.friction)) if self.friction_mixing == "box2d" else self.friction

    @property
    def has_object(self) -> bool:
        return self.object_spec is not None

    @property
    def substep_dt(self) -> float:
        return self.dt / self.n_substeps

    @property
    def space(self) -> pymunk.Space:
        """The pymunk ``Space`` (for benchmarks and inspection; a new one after every snapshot or restore)."""
        return self._pymunk_space

    def _new_body(self, name: str, linear_damping: float, angular_damping: float,
                  body_type: int = pymunk.Body.DYNAMIC) -> pymunk.Body:
        """A body of the world, in the world's body order, with its damping."""
        body = pymunk.Body(body_type=body_type)
        self._bodies.append(body)
        if self._building_names:
            self.body_names.append(name)
        h = self.substep_dt
        dynamic = body_type == pymunk.Body.DYNAMIC
        self._lin_factor.append(1.0 / (1.0 + h * linear_damping) if dynamic else 1.0)
        self._ang_factor.append(1.0 / (1.0 + h * angular_damping) if dynamic else 1.0)
        return body

    def _add_shape(self, shape: pymunk.Shape, role: str, *others: Any) -> None:
        """Add ``shape`` (and ``others``, e.g. its body) to the space; ``role`` is what :meth:`geometry` reports."""
        self._roles[shape] = role
        self._pymunk_space.add(*others, shape)

    def _build(self, state: WorldState | None) -> None:
        """(Re)build the space, from ``state`` or from the initial configuration.

        If building is interrupted (Ctrl-C) or refused half-way, the world
        stays unusable until the next :meth:`restore` rebuilds it whole.
        """
        space = pymunk.Space()
        space.iterations = self.iterations
        space.gravity = self.gravity
        space.damping = 1.0
        space.collision_slop = self.collision_slop
        # Fraction of an overlap left after one second: Chipmunk's default
        # (0.9^60) corrects ~1% per 2 ms step, far softer than Box2D's 0.2 per
        # step; the arms' 1000-torque motors then push links through each other.
        space.collision_bias = (1.0 - self.contact_correction) ** (1.0 / self.substep_dt)
        self._pymunk_space = space
        self._building_names = not self.body_names
        self._bodies: list[pymunk.Body] = []
        self._roles: dict[pymunk.Shape, str] = {}
        self._lin_factor: Any = []
        self._ang_factor: Any = []
        self._motors: list[pymunk.SimpleMotor] = []
        self._object_body: pymunk.Body | None = None
        if self.walls:
            for centre, half in WALLS:
                shape = box_shape(space.static_body, half, centre)
                shape.friction = self.shape_friction
                shape.filter = pymunk.ShapeFilter(categories=CAT_STATIC)
                self._add_shape(shape, "wall")
        self._build_actuators(space)
        if self.object_spec is not None:
            body = self._new_body("object", self.object_damping, self.angular_damping)
            set_pose(body, self._initial_object_pose)
            obj_shape = _object_shape(body, self.object_spec)
            obj_shape.density = self.object_spec.density
            obj_shape.friction = self.shape_friction
            obj_shape.filter = pymunk.ShapeFilter(categories=CAT_OBJECT)
            self._add_shape(obj_shape, "object", body)
            self._object_body = body
        self._building_names = False
        self._lin_factor = np.array(self._lin_factor)
        self._ang_factor = np.array(self._ang_factor)
        if state is not None:
            self._apply_state(state)
        # pymunk checks new bodies' masses at the first step: let it do so now, not inside a command's loop
        space.step(0.0)
        self._io: BodyIO = BODY_IO[self.body_io](space, self._bodies, self._lin_factor, self._ang_factor,
                                                       self._object_body, self.substep_dt)
        self._n_motors = len(self._motors)

    def _build_actuators(self, space: pymunk.Space) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    # ------------------------------------------------------------------ state
    @property
    def steps(self) -> int:
        """Number of world steps taken since construction."""
        return self._steps

    @property
    def n_bodies(self) -> int:
        return len(self._bodies)

    def body_poses(self) -> np.ndarray:
        """(n_bodies, 3) array of x, y, angle of every dynamic body (a copy)."""
        return self._io.poses()

    def body_velocities(self) -> np.ndarray:
        """(n_bodies, 3) array of vx, vy, angular velocity (a copy)."""
        return self._io.velocities()

    def _motor_rates(self) -> np.ndarray:
        return np.array([-m.rate for m in self._motors], dtype=float)

    def snapshot(self) -> WorldState:
        """Return the world's :class:`WorldState` (and canonicalise the live world to it)."""
        self._io.refresh()
        state = WorldState(self._io.poses(), self._io.velocities(), self._motor_rates(), self._steps)
        state.extra.update(self._extra_state())
        self._build(state)
        return state.copy()

    def restore(self, state: WorldState) -> None:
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

    def _apply_state(self, state: WorldState) -> None:
        for body, pose, vel in zip(self._bodies, state.poses, state.velocities):
            set_pose(body, pose)
            body.velocity = (float(vel[0]), float(vel[1]))
            body.angular_velocity = float(vel[2])
        for motor, rate in zip(self._motors, state.motor_rates):
            motor.rate = -float(rate)
        self._steps = int(state.steps)
        self._load_extra_state(state.extra)
        self._pymunk_space.reindex_static()
        for body in self._bodies:
            self._pymunk_space.reindex_shapes_for_body(body)

    def _extra_state(self) -> dict[str, np.ndarray]:
        return {}

    def _load_extra_state(self, extra: Mapping[str, np.ndarray]) -> None:
        pass

    def _teleported(self, bodies: Sequence[pymunk.Body]) -> None:
        """After poses were set directly: reindex the bodies' shapes and read the state anew."""
        for body in bodies:
            self._pymunk_space.reindex_shapes_for_body(body)
        self._io.refresh()

    # ------------------------------------------------------------------ object
    def object_pose(self) -> np.ndarray | None:
        """(x, y, angle) of the object's body origin, or None without object."""
        if self._object_body is None:
            return None
        b = self._object_body
        return np.array([b.position.x, b.position.y, b.angle])

    def set_object_pose(self, pose: npt.ArrayLike) -> None:
        """Teleport the object to ``pose`` = (x, y, angle) and stop it."""
        if self._object_body is None:
            raise RuntimeError("this world has no object (obj=None)")
        owner = "%s.set_object_pose" % type(self).__name__
        x, y, a = check_array(pose, "pose", shape=(3,), owner=owner)
        if self.walls:
            check_in_arena((x, y, a), "pose", owner)
        b = self._object_body
        set_pose(b, (x, y, a))
        b.velocity = (0.0, 0.0)
        b.angular_velocity = 0.0
        self._teleported([b])

    @property
    def object_index(self) -> int | None:
        """Index of the object among the dynamic bodies (None without object)."""
        return None if self._object_body is None else self._bodies.index(self._object_body)

    # ------------------------------------------------------------------ step
    def step(self, n: int = 1) -> None:
        """Advance ``n`` world steps (each ``n_substeps`` pymunk steps, with damping)."""
        self.run(n)

    def run(self, n_steps: int, before_step: Callable[[int], bool | None] | None = None,
            stop: Callable[[int], bool | None] | None = None,
            at: Mapping[int, Callable[[], Any]] | None = None) -> tuple[np.ndarray, np.ndarray, ContactBlock]:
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
        t = self._io.loop(self._pymunk_space.step, self.substep_dt, self.n_substeps, n_steps, before_step, stop, at)
        self._steps += t
        poses, contacts = self._io.recorded()
        return np.arange(self._steps - t + 1, self._steps + 1, dtype=np.int64), poses, contacts

    # ------------------------------------------------------------------ contacts
    def object_contacts(self) -> np.ndarray:
        """World coordinates (k, 2) of the current contact points of the object.

        Contacts with any partner (arm links, walls, torso, pusher) count, as in
        the original's haptic signal (the midpoint of the two shapes' contact
        points). Empty without object or contact.
        """
        return self._io.contacts()

    def max_penetration(self, roles: Sequence[str] = ("arm", "object", "pusher")) -> float:
        """Deepest current overlap (>= 0) between a shape of ``roles`` and any other colliding shape."""
        jointed = set()
        for c in self._pymunk_space.constraints:
            if not c.collide_bodies:
                jointed.add((id(c.a), id(c.b)))
                jointed.add((id(c.b), id(c.a)))
        worst = 0.0
        for shape in self._pymunk_space.shapes:
            if self._roles.get(shape, "wall") not in roles:
                continue
            for info in self._pymunk_space.shape_query(shape):
                other = info.shape
                if (id(shape.body), id(other.body)) in jointed:
                    continue
                if other.filter.group and other.filter.group == shape.filter.group:
                    continue
                for p in info.contact_point_set.points:
                    worst = max(worst, -p.distance)
        return worst

    # ------------------------------------------------------------------ drawing
    def geometry(self) -> list[dict[str, Any]]:
        """Static description of every shape, for renderers (no pymunk types).

        Returns a list of dicts with ``body`` (index into the dynamic bodies, or
        -1 for static), ``kind`` ('poly' or 'circle'), ``vertices`` (body-local,
        for polygons) or ``radius``/``offset`` (circles) and ``role``
        ('wall', 'torso', 'arm', 'object', 'pusher').
        """
        out: list[dict[str, Any]] = []
        index = {id(b): i for i, b in enumerate(self._bodies)}
        for shape in self._pymunk_space.shapes:
            i = index.get(id(shape.body), -1)
            role = self._roles.get(shape, "wall")
            if isinstance(shape, pymunk.Circle):
                out.append(dict(body=i, kind="circle", radius=shape.radius, offset=tuple(shape.offset), role=role))
            else:
                out.append(dict(body=i, kind="poly", vertices=[tuple(v) for v in shape.get_vertices()], role=role))
        return out

    # ------------------------------------------------------------------ pickling
    #: Attributes rebuilt from scratch by ``_build`` (pymunk objects, caches).
    _RUNTIME = frozenset(("_pymunk_space", "_bodies", "_roles", "_motors", "_io", "_object_body", "_links", "_control",
                          "_pusher", "_lin_factor", "_ang_factor", "_building_names", "_servos", "_joint_constraints",
                          "_engaged", "_release_pending"))

    def __getstate__(self) -> dict[str, Any]:
        # Canonicalise the live world as snapshot() does, so that the original
        # and every unpickled copy continue bit-identically.
        snapshot = self.snapshot()
        state = {k: v for k, v in self.__dict__.items() if k not in self._RUNTIME}
        state["_snapshot"] = snapshot
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        snapshot = state.pop("_snapshot")
        self.__dict__.update(state)
        self._build(snapshot)


def check_in_arena(pose: Sequence[float] | np.ndarray, name: str, owner: str) -> None:
    """Raise ``ValueError`` unless ``pose``'s (x, y) lies strictly inside the arena."""
    xmin, xmax, ymin, ymax = ARENA
    x, y = pose[0], pose[1]
    if not (xmin < x < xmax and ymin < y < ymax):
        raise ValueError("The %r parameter of %s must lie inside the arena x in (%g, %g), y in (%g, %g). Got %r "
                         "instead." % (name, owner, xmin, xmax, ymin, ymax, tuple(float(v) for v in pose)))


def set_pose(body: pymunk.Body, pose: Sequence[float]) -> None:
    """Put ``body``'s origin at (x, y) with ``angle``.

    The angle goes first: Chipmunk turns a body about its centre of gravity,
    so setting it after the position would move the origin of a body whose
    centre of gravity is not its origin.
    """
    body.angle = float(pose[2])
    body.position = (float(pose[0]), float(pose[1]))


def box_shape(body: pymunk.Body, half: Sequence[float], centre: Sequence[float] = (0.0, 0.0)) -> pymunk.Poly:
    """An axis-aligned box on ``body`` with half-extents ``half`` around ``centre`` (body coordinates)."""
    hx, hy = half
    cx, cy = centre
    return pymunk.Poly(body, [(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)])


def _object_shape(body: pymunk.Body, spec: ObjectSpec) -> pymunk.Shape:
    if spec.kind == "circle":
        return pymunk.Circle(body, spec.size)
    vertices = spec.vertices()
    assert vertices is not None  # every kind but the circle is a polygon
    return pymunk.Poly(body, vertices)
