"""``ContextNearestNeighbor``: explauto's nearest-neighbour model for any query, exact and fast.

Registered in explauto as ``'context_nn'``::

    from explauto import SensorimotorModel
    sm = SensorimotorModel.from_configuration(env.conf, 'context_nn', 'default')

It answers the same queries as explauto's ``nearest_neighbor`` (forward
``m -> s``, inverse ``s -> m``, the ``mdmsds`` context query ``dm <- (m, s, ds)``)
and *any* other split of the sensorimotor dims into inputs and outputs, all
through :class:`~.nn_store.NNStore` (no kd-tree rebuilt per query).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from explauto.exceptions import ExplautoBootstrapError
from explauto.sensorimotor_model.sensorimotor_model import SensorimotorModel
from explauto.utils.config import Configuration

from explauto_bimanual._io import (
    FileFormatError,
    conf_from_meta,
    expect_array,
    expect_meta,
    file_contents,
    load_npz,
    save_npz,
)
from explauto_bimanual._validation import (
    RandomStateLike,
    check_array,
    check_bound,
    check_choice,
    check_int,
    check_random_state,
    check_real,
    check_rng_state,
    rng_state,
    set_rng_state,
)

from .nn_store import MAX_ABS, Handle, NNStore

__all__ = ["CONFIGURATIONS", "ContextNearestNeighbor"]

_FORMAT = "explauto-bimanual/context-nn"
_VERSION = 1


class ContextNearestNeighbor(SensorimotorModel):
    """Nearest-neighbour sensorimotor model answering forward, inverse and context queries.

    Every ``update(m, s)`` stores the tuple ``(m, s)``. A query names input
    dims and output dims (indices into the sensorimotor space, motor dims
    first as in explauto's configuration) and returns the output values of the
    stored tuple nearest to the input (the mean of the ``k`` nearest for
    ``k > 1``).

    Parameters
    ----------
    conf : explauto Configuration
        Bounds of the motor and sensory spaces (``env.conf``).
    sigma_explo_ratio : float, default=0.1
        In ``mode == 'explore'`` motor outputs get Gaussian noise of standard
        deviation ``sigma_explo_ratio * (m_maxs - m_mins)`` and are clipped to
        the bounds (explauto's behaviour). ``mode = 'exploit'`` adds none.
    normalize : bool, default=False
        Scale every dimension by ``1 / (max - min)`` before computing distances
        (explauto uses raw distances).
    k : int, default=1
        Neighbours averaged per query.
    update_threshold : float or None, default=None
        When set, :meth:`update` stores a tuple only if the forward prediction
        error ``|f(m) - s|`` (normalised like the distances) exceeds it.
    random_state : None, int or numpy.random.Generator
        Source of the exploration noise and of bootstrap random outputs.
    tail_size : int, default=512
        Recorded in :meth:`get_params` and in saved files, which carry it;
        it has no effect (the store keeps no tail of unindexed rows).
    bootstrap_random : bool, default=True
        explauto's rule: until two distinct sensory vectors were stored, motor
        outputs are uniform random.

    Every value ``x_i`` of ``m``, ``s`` and of a query (on dim ``i``, range
    ``r_i = max_i - min_i``) must satisfy ``|x_i| <= 1e150 * min(1, r_i)``: in
    raw and in normalised units within the store's bound
    :data:`~.nn_store.MAX_ABS`, so that no distance can overflow. Values
    beyond it are refused with a ``ValueError`` before anything is stored.

    Attributes
    ----------
    mode : {'explore', 'exploit'}
    t : int
        Number of stored tuples.
    bootstrapped_s : bool
        True once two distinct sensory vectors were stored; before that,
        queries with motor outputs return random motor values (explauto's rule).

    Examples
    --------
    >>> from explauto.utils.config import make_configuration
    >>> conf = make_configuration([-1, -1], [1, 1], [-2, -2], [2, 2])
    >>> sm = ContextNearestNeighbor(conf, sigma_explo_ratio=0.0, random_state=0)
    >>> sm.update([0.5, 0.0], [1.0, 0.0]); sm.update([0.0, 0.5], [0.0, 1.0])
    True
    True
    >>> sm.forward_prediction([0.4, 0.1]).tolist()
    [1.0, 0.0]
    >>> sm.infer([0, 3], [1], [0.0, 0.9]).tolist()    # m1 given (m0, s1): a context query
    [0.5]
    """

    def __init__(self, conf: Configuration, sigma_explo_ratio: float = 0.1, normalize: bool = False, k: int = 1,
                 update_threshold: float | None = None, random_state: RandomStateLike = None, tail_size: int = 512,
                 bootstrap_random: bool = True) -> None:
        SensorimotorModel.__init__(self, conf)
        owner = "ContextNearestNeighbor"
        self._sigma_explo_ratio = check_real(sigma_explo_ratio, "sigma_explo_ratio", low=0.0, owner=owner)
        self._normalize = bool(normalize)
        self.k = check_int(k, "k", low=1, high=10**6, owner=owner)
        self.update_threshold = None if update_threshold is None else check_real(
            update_threshold, "update_threshold", low=0.0, owner=owner)
        self.random_state = random_state
        self._rng = check_random_state(random_state, owner=owner)
        self.tail_size = check_int(tail_size, "tail_size", low=1, high=10**9, owner=owner)
        self.bootstrap_random = bool(bootstrap_random)
        self.mode = "explore"
        ranges = np.asarray(conf.ranges, dtype=float)
        if np.any(~np.isfinite(ranges)) or np.any(ranges <= 0):
            raise ValueError("The 'conf' parameter of %s must have finite bounds with mins < maxs. Got ranges %r."
                             % (owner, ranges))
        self._ranges = ranges
        # per-dim bound on |values|: within MAX_ABS raw and normalised (the weights 1 / range); a vector of
        # norm <= _fast_norm is within it everywhere (the fast paths' one-dot test)
        self._max_abs = MAX_ABS * np.minimum(1.0, ranges)
        self._fast_norm = float(np.min(self._max_abs))
        self._mins = np.asarray(conf.mins, dtype=float)
        self._maxs = np.asarray(conf.maxs, dtype=float)
        self._m_dims = set(conf.m_dims)
        self._m_shape, self._s_shape = (conf.m_ndims,), (conf.s_ndims,)
        self._store = NNStore(conf.ndims)
        self._plans: dict[tuple[tuple[int, ...], tuple[int, ...]], _Plan] = {}  # (in dims, out dims) -> plan
        self._fwd_plan: _Plan | None = None  # forward_prediction's plan
        self._inv_plan: _Plan | None = None  # inverse_prediction's plan
        # in dims -> (store index handle, per-dim bound) of nearest_index
        self._handles: dict[tuple[int, ...], tuple[Handle, np.ndarray]] = {}
        self.t = 0
        self.bootstrapped_s = False
        self._first_s: np.ndarray | None = None

    # ------------------------------------------------------------------ parameters
    @property
    def mode(self) -> str:
        """'explore' (inverse answers get exploration noise) or 'exploit' (exact answers); set by explauto's Agent."""
        return self._mode

    @mode.setter
    def mode(self, value: str) -> None:
        self._mode = check_choice(value, "mode", ("explore", "exploit"), owner="ContextNearestNeighbor")

    @property
    def sigma_explo_ratio(self) -> float:
        """Exploration noise of motor outputs in 'explore' mode, as a fraction of each motor range."""
        return self._sigma_explo_ratio

    @sigma_explo_ratio.setter
    def sigma_explo_ratio(self, value: float) -> None:
        self._sigma_explo_ratio = check_real(value, "sigma_explo_ratio", low=0.0, owner="ContextNearestNeighbor")
        self._forget_plans()  # plans hold the noise scale

    @property
    def normalize(self) -> bool:
        """Distances scaled by ``1 / (max - min)`` per dimension."""
        return self._normalize

    @normalize.setter
    def normalize(self, value: bool) -> None:
        self._normalize = bool(value)
        self._forget_plans()  # plans hold the distance weights

    def _forget_plans(self) -> None:
        self._plans = {}
        self._handles = {}
        self._fwd_plan = self._inv_plan = None

    # ------------------------------------------------------------------ helpers
    @property
    def store(self) -> NNStore:
        """The underlying :class:`~.nn_store.NNStore` (rows = concatenated (m, s))."""
        return self._store

    @property
    def rng(self) -> np.random.Generator:
        return self._rng

    def size(self) -> int:
        """Number of stored tuples."""
        return self.t

    def _check_dim_list(self, d: Sequence[int], name: str, owner: str) -> list[int]:
        nd = self.conf.ndims
        try:
            vals = [int(v) for v in d]
            ok = all(float(v) == int(v) for v in d)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise TypeError("The %r parameter of %s must be a sequence of ints. Got %r instead." % (name, owner, d))
        if not vals:
            raise ValueError("The %r parameter of %s must not be empty." % (name, owner))
        if len(set(vals)) != len(vals) or min(vals) < 0 or max(vals) >= nd:
            raise ValueError("The %r parameter of %s must be distinct dims in [0, %d). Got %r instead."
                             % (name, owner, nd, list(d)))
        return vals

    def _check_dims(self, in_dims: Sequence[int], out_dims: Sequence[int], owner: str) -> tuple[list[int], list[int]]:
        a = self._check_dim_list(in_dims, "in_dims", owner)
        b = self._check_dim_list(out_dims, "out_dims", owner)
        if set(a) & set(b):
            raise ValueError("The 'in_dims' and 'out_dims' parameters of %s must not overlap. Got %r and %r instead."
                             % (owner, list(in_dims), list(out_dims)))
        return a, b

    def _weights(self, dims: Sequence[int]) -> np.ndarray | None:
        return 1.0 / self._ranges[dims] if self.normalize else None

    # ------------------------------------------------------------------ queries
    def infer(self, in_dims: Sequence[int], out_dims: Sequence[int], x: npt.ArrayLike) -> np.ndarray:
        """Values on ``out_dims`` of the stored tuple nearest to ``x`` on ``in_dims``.

        Raises ``ExplautoBootstrapError`` before the first tuple. Motor outputs
        are random until two distinct sensory values were seen, and get
        exploration noise in ``'explore'`` mode.
        """
        return self._infer_plan(self._plan(in_dims, out_dims, "ContextNearestNeighbor.infer"), x)

    def forward_prediction(self, m: npt.ArrayLike) -> np.ndarray:
        """Expected sensory effect of ``m``: ``infer(conf.m_dims, conf.s_dims, m)`` (explauto's shortcut)."""
        if type(self).infer is not ContextNearestNeighbor.infer:  # a subclass's infer keeps the last word
            return self.infer(self.conf.m_dims, self.conf.s_dims, m)
        plan = self._fwd_plan
        if plan is None:
            plan = self._fwd_plan = self._plan(self.conf.m_dims, self.conf.s_dims, "ContextNearestNeighbor.infer")
        return self._infer_plan(plan, m)

    def inverse_prediction(self, s_g: npt.ArrayLike) -> np.ndarray:
        """A motor command for the sensory goal ``s_g``: ``infer(conf.s_dims, conf.m_dims, s_g)``."""
        if type(self).infer is not ContextNearestNeighbor.infer:
            return self.infer(self.conf.s_dims, self.conf.m_dims, s_g)
        plan = self._inv_plan
        if plan is None:
            plan = self._inv_plan = self._plan(self.conf.s_dims, self.conf.m_dims, "ContextNearestNeighbor.infer")
        return self._infer_plan(plan, s_g)

    def _infer_plan(self, plan: _Plan, x: npt.ArrayLike) -> np.ndarray:
        xv = _fast_vector(x, plan.n_in, "x", "ContextNearestNeighbor.infer", plan.max_abs, self._fast_norm)
        if self.t == 0:
            raise ExplautoBootstrapError("ContextNearestNeighbor has no tuple yet")
        if self.k == 1:
            out = self._store._data[self._store.nearest(plan.handle, xv, return_distance=False), plan.out_index]
            if plan.out_is_slice:  # a copy, never a view of the store (the noise is added in place, callers own it)
                out = out.copy()
            return self._finish(plan, out[None, :])[0]
        return self._infer(list(plan.in_dims), list(plan.out_dims), xv[None, :])[0]

    def _plan(self, in_dims: Sequence[int], out_dims: Sequence[int], owner: str) -> _Plan:
        """The validated description of a query shape, remembered by the dims' values."""
        try:
            key = (tuple(in_dims), tuple(out_dims))
            plan = self._plans.get(key)
        except TypeError:  # (not sequences, or unhashable items: _check_dims names the problem)
            plan, key = None, None
        if plan is None:
            a, b = self._check_dims(in_dims, out_dims, owner)
            plan = _Plan(self, a, b)
            if key is not None:
                if len(self._plans) >= 256:
                    self._plans.clear()
                self._plans[key] = plan
        return plan

    def _finish(self, plan: _Plan, out: np.ndarray) -> np.ndarray:
        """Bootstrap randomisation and exploration noise of motor outputs (in place)."""
        if not plan.any_motor:
            return out
        motor_out = plan.motor_out
        lo, hi = plan.lo, plan.hi
        if not self.bootstrapped_s and self.bootstrap_random:
            # explauto: while only one sensory value was seen, motor outputs are random
            rnd = lo + (hi - lo) * self._rng.random(out.shape)
            out[:, motor_out] = rnd[:, motor_out]
        elif self.mode == "explore" and self.sigma_explo_ratio > 0:
            sigma = plan.sigma
            noise = self._rng.normal(0.0, 1.0, (len(out), len(sigma))) * sigma
            out[:, motor_out] = np.clip(out[:, motor_out] + noise, lo[motor_out], hi[motor_out])
        return out

    def infer_batch(self, in_dims: Sequence[int], out_dims: Sequence[int], X: npt.ArrayLike) -> np.ndarray:
        """:meth:`infer` for the rows of ``X`` (n_queries, len(in_dims)) -> (n_queries, len(out_dims))."""
        in_dims, out_dims = self._check_dims(in_dims, out_dims, "ContextNearestNeighbor.infer_batch")
        Xv = check_array(X, "X", shape=(None, len(in_dims)), owner="ContextNearestNeighbor.infer_batch")
        check_bound(Xv, self._max_abs[in_dims], "X", "ContextNearestNeighbor.infer_batch")
        return self._infer(in_dims, out_dims, Xv)

    def _infer(self, in_dims: Sequence[int], out_dims: Sequence[int], X: np.ndarray) -> np.ndarray:
        if self.t == 0:
            raise ExplautoBootstrapError("ContextNearestNeighbor has no tuple yet")
        plan = self._plan(in_dims, out_dims, "ContextNearestNeighbor._infer")
        k = min(self.k, self.t)
        idx, _ = self._store.knn(X, in_dims, k=k, weights=self._weights(in_dims))
        out = self._store._data[idx][:, :, out_dims].mean(axis=1)
        return self._finish(plan, out)

    def nearest_lookup(self, in_dims: Sequence[int]) -> tuple[np.ndarray, float] | None:
        """``(rows, bound)`` when :meth:`infer` from ``in_dims`` answers exactly the outputs of the stored row nearest
        to the query (the least Euclidean distance over ``in_dims``, the lowest index among equal distances) for
        every finite query within ``bound`` in each dim: one neighbour, raw distances, no exploration noise or
        random bootstrap outputs, at least one tuple; None otherwise.

        ``rows`` is a read-only view of the stored rows, valid until the next update. It serves lookups outside the
        model (the grasp reflex's compiled rule, :mod:`explauto_bimanual._kernels`).
        """
        if type(self) is not ContextNearestNeighbor or self.k != 1 or self._normalize or self.t == 0:
            return None  # (a subclass may infer otherwise)
        if (self.bootstrap_random and not self.bootstrapped_s) or (self.mode == "explore"
                                                                    and self._sigma_explo_ratio > 0):
            return None
        dims = self._check_dim_list(in_dims, "in_dims", "ContextNearestNeighbor.nearest_lookup")
        return self._store.data, float(np.min(self._max_abs[dims]))

    def certainty(self, in_dims: Sequence[int], x: npt.ArrayLike, normalized: bool = True) -> np.ndarray:
        """Distance from ``x`` (on ``in_dims``) to the nearest stored input: small = certain.

        ``normalized=True`` scales every dim by ``1 / (max - min)`` (the paper's
        "normalized distance to the nearest point"); ``False`` gives the raw
        Euclidean distance (the original code's). Accepts one query or a batch.
        """
        owner = "ContextNearestNeighbor.certainty"
        in_dims = self._check_dim_list(in_dims, "in_dims", owner)
        xv = check_array(x, "x", owner=owner)
        if xv.shape[-1:] != (len(in_dims),) or xv.ndim > 2:
            raise ValueError("The 'x' parameter of %s must have %d values per query. Got shape %s instead."
                             % (owner, len(in_dims), xv.shape))
        check_bound(xv, self._max_abs[in_dims], "x", owner)
        if self.t == 0:
            raise ExplautoBootstrapError("ContextNearestNeighbor has no tuple yet")
        w = 1.0 / self._ranges[in_dims] if normalized else None
        _, d = self._store.knn(xv, in_dims, k=1, weights=w)
        return d[..., 0]

    def nearest(self, in_dims: Sequence[int], x: npt.ArrayLike, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Indices and (model-metric) distances of the ``k`` stored tuples nearest to ``x`` on ``in_dims``."""
        owner = "ContextNearestNeighbor.nearest"
        in_dims = self._check_dim_list(in_dims, "in_dims", owner)
        xv = check_array(x, "x", owner=owner)
        if xv.shape[-1:] == (len(in_dims),):  # (other shapes: the store's error)
            check_bound(xv, self._max_abs[in_dims], "x", owner)
        if self.t == 0:
            raise ExplautoBootstrapError("ContextNearestNeighbor has no tuple yet")
        return self._store.knn(xv, in_dims, k=k, weights=self._weights(in_dims))

    def nearest_index(self, in_dims: Sequence[int], x: npt.ArrayLike) -> int:
        """Index of the stored tuple nearest to the single query ``x`` on ``in_dims`` (the model's metric).

        The same answer as ``nearest(in_dims, x)[0][0]`` (exact, ties by the
        lowest index), through a cached index handle: for queries repeated
        many times, e.g. a prediction error per observation.
        """
        owner = "ContextNearestNeighbor.nearest_index"
        key: tuple[int, ...] | None
        try:
            key = tuple(in_dims)
            entry = self._handles.get(key)
        except TypeError:  # (not a sequence, or unhashable items: _check_dim_list names the problem)
            key, entry = None, None
        if entry is None:
            dims = self._check_dim_list(in_dims, "in_dims", owner)
            entry = (self._store.index(dims, self._weights(dims)), self._max_abs[dims])
            if key is not None:
                if len(self._handles) >= 64:
                    self._handles.clear()
                self._handles[key] = entry
        handle, max_abs = entry
        xv = _fast_vector(x, len(handle[1]), "x", owner, max_abs, self._fast_norm)
        if self.t == 0:
            raise ExplautoBootstrapError("ContextNearestNeighbor has no tuple yet")
        return self._store.nearest(handle, xv, return_distance=False)

    def tuples(self) -> tuple[np.ndarray, np.ndarray]:
        """All stored tuples as ``(m, s)`` arrays (copies)."""
        data = self._store.data
        return data[:, self.conf.m_dims].copy(), data[:, self.conf.s_dims].copy()

    # ------------------------------------------------------------------ learning
    def prediction_error(self, m: npt.ArrayLike, s: npt.ArrayLike) -> float:
        """|forward(m) - s| (normalised like the distances); inf while empty."""
        mv = check_array(m, "m", shape=(self.conf.m_ndims,), owner="ContextNearestNeighbor.prediction_error")
        sv = check_array(s, "s", shape=(self.conf.s_ndims,), owner="ContextNearestNeighbor.prediction_error")
        check_bound(mv, self._max_abs[self.conf.m_dims], "m", "ContextNearestNeighbor.prediction_error")
        check_bound(sv, self._max_abs[self.conf.s_dims], "s", "ContextNearestNeighbor.prediction_error")
        if self.t == 0:
            return np.inf
        # inline rather than `exploiting`: this runs inside every thresholded update
        mode, self.mode = self.mode, "exploit"
        try:
            pred = self._infer(self.conf.m_dims, self.conf.s_dims, mv[None, :])[0]
        finally:
            self.mode = mode
        err = pred - sv
        if self.normalize:
            err = err / self._ranges[self.conf.s_dims]
        return float(np.sqrt(err @ err))

    def update(self, m: npt.ArrayLike, s: npt.ArrayLike, threshold: float | None = None) -> bool:
        """Store ``(m, s)``; with a threshold only if the prediction error exceeds it.

        Returns True when the tuple was stored.

        One fast path (every learning step goes through here): float64 vectors
        of the right lengths, no threshold, are written straight into the store
        when the row's norm vouches for every value's bound; anything else takes
        the plain path, which validates each vector and names the problem.
        Both store the same row.
        """
        owner = "ContextNearestNeighbor.update"
        if (threshold is None and self.update_threshold is None and type(m) is np.ndarray
                and type(s) is np.ndarray and m.dtype == _F8 and s.dtype == _F8
                and m.shape == self._m_shape and s.shape == self._s_shape):
            row = self._store.append_pair_unchecked(m, s, self._fast_norm)
            if row is not None:
                self.t += 1
                if not self.bootstrapped_s:
                    self._note_s(row[self._m_shape[0]:])
                return True
        mv = check_bound(check_array(m, "m", shape=self._m_shape, owner=owner), self._max_abs[self.conf.m_dims],
                         "m", owner)
        sv = check_bound(check_array(s, "s", shape=self._s_shape, owner=owner), self._max_abs[self.conf.s_dims],
                         "s", owner)
        th = self.update_threshold if threshold is None else check_real(threshold, "threshold", low=0.0, owner=owner)
        if th is not None and self.t > 0 and self.prediction_error(mv, sv) <= th:
            return False
        self._store.append_unchecked(np.concatenate([mv, sv]))
        self.t += 1
        if not self.bootstrapped_s:
            self._note_s(sv)
        return True

    def _note_s(self, sv: np.ndarray) -> None:
        """explauto's bootstrap rule: remember the first sensory vector, note the first different one."""
        if self._first_s is None:
            self._first_s = sv.copy()
        elif not np.array_equal(sv, self._first_s):
            self.bootstrapped_s = True

    def update_batch(self, m_list: npt.ArrayLike, s_list: npt.ArrayLike) -> None:
        """Store many tuples at once (no threshold)."""
        owner = "ContextNearestNeighbor.update_batch"
        M = check_array(m_list, "m_list", shape=(None, self.conf.m_ndims), owner=owner)
        S = check_array(s_list, "s_list", shape=(len(M), self.conf.s_ndims), owner=owner)
        check_bound(M, self._max_abs[self.conf.m_dims], "m_list", owner)
        check_bound(S, self._max_abs[self.conf.s_dims], "s_list", owner)
        if not len(M):
            return
        self._store.extend(np.hstack([M, S]))
        self.t += len(M)
        if not self.bootstrapped_s:
            first = S[0] if self._first_s is None else self._first_s
            self._first_s = first.copy()
            if np.any(np.any(S != first, axis=1)):
                self.bootstrapped_s = True

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict[str, Any]:
        return dict(sigma_explo_ratio=self.sigma_explo_ratio, normalize=self.normalize, k=self.k,
                    update_threshold=self.update_threshold, tail_size=self.tail_size,
                    bootstrap_random=self.bootstrap_random)

    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays and JSON-able metadata describing the whole model."""
        arrays = {"rows": self._store._data[: self.t].copy(),
                  "first_s": np.zeros(0) if self._first_s is None else self._first_s}
        meta = {"params": self.get_params(), "mode": self.mode, "bootstrapped_s": self.bootstrapped_s,
                "conf": {k: np.asarray(getattr(self.conf, k)).tolist() for k in ("m_mins", "m_maxs", "s_mins",
                                                                                "s_maxs")},
                "rng": rng_state(self._rng)}
        return arrays, meta

    def set_state(self, arrays: Mapping[str, np.ndarray], meta: dict[str, Any]) -> None:
        """Restore :meth:`get_state`'s output; everything is checked first (on error the model is unchanged)."""
        owner = "ContextNearestNeighbor.set_state"
        rows = check_array(arrays["rows"], "rows", owner=owner)
        if rows.ndim != 2 or rows.shape[1] != self.conf.ndims:
            raise ValueError("The 'rows' parameter of %s must have shape (n, %d). Got shape %s instead."
                             % (owner, self.conf.ndims, rows.shape))
        check_bound(rows, self._max_abs, "rows", owner)
        fs = check_array(arrays["first_s"], "first_s", owner=owner)
        if fs.shape not in ((0,), (self.conf.s_ndims,)) or (len(rows) > 0) != (fs.size > 0):
            raise ValueError("The 'first_s' parameter of %s must have shape (%d,) (or (0,) with no rows). "
                             "Got shape %s with %d rows instead." % (owner, self.conf.s_ndims, fs.shape, len(rows)))
        params = meta.get("params", self.get_params())
        if params != json.loads(json.dumps(self.get_params())):
            raise ValueError("The 'params' record of %s must be this model's parameters %r. Got %.200r instead."
                             % (owner, self.get_params(), params))
        bootstrapped = meta["bootstrapped_s"]
        if not isinstance(bootstrapped, bool):
            raise TypeError("The 'bootstrapped_s' entry of %s must be a bool. Got %r instead."
                            % (owner, bootstrapped))
        mode = check_choice(meta["mode"], "mode", ("explore", "exploit"), owner="ContextNearestNeighbor")
        check_rng_state(meta["rng"], self._rng, "rng", owner)
        self._store.set_state({"rows": rows})
        self.t = len(rows)
        self._first_s = fs if fs.size else None
        self.bootstrapped_s = bootstrapped
        self.mode = mode
        set_rng_state(self._rng, meta["rng"], "rng", owner)

    def save(self, path: str | os.PathLike) -> None:
        """Write the model to ``path`` (npz + JSON metadata, atomic; see :mod:`explauto_bimanual._io`)."""
        arrays, meta = self.get_state()
        save_npz(path, arrays, meta, fmt=_FORMAT, version=_VERSION)

    @classmethod
    def load(cls, path: str | os.PathLike, random_state: RandomStateLike = None) -> ContextNearestNeighbor:
        """Read a model written by :meth:`save` (never unpickles anything)."""
        arrays, meta = load_npz(path, fmt=_FORMAT, version=_VERSION)
        conf = conf_from_meta(meta.get("conf"), path)
        params = expect_meta(meta, "params", path, dict)
        if set(params) != set(_PARAMS):  # all of them: a missing one would silently take its default
            raise FileFormatError("%r: its 'params' record must have the keys %s; got %.200r" % (path, _PARAMS, params))
        expect_array(arrays, "rows", path, shape=(None, conf.ndims))
        expect_array(arrays, "first_s", path, ndim=1)
        expect_meta(meta, "rng", path, dict)
        with file_contents(path, "context_nn model file"):
            model = cls(conf, random_state=random_state, **params)
            model.set_state(arrays, meta)
        return model


_F8 = np.dtype(np.float64)
_PARAMS = ("sigma_explo_ratio", "normalize", "k", "update_threshold", "tail_size", "bootstrap_random")


def _fast_vector(value: Any, n: int, name: str, owner: str, max_abs: np.ndarray, max_norm: float) -> np.ndarray:
    """A float vector of length ``n``, finite, every ``|value| <= max_abs``: the query vector of the per-query
    paths (``infer``, ``nearest_index``).

    The one fast path: a float64 vector of the right length and of norm at most ``max_norm``
    (``<= min(max_abs)``: within the bound everywhere) is returned as is (callers only read it);
    ``math.hypot`` cannot overflow (no warning for huge values) and is False for NaN. Anything else takes
    the plain validation, ``check_bound(check_array(...))``, which accepts the same values and names a
    problem.
    """
    if (type(value) is np.ndarray and value.dtype == _F8 and value.shape == (n,)
            and math.hypot(*value.tolist()) <= max_norm):
        return value
    return check_bound(check_array(value, name, shape=(n,), owner=owner), max_abs, name, owner)


class _Plan:
    """A validated query shape: dims, motor-output mask, bounds, noise scale and store handle."""

    __slots__ = ("in_dims", "out_dims", "out_index", "n_in", "motor_out", "any_motor", "lo", "hi",
                 "sigma", "handle", "out_is_slice", "max_abs")

    def __init__(self, model: ContextNearestNeighbor, in_dims: list[int], out_dims: list[int]) -> None:
        self.in_dims = np.array(in_dims)
        self.out_dims = np.array(out_dims)
        # how a row's outputs are read: a slice for contiguous dims (the usual m_dims, s_dims), else fancy
        # indexing; the caller copies a slice's values
        ol = [int(v) for v in out_dims]
        self.out_is_slice = ol == list(range(ol[0], ol[0] + len(ol)))
        self.out_index = slice(ol[0], ol[-1] + 1) if self.out_is_slice else self.out_dims
        self.n_in = len(in_dims)
        self.motor_out = np.array([d in model._m_dims for d in out_dims])
        self.any_motor = bool(self.motor_out.any())
        self.lo = model._mins[self.out_dims]
        self.hi = model._maxs[self.out_dims]
        self.sigma = (model.sigma_explo_ratio * (self.hi - self.lo))[self.motor_out]
        self.handle = model._store.index(in_dims, model._weights(in_dims))
        self.max_abs = model._max_abs[self.in_dims]


#: Registered configurations of ``'context_nn'``.
CONFIGURATIONS = {
    "default": {"sigma_explo_ratio": 0.1, "normalize": False},
    "exact": {"sigma_explo_ratio": 0.0, "normalize": False},
    "normalized": {"sigma_explo_ratio": 0.0, "normalize": True},
}
