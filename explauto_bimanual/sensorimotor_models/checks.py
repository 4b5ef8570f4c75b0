"""``check_sensorimotor_model``: conformance checks for explauto sensorimotor models.

Like scikit-learn's ``check_estimator``: small, named checks that any model
registered in explauto should pass. They run on this package's
``'context_nn'`` and on explauto's own ``nearest_neighbor`` in the tests::

    from explauto import SensorimotorModel
    from explauto_bimanual.sensorimotor_models.checks import check_sensorimotor_model

    check_sensorimotor_model(lambda: SensorimotorModel.from_configuration(conf, 'context_nn'))

Each check raises ``AssertionError`` naming what failed. Explauto's stock
models draw from numpy's global generator, so every run is preceded by
``numpy.random.seed(seed)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from explauto.exceptions import ExplautoBootstrapError
from explauto.utils.config import Configuration

from explauto_bimanual._validation import numpy_global_state_restored

__all__ = ["CHECKS", "check_sensorimotor_model", "synthetic_data"]

#: A callable returning a fresh, empty sensorimotor model (any explauto ``SensorimotorModel``).
Factory = Callable[[], Any]


def synthetic_data(conf: Configuration, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` distinct (m, s) tuples: m uniform in the motor bounds, s a smooth function of m inside the s bounds."""
    rng = np.random.default_rng(seed)
    m = conf.m_mins + conf.m_ranges * rng.random((n, conf.m_ndims))
    u = (m - conf.m_mins) / conf.m_ranges
    w = np.random.default_rng(1000 + seed).normal(size=(conf.m_ndims, conf.s_ndims))
    s = conf.s_mins + conf.s_ranges * (0.5 + 0.4 * np.sin(3.0 * (u @ w) + np.arange(conf.s_ndims)))
    return m, s


def _fed(factory: Factory, conf: Configuration, n: int, seed: int = 0,
         global_seed: int = 0) -> tuple[Any, np.ndarray, np.ndarray]:
    np.random.seed(global_seed)
    model = factory()
    m, s = synthetic_data(conf, n, seed)
    for mi, si in zip(m, s):
        model.update(mi, si)
    return model, m, s


@numpy_global_state_restored()
def check_bootstrap(factory: Factory) -> None:
    """Before the first tuple, ``infer`` raises explauto's ``ExplautoBootstrapError``."""
    model = factory()
    conf = model.conf
    for args in ((conf.m_dims, conf.s_dims, conf.m_centers), (conf.s_dims, conf.m_dims, conf.s_centers)):
        try:
            model.infer(*args)
        except ExplautoBootstrapError:
            continue
        raise AssertionError("infer on an empty model must raise ExplautoBootstrapError")


@numpy_global_state_restored()
def check_shapes(factory: Factory) -> None:
    """Forward predictions have ``s_ndims`` values, inverse predictions ``m_ndims``."""
    conf = factory().conf
    model, m, s = _fed(factory, conf, 30)
    f = np.asarray(model.forward_prediction(m[3]), dtype=float)
    i = np.asarray(model.inverse_prediction(s[4]), dtype=float)
    assert f.shape == (conf.s_ndims,), "forward_prediction has shape %s, expected (%d,)" % (f.shape, conf.s_ndims)
    assert i.shape == (conf.m_ndims,), "inverse_prediction has shape %s, expected (%d,)" % (i.shape, conf.m_ndims)
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(i)), "predictions must be finite"


@numpy_global_state_restored()
def check_exact_on_stored_points(factory: Factory) -> None:
    """With k = 1 and no exploration noise, querying a stored input returns its stored output."""
    conf = factory().conf
    model, m, s = _fed(factory, conf, 60)
    model.mode = "exploit"
    for j in (0, 17, 59):
        np.testing.assert_allclose(model.forward_prediction(m[j]), s[j], rtol=0, atol=1e-12,
                                   err_msg="forward prediction of stored point %d is not its stored output" % j)
        np.testing.assert_allclose(model.inverse_prediction(s[j]), m[j], rtol=0, atol=1e-12,
                                   err_msg="inverse prediction of stored point %d is not its stored input" % j)


@numpy_global_state_restored()
def check_inverse_within_bounds(factory: Factory) -> None:
    """Inverse predictions (with exploration noise) stay inside the motor bounds."""
    conf = factory().conf
    model, m, s = _fed(factory, conf, 40)
    model.mode = "explore"
    rng = np.random.default_rng(5)
    for _ in range(50):
        goal = conf.s_mins + conf.s_ranges * rng.random(conf.s_ndims)
        out = np.asarray(model.inverse_prediction(goal), dtype=float)
        assert np.all(out >= conf.m_mins - 1e-12) and np.all(out <= conf.m_maxs + 1e-12), \
            "inverse prediction %s outside the motor bounds" % (out,)


@numpy_global_state_restored()
def check_seeded_determinism(factory: Factory) -> None:
    """Two models built and fed identically (same seeds) give identical outputs, noise included."""
    conf = factory().conf
    runs = []
    for _ in range(2):
        model, m, s = _fed(factory, conf, 40, global_seed=3)
        model.mode = "explore"
        outs = [np.asarray(model.inverse_prediction(si), dtype=float) for si in s[:10]]
        outs += [np.asarray(model.forward_prediction(mi), dtype=float) for mi in m[:5]]
        runs.append(outs)
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b, err_msg="identically seeded models disagree")


CHECKS = (check_bootstrap, check_shapes, check_exact_on_stored_points, check_inverse_within_bounds,
          check_seeded_determinism)


def check_sensorimotor_model(factory: Factory, checks: Sequence[Callable[[Factory], None]] = CHECKS) -> bool:
    """Run the conformance checks on models built by ``factory()`` (a fresh, empty model per call)."""
    if not callable(factory):
        raise TypeError("The 'factory' parameter of check_sensorimotor_model must be a callable returning a fresh "
                        "model. Got %r instead." % (factory,))
    for check in checks:
        check(factory)
    return True
