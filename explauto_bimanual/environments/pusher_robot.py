"""The mobile pusher robot: an e-puck-like disc, its SIPs and its commands."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from explauto_bimanual._validation import check_array, check_choice, check_int, check_real

from .pusher_world import PusherWorld
from .robot import GotoResult, Robot
from .sensing import SensorConfig, SIPSensor, SIPSpec
from .specs import OBJECTS

__all__ = ["MobilePusher"]


class MobilePusher(Robot):
    """An e-puck-like disc that pushes the object from any direction (paper's Fig. 2, Fig. 6 right).

    SIPs: p0 the pusher centre, then (with an object) its centre and marker,
    with the same velocity/haptic/event definitions as the torso.

    Commands: :meth:`goto` (absolute: drive to a position with a proportional
    velocity controller, settle within ``tolerance``), :meth:`delta` (velocity
    ``speed_gain * dm`` for ``hold`` steps, braked for the rest of ``total``).
    """

    world: PusherWorld

    def __init__(self, *, obj: str | None = "box", object_pose: npt.ArrayLike = (0.0, 1.3, 0.0), radius: float = 0.2,
                 start: npt.ArrayLike = (0.0, 0.3), max_force: float = 1000.0, speed_gain: float = 5.0,
                 position_gain: float = 10.0, max_speed: float = 3.0, hold_steps: int = 10, total_steps: int = 25,
                 goto_tolerance: float = 0.01, goto_max_steps: int = 1000, sensor_config: SensorConfig | None = None,
                 **world_kwargs: Any) -> None:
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
            oi, spec = w.object_index, w.object_spec
            assert oi is not None and spec is not None  # has_object
            sips.append(SIPSpec("object_centre", oi, (0.0, 0.0), True, "object"))
            sips.append(SIPSpec("object_marker", oi, spec.marker, spec.marker_rotates, "object"))
        self.sip_names = tuple(s.name for s in sips)
        self.sip_labels = ("p0",) + tuple("s%d" % i for i in range(1, len(sips)))
        self.object_sips = tuple(range(1, len(sips)))
        cfg = sensor_config if sensor_config is not None else SensorConfig()
        self.sensor = SIPSensor(sips, cfg, object_body=w.object_index if w.has_object else None)
        self._init_robot()
        self.reset_sensing()

    def position(self) -> np.ndarray:
        return self.world.pusher_position()

    def set_position(self, position: npt.ArrayLike) -> None:
        """Teleport the pusher (at rest); sensing restarts."""
        self._sync()
        self.world.set_pusher_position(position)
        self._begin_command()
        self.reset_sensing()

    def delta(self, dm: npt.ArrayLike) -> None:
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

    def push(self, velocity: npt.ArrayLike, n_steps: int) -> None:
        """Drive at ``velocity`` (units/s) for ``n_steps`` steps, then brake (no extra steps)."""
        v = check_array(velocity, "velocity", shape=(2,), owner="MobilePusher.push")
        n = check_int(n_steps, "n_steps", low=1, high=10**7, owner="MobilePusher.push")
        self._begin_command()
        self.world.set_velocity(v)
        self._run(n)
        self.world.stop()

    def goto(self, target: npt.ArrayLike) -> GotoResult:
        """Drive to ``target`` (x, y) with a proportional velocity controller; returns a GotoResult."""
        tgt = check_array(target, "target", shape=(2,), owner="MobilePusher.goto")
        world = self.world
        self._begin_command()

        def before(t: int) -> None:
            err = tgt - world.pusher_position()
            v = self.position_gain * err
            speed = np.linalg.norm(v)
            if speed > self.max_speed:
                v *= self.max_speed / speed
            world.set_velocity(v)

        def stop(t: int) -> bool:
            return bool(np.linalg.norm(tgt - world.pusher_position()) <= self.goto_tolerance)

        n = self._run(self.goto_max_steps, before, stop)
        world.stop()
        err = float(np.linalg.norm(tgt - world.pusher_position()))
        return GotoResult(n, err, "converged" if err <= self.goto_tolerance else "max_steps")

