"""The explore / exploit switch for a block of queries: evaluations, analyses and controllers ask a model what it
learned, without its exploration noise."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

__all__ = ["exploiting"]


@contextlib.contextmanager
def exploiting(*models: Any) -> Iterator[None]:
    """A block in which each of ``models`` (anything with an explauto ``mode``) is in ``'exploit'`` mode: its
    queries add no exploration noise (a model not yet bootstrapped still answers at random, as explauto's do).
    Each model's own mode is put back when the block ends, also when it raises; a model given twice gets its
    first mode back."""
    modes = [m.mode for m in models]
    try:
        for m in models:
            m.mode = "exploit"
        yield
    finally:
        for m, mode in reversed(list(zip(models, modes))):
            m.mode = mode
