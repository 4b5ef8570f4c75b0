"""Reachability (occupancy) maps of SIPs (paper Fig. 3): where each SIP has been seen, as sampleable goals.

A :class:`ReachabilityMap` is a 2-D occupancy grid over one consistent extent
(default x in [-5, 5], y in [-1.5, 6], cells of 1/64 unit: 640 x 480, the
extent the authors' stored maps fit). :meth:`ReachabilityMap.add` sums a
Gaussian kernel (32 x 32 cells, FWHM 5 cells, peak 1) at a point and caps every
cell at 100; :meth:`ReachabilityMap.sample` draws goals with probability
proportional to occupancy, exactly (an inverse-CDF draw over the cells, then a
uniform point inside the cell), never on an empty cell.

:class:`ReachabilityMaps` holds one map per SIP.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from explauto_bimanual._io import (
    DEFLATE_MAX_RATIO,
    FileFormatError,
    StrPath,
    expect_array,
    expect_meta,
    file_contents,
    load_npz,
    save_npz,
)
from explauto_bimanual._validation import (
    RandomStateLike,
    check_array,
    check_choice,
    check_int,
    check_random_state,
    check_real,
    check_rng_state,
    rng_state,
    set_rng_state,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.image import AxesImage

__all__ = ["ReachabilityMap", "ReachabilityMaps", "gaussian_kernel"]

_FORMAT = "explauto-bimanual/reachability-maps"
_VERSION = 1
# ReachabilityMap's defaults (also the values of a saved map that does not record them)
_EXTENT = (-5.0, 5.0, -1.5, 6.0)
_CELL = 1 / 64
_KERNEL_SIZE = 32


def _grid_shape(ext: np.ndarray, cell: float) -> tuple[int, int]:
    """Cells of a map over ``ext`` = (x_min, x_max, y_min, y_max) with square cells of side ``cell``."""
    return int(round((ext[1] - ext[0]) / cell)), int(round((ext[3] - ext[2]) / cell))


def gaussian_kernel(size: int = _KERNEL_SIZE, fwhm: float = 5.0) -> np.ndarray:
    """A ``size`` x ``size`` Gaussian with peak 1 at index ``size // 2`` (the original's kernel)."""
    sigma = fwhm / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    r = np.arange(size) - size // 2
    g = np.exp(-(r**2) / (2 * sigma**2))
    return np.outer(g, g)


class ReachabilityMap:
    """An occupancy grid of one SIP, with Gaussian deposits and exact sampling.

    Parameters
    ----------
    extent : (x_min, x_max, y_min, y_max)
    cell : float
        Cell side (1/64).
    kernel_size, fwhm : int, float
        Gaussian kernel (32 cells, FWHM 5 cells).
    cap : float
        Maximal value of a cell (100).
    outside : {'raise', 'clip'}
        Points outside the extent raise ``ValueError`` or are clipped to it.
    random_state : None, int or numpy.random.Generator
    """

    def __init__(self, extent: ArrayLike = _EXTENT, cell: float = _CELL, kernel_size: int = _KERNEL_SIZE,
                 fwhm: float = 5.0, cap: float = 100.0, outside: Literal["raise", "clip"] = "raise",
                 random_state: RandomStateLike = None) -> None:
        owner = "ReachabilityMap"
        ext = check_array(extent, "extent", shape=(4,), owner=owner)
        if not (ext[0] < ext[1] and ext[2] < ext[3]):
            raise ValueError("The 'extent' parameter of %s must be (x_min, x_max, y_min, y_max) with min < max. "
                             "Got %r instead." % (owner, tuple(ext)))
        self.extent = (float(ext[0]), float(ext[1]), float(ext[2]), float(ext[3]))
        self.cell = check_real(cell, "cell", low=0.0, low_inclusive=False, owner=owner)
        self.kernel_size = check_int(kernel_size, "kernel_size", low=1, high=10**4, owner=owner)
        self.fwhm = check_real(fwhm, "fwhm", low=0.0, low_inclusive=False, owner=owner)
        self.cap = check_real(cap, "cap", low=0.0, low_inclusive=False, owner=owner)
        self.outside = check_choice(outside, "outside", ("raise", "clip"), owner=owner)
        self.random_state = random_state
        self._rng = check_random_state(random_state, owner=owner)
        self.shape = _grid_shape(ext, self.cell)
        self.grid: np.ndarray = np.zeros(self.shape)  # [i, j]: x = x_min + (i + 0.5) cell, y = y_min + (j + 0.5) cell
        self._kernel = gaussian_kernel(self.kernel_size, self.fwhm)
        # per-row occupancy (x index), kept up to date by add(); None: recompute
        self._row_sums: np.ndarray | None = None
        self.n_added = 0

    # ------------------------------------------------------------------ geometry
    def cell_of(self, point: ArrayLike) -> tuple[int, int]:
        """Grid indices (i, j) of ``point`` (x, y), after the ``outside`` policy."""
        p = check_array(point, "point", shape=(2,), owner="ReachabilityMap")
        x0, x1, y0, y1 = self.extent
        if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1):
            if self.outside == "raise":
                raise ValueError("The 'point' parameter of ReachabilityMap must lie in the extent x in [%g, %g], "
                                 "y in [%g, %g]. Got %r instead (use outside='clip' to clip)."
                                 % (x0, x1, y0, y1, tuple(p)))
            p = np.array([np.clip(p[0], x0, x1), np.clip(p[1], y0, y1)])
        i = min(int((p[0] - x0) / self.cell), self.shape[0] - 1)
        j = min(int((p[1] - y0) / self.cell), self.shape[1] - 1)
        return i, j

    def cell_centre(self, i: int, j: int) -> np.ndarray:
        """The (x, y) centre of cell (i, j)."""
        return np.array([self.extent[0] + (i + 0.5) * self.cell, self.extent[2] + (j + 0.5) * self.cell])

    # ------------------------------------------------------------------ updates
    def add(self, point: ArrayLike, weight: float = 1.0) -> None:
        """Add the Gaussian kernel (times ``weight``) centred on ``point``'s cell; cells are capped."""
        w = check_real(weight, "weight", low=0.0, owner="ReachabilityMap.add")
        i, j = self.cell_of(point)
        h = self.kernel_size // 2
        i0, i1 = i - h, i - h + self.kernel_size
        j0, j1 = j - h, j - h + self.kernel_size
        gi0, gi1 = max(i0, 0), min(i1, self.shape[0])
        gj0, gj1 = max(j0, 0), min(j1, self.shape[1])
        patch = self.grid[gi0:gi1, gj0:gj1]
        patch += w * self._kernel[gi0 - i0:gi1 - i0, gj0 - j0:gj1 - j0]
        np.minimum(patch, self.cap, out=patch)
        if self._row_sums is not None:  # only the kernel's rows changed
            self._row_sums[gi0:gi1] = self.grid[gi0:gi1].sum(axis=1)
        self.n_added += 1

    def add_many(self, points: ArrayLike, weight: float = 1.0) -> None:
        """:meth:`add` each point of ``points`` (n, 2) in turn."""
        pts = check_array(points, "points", shape=(None, 2), owner="ReachabilityMap.add_many")
        for p in pts:
            self.add(p, weight)

    # ------------------------------------------------------------------ read-outs
    def occupancy(self, point: ArrayLike) -> float:
        """Grid value at ``point``."""
        i, j = self.cell_of(point)
        return float(self.grid[i, j])

    def _rows(self) -> np.ndarray:
        if self._row_sums is None:
            self._row_sums = self.grid.sum(axis=1)
        return self._row_sums

    @property
    def empty(self) -> bool:
        """True while no cell has any occupancy."""
        return not self._rows().any()

    def sample(self, n: int = 1) -> np.ndarray:
        """``n`` goals (n, 2), each cell drawn with probability proportional to its occupancy.

        A goal is a uniform point inside the drawn cell, so it never lies on
        an empty cell. Raises ``ValueError`` on an empty map.
        """
        n = check_int(n, "n", low=1, high=10**8, owner="ReachabilityMap.sample")
        if self.empty:
            raise ValueError("ReachabilityMap.sample: the map is empty (add points first).")
        # two levels, each a cumulative sum along one axis (not one over the whole grid after every add):
        # a row with probability proportional to its sum, then a cell of it proportional to its value.
        # side='right' finds the first entry above the target, which is never an empty row or cell; the
        # clipping only catches targets that rounding put at or past the end.
        rows = self._rows()
        rcdf = np.cumsum(rows)
        target = self._rng.random(n) * rcdf[-1]
        i = np.minimum(np.searchsorted(rcdf, target, side="right"), np.flatnonzero(rows > 0)[-1])
        within = np.maximum(target - (rcdf[i] - rows[i]), 0.0)
        j = np.empty(n, dtype=np.int64)
        for r in np.unique(i):
            sel = i == r
            line = self.grid[r]
            j[sel] = np.minimum(np.searchsorted(np.cumsum(line), within[sel], side="right"),
                                np.flatnonzero(line > 0)[-1])
        u = self._rng.random((n, 2))
        return np.stack([self.extent[0] + (i + u[:, 0]) * self.cell, self.extent[2] + (j + u[:, 1]) * self.cell], 1)

    def image(self) -> np.ndarray:
        """The grid oriented for ``imshow(..., origin='lower', extent=map.extent)`` (y rows, x columns)."""
        return self.grid.T

    def plot(self, ax: Axes, cmap: str = "viridis", **kwargs: Any) -> AxesImage:
        """Draw the map like the paper's Fig. 3."""
        kwargs.setdefault("interpolation", "nearest")
        kwargs.setdefault("vmax", float(np.max(self.grid)) or 1.0)
        im = ax.imshow(self.image(), origin="lower", extent=self.extent, cmap=cmap, vmin=0.0, **kwargs)
        ax.set_aspect("equal")
        return im

    def get_state(self) -> dict[str, np.ndarray]:
        """A copy of the grid."""
        return {"grid": self.grid.copy()}


class ReachabilityMaps:
    """One :class:`ReachabilityMap` per SIP, with joint sampling and persistence.

    Parameters
    ----------
    sips : sequence of int
        SIP indices (e.g. 0..7).
    random_state : None, int or numpy.random.Generator
        Shared by the maps.
    **map_kwargs
        Passed to every :class:`ReachabilityMap`.
    """

    def __init__(self, sips: Iterable[int] = range(8), random_state: RandomStateLike = None,
                 **map_kwargs: Any) -> None:
        self.sips = tuple(check_int(s, "sips", low=0, high=10**6, owner="ReachabilityMaps") for s in sips)
        if not self.sips or len(set(self.sips)) != len(self.sips):
            raise ValueError("The 'sips' parameter of ReachabilityMaps must be distinct SIP indices. Got %r instead."
                             % (self.sips,))
        self.random_state = random_state
        self._rng = check_random_state(random_state, owner="ReachabilityMaps")
        self.map_kwargs = dict(map_kwargs)
        self.maps = {s: ReachabilityMap(random_state=self._rng, **map_kwargs) for s in self.sips}

    def __getitem__(self, sip: int) -> ReachabilityMap:
        if sip not in self.maps:
            raise KeyError("no reachability map for SIP %r (maps: %s)" % (sip, list(self.maps)))
        return self.maps[sip]

    def add(self, sip: int, point: ArrayLike, weight: float = 1.0) -> None:
        """Add ``point`` to the map of SIP ``sip`` (see :meth:`ReachabilityMap.add`)."""
        self[sip].add(point, weight)

    def sample(self, sips: Iterable[int], n: int = 1) -> np.ndarray:
        """Goals for several SIPs at once: (n, 2 * len(sips)), each SIP's part from its own map."""
        return np.hstack([self[s].sample(n) for s in sips])

    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays + JSON metadata of the maps' state (grids, counts, generator), for checkpoints."""
        arrays = {"grid_%d" % s: m.grid.copy() for s, m in self.maps.items()}
        meta = {"n_added": {str(s): m.n_added for s, m in self.maps.items()},
                "rng": rng_state(self._rng)}
        return arrays, meta

    def set_state(self, arrays: Mapping[str, ArrayLike], meta: Mapping[str, Any]) -> None:
        """Restore :meth:`get_state`'s output; everything is checked first (on error the maps are unchanged)."""
        grids, added = self._checked(arrays, meta["n_added"], "ReachabilityMaps.set_state")
        check_rng_state(meta["rng"], self._rng, "rng", "ReachabilityMaps.set_state")
        self._apply(grids, added)
        set_rng_state(self._rng, meta["rng"], "rng", "ReachabilityMaps.set_state")

    def _checked(self, arrays: Mapping[str, ArrayLike], n_added: object,
                 owner: str) -> tuple[dict[int, np.ndarray], dict[int, int]]:
        """Every map's grid (finite, in [0, cap], of the map's shape) and count (an int >= 0), checked."""
        grids: dict[int, np.ndarray] = {}
        added: dict[int, int] = {}
        if not isinstance(n_added, dict):
            raise TypeError("The 'n_added' entry of %s must be a dict. Got %.100r instead." % (owner, n_added))
        for s, m in self.maps.items():
            grid = check_array(arrays["grid_%d" % s], "grid_%d" % s, shape=m.shape, owner=owner)
            if grid.size and (grid.min() < 0 or grid.max() > m.cap):
                raise ValueError("The 'grid_%d' array of %s must lie in [0, %g] (the cap). Got values in [%g, %g] "
                                 "instead." % (s, owner, m.cap, grid.min(), grid.max()))
            n = n_added.get(str(s))
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
                raise ValueError("The 'n_added' count of SIP %d of %s must be a non-negative int. Got %.100r instead."
                                 % (s, owner, n))
            grids[s], added[s] = grid, int(n)
        return grids, added

    def _apply(self, grids: Mapping[int, np.ndarray], added: Mapping[int, int]) -> None:
        for s, m in self.maps.items():
            m.grid = grids[s]
            m._row_sums = None
            m.n_added = added[s]

    def save(self, path: StrPath) -> None:
        """Write every map (npz, atomic)."""
        arrays = {"grid_%d" % s: m.grid for s, m in self.maps.items()}
        meta = {"sips": list(self.sips), "map_kwargs": self.map_kwargs,
                "n_added": {str(s): m.n_added for s, m in self.maps.items()}}
        save_npz(path, arrays, meta, fmt=_FORMAT, version=_VERSION)

    @classmethod
    def load(cls, path: StrPath, random_state: RandomStateLike = None) -> ReachabilityMaps:
        """Maps read from a file written by :meth:`save`."""
        arrays, meta = load_npz(path, fmt=_FORMAT, version=_VERSION)
        kwargs = dict(expect_meta(meta, "map_kwargs", path, dict))
        sips = expect_meta(meta, "sips", path, list)
        n_added = expect_meta(meta, "n_added", path, dict)
        if "extent" in kwargs and isinstance(kwargs["extent"], list):
            kwargs["extent"] = tuple(kwargs["extent"])
        with file_contents(path, "reachability maps file"):
            # what the maps will allocate must be what the file holds (bounded by its size), checked first
            extent, cell = kwargs.get("extent", _EXTENT), kwargs.get("cell", _CELL)
            shape = _grid_shape(check_array(extent, "extent", shape=(4,), owner="ReachabilityMap"),
                                check_real(cell, "cell", low=0.0, low_inclusive=False, owner="ReachabilityMap"))
            for s in sips:
                expect_array(arrays, "grid_%s" % s, path, shape=shape)
            kernel = check_int(kwargs.get("kernel_size", _KERNEL_SIZE), "kernel_size", low=1, high=10**4,
                               owner="ReachabilityMap")
            if 8 * kernel**2 > max(2**24, DEFLATE_MAX_RATIO * os.path.getsize(path)):
                raise FileFormatError("%r: kernel_size %d would allocate far more than the file could hold"
                                      % (path, kernel))
            maps = cls(sips, random_state=random_state, **kwargs)
            maps._apply(*maps._checked(arrays, n_added, "ReachabilityMaps.load"))
        return maps

    def plot(self, axes: Axes | Sequence[Axes] | np.ndarray | None = None,
             pairs: Sequence[Sequence[int]] = ((0, 3), (1, 4), (2, 5), (6,), (7,)),
             titles: Mapping[tuple[int, ...], str] | None = None) -> np.ndarray:
        """The paper's Fig. 3: one panel per group of SIPs (pairs overlaid in two colours)."""
        import matplotlib.pyplot as plt

        groups = [tuple(s for s in g if s in self.maps) for g in pairs]
        groups = [g for g in groups if g]
        if axes is None:
            fig, axes = plt.subplots(1, len(groups), figsize=(3.2 * len(groups), 3.4))
        panels = np.atleast_1d(np.asarray(axes, dtype=object))
        cmaps = ["Blues", "Oranges"]
        for ax, g in zip(panels, groups):
            for k, s in enumerate(g):
                m = self.maps[s]
                img = np.ma.masked_less_equal(m.image(), 0.0)
                top = float(np.max(m.grid)) or 1.0
                ax.imshow(img, origin="lower", extent=m.extent, cmap=cmaps[k % 2], vmin=-0.15 * top, vmax=top,
                          alpha=0.75 if k else 1.0, interpolation="nearest")
            ax.set_title(titles.get(g, ", ".join("s%d" % s for s in g)) if titles else
                         ", ".join("s%d" % s for s in g), fontsize=9)
            ax.set_aspect("equal")
        return panels
