"""Sensing: sensory interest points (SIPs), velocities, haptic signals and events.

This layer knows nothing of pymunk. It turns a block of recorded body poses
(``(T, n_bodies, 3)``: x, y, angle per world step) and the object's contact
points per step into, for every SIP and step, a position, a velocity and a
haptic signal, and detects events. Formulas and defaults follow the authors'
code (``original-implementation-facts.md`` §3-§4):

* **position**: a point fixed on a body (e.g. the distal end of a link), or a
  point at a fixed *world-axes* offset from a body's origin (the circle's
  lateral marker);
* **velocity**: ``v_t = gain * (p_t - p_{t-lag})`` with gain 5 and lag 7 steps,
  zero until ``lag + 1`` samples exist since the last reset, rescaled to unit
  norm when ``|v| > 1`` (so ``|v|`` is in [0, 1]);
* **haptic**: every step ``h <- h / decay`` (1.3), then, if an object contact
  point lies within ``haptic_radius`` (0.5) of the SIP, ``h = 1 - d / radius``
  for the nearest one. Object SIPs get haptics too;
* **events** (the paper's definition, §2.5): a change of speed of a SIP (its
  ``|v|`` rising to ``speed_on`` or falling below ``speed_off``) or a change of
  its haptic signal (``h`` rising to ``haptic_on``, falling below
  ``haptic_off``). Each event carries its causal context
  ``C = {s_j : j != i, h_j > context_haptic or |v_j| > context_speed}`` and a
  copy of every SIP's state at that step. ``event_kinds=('speed_up',)``,
  ``context_sips=<arm SIPs>``, ``context_haptic=0.3``, ``context_speed=inf``
  reproduces the original code (onsets only, arm SIPs touching the object).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from explauto_bimanual import _kernels
from explauto_bimanual._validation import check_choice, check_int, check_real

from .contacts import ContactBlock, StepContacts
from .events import EVENT_KINDS, Event, EventBlock

__all__ = ["EVENT_KINDS", "Event", "Glance", "Observation", "SIPSpec", "SIPSensor", "SensorConfig", "Trajectory"]

@dataclasses.dataclass(frozen=True)
class SIPSpec:
    """Where a SIP sits: ``offset`` in the frame of dynamic body ``body``.

    With ``rotates=False`` the offset is in world axes from the body origin
    (the point does not turn with the body).
    """

    name: str
    body: int
    offset: tuple[float, float] = (0.0, 0.0)
    rotates: bool = True
    group: str = "arm"  # 'arm', 'object' or 'pusher'


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    """Sensing constants (defaults: the original code's, events per the paper)."""

    velocity_gain: float = 5.0
    velocity_lag: int = 7
    max_speed: float = 1.0
    haptic_radius: float = 0.5
    haptic_decay: float = 1.3
    speed_on: float = 0.2
    speed_off: float = 0.2
    haptic_on: float = 0.3
    haptic_off: float = 0.1
    event_kinds: tuple[str, ...] = EVENT_KINDS
    context_speed: float = 0.01
    context_haptic: float = 0.01
    context_sips: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        o = "SensorConfig"
        check_real(self.velocity_gain, "velocity_gain", low=0.0, low_inclusive=False, owner=o)
        check_int(self.velocity_lag, "velocity_lag", low=1, high=10000, owner=o)
        check_real(self.max_speed, "max_speed", low=0.0, low_inclusive=False, owner=o)
        check_real(self.haptic_radius, "haptic_radius", low=0.0, low_inclusive=False, owner=o)
        check_real(self.haptic_decay, "haptic_decay", low=1.0, owner=o)
        check_real(self.speed_on, "speed_on", low=0.0, low_inclusive=False, owner=o)
        check_real(self.speed_off, "speed_off", low=0.0, high=self.speed_on, owner=o)
        check_real(self.haptic_on, "haptic_on", low=0.0, low_inclusive=False, high=1.0, owner=o)
        check_real(self.haptic_off, "haptic_off", low=0.0, high=self.haptic_on, owner=o)
        for k in self.event_kinds:
            check_choice(k, "event_kinds", EVENT_KINDS, owner=o)
        if self.context_speed != np.inf:
            check_real(self.context_speed, "context_speed", low=0.0, owner=o)
        if self.context_haptic != np.inf:
            check_real(self.context_haptic, "context_haptic", low=0.0, owner=o)

    @classmethod
    def original(cls, arm_sips: Iterable[int] = (0, 1, 2, 3, 4, 5)) -> SensorConfig:
        """The authors' code: speed onsets only; context = arm SIPs with h > 0.3."""
        return cls(event_kinds=("speed_up",), context_speed=np.inf, context_haptic=0.3,
                   context_sips=tuple(arm_sips))


@dataclasses.dataclass(frozen=True)
class Observation:
    """What the robot senses now (copies; never aliases internal state)."""

    positions: np.ndarray  # (n_sips, 2)
    velocities: np.ndarray  # (n_sips, 2)
    haptics: np.ndarray  # (n_sips,)
    object_pose: np.ndarray | None  # (x, y, angle)
    events: tuple[Event, ...]  # events of the last command
    sip_names: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class Glance:
    """The SIP positions, haptic signals and object pose after the last world step, as an :class:`Observation`
    would give them, without velocities or events (read-only arrays; see :meth:`Robot.glance`).

    ``hap_value`` and ``hap_age`` are the haptic state behind ``haptics`` (``h = value * decay^-age``).
    """

    positions: np.ndarray  # (n_sips, 2)
    haptics: np.ndarray  # (n_sips,)
    object_pose: np.ndarray | None  # (x, y, angle)
    hap_value: np.ndarray  # (n_sips,)
    hap_age: np.ndarray  # (n_sips,)


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Per-step sensing of the last command (for plots and animations)."""

    steps: np.ndarray  # (T,) world step index
    body_poses: np.ndarray  # (T, n_bodies, 3)
    positions: np.ndarray  # (T, n_sips, 2)
    velocities: np.ndarray  # (T, n_sips, 2)
    haptics: np.ndarray  # (T, n_sips)
    events: Sequence[Event]  # a tuple or the sensor's lazy EventBlock

    @classmethod
    def concatenate(cls, parts: Iterable[Trajectory | None]) -> Trajectory | None:
        """One trajectory of consecutive ones (None and empty parts are skipped; None if nothing is left)."""
        kept = [p for p in parts if p is not None and len(p.steps)]
        if not kept:
            return None
        return cls(np.concatenate([p.steps for p in kept]), np.concatenate([p.body_poses for p in kept]),
                   np.concatenate([p.positions for p in kept]), np.concatenate([p.velocities for p in kept]),
                   np.concatenate([p.haptics for p in kept]), tuple(e for p in kept for e in p.events))


class SIPSensor:
    """Computes SIP signals and events from recorded body poses and contacts.

    Parameters
    ----------
    sips : sequence of SIPSpec
    config : SensorConfig
    object_body : int or None
        Index of the object body (its pose is attached to events).
    """

    def __init__(self, sips: Iterable[SIPSpec], config: SensorConfig | None = None,
                 object_body: int | None = None) -> None:
        self.sips = tuple(sips)
        if not self.sips:
            raise ValueError("The 'sips' parameter of SIPSensor must not be empty.")
        self.config = SensorConfig() if config is None else config
        if not isinstance(self.config, SensorConfig):
            raise TypeError("The 'config' parameter of SIPSensor must be a SensorConfig. Got %r instead."
                            % (self.config,))
        self.object_body = object_body
        n = len(self.sips)
        self._bodies = np.array([s.body for s in self.sips])
        self._offsets = np.array([s.offset for s in self.sips], dtype=float)
        self._rotates = np.array([s.rotates for s in self.sips])
        self._n_body_rows = int(self._bodies.max()) + 1  # poses need at least these rows
        # what glance_state reads unchecked: integer bodies >= 0, (n, 2) float offsets, bool rotates
        self._kernel_specs = (self._bodies.dtype.kind in "iu" and int(self._bodies.min()) >= 0
                              and self._offsets.shape == (n, 2) and self._rotates.dtype == bool)
        if self.config.context_sips is None:
            self._context_mask = np.ones(n, dtype=bool)
        else:
            self._context_mask = np.zeros(n, dtype=bool)
            self._context_mask[list(self.config.context_sips)] = True
        self._kinds = frozenset(self.config.event_kinds)
        # (context bit mask, sip) -> context tuple; pure, never reset
        self._context_cache: dict[int, tuple[int, ...]] = {}
        self.reset()

    @property
    def n_sips(self) -> int:
        return len(self.sips)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.sips)

    def index(self, sip: int | np.integer | str) -> int:
        """The index of a SIP given as an int, ``'s<k>'`` or its name (e.g. ``'object_centre'``).

        >>> from explauto_bimanual.environments import BimanualTorso
        >>> sensor = BimanualTorso(obj="box").sensor
        >>> sensor.index("s6"), sensor.index("object_centre"), sensor.index(3)
        (6, 6, 3)
        """
        n = self.n_sips
        if isinstance(sip, (int, np.integer)) and not isinstance(sip, bool):
            if 0 <= int(sip) < n:
                return int(sip)
        elif isinstance(sip, str):
            if sip in self.names:
                return self.names.index(sip)
            if sip[:1] == "s" and sip[1:].isdigit() and int(sip[1:]) < n:
                return int(sip[1:])
        raise ValueError("Unknown SIP %r: expected an index 0..%d, 's0'..'s%d' or one of %s"
                         % (sip, n - 1, n - 1, ", ".join(self.names)))

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the history (velocities restart from zero, haptics to 0, detectors re-armed)."""
        n = self.n_sips
        lag = self.config.velocity_lag
        self._history: np.ndarray = np.zeros((lag, n, 2))  # the last `lag` positions, oldest first
        self._count = 0  # samples since reset
        self.positions: np.ndarray = np.zeros((n, 2))
        self.velocities: np.ndarray = np.zeros((n, 2))
        self.haptics: np.ndarray = np.zeros(n)
        # h = value * decay^-age: the value at the last contact and the steps since
        # (exactly the same whatever the block boundaries).
        self._hap_value: np.ndarray = np.zeros(n)
        self._hap_age: np.ndarray = np.zeros(n)
        self._moving: np.ndarray = np.zeros(n, dtype=bool)
        self._touching: np.ndarray = np.zeros(n, dtype=bool)
        self.object_pose: np.ndarray | None = None
        self.events: Sequence[Event] = ()

    def get_state(self) -> dict[str, np.ndarray]:
        """Arrays describing the sensor state (for snapshots and checkpoints)."""
        return {"history": self._history.copy(), "count": np.array(self._count), "positions": self.positions.copy(),
                "velocities": self.velocities.copy(), "haptics": self.haptics.copy(), "moving": self._moving.copy(),
                "touching": self._touching.copy(), "hap_value": self._hap_value.copy(), "hap_age": self._hap_age.copy(),
                "object_pose": np.full(3, np.nan) if self.object_pose is None else self.object_pose.copy()}

    def set_state(self, state: Mapping[str, npt.ArrayLike]) -> None:
        """Restore :meth:`get_state`'s output; shapes and values are checked first (states come from files too)."""
        current = {"history": self._history, "positions": self.positions, "velocities": self.velocities,
                   "haptics": self.haptics, "hap_value": self._hap_value, "hap_age": self._hap_age,
                   "moving": self._moving, "touching": self._touching, "object_pose": np.zeros(3)}
        new = {k: np.array(state[k], dtype=bool if k in ("moving", "touching") else float) for k in current}
        count = np.asarray(state["count"])
        bad = [k for k in current if new[k].shape != current[k].shape
               or (k != "object_pose" and not np.isfinite(new[k]).all())]
        if bad or count.shape != () or count.dtype.kind not in "iu" or count < 0:
            raise ValueError("SIPSensor.set_state: %s must have this sensor's shapes and finite values, count a "
                             "non-negative int (got %r)" % (bad or "the arrays", count))
        self._history = new["history"]
        self._count = int(count)
        self.positions = new["positions"]
        self.velocities = new["velocities"]
        self.haptics = new["haptics"]
        self._hap_value = new["hap_value"]
        self._hap_age = new["hap_age"]
        self._moving = new["moving"]
        self._touching = new["touching"]
        op = new["object_pose"]
        self.object_pose = None if np.isnan(op).any() else op
        self.events = ()

    # ------------------------------------------------------------------ geometry
    def sip_positions(self, poses: np.ndarray) -> np.ndarray:
        """SIP positions for body poses ``(..., n_bodies, 3)`` -> ``(..., n_sips, 2)``."""
        p = poses[..., self._bodies, :]
        angle = np.where(self._rotates, p[..., 2], 0.0)
        c, s = np.cos(angle), np.sin(angle)
        ox, oy = self._offsets[:, 0], self._offsets[:, 1]
        x = p[..., 0] + c * ox - s * oy
        y = p[..., 1] + s * ox + c * oy
        return np.stack([x, y], axis=-1)

    # ------------------------------------------------------------------ processing
    def process(self, steps: npt.ArrayLike, poses: np.ndarray,
                contacts: ContactBlock | Iterable[StepContacts]) -> Trajectory:
        """Advance the sensor over a block of ``T`` world steps.

        Parameters
        ----------
        steps : (T,) int array
            World step index of each sample.
        poses : (T, n_bodies, 3) array
            Body poses after each step.
        contacts : ContactBlock or sequence of T arrays of shape (k_t, 2)
            Object contact points after each step.

        Returns
        -------
        Trajectory
        """
        cfg = self.config
        T = len(poses)
        n = self.n_sips
        if T == 0:
            self.events = ()
            return Trajectory(np.zeros(0, dtype=int), poses, np.zeros((0, n, 2)), np.zeros((0, n, 2)),
                              np.zeros((0, n)), ())
        pos = self.sip_positions(poses)  # (T, n, 2)
        lag = cfg.velocity_lag

        # Velocity: gain * (p_t - p_{t-lag}); zero until lag+1 samples since reset.
        full = np.concatenate([self._history, pos], axis=0)  # (lag + T, n, 2)
        vel = full[lag:] - full[:-lag]
        vel *= cfg.velocity_gain
        if self._count < lag:
            first_valid = lag - self._count
            vel[:first_valid] = 0.0
        else:
            first_valid = 0
        speed = np.sqrt(np.einsum("tij,tij->ti", vel, vel))
        over = speed > cfg.max_speed
        if over.any():
            vel[over] *= (cfg.max_speed / speed[over])[:, None]
            np.minimum(speed, cfg.max_speed, out=speed)

        # Haptics: nearest contact within the radius, else geometric decay, as
        # h = value * decay^-age (value at the last contact, age = steps since).
        block = ContactBlock.from_arrays(contacts)
        if len(block) != T:
            raise ValueError("SIPSensor.process needs one contact array per pose; got %d poses and %d contact "
                             "arrays" % (T, len(block)))
        value, age = _haptic_rows(self._hap_value, self._hap_age, pos, block, cfg.haptic_radius)
        hap = value * _decay_factors(cfg.haptic_decay, age)

        # Events: hysteresis state machines (vectorised), skipped when nothing can change.
        _frozen(pos)
        _frozen(vel)
        _frozen(hap)
        object_poses = None if self.object_body is None else _frozen(poses[:, self.object_body, :])
        moving = _hysteresis(speed, cfg.speed_on, cfg.speed_off, self._moving, first_valid)
        touching = _hysteresis(hap, cfg.haptic_on, cfg.haptic_off, self._touching, 0)
        events: Sequence[Event] = ()
        if moving is not None or touching is not None:
            events = self._events(steps, pos, vel, speed, hap, object_poses,
                                  moving if moving is not None else np.broadcast_to(self._moving, (T, n)),
                                  touching if touching is not None else np.broadcast_to(self._touching, (T, n)))
            if moving is not None:
                self._moving = moving[-1].copy()
            if touching is not None:
                self._touching = touching[-1].copy()

        # Commit state.
        self._history = full[-lag:].copy()
        self._count += T
        self.positions = pos[-1].copy()
        self.velocities = vel[-1].copy()
        self.haptics = hap[-1].copy()
        self._hap_value = np.array(value[-1], dtype=float)
        self._hap_age = np.array(age[-1], dtype=float)
        self.object_pose = None if object_poses is None else object_poses[-1].copy()
        self.events = events
        return Trajectory(_frozen(np.asarray(steps)), _frozen(poses), pos, vel, hap, events)

    def glance(self) -> Glance:
        """The :class:`Glance` of the processed state (the positions, haptics and object pose after the last
        processed step)."""
        op = None if self.object_pose is None else _frozen(self.object_pose.copy())
        return Glance(_frozen(self.positions.copy()), _frozen(self.haptics.copy()), op,
                      _frozen(self._hap_value.copy()), _frozen(self._hap_age.copy()))

    def glance_after(self, glance: Glance, poses: np.ndarray, contacts: ContactBlock) -> Glance:
        """The :class:`Glance` after a further block of world steps (poses ``(T, n_bodies, 3)`` and their contacts
        following the state of ``glance``), without processing or committing anything.

        Its values are those :meth:`process` computes at the block's last step, by the same operations (a test
        checks bit-for-bit equality), at a fraction of the cost: no velocities, no events, no trajectory.
        """
        block = ContactBlock.from_arrays(contacts)
        if len(block) != len(poses) or not len(poses):
            raise ValueError("SIPSensor.glance_after needs one contact array per pose, at least one; got %d poses "
                             "and %d contact arrays" % (len(poses), len(block)))
        radius = self.config.haptic_radius
        if "glance" in _kernels.ENABLED and self._kernel_inputs(glance, poses, block):
            pos, value, age = _kernels.glance_state(poses, self._bodies, self._rotates, self._offsets, block.points,
                                                    block.step_index, glance.hap_value, glance.hap_age, radius)
        else:  # the reference
            all_pos = self.sip_positions(poses)
            values, ages = _haptic_rows(glance.hap_value, glance.hap_age, all_pos, block, radius)
            pos, value, age = all_pos[-1].copy(), values[-1].copy(), ages[-1].copy()
        hap = value * _decay_factors(self.config.haptic_decay, age)
        op = None if self.object_body is None else _frozen(poses[-1, self.object_body, :].copy())
        return Glance(_frozen(pos), _frozen(hap), op, _frozen(value), _frozen(age))

    def _kernel_inputs(self, glance: Glance, poses: np.ndarray, block: ContactBlock) -> bool:
        """Whether :func:`~explauto_bimanual._kernels.glance_state` may read these (it checks no shape, type or
        index)."""
        n = self.n_sips
        pts, steps = block.points, block.step_index
        return (self._kernel_specs and type(poses) is np.ndarray and poses.dtype == np.float64 and poses.ndim == 3
                and poses.shape[1] >= self._n_body_rows and poses.shape[2] == 3
                and all(type(a) is np.ndarray and a.dtype == np.float64 and a.shape == (n,)
                        for a in (glance.hap_value, glance.hap_age))
                and type(pts) is np.ndarray and pts.dtype == np.float64 and pts.ndim == 2 and pts.shape[1] == 2
                and type(steps) is np.ndarray and steps.dtype == np.int64 and steps.shape == (len(pts),)
                and (not len(steps) or (int(steps.min()) >= 0 and int(steps.max()) < len(poses))))

    def _events(self, steps: npt.ArrayLike, pos: np.ndarray, vel: np.ndarray, speed: np.ndarray, hap: np.ndarray,
                object_poses: np.ndarray | None, moving: np.ndarray, touching: np.ndarray) -> Sequence[Event]:
        cfg = self.config
        prev_m = np.concatenate([self._moving[None, :], moving[:-1]])
        prev_t = np.concatenate([self._touching[None, :], touching[:-1]])
        kinds = self._kinds
        changes: list[tuple[str, np.ndarray]] = []
        if "speed_up" in kinds:
            changes.append(("speed_up", moving & ~prev_m))
        if "speed_down" in kinds:
            changes.append(("speed_down", ~moving & prev_m))
        if "touch" in kinds:
            changes.append(("touch", touching & ~prev_t))
        if "release" in kinds:
            changes.append(("release", ~touching & prev_t))
        ts_parts: list[np.ndarray] = []
        idx_parts: list[np.ndarray] = []
        ord_parts: list[np.ndarray] = []
        for order, (_, mask) in enumerate(changes):
            ts, idx = np.nonzero(mask)
            if len(ts):
                ts_parts.append(ts)
                idx_parts.append(idx)
                ord_parts.append(np.full(len(ts), order))
        if not ts_parts:
            return ()
        ts, idx, orders = np.concatenate(ts_parts), np.concatenate(idx_parts), np.concatenate(ord_parts)
        o = np.lexsort((orders, idx, ts))  # by step, then SIP, then kind (the order of `changes`)
        ts, idx, orders = ts[o], idx[o], orders[o]
        active = ((hap[ts] > cfg.context_haptic) | (speed[ts] > cfg.context_speed)) & self._context_mask[None, :]
        n = active.shape[1]
        # contexts as bit masks: the tuples of the few distinct (mask, sip) pairs are built once
        keys = (active.astype(np.int64) @ (1 << np.arange(n, dtype=np.int64))) * n + idx
        return EventBlock(np.asarray(steps)[ts], idx, orders, keys, ts,
                          tuple(kind for kind, _ in changes), self._context_cache, n,
                          (pos, vel, hap, object_poses))  # read-only arrays; events read their rows lazily

    def observation(self) -> Observation:
        """The current :class:`Observation` (copies)."""
        return Observation(self.positions.copy(), self.velocities.copy(), self.haptics.copy(),
                           None if self.object_pose is None else self.object_pose.copy(), tuple(self.events),
                           self.names)


def _haptic_rows(value0: np.ndarray, age0: np.ndarray, pos: np.ndarray, block: ContactBlock, radius: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``(value, age)`` at every step of a block, from ``(value0, age0)`` before it: the haptic signal is
    ``value * decay^-age``, the value at the SIP's last contact within ``radius`` (``1 - d / radius`` for the
    nearest contact point) and the steps since (exactly the same whatever the block boundaries).

    ``pos`` are the SIPs' positions ``(T, n, 2)`` at the block's steps, ``block`` the contacts of those steps.
    """
    T, n = pos.shape[:2]
    ts = np.arange(1, T + 1, dtype=float)
    value = np.broadcast_to(value0, (T, n))
    age = age0[None, :] + ts[:, None]
    if len(block.points):
        # every step's contact points at once: (point, SIP) squared distances, then the minimum per step
        step_of = block.step_index  # sorted
        pts = block.points
        diff = pos[step_of] - pts[:, None, :]
        d2 = np.einsum("ijk,ijk->ij", diff, diff)
        starts = np.flatnonzero(np.concatenate(([True], step_of[1:] != step_of[:-1])))
        with_c = step_of[starts]
        dmin = np.full((T, n), np.inf)
        dmin[with_c] = np.sqrt(np.minimum.reduceat(d2, starts, axis=0))
        has = dmin < radius
        if has.any():
            contact_value = 1.0 - dmin / radius
            idx = np.arange(T)
            last = np.maximum.accumulate(np.where(has, idx[:, None], -1), axis=0)
            safe = np.maximum(last, 0)
            seen = last >= 0
            value = np.where(seen, contact_value[safe, np.arange(n)[None, :]], value)
            age = np.where(seen, (idx[:, None] - safe).astype(float), age)
    return value, age


_DECAY_TABLES: dict[float, np.ndarray] = {}


def _decay_factors(decay: float, age: np.ndarray) -> np.ndarray:
    """``decay ** -age`` for integral ``age >= 0``, through a table of the same ``np.power`` values.

    Bit-identical to ``np.power(decay, -age)`` (the table holds that function's
    own results) at a fraction of its cost; the table runs up to the first age
    whose factor underflows to 0.0, so older ages read that 0.0. Ages beyond a
    table that never reaches 0 (``decay`` very close to 1) fall back to ``np.power``.
    """
    table = _DECAY_TABLES.get(decay)
    if table is None:
        # 2**-1074 is the smallest double: decay**-k is 0.0 from about k = 1075 ln 2 / ln(decay) on
        size = 1 << 16 if decay <= 1.0 else int(min(1 << 16, math.ceil(1075 * math.log(2) / math.log(decay)) + 2))
        table = np.power(decay, -np.arange(size, dtype=float))
        _DECAY_TABLES[decay] = table
    k = age.astype(np.intp)
    if table[-1] == 0.0:
        return table[np.minimum(k, len(table) - 1)]
    if np.max(k, initial=0) < len(table):
        return table[k]
    return np.power(decay, -age)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _hysteresis(x: np.ndarray, on: float, off: float, initial: np.ndarray, first_valid: int) -> np.ndarray | None:
    """State per (t, i): becomes True where x >= on, False where x < off, else keeps the previous value.

    Rows before ``first_valid`` keep the previous state. Returns None when no
    state changes in the block (the common case), so callers can skip work.
    """
    up = x >= on
    down = x < off
    if first_valid:
        up[:first_valid] = False
        down[:first_valid] = False
    if not ((up.any(axis=0) & ~initial) | (down.any(axis=0) & initial)).any():
        return None
    T, n = x.shape
    # up and down exclude each other (off <= on): the state is whether the last of them was an up
    idx = np.where(up | down, np.arange(T)[:, None], -1)
    last = np.maximum.accumulate(idx, axis=0)
    return np.where(last >= 0, up[np.maximum(last, 0), np.arange(n)[None, :]], initial[None, :])
