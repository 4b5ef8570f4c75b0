"""What every robot is: a physics world, the SIP sensor, lazy sensing of each command, snapshots, listeners."""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from explauto_bimanual._validation import check_int

from .contacts import ContactBlock
from .events import Event, EventBlock
from .pusher_world import PusherWorld
from .sensing import Glance, Observation, SIPSensor, Trajectory
from .state import WorldState
from .torso_world import TorsoWorld

__all__ = ["GotoResult", "Robot", "RobotState"]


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

    def copy(self) -> RobotState:
        return RobotState(self.world.copy(), {k: np.array(v, copy=True) for k, v in self.sensor.items()})

    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        out = self.world.to_arrays(prefix + "world.")
        for k, v in self.sensor.items():
            out[prefix + "sensor." + k] = np.asarray(v)
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, Any], prefix: str = "") -> RobotState:
        sensor = {k[len(prefix) + 7:]: np.array(v) for k, v in arrays.items() if k.startswith(prefix + "sensor.")}
        return cls(WorldState.from_arrays(arrays, prefix + "world."), sensor)

    def equals(self, other: RobotState) -> bool:
        return self.world.equals(other.world) and self.sensor.keys() == other.sensor.keys() and all(
            np.array_equal(self.sensor[k], other.sensor[k], equal_nan=True) for k in self.sensor)


class Robot:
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
    sip_names: tuple[str, ...]
    sip_labels: tuple[str, ...]
    max_pending_steps = 2000

    def _init_robot(self) -> None:
        self._pending: list[tuple[np.ndarray, np.ndarray, ContactBlock]] = []  # (steps, poses, contacts) blocks
        self._pending_steps = 0
        self._command_start = self.world.steps + 1
        self._command_parts: list[Trajectory] = []
        self._listeners: list[Callable[[Trajectory], Any]] = []
        # (pending list, blocks of it included, glance): the last glance, valid while that list is pending
        self._glance: tuple[list[Any], int, Glance] | None = None

    def _run(self, n_steps: int, before_step: Callable[[int], bool | None] | None = None,
             stop: Callable[[int], bool | None] | None = None,
             at: Mapping[int, Callable[[], Any]] | None = None) -> int:
        """Run the world loop (see :meth:`PhysicsWorld.run`); returns the number of steps taken."""
        steps, poses, contacts = self.world.run(n_steps, before_step, stop, at)
        if len(steps):
            self._pending.append((steps, poses, contacts))
            self._pending_steps += len(steps)
            if self._pending_steps >= self.max_pending_steps or self._listeners:
                self._sync()
        return len(steps)

    def _sync(self) -> None:
        """Process every pending block through the sensor."""
        if not self._pending:
            return
        blocks = self._pending
        self._pending = []
        self._glance = None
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

    def _begin_command(self) -> None:
        self._command_start = self.world.steps + 1
        self._command_parts = []

    def add_listener(self, listener: Callable[[Trajectory], Any]) -> None:
        """Call ``listener(trajectory)`` with every sensed block, in order (e.g. event-based learners).

        While a listener is registered sensing is processed after every command.
        """
        if not callable(listener):
            raise TypeError("The 'listener' parameter of add_listener must be callable. Got %r instead." % (listener,))
        self._sync()
        self._listeners.append(listener)

    def remove_listener(self, listener: Callable[[Trajectory], Any]) -> None:
        self._sync()
        self._listeners.remove(listener)

    @contextlib.contextmanager
    def listeners_paused(self) -> Iterator[None]:
        """Within the block, no listener receives sensing (e.g. a look-ahead simulated and undone by
        :meth:`restore`); what was sensed before it is handed to them first."""
        self._sync()
        listeners, self._listeners = self._listeners, []
        try:
            yield
        finally:
            self._sync()
            self._listeners = listeners

    def glance(self) -> Glance:
        """The SIP positions, haptics and object pose now, as :meth:`observe` gives them, without processing the
        pending sensing (a :class:`~.sensing.Glance`: no velocities, no events).

        For loops that read the robot after every few steps, such as the grasp reflex: each call senses only the
        steps since the previous one, and the pending sensing stays lazy, so a loop of glances costs a fraction
        of a loop of :meth:`observe` and changes nothing.
        """
        if not self._pending:
            return self.sensor.glance()
        cached = self._glance
        if cached is not None and cached[0] is self._pending:
            _, done, glance = cached
        else:
            done, glance = 0, self.sensor.glance()
        for _, poses, contacts in self._pending[done:]:
            glance = self.sensor.glance_after(glance, poses, contacts)
        self._glance = (self._pending, len(self._pending), glance)
        return glance

    @property
    def last_trajectory(self) -> Trajectory | None:
        """Per-step sensing of the last command (a :class:`~.sensing.Trajectory`, or None)."""
        self._sync()
        return Trajectory.concatenate(self._command_parts)

    def observe(self) -> Observation:
        """Current :class:`~.sensing.Observation`; its ``events`` are those of the last command."""
        self._sync()
        obs = self.sensor.observation()
        return dataclasses.replace(obs, events=self.events)

    @property
    def events(self) -> tuple[Event, ...]:
        """Events of the last command (a tuple of :class:`~.sensing.Event`)."""
        self._sync()
        return tuple(e for part in self._command_parts for e in part.events)

    def sip_positions(self) -> np.ndarray:
        """Current SIP positions (n_sips, 2), computed from the world directly (no sensing needed)."""
        return self.sensor.sip_positions(self.world.body_poses())

    def idle(self, n_steps: int) -> int:
        """Let the world run ``n_steps`` with the current motor settings."""
        n = check_int(n_steps, "n_steps", low=0, high=10**7, owner="%s.idle" % type(self).__name__)
        self._begin_command()
        if n:
            self._run(n)
        return n

    def snapshot(self) -> RobotState:
        """A :class:`RobotState` of world + sensor; see :meth:`PhysicsWorld.snapshot`."""
        self._sync()
        return RobotState(self.world.snapshot(), self.sensor.get_state())

    def restore(self, state: RobotState) -> None:
        """Return to a :class:`RobotState` from :meth:`snapshot` (pending sensing is processed first)."""
        if not isinstance(state, RobotState):
            raise TypeError("The 'state' parameter of %s.restore must be a RobotState. Got %r instead."
                            % (type(self).__name__, state))
        self._sync()
        self.world.restore(state.world)
        self.sensor.set_state(state.sensor)
        self._begin_command()

    def reset_sensing(self) -> None:
        """Reset the sensor (velocity history, haptics, event detectors), as when the original moved the object."""
        self._sync()
        self.sensor.reset()
        positions = self.sensor.sip_positions(self.world.body_poses())
        self.sensor.positions = positions
        self.sensor._history[:] = positions[None]
        self.sensor.object_pose = self.world.object_pose()

    def set_object_pose(self, pose: Any) -> None:
        """Teleport the object; haptics and velocity history restart (as the original's ``setObjPos``)."""
        self._sync()
        self.world.set_object_pose(pose)
        self.reset_sensing()

    def object_pose(self) -> np.ndarray | None:
        return self.world.object_pose()

    def __getstate__(self) -> dict[str, Any]:
        self._sync()
        state = self.__dict__.copy()
        state["_listeners"] = []
        state["_glance"] = None
        return state


def _slice_trajectory(traj: Trajectory, k: int) -> Trajectory:
    if k == 0:
        return traj
    first = traj.steps[k] if k < len(traj.steps) else np.inf
    events = traj.events
    events = events.since(first) if isinstance(events, EventBlock) else tuple(e for e in events if e.step >= first)
    return Trajectory(traj.steps[k:], traj.body_poses[k:], traj.positions[k:], traj.velocities[k:],
                      traj.haptics[k:], events)


