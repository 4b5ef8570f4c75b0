"""NNStore: exact against brute force (hypothesis), incremental, validated."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from explauto_bimanual.sensorimotor_models.nn_store import MAX_ABS, NNStore, brute_force_knn

coords = st.floats(-10, 10, allow_nan=False, width=64)


@st.composite
def problems(draw):
    n_dims = draw(st.integers(1, 7))
    n = draw(st.integers(1, 120))
    # coarse grids make many ties; fine values make none
    grid = draw(st.sampled_from([None, 0.5, 1.0]))
    data = draw(hnp.arrays(np.float64, (n, n_dims), elements=coords))
    if grid:
        data = np.round(data / grid) * grid
    dims = draw(st.lists(st.integers(0, n_dims - 1), min_size=1, max_size=n_dims, unique=True))
    k = draw(st.integers(1, n))
    weights = draw(st.one_of(st.none(), hnp.arrays(np.float64, (len(dims),), elements=st.floats(0.1, 5.0))))
    queries = draw(hnp.arrays(np.float64, (draw(st.integers(1, 4)), len(dims)), elements=coords))
    if grid:
        queries = np.round(queries / grid) * grid
    split = draw(st.integers(0, n))
    options: dict = {}  # NNStore keyword arguments
    return data, dims, k, weights, queries, options, split


def _grown(problem, midway):
    """The problem's store: its first ``split`` rows, ``midway(store)`` (a query that builds an index), the rest."""
    data, _, _, _, _, options, split = problem
    store = NNStore(data.shape[1], **options)
    store.extend(data[:split])
    if split:
        midway(store)
    for row in data[split:]:
        store.append(row)
    return store


@settings(max_examples=300, deadline=None)
@given(problems())
def test_knn_equals_brute_force(problem):
    data, dims, k, weights, queries, _, split = problem
    store = _grown(problem, lambda st: st.knn(queries[0], dims, k=min(k, split), weights=weights))
    idx, dist = store.knn(queries, dims, k=k, weights=weights)
    for q, i, d in zip(queries, idx, dist):
        bi, bd = brute_force_knn(data, q, dims, k, weights)
        np.testing.assert_array_equal(i, bi)  # the same neighbours, ties by lowest index
        np.testing.assert_array_equal(d, bd)  # the brute-force formula's values, bit for bit


@settings(max_examples=200, deadline=None)
@given(problems())
def test_fast_nearest_equals_brute_force(problem):
    data, dims, _, weights, queries, _, _ = problem
    handle = NNStore(data.shape[1]).index(dims, weights)  # a handle carries dims and weights only
    store = _grown(problem, lambda st: st.nearest(handle, queries[0]))
    for q in queries:
        i, d = store.nearest(handle, q)
        bi, bd = brute_force_knn(data, q, dims, 1, weights)
        assert i == bi[0]
        assert d == bd[0]  # the brute-force formula's value for that row, bit for bit
        assert store.nearest(handle, q, return_distance=False) == i


@settings(max_examples=150, deadline=None)
@given(problems())
def test_online_nearest_equals_brute_force(problem):
    # one append, one query, as in an online learning loop (each query has exactly one row to take in)
    data, dims, _, weights, queries, options, _ = problem
    store = NNStore(data.shape[1], **options)
    handle = store.index(dims, weights)
    for r, row in enumerate(data):
        store.append(row)
        q = queries[r % len(queries)]
        i, d = store.nearest(handle, q)
        bi, bd = brute_force_knn(data[: r + 1], q, dims, 1, weights)
        assert (i, d) == (bi[0], bd[0])


@pytest.mark.parametrize("scale", [1e-30, 1.0, 1e25])
def test_exact_at_extreme_magnitudes(scale):
    # float32 scans cannot hold 1e25 ** 2 (the index switches to float64) nor resolve 1e-30 ** 2
    rng = np.random.default_rng(3)
    data = rng.random((300, 4)) * scale
    data[150] = data[20]  # an exact duplicate: a tie
    store = NNStore(4)
    handle = store.index([0, 2, 3])
    for r in range(300):
        store.append(data[r])
        if r % 37 == 0:
            store.nearest(handle, data[r, [0, 2, 3]] * 0.99)
    for q in np.vstack([rng.random((20, 3)) * scale, data[[20, 5], :][:, [0, 2, 3]]]):
        bi, bd = brute_force_knn(data, q, [0, 2, 3], 3)
        i, d = store.knn(q, [0, 2, 3], k=3)
        np.testing.assert_array_equal(i, bi)
        np.testing.assert_array_equal(d, bd)
        assert store.nearest(handle, q) == (bi[0], bd[0])


def test_ties_made_by_the_reference_formulas_rounding():
    # 2 + 2.2e-16 rounds to 2.0: by the brute-force formula both rows are at distance 2 from -2, a tie
    # (lowest index wins) although the exact distances differ; a clean clone's hypothesis run found it
    data = np.array([[2.220446049250313e-16], [0.0]])
    store = NNStore(1)
    store.extend(data)
    i, d = store.knn([-2.0], [0])
    bi, bd = brute_force_knn(data, np.array([-2.0]), [0], 1)
    assert i.tolist() == bi.tolist() == [0] and d[0] == bd[0] == 2.0
    assert store.nearest(store.index([0]), np.array([-2.0])) == (0, 2.0)
    rng = np.random.default_rng(9)
    big = np.vstack([rng.random((200, 2)), [[1.0 + 2.2e-16, 0.5], [1.0, 0.5]]]) * 3.0
    for q in ([-5.0, 0.5 * 3.0], [3.0 + 1e-17, 1.5]):
        bi, bd = brute_force_knn(big, np.array(q), [0, 1], 2)
        store = NNStore(2)
        store.extend(big)
        i, d = store.knn(q, [0, 1], k=2)
        np.testing.assert_array_equal(i, bi)
        assert store.nearest(store.index([0, 1]), np.array(q))[0] == bi[0]


def test_ties_broken_by_lowest_index():
    store = NNStore(2)
    for _ in range(10):
        store.append([1.0, 1.0])
    store.append([0.0, 0.0])
    idx, dist = store.knn([1.0, 1.0], [0, 1], k=4)
    assert idx.tolist() == [0, 1, 2, 3]
    idx, dist = store.knn([0.5, 0.5], [0, 1], k=2)
    assert idx.tolist() == [0, 1]  # all equidistant: lowest indices


def test_single_and_batch_shapes_and_weights():
    rng = np.random.default_rng(0)
    data = rng.random((500, 5))
    store = NNStore(5)
    store.extend(data)
    i, d = store.knn(data[10, [3, 1]], [3, 1])
    assert i.shape == (1,) and i[0] == 10 and d[0] == 0
    i, d = store.knn(data[:7][:, [0, 2, 4]], [0, 2, 4], k=3)
    assert i.shape == (7, 3) and np.all(i[:, 0] == np.arange(7))
    w = np.array([100.0, 1.0])
    i, _ = store.knn([0.5, 0.5], [0, 1], weights=w)
    bi, _ = brute_force_knn(data, np.array([0.5, 0.5]), [0, 1], 1, w)
    assert i[0] == bi[0]


def test_growth_and_memory():
    store = NNStore(8)
    rng = np.random.default_rng(1)
    for _ in range(3000):
        store.append(rng.random(8))
    store.knn(rng.random(4), [0, 1, 2, 3])
    store.knn(rng.random(4), [4, 5, 6, 7])
    raw = 3000 * 8 * 8
    assert store.nbytes() <= 3 * raw
    assert len(store) == 3000
    np.testing.assert_array_equal(store.data.shape, (3000, 8))
    with pytest.raises(ValueError):
        store.data[0, 0] = 1.0  # read-only view


@pytest.mark.parametrize("call, match", [
    (lambda s: s.append([1.0]), "'row' parameter"),
    (lambda s: s.append([np.nan, 0, 0]), "'row' parameter"),
    (lambda s: s.knn([0.0], [5]), "'dims' parameter"),
    (lambda s: s.knn([0.0, 0.0], [1, 1]), "'dims' parameter"),
    (lambda s: s.knn([0.0], [0], k=0), "'k' parameter"),
    (lambda s: s.knn([0.0], [0], k=10), "'k' parameter"),
    (lambda s: s.knn([0.0, 1.0], [0]), "'query' parameter"),
    (lambda s: s.knn([np.inf], [0]), "'query' parameter"),
    (lambda s: s.knn([0.0], [0], weights=[-1.0]), "'weights' parameter"),
    (lambda s: s.knn([0.0], ["a"]), "'dims' parameter"),
    (lambda s: s.extend([[0.0, 0.0, 0.0], [1.0, np.nan, 0.0]]), "'rows' parameter"),
    (lambda s: s.index([0], weights=[0.0]), "'weights' parameter"),
])
def test_bad_input_leaves_store_unchanged(call, match):
    store = NNStore(3)
    store.extend(np.eye(3))
    with pytest.raises((ValueError, TypeError), match=match):
        call(store)
    assert len(store) == 3


def test_empty_store():
    with pytest.raises(ValueError, match="empty"):
        NNStore(2).knn([0.0], [0])


def test_views_beyond_max_indexes_are_dropped_and_rebuilt_exactly():
    rng = np.random.default_rng(7)
    data = rng.random((300, 4))
    store = NNStore(4, max_indexes=2)
    store.extend(data[:200])
    views = ([0, 1], [2, 3], [1, 3])
    for r in range(200, 300):
        store.append(data[r])
        for dims in views:  # three views, two kept: each query may rebuild its view from every row
            q = rng.random(2)
            i, d = store.knn(q, dims, k=2)
            bi, bd = brute_force_knn(data[: r + 1], q, dims, 2)
            np.testing.assert_array_equal(i, bi)
            np.testing.assert_array_equal(d, bd)
    assert len(store._views) == 2
    assert store.nbytes() == store._data.nbytes + sum(v.cols.nbytes for v in store._views.values())


# ---------------------------------------------------------------- huge magnitudes (up to the bound MAX_ABS)
_EXPONENTS = st.sampled_from([0, 0, 8, 16, 40, 100, 149])  # decades; 1e149 * 10 = 1e150 = MAX_ABS


@st.composite
def huge_problems(draw):
    """``problems()`` with rows and queries scaled by huge powers of ten (per row), weights at most 1."""
    data, dims, k, weights, queries, options, split = draw(problems())
    rows = np.array([10.0 ** draw(_EXPONENTS) for _ in range(len(data))])
    data = data * rows[:, None]
    qs = np.array([10.0 ** draw(_EXPONENTS) for _ in range(len(queries))])
    queries = queries * qs[:, None]
    if draw(st.booleans()):  # a value at the bound itself
        data[draw(st.integers(0, len(data) - 1)), draw(st.integers(0, data.shape[1] - 1))] = \
            draw(st.sampled_from([MAX_ABS, -MAX_ABS]))
    if weights is not None:
        weights = weights / 5.0  # weighted values stay within the bound
    return data, dims, k, weights, queries, options, split


@settings(max_examples=300, deadline=None)
@given(huge_problems())
def test_knn_equals_brute_force_at_huge_magnitudes(problem):
    test_knn_equals_brute_force.hypothesis.inner_test(problem)


@settings(max_examples=200, deadline=None)
@given(huge_problems())
def test_fast_nearest_equals_brute_force_at_huge_magnitudes(problem):
    test_fast_nearest_equals_brute_force.hypothesis.inner_test(problem)


@settings(max_examples=150, deadline=None)
@given(huge_problems())
def test_online_nearest_equals_brute_force_at_huge_magnitudes(problem):
    test_online_nearest_equals_brute_force.hypothesis.inner_test(problem)


@pytest.mark.parametrize("query_scale", [1e16, 1e40, 1e100, MAX_ABS])
def test_huge_query_against_a_float32_block_is_exact(query_scale):
    # unit-scale rows make a float32 scan block; a query that far cannot be scanned in float32
    rng = np.random.default_rng(5)
    data = rng.random((500, 3))
    store = NNStore(3)
    handle = store.index([0, 1, 2])
    for r, row in enumerate(data):
        store.append(row)
        q = rng.random(3) * (query_scale if r % 50 == 49 else 1.0)  # huge queries between ordinary ones
        assert store.nearest(handle, q) == tuple(v[0] for v in brute_force_knn(data[: r + 1], q, [0, 1, 2]))
    for q in (np.array([query_scale, 0.0, 0.0]), -query_scale * rng.random(3), rng.random(3)):
        i, d = store.knn(q, [0, 1, 2], k=4)
        bi, bd = brute_force_knn(data, q, [0, 1, 2], 4)
        np.testing.assert_array_equal(i, bi)
        np.testing.assert_array_equal(d, bd)
        assert np.all(np.isfinite(d))


def test_an_outlier_row_does_not_break_the_store():
    # one row at the bound among unit rows (the 1e200 is refused; 1e150 is the largest accepted)
    rng = np.random.default_rng(6)
    data = rng.random((400, 3))
    data[57] = [MAX_ABS, 0.0, -MAX_ABS]
    store = NNStore(3)
    handle = store.index([0, 1, 2])
    for r, row in enumerate(data):
        store.append(row)
        q = rng.random(3)
        assert store.nearest(handle, q) == tuple(v[0] for v in brute_force_knn(data[: r + 1], q, [0, 1, 2]))
    for q in (data[57], data[57] * 0.5, rng.random(3)):
        i, d = store.knn(q, [0, 1, 2], k=3)
        bi, bd = brute_force_knn(data, q, [0, 1, 2], 3)
        np.testing.assert_array_equal(i, bi)
        np.testing.assert_array_equal(d, bd)


@pytest.mark.parametrize("call, match", [
    (lambda s: s.append([1e200, 0.0, 0.0]), r"'row' parameter of NNStore.append .*1e\+200.*1e\+150"),
    (lambda s: s.append([0.0, -np.nextafter(MAX_ABS, np.inf), 0.0]), "'row' parameter"),
    (lambda s: s.extend([[0.0, 0.0, 0.0], [1.0, 1e151, 0.0]]), "'rows' parameter"),
    (lambda s: s.knn([1e155], [0]), r"'query' parameter of NNStore.knn .*1e\+155"),
    (lambda s: s.knn([-1e300, 0.0], [0, 1], k=2), "'query' parameter"),
    (lambda s: s.knn([1e150], [0], weights=[2.0]), r"'query' parameter .*times the weights"),
    (lambda s: s.set_state({"rows": [[0.0, 0.0, 1e160]]}), "'rows' parameter"),
])
def test_values_beyond_the_bound_are_refused_and_leave_the_store_unchanged(call, match):
    store = NNStore(3)
    store.extend(np.eye(3))
    store.knn([0.1, 0.2], [0, 1])
    with pytest.raises(ValueError, match=match):
        call(store)
    assert len(store) == 3
    np.testing.assert_array_equal(store.data, np.eye(3))
    assert store.knn([0.9, 0.1], [0, 1])[0].tolist() == [0]  # still answers


def test_append_pair_unchecked_refuses_what_it_cannot_vouch_for():
    store = NNStore(3)
    assert store.append_pair_unchecked(np.array([1e200]), np.array([0.0, 0.0])) is None
    assert store.append_pair_unchecked(np.array([np.nan]), np.array([0.0, 0.0])) is None
    assert len(store) == 0
    assert store.append_pair_unchecked(np.array([1.0]), np.array([0.0, 2.0])) is not None
    assert len(store) == 1


def test_weights_that_push_stored_rows_past_the_bound_refuse_that_view_only():
    store = NNStore(2)
    store.extend([[MAX_ABS, 0.0], [0.0, 1.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="'weights' parameter"):
        store.knn([0.0, 0.0], [0, 1], weights=[10.0, 1.0])
    with pytest.raises(ValueError, match="'weights' parameter"):  # the view stays refused, and consistent
        store.knn([0.0, 0.0], [0, 1], weights=[10.0, 1.0])
    assert store.knn([0.0, 0.9], [0, 1])[0].tolist() == [1]  # other views answer
    assert store.knn([0.0, 0.9], [0, 1], weights=[0.5, 1.0])[0].tolist() == [1]
