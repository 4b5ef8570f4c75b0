"""The mobile pusher's world: an e-puck-like disc that pushes the object from any direction."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import pymunk

from explauto_bimanual._validation import check_array, check_real

from .specs import CAT_PUSHER, MAX_PUSHER_RADIUS, ObjectSpec
from .world import PhysicsWorld, check_in_arena

__all__ = ["PusherWorld"]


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
    obj, object_pose, **kwargs
        See :class:`~.world.PhysicsWorld`.
    """

    def __init__(self, *, obj: ObjectSpec | str | None = "box", object_pose: npt.ArrayLike = (0.0, 1.3, 0.0),
                 radius: float = 0.2, start: npt.ArrayLike = (0.0, 0.3), max_force: float = 1000.0,
                 **kwargs: Any) -> None:
        self.radius = check_real(radius, "radius", low=0.0, low_inclusive=False, high=MAX_PUSHER_RADIUS,
                                 owner="PusherWorld")
        self.max_force = check_real(max_force, "max_force", low=0.0, low_inclusive=False, high=1e6,
                                    owner="PusherWorld")
        self._start = tuple(check_array(start, "start", shape=(2,), owner="PusherWorld"))
        if kwargs.get("walls", True):
            check_in_arena(self._start, "start", "PusherWorld")
        super().__init__(obj=obj, object_pose=object_pose, **kwargs)

    def _build_actuators(self, space: pymunk.Space) -> None:
        control = self._new_body("pusher_control", 0.0, 0.0, body_type=pymunk.Body.KINEMATIC)
        control.position = self._start
        space.add(control)
        body = self._new_body("pusher", self.object_damping, self.angular_damping)
        body.position = self._start
        shape = pymunk.Circle(body, self.radius)
        shape.density = 1.0
        shape.friction = self.shape_friction
        shape.filter = pymunk.ShapeFilter(categories=CAT_PUSHER)
        self._add_shape(shape, "pusher", body)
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
    def pusher_index(self) -> int:
        return self._bodies.index(self._pusher)

    def pusher_position(self) -> np.ndarray:
        return np.array(self._pusher.position)

    def set_velocity(self, velocity: npt.ArrayLike) -> None:
        """Drive the disc at ``velocity`` (vx, vy) units/s."""
        v = check_array(velocity, "velocity", shape=(2,), owner="PusherWorld.set_velocity")
        self._control.velocity = (float(v[0]), float(v[1]))

    def stop(self) -> None:
        self._control.velocity = (0.0, 0.0)

    def set_pusher_position(self, position: npt.ArrayLike) -> None:
        """Teleport the disc (and its control body) to ``position``, at rest."""
        p = check_array(position, "position", shape=(2,), owner="PusherWorld.set_pusher_position")
        if self.walls:
            check_in_arena(p, "position", "PusherWorld.set_pusher_position")
        for b in (self._control, self._pusher):
            b.position = (float(p[0]), float(p[1]))
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self._teleported([self._control, self._pusher])

    def motor_speeds(self) -> np.ndarray:
        return np.array(self._control.velocity)
