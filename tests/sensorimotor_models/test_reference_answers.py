"""Reference answers: the models' outputs on a fixed scenario, pinned by a digest.

The scenario mixes everything the learning layer answers: forward, inverse and
random-split context queries of ``ContextNearestNeighbor`` (raw and normalised
metrics, k = 1 to 3, exploration noise, an update threshold, grid data full of
ties), batches, certainties, k-NN indices, and the paper's mappings with
thresholded updates. The digest covers the output values and neighbour indices
(signed zeros folded: ``-0.0`` and ``0.0`` are the same answer); distances are
checked against :func:`brute_force_knn` instead, so the digest does not depend
on how a platform rounds a sum. A change of the store or of the models that
alters any answer (a neighbour, a tie-break, a noise draw) fails here.
"""

import hashlib

import numpy as np
from explauto.utils.config import make_configuration

from explauto_bimanual.sensorimotor_models import BimanualMap, ContextNearestNeighbor, TwoSIPMap
from explauto_bimanual.sensorimotor_models.checks import synthetic_data
from explauto_bimanual.sensorimotor_models.nn_store import brute_force_knn

DIGEST = "c4b96cbc07cb24d32cdd73e1545f3710eea65dd5af6eeb71d1da74d999324406"


class _Answers:
    def __init__(self):
        self.hash = hashlib.sha256()
        self.count = 0

    def put(self, values):
        v = np.asarray(values, dtype=float).ravel() + 0.0  # (-0.0 + 0.0 is 0.0)
        self.hash.update(v.tobytes())
        self.count += v.size


def _model_run(out, conf, n, grid, **kw):
    m, s = synthetic_data(conf, n, seed=1)
    if grid:
        m, s = np.round(m / grid) * grid, np.round(s / grid) * grid
    sm = ContextNearestNeighbor(conf, random_state=3, **kw)
    rng = np.random.default_rng(7)
    nd = conf.ndims
    for i in range(n - 1):
        sm.update(m[i], s[i])
        sm.mode = "explore" if i % 2 else "exploit"
        out.put(sm.forward_prediction(m[i + 1]))
        out.put(sm.inverse_prediction(s[i + 1]))
        if i % 3 == 0:
            dims = rng.permutation(nd)
            a = int(rng.integers(1, nd))
            x = np.r_[m[i + 1], s[i + 1]][dims[:a]]
            out.put(sm.infer(dims[:a].tolist(), dims[a:].tolist(), x))
            idx, dist = sm.nearest(dims[:a].tolist(), x, k=min(4, sm.t))
            out.put(idx)
            w = 1.0 / sm._ranges[dims[:a]] if sm.normalize else None
            bi, bd = brute_force_knn(sm.store.data, x, dims[:a], min(4, sm.t), w)
            np.testing.assert_array_equal(idx, bi)
            np.testing.assert_array_equal(dist, bd)
            c = sm.certainty(dims[:a].tolist(), x, normalized=False)
            assert c == brute_force_knn(sm.store.data, x, dims[:a], 1)[1][0]
            out.put([sm.nearest_index(dims[:a].tolist(), x)])
        if i % 50 == 0:
            X = np.clip(np.r_[m[i + 1], s[i + 1]][None, :] + rng.normal(0, 0.1, (20, nd)), conf.mins, conf.maxs)
            out.put(sm.infer_batch(list(range(conf.m_ndims)), conf.s_dims, X[:, :conf.m_ndims]))


def _maps_run(out, n):
    rng = np.random.default_rng(11)
    f = TwoSIPMap(6, 0, random_state=0, update_threshold=0.01)
    b = BimanualMap(random_state=1, sigma_explo_ratio=0.1, update_threshold=0.02)
    for _ in range(n):
        ap, av = rng.uniform(-2, 2, 2), rng.uniform(-0.3, 0.3, 2)
        tp, tv = rng.uniform(-2, 2, 2), np.round(rng.uniform(-0.3, 0.3, 2) * 20) / 20
        out.put([f.update(actuator_pos=ap, actuator_vel=av, target_pos=tp, target_vel=tv)])
        out.put(f.predict(actuator_pos=ap + 0.01, actuator_vel=av, target_pos=tp)[0])
        out.put(f.inverse(target_pos=tp, target_vel=tv)[1])
        out.put([f.prediction_error(av, tp, tv, ap)])
        alpha = float(rng.uniform(-0.7, 0.7))
        out.put([b.update(actuator_vel=[av, -av], target_pos=tp, target_vel=tv, alpha=alpha)])
        out.put(b.inverse(target_pos=tp, target_vel=tv, alpha=alpha)[1])


def test_reference_answers():
    out = _Answers()
    c1 = make_configuration([-1.0] * 6, [1.0] * 6, [-2.0] * 4, [2.0] * 4)
    c2 = make_configuration([-1.0] * 12, [1.0] * 12, [-20.0] * 8, [20.0] * 8)
    _model_run(out, c1, 1200, None)
    _model_run(out, c1, 900, 0.25, normalize=True)
    _model_run(out, c2, 900, None, k=3)
    _model_run(out, c2, 600, None, normalize=True, update_threshold=0.05)
    _model_run(out, c1, 600, 0.5, k=2, sigma_explo_ratio=0.3)
    _maps_run(out, 1500)
    assert out.count == 99_420
    assert out.hash.hexdigest() == DIGEST
