"""An exact, incremental nearest-neighbour store over any subset of dimensions.

:class:`NNStore` keeps rows of a fixed width in one growing numpy array
(append is amortised O(1)). Queries name the dimensions to compare (any
subset, in any order) and optional per-dimension weights; for each such
(dims, weights) key the store keeps a :class:`scipy.spatial.cKDTree` over the
rows seen when it was last built, plus a vectorised brute-force scan of the
rows appended since (at most ``tail_size``; past that the tree is rebuilt on
the next query). A query therefore costs one tree search (logarithmic in the
number of rows for the low-dimensional manifolds sensorimotor data lives on)
plus a scan of at most ``tail_size`` rows, whatever the size of the store.

Results are **exact**: the same neighbours, in the same order, as a brute-force
scan ``d_i = sqrt(sum_d ((X[i, d] - q_d) w_d)^2)`` sorted by ``(d_i, i)``, i.e.
ties are broken by the lowest row index (distances agree up to floating-point
rounding). Whenever two candidates are within a relative 1e-9 of each other
(a tie, or a near-tie rounding could flip), every such candidate from the tree
and from the tail is re-scored with exactly that formula before sorting.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from scipy.spatial import cKDTree

from explauto_bimanual._validation import check_array, check_int

__all__ = ["NNStore", "brute_force_knn"]

_REL_TOL = 1e-9


def brute_force_knn(data, query, dims, k=1, weights=None):
    """Reference k-NN: indices and distances sorted by (distance, index)."""
    x = data[:, dims]
    diff = x - query
    if weights is not None:
        diff = diff * weights
    d = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    order = np.lexsort((np.arange(len(d)), d))[:k]
    return order, d[order]


class _Index:
    """A kd-tree over the first ``n_tree`` rows of one (dims, weights) view, plus the scanned tail."""

    __slots__ = ("dims", "weights", "tree", "n_tree", "tail_buf", "n_tail")

    def __init__(self, dims, weights, tail_size):
        self.dims = dims
        self.weights = weights
        self.tree = None
        self.n_tree = 0
        self.tail_buf = np.empty((tail_size, len(dims)))
        self.n_tail = 0

    def view(self, rows):
        v = rows[:, self.dims]
        if self.weights is not None:
            v = v * self.weights
        return v

    @property
    def tail(self):
        return self.tail_buf[: self.n_tail]


class NNStore:
    """Rows of ``n_dims`` floats with exact k-nearest-neighbour queries over any dims subset.

    Parameters
    ----------
    n_dims : int
        Width of a row.
    tail_size : int, default=512
        Rows appended since an index's tree was built that are scanned by brute
        force; more trigger a rebuild at the next query of that index.
    max_indexes : int, default=16
        Indexes (one per distinct (dims, weights) queried) kept; the least
        recently used is dropped beyond that.
    leafsize : int, default=16
        cKDTree leaf size.

    Examples
    --------
    >>> store = NNStore(3)
    >>> store.append([0.0, 0.0, 1.0]); store.append([1.0, 0.0, 2.0]); store.append([0.9, 5.0, 3.0])
    0
    1
    2
    >>> idx, dist = store.knn([1.0], dims=[0], k=2)
    >>> idx.tolist(), dist.round(3).tolist()
    ([1, 2], [0.0, 0.1])
    """

    def __init__(self, n_dims, *, tail_size=512, max_indexes=16, leafsize=16):
        self.n_dims = check_int(n_dims, "n_dims", low=1, high=10**6, owner="NNStore")
        self.tail_size = check_int(tail_size, "tail_size", low=1, high=10**9, owner="NNStore")
        self.max_indexes = check_int(max_indexes, "max_indexes", low=1, high=10**4, owner="NNStore")
        self.leafsize = check_int(leafsize, "leafsize", low=1, high=10**6, owner="NNStore")
        self._data = np.empty((16, self.n_dims))
        self._n = 0
        self._indexes = OrderedDict()

    # ------------------------------------------------------------------ data
    def __len__(self):
        return self._n

    @property
    def data(self):
        """The stored rows, (n, n_dims) read-only view."""
        v = self._data[: self._n]
        v.flags.writeable = False
        return v

    def row(self, i):
        return self._data[i].copy()

    def append(self, row):
        """Append one row (validated); returns its index."""
        r = check_array(row, "row", shape=(self.n_dims,), owner="NNStore.append")
        if self._n == len(self._data):
            self._grow(self._n + 1)
        self._data[self._n] = r
        self._n += 1
        return self._n - 1

    def append_unchecked(self, row):
        """Append a row already known to be a finite float vector of length ``n_dims``."""
        if self._n == len(self._data):
            self._grow(self._n + 1)
        self._data[self._n] = row
        self._n += 1
        return self._n - 1

    def extend(self, rows):
        """Append several rows (validated together; nothing is added if any is invalid)."""
        r = check_array(rows, "rows", shape=(None, self.n_dims), owner="NNStore.extend")
        if self._n + len(r) > len(self._data):
            self._grow(self._n + len(r))
        self._data[self._n:self._n + len(r)] = r
        self._n += len(r)

    def _grow(self, needed):
        cap = len(self._data)
        while cap < needed:
            cap = max(16, int(cap * 1.25) + 1)
        new = np.empty((cap, self.n_dims))
        new[: self._n] = self._data[: self._n]
        self._data = new

    def clear(self):
        self._data = np.empty((16, self.n_dims))
        self._n = 0
        self._indexes.clear()

    def nbytes(self):
        """Bytes held: the row buffer plus every index (tree copies, node arrays, tails)."""
        total = self._data.nbytes
        for ix in self._indexes.values():
            if ix.tree is not None:
                total += ix.tree.data.nbytes + ix.tree.indices.nbytes + _tree_node_bytes(ix.tree)
            total += ix.tail_buf.nbytes
        return total

    # ------------------------------------------------------------------ queries
    def _check_dims(self, dims, owner):
        try:
            d = [int(v) for v in dims]
        except (TypeError, ValueError):
            raise TypeError("The 'dims' parameter of %s must be a sequence of ints. Got %r instead." % (owner, dims)) \
                from None
        if not d:
            raise ValueError("The 'dims' parameter of %s must not be empty." % owner)
        if len(set(d)) != len(d) or min(d) < 0 or max(d) >= self.n_dims:
            raise ValueError("The 'dims' parameter of %s must be distinct ints in [0, %d). Got %r instead."
                             % (owner, self.n_dims, list(dims)))
        if any(not float(v).is_integer() for v in dims):
            raise TypeError("The 'dims' parameter of %s must be a sequence of ints. Got %r instead." % (owner, dims))
        return tuple(d)

    def _index(self, dims, weights):
        key = (dims, None if weights is None else tuple(weights.tolist()))
        ix = self._indexes.get(key)
        if ix is None:
            ix = _Index(np.array(dims), weights, self.tail_size)
            self._indexes[key] = ix
            while len(self._indexes) > self.max_indexes:
                self._indexes.popitem(last=False)
        elif next(reversed(self._indexes)) is not key:
            self._indexes.move_to_end(key)
        self._refresh(ix)
        return ix

    def _refresh(self, ix):
        n = self._n
        covered = ix.n_tree + ix.n_tail
        if covered == n:
            return
        if n - ix.n_tree > self.tail_size:
            ix.tree = cKDTree(ix.view(self._data[:n]), leafsize=self.leafsize, balanced_tree=False,
                              compact_nodes=False)
            ix.n_tree = n
            ix.n_tail = 0
        else:
            ix.tail_buf[ix.n_tail:n - ix.n_tree] = ix.view(self._data[covered:n])
            ix.n_tail = n - ix.n_tree

    def index(self, dims, weights=None):
        """A handle for repeated queries over ``dims`` (validated once), see :meth:`nearest`."""
        dims = self._check_dims(dims, "NNStore.index")
        w = None
        if weights is not None:
            w = check_array(weights, "weights", shape=(len(dims),), owner="NNStore.index")
            if np.any(w <= 0):
                raise ValueError("The 'weights' parameter of NNStore.index must be positive. Got %r instead." % (w,))
        return (dims, w)

    def nearest(self, handle, q_raw):
        """Fast exact 1-NN of one (already validated) query: ``(index, distance)``.

        ``handle`` comes from :meth:`index`; ``q_raw`` is a float array of
        ``len(dims)`` values. Distances equal the brute-force ones up to
        floating-point rounding; indices are exact (near-ties fall back to an
        exact re-scoring).
        """
        dims, w = handle
        if self._n == 0:
            raise ValueError("NNStore.nearest: the store is empty.")
        ix = self._index(dims, w)
        q = q_raw * w if w is not None else q_raw
        tol = _REL_TOL
        best_i, best_d = -1, np.inf
        if ix.tree is not None:
            if ix.n_tree >= 2:
                d, i = ix.tree.query(q, k=2)
                if d[1] <= d[0] * (1 + tol) + 1e-12:
                    return self._exact_one(ix, q_raw, q)
                best_i, best_d = int(i[0]), float(d[0])
            else:
                best_d, best_i = ix.tree.query(q, k=1)
                best_i, best_d = int(best_i), float(best_d)
        nt = ix.n_tail
        if nt:
            diff = ix.tail_buf[:nt] - q
            dt = np.einsum("ij,ij->i", diff, diff)
            j = int(dt.argmin())
            dj2 = dt[j]
            dj = float(np.sqrt(dj2))
            if nt > 1 and np.count_nonzero(dt <= dj2 * (1 + 2 * tol) + 1e-24) > 1:
                return self._exact_one(ix, q_raw, q)
            if abs(dj - best_d) <= tol * max(dj, best_d) + 1e-12:
                return self._exact_one(ix, q_raw, q)
            if dj < best_d:
                best_i, best_d = ix.n_tree + j, dj
        return best_i, best_d

    def _exact_one(self, ix, q_raw, q):
        i, d = self._query_one(ix, q_raw, q, 1)
        return int(i[0]), float(d[0])

    def knn(self, query, dims, k=1, weights=None):
        """The ``k`` nearest rows to ``query`` over ``dims``.

        Parameters
        ----------
        query : array-like, shape (len(dims),) or (n_queries, len(dims))
        dims : sequence of int
            Columns compared, matching the order of ``query``'s values.
        k : int
            Number of neighbours (at most ``len(self)``).
        weights : array-like of shape (len(dims),), optional
            Per-dimension scale applied to differences (e.g. ``1 / range``).

        Returns
        -------
        indices : int array, shape (k,) or (n_queries, k)
        distances : float array, same shape, sorted ascending (ties by index)
        """
        dims = self._check_dims(dims, "NNStore.knn")
        k = check_int(k, "k", low=1, high=10**9, owner="NNStore.knn")
        q = check_array(query, "query", owner="NNStore.knn")
        single = q.ndim == 1
        q2 = q[None, :] if single else q
        if q2.ndim != 2 or q2.shape[1] != len(dims):
            raise ValueError("The 'query' parameter of NNStore.knn must have %d values per query (one per dim). "
                             "Got shape %s instead." % (len(dims), q.shape))
        w = None
        if weights is not None:
            w = check_array(weights, "weights", shape=(len(dims),), owner="NNStore.knn")
            if np.any(w <= 0):
                raise ValueError("The 'weights' parameter of NNStore.knn must be positive. Got %r instead." % (w,))
        if self._n == 0:
            raise ValueError("NNStore.knn: the store is empty.")
        if k > self._n:
            raise ValueError("The 'k' parameter of NNStore.knn must be <= the number of rows (%d). Got %d instead."
                             % (self._n, k))
        ix = self._index(dims, w)
        qs = q2 * w if w is not None else q2
        out_i = np.empty((len(qs), k), dtype=np.int64)
        out_d = np.empty((len(qs), k))
        for r in range(len(qs)):
            out_i[r], out_d[r] = self._query_one(ix, q2[r], qs[r], k)
        if single:
            return out_i[0], out_d[0]
        return out_i, out_d

    def _query_one(self, ix, q_raw, q, k):
        """Exact k-NN of one query: tree and tail candidates (ties included), re-scored exactly."""
        cand = []
        tol = _REL_TOL
        if ix.tree is not None:
            n_t = ix.n_tree
            kk = min(k + 1, n_t)
            d, i = ix.tree.query(q, k=kk)
            d = np.atleast_1d(d)
            i = np.atleast_1d(i).astype(np.int64)
            if kk > k:
                r = d[k - 1]
                if d[k] <= r * (1 + tol) + 1e-12:
                    # the (k+1)-th is (numerically) as close as the k-th: gather every tie
                    i = np.asarray(ix.tree.query_ball_point(q, r * (1 + tol) + 1e-12), dtype=np.int64)
                else:
                    i = i[:k]
            cand.append(i)
        tail = ix.tail
        if len(tail):
            diff = tail - q
            dt = np.einsum("ij,ij->i", diff, diff)
            if len(dt) > k:
                kth = dt[np.argpartition(dt, k - 1)[:k]].max()
                part = np.flatnonzero(dt <= kth * (1 + 2 * tol) + 1e-24)
            else:
                part = np.arange(len(dt))
            cand.append(part + ix.n_tree)
        idx = np.concatenate(cand) if len(cand) > 1 else cand[0]
        # exact re-scoring with the brute-force formula ((x - q) * w)
        diff = self._data[idx][:, ix.dims] - q_raw
        if ix.weights is not None:
            diff = diff * ix.weights
        dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        order = np.lexsort((idx, dist))[:k]
        return idx[order], dist[order]

    def nearest_distance(self, query, dims, weights=None):
        """Distance from ``query`` to its nearest row over ``dims`` (see :meth:`knn`)."""
        _, d = self.knn(query, dims, k=1, weights=weights)
        return d[..., 0] if np.ndim(d) == 2 else float(d[0])

    # ------------------------------------------------------------------ persistence
    def get_state(self):
        return {"rows": self._data[: self._n].copy()}

    def set_state(self, state):
        rows = np.array(state["rows"], dtype=float).reshape(-1, self.n_dims)
        self.clear()
        if len(rows):
            self.extend(rows)


def _tree_node_bytes(tree):
    # cKDTree does not expose its node buffer size; nodes ~ 2 n / leafsize, ~100 bytes each.
    return int(2 * tree.n / max(1, tree.leafsize) * 100)
