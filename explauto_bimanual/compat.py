"""Make explauto 1.4.0 work on CPython 3.10 to 3.14 with numpy 1.26 and 2.x.

Explauto's only release predates Python 3.10 and numpy 1.24.

**Installing it** needs its sources converted to Python 3 at build time: the
repository's ``build_support/explauto-fissix`` setuptools plugin converts them
with fissix (lib2to3's fixers and doctest pass; see ``docs/install.md``).
:func:`check_explauto_converted` refuses an explauto that was not converted, or
was converted with fissix's ``fix_sorted`` (which lib2to3 never had and which
turns ``np.sort(x)`` into ``np.sort(key=cmp_to_key(x))``).

**Running it**: this module repairs explauto *in the running process*, without
editing or copying its files:

* **Import time** (:func:`apply` runs these just around ``import explauto``
  and removes them again): a ``collections.MutableMapping`` alias (removed in
  Python 3.10) and a ``numpy.product`` alias (removed in numpy 2.0).
* **Module-local aliases**: the ``np`` global of the explauto modules that use
  ``np.float``, ``np.int``, ``np.NaN``, ``np.linalg.linalg``... is replaced by a
  :class:`NumpyProxy` that adds those names and delegates everything else to
  numpy. ``cma.time`` gets ``clock``; ``cma.array`` maps numpy-1 ``copy=False``
  onto numpy-2 ``copy=None``. numpy itself, ``time`` and ``collections`` are left
  untouched for every other library in the process.
* **Method replacements**, written here: ``CMAEvolutionStrategy._set_x0`` and
  ``BoundaryHandlerBase.has_bounds`` (ndarray truth values), ``NonParametric.infer``
  (dims given as ``range`` or tuples, as the tutorials do), ``BFGSInverseModel.__init__``
  (drops ``disp=False``, which scipy >= 1.15 deprecates), ``GmmInterest.sample`` (scikit-learn's tuple),
  ``density_image`` (``histogram2d(normed=)``), ``ExperimentLog.save`` /
  ``from_file`` (npz + JSON instead of pickle, from :mod:`explauto_bimanual.logs`), ``ExperimentPool.settings``
  (ragged array), ``DiscreteProgress.sample_given_context`` (shape bug; written
  vectorised), and explauto's ``pool._f`` worker (default testcases, see E2).
* **Integer halving**: seven methods of explauto's ``mdmsds`` context mode use
  Python-2 ``len(x)/2`` as slice indices. :func:`_floor_halving` recompiles each
  from explauto's own installed source with every ``len(...)/2`` and
  ``*.m_ndims/2`` / ``*.s_ndims/2`` turned into ``//`` (nothing else changes),
  after checking that the expected number of such expressions was found.

:func:`apply` is idempotent and thread-safe; ``import explauto_bimanual`` calls
it before anything else, so it also runs first in spawn/forkserver children
that unpickle anything of this package. Importing this package after a failed
``import explauto`` works too (the half-imported ``explauto.*`` modules are
purged first).
"""

from __future__ import annotations

import ast
import collections
import collections.abc
import importlib
import importlib.metadata
import inspect
import sys
import textwrap
import threading
import time
import types
from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy

from explauto_bimanual._validation import check_dims

__all__ = ["EXPLAUTO_VERSION", "SUPPORTED_PYTHON", "ExplautoCompatError", "NumpyProxy", "apply",
           "check_explauto_converted", "check_explauto_version", "check_python", "is_applied"]

#: The only explauto release this layer knows how to repair.
EXPLAUTO_VERSION = "1.4.0"
#: (major, minor) versions of CPython on which explauto 1.4.0 is built and repaired.
SUPPORTED_PYTHON = ((3, 10), (3, 11), (3, 12), (3, 13), (3, 14))

_INSTALL_HINT = (
    "Install it with the repository's `make install`, or by hand from a clone of the repository:\n"
    "    python -m pip install ./build_support/explauto-fissix\n"
    "    python -m pip install --no-cache-dir --force-reinstall --no-deps --no-build-isolation explauto==1.4.0"
)

_LOCK = threading.RLock()
_APPLIED = False
_MARK = "_explauto_bimanual_compat"
_DIMS_MARK = "_explauto_bimanual_dims"  # NonParametric.infer is both recompiled (_MARK) and wrapped


class ExplautoCompatError(ImportError):
    """Explauto cannot be made to work here (wrong Python or explauto version)."""


# --------------------------------------------------------------------------
# Environment checks
# --------------------------------------------------------------------------
def check_python(version_info: Sequence[int] | None = None) -> None:
    """Raise :class:`ExplautoCompatError` unless running on a supported CPython.

    Parameters
    ----------
    version_info : tuple, optional
        A ``sys.version_info``-like tuple; defaults to the running interpreter.
    """
    vi = tuple(int(v) for v in tuple(sys.version_info if version_info is None else version_info)[:2])
    if vi not in SUPPORTED_PYTHON:
        raise ExplautoCompatError(
            "explauto-bimanual supports CPython %s to %s (the versions its compatibility layer "
            "repairs explauto 1.4.0 on); this is Python %d.%d. Create the environment with a "
            "supported interpreter, e.g. `make install PYTHON=python3.13`."
            % ("%d.%d" % SUPPORTED_PYTHON[0], "%d.%d" % SUPPORTED_PYTHON[-1], vi[0], vi[1])
        )


def check_explauto_version(version: str | None = None) -> None:
    """Raise :class:`ExplautoCompatError` unless explauto 1.4.0 is installed.

    Parameters
    ----------
    version : str, optional
        The version to check; defaults to the installed distribution's version.
    """
    if version is None:
        try:
            version = importlib.metadata.version("explauto")
        except importlib.metadata.PackageNotFoundError:
            raise ExplautoCompatError(
                "explauto is not installed; explauto-bimanual needs explauto==%s.\n%s"
                % (EXPLAUTO_VERSION, _INSTALL_HINT)
            ) from None
    if version != EXPLAUTO_VERSION:
        raise ExplautoCompatError(
            "explauto-bimanual needs explauto==%s, found explauto %s. Its compatibility "
            "layer repairs exactly that release.\n%s" % (EXPLAUTO_VERSION, version, _INSTALL_HINT)
        )


#: explauto 1.4.0 classes that 2to3's ``fix_metaclass`` makes abstract
#: (``__metaclass__ = ABCMeta`` in the unconverted sources).
_ABSTRACT_CLASSES = (
    ("explauto.environment.environment", "Environment"),
    ("explauto.sensorimotor_model.sensorimotor_model", "SensorimotorModel"),
    ("explauto.interest_model.interest_model", "InterestModel"),
)
#: explauto modules with ``np.sort(...)`` calls that fissix's ``fix_sorted`` rewrites.
_SORT_MODULES = ("explauto.interest_model.tree", "explauto.sensorimotor_model.inverse.cma")


def check_explauto_converted() -> None:
    """Raise :class:`ExplautoCompatError` unless the imported explauto was converted like ``use_2to3``.

    An unconverted explauto 1.4.0 imports on Python 3 but misbehaves (Python-2
    ``range``, ``dict.iteritems``, ignored ``__metaclass__``...); one converted
    with fissix's ``fix_sorted`` calls ``np.sort`` without its array.
    """
    import abc

    def refuse(what: str) -> None:
        raise ExplautoCompatError(
            "explauto 1.4.0 is installed %s, so it cannot work: its sources must be converted "
            "to Python 3 at build time as its setup.py's use_2to3 did.\n%s" % (what, _INSTALL_HINT)
        )

    for module_name, class_name in _ABSTRACT_CLASSES:
        cls = getattr(importlib.import_module(module_name), class_name)
        if not isinstance(cls, abc.ABCMeta):
            refuse("without its 2to3 conversion (%s.%s is not abstract)" % (module_name, class_name))
    for module_name in _SORT_MODULES:
        if "cmp_to_key" in inspect.getsource(importlib.import_module(module_name)):
            refuse("converted with fissix's fix_sorted fixer (%s calls np.sort(key=cmp_to_key(...)))"
                   % module_name)


def is_applied() -> bool:
    """Whether :func:`apply` has completed in this process."""
    return _APPLIED


# --------------------------------------------------------------------------
# Module-local proxies
# --------------------------------------------------------------------------
_NUMPY2 = int(numpy.__version__.split(".")[0]) >= 2


def _array_copy_compat(obj: Any, *args: Any, copy: bool | None = True, **kwargs: Any) -> numpy.ndarray:
    """``numpy.array`` accepting numpy-1 ``copy=False`` ("copy only if needed")."""
    if copy is False and _NUMPY2:
        copy = None
    return numpy.array(obj, *args, copy=copy, **kwargs)


class _LinalgProxy(types.ModuleType):
    """``numpy.linalg`` plus the ``linalg.linalg`` sub-namespace numpy 2 removed."""

    def __init__(self) -> None:
        super().__init__("numpy.linalg", "explauto-bimanual proxy of numpy.linalg")
        self.linalg = numpy.linalg

    def __getattr__(self, name: str) -> Any:
        return getattr(numpy.linalg, name)


class NumpyProxy(types.ModuleType):
    """Stand-in for ``numpy`` inside one explauto module.

    It adds the aliases numpy 1.24 and 2.0 removed (``float``, ``int``,
    ``object``, ``bool``, ``NaN``, ``Inf``, ``linalg.linalg``), optionally a
    different ``array`` function, and delegates every other attribute to the
    real numpy module.

    Parameters
    ----------
    array : callable, optional
        Replacement for ``numpy.array`` (used for cma's ``copy=False`` calls).
    """

    def __init__(self, array: Callable[..., numpy.ndarray] | None = None) -> None:
        super().__init__("numpy", "explauto-bimanual proxy of numpy")
        self.float = float
        self.int = int
        self.object = object
        self.bool = bool
        self.NaN = numpy.nan
        self.Inf = numpy.inf
        self.linalg = _LinalgProxy()
        if array is not None:
            self.array = array

    def __getattr__(self, name: str) -> Any:
        return getattr(numpy, name)


class _TimeProxy(types.ModuleType):
    """``time`` plus ``time.clock`` (removed in Python 3.8) for cma.py."""

    def __init__(self) -> None:
        super().__init__("time", "explauto-bimanual proxy of time")
        self.clock = time.process_time

    def __getattr__(self, name: str) -> Any:
        return getattr(time, name)


#: explauto modules whose ``np`` global is replaced by a :class:`NumpyProxy`.
_NP_PROXY_MODULES = (
    "explauto.sensorimotor_model.forward.lwr",
    "explauto.sensorimotor_model.forward.nn",
    "explauto.sensorimotor_model.forward.wnn",
    "explauto.sensorimotor_model.inverse.nn",
    "explauto.sensorimotor_model.inverse.wnn",
    "explauto.sensorimotor_model.inverse.inverse",
    "explauto.sensorimotor_model.inverse.cma",
    "explauto.interest_model.tree",
)


# --------------------------------------------------------------------------
# Integer halving (Python-2 `/` in the mdmsds code paths)
# --------------------------------------------------------------------------
class _HalvingToFloorDiv(ast.NodeTransformer):
    """Turn ``len(...) / 2`` and ``<expr>.m_ndims / 2`` (``s_ndims``) into ``//``."""

    def __init__(self) -> None:
        self.count = 0

    @staticmethod
    def _is_halved_size(node: ast.BinOp) -> bool:
        if not (isinstance(node.op, ast.Div) and isinstance(node.right, ast.Constant)):
            return False
        if node.right.value != 2:
            return False
        left = node.left
        if isinstance(left, ast.Call) and isinstance(left.func, ast.Name) and left.func.id == "len":
            return True
        return isinstance(left, ast.Attribute) and left.attr in ("m_ndims", "s_ndims")

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        self.generic_visit(node)
        if self._is_halved_size(node):
            self.count += 1
            return ast.copy_location(ast.BinOp(left=node.left, op=ast.FloorDiv(), right=node.right), node)
        return node


def _floor_halving(cls: type, name: str, expected: int) -> None:
    """Recompile ``cls.name`` from explauto's source with integer halving.

    ``expected`` is the number of ``x/2`` size expressions explauto 1.4.0 has in
    that method; any other count means an unknown source and is an error.
    """
    func = cls.__dict__[name]
    if getattr(func, _MARK, False):
        return
    if func.__code__.co_freevars:
        raise ExplautoCompatError("cannot rewrite %s.%s: it has closure variables" % (cls.__name__, name))
    lines, first_line = inspect.getsourcelines(func)
    tree = ast.parse(textwrap.dedent("".join(lines)))
    transformer = _HalvingToFloorDiv()
    tree = ast.fix_missing_locations(transformer.visit(tree))
    if transformer.count != expected:
        raise ExplautoCompatError(
            "explauto's %s.%s does not look like the 1.4.0 release: expected %d integer "
            "halvings, found %d" % (cls.__name__, name, expected, transformer.count)
        )
    ast.increment_lineno(tree, first_line - 1)
    namespace: dict[str, Any] = {}
    exec(compile(tree, cast(str, inspect.getsourcefile(func)), "exec"), func.__globals__, namespace)
    new = namespace[name]
    new.__doc__ = func.__doc__
    new.__qualname__ = func.__qualname__
    new.__wrapped__ = func
    setattr(new, _MARK, True)
    setattr(cls, name, new)


# --------------------------------------------------------------------------
# Replacement methods
# --------------------------------------------------------------------------
def _density_image(data_x: Any, data_y: Any, res_x: int, res_y: int, width_x: float, width_y: float, bounds: Any,
                   plot: bool) -> numpy.ndarray | None:
    """Smoothed 2-D histogram density (``normed=`` became ``density=``)."""
    import scipy.ndimage

    def edges(lo: float, hi: float, res: int) -> numpy.ndarray:
        step = float(hi - lo) / res
        e: numpy.ndarray = numpy.arange(lo, hi, step)
        if e[-1] < hi - 1e-5:
            e = numpy.append(e, hi)
        return e

    bins_x = edges(bounds[0], bounds[1], res_x)
    bins_y = edges(bounds[2], bounds[3], res_y)
    hist, x_grid, y_grid = numpy.histogram2d(data_x, data_y, (bins_x, bins_y), density=True)
    kde = scipy.ndimage.gaussian_filter(hist, [width_x, width_y], order=0)
    if not plot:
        return kde
    import matplotlib.pyplot as plt

    extent = (x_grid[0], x_grid[-1], y_grid[0], y_grid[-1])
    plt.imshow(kde.T[::-1, :], extent=extent)
    plt.axis(extent)
    return None


def _gmm_interest_sample(self: Any) -> numpy.ndarray:
    """``GmmInterest.sample`` for scikit-learn's ``(X, labels)`` return value."""
    x = self.gmm_choice.sample()
    if isinstance(x, tuple):
        x = x[0]
    row = numpy.hstack(([0.0], numpy.asarray(x).flatten(), [0.0])).reshape(1, -1)
    x = self.scaler.inverse_transform(row)[0, 1:-1]
    x = numpy.maximum(x, self.bounds[0, :])
    x = numpy.minimum(x, self.bounds[1, :])
    return x.T


def _discrete_progress_sample_given_context(self: Any, c: Any, c_dims: Any, space: Any) -> int:
    """Draw a cell whose context bins equal those of ``c``, by |progress|.

    Same distribution as explauto's loop over every cell (uniform when no
    matching cell has progress), but vectorised and correct for any number of
    free dimensions. Uses explauto's own (global-numpy) random draw.
    """
    from explauto.utils import discrete_random_draw

    n_dims = len(space.cardinalities)
    c_dims = check_dims(c_dims, "c_dims", n=n_dims, owner="DiscreteProgress.sample_given_context")
    free_dims = sorted(set(range(n_dims)) - set(c_dims))
    value = numpy.zeros(n_dims)
    value[c_dims] = c
    multi_context = numpy.asarray(space.discretize(value, c_dims), dtype=numpy.int64)
    cards = tuple(int(k) for k in space.cardinalities)
    # Every cell matching the context, in C order over the free dims (the order
    # in which explauto's loop would fill its progress array).
    grids = numpy.indices(tuple(cards[d] for d in free_dims)).reshape(len(free_dims), -1)
    multi = numpy.zeros((n_dims, grids.shape[1]), dtype=numpy.int64)
    multi[c_dims, :] = multi_context[:, None]
    multi[free_dims, :] = grids
    cells = numpy.asarray(numpy.ravel_multi_index(tuple(multi), cards))
    self.w = numpy.abs(numpy.asarray(self.current_progress)[cells])
    if numpy.sum(self.w) > 0:
        self.w = self.w / numpy.sum(self.w)
    choice = int(numpy.asarray(discrete_random_draw(self.w)).ravel()[0])
    return int(cells[choice])


def _pool_settings(self: Any) -> list[Any]:
    """``ExperimentPool.settings`` without building a ragged array."""
    return [config[0] for config in self._config]


def _pool_worker(args: tuple[Any, Any, Any]) -> Any:
    """explauto's ``pool._f`` run in a pool worker, with two repairs.

    * It is a function of this package, so a spawn/forkserver child imports
      ``explauto_bimanual`` (and so this compatibility layer) before explauto.
    * With ``testcases=None`` (``same_testcases=False``) each experiment
      generates its own default testcases, as explauto's docstring promises,
      instead of failing with ``TypeError`` (explauto bug E2).
    """
    from explauto.experiment import Experiment

    settings, evaluate_indices, testcases = args
    numpy.random.seed()  # as explauto: stock models draw from numpy's global state
    if testcases is None:
        testcases = settings.default_testcases
    xp = Experiment.from_settings(settings)
    xp.evaluate_at(evaluate_indices, testcases)
    xp.run()
    return xp.log


def _wrap_bfgs_init(original: Callable[..., None]) -> Callable[..., None]:
    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        # L-BFGS-B's `disp` is deprecated in scipy 1.15 and an unknown option
        # (OptimizeWarning) from 1.18; False is scipy's default, so drop it.
        if not self.conf.get("disp", True):
            del self.conf["disp"]

    cast(Any, __init__).__wrapped__ = original
    __init__.__doc__ = original.__doc__
    setattr(__init__, _MARK, True)
    return __init__


def _cma_has_bounds(self: Any) -> bool:
    """``BoundaryHandlerBase.has_bounds`` without comparing a list of arrays to ``[None, None]``.

    cma's own test ``bounds in (None, [None, None])`` compares each bound with
    ``None`` elementwise, which raises for numpy-array bounds (``options={'bounds':
    [lower_array, upper_array]}``, as explauto's tutorials pass them).
    """
    bounds = self.bounds
    if bounds is None:
        return False
    for ib, bound in enumerate(bounds):
        if bound is not None:
            sign_ = 2 * ib - 1
            for bound_i in bound:
                if bound_i is not None and sign_ * bound_i < numpy.inf:
                    return True
    return False


def _wrap_set_x0(original: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
    def _set_x0(self: Any, x0: Any) -> Any:
        # cma compares `x0 == str(x0)`, ambiguous for an ndarray on numpy >= 1.25.
        if not isinstance(x0, str):
            x0 = numpy.asarray(x0).tolist()
        return original(self, x0)

    cast(Any, _set_x0).__wrapped__ = original
    setattr(_set_x0, _MARK, True)
    return _set_x0


def _dims_list(dims: Any) -> Any:
    """``dims`` as a list of ints when it is a sequence of integers (``range``, tuple, integer array)."""
    if isinstance(dims, (range, tuple, numpy.ndarray)):
        values = list(dims)
        if all(isinstance(d, (int, numpy.integer)) and not isinstance(d, bool) for d in values):
            return [int(d) for d in values]
    return dims


def _wrap_infer_dims(original: Callable[..., Any]) -> Callable[..., Any]:
    def infer(self: Any, in_dims: Any, out_dims: Any, x: Any) -> Any:
        # NonParametric.infer recognises its query kinds by comparing the dims with lists
        # (`in_dims == self.m_dims`), so `range(3, 5)` (the tutorials' idiom) matched none of them.
        return original(self, _dims_list(in_dims), _dims_list(out_dims), x)

    cast(Any, infer).__wrapped__ = original
    setattr(infer, _MARK, True)
    setattr(infer, _DIMS_MARK, True)
    return infer


# --------------------------------------------------------------------------
# apply()
# --------------------------------------------------------------------------
def _purge_half_imported() -> None:
    if "explauto" in sys.modules:
        return
    for name in [m for m in sys.modules if m.startswith("explauto.")]:
        del sys.modules[name]


def _import_explauto() -> types.ModuleType:
    """Import explauto with the two import-time aliases, then remove them."""
    if "explauto" in sys.modules:
        return importlib.import_module("explauto")
    _purge_half_imported()
    added: list[tuple[types.ModuleType, str]] = []
    if not hasattr(collections, "MutableMapping"):
        cast(Any, collections).MutableMapping = collections.abc.MutableMapping
        added.append((collections, "MutableMapping"))
    if "product" not in numpy.__dict__:
        cast(Any, numpy).product = numpy.prod
        added.append((numpy, "product"))
    try:
        explauto = importlib.import_module("explauto")
    except Exception:
        _purge_half_imported()
        raise
    finally:
        for module, name in added:
            try:
                delattr(module, name)
            except AttributeError:  # pragma: no cover - somebody removed it already
                pass
    return explauto


def _patch_modules() -> None:
    for name in _NP_PROXY_MODULES:
        module: Any = importlib.import_module(name)
        if not isinstance(module.__dict__.get("np"), NumpyProxy):
            array = _array_copy_compat if name.endswith(".cma") else None
            module.np = NumpyProxy(array=array)

    cma: Any = importlib.import_module("explauto.sensorimotor_model.inverse.cma")
    if not isinstance(cma.time, _TimeProxy):
        cma.time = _TimeProxy()
    cma.array = _array_copy_compat
    cma.BoundaryHandlerBase.has_bounds = _cma_has_bounds
    strategy = cma.CMAEvolutionStrategy
    if not getattr(strategy.__dict__["_set_x0"], _MARK, False):
        strategy._set_x0 = _wrap_set_x0(strategy.__dict__["_set_x0"])

    sciopt = importlib.import_module("explauto.sensorimotor_model.inverse.sciopt")
    bfgs = sciopt.BFGSInverseModel
    if not getattr(bfgs.__dict__["__init__"], _MARK, False):
        bfgs.__init__ = _wrap_bfgs_init(bfgs.__dict__["__init__"])

    # np.product is deprecated on numpy 1.25-1.26 (and gone in 2.x); config.py
    # bound the name at import.
    config: Any = importlib.import_module("explauto.utils.config")
    config.product = numpy.prod


def _patch_methods() -> None:
    from explauto.agent.agent import Agent
    from explauto.environment.context_environment import ContextEnvironment
    from explauto.evaluation.evaluation import Evaluation
    from explauto.experiment import log as log_module
    from explauto.experiment import pool as pool_module
    from explauto.experiment.log import ExperimentLog
    from explauto.experiment.pool import ExperimentPool
    from explauto.interest_model.discrete_progress import DiscreteProgress
    from explauto.interest_model.gmm_progress import GmmInterest
    from explauto.sensorimotor_model.non_parametric import NonParametric

    from explauto_bimanual import logs

    _floor_halving(ContextEnvironment, "random_dm", 1)
    _floor_halving(ContextEnvironment, "compute_sensori_effect", 2)
    _floor_halving(Agent, "choose", 6)
    _floor_halving(Agent, "produce", 3)
    _floor_halving(Agent, "perceive", 5)
    _floor_halving(Evaluation, "evaluate", 5)
    _floor_halving(NonParametric, "infer", 8)
    if not getattr(NonParametric.__dict__["infer"], _DIMS_MARK, False):
        NonParametric.infer = _wrap_infer_dims(NonParametric.__dict__["infer"])

    GmmInterest.sample = _gmm_interest_sample
    DiscreteProgress.sample_given_context = _discrete_progress_sample_given_context
    log_module.density_image = _density_image
    ExperimentLog.save = logs.save_log
    ExperimentLog.from_file = classmethod(logs.load_log)
    ExperimentPool.settings = property(_pool_settings, doc=_pool_settings.__doc__)
    pool_module._f = _pool_worker


def apply() -> types.ModuleType:
    """Repair explauto 1.4.0 in this process (idempotent, thread-safe).

    Returns
    -------
    module
        The imported ``explauto`` package.

    Raises
    ------
    ExplautoCompatError
        On an unsupported Python, or when explauto is missing, is not 1.4.0 or
        was installed without its Python-3 conversion.
    """
    global _APPLIED
    with _LOCK:
        if _APPLIED:
            return sys.modules["explauto"]
        check_python()
        check_explauto_version()
        explauto = _import_explauto()
        if not getattr(explauto, _MARK, False):
            check_explauto_converted()
            _patch_modules()
            _patch_methods()
            setattr(explauto, _MARK, True)
        _APPLIED = True
        return explauto

