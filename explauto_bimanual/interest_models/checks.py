"""``check_interest_model``: conformance checks for explauto interest models.

Samples lie inside the explored bounds, ``update(xy, ms)`` accepts explauto's
convention, and identically seeded models sample identically (explauto's
stock models are seeded through numpy's global generator, which every check
puts back as it found it).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

from explauto_bimanual._validation import numpy_global_state_restored

if TYPE_CHECKING:
    from explauto.utils.config import Configuration

#: A check: ``check(factory, conf)`` raises ``AssertionError`` naming what failed.
InterestModelCheck: TypeAlias = "Callable[[Callable[[], Any], Configuration], None]"

__all__ = ["CHECKS", "check_interest_model"]


@numpy_global_state_restored()
def check_samples_in_bounds(factory: Callable[[], Any], conf: Configuration) -> None:
    """``sample()`` returns a point of ``len(expl_dims)`` values inside the explored bounds."""
    np.random.seed(0)
    im = factory()
    dims = list(im.expl_dims)
    lo, hi = conf.mins[dims], conf.maxs[dims]
    for _ in range(100):
        x = np.asarray(im.sample(), dtype=float).ravel()
        assert x.shape == (len(dims),), "sample() has shape %s, expected (%d,)" % (x.shape, len(dims))
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12), "sample %s outside the bounds" % (x,)


@numpy_global_state_restored()
def check_update_convention(factory: Callable[[], Any], conf: Configuration) -> None:
    """``update(xy, ms)`` with full-length vectors (goal on expl_dims) is accepted, repeatedly."""
    np.random.seed(0)
    im = factory()
    dims = list(im.expl_dims)
    rng = np.random.default_rng(0)
    for _ in range(100):
        x = np.asarray(im.sample(), dtype=float).ravel()
        ms = conf.mins + conf.ranges * rng.random(conf.ndims)
        xy = ms.copy()
        xy[dims] = x
        im.update(xy, ms)


@numpy_global_state_restored()
def check_seeded_determinism(factory: Callable[[], Any], conf: Configuration) -> None:
    """Identically built and seeded models, fed the same data, draw the same goals."""
    runs = []
    for _ in range(2):
        np.random.seed(7)
        im = factory()
        dims = list(im.expl_dims)
        rng = np.random.default_rng(1)
        out = []
        for _ in range(50):
            x = np.asarray(im.sample(), dtype=float).ravel()
            out.append(x)
            ms = conf.mins + conf.ranges * rng.random(conf.ndims)
            xy = ms.copy()
            xy[dims] = x
            im.update(xy, ms)
        runs.append(np.array(out))
    np.testing.assert_array_equal(runs[0], runs[1], err_msg="identically seeded interest models differ")


CHECKS: tuple[InterestModelCheck, ...] = (check_samples_in_bounds, check_update_convention, check_seeded_determinism)


def check_interest_model(factory: Callable[[], Any], conf: Configuration,
                         checks: Iterable[InterestModelCheck] = CHECKS) -> bool:
    """Run the checks on models built by ``factory()`` over the configuration ``conf``."""
    if not callable(factory):
        raise TypeError("The 'factory' parameter of check_interest_model must be callable. Got %r instead."
                        % (factory,))
    for check in checks:
        check(factory, conf)
    return True
