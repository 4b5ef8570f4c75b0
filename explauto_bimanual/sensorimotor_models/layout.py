"""Named blocks of a sensorimotor vector: a mapping's :class:`Layout`, and how input blocks stack into a vector.

A :class:`Layout` lists the blocks of each side (name, width, bounds); the
index of a value in the whole vector is its dim in the model. :func:`stack_blocks`
turns the values a caller passes per block (any shapes holding the right
number of values, or batches of them) into one vector or one batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from explauto.utils.config import Configuration, make_configuration

from explauto_bimanual._validation import all_finite, check_array

__all__ = ["Block", "Layout", "stack_blocks"]

_F8 = np.dtype(np.float64)

#: One block of a :class:`Layout`: (name, width, lower bound(s), upper bound(s)).
Block = tuple[str, int, float | npt.ArrayLike, float | npt.ArrayLike]


class Layout:
    """Named blocks of a sensorimotor vector: ``[(name, width, lo, hi), ...]`` for each side."""

    def __init__(self, motor: Sequence[Block], sensory: Sequence[Block]) -> None:
        self.motor = [(n, int(w), np.broadcast_to(np.asarray(lo, float), (int(w),)).copy(),
                       np.broadcast_to(np.asarray(hi, float), (int(w),)).copy()) for n, w, lo, hi in motor]
        self.sensory = [(n, int(w), np.broadcast_to(np.asarray(lo, float), (int(w),)).copy(),
                         np.broadcast_to(np.asarray(hi, float), (int(w),)).copy()) for n, w, lo, hi in sensory]
        self.dims: dict[str, list[int]] = {}
        start = 0
        for name, w, _, _ in self.motor + self.sensory:
            if name in self.dims:
                raise ValueError("duplicate block name %r" % name)
            self.dims[name] = list(range(start, start + w))
            start += w
        self.n_motor = sum(w for _, w, _, _ in self.motor)
        self.n_sensory = sum(w for _, w, _, _ in self.sensory)

    def conf(self) -> Configuration:
        """The explauto configuration of these bounds."""
        m_lo = np.concatenate([lo for _, _, lo, _ in self.motor])
        m_hi = np.concatenate([hi for _, _, _, hi in self.motor])
        s_lo = np.concatenate([lo for _, _, lo, _ in self.sensory])
        s_hi = np.concatenate([hi for _, _, _, hi in self.sensory])
        return make_configuration(m_lo, m_hi, s_lo, s_hi)

    def of(self, *names: str) -> list[int]:
        """The dims of the blocks ``names``, in that order."""
        return [d for n in names for d in self.dims[n]]

    def width(self, name: str) -> int:
        """The number of values of block ``name``."""
        return len(self.dims[name])


def stack_blocks(values: Sequence[Any], widths: Sequence[int], owner: str) -> np.ndarray:
    """Concatenate named blocks into one input vector (D,) or a batch (Q, D).

    A block of ``w`` values is single when it holds exactly ``w`` numbers (any
    shape, e.g. (n_sips, 2)), batched when its trailing axes hold ``w``
    (shape (Q, ...)); single blocks are broadcast over the batch.

    Every mapping query and update goes through here, so the common case
    (every block single and numeric, every value finite) has one fast path,
    :func:`_stack_single`; anything else (a batch, a bad value) takes the
    plain path :func:`_stack_checked`, which validates each block and names
    the problem. Both give the same vector where the fast one applies.
    """
    x = _stack_single(values, widths)
    return x if x is not None else _stack_checked(values, widths, owner)


def _stack_single(values: Sequence[Any], widths: Sequence[int]) -> np.ndarray | None:
    """The fast path of :func:`stack_blocks`: single blocks converted as ``check_array`` does, one
    concatenation, one finiteness test; None where it does not apply."""
    parts = []
    for v, w in zip(values, widths):
        if type(v) is not np.ndarray or v.dtype != _F8:
            if isinstance(v, (str, bytes)):
                return None
            try:
                v = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                return None
        if v.size != w:
            return None
        parts.append(v.reshape(w))
    x = np.concatenate(parts)
    return x if all_finite(x) else None


def _stack_checked(values: Sequence[Any], widths: Sequence[int], owner: str) -> np.ndarray:
    """The plain path of :func:`stack_blocks`: each block validated, single blocks broadcast over a batch."""
    parts: list[np.ndarray] = []
    batch = None
    for v, w in zip(values, widths):
        a = check_array(v, "inputs", owner=owner)
        if a.size == w:
            parts.append(a.reshape(w))
        elif a.ndim >= 2 and int(np.prod(a.shape[1:])) == w:
            if batch is not None and batch != a.shape[0]:
                raise ValueError("%s: inputs have different batch sizes (%d and %d)" % (owner, batch, a.shape[0]))
            batch = a.shape[0]
            parts.append(a.reshape(batch, w))
        else:
            raise ValueError("%s: an input block has shape %s; expected %d values (or a batch of them)"
                             % (owner, a.shape, w))
    if batch is None:
        return np.concatenate(parts)
    return np.hstack([p if p.ndim == 2 else np.broadcast_to(p, (batch, p.shape[0])) for p in parts])
