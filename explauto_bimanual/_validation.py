"""Parameter validation and random-state helpers (scikit-learn style messages).

Every public entry point of this package validates user input with these
helpers, so errors read the same everywhere::

    The 'dm' parameter of BimanualTorso.delta must be a finite array of shape (6,). Got array([nan, ...]) instead.
"""

from __future__ import annotations

import collections.abc
import contextlib
import json
import math
import numbers
from collections.abc import Callable, Collection, Iterator, Sequence
from typing import Any, TypeAlias, TypeVar

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

__all__ = [
    "check_array",
    "check_bound",
    "check_choice",
    "check_dims",
    "check_int",
    "check_random_state",
    "check_real",
]

_T = TypeVar("_T")

#: What a ``random_state`` parameter takes: None, a non-negative int seed or a numpy Generator.
RandomStateLike: TypeAlias = "int | np.integer | np.random.Generator | None"


def _fmt(value: object, limit: int = 120) -> str:
    text = repr(value)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


def check_random_state(random_state: RandomStateLike, name: str = "random_state",
                       owner: str | None = None) -> np.random.Generator:
    """Turn ``None``, an int or a ``numpy.random.Generator`` into a Generator.

    An int (>= 0) gives a ``PCG64`` generator seeded with ``SeedSequence(int)``;
    a Generator is returned as is (shared, not copied). ``None`` gives a new
    generator seeded by one draw from numpy's global generator, so that, as
    with explauto's stock models, ``numpy.random.seed(...)`` at the top of a
    script makes a study built through explauto's registries reproducible;
    afterwards the object draws only from its own generator.
    """
    if random_state is None:
        return np.random.Generator(np.random.PCG64(np.random.randint(0, 2**31 - 1)))
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool):
        if random_state < 0:
            raise ValueError(_msg(name, owner, "a non-negative int, None or a numpy.random.Generator", random_state))
        return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(random_state))))
    raise TypeError(_msg(name, owner, "None, a non-negative int or a numpy.random.Generator", random_state))


@contextlib.contextmanager
def numpy_global_state_restored() -> Iterator[None]:
    """Run a block (or, as a decorator, a function) and put numpy's global generator back as it was.

    For code that must seed the global generator because explauto's stock
    models draw from it (the conformance checks): the caller's own draws from
    ``numpy.random`` are not disturbed.
    """
    state = np.random.get_state()
    try:
        yield
    finally:
        np.random.set_state(state)


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The state of generator ``rng`` as plain JSON data (for checkpoints and saved models)."""
    return json.loads(json.dumps(rng.bit_generator.state, default=int))


def check_rng_state(state: object, rng: np.random.Generator, name: str = "rng",
                    owner: str | None = None) -> dict[str, Any]:
    """Check that ``state`` (from :func:`rng_state`) can be loaded into ``rng``; return it.

    It is tried on a scratch generator of the same kind, so ``rng`` is
    unchanged whatever ``state`` holds; load it with :func:`set_rng_state`.
    """
    kind = type(rng.bit_generator).__name__
    expected = "the state of a %s generator" % kind
    if not isinstance(state, dict) or state.get("bit_generator") != kind:
        raise ValueError(_msg(name, owner, expected, state))
    try:
        type(rng.bit_generator)().state = state
    except (TypeError, ValueError, KeyError, OverflowError) as exc:
        raise ValueError("%s (%s)" % (_msg(name, owner, expected, state), exc)) from None
    return state


def set_rng_state(rng: np.random.Generator, state: object, name: str = "rng", owner: str | None = None) -> None:
    """Load ``state`` (from :func:`rng_state`) into ``rng``; ``rng`` is unchanged if it is refused."""
    rng.bit_generator.state = check_rng_state(state, rng, name, owner)


def _msg(name: str, owner: str | None, expected: str, value: object) -> str:
    where = " of %s" % owner if owner else ""
    return "The %r parameter%s must be %s. Got %s instead." % (name, where, expected, _fmt(value))


_NUMERIC_KINDS = frozenset("biuf")


def check_array(value: ArrayLike, name: str, *, shape: Sequence[int | None] | None = None, owner: str | None = None,
                finite: bool = True, dtype: DTypeLike = float) -> np.ndarray:
    """Validate a numeric array and return a fresh float copy.

    Parameters
    ----------
    shape : tuple of int or None
        Expected shape; ``None`` entries match any length.
    finite : bool
        Reject NaN and infinities.
    """
    expected = "a numeric array" + ("" if shape is None else " of shape %s" % (shape,))
    if isinstance(value, (str, bytes)):
        raise TypeError(_msg(name, owner, expected, value))
    try:
        raw = value if isinstance(value, np.ndarray) else np.asarray(value)
        # numbers only: numpy would parse strings such as '0.5' (and object arrays hide anything)
        if raw.dtype.kind not in _NUMERIC_KINDS:
            raise TypeError
        arr = np.array(raw, dtype=dtype)
    except (TypeError, ValueError):
        raise TypeError(_msg(name, owner, expected, value)) from None
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            raise ValueError(_msg(name, owner, _expected_array(finite, shape), value))
    if finite and not all_finite(arr):
        raise ValueError(_msg(name, owner, _expected_array(finite, shape), value))
    return arr


# ndarray.all without its Python-level wrapper (called per query and update); typed opaquely because numpy's
# stubs for ufunc.reduce change between releases
_ALL: Callable[..., Any] = np.logical_and.reduce
_F8 = np.dtype(np.float64)
_SCALE = np.full(1 << 15, 2.0**-15)  # a sum of n <= 2**15 values scaled by 2**-15 cannot overflow
_SCALES = {n: _SCALE[:n] for n in range(65)}  # the short vectors' slices, made once


def all_finite(arr: np.ndarray) -> bool:
    """True when no value of the float array ``arr`` is NaN or infinite."""
    if arr.dtype == _F8 and arr.ndim == 1:
        # one BLAS call instead of two ufunc calls: 2**-15 sum(x) is finite exactly when every value is (it
        # cannot overflow; an inf or a NaN makes it inf or NaN)
        n = arr.shape[0]
        scale = _SCALES.get(n)
        if scale is not None:
            return math.isfinite(arr.dot(scale))
        if n <= len(_SCALE):
            return math.isfinite(arr.dot(_SCALE[:n]))
    return bool(_ALL(np.isfinite(arr), axis=None))


def check_bound(arr: np.ndarray, limit: ArrayLike, name: str, owner: str | None = None, what: str = "") -> np.ndarray:
    """Refuse a finite float array with a value beyond ``+-limit`` (a scalar or an array broadcasting to it).

    The message names the parameter, the first offending value and the bound.
    """
    over = np.abs(arr) > limit
    if _ALL(~over, axis=None):
        return arr
    j = tuple(int(v) for v in np.argwhere(over)[0])
    where = " of %s" % owner if owner else ""
    lims = np.asarray(limit, dtype=float)
    lim = lims if lims.ndim == 0 else np.broadcast_to(lims, arr.shape)[j]
    bound = "+-%g" % lims.max() if lims.min() == lims.max() else "+-%s" % _fmt(lims)
    raise ValueError("The %r parameter%s must have every |value|%s within %s. Got %r at index %s (bound %g there) "
                     "in %s instead." % (name, where, what, bound, float(arr[j]), j if len(j) > 1 else j[0],
                                         float(lim), _fmt(arr)))


def _expected_array(finite: bool, shape: Sequence[int | None] | None) -> str:
    return "a%s array%s" % (" finite" if finite else "", "" if shape is None else " of shape %s" % (shape,))


def check_real(value: object, name: str, *, low: float | None = None, high: float | None = None,
               low_inclusive: bool = True, high_inclusive: bool = True, owner: str | None = None) -> float:
    """Validate a finite real number within optional bounds; return a float."""
    interval = "%s%s, %s%s" % ("[" if low_inclusive else "(", "-inf" if low is None else low,
                               "inf" if high is None else high, "]" if high_inclusive else ")")
    expected = "a finite real number in %s" % interval
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(_msg(name, owner, expected, value))
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(_msg(name, owner, expected, value))
    if low is not None and (v < low or (v == low and not low_inclusive)):
        raise ValueError(_msg(name, owner, expected, value))
    if high is not None and (v > high or (v == high and not high_inclusive)):
        raise ValueError(_msg(name, owner, expected, value))
    return v


def check_int(value: object, name: str, *, low: int | None = None, high: int | None = None,
              owner: str | None = None) -> int:
    """Validate an integer within optional inclusive bounds; return an int."""
    expected = "an int in [%s, %s]" % ("-inf" if low is None else low, "inf" if high is None else high)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(_msg(name, owner, expected, value))
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise ValueError(_msg(name, owner, expected, value))
    return v


def check_dims(values: object, name: str, *, n: int, owner: str | None = None, allow_empty: bool = True) -> list[int]:
    """Validate a sequence of distinct integer indices in ``[0, n)``; return a list of ints.

    Integers only (``range``, lists or arrays of ints): a float such as 0.5
    is refused rather than truncated.
    """
    expected = "a sequence of distinct ints in [0, %d)%s" % (n, "" if allow_empty else ", not empty")
    # ordered sequences only: a set or a mapping has no order to match the values given with them
    unordered = isinstance(values, (str, bytes, collections.abc.Set, collections.abc.Mapping))
    if unordered or not isinstance(values, collections.abc.Iterable) \
            or (isinstance(values, np.ndarray) and values.ndim != 1):
        raise TypeError(_msg(name, owner, expected, values))
    items = list(values)
    if any(isinstance(v, bool) or not isinstance(v, numbers.Integral) for v in items):
        raise TypeError(_msg(name, owner, expected, values))
    dims = [int(v) for v in items]
    if (not dims and not allow_empty) or len(set(dims)) != len(dims) or any(d < 0 or d >= n for d in dims):
        raise ValueError(_msg(name, owner, expected, values))
    return dims


def check_choice(value: _T, name: str, choices: Collection[object], *, owner: str | None = None) -> _T:
    """Validate that ``value`` is one of ``choices``; return it."""
    try:
        ok = value in choices
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(_msg(name, owner, "one of %s" % (sorted(choices, key=str),), value))
    return value
