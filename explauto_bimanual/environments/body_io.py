"""How a world reads and writes its bodies around each pymunk step, through pymunk's per-body attributes.

A world steps its space through a *body I/O* object: before every pymunk
step :meth:`PlainBodyIO.apply_damping` sets each body's damping force and
torque, after it :meth:`PlainBodyIO.refresh` reads every body's pose and
velocity, and once per world step :meth:`PlainBodyIO.record` appends the
poses and the object's contact points to the command's recording.
:class:`~.batch_io.BatchBodyIO` does the same through pymunk's batch API.

Damping follows Box2D 2.3, ``v <- v / (1 + h c)`` per step, per body, for the
linear and angular velocity separately. pymunk only has a global damping, so
before every step each body gets the force ``m v (d - 1) / h`` and torque
``I w (d_a - 1) / h`` (``d = 1 / (1 + h c)``). pymunk integrates them with
the velocities, before solving the joints and contacts, so the solved
velocities stay consistent with the constraints, as with Box2D's damping.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pymunk

from .contacts import NO_CONTACTS, ContactBlock

__all__ = ["BodyIO", "PlainBodyIO", "damping_coefficients"]


def damping_coefficients(bodies: Sequence[pymunk.Body], lin: np.ndarray, ang: np.ndarray,
                         h: float) -> np.ndarray:
    """(n_bodies, 3) factors turning (vx, vy, w) into the damping force and torque (see the module)."""
    coef = np.zeros((len(bodies), 3))
    for i, (b, kl, ka) in enumerate(zip(bodies, lin, ang)):
        if kl != 1.0:
            coef[i, 0:2] = b.mass * (kl - 1.0) / h
        if ka != 1.0:
            coef[i, 2] = b.moment * (ka - 1.0) / h
    return coef


class BodyIO:
    """The step loop shared by the body I/O classes; they supply the reads and writes it calls."""

    def refresh(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def apply_damping(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def start_recording(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def record(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def recorded(self) -> tuple[np.ndarray, ContactBlock]:  # pragma: no cover - abstract
        raise NotImplementedError

    def poses(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def velocities(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def angles(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def angular_velocities(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def contacts(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def loop(self, step: Callable[[float], None], h: float, n_substeps: int, n_steps: int,
             before_step: Callable[[int], bool | None] | None = None,
             stop: Callable[[int], bool | None] | None = None,
             at: Mapping[int, Callable[[], Any]] | None = None) -> int:
        """Run up to ``n_steps`` world steps of ``n_substeps`` calls of ``step(h)``, recording each world step.

        The loop of :meth:`~.world.PhysicsWorld.run` (see there for
        ``before_step``, ``stop`` and ``at``); returns the number of world
        steps taken. :meth:`recorded` then gives their poses and contacts.
        """
        substeps = range(n_substeps)
        self.refresh()  # (a body may have been set directly since the last step)
        self.start_recording()
        t = 0
        while t < n_steps:
            if at is not None and t in at:
                at[t]()
            if before_step is not None and before_step(t):
                break
            for _ in substeps:
                self.apply_damping()  # (Chipmunk clears forces and torques after integrating them)
                step(h)
                self.refresh()
            self.record()
            t += 1
            if stop is not None and stop(t - 1):
                break
        return t


class PlainBodyIO(BodyIO):
    """Body I/O through pymunk's attribute API, one body at a time.

    Parameters
    ----------
    space : pymunk.Space
    bodies : sequence of pymunk.Body
        The world's dynamic (and kinematic) bodies, in the world's order.
    lin, ang : (n_bodies,) arrays
        Per-step linear and angular velocity factors ``d`` (1: no damping).
    object_body : pymunk.Body or None
        The body whose contact points are recorded.
    h : float
        The pymunk step.
    """

    def __init__(self, space: pymunk.Space, bodies: Sequence[pymunk.Body], lin: np.ndarray, ang: np.ndarray,
                 object_body: pymunk.Body | None, h: float) -> None:
        self._bodies = list(bodies)
        self._object_body = object_body
        coef = damping_coefficients(self._bodies, lin, ang, h)
        self._damped = [(i, b, float(c[0]), float(c[2])) for i, (b, c) in enumerate(zip(self._bodies, coef))
                        if c.any()]
        self._state = np.zeros((len(self._bodies), 6))  # x, y, angle, vx, vy, w
        self._poses: list[np.ndarray] = []
        self._contacts: list[np.ndarray] = []
        self.refresh()

    def refresh(self) -> None:
        """Read every body's pose and velocity."""
        st = self._state
        for i, b in enumerate(self._bodies):
            p, v = b.position, b.velocity
            st[i] = (p.x, p.y, b.angle, v.x, v.y, b.angular_velocity)

    def apply_damping(self) -> None:
        """Set every damped body's force and torque from the velocities last read."""
        st = self._state
        for i, b, cl, ca in self._damped:
            row = st[i]
            b.force = (cl * row[3], cl * row[4])
            b.torque = ca * row[5]

    def poses(self) -> np.ndarray:
        """(n_bodies, 3) x, y, angle (a copy)."""
        return self._state[:, :3].copy()

    def velocities(self) -> np.ndarray:
        """(n_bodies, 3) vx, vy, angular velocity (a copy)."""
        return self._state[:, 3:].copy()

    def angles(self) -> np.ndarray:
        """(n_bodies,) angles (a read-only view, valid until the next read)."""
        view = self._state[:, 2]
        view.flags.writeable = False
        return view

    def angular_velocities(self) -> np.ndarray:
        """(n_bodies,) angular velocities (a read-only view, valid until the next read)."""
        view = self._state[:, 5]
        view.flags.writeable = False
        return view

    def start_recording(self) -> None:
        """Start a command's recording (poses and contacts after each world step)."""
        self._poses = []
        self._contacts = []

    def record(self) -> None:
        """Append the current poses and the object's contact points to the recording."""
        self._poses.append(self._state[:, :3].copy())
        self._contacts.append(self.contacts() if self._object_body is not None else NO_CONTACTS)

    def recorded(self) -> tuple[np.ndarray, ContactBlock]:
        """The recording: ``(T, n_bodies, 3)`` poses and the ``T`` steps' contacts."""
        n = len(self._bodies)
        poses = np.array(self._poses).reshape(-1, n, 3)
        return poses, ContactBlock.from_arrays(self._contacts)

    def contacts(self) -> np.ndarray:
        """(k, 2) current contact points of the object: the midpoint of each contact's two points."""
        body = self._object_body
        if body is None:
            return np.zeros((0, 2))
        points: list[tuple[float, float]] = []

        def collect(arbiter: pymunk.Arbiter) -> None:
            for cp in arbiter.contact_point_set.points:
                a, b = cp.point_a, cp.point_b
                points.append(((a.x + b.x) / 2, (a.y + b.y) / 2))

        body.each_arbiter(collect)
        return np.array(points, dtype=float).reshape(-1, 2)
