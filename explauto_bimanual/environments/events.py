"""Sensory events: a change of speed or of the haptic signal of one SIP, with its causal context.

:class:`Event` is one event; :class:`EventBlock` holds the events of a sensed
block as arrays and makes :class:`Event` objects only when they are read. The
sensor (:mod:`.sensing`) detects them.
"""

from __future__ import annotations

import collections.abc
from collections.abc import Iterator
from typing import Literal, TypeAlias, overload

import numpy as np

__all__ = ["EVENT_KINDS", "Event", "EventBlock"]

#: The event kinds: speed onset/offset and haptic onset/offset.
EVENT_KINDS = ("speed_up", "speed_down", "touch", "release")

#: A sensed block's per-step arrays: SIP positions (T, n, 2), velocities (T, n, 2), haptics (T, n), object poses
#: (T, 3) or None; the same four for one step in an :class:`Event`.
SensedArrays: TypeAlias = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]
#: One field of an :class:`Event` seen as a tuple.
EventField: TypeAlias = int | str | tuple[int, ...] | np.ndarray | None


class Event:
    """A sensory event of SIP ``sip`` at world step ``step``.

    ``positions``/``velocities``/``haptics`` hold every SIP's state at that
    step (read-only arrays); ``context`` is the causal context (indices of the
    other SIPs that are moving or touching); ``object_pose`` is (x, y, angle)
    or None.

    Behaves like the named tuple ``(step, sip, kind, context, positions,
    velocities, haptics, object_pose)`` (iteration, indexing, ``len``,
    pickling). Events made by the sensor read their arrays lazily from the
    sensed block (rows of read-only arrays), so that an event costs no array
    until it is looked at.
    """

    __slots__ = ("step", "sip", "kind", "context", "_block", "_t", "_arrays")
    _fields = ("step", "sip", "kind", "context", "positions", "velocities", "haptics", "object_pose")

    step: int
    sip: int
    kind: str
    context: tuple[int, ...]
    _block: SensedArrays | None  # the sensed block's arrays, read at row _t
    _t: int | None
    _arrays: SensedArrays | None  # or this event's own arrays

    def __init__(self, step: int, sip: int, kind: str, context: tuple[int, ...], positions: np.ndarray,
                 velocities: np.ndarray, haptics: np.ndarray, object_pose: np.ndarray | None) -> None:
        self.step, self.sip, self.kind, self.context = step, sip, kind, context
        self._arrays = (positions, velocities, haptics, object_pose)
        self._block = self._t = None

    @classmethod
    def _from_block(cls, step: int, sip: int, kind: str, context: tuple[int, ...], block: SensedArrays,
                    t: int) -> Event:
        e = cls.__new__(cls)
        e.step, e.sip, e.kind, e.context = step, sip, kind, context
        e._block, e._t, e._arrays = block, t, None
        return e

    @overload
    def _get(self, k: Literal[0, 1, 2]) -> np.ndarray: ...

    @overload
    def _get(self, k: Literal[3]) -> np.ndarray | None: ...

    def _get(self, k: int) -> np.ndarray | None:
        if self._arrays is not None:
            return self._arrays[k]
        assert self._block is not None and self._t is not None  # an event holds its arrays or a block row
        a = self._block[k]
        return None if a is None else a[self._t]

    @property
    def positions(self) -> np.ndarray:
        return self._get(0)

    @property
    def velocities(self) -> np.ndarray:
        return self._get(1)

    @property
    def haptics(self) -> np.ndarray:
        return self._get(2)

    @property
    def object_pose(self) -> np.ndarray | None:
        return self._get(3)

    def _tuple(self) -> tuple[int, int, str, tuple[int, ...], np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        return (self.step, self.sip, self.kind, self.context, self._get(0), self._get(1), self._get(2), self._get(3))

    def __iter__(self) -> Iterator[EventField]:
        return iter(self._tuple())

    def __len__(self) -> int:
        return 8

    @overload
    def __getitem__(self, i: int) -> EventField: ...

    @overload
    def __getitem__(self, i: slice) -> tuple[EventField, ...]: ...

    def __getitem__(self, i: int | slice) -> EventField | tuple[EventField, ...]:
        return self._tuple()[i]

    def __reduce__(self) -> tuple[type[Event], tuple[EventField, ...]]:
        return (Event, self._tuple())

    def __repr__(self) -> str:
        return "Event(step=%d, sip=%d, kind=%r, context=%r)" % (self.step, self.sip, self.kind, self.context)


class EventBlock(collections.abc.Sequence[Event]):
    """The events of one sensed block: a read-only sequence whose :class:`Event` objects are made on first use.

    Detecting events is vectorised; making thousands of Python objects is not
    (and allocating them wakes the garbage collector), so a block keeps its
    events as arrays until something iterates, indexes or converts it. Events
    are sorted by step, then SIP, then kind.
    """

    __slots__ = ("_steps", "_sips", "_orders", "_keys", "_rows", "_kinds", "_cache", "_n_sips", "_block", "_items")

    def __init__(self, steps: np.ndarray, sips: np.ndarray, orders: np.ndarray, keys: np.ndarray, rows: np.ndarray,
                 kinds: tuple[str, ...], cache: dict[int, tuple[int, ...]], n_sips: int, block: SensedArrays) -> None:
        self._steps, self._sips, self._orders, self._keys, self._rows = steps, sips, orders, keys, rows
        self._kinds, self._cache, self._n_sips, self._block = kinds, cache, n_sips, block
        self._items: tuple[Event, ...] | None = None

    def _all(self) -> tuple[Event, ...]:
        if self._items is None:
            make = Event._from_block
            cache, n, kinds, block = self._cache, self._n_sips, self._kinds, self._block
            out = []
            for t, i, od, st, key in zip(self._rows.tolist(), self._sips.tolist(), self._orders.tolist(),
                                         self._steps.tolist(), self._keys.tolist()):
                ctx = cache.get(key)
                if ctx is None:  # contexts as bit masks: each distinct (mask, sip) tuple is built once
                    code = key // n
                    ctx = cache[key] = tuple(j for j in range(n) if code >> j & 1 and j != i)
                out.append(make(st, i, kinds[od], ctx, block, t))
            self._items = tuple(out)
        return self._items

    def since(self, step: float) -> EventBlock:
        """The events at world steps >= ``step`` (another lazy block)."""
        k = int(np.searchsorted(self._steps, step))
        if k == 0:
            return self
        part = EventBlock(self._steps[k:], self._sips[k:], self._orders[k:], self._keys[k:], self._rows[k:],
                          self._kinds, self._cache, self._n_sips, self._block)
        if self._items is not None:
            part._items = self._items[k:]
        return part

    def __len__(self) -> int:
        return len(self._steps)

    def __bool__(self) -> bool:
        return len(self._steps) > 0

    @overload
    def __getitem__(self, i: int) -> Event: ...

    @overload
    def __getitem__(self, i: slice) -> tuple[Event, ...]: ...

    def __getitem__(self, i: int | slice) -> Event | tuple[Event, ...]:
        return self._all()[i]

    def __iter__(self) -> Iterator[Event]:
        return iter(self._all())

    def __repr__(self) -> str:
        return "EventBlock(%d events)" % len(self)
