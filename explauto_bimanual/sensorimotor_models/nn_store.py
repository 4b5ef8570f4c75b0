"""An exact, incremental nearest-neighbour store over any subset of dimensions.

:class:`NNStore` keeps rows of a fixed width in one growing numpy array
(append is amortised O(1)). Queries name the dimensions to compare (any
subset, in any order) and optional per-dimension weights; for each such
(dims, weights) key the store keeps an *index* that answers in one of three ways:

* ``'tree'``: a :class:`scipy.spatial.cKDTree` over the rows seen when it was
  last built, plus a scan of the rows appended since (at most ``tail_size``;
  past that the tree is rebuilt at the next query). Cost: one tree search
  (logarithmic in the number of rows for low-dimensional data) plus the scan.
* ``'scan'``: one matrix-vector product over every row, in float32, column-major
  (a BLAS ``gemv`` streaming ``4 (d + 1)`` bytes per row).
* ``'slab'``: the same scan columns, sorted by the view coordinate of largest
  spread (merged in from a tail of at most ``tail_size`` rows), and a 1-NN query
  scans only the rows whose coordinate lies within ``r0`` of the query's, plus
  the tail. A row outside that slab is farther than ``r0``; once the best
  candidate is provably nearer than that, the answer is exact, else the whole
  block is scanned. ``r0`` follows the recent nearest distances. In 4-6
  dimensions this scans a quarter of the rows or less (k-NN queries scan all).

All scans compute ``|x|^2 - 2 x.q`` in float32 and keep every row within a
rigorous float32 error bound of the smallest value as a candidate; candidates
are then re-scored in float64 with the brute-force formula, so float32 never
decides an answer. In high intrinsic dimension a kd-tree has to visit most of
its leaves (at 20 000 uniform 12-D rows cKDTree takes ~100 us per query, the
scan ~17 us), in low dimension the tree or the slab wins at large sizes:
with ``strategy='auto'`` (default) an index starts as a scan and, each time its
row count has doubled past ``auto_min_rows``, times the ways (the slab only for
views of at most 8 dims) on a few probe queries and keeps the fastest. The
choice only changes speed, never an answer.

Results are **exact**: the same neighbours, in the same order, as a brute-force
scan ``d_i = sqrt(sum_d ((X[i, d] - q_d) w_d)^2)`` sorted by ``(d_i, i)``, i.e.
ties are broken by the lowest row index, and the distances returned are that
formula's values for the rows found (bit-identical whichever way was used).
Whenever two tree candidates are within a relative 1e-9 of each other (a tie,
or a near-tie rounding could flip), every such candidate is re-scored too.

**Magnitude bound.** Every value of a stored row and of a query, times its
weight, must lie within ``[-MAX_ABS, MAX_ABS]`` (``MAX_ABS = 1e150``). Then no
computation can overflow: a squared distance is at most ``4e300 * len(dims)``,
below ``1.8e308`` for the ``<= 10**6`` dims a store can have. Rows and queries
beyond the bound are refused with a ``ValueError`` before anything is stored
(``append``, ``extend``, ``set_state``, ``knn``); with weights above 1 a view
whose weighted values exceed it refuses queries, naming the weights, and stays
as it was. A query far outside a float32 scan's safe range (``|q - c| > 1e15``)
is answered by the brute-force formula itself.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict

import numpy as np
from scipy.spatial import cKDTree

from explauto_bimanual._validation import check_array, check_bound, check_choice, check_int

__all__ = ["MAX_ABS", "NNStore", "brute_force_knn"]

_REL_TOL = 1e-9
_F32_EPS = float(np.finfo(np.float32).eps) / 2  # unit roundoff 2**-24
_F64_EPS = float(np.finfo(np.float64).eps) / 2
_F32_SAFE = 1e30  # squared magnitudes beyond this switch an index's scan to float64
MAX_ABS = 1e150  # |value * weight| of any stored row or query (see the module docstring)
_MAX_SQ = MAX_ABS * MAX_ABS
STRATEGIES = ("auto", "tree", "scan", "slab")
_SLAB_MAX_DIMS = 8  # 'auto' also times a slab index for views of at most this many dims
_MIN = np.minimum.reduce  # ndarray.min without its Python-level wrapper
_MATMUL = np.matmul  # the ufunc itself: no operator dispatch (and ndarray.dot, not np.dot: no __array_function__)


def _row_norms(diff):
    """Euclidean norms of the rows of ``diff``: the one formula every distance goes through.

    The array is made C-contiguous first: einsum sums a row in a different
    order for other memory layouts, and distances must be equal bit for bit.
    """
    diff = np.ascontiguousarray(diff)
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def brute_force_knn(data, query, dims, k=1, weights=None):
    """Reference k-NN: indices and distances sorted by (distance, index)."""
    x = np.asarray(data)[:, dims]
    diff = x - query
    if weights is not None:
        diff = diff * weights
    d = _row_norms(diff)
    order = np.lexsort((np.arange(len(d)), d))[:k]
    return order, d[order]


class _UnsafeQuery(Exception):
    """Internal: a query too far from a float32 scan block to be scanned safely (answered by brute force)."""


class _Index:
    """One (dims, weights) view: an optional kd-tree over rows ``[0, n_tree)`` and a scan block.

    The scan block ``cols`` holds rows ``[n_tree, n_tree + n_cols)`` of the
    weighted view centred on ``c``, times -2, column-major, with one extra row of
    squared norms, so that ``[q - c, 1] @ cols`` is ``|x - c|^2 - 2 (x - c).(q - c)``.
    A ``'scan'`` index keeps it in float32 (half the bytes to stream), a
    ``'tree'`` index's tail in float64 (it is short; the extra precision
    settles tree-versus-tail comparisons without re-scoring).
    """

    __slots__ = ("dims", "weights", "offset", "mode", "tree", "n_tree", "cols", "n_cols", "r2max", "r", "dtype",
                 "next_decision", "d", "recent", "n_recent", "qa", "qa_head", "qc", "stage", "stage_v", "b0", "b1",
                 "tie_coef", "dim_list", "skey", "sorder", "scols", "kdim", "kbuf", "r0", "eps", "r2lim", "q2safe")

    def __init__(self, dims, weights, first_rows, mode):
        dl = [int(v) for v in dims]
        # contiguous dims (the usual m_dims, s_dims) are read with a slice, not fancy indexing
        self.dims = slice(dl[0], dl[-1] + 1) if dl == list(range(dl[0], dl[0] + len(dl))) else np.array(dl)
        self.dim_list = dl
        self.weights = weights
        self.d = len(dl)
        v = self.view(first_rows)
        self.offset = v.mean(axis=0) if len(v) else np.zeros(self.d)
        self.mode = mode
        self.tree = None
        self.n_tree = 0
        self.dtype = np.float64 if mode == "tree" else np.float32
        self.cols = np.empty((self.d + 1, 64), dtype=self.dtype)
        self.n_cols = 0
        self.r2max = 0.0
        self.r = 0.0
        self.next_decision = 0
        self.recent = np.zeros((4, self.d))
        self.n_recent = 0
        self.qc = np.empty(self.d)  # q - c, float64 (scan_values' work buffer)
        self.stage = np.empty(self.d + 1)  # one row's [-2 (x - c), |x - c|^2] in float64 (push_one's buffer)
        self.stage_v = self.stage[: self.d]
        self.tie_coef = 8.0 * (self.d + 4) * _F64_EPS
        # squared norms |v - c|^2 that values within MAX_ABS (and c, their mean) cannot exceed, with slack
        self.r2lim = 4.01 * _MAX_SQ * self.d
        self.eps = _F64_EPS if self.dtype is np.float64 else _F32_EPS  # the coarsest precision the block holds
        # 'slab' mode: rows [0, n_tree) sorted by view coordinate kdim (keys skey, row indices sorder, scan
        # columns scols); r0 is the slab half-width that the next query tries first
        self.skey = self.sorder = self.scols = self.r0 = None
        self.kdim = 0
        self.kbuf = np.empty(2)
        self._set_precision()

    def drop_slab(self):
        self.skey = self.sorder = self.scols = self.r0 = None

    def _set_precision(self):
        """(Re)build what depends on the scan precision and on the largest squared norm: query vector, bound."""
        full = np.ones(self.d + 1, dtype=self.dtype)
        self.qa, self.qa_head = full, full[: self.d]
        # gemv rounding: gamma_{d+1} * sum |a_i b_i| <= (d + 1) u (2 |x| |q| + |x|^2), plus the conversions
        # of x, |x|^2 and q to the scan precision; a factor 4 of slack on top: bound = b1 |q - c| + b0
        c = 4.0 * (self.d + 4) * self.eps
        self.b1 = c * 2.0 * self.r
        self.b0 = c * self.r2max + (self.d + 4) * 1e-37
        # a float32 scan of a query farther than this from c could overflow (|x - c|^2 <= _F32_SAFE too)
        self.q2safe = _F32_SAFE if self.dtype is np.float32 else self.r2lim

    def view(self, rows):
        v = rows[:, self.dims]
        if self.weights is not None:
            v = v * self.weights
        return v

    def clear_scan(self, start, dtype=None, cap=64):
        """Empty the scan block; it will next receive row ``start``."""
        self.n_tree = start
        self.n_cols = 0
        self.r2max = self.r = 0.0
        if dtype is not None:
            self.dtype = dtype
        self.eps = _F64_EPS if self.dtype is np.float64 else _F32_EPS
        if self.cols.dtype != self.dtype or self.cols.shape[1] > 2 * max(cap, 64):
            self.cols = np.empty((self.d + 1, max(cap, 64)), dtype=self.dtype)
        self._set_precision()

    def _raise_r2max(self, m):
        if not m <= self.r2lim:
            raise ValueError("The 'weights' parameter of NNStore.knn times the stored values over dims %s must lie "
                             "within +-%g (a squared norm of at most %g). Got a row of squared norm %g instead."
                             % (self.dim_list, MAX_ABS, self.r2lim, m))
        self.r2max = m
        self.r = float(np.sqrt(m))
        if self.dtype is np.float32 and m > _F32_SAFE:
            self.dtype = np.float64
            cols = np.empty(self.cols.shape)
            cols[:, : self.n_cols] = self.cols[:, : self.n_cols]  # (the rest is unwritten memory)
            self.cols = cols
            # eps stays float32's: the converted columns keep their float32 rounding errors
            if self.scols is not None:
                self.scols = self.scols.astype(np.float64)
        self._set_precision()

    def columns(self, v):
        """Scan columns ``[-2 (v - c); |v - c|^2]`` of view rows ``v`` (raising the error bound first)."""
        vc = v - self.offset
        sq = np.einsum("ij,ij->i", vc, vc)
        m = float(sq.max()) if len(sq) else 0.0
        if m > self.r2max:
            self._raise_r2max(m)
        block = np.empty((self.d + 1, len(v)), dtype=self.dtype)
        block[: self.d] = -2.0 * vc.T
        block[self.d] = sq
        return block

    def push(self, rows):
        """Append view rows to the scan block (growing it geometrically)."""
        block = self.columns(self.view(rows))
        need = self.n_cols + block.shape[1]
        if need > self.cols.shape[1]:
            cap = max(need, 2 * self.cols.shape[1])
            new = np.empty((self.d + 1, cap), dtype=self.dtype)
            new[:, : self.n_cols] = self.cols[:, : self.n_cols]
            self.cols = new
        self.cols[:, self.n_cols:need] = block
        self.n_cols = need

    def push_one(self, row):
        """:meth:`push` for a single row (the online case), without the batch machinery."""
        v = self.stage_v
        if self.weights is None:
            np.subtract(row[self.dims], self.offset, out=v)
        else:
            np.multiply(row[self.dims], self.weights, out=v)
            np.subtract(v, self.offset, out=v)
        sq = float(v.dot(v))
        n = self.n_cols
        if sq > self.r2max or n == self.cols.shape[1]:
            self.push(row[None, :])
            return
        v *= -2.0
        self.stage[self.d] = sq
        self.cols[:, n] = self.stage
        self.n_cols = n + 1

    def scan_values(self, q, n=None):
        """``(values, bound, |q - c|^2)``: ``values[j] = |x_j - c|^2 - 2 (x_j - c).(q - c)`` in the
        scan precision (first ``n`` rows of the block) and a rigorous bound on any value's error."""
        qc = np.subtract(q, self.offset, out=self.qc)
        qn2 = float(qc.dot(qc))
        if not qn2 <= self.q2safe:
            if qn2 <= self.r2lim:
                raise _UnsafeQuery
            raise ValueError("The 'query' parameter of NNStore.knn, times the weights, must lie within +-%g over "
                             "dims %s (a squared distance of at most %g from the rows' mean). Got %r instead."
                             % (MAX_ABS, self.dim_list, self.r2lim, q))
        self.qa_head[...] = qc  # rounded to the scan precision
        vals = _MATMUL(self.qa, self.cols[:, : self.n_cols if n is None else n])
        return vals, self.b1 * math.sqrt(qn2) + self.b0, qn2

    def threshold(self, v, bound, qn2):
        """Scan values up to which a row may tie with one of scan value ``v`` *by the brute-force formula*.

        ``2 bound`` covers the scan's own error on both values; the second term
        the float64 rounding of the reference formula itself (relative
        ``(d + 3) u`` on a squared distance, with slack), which can make two
        distances that differ mathematically compare equal.
        """
        return v + 2.0 * bound + self.tie_coef * max(0.0, v + bound + qn2)

    def remember(self, q):
        self.recent[self.n_recent & 3] = q
        self.n_recent += 1

    def nbytes(self):
        total = self.cols.nbytes
        if self.scols is not None:
            total += self.scols.nbytes + self.skey.nbytes + self.sorder.nbytes
        if self.tree is not None:
            total += self.tree.data.nbytes + self.tree.indices.nbytes + _tree_node_bytes(self.tree)
        return total


class NNStore:
    """Rows of ``n_dims`` floats with exact k-nearest-neighbour queries over any dims subset.

    Parameters
    ----------
    n_dims : int
        Width of a row.
    tail_size : int, default=1024
        In ``'tree'`` and ``'slab'`` modes: rows appended since the tree was
        built (the slab sorted) that are scanned; more trigger a rebuild (a
        merge) at the next query of that index.
    max_indexes : int, default=16
        Indexes (one per distinct (dims, weights) queried) kept; the least
        recently used is dropped beyond that.
    leafsize : int, default=16
        cKDTree leaf size.
    strategy : {'auto', 'tree', 'scan', 'slab'}, default='auto'
        How indexes answer (see the module docstring). ``'auto'`` picks per
        index by timing them on probe queries; answers are the same either way.
    auto_min_rows : int, default=4096
        With ``'auto'``, indexes below this many rows always scan; the first
        timing happens at this size, then at every doubling.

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

    def __init__(self, n_dims, *, tail_size=1024, max_indexes=16, leafsize=16, strategy="auto",
                 auto_min_rows=4096):
        self.n_dims = check_int(n_dims, "n_dims", low=1, high=10**6, owner="NNStore")
        self.tail_size = check_int(tail_size, "tail_size", low=1, high=10**9, owner="NNStore")
        self.max_indexes = check_int(max_indexes, "max_indexes", low=1, high=10**4, owner="NNStore")
        self.leafsize = check_int(leafsize, "leafsize", low=1, high=10**6, owner="NNStore")
        self.strategy = check_choice(strategy, "strategy", STRATEGIES, owner="NNStore")
        self.auto_min_rows = check_int(auto_min_rows, "auto_min_rows", low=2, high=10**12, owner="NNStore")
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
        """Append one row (validated, every ``|value| <= MAX_ABS``); returns its index."""
        r = check_array(row, "row", shape=(self.n_dims,), owner="NNStore.append")
        check_bound(r, MAX_ABS, "row", "NNStore.append")
        return self.append_unchecked(r)

    def append_pair_unchecked(self, a, b, max_norm=MAX_ABS):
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

    def append_unchecked(self, row):
        """Append a row already known to be a float vector of length ``n_dims``, every ``|value| <= MAX_ABS``."""
        if self._n == len(self._data):
            self._grow(self._n + 1)
        self._data[self._n] = row
        self._n += 1
        return self._n - 1

    def extend(self, rows):
        """Append several rows (validated together; nothing is added if any is invalid)."""
        r = check_array(rows, "rows", shape=(None, self.n_dims), owner="NNStore.extend")
        check_bound(r, MAX_ABS, "rows", "NNStore.extend")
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
        """Bytes held: the row buffer plus every index (tree copies, node arrays, scan blocks)."""
        return self._data.nbytes + sum(ix.nbytes() for ix in self._indexes.values())

    def index_modes(self):
        """``{(dims, weights): 'tree', 'scan' or 'slab'}`` for the indexes currently kept (diagnostics)."""
        return {key: ix.mode for key, ix in self._indexes.items()}

    # ------------------------------------------------------------------ indexes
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

    def _index(self, key, dims, weights, q):
        ix = self._indexes.get(key)
        if ix is None:
            mode = self.strategy if self.strategy in ("tree", "slab") else "scan"
            ix = _Index(np.array(dims), weights, self._data[: self._n], mode)
            ix.next_decision = self.auto_min_rows
            self._indexes[key] = ix
            while len(self._indexes) > self.max_indexes:
                self._indexes.popitem(last=False)
        else:
            self._indexes.move_to_end(key)
        if self.strategy == "auto":
            if ix.n_tree + ix.n_cols != self._n:
                self._refresh(ix)
            if self._n >= ix.next_decision:  # a decision is due: it is timed on the next 4 queries
                ix.remember(q)
                if ix.n_recent >= 4:
                    try:
                        self._decide(ix)
                    except _UnsafeQuery:
                        pass  # a probe too far for a float32 scan: the index keeps its way until the next doubling
                    ix.n_recent = 0
        elif ix.n_tree + ix.n_cols != self._n:
            self._refresh(ix)
        return ix

    def _refresh(self, ix):
        n = self._n
        covered = ix.n_tree + ix.n_cols
        if ix.mode == "tree" and n - ix.n_tree > self.tail_size:
            self._build_tree(ix)
        elif ix.mode == "slab" and n - ix.n_tree > self.tail_size:
            self._merge_slab(ix)
        elif n - covered == 1:
            ix.push_one(self._data[covered])
        else:
            ix.push(self._data[covered:n])

    def _new_tree(self, ix):
        return cKDTree(np.array(ix.view(self._data[: self._n])), leafsize=self.leafsize, balanced_tree=False,
                       compact_nodes=False)

    def _build_tree(self, ix):
        ix.tree = self._new_tree(ix)
        ix.clear_scan(self._n, np.float64, self.tail_size + 1)

    def _build_slab(self, ix):
        """Sort every row into ``ix``'s slab block, by the view coordinate of largest spread (empty tail)."""
        n = self._n
        v = ix.view(self._data[:n])
        ix.kdim = int(np.argmax(v.std(axis=0))) if n > 1 else 0
        keys = np.ascontiguousarray(v[:, ix.kdim])
        order = np.argsort(keys, kind="stable")
        ix.scols = ix.columns(v[order])
        ix.skey, ix.sorder = keys[order], order.astype(np.int64)
        ix.n_tree, ix.n_cols = n, 0

    def _merge_slab(self, ix):
        """Move the tail's rows into the sorted slab block (a linear merge; a first build sorts everything)."""
        if ix.skey is None:
            self._build_slab(ix)
            return
        n0, n = ix.n_tree, self._n
        v = ix.view(self._data[n0:n])
        keys = np.ascontiguousarray(v[:, ix.kdim])
        order = np.argsort(keys, kind="stable")
        block = ix.columns(v[order])
        pos = ix.skey.searchsorted(keys[order], side="right")
        ix.skey = np.insert(ix.skey, pos, keys[order])
        ix.sorder = np.insert(ix.sorder, pos, order + n0)
        ix.scols = np.insert(ix.scols, pos, block, axis=1)
        ix.n_tree, ix.n_cols = n, 0

    def _slab_nearest(self, ix, q_raw, q, return_distance=True):
        """Exact 1-NN with a slab index: scan the sorted rows whose key is within ``r0`` of the query's, and the tail.

        Every row outside the slab is farther than ``r0`` on one coordinate, so
        farther than the best candidate once its distance is (provably, with
        the scan's error bound) below ``r0``; otherwise the whole block is
        scanned. ``r0`` follows the recent nearest distances (1.25x, decaying).
        """
        vt, bound, qn2 = ix.scan_values(q)  # the tail (it also sets the query vector qa)
        nt, qa = ix.n_tree, ix.qa
        r0 = ix.r0
        jt = int(vt.argmin()) if len(vt) else -1
        vtb = float(vt[jt]) if jt >= 0 else math.inf
        if r0 is None:
            lo, hi = 0, nt
        else:
            qk = float(q[ix.kdim])
            buf = ix.kbuf
            buf[0] = qk - r0
            buf[1] = qk + r0
            lo, hi = ix.skey.searchsorted(buf).tolist()
        while True:
            vs = _MATMUL(qa, ix.scols[:, lo:hi])
            js = int(vs.argmin()) if hi > lo else -1
            vsb = float(vs[js]) if js >= 0 else math.inf
            vbest = min(vsb, vtb)
            # an upper bound on the best candidate's squared distance
            upper = (vbest + qn2 + bound + 1e-9 * (abs(vbest) + qn2)) * (1.0 + 1e-9) + 1e-300
            if lo == 0 and hi == nt:
                break
            # rows outside the slab: |key - q_k| > r0, less the rounding of the keys and of q_k -+ r0
            r_safe = r0 - 8.0 * _F64_EPS * (abs(qk) + r0)
            if r_safe > 0.0 and upper < r_safe * r_safe:
                break
            lo, hi = 0, nt  # the slab was too narrow for this query: scan the whole block
        d_best = math.sqrt(max(upper, 0.0))
        ix.r0 = 2.0 * d_best if r0 is None else max(0.98 * r0, 1.25 * d_best)
        thr = ix.threshold(vbest, bound, qn2)
        if vsb <= vtb:  # the runner-up: the slab's second or the tail's first
            vs[js] = math.inf
            second = min(float(vs[vs.argmin()]) if hi - lo > 1 else math.inf, vtb)
            vs[js] = vsb
        else:
            vt[jt] = math.inf
            second = min(float(vt[vt.argmin()]) if len(vt) > 1 else math.inf, vsb)
            vt[jt] = vtb
        if second > thr:
            best = int(ix.sorder[lo + js]) if vsb <= vtb else nt + jt
            return (best, float(self._distances(ix, [best], q_raw)[0])) if return_distance else best
        idx = np.concatenate([ix.sorder[lo + np.flatnonzero(vs <= thr)], nt + np.flatnonzero(vt <= thr)])
        best, dist = self._rescore_min(ix, idx, q_raw)
        return (best, dist) if return_distance else best

    def _decide(self, ix):
        """Time tree, scan (and slab, in few dims) on recent queries; keep the fastest (answers are equal)."""
        n = self._n
        ix.next_decision = 2 * n
        tree = self._new_tree(ix)
        scan = _Index(ix.dim_list, ix.weights, self._data[:0], "scan")
        scan.offset = ix.offset
        scan.push(self._data[:n])
        tail = _Index(ix.dim_list, ix.weights, self._data[:0], "tree")
        tail.offset = ix.offset
        tail.push(self._data[: max(1, min(n, self.tail_size // 2))])  # a tree also scans a half-full tail on average
        # probes: the index's last 4 queries (decisions wait for them). Midpoints of stored rows were tried
        # and misled: off the data's manifold a kd-tree can be 30x slower than on it.
        probes = ix.recent
        rounds = {"tree": [], "scan": []}
        slab = None
        if ix.d <= _SLAB_MAX_DIMS:
            slab = _Index(ix.dim_list, ix.weights, self._data[:0], "slab")
            slab.offset = ix.offset
            self._build_slab(slab)
            raw = probes if ix.weights is None else probes / ix.weights  # only rescoring reads them
            rounds["slab"] = []

            def run_slab():
                for q, qr in zip(probes, raw):
                    self._slab_nearest(slab, qr, q, return_distance=False)
                    tail.scan_values(q)[0].argmin()

        def run_tree():
            for q in probes:
                tree.query(q, k=2)
                tail.scan_values(q)[0].argmin()

        def run_scan():
            for q in probes:
                vals = scan.scan_values(q)[0]
                vals.argmin()
                vals.min()

        runs = [("tree", run_tree), ("scan", run_scan)] + ([("slab", run_slab)] if slab is not None else [])
        for _ in range(2):  # warm all (a fresh tree is cold in cache, the scan block was just written)
            for _, fn in runs:
                fn()
        for r in range(7):
            for name, fn in runs[:: 1 if r % 2 else -1]:
                t0 = time.perf_counter()
                fn()
                rounds[name].append(time.perf_counter() - t0)
        med = {name: float(np.median(t)) for name, t in rounds.items()}
        choice = min(med, key=med.get)
        ix.drop_slab()
        if choice == "tree":
            ix.mode = "tree"
            ix.tree = tree
            ix.clear_scan(n, np.float64, self.tail_size + 1)
        elif choice == "slab":
            ix.mode = "slab"
            ix.tree = None
            ix.skey, ix.sorder, ix.scols, ix.kdim, ix.r0 = slab.skey, slab.sorder, slab.scols, slab.kdim, slab.r0
            ix.n_tree, ix.n_cols, ix.r2max, ix.r, ix.dtype, ix.eps = n, 0, slab.r2max, slab.r, slab.dtype, slab.eps
            ix.cols = np.empty((ix.d + 1, max(64, self.tail_size + 1)), dtype=ix.dtype)
            ix._set_precision()
        else:
            ix.mode = "scan"
            ix.tree = None
            ix.n_tree = 0
            ix.cols, ix.n_cols, ix.r2max, ix.r, ix.dtype = scan.cols, scan.n_cols, scan.r2max, scan.r, scan.dtype
            ix.eps = scan.eps
            ix._set_precision()

    def index(self, dims, weights=None):
        """A handle for repeated queries over ``dims`` (validated once), see :meth:`nearest`."""
        dims = self._check_dims(dims, "NNStore.index")
        w = self._check_weights(weights, len(dims), "NNStore.index")
        return (self._key(dims, w), dims, w)

    @staticmethod
    def _key(dims, w):
        return (dims, None if w is None else tuple(w.tolist()))

    @staticmethod
    def _check_weights(weights, n, owner):
        if weights is None:
            return None
        w = check_array(weights, "weights", shape=(n,), owner=owner)
        if np.any(w <= 0):
            raise ValueError("The 'weights' parameter of %s must be positive. Got %r instead." % (owner, w))
        return w

    # ------------------------------------------------------------------ queries
    def nearest(self, handle, q_raw, return_distance=True):
        """Fast exact 1-NN of one (already validated) query: ``(index, distance)``.

        ``handle`` comes from :meth:`index`; ``q_raw`` is a float array of
        ``len(dims)`` values. The index is exact; the distance is the
        brute-force formula's value for that row. With
        ``return_distance=False`` only the index is returned.
        """
        key, dims, w = handle
        if self._n == 0:
            raise ValueError("NNStore.nearest: the store is empty.")
        q = q_raw * w if w is not None else q_raw
        try:
            ix = self._indexes.get(key)
            if ix is None or (self._n >= ix.next_decision and self.strategy == "auto"):
                ix = self._index(key, dims, w, q)  # a new index, or a tree/scan/slab decision due
            else:  # what _index does otherwise, inline (the per-query path)
                self._indexes.move_to_end(key)
                missing = self._n - ix.n_tree - ix.n_cols
                if missing == 1 and ix.mode == "scan":  # the online case: one row added since the last query
                    ix.push_one(self._data[self._n - 1])
                elif missing:
                    self._refresh(ix)
            if ix.n_tree == 0 and ix.n_cols > 1:  # the scan alone: the lean common path
                vals, bound, qn2 = ix.scan_values(q)
                j = vals.argmin()
                vj = float(vals[j])
                vals[j] = np.inf
                thr = ix.threshold(vj, bound, qn2)
                if vals[vals.argmin()] > thr:  # the runner-up (argmin is faster than min)
                    best = ix.n_tree + int(j)
                    return (best, float(self._distances(ix, [best], q_raw)[0])) if return_distance else best
                vals[j] = vj
                best, dist = self._rescore_min(ix, np.flatnonzero(vals <= thr) + ix.n_tree, q_raw)
                return (best, dist) if return_distance else best
            if ix.scols is not None:
                return self._slab_nearest(ix, q_raw, q, return_distance)
            best = -1
            if ix.tree is not None:
                if ix.n_tree >= 2:
                    d, i = ix.tree.query(q, k=2)
                    if d[1] <= d[0] * (1 + _REL_TOL) + 1e-12:
                        return self._exact_one(ix, q_raw, q, return_distance)
                    best, bd = int(i[0]), float(d[0])
                else:
                    bd, best = ix.tree.query(q, k=1)
                    best, bd = int(best), float(bd)
            if ix.n_cols:
                vals, bound, qn2 = ix.scan_values(q)
                j = int(vals.argmin())
                vj = float(vals[j])
                thr = ix.threshold(vj, bound, qn2)
                unique = True
                if ix.n_cols > 1:
                    vals[j] = np.inf
                    unique = _MIN(vals) > thr
                    vals[j] = vj
                if best < 0:  # a single row, no tree
                    best = ix.n_tree
                else:
                    # the scanned rows' squared distances are vals + |q - c|^2, each within `bound`
                    dj2, bd2 = vj + qn2, bd * bd
                    slack = bound + 1e-9 * (bd2 + abs(dj2)) + 1e-300
                    if not bd2 < dj2 - slack:  # unless the tree's row is strictly nearer than every scanned one
                        if not (unique and bd2 > dj2 + slack):
                            idx = np.append(np.flatnonzero(vals <= thr) + ix.n_tree, best)
                            best, dist = self._rescore_min(ix, idx, q_raw)
                            return (best, dist) if return_distance else best
                        best = ix.n_tree + j
            return (best, float(self._distances(ix, [best], q_raw)[0])) if return_distance else best
        except _UnsafeQuery:  # too far from a float32 scan block: the brute-force formula answers
            i, d = self._brute(self._indexes[key], q_raw, 1)
            return (int(i[0]), float(d[0])) if return_distance else int(i[0])

    def _distances(self, ix, idx, q_raw):
        """The brute-force formula's distances ``|(x - q) w|`` of rows ``idx`` over ``ix``'s dims."""
        diff = self._data[idx][:, ix.dims] - q_raw
        if ix.weights is not None:
            diff = diff * ix.weights
        return _row_norms(diff)

    def _rescore_min(self, ix, idx, q_raw):
        dist = self._distances(ix, idx, q_raw)
        o = np.lexsort((idx, dist))[0]
        return int(idx[o]), float(dist[o])

    def _exact_one(self, ix, q_raw, q, return_distance=True):
        i, d = self._query_one(ix, q_raw, q, 1)
        return (int(i[0]), float(d[0])) if return_distance else int(i[0])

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
        w = self._check_weights(weights, len(dims), "NNStore.knn")
        check_bound(q2, MAX_ABS, "query", "NNStore.knn")
        if w is not None:
            check_bound(q2 * w, MAX_ABS, "query", "NNStore.knn", " (times the weights)")
        if self._n == 0:
            raise ValueError("NNStore.knn: the store is empty.")
        if k > self._n:
            raise ValueError("The 'k' parameter of NNStore.knn must be <= the number of rows (%d). Got %d instead."
                             % (self._n, k))
        qs = q2 * w if w is not None else q2
        ix = self._index(self._key(dims, w), dims, w, qs[0])
        out_i = np.empty((len(qs), k), dtype=np.int64)
        out_d = np.empty((len(qs), k))
        for r in range(len(qs)):
            try:
                out_i[r], out_d[r] = self._query_one(ix, q2[r], qs[r], k)
            except _UnsafeQuery:
                out_i[r], out_d[r] = self._brute(ix, q2[r], k)
        if single:
            return out_i[0], out_d[0]
        return out_i, out_d

    def _brute(self, ix, q_raw, k):
        """Exact k-NN by the brute-force formula over every row (queries too far for a float32 scan)."""
        idx = np.arange(self._n)
        dist = self._distances(ix, idx, q_raw)
        order = np.lexsort((idx, dist))[:k]
        return idx[order], dist[order]

    def _query_one(self, ix, q_raw, q, k):
        """Exact k-NN of one query: tree and scan candidates (ties included), re-scored exactly."""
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
        if ix.n_cols or ix.scols is not None:
            vals, bound, qn2 = ix.scan_values(q)  # the tail (it also sets the query vector qa)
            rows = np.arange(ix.n_tree, ix.n_tree + ix.n_cols)
            if ix.scols is not None:  # a slab index: its sorted block and its tail, as one scan
                vals = np.concatenate([_MATMUL(ix.qa, ix.scols), vals])
                rows = np.concatenate([ix.sorder, rows])
            if len(vals) > k:
                kth = float(vals[vals.argmin()] if k == 1 else np.partition(vals, k - 1)[k - 1])
                rows = rows[np.flatnonzero(vals <= ix.threshold(kth, bound, qn2))]
            cand.append(rows)
        idx = np.concatenate(cand) if len(cand) > 1 else cand[0]
        dist = self._distances(ix, idx, q_raw)  # exact re-scoring with the brute-force formula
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
        """Replace the rows by ``state['rows']`` (validated first: on error the store is unchanged)."""
        rows = check_array(state["rows"], "rows", owner="NNStore.set_state").reshape(-1, self.n_dims)
        check_bound(rows, MAX_ABS, "rows", "NNStore.set_state")
        self.clear()
        if len(rows):
            self.extend(rows)


def _tree_node_bytes(tree):
    # cKDTree does not expose its node buffer size; nodes ~ 2 n / leafsize, ~100 bytes each.
    return int(2 * tree.n / max(1, tree.leafsize) * 100)
