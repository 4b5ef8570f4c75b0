"""``ContextDiscretizedProgress``: explauto's discretized learning progress, with correct context sampling.

Registered in explauto as ``'context_discretized_progress'``. Same model as
explauto's ``discretized_progress`` (Moulin-Frier & Oudeyer 2013; paper §2.4.1):

* the explored space (``expl_dims``) is cut into ``floor(x_card ** (1/d))``
  bins per dimension;
* after each goal, the competence ``-|goal - reached|`` (clipped to
  [-cell diagonal, -cell diagonal / 10], rescaled to [0, 1]) enters the
  goal's cell window if the reached point lies in that cell;
* a cell reached for the first time gets the maximal competence (novelty bonus);
* progress of a cell = mean of the older half of its window minus the mean of
  the newer half (explauto's sign; sampling uses its absolute value);
* sampling draws a cell with probability proportional to ``|progress|``
  (uniformly when no cell progresses), or a uniformly random cell with
  probability ``eps_random``, then a uniform point inside the cell.

Differences from explauto (see ``docs/fidelity.md``): ``sample_given_context``
works for any number of free dims, is vectorised, honours ``eps_random``; the
competence is measured on the explored dims only (explauto measures it on the
whole sensorimotor vector); every draw comes from the model's own generator.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from explauto.interest_model.competences import competence_dist
from explauto.interest_model.interest_model import InterestModel
from numpy.typing import ArrayLike

from explauto_bimanual._io import (
    FileFormatError,
    StrPath,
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
    check_dims,
    check_int,
    check_random_state,
    check_real,
    check_rng_state,
    rng_state,
    set_rng_state,
)

if TYPE_CHECKING:
    from explauto.utils.config import Configuration

__all__ = ["CONFIGURATIONS", "ContextDiscretizedProgress"]

_FORMAT = "explauto-bimanual/context-discretized-progress"
_VERSION = 1


class ContextDiscretizedProgress(InterestModel):
    """Discretized learning-progress interest model that samples goals given a context.

    Parameters
    ----------
    conf : explauto Configuration
    expl_dims : sequence of int
        The explored dims (indices into the sensorimotor space).
    x_card : int, default=400
        Approximate number of cells (``floor(x_card ** (1/d))`` bins per dim).
    win_size : int, default=10
        Competence window per cell; must be even.
    eps_random : float in [0, 1], default=0.3
        Probability of drawing a uniformly random cell.
    measure : callable, default=explauto's ``competence_dist``
        ``measure(goal, reached, dist_min=, dist_max=)`` -> competence (higher is better).
    random_state : None, int or numpy.random.Generator

    Attributes
    ----------
    cardinalities : tuple of int
        Bins per explored dim.
    n_cells : int

    Examples
    --------
    >>> from explauto.utils.config import make_configuration
    >>> conf = make_configuration([0.0], [1.0], [-1.0, -1.0], [1.0, 1.0])
    >>> im = ContextDiscretizedProgress(conf, [1, 2], x_card=16, random_state=0)
    >>> im.cardinalities
    (4, 4)
    >>> goal = im.sample(); goal.shape
    (2,)
    >>> free = im.sample_given_context([0.3], [0]); free.shape   # the y of a goal whose x is in 0.3's bin
    (1,)
    """

    def __init__(self, conf: Configuration, expl_dims: Sequence[int], x_card: int = 400, win_size: int = 10,
                 eps_random: float = 0.3, measure: Callable[..., float] = competence_dist,
                 random_state: RandomStateLike = None) -> None:
        owner = "ContextDiscretizedProgress"
        dims = check_dims(expl_dims, "expl_dims", n=conf.ndims, owner=owner, allow_empty=False)
        InterestModel.__init__(self, dims)
        self.conf = conf
        self.expl_dims = dims
        self.x_card = check_int(x_card, "x_card", low=1, high=10**9, owner=owner)
        self.win_size = check_int(win_size, "win_size", low=2, high=10**6, owner=owner)
        if self.win_size % 2:
            raise ValueError("The 'win_size' parameter of %s must be an even int in the range [2, inf). "
                             "Got %d instead." % (owner, self.win_size))
        self.eps_random = check_real(eps_random, "eps_random", low=0.0, high=1.0, owner=owner)
        if not callable(measure):
            raise TypeError("The 'measure' parameter of %s must be callable. Got %r instead." % (owner, measure))
        self.measure = measure
        self.random_state = random_state
        self._rng = check_random_state(random_state, owner=owner)
        d = len(dims)
        per_dim = _bins_per_dim(self.x_card, d)
        if per_dim < 1:
            raise ValueError("The 'x_card' parameter of %s gives no cell for %d dims. Got %d instead."
                             % (owner, d, self.x_card))
        self.cardinalities = (per_dim,) * d
        self.n_cells = per_dim**d
        self.mins = np.asarray(conf.mins, dtype=float)[dims]
        self.maxs = np.asarray(conf.maxs, dtype=float)[dims]
        if np.any(self.maxs <= self.mins):
            raise ValueError("%s needs mins < maxs on the explored dims. Got %s and %s."
                             % (owner, self.mins, self.maxs))
        self.bin_widths = (self.maxs - self.mins) / per_dim
        self._strides = np.array([per_dim ** (d - 1 - k) for k in range(d)], dtype=np.int64)
        diag = float(np.sqrt(np.sum(self.bin_widths**2)))
        self.dist_min = diag / 10.0
        self.dist_max = diag
        self.comp_max = float(measure(np.array([0.0]), np.array([0.0]), dist_min=self.dist_min))
        span = float(np.linalg.norm(np.asarray(conf.s_maxs) - np.asarray(conf.s_mins)))
        self.comp_min = float(measure(np.array([0.0]), np.array([span]), dist_max=self.dist_max))
        if not self.comp_max > self.comp_min:
            raise ValueError("The 'measure' parameter of %s must give a higher competence to a reached goal "
                             "(%r) than to a missed one (%r)." % (owner, self.comp_max, self.comp_min))
        self._queues = np.zeros((self.n_cells, self.win_size))  # oldest first
        self._head = np.zeros(self.n_cells, dtype=np.int64)  # circular start index per cell
        self._progress = np.zeros(self.n_cells)
        self.n_updates = 0

    # ------------------------------------------------------------------ discretisation
    def cell_multi_index(self, x: ArrayLike) -> np.ndarray:
        """Bin index per explored dim of points ``x`` (..., d); values outside the bounds go to the edge bins."""
        # clipped as floats, then cast: a huge value's bin (beyond int64) must not wrap to the other edge
        k = np.floor((np.asarray(x, dtype=float) - self.mins) / self.bin_widths)
        return np.clip(k, 0, self.cardinalities[0] - 1).astype(np.int64)

    def cell_index(self, x: ArrayLike) -> np.ndarray | np.integer:
        """Flat cell index of explored-space point(s) ``x`` (a numpy integer for one point)."""
        return self.cell_multi_index(x) @ self._strides

    def cell_bounds(self, cell: int) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) corners of flat cell ``cell``."""
        multi = (int(cell) // self._strides) % self.cardinalities[0]
        lo = self.mins + multi * self.bin_widths
        return lo, lo + self.bin_widths

    def _uniform_in(self, cell: int) -> np.ndarray:
        lo, hi = self.cell_bounds(cell)
        return lo + (hi - lo) * self._rng.random(len(lo))

    # ------------------------------------------------------------------ read-outs
    def progress(self) -> np.ndarray:
        """Progress per cell (explauto's sign: older minus newer mean competence), flat C order."""
        return self._progress.copy()

    def competence(self) -> np.ndarray:
        """Mean normalised competence of each cell's window (0 where never tried)."""
        return self._ordered_queues().mean(axis=1)

    def interest(self) -> np.ndarray:
        """|progress| per cell: the sampling weights before ``eps_random``."""
        return np.abs(self._progress)

    def _ordered_queues(self) -> np.ndarray:
        idx = (self._head[:, None] + np.arange(self.win_size)[None, :]) % self.win_size
        return np.take_along_axis(self._queues, idx, axis=1)

    def normalize_measure(self, value: float) -> float:
        """A competence rescaled so that ``comp_min`` is 0 and ``comp_max`` is 1."""
        return (value - self.comp_min) / (self.comp_max - self.comp_min)

    # ------------------------------------------------------------------ sampling
    def _draw_cell(self, cells: np.ndarray | None = None) -> int:
        rng = self._rng
        if cells is None:
            if rng.random() < self.eps_random:
                return int(rng.integers(self.n_cells))
            w = np.abs(self._progress)
            total = w.sum()
            if total <= 0:
                return int(rng.integers(self.n_cells))
            return int(np.searchsorted(np.cumsum(w), rng.random() * total, side="right").clip(0, self.n_cells - 1))
        if rng.random() < self.eps_random:
            return int(cells[rng.integers(len(cells))])
        w = np.abs(self._progress[cells])
        total = w.sum()
        if total <= 0:
            return int(cells[rng.integers(len(cells))])
        k = int(np.searchsorted(np.cumsum(w), rng.random() * total, side="right"))
        return int(cells[min(k, len(cells) - 1)])

    def sample(self) -> np.ndarray:
        """A goal on ``expl_dims``: a cell by |progress| (or at random), then a uniform point in it."""
        return self._uniform_in(self._draw_cell())

    def context_cells(self, c: ArrayLike, c_dims: Sequence[int]) -> tuple[np.ndarray, list[int]]:
        """Flat indices of the cells whose bins on ``c_dims`` are those of the context values ``c``."""
        owner = "ContextDiscretizedProgress.sample_given_context"
        d = len(self.expl_dims)
        cd = check_dims(c_dims, "c_dims", n=d, owner=owner)
        if len(cd) >= d:
            raise ValueError("The 'c_dims' parameter of %s must be distinct dims of the explored space [0, %d), "
                             "leaving at least one free dim. Got %r instead." % (owner, d, list(c_dims)))
        cv = check_array(c, "c", shape=(len(cd),), owner=owner)
        card = self.cardinalities[0]
        free = [k for k in range(d) if k not in cd]
        ctx_bins = np.clip(np.floor((cv - self.mins[cd]) / self.bin_widths[cd]), 0, card - 1).astype(np.int64)
        base = int(ctx_bins @ self._strides[cd]) if cd else 0
        grids = np.indices((card,) * len(free)).reshape(len(free), -1)
        return base + self._strides[free] @ grids, free

    def sample_given_context(self, c: ArrayLike, c_dims: Sequence[int]) -> np.ndarray:
        """Free-dim values of a goal whose context dims ``c_dims`` (explored-space indices) fall in ``c``'s cell.

        Returns the values on the explored dims that are not in ``c_dims``
        (explauto's convention), drawn like :meth:`sample` among the cells
        matching the context.
        """
        cells, free = self.context_cells(c, c_dims)
        point = self._uniform_in(self._draw_cell(cells))
        return point[free]

    # ------------------------------------------------------------------ learning
    def update(self, xy: ArrayLike, ms: ArrayLike) -> float:
        """explauto's convention: ``xy`` holds the goal on ``expl_dims``, ``ms`` the reached (m, s)."""
        owner = "ContextDiscretizedProgress.update"
        xy = check_array(xy, "xy", shape=(self.conf.ndims,), owner=owner)
        ms = check_array(ms, "ms", shape=(self.conf.ndims,), owner=owner)
        return self.update_goal(xy[self.expl_dims], ms[self.expl_dims])

    def update_goal(self, goal: ArrayLike, reached: ArrayLike) -> float:
        """Update with a goal and the point reached, both on the explored dims; returns the competence."""
        owner = "ContextDiscretizedProgress.update_goal"
        d = len(self.expl_dims)
        g = check_array(goal, "goal", shape=(d,), owner=owner)
        r = check_array(reached, "reached", shape=(d,), owner=owner)
        comp = float(self.measure(g, r, dist_min=self.dist_min, dist_max=self.dist_max))
        value = self.normalize_measure(comp)
        g_cell = int(self.cell_index(g))
        r_cell = int(self.cell_index(r))
        # competence only counts when the goal's cell was reached (explauto: avoids progress from chance)
        if r_cell == g_cell:
            self._push(g_cell, value)
        # novelty bonus: a cell reached for the first time gets the maximal competence
        if not self._queues[r_cell].any():
            self._push(r_cell, self.normalize_measure(self.comp_max))
        self.n_updates += 1
        return comp

    def _push(self, cell: int, value: float) -> None:
        head = self._head[cell]
        self._queues[cell, head] = value  # overwrite the oldest
        self._head[cell] = (head + 1) % self.win_size
        q = self._ordered_queues_cell(cell)
        half = self.win_size // 2
        self._progress[cell] = q[:half].mean() - q[half:].mean()

    def _ordered_queues_cell(self, cell: int) -> np.ndarray:
        return np.roll(self._queues[cell], -self._head[cell])

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict[str, Any]:
        """The constructor's numeric parameters (``x_card``, ``win_size``, ``eps_random``)."""
        return dict(x_card=self.x_card, win_size=self.win_size, eps_random=self.eps_random)

    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays + JSON metadata of the learning state (windows, progress, generator), for checkpoints."""
        arrays = {"queues": self._ordered_queues(), "progress": self._progress.copy()}
        meta = {"params": self.get_params(), "expl_dims": self.expl_dims, "n_updates": self.n_updates,
                "conf": {k: np.asarray(getattr(self.conf, k)).tolist() for k in ("m_mins", "m_maxs", "s_mins",
                                                                                "s_maxs")},
                "rng": rng_state(self._rng),
                "measure": getattr(self.measure, "__name__", repr(self.measure))}
        return arrays, meta

    def set_state(self, arrays: Mapping[str, ArrayLike], meta: Mapping[str, Any]) -> None:
        """Restore :meth:`get_state`'s output; everything is checked first (on error the model is unchanged)."""
        owner = "ContextDiscretizedProgress.set_state"
        q = check_array(arrays["queues"], "queues", shape=self._queues.shape, owner=owner)
        progress = check_array(arrays["progress"], "progress", shape=(self.n_cells,), owner=owner)
        for key, mine in (("params", self.get_params()), ("expl_dims", self.expl_dims)):
            if meta.get(key, mine) != json.loads(json.dumps(mine)):
                raise ValueError("The %r record of %s must be this model's %r. Got %.200r instead."
                                 % (key, owner, mine, meta[key]))
        n_updates = meta["n_updates"]
        if isinstance(n_updates, bool) or not isinstance(n_updates, (int, np.integer)) or n_updates < 0:
            raise ValueError("The 'n_updates' entry of %s must be a non-negative int. Got %r instead."
                             % (owner, n_updates))
        check_rng_state(meta["rng"], self._rng, "rng", owner)
        self._queues = q
        self._head = np.zeros(self.n_cells, dtype=np.int64)
        self._progress = progress
        self.n_updates = int(n_updates)
        set_rng_state(self._rng, meta["rng"], "rng", owner)

    def save(self, path: StrPath) -> None:
        """Write the model (npz + JSON, atomic). The competence measure is stored by name only."""
        arrays, meta = self.get_state()
        save_npz(path, arrays, meta, fmt=_FORMAT, version=_VERSION)

    @classmethod
    def load(cls, path: StrPath, measure: Callable[..., float] = competence_dist,
             random_state: RandomStateLike = None) -> ContextDiscretizedProgress:
        """A model read from a file written by :meth:`save`, with the competence ``measure`` given here."""
        arrays, meta = load_npz(path, fmt=_FORMAT, version=_VERSION)
        conf = conf_from_meta(meta.get("conf"), path)
        params = expect_meta(meta, "params", path, dict)
        if set(params) != {"x_card", "win_size", "eps_random"}:  # a missing one would silently take its default
            raise FileFormatError("%r: its 'params' record must have x_card, win_size and eps_random; got %.200r"
                                  % (path, params))
        expl_dims = expect_meta(meta, "expl_dims", path, list)
        expect_meta(meta, "measure", path, str)  # (the measure itself is the caller's: stored by name only)
        expect_meta(meta, "rng", path, dict)
        # the cells the model will allocate must be the ones the file holds (bounded by its size)
        queues = expect_array(arrays, "queues", path, ndim=2)
        x_card, win_size = params["x_card"], params["win_size"]  # (both present: checked above)
        if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in (x_card, win_size)) \
                or not expl_dims or queues.shape != (_bins_per_dim(x_card, len(expl_dims)) ** len(expl_dims),
                                                     win_size):
            raise FileFormatError("%r: queues of shape %s do not match x_card=%.20r, win_size=%.20r over %d dims"
                                  % (path, queues.shape, x_card, win_size, len(expl_dims)))
        with file_contents(path, "context_discretized_progress file"):
            model = cls(conf, expl_dims, measure=measure, random_state=random_state, **params)
            model.set_state(arrays, meta)
        return model


def _bins_per_dim(x_card: int, d: int) -> int:
    return int(np.floor(x_card ** (1.0 / d) + 1e-9))


#: Registered configurations of ``'context_discretized_progress'`` (explauto's defaults).
CONFIGURATIONS: dict[str, dict[str, Any]] = {
    "default": {"x_card": 400, "win_size": 10, "eps_random": 0.3, "measure": competence_dist},
    "greedy": {"x_card": 400, "win_size": 10, "eps_random": 0.0, "measure": competence_dist},
    "random": {"x_card": 400, "win_size": 10, "eps_random": 1.0, "measure": competence_dist},
}
