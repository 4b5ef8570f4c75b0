"""An exact, incremental nearest-neighbour store over any subset of dimensions.

:class:`NNStore` keeps rows of a fixed width in one growing numpy array
(append is amortised O(1)). Queries name the dimensions to compare (any
subset, in any order) and optional per-dimension weights; for each such
(dims, weights) *view* the store keeps a scan block: the weighted view rows
centred on their mean ``c``, times -2, column-major and in float32, with one
extra row of squared norms. A query is then one matrix-vector product (a BLAS
``gemv`` streaming ``4 (d + 1)`` bytes per row) giving, for every row,
``|x - c|^2 - 2 (x - c).(q - c)``, i.e. its squared distance less ``|q - c|^2``.
Rows appended since a view's last query are written into its block on the
next one.
At the sizes a study reaches (tens of thousands of rows, 4-16 dims) a
kd-tree does not make an experiment faster than this scan.

**Exactness.** float32 never decides an answer. Every row whose scan value lies
within a rigorous float32 error bound of the smallest (``b1 |q - c| + b0``,
from the gemv's rounding and the conversions to float32, with a factor 4 of
slack) is a candidate, and candidates are re-scored in float64 by the
brute-force formula ``d_i = sqrt(sum_d ((X[i, d] - q_d) w_d)^2)``. The answer
is what a brute-force scan sorted by ``(d_i, i)`` gives: the same neighbours in
the same order, ties broken by the lowest row index, and the distances are
that formula's values (:func:`brute_force_knn` is the reference). A view whose
squared norms exceed ``1e30`` is scanned in float64 instead (float32 would
overflow), and a query far outside the float32 range (``|q - c|^2 > 1e30``) is
answered by the brute-force formula itself.

**Magnitude bound.** Every value of a stored row and of a query, times its
weight, must lie within ``[-MAX_ABS, MAX_ABS]`` (``MAX_ABS = 1e150``). Then no
computation can overflow: a squared distance is at most ``4e300 * len(dims)``,
below ``1.8e308`` for the ``<= 10**6`` dims a store can have. Rows and queries
beyond the bound are refused with a ``ValueError`` before anything is stored
(``append``, ``extend``, ``set_state``, ``knn``); with weights above 1 a view
whose weighted values exceed it refuses queries, naming the weights, and stays
as it was.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence
from typing import Literal, overload

import numpy as np
import numpy.typing as npt

from explauto_bimanual._validation import check_array, check_bound, check_int

__all__ = ["MAX_ABS", "NNStore", "brute_force_knn"]

_F32_EPS = float(np.finfo(np.float32).eps) / 2  # unit roundoff 2**-24
_F64_EPS = float(np.finfo(np.float64).eps) / 2
_F32_SAFE = 1e30  # squared magnitudes beyond this switch a view's scan to float64
MAX_ABS = 1e150  # |value * weight| of any stored row or query (see the module docstring)
_MAX_SQ = MAX_ABS * MAX_ABS
_MATMUL = np.matmul  # the ufunc itself: no operator dispatch on the per-query path

#: A validated query shape from :meth:`NNStore.index`: (view key, dims, weights).
Handle = tuple[tuple[tuple[int, ...], "tuple[float, ...] | None"], tuple[int, ...], "np.ndarray | None"]


def _row_norms(diff: np.ndarray) -> np.ndarray:
    """Euclidean norms of the rows of ``diff``: the one formula every distance goes through.

    The array is made C-contiguous first: einsum sums a row in a different
    order for other memory layouts, and distances must be equal bit for bit.
    """
    diff = np.ascontiguousarray(diff)
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def brute_force_knn(data: npt.ArrayLike, query: npt.ArrayLike, dims: Sequence[int], k: int = 1,
                    weights: npt.ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reference k-NN: indices and distances sorted by (distance, index)."""
    x = np.asarray(data)[:, dims]
    diff = x - np.asarray(query, dtype=float)
    if weights is not None:
        diff = diff * np.asarray(weights, dtype=float)
    d = _row_norms(diff)
    order = np.lexsort((np.arange(len(d)), d))[:k]
    return order, d[order]


class _UnsafeQuery(Exception):
    """Internal: a query too far from a float32 scan block to be scanned safely (answered by brute force)."""


class _View:
    """The scan block of one (dims, weights) view.

    ``cols`` holds the first ``n_cols`` rows of the weighted view centred on
    ``offset`` (the mean of the rows present when the view was made), times
    -2, column-major, with one extra row of squared norms, so that
    ``[q - c, 1] @ cols`` is ``|x - c|^2 - 2 (x - c).(q - c)``.
    """

    __slots__ = ("dims", "dim_list", "weights", "d", "offset", "dtype", "cols", "n_cols", "r2max", "r", "eps",
                 "qa", "qa_head", "qc", "b0", "b1", "tie_coef", "r2lim", "q2safe")

    def __init__(self, dims: Sequence[int], weights: np.ndarray | None, first_rows: np.ndarray) -> None:
        dl = [int(v) for v in dims]
        # contiguous dims (the usual m_dims, s_dims) are read with a slice, not fancy indexing
        self.dims: slice | np.ndarray = (slice(dl[0], dl[-1] + 1) if dl == list(range(dl[0], dl[0] + len(dl)))
                                         else np.array(dl))
        self.dim_list = dl
        self.weights = weights
        self.d = len(dl)
        v = self.view(first_rows)
        self.offset = v.mean(axis=0) if len(v) else np.zeros(self.d)
        self.dtype: type = np.float32
        self.cols: np.ndarray = np.empty((self.d + 1, 64), dtype=self.dtype)
        self.n_cols = 0
        self.r2max = 0.0  # the largest |x - c|^2 of the block, and its square root
        self.r = 0.0
        self.eps = _F32_EPS  # the coarsest precision the block's values went through
        self.qc = np.empty(self.d)  # q - c, float64 (scan_values' work buffer)
        self.tie_coef = 8.0 * (self.d + 4) * _F64_EPS
        # squared norms |v - c|^2 that values within MAX_ABS (and c, their mean) cannot exceed, with slack
        self.r2lim = 4.01 * _MAX_SQ * self.d
        self._set_precision()

    def _set_precision(self) -> None:
        """(Re)build what depends on the scan precision and on the largest squared norm: query vector, bound."""
        full: np.ndarray = np.ones(self.d + 1, dtype=self.dtype)
        self.qa, self.qa_head = full, full[: self.d]
        # gemv rounding: gamma_{d+1} * sum |a_i b_i| <= (d + 1) u (2 |x| |q| + |x|^2), plus the conversions
        # of x, |x|^2 and q to the scan precision; a factor 4 of slack on top: bound = b1 |q - c| + b0
        c = 4.0 * (self.d + 4) * self.eps
        self.b1 = c * 2.0 * self.r
        self.b0 = c * self.r2max + (self.d + 4) * 1e-37
        # a float32 scan of a query farther than this from c could overflow (|x - c|^2 <= _F32_SAFE too)
        self.q2safe = _F32_SAFE if self.dtype is np.float32 else self.r2lim

    def view(self, rows: np.ndarray) -> np.ndarray:
        """The weighted view ``rows[:, dims] * weights``."""
        v = rows[:, self.dims]
        if self.weights is not None:
            v = v * self.weights
        return v

    def _raise_r2max(self, m: float) -> None:
        if not m <= self.r2lim:
            raise ValueError("The 'weights' parameter of NNStore.knn times the stored values over dims %s must lie "
                             "within +-%g (a squared norm of at most %g). Got a row of squared norm %g instead."
                             % (self.dim_list, MAX_ABS, self.r2lim, m))
        self.r2max = m
        self.r = float(np.sqrt(m))
        if self.dtype is np.float32 and m > _F32_SAFE:
            self.dtype = np.float64
            cols: np.ndarray = np.empty(self.cols.shape)
            cols[:, : self.n_cols] = self.cols[:, : self.n_cols]  # (the rest is unwritten memory)
            self.cols = cols
            # eps stays float32's: the converted columns keep their float32 rounding errors
        self._set_precision()

    def push(self, rows: np.ndarray) -> None:
        """Append stored rows to the scan block (raising the error bound first, growing the block geometrically)."""
        vc = self.view(rows) - self.offset
        sq = np.einsum("ij,ij->i", vc, vc)
        m = float(sq.max()) if len(sq) else 0.0
        if m > self.r2max:
            self._raise_r2max(m)
        need = self.n_cols + len(vc)
        if need > self.cols.shape[1]:
            new: np.ndarray = np.empty((self.d + 1, max(need, 2 * self.cols.shape[1])), dtype=self.dtype)
            new[:, : self.n_cols] = self.cols[:, : self.n_cols]
            self.cols = new
        self.cols[: self.d, self.n_cols:need] = -2.0 * vc.T
        self.cols[self.d, self.n_cols:need] = sq
        self.n_cols = need

    def scan_values(self, q: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(values, bound, |q - c|^2)``: ``values[j] = |x_j - c|^2 - 2 (x_j - c).(q - c)`` in the
        scan precision and a rigorous bound on any value's error."""
        qc = np.subtract(q, self.offset, out=self.qc)
        qn2 = float(qc.dot(qc))
        if not qn2 <= self.q2safe:
            if qn2 <= self.r2lim:
                raise _UnsafeQuery
            raise ValueError("The 'query' parameter of NNStore.knn, times the weights, must lie within +-%g over "
                             "dims %s (a squared distance of at most %g from the rows' mean). Got %r instead."
                             % (MAX_ABS, self.dim_list, self.r2lim, q))
        self.qa_head[...] = qc  # rounded to the scan precision
        vals = _MATMUL(self.qa, self.cols[:, : self.n_cols])
        return vals, self.b1 * math.sqrt(qn2) + self.b0, qn2

    def threshold(self, v: float, bound: float, qn2: float) -> float:
        """Scan values up to which a row may tie with one of scan value ``v`` *by the brute-force formula*.

        ``2 bound`` covers the scan's own error on both values; the second term
        the float64 rounding of the reference formula itself (relative
        ``(d + 3) u`` on a squared distance, with slack), which can make two
        distances that differ mathematically compare equal.
        """
        return v + 2.0 * bound + self.tie_coef * max(0.0, v + bound + qn2)


class NNStore:
    """Rows of ``n_dims`` floats with exact k-nearest-neighbour queries over any dims subset.

    Parameters
    ----------
    n_dims : int
        Width of a row.
    max_indexes : int, default=16
        Views (one per distinct (dims, weights) queried) kept; the least
        recently used is dropped beyond that.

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

    def __init__(self, n_dims: int, *, max_indexes: int = 16) -> None:
        self.n_dims = check_int(n_dims, "n_dims", low=1, high=10**6, owner="NNStore")
        self.max_indexes = check_int(max_indexes, "max_indexes", low=1, high=10**4, owner="NNStore")
        self._data = np.empty((16, self.n_dims))
        self._n = 0
        self._views: OrderedDict[tuple, _View] = OrderedDict()

    # ------------------------------------------------------------------ data
    def __len__(self) -> int:
        return self._n

    @property
    def data(self) -> np.ndarray:
        """The stored rows, (n, n_dims) read-only view."""
        v = self._data[: self._n]
        v.flags.writeable = False
        return v

    def row(self, i: int) -> np.ndarray:
        """A copy of row ``i``."""
        return self._data[i].copy()

    def append(self, row: npt.ArrayLike) -> int:
        """Append one row (validated, every ``|value| <= MAX_ABS``); returns its index."""
        r = check_array(row, "row", shape=(self.n_dims,), owner="NNStore.append")
        check_bound(r, MAX_ABS, "row", "NNStore.append")
        return self.append_unchecked(r)

    def append_pair_unchecked(self, a: np.ndarray, b: np.ndarray, max_norm: float = MAX_ABS) -> np.ndarray | None:
        """Append the row ``(a, b)`` if its norm is at most ``max_norm``; return it (a view), else None.

        None means nothing was added: a value is NaN or infinite, or the row
        is too large for this quick test (a caller then checks each value).
        ``max_norm`` must be at most ``MAX_ABS``. ``a`` and ``b`` must be
        float vectors whose lengths add up to ``n_dims`` (not checked); the row
        is written in place, without a concatenated copy.
        """
        n = self._n
        if n == len(self._data):
            self._grow(n + 1)
        r = self._data[n]
        k = len(a)
        r[:k] = a
        r[k:] = b
        if not math.hypot(*r.tolist()) <= max_norm:  # False for NaN; hypot cannot overflow (no warning)
            return None  # row n is scratch space until _n moves past it
        self._n = n + 1
        return r

    def append_unchecked(self, row: np.ndarray) -> int:
        """Append a row already known to be a float vector of length ``n_dims``, every ``|value| <= MAX_ABS``."""
        if self._n == len(self._data):
            self._grow(self._n + 1)
        self._data[self._n] = row
        self._n += 1
        return self._n - 1

    def extend(self, rows: npt.ArrayLike) -> None:
        """Append several rows (validated together; nothing is added if any is invalid)."""
        r = check_array(rows, "rows", shape=(None, self.n_dims), owner="NNStore.extend")
        check_bound(r, MAX_ABS, "rows", "NNStore.extend")
        if self._n + len(r) > len(self._data):
            self._grow(self._n + len(r))
        self._data[self._n:self._n + len(r)] = r
        self._n += len(r)

    def _grow(self, needed: int) -> None:
        cap = len(self._data)
        while cap < needed:
            cap = max(16, int(cap * 1.25) + 1)
        new = np.empty((cap, self.n_dims))
        new[: self._n] = self._data[: self._n]
        self._data = new

    def clear(self) -> None:
        """Remove every row (and every view)."""
        self._data = np.empty((16, self.n_dims))
        self._n = 0
        self._views.clear()

    def nbytes(self) -> int:
        """Bytes held: the row buffer plus every view's scan block."""
        return self._data.nbytes + sum(v.cols.nbytes for v in self._views.values())

    # ------------------------------------------------------------------ views
    def _check_dims(self, dims: Sequence[int], owner: str) -> tuple[int, ...]:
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

    def _view(self, key: tuple, dims: tuple[int, ...], weights: np.ndarray | None) -> _View:
        """The view of ``key`` (made on first use), its scan block covering every row."""
        view = self._views.get(key)
        if view is None:
            view = _View(dims, weights, self._data[: self._n])
            self._views[key] = view
            while len(self._views) > self.max_indexes:
                self._views.popitem(last=False)
        else:
            self._views.move_to_end(key)
        self._catch_up(view)
        return view

    def _catch_up(self, view: _View) -> None:
        """Write the rows appended since the last query into ``view``'s scan block."""
        if self._n > view.n_cols:
            view.push(self._data[view.n_cols:self._n])

    def index(self, dims: Sequence[int], weights: npt.ArrayLike | None = None) -> Handle:
        """A handle for repeated queries over ``dims`` (validated once), see :meth:`nearest`."""
        d = self._check_dims(dims, "NNStore.index")
        w = self._check_weights(weights, len(d), "NNStore.index")
        return (self._key(d, w), d, w)

    @staticmethod
    def _key(dims: tuple[int, ...], w: np.ndarray | None) -> tuple:
        return (dims, None if w is None else tuple(w.tolist()))

    @staticmethod
    def _check_weights(weights: npt.ArrayLike | None, n: int, owner: str) -> np.ndarray | None:
        if weights is None:
            return None
        w = check_array(weights, "weights", shape=(n,), owner=owner)
        if np.any(w <= 0):
            raise ValueError("The 'weights' parameter of %s must be positive. Got %r instead." % (owner, w))
        return w

    # ------------------------------------------------------------------ queries
    @overload
    def nearest(self, handle: Handle, q_raw: np.ndarray, return_distance: Literal[True] = ...) -> tuple[int, float]:
        ...

    @overload
    def nearest(self, handle: Handle, q_raw: np.ndarray, return_distance: Literal[False]) -> int:
        ...

    def nearest(self, handle: Handle, q_raw: np.ndarray, return_distance: bool = True) -> tuple[int, float] | int:
        """Exact 1-NN of one (already validated) query: ``(index, distance)``.

        ``handle`` comes from :meth:`index`; ``q_raw`` is a float array of
        ``len(dims)`` values. The index is exact; the distance is the
        brute-force formula's value for that row. With
        ``return_distance=False`` only the index is returned. This is
        :meth:`knn` with ``k = 1`` for the online case (one query, the view
        validated once), answering the same.
        """
        key, dims, w = handle
        if self._n == 0:
            raise ValueError("NNStore.nearest: the store is empty.")
        q = q_raw * w if w is not None else q_raw
        view = self._views.get(key)
        if view is None:
            view = self._view(key, dims, w)
        else:
            self._views.move_to_end(key)
            if view.n_cols != self._n:
                self._catch_up(view)
        try:
            vals, bound, qn2 = view.scan_values(q)
        except _UnsafeQuery:  # too far from a float32 scan block: the brute-force formula answers
            i, d = self._brute(view, q_raw, 1)
            return (int(i[0]), float(d[0])) if return_distance else int(i[0])
        j = int(np.argmin(vals))
        if len(vals) > 1:
            vj = float(vals[j])
            vals[j] = np.inf
            thr = view.threshold(vj, bound, qn2)
            if not vals[np.argmin(vals)] > thr:  # the runner-up may tie: re-score every candidate
                vals[j] = vj
                best, dist = self._rescore_min(view, np.flatnonzero(vals <= thr), q_raw)
                return (best, dist) if return_distance else best
        return (j, float(self._distances(view, [j], q_raw)[0])) if return_distance else j

    def _distances(self, view: _View, idx: np.ndarray | list[int], q_raw: np.ndarray) -> np.ndarray:
        """The brute-force formula's distances ``|(x - q) w|`` of rows ``idx`` over the view's dims."""
        diff = self._data[idx][:, view.dims] - q_raw
        if view.weights is not None:
            diff = diff * view.weights
        return _row_norms(diff)

    def _rescore_min(self, view: _View, idx: np.ndarray, q_raw: np.ndarray) -> tuple[int, float]:
        dist = self._distances(view, idx, q_raw)
        o = np.lexsort((idx, dist))[0]
        return int(idx[o]), float(dist[o])

    def knn(self, query: npt.ArrayLike, dims: Sequence[int], k: int = 1,
            weights: npt.ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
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
        d = self._check_dims(dims, "NNStore.knn")
        k = check_int(k, "k", low=1, high=10**9, owner="NNStore.knn")
        q = check_array(query, "query", owner="NNStore.knn")
        single = q.ndim == 1
        q2 = q[None, :] if single else q
        if q2.ndim != 2 or q2.shape[1] != len(d):
            raise ValueError("The 'query' parameter of NNStore.knn must have %d values per query (one per dim). "
                             "Got shape %s instead." % (len(d), q.shape))
        w = self._check_weights(weights, len(d), "NNStore.knn")
        check_bound(q2, MAX_ABS, "query", "NNStore.knn")
        if w is not None:
            check_bound(q2 * w, MAX_ABS, "query", "NNStore.knn", " (times the weights)")
        if self._n == 0:
            raise ValueError("NNStore.knn: the store is empty.")
        if k > self._n:
            raise ValueError("The 'k' parameter of NNStore.knn must be <= the number of rows (%d). Got %d instead."
                             % (self._n, k))
        qs = q2 * w if w is not None else q2
        view = self._view(self._key(d, w), d, w)
        out_i = np.empty((len(qs), k), dtype=np.int64)
        out_d = np.empty((len(qs), k))
        for r in range(len(qs)):
            try:
                out_i[r], out_d[r] = self._query_one(view, q2[r], qs[r], k)
            except _UnsafeQuery:
                out_i[r], out_d[r] = self._brute(view, q2[r], k)
        if single:
            return out_i[0], out_d[0]
        return out_i, out_d

    def _brute(self, view: _View, q_raw: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Exact k-NN by the brute-force formula over every row (queries too far for a float32 scan)."""
        idx = np.arange(self._n)
        dist = self._distances(view, idx, q_raw)
        order = np.lexsort((idx, dist))[:k]
        return idx[order], dist[order]

    def _query_one(self, view: _View, q_raw: np.ndarray, q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Exact k-NN of one query: the scan's candidates (ties included), re-scored by the formula."""
        vals, bound, qn2 = view.scan_values(q)
        rows: np.ndarray = np.arange(view.n_cols)
        if len(vals) > k:
            kth = float(vals[np.argmin(vals)] if k == 1 else np.partition(vals, k - 1)[k - 1])
            rows = rows[np.flatnonzero(vals <= view.threshold(kth, bound, qn2))]
        dist = self._distances(view, rows, q_raw)
        order = np.lexsort((rows, dist))[:k]
        return rows[order], dist[order]

    def nearest_distance(self, query: npt.ArrayLike, dims: Sequence[int],
                         weights: npt.ArrayLike | None = None) -> float | np.ndarray:
        """Distance from ``query`` to its nearest row over ``dims`` (see :meth:`knn`)."""
        _, d = self.knn(query, dims, k=1, weights=weights)
        return d[..., 0] if np.ndim(d) == 2 else float(d[0])

    # ------------------------------------------------------------------ persistence
    def get_state(self) -> dict[str, np.ndarray]:
        """The stored rows (a copy): ``{'rows': (n, n_dims) array}``."""
        return {"rows": self._data[: self._n].copy()}

    def set_state(self, state: dict[str, npt.ArrayLike]) -> None:
        """Replace the rows by ``state['rows']`` (validated first: on error the store is unchanged)."""
        rows = check_array(state["rows"], "rows", owner="NNStore.set_state").reshape(-1, self.n_dims)
        check_bound(rows, MAX_ABS, "rows", "NNStore.set_state")
        self.clear()
        if len(rows):
            self.extend(rows)
