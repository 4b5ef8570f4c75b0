"""The object's contact points over consecutive world steps, stored flat (numpy only, no pymunk)."""

from __future__ import annotations

import collections.abc
import operator
from collections.abc import Iterable, Sequence
from typing import TypeAlias, overload

import numpy as np
import numpy.typing as npt

__all__ = ["ContactBlock", "NO_CONTACTS"]

NO_CONTACTS = np.zeros((0, 2))
NO_CONTACTS.flags.writeable = False
_NO_STEPS = np.zeros(0, dtype=np.int64)
_NO_STEPS.flags.writeable = False
_EMPTY_BLOCKS: dict[int, ContactBlock] = {}

#: One step's contact points: a ``(k, 2)`` array or a sequence of ``k`` ``(x, y)`` pairs.
StepContacts: TypeAlias = np.ndarray | Sequence[Sequence[float]]


class ContactBlock(collections.abc.Sequence[np.ndarray]):
    """The object's contact points over ``T`` consecutive steps, stored flat.

    A sequence of ``T`` read-only ``(k_t, 2)`` arrays (``block[t]`` are the
    points after step ``t`` of the block), kept as one ``(K, 2)`` array
    :attr:`points` with the block step :attr:`step_index` ``(K,)`` of each
    point, sorted by step, so that vectorised consumers (the sensor's haptics)
    never split it into per-step arrays.
    """

    __slots__ = ("points", "step_index", "n_steps", "_bounds")
    points: np.ndarray
    step_index: np.ndarray
    n_steps: int
    _bounds: np.ndarray | None

    def __init__(self, points: npt.ArrayLike, step_index: npt.ArrayLike, n_steps: int) -> None:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        step_index = np.asarray(step_index, dtype=np.int64)
        if len(step_index) != len(points) or (len(step_index) and (
                step_index[0] < 0 or step_index[-1] >= n_steps or np.any(np.diff(step_index) < 0))):
            raise ValueError("ContactBlock needs one step index in [0, %d) per point, sorted; got %d points and "
                             "step indices %r" % (n_steps, len(points), step_index))
        self._set(points.copy(), step_index.copy(), int(n_steps))

    def _set(self, points: np.ndarray, step_index: np.ndarray, n_steps: int) -> ContactBlock:
        points.flags.writeable = False
        step_index.flags.writeable = False
        self.points = points
        self.step_index = step_index
        self.n_steps = n_steps
        self._bounds = None
        return self

    @classmethod
    def from_sorted_arrays(cls, points: np.ndarray, step_index: np.ndarray, n_steps: int) -> ContactBlock:
        """A block over checked arrays: (K, 2) float points, their (K,) int64 steps, sorted; owned by the block."""
        return cls.__new__(cls)._set(points, step_index, n_steps)

    @classmethod
    def empty(cls, n_steps: int) -> ContactBlock:
        """A block of ``n_steps`` steps without contacts (shared: blocks are immutable)."""
        block = _EMPTY_BLOCKS.get(n_steps)
        if block is None:
            block = cls.__new__(cls)
            block.points, block.step_index, block.n_steps, block._bounds = NO_CONTACTS, _NO_STEPS, int(n_steps), None
            if len(_EMPTY_BLOCKS) < 1024:
                _EMPTY_BLOCKS[n_steps] = block
        return block

    @classmethod
    def from_arrays(cls, contacts: ContactBlock | Iterable[StepContacts]) -> ContactBlock:
        """From a sequence of per-step ``(k_t, 2)`` arrays (a ContactBlock is returned as is)."""
        if isinstance(contacts, ContactBlock):
            return contacts
        steps = list(contacts)
        lens = np.fromiter(map(len, steps), dtype=np.int64, count=len(steps))
        if not lens.any():
            return cls.empty(len(steps))
        pts = np.concatenate([np.asarray(c, dtype=float).reshape(-1, 2) for c in steps if len(c)])
        return cls.from_sorted_arrays(pts, np.repeat(np.arange(len(steps), dtype=np.int64), lens), len(steps))

    @classmethod
    def concatenate(cls, blocks: Iterable[ContactBlock | Iterable[StepContacts]]) -> ContactBlock:
        """One block of consecutive blocks (sequences of per-step arrays or ContactBlocks)."""
        parts = [cls.from_arrays(b) for b in blocks]
        if len(parts) == 1:
            return parts[0]
        offsets = np.cumsum([0] + [b.n_steps for b in parts])
        with_points = [(b, o) for b, o in zip(parts, offsets[:-1].tolist()) if len(b.points)]
        if not with_points:
            return cls.empty(int(offsets[-1]))
        return cls.from_sorted_arrays(np.concatenate([b.points for b, _ in with_points]),
                            np.concatenate([b.step_index + o for b, o in with_points]), int(offsets[-1]))

    def counts(self) -> np.ndarray:
        """Number of contact points after each step, ``(T,)``."""
        return np.bincount(self.step_index, minlength=self.n_steps)

    def __len__(self) -> int:
        return self.n_steps

    @overload
    def __getitem__(self, t: int) -> np.ndarray: ...

    @overload
    def __getitem__(self, t: slice) -> ContactBlock: ...

    def __getitem__(self, t: int | slice) -> np.ndarray | ContactBlock:
        if isinstance(t, slice):
            return ContactBlock.from_arrays([self[i] for i in range(*t.indices(self.n_steps))])
        n = self.n_steps
        i = operator.index(t)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("ContactBlock index %r out of range for %d steps" % (t, n))
        if not len(self.points):
            return NO_CONTACTS
        if self._bounds is None:
            self._bounds = np.searchsorted(self.step_index, np.arange(n + 1))
        return self.points[self._bounds[i]:self._bounds[i + 1]]

    def __repr__(self) -> str:
        return "ContactBlock(%d steps, %d points)" % (self.n_steps, len(self.points))
