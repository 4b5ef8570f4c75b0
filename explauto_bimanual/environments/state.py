"""A world's dynamic state as plain arrays: what a snapshot holds and a restore rebuilds from."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["WorldState"]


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

    def copy(self) -> WorldState:
        return WorldState(self.poses.copy(), self.velocities.copy(), self.motor_rates.copy(), int(self.steps),
                          {k: np.array(v, copy=True) for k, v in self.extra.items()})

    def to_arrays(self, prefix: str = "world.") -> dict[str, np.ndarray]:
        out = {prefix + "poses": self.poses, prefix + "velocities": self.velocities,
               prefix + "motor_rates": self.motor_rates, prefix + "steps": np.array(self.steps)}
        for k, v in self.extra.items():
            out[prefix + "extra." + k] = np.asarray(v)
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, Any], prefix: str = "world.") -> WorldState:
        extra = {k[len(prefix) + 6:]: np.array(v) for k, v in arrays.items() if k.startswith(prefix + "extra.")}
        state = [np.array(arrays[prefix + k], dtype=float) for k in ("poses", "velocities", "motor_rates")]
        steps = np.asarray(arrays[prefix + "steps"])
        # (saved states come from files: refuse what pymunk would take silently or assert on)
        if not all(np.isfinite(a).all() for a in state) or steps.shape != () or steps.dtype.kind not in "iu" \
                or steps < 0:
            raise ValueError("WorldState.from_arrays: poses, velocities and motor rates must be finite and steps a "
                             "non-negative int. Got steps %r." % (steps,))
        poses, velocities, motor_rates = state
        return cls(poses, velocities, motor_rates, int(steps), extra)

    def equals(self, other: WorldState) -> bool:
        """Bit-for-bit equality."""
        return (np.array_equal(self.poses, other.poses) and np.array_equal(self.velocities, other.velocities)
                and np.array_equal(self.motor_rates, other.motor_rates) and self.steps == other.steps
                and self.extra.keys() == other.extra.keys()
                and all(np.array_equal(self.extra[k], other.extra[k]) for k in self.extra))
