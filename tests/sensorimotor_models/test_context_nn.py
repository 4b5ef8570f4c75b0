"""ContextNearestNeighbor: explauto's nearest-neighbour answers, context queries, bootstrap, noise, persistence."""

import numpy as np
import pytest
from explauto import Environment, Experiment, SensorimotorModel
from explauto.exceptions import ExplautoBootstrapError
from explauto.experiment import make_settings
from explauto.utils.config import make_configuration

from explauto_bimanual._io import FileFormatError, save_npz
from explauto_bimanual.sensorimotor_models import ContextNearestNeighbor
from explauto_bimanual.sensorimotor_models.checks import synthetic_data
from explauto_bimanual.sensorimotor_models.nn_store import brute_force_knn

CONF = make_configuration([-1.0] * 6, [1.0] * 6, [-2.0] * 4, [2.0] * 4)


def fed(config="exact", n=300, conf=CONF, **kw):
    m, s = synthetic_data(conf, n, seed=1)
    ours = SensorimotorModel.from_configuration(conf, "context_nn", config) if not kw else \
        ContextNearestNeighbor(conf, **kw)
    np.random.seed(0)
    theirs = SensorimotorModel.from_configuration(conf, "nearest_neighbor", "exact")
    for mi, si in zip(m, s):
        ours.update(mi, si)
        theirs.update(mi, si)
    return ours, theirs, m, s


def test_same_answers_as_explauto_nearest_neighbor():
    ours, theirs, m, s = fed()
    rng = np.random.default_rng(2)
    for mode in ("explore", "exploit"):
        ours.mode = theirs.mode = mode
        for _ in range(100):
            mq = rng.uniform(-1, 1, 6)
            sq = rng.uniform(-2, 2, 4)
            np.testing.assert_array_equal(ours.forward_prediction(mq), theirs.forward_prediction(mq))
            np.testing.assert_array_equal(ours.inverse_prediction(sq), theirs.inverse_prediction(sq))


def test_context_queries_match_explauto():
    ours, theirs, m, s = fed()
    theirs.mode = "exploit"
    rng = np.random.default_rng(3)
    in_dims, out_dims = [0, 1, 2, 6, 7, 8, 9], [3, 4, 5]  # explauto's dM <- (M, S, dS) route
    for _ in range(30):
        x = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 4)]
        np.testing.assert_array_equal(ours.infer(in_dims, out_dims, x), theirs.infer(in_dims, out_dims, x))
        c = rng.uniform(-2, 2, 2)
        np.testing.assert_array_equal(ours.infer(list(range(6)) + [8, 9], [6, 7], np.r_[x[:3], x[:3], c]),
                                      theirs.predict_given_context(np.r_[x[:3], x[:3]], c, [2, 3])[:2])


def test_any_split_equals_brute_force():
    ours, _, m, s = fed()
    data = np.hstack([m, s])
    rng = np.random.default_rng(4)
    for _ in range(50):
        dims = rng.permutation(10)
        n_in = int(rng.integers(1, 9))
        in_dims, out_dims = dims[:n_in].tolist(), dims[n_in:].tolist()
        x = rng.uniform(-1, 1, n_in)
        i, _ = brute_force_knn(data, x, in_dims, 1)
        np.testing.assert_array_equal(ours.infer(in_dims, out_dims, x), data[i[0], out_dims])


def test_k_neighbours_are_averaged_and_normalized_metric():
    ours, _, m, s = fed(n=200, sigma_explo_ratio=0.0, k=3, normalize=True, random_state=0)
    data = np.hstack([m, s])
    x = np.array([0.1, -0.2, 0.3, 0.0, 0.5, -0.5])
    i, _ = brute_force_knn(data, x, list(range(6)), 3, 1.0 / CONF.ranges[:6])
    np.testing.assert_allclose(ours.forward_prediction(x), data[i][:, 6:].mean(axis=0))


def test_bootstrap_behaviour():
    sm = ContextNearestNeighbor(CONF, random_state=0)
    with pytest.raises(ExplautoBootstrapError):
        sm.forward_prediction(np.zeros(6))
    with pytest.raises(ExplautoBootstrapError):
        sm.inverse_prediction(np.zeros(4))
    sm.update(np.zeros(6), np.ones(4))
    sm.update(np.ones(6) * 0.5, np.ones(4))  # same s again: not yet bootstrapped
    assert not sm.bootstrapped_s
    outs = np.array([sm.inverse_prediction(np.ones(4)) for _ in range(20)])
    assert np.all(outs >= -1) and np.all(outs <= 1) and outs.std(axis=0).min() > 0.1  # random motors
    np.testing.assert_array_equal(sm.forward_prediction(np.zeros(6)), np.ones(4))  # forward still answers
    sm.update(np.ones(6) * -0.5, np.zeros(4))
    assert sm.bootstrapped_s
    sm.mode = "exploit"
    np.testing.assert_array_equal(sm.inverse_prediction(np.zeros(4)), -0.5 * np.ones(6))


def test_explore_noise_uses_own_generator_only():
    a, _, _, s = fed("default")
    b, _, _, _ = fed("default")
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a_out = [a.inverse_prediction(si) for si in s[:20]]
    assert np.array_equal(np.random.get_state()[1], before), "global numpy state was used"
    a_model = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.1, random_state=7)
    b_model = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.1, random_state=7)
    m, s2 = synthetic_data(CONF, 50)
    for mi, si in zip(m, s2):
        a_model.update(mi, si)
        b_model.update(mi, si)
    ra = np.array([a_model.inverse_prediction(si) for si in s2[:10]])
    rb = np.array([b_model.inverse_prediction(si) for si in s2[:10]])
    np.testing.assert_array_equal(ra, rb)
    exploit = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.1, random_state=7)
    for mi, si in zip(m, s2):
        exploit.update(mi, si)
    exploit.mode = "exploit"
    re = np.array([exploit.inverse_prediction(si) for si in s2[:10]])
    np.testing.assert_array_equal(re, m[:10])
    assert not np.array_equal(ra, re)
    noise = (ra - re) / (0.1 * CONF.m_ranges)
    assert 0.5 < noise.std() < 1.5
    del a_out, b


def test_certainty_is_distance_to_nearest_input():
    ours, _, m, s = fed()
    data = np.hstack([m, s])
    x = np.array([0.2, 0.1, -0.3, 0.0, 0.9, -0.9])
    _, d = brute_force_knn(data, x, list(range(6)), 1, 1.0 / CONF.ranges[:6])
    assert ours.certainty(list(range(6)), x) == pytest.approx(d[0])
    _, d = brute_force_knn(data, x, list(range(6)), 1)
    assert ours.certainty(list(range(6)), x, normalized=False) == pytest.approx(d[0])
    assert ours.certainty(list(range(6)), m[5]) == 0.0
    batch = ours.certainty([6, 7], s[:4, :2])
    np.testing.assert_array_equal(batch, np.zeros(4))


def test_update_threshold():
    sm = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.0, update_threshold=0.5, random_state=0)
    assert sm.update(np.zeros(6), np.zeros(4)) is True
    assert sm.update(np.full(6, 0.01), np.full(4, 0.1)) is False  # predicted within 0.2 < 0.5
    assert sm.update(np.full(6, 0.01), np.full(4, 1.0)) is True
    assert sm.size() == 2
    assert sm.update(np.full(6, 0.9), np.full(4, 1.0), threshold=10.0) is False
    assert sm.prediction_error(np.zeros(6), np.ones(4)) == pytest.approx(2.0)


def test_save_load_round_trip(tmp_path):
    ours, _, m, s = fed("default")
    ours.inverse_prediction(s[0])  # advance the generator
    path = tmp_path / "model.npz"
    ours.save(path)
    again = ContextNearestNeighbor.load(path)
    assert again.size() == ours.size() and again.get_params() == ours.get_params()
    assert again.bootstrapped_s == ours.bootstrapped_s
    for si in s[:10]:  # same answers, same noise stream
        np.testing.assert_array_equal(again.inverse_prediction(si), ours.inverse_prediction(si))
    np.testing.assert_array_equal(again.conf.bounds, ours.conf.bounds)


def test_load_rejects_other_files(tmp_path):
    other = tmp_path / "other.npz"
    save_npz(other, {"rows": np.zeros((1, 10))}, {}, fmt="explauto-bimanual/experiment-log", version=1)
    with pytest.raises(FileFormatError, match="expected format"):
        ContextNearestNeighbor.load(other)
    newer = tmp_path / "newer.npz"
    save_npz(newer, {"rows": np.zeros((1, 10))}, {}, fmt="explauto-bimanual/context-nn", version=99)
    with pytest.raises(FileFormatError, match="version"):
        ContextNearestNeighbor.load(newer)
    with pytest.raises(FileNotFoundError):
        ContextNearestNeighbor.load(tmp_path / "missing.npz")


@pytest.mark.parametrize("call, exc, match", [
    (lambda sm: sm.update(np.zeros(5), np.zeros(4)), ValueError, "'m' parameter"),
    (lambda sm: sm.update(np.zeros(6), [0, 0, np.nan, 0]), ValueError, "'s' parameter"),
    (lambda sm: sm.update(np.zeros(6), np.array([0, 0, np.nan, 0])), ValueError, "'s' parameter"),
    (lambda sm: sm.update(np.array([0, np.inf, 0, 0, 0, 0]), np.zeros(4)), ValueError, "'m' parameter"),
    (lambda sm: sm.update(np.zeros((6, 1)), np.zeros(4)), ValueError, "'m' parameter"),
    (lambda sm: sm.infer([0, 1], [1, 2], [0.0, 0.0]), ValueError, "must not overlap"),
    (lambda sm: sm.infer([0, 12], [1], [0.0, 0.0]), ValueError, "'in_dims' parameter"),
    (lambda sm: sm.infer([0, 1], [], [0.0, 0.0]), ValueError, "'out_dims' parameter"),
    (lambda sm: sm.infer([0, 1], [2], [0.0]), ValueError, "'x' parameter"),
    (lambda sm: sm.infer([0, 1], [2], [0.0, np.inf]), ValueError, "'x' parameter"),
    (lambda sm: sm.infer([0.5, 1], [2], [0.0, 0.0]), TypeError, "'in_dims' parameter"),
    (lambda sm: ContextNearestNeighbor(CONF, k=0), ValueError, "'k' parameter"),
    (lambda sm: ContextNearestNeighbor(CONF, sigma_explo_ratio=-1), ValueError, "'sigma_explo_ratio'"),
    (lambda sm: ContextNearestNeighbor(CONF, random_state="x"), TypeError, "'random_state'"),
])
def test_bad_input(call, exc, match):
    sm = ContextNearestNeighbor(CONF, random_state=0)
    sm.update(np.zeros(6), np.zeros(4))
    with pytest.raises(exc, match=match):
        call(sm)
    assert sm.size() == 1


def test_rejected_update_leaves_the_stored_tuples_alone():
    # float64 vectors are written straight into the store's buffer; a rejected one must leave no trace
    sm = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.0, random_state=0)
    sm.update(np.ones(6), np.ones(4))
    with pytest.raises(ValueError, match="'s' parameter"):
        sm.update(np.full(6, 2.0), np.array([0.0, np.nan, 0.0, 0.0]))
    m, s = sm.tuples()
    np.testing.assert_array_equal(m, np.ones((1, 6)))
    np.testing.assert_array_equal(s, np.ones((1, 4)))
    np.testing.assert_array_equal(sm.forward_prediction(np.full(6, 2.0)), np.ones(4))
    assert not sm.bootstrapped_s
    sm.update(np.full(6, 3.0), np.full(4, 3.0))
    m, s = sm.tuples()
    np.testing.assert_array_equal(m[1], np.full(6, 3.0))
    assert sm.size() == 2 and sm.bootstrapped_s


@pytest.mark.parametrize("config", ["default", "exact", "normalized"])
def test_registered_configurations_drive_explauto_experiments(config):
    np.random.seed(0)
    settings = make_settings("simple_arm", "goal", "discretized_progress", "context_nn",
                             environment_config="low_dimensional", sensorimotor_model_config=config)
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([5, 100, 199], settings.default_testcases[:10])
    xp.run()
    errors = [np.mean(e) for e in xp.log.eval_errors]
    assert errors[-1] < errors[0]


def test_context_nn_in_explauto_mdmsds_mode():
    np.random.seed(0)
    context_mode = dict(mode="mdmsds", choose_m=False, rest_position=[0.0] * 3,
                        dm_bounds=[[-0.2] * 3, [0.2] * 3], ds_bounds=[[-0.2] * 2, [0.2] * 2])
    settings = make_settings("simple_arm", "goal", "random", "context_nn", environment_config="low_dimensional",
                             context_mode=context_mode)
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([5, 49], np.hstack((np.zeros((4, 2)), np.full((4, 2), 0.05))))
    xp.run()
    assert len(xp.log.eval_errors) == 2


def test_on_the_torso_environment():
    env = Environment.from_configuration("bimanual_torso", "delta")
    sm = SensorimotorModel.from_configuration(env.conf, "context_nn", "default")
    for m in env.random_motors(20):
        sm.update(m, env.update(m))
    m = env.current_motor_position
    s = env.current_sensori_position
    dm = sm.infer(list(range(6)) + list(range(12, 20)), list(range(6, 12)), np.r_[m, s, np.zeros(4)])
    assert dm.shape == (6,) and np.all(np.abs(dm) <= 1)


@pytest.mark.parametrize("config", ["default", "exact"])
def test_answers_never_alias_the_store(config):
    # noise is added to the returned row in place and scans read rows through views: neither may touch the data
    ours, _, m, s = fed(config, n=200)
    before = ours.store.data.copy()
    for mi, si in zip(m[:30], s[:30]):
        out = ours.inverse_prediction(si)
        out += 100.0
        pred = ours.forward_prediction(mi)
        pred[:] = -100.0
        ctx = ours.infer([0, 1, 6, 7], [2, 3, 8], np.r_[mi[:2], si[:2]])
        ctx[:] = 0.0
    np.testing.assert_array_equal(ours.store.data, before)
    np.testing.assert_array_equal(ours.forward_prediction(m[3]), s[3])


def test_queries_interleaved_with_updates_equal_brute_force():
    # the online pattern (one row, then queries): each query writes the one new row into the scan block
    m, s = synthetic_data(CONF, 700, seed=5)
    model = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.0, random_state=0)
    data = np.hstack([m, s])
    for i in range(len(m) - 1):
        model.update(m[i], s[i])
        if i % 3 == 1:  # (from the second tuple on: before it, motor outputs are random, explauto's rule)
            j, _ = brute_force_knn(data[: i + 1], m[i + 1], list(range(6)), 1)
            np.testing.assert_array_equal(model.forward_prediction(m[i + 1]), s[j[0]])
            j, _ = brute_force_knn(data[: i + 1], s[i + 1], list(range(6, 10)), 1)
            np.testing.assert_array_equal(model.inverse_prediction(s[i + 1]), m[j[0]])


def test_query_plans_follow_the_dims_not_the_list_objects():
    # query plans are remembered by the dims' values: a list changed in place is a new query shape
    ours, _, m, s = fed("exact", n=100)
    in_dims, out_dims = [0, 1, 2, 3, 4, 5], [6, 7, 8, 9]
    a = ours.infer(in_dims, out_dims, m[5])
    np.testing.assert_array_equal(a, s[5])
    in_dims[:] = [6, 7, 8, 9]
    out_dims[:] = [0, 1, 2, 3, 4, 5]
    np.testing.assert_array_equal(ours.infer(in_dims, out_dims, s[7]), m[7])


def test_changing_noise_or_normalisation_after_queries_takes_effect():
    """Query plans hold the noise scale and distance weights; setting either forgets them."""
    sm = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.0, random_state=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        m = rng.uniform(CONF.m_mins, CONF.m_maxs)
        sm.update(m, np.r_[m[:2].sum(), m[0] - m[1], m[2] * m[3], m[4] - m[5]])
    s_goal = np.zeros(CONF.s_ndims)
    quiet = sm.inverse_prediction(s_goal)
    np.testing.assert_array_equal(sm.inverse_prediction(s_goal), quiet)  # no noise
    sm.sigma_explo_ratio = 0.2
    noisy = sm.inverse_prediction(s_goal)
    assert not np.array_equal(noisy, quiet)
    sm.sigma_explo_ratio = 0.0
    np.testing.assert_array_equal(sm.inverse_prediction(s_goal), quiet)
    with pytest.raises(ValueError, match="sigma_explo_ratio"):
        sm.sigma_explo_ratio = -1.0
    assert sm.sigma_explo_ratio == 0.0
    for flag in (True, False):
        sm.normalize = flag
        x = rng.uniform(CONF.m_mins, CONF.m_maxs)
        w = 1.0 / (CONF.m_maxs - CONF.m_mins) if flag else np.ones(CONF.m_ndims)
        data = sm.store.data[:, CONF.m_dims]
        want = np.lexsort((np.arange(len(data)), np.linalg.norm((data - x) * w, axis=1)))[0]
        np.testing.assert_array_equal(sm.forward_prediction(x), sm.store.data[want, CONF.s_dims])


def test_nearest_index_equals_nearest():
    conf = make_configuration([-1.0] * 6, [1.0] * 6, [-20.0] * 4, [20.0] * 4)  # unequal ranges: weights matter
    sm, _, m, s = fed(conf=conf, sigma_explo_ratio=0.0, random_state=0)
    with pytest.raises(ExplautoBootstrapError):
        ContextNearestNeighbor(conf).nearest_index([0, 1], [0.0, 0.0])
    rng = np.random.default_rng(3)
    dims = [0, 7, 2, 9]
    for flag in (False, True, False):  # switching the metric must reach the cached handle
        sm.normalize = flag
        for _ in range(20):
            x = rng.uniform(-1, 1, len(dims)) * np.where(np.array(dims) >= 6, 20.0, 1.0)
            assert sm.nearest_index(dims, x) == sm.nearest(dims, x)[0][0]
            assert sm.nearest_index(tuple(dims), list(x)) == sm.nearest(dims, x)[0][0]
    for bad, exc, match in (([0.0, 0.0, 0.0], ValueError, "'x' parameter"), ([0, 0, np.nan, 0], ValueError, "'x'"),
                            ("abcd", TypeError, "'x' parameter")):
        with pytest.raises(exc, match=match):
            sm.nearest_index(dims, bad)
    with pytest.raises(ValueError, match="'in_dims' parameter"):
        sm.nearest_index([0, 0, 1], [0.0, 0.0, 0.0])


# ---------------------------------------------------------------- huge values (issue: one 1e200 broke the model)
HUGE = [1e151, 1e155, 1e200, 1e300, np.finfo(float).max]


@pytest.mark.parametrize("value", HUGE + [-v for v in HUGE])
@pytest.mark.parametrize("where", ["m", "s"])
def test_update_beyond_the_bound_is_refused_and_the_model_keeps_answering(value, where):
    sm, _, m, s = fed("exact", n=50)
    before = sm.store.data.copy()
    mv, sv = m[0].copy(), s[0].copy()
    (mv if where == "m" else sv)[1] = value
    for args in ((mv, sv), (list(mv), list(sv))):  # the float64 fast path and the general one
        with pytest.raises(ValueError, match=r"'%s' parameter of ContextNearestNeighbor.update .*within \+-1e\+150"
                           % where):
            sm.update(*args)
    with pytest.raises(ValueError, match="'%s_list' parameter" % where):
        sm.update_batch([mv], [sv])
    np.testing.assert_array_equal(sm.store.data, before)
    for mi, si in zip(m[:20], s[:20]):
        np.testing.assert_array_equal(sm.forward_prediction(mi), si)
        np.testing.assert_array_equal(sm.inverse_prediction(si), mi)


@pytest.mark.parametrize("value", HUGE + [-v for v in HUGE])
def test_queries_beyond_the_bound_are_refused_and_the_model_keeps_answering(value):
    sm, _, m, s = fed("exact", n=50)
    q = m[3].copy()
    q[0] = value
    with pytest.raises(ValueError, match="'x' parameter of ContextNearestNeighbor.infer .*within \\+-1e\\+150"):
        sm.forward_prediction(q)
    with pytest.raises(ValueError, match="'x' parameter"):
        sm.infer(list(range(6)), [6, 7], list(q))
    with pytest.raises(ValueError, match="'X' parameter"):
        sm.infer_batch(list(range(6)), [6, 7], [q])
    with pytest.raises(ValueError, match="'x' parameter"):
        sm.certainty(list(range(6)), q)
    with pytest.raises(ValueError, match="'x' parameter"):
        sm.nearest(list(range(6)), q)
    with pytest.raises(ValueError, match="'x' parameter"):
        sm.nearest_index(list(range(6)), q)
    with pytest.raises(ValueError, match="'m' parameter"):
        sm.prediction_error(q, s[3])
    np.testing.assert_array_equal(sm.forward_prediction(m[3]), s[3])


@pytest.mark.parametrize("normalize", [False, True])
def test_values_at_the_bound_are_stored_and_answered_exactly(normalize):
    # ranges 2 and 4: the bound is 1e150 on every dim; rows at it, queries at it, answers = brute force
    sm = ContextNearestNeighbor(CONF, sigma_explo_ratio=0.0, normalize=normalize, random_state=0)
    m, s = synthetic_data(CONF, 60, seed=2)
    rows = np.hstack([m, s])
    rows[7, 2] = 1e150
    rows[30, [0, 8]] = [-1e150, 1e150]
    for r in rows:
        assert sm.update(r[:6], r[6:])
    w = 1.0 / np.asarray(CONF.ranges) if normalize else np.ones(10)
    for q in (rows[7, :6], rows[30, :6] * 0.5, np.full(6, 1e150), np.full(6, -1e150), m[5]):
        i, d = brute_force_knn(rows, q, list(range(6)), 1, w[:6])
        np.testing.assert_array_equal(sm.forward_prediction(q), rows[i[0], 6:])
        assert sm.certainty(list(range(6)), q, normalized=False) == brute_force_knn(rows, q, list(range(6)))[1][0]


def test_the_bound_follows_small_ranges():
    # normalised distances divide by the range: on a dim of range 1e-3 the bound is 1e147
    conf = make_configuration([0.0, 0.0], [1e-3, 1.0], [0.0], [1.0])
    sm = ContextNearestNeighbor(conf, sigma_explo_ratio=0.0, random_state=0)
    sm.update([1e147, 0.0], [0.5])
    with pytest.raises(ValueError, match=r"'m' parameter.*bound 1e\+147 there"):
        sm.update([2e147, 0.0], [0.5])
    sm.update([0.0, 1e150], [0.2])
    assert sm.size() == 2
    assert sm.certainty([0, 1], [0.0, 0.0]) == pytest.approx(1e150)


def test_a_saved_file_with_huge_rows_is_refused_and_the_model_unchanged(tmp_path):
    sm, _, m, s = fed("exact", n=20)
    arrays, meta = sm.get_state()
    arrays["rows"] = arrays["rows"].copy()
    arrays["rows"][4, 0] = 1e200
    path = tmp_path / "huge.npz"
    save_npz(path, arrays, meta, fmt="explauto-bimanual/context-nn", version=1)
    with pytest.raises(FileFormatError, match="huge.npz"):
        ContextNearestNeighbor.load(path)
    before = sm.store.data.copy()
    with pytest.raises(ValueError, match="'rows' parameter"):
        sm.set_state(arrays, meta)
    np.testing.assert_array_equal(sm.store.data, before)
    np.testing.assert_array_equal(sm.forward_prediction(m[2]), s[2])


def test_update_fast_path_stores_what_the_plain_path_stores():
    # float64 vectors take the fast path (written straight into the store), lists the plain one: the same rows,
    # the same bootstrap state; a row whose norm exceeds the fast test (a value at the bound) falls back to it
    m, s = synthetic_data(CONF, 60, seed=2)
    m[7, 0] = 1e150  # within the bound (a motor range of 2), beyond the fast path's norm test
    m[9, 1] = np.nan  # refused by both
    fast = ContextNearestNeighbor(CONF, random_state=0)
    plain = ContextNearestNeighbor(CONF, random_state=0)
    for mi, si in zip(m, s):
        outcomes = []
        for model, args in ((fast, (mi, si)), (plain, (mi.tolist(), si.tolist()))):
            try:
                outcomes.append(model.update(*args))
            except ValueError as e:
                outcomes.append(type(e))
        assert outcomes[0] == outcomes[1]
    assert fast.t == len(m) - 1
    np.testing.assert_array_equal(fast.store.data, plain.store.data)
    assert fast.t == plain.t and fast.bootstrapped_s == plain.bootstrapped_s
