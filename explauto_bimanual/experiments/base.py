"""Machinery shared by the learning algorithms: an explauto ``Experiment`` with our own step.

:class:`BimanualExperiment` subclasses ``explauto.experiment.Experiment`` so
that an ``ExperimentLog`` is filled on explauto's standard topics
(``choice``, ``inference``, ``perception``, ``motor``, ``sensori``) and
explauto's ``scatter_plot`` / ``plot_learning_curve`` work on it. On top it
provides:

* ``run(n_iter)`` with a tqdm progress bar (off when not a TTY, or with
  ``progress=False``) and an optional stop once the evaluation error falls
  under ``th_error``;
* one ``numpy.random.Generator`` (``random_state``) from which every
  component gets its own independent stream;
* checkpoints to a directory and exact resume: :meth:`checkpoint` writes every
  component's state (npz + JSON, atomically, never pickle) every
  ``checkpoint_every`` iterations; :meth:`resume` rebuilds the experiment from
  the directory's ``config.json`` and continues.

A run gives the same models and logs, bit for bit, with or without
checkpoints and when killed and resumed: the world is rebuilt from its state
(canonicalised, see ``PhysicsWorld.snapshot``) every ``canonical_every``
iterations in every run, and checkpoints are written only there. A rebuilt
world forgets Chipmunk's warm-start caches (contact and joint impulses), which
no saved state can hold, so a checkpoint taken anywhere else would make the
resumed run, or the run that wrote it, differ from one without checkpoints.

Subclasses implement ``_iteration()`` (one step of the algorithm),
``_evaluate()`` (a list of per-test errors) and ``_components()`` (the
stateful parts). Their configuration is their constructor's signature: each
parameter is kept as the attribute of its name (or one :attr:`~BimanualExperiment.param_attributes`
names), :meth:`~BimanualExperiment.get_params` reads them as scikit-learn does, and
``config.json`` holds them as JSON, so a new parameter is saved and resumed with
no other code; a folder written before a parameter existed resumes with its default.
"""

from __future__ import annotations

import contextlib
import glob
import inspect
import json
import os
import re
import sys
import threading
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from explauto.agent.agent import Agent
from explauto.experiment.experiment import Experiment

from explauto_bimanual._io import FileFormatError, atomic_write_text, file_contents, load_json, load_npz, save_npz
from explauto_bimanual._lock import FolderLock
from explauto_bimanual._validation import (
    check_int,
    check_random_state,
    check_real,
    check_rng_state,
    rng_state,
    set_rng_state,
)
from explauto_bimanual.logs import log_state, restore_log

__all__ = ["BimanualExperiment", "CheckpointError", "CheckpointWarning", "ExperimentConfigError", "NullInterestModel",
           "NullSensorimotorModel", "make_agent", "register_experiment", "spawn_seeds"]

_FORMAT = "explauto-bimanual/checkpoint"
#: Version 2: worlds whose contacts have the authors' friction (Box2D's mixing, ``PhysicsWorld.friction_mixing``).
#: A version-1 checkpoint was made in a world whose contacts had 0.09; continuing it here would change worlds
#: in mid-run, so :meth:`BimanualExperiment.resume` refuses it.
_VERSION = 2
#: Why a checkpoint of an older version is refused.
_OLD_VERSIONS = {1: "it was made before the contacts got the authors' friction (every contact of its world had "
                    "0.09, here 0.3): continuing it would change worlds in mid-run; start the run again, or resume "
                    "it with explauto-bimanual of commit ee59f04"}


class CheckpointError(RuntimeError):
    """A checkpoint directory cannot be used (another configuration, or it would overwrite a run)."""


class ExperimentConfigError(ValueError):
    """Inconsistent experiment configuration (dims, names, thresholds)."""


class CheckpointWarning(RuntimeWarning):
    """:meth:`BimanualExperiment.resume` used another checkpoint than ``latest.json`` names (it says why)."""


def check_seed(random_state: int | None, owner: str) -> int | None:
    """Experiments are reproducible from an int seed (None: a fresh seed from numpy's global generator)."""
    if random_state is not None and (isinstance(random_state, bool) or not isinstance(random_state, (int, np.integer))
                                     or random_state < 0):
        raise TypeError("The 'random_state' parameter of %s must be a non-negative int or None (experiments are "
                        "reproducible from their seed). Got %r instead." % (owner, random_state))
    return random_state


def spawn_seeds(rng: np.random.Generator, n: int) -> list[int]:
    """``n`` independent child seeds from a generator (deterministic)."""
    return [int(s) for s in rng.integers(0, 2**63 - 1, size=n)]


class BimanualExperiment(Experiment):
    """Base class of this package's experiments (see the module docstring).

    Parameters (common to every subclass)
    --------------------------------------
    random_state : int, optional
        Seed of the experiment; every component draws from its own stream
        derived from it. ``None`` draws one seed from numpy's global generator
        (so ``numpy.random.seed`` makes the run reproducible). An int is
        required for checkpointing (resume must replay the run).
    progress : bool or None, default=None
        tqdm bar: None = only on a TTY.
    checkpoint_dir : str, optional
        Where checkpoints go; with ``resume=False`` it must be empty or absent.
        ``run`` and ``checkpoint`` hold its lock (see :mod:`explauto_bimanual._lock`):
        another process writing there meanwhile gets ``FolderLockedError``.
    checkpoint_every : int, default=0
        Iterations between checkpoints (0 = never).
    th_error : float, optional
        Stop ``run`` once the mean evaluation error falls below it (the paper's
        ``while error > th_error``).
    """

    #: Name of the experiment kind in ``config.json``.
    kind = "base"
    #: Iterations between canonicalisations of the world (the only steps where checkpoints are written): a
    #: rebuild costs about a millisecond, so the fast-iterating algorithms space them further apart, and the
    #: algorithms with episodes put them at their ends.
    canonical_every = 10

    #: Constructor parameters that are not part of the experiment's identity: left out of :meth:`get_params`
    #: and ``config.json`` (:meth:`resume` passes them itself).
    runtime_params: tuple[str, ...] = ("progress", "checkpoint_dir")
    #: Constructor parameters held by an attribute of another name, ``{parameter: attribute}`` (every other
    #: parameter is the attribute of its own name).
    param_attributes: dict[str, str] = {}
    #: The constructor parameter holding the error under which :meth:`run` stops.
    stop_parameter: str = "th_error"
    #: Parameters added after runs of this class were first saved, whose default is not what those runs had:
    #: ``{parameter: the value a config.json without it was made with}`` (:meth:`resume` continues such a run
    #: with it, and a new run with the default is not taken for it).
    legacy_defaults: dict[str, Any] = {}

    def _setup_common(self, env: Any, agent: Any, random_state: int | None, progress: bool | None,
                      checkpoint_dir: str | os.PathLike | None, checkpoint_every: int, stop_error: float | None
                      ) -> None:
        """Set the parameters every experiment has and explauto's ``Experiment`` state (called by ``__init__``)."""
        owner = type(self).__name__
        if random_state is not None and not isinstance(random_state, (int, np.integer)):
            raise TypeError("The 'random_state' parameter of %s must be an int or None (experiments are "
                            "reproducible from their seed). Got %r instead." % (owner, random_state))
        self.random_state = None if random_state is None else int(random_state)
        self.rng = check_random_state(random_state, owner=owner)
        self.progress = progress
        self.checkpoint_every = check_int(checkpoint_every, "checkpoint_every", low=0, high=10**9, owner=owner)
        setattr(self, self.stop_parameter, None if stop_error is None else check_real(
            stop_error, self.stop_parameter, low=0.0, owner=owner))
        self.checkpoint_dir: str | None = None if checkpoint_dir is None else os.fspath(checkpoint_dir)
        Experiment.__init__(self, env, agent)
        self.evaluation: BimanualExperiment | None = None
        self._eval_plan: set[int] = set()
        self.current_step = 0
        self.stopped_reason: str | None = None
        if self.checkpoint_dir is not None and self.checkpoint_every and random_state is None:
            raise ExperimentConfigError("%s: checkpointing needs an int 'random_state' (resume must replay the run)"
                                        % owner)

    # ------------------------------------------------------------------ parameters
    @classmethod
    def param_names(cls) -> list[str]:
        """The constructor's parameter names, in order, without :attr:`runtime_params`."""
        names = []
        for p in list(inspect.signature(cls.__init__).parameters.values())[1:]:
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise TypeError("%s.__init__ must name each of its parameters (get_params reads them from its "
                                "signature); it has %s" % (cls.__name__, p))
            if p.name not in cls.runtime_params:
                names.append(p.name)
        return names

    def get_params(self) -> dict[str, Any]:
        """The constructor's parameters as this experiment holds them (as scikit-learn's ``get_params``).

        Each is read from the attribute of its name (or the one :attr:`param_attributes`
        maps it to), so ``type(xp)(**xp.get_params())`` builds the same experiment;
        ``config.json`` of a checkpoint directory holds them as JSON.
        """
        params = {}
        for name in self.param_names():
            attribute = self.param_attributes.get(name, name)
            try:
                params[name] = getattr(self, attribute)
            except AttributeError:
                raise AttributeError("%s.get_params: the constructor parameter %r is not stored as the attribute %r"
                                     % (type(self).__name__, name, attribute)) from None
        return params

    @classmethod
    def _with_defaults(cls, config: dict[str, Any]) -> dict[str, Any]:
        """A JSON config with the parameters it lacks at their defaults (a folder written before they existed)."""
        defaults = {}
        for name, p in inspect.signature(cls.__init__).parameters.items():
            if name in cls.param_names() and p.default is not p.empty:
                try:
                    defaults[name] = json.loads(json.dumps(p.default))
                except (TypeError, ValueError):
                    continue
        return {**defaults, **cls.legacy_defaults, **config}

    @classmethod
    def _same_document(cls, a: dict[str, Any], b: dict[str, Any]) -> bool:
        """Whether two ``config.json`` documents describe the same experiment."""
        if not (isinstance(a, dict) and isinstance(b, dict)):
            return False
        if {k: v for k, v in a.items() if k != "config"} != {k: v for k, v in b.items() if k != "config"}:
            return False
        if not (isinstance(a.get("config"), dict) and isinstance(b.get("config"), dict)):
            return False
        return cls._with_defaults(a["config"]) == cls._with_defaults(b["config"])

    # ------------------------------------------------------------------ explauto API
    def evaluate_at(self, eval_at: Sequence[int], testcases: Any = None, mode: Any = None) -> None:
        """Evaluate before the iterations in ``eval_at`` (explauto's convention).

        ``testcases`` may override the experiment's own fixed test set.
        """
        eval_at = sorted(int(t) for t in eval_at)
        self.eval_at = eval_at
        self._eval_plan = set(eval_at)
        self.log.eval_at = []  # the steps actually evaluated (for explauto's plot_learning_curve)
        if testcases is not None:
            self._set_testcases(testcases)
        self.evaluation = self  # explauto checks `evaluation is not None`
        for t in self._testcases_for_log():
            self.log.add("testcases", t)

    def evaluate(self) -> list[float]:
        """Run the evaluation now; returns the list of per-test errors (also logged)."""
        errors = [float(e) for e in self._evaluate()]
        return errors

    def run(self, n_iter: int = -1, bg: bool = False) -> BimanualExperiment:
        """Run until ``n_iter`` iterations in total have been done (resumed runs continue).

        With ``n_iter=-1``, runs to the last evaluation point. Stops early when
        ``th_error`` is set and the last evaluation's mean error is below it.
        """
        if n_iter == -1:
            if not self.eval_at:
                raise ValueError("Set n_iter or define evaluate_at.")
            n_iter = self.eval_at[-1]
        n_iter = check_int(n_iter, "n_iter", low=0, high=10**9, owner="%s.run" % type(self).__name__)
        self._running.set()
        if bg:
            self._t = threading.Thread(target=lambda: self._run(n_iter))
            self._t.start()
        else:
            self._run(n_iter)
        return self

    def _checkpoint_lock(self) -> contextlib.AbstractContextManager[Any]:
        """The lock of ``checkpoint_dir`` (nothing to lock without one)."""
        if self.checkpoint_dir is None:
            return contextlib.nullcontext()
        return FolderLock(self.checkpoint_dir, name="checkpoint_dir", owner=type(self).__name__)

    def _run(self, n_iter: int) -> None:
        with self._checkpoint_lock():
            self._run_locked(n_iter)

    def _run_locked(self, n_iter: int) -> None:
        from tqdm import tqdm

        self._prepare_checkpoint_dir()
        disable = (not sys.stderr.isatty()) if self.progress is None else (not self.progress)
        with tqdm(total=n_iter, initial=min(self.current_step, n_iter), desc=type(self).__name__, unit="it",
                  disable=disable, leave=False) as bar:
            while self.current_step < n_iter and self._running.is_set():
                self._step()
                bar.update(1)
                if self.log.eval_errors:
                    bar.set_postfix(error="%.3f" % np.mean(self.log.eval_errors[-1]), refresh=False)
                if self.checkpoint_dir and self.checkpoint_every and self._checkpoint_due(self.current_step):
                    self.checkpoint()
                stop_error = getattr(self, self.stop_parameter)
                if stop_error is not None and self.log.eval_errors and np.mean(self.log.eval_errors[-1]) < stop_error:
                    self.stopped_reason = "th_error"
                    break
        self._running.clear()

    def _due_for_evaluation(self, step: int) -> bool:
        every = getattr(self, "eval_every", 0)
        return step in self._eval_plan or bool(every and (step - 1) % every == 0)

    def _step(self) -> None:
        self.current_step += 1
        if self.evaluation is not None and self._due_for_evaluation(self.current_step):
            self.log.eval_errors.append(self.evaluate())
            self.log.eval_at.append(self.current_step)
        self.notifications.queue.clear()
        self._iteration()
        self._update_logs()
        if self.current_step % self.canonical_every == 0:
            self._canonicalize()

    def _checkpoint_due(self, step: int) -> bool:
        """Checkpoints go at the first canonical step at or after each multiple of ``checkpoint_every``."""
        every, canonical = self.checkpoint_every, self.canonical_every
        return step % canonical == 0 and step // every > (step - canonical) // every

    def _canonicalize(self) -> None:
        """Rebuild every world the run continues from out of its own state (see the module docstring)."""
        robot = getattr(self, "robot", None)
        if robot is not None:
            robot.snapshot()

    # ------------------------------------------------------------------ to implement
    def _iteration(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _evaluate(self) -> list[float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _components(self) -> dict[str, Any]:
        """name -> object with ``get_state() -> (arrays, meta)`` and ``set_state(arrays, meta)``."""
        return {}

    def _set_testcases(self, testcases: Any) -> None:
        raise ExperimentConfigError("%s builds its own test set; custom testcases are not supported"
                                    % type(self).__name__)

    def _testcases_for_log(self) -> list[np.ndarray]:
        return []

    # ------------------------------------------------------------------ logging helpers
    def _emit(self, choice: npt.ArrayLike, inference: npt.ArrayLike, perception: npt.ArrayLike, motor: npt.ArrayLike,
              sensori: npt.ArrayLike) -> None:
        """Log one iteration on explauto's standard topics."""
        ag, env = self.ag, self.env
        ag.emit("choice", np.array(choice, dtype=float))
        ag.emit("inference", np.array(inference, dtype=float))
        ag.emit("perception", np.array(perception, dtype=float))
        env.emit("motor", np.array(motor, dtype=float))
        env.emit("sensori", np.array(sensori, dtype=float))

    # ------------------------------------------------------------------ checkpoints
    def _config_document(self) -> dict[str, Any]:
        """``config.json``'s contents: the experiment's kind, class and :meth:`get_params` as JSON."""
        config = {}
        for name, value in self.get_params().items():
            try:
                config[name] = json.loads(json.dumps(value))
            except (TypeError, ValueError):
                raise ExperimentConfigError("%s cannot write checkpoints: its parameter %r is %.100r, not a JSON "
                                            "value (resume rebuilds the experiment from config.json)"
                                            % (type(self).__name__, name, value)) from None
        return {"kind": self.kind, "class": type(self).__name__, "config": config}

    def _prepare_checkpoint_dir(self) -> None:
        d = self.checkpoint_dir
        if d is None:
            return
        os.makedirs(d, exist_ok=True)
        path = os.path.join(d, "config.json")
        doc = self._config_document()
        if os.path.exists(path):
            existing = load_json(path, what="a checkpoint configuration (config.json)")
            if not self._same_document(existing, doc):
                raise CheckpointError("checkpoint directory %r holds another configuration (%s %s); refusing to "
                                      "write there" % (d, existing.get("class"), existing.get("config")))
            if self.current_step == 0 and self._checkpoints():
                raise CheckpointError("checkpoint directory %r already holds checkpoints of this configuration; "
                                      "use %s.resume(%r) to continue, or another directory"
                                      % (d, type(self).__name__, d))
        else:
            atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=True))

    def _checkpoints(self) -> list[str]:
        assert self.checkpoint_dir is not None  # called only with a checkpoint directory
        return sorted(glob.glob(os.path.join(self.checkpoint_dir, "ckpt-*.npz")))

    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Every component's state plus the experiment's counters, generator and log."""
        arrays: dict[str, np.ndarray] = {}
        meta: dict[str, Any] = {"components": {}}
        for name, comp in self._components().items():
            a, m = comp.get_state()
            for k, v in a.items():
                arrays["%s/%s" % (name, k)] = v
            meta["components"][name] = m
        meta["current_step"] = self.current_step
        meta["rng"] = rng_state(self.rng)
        meta["extra"] = self._extra_state()
        log_arrays, log_meta = log_state(self.log)
        arrays.update({"log/" + k: v for k, v in log_arrays.items()})
        meta["log"] = log_meta
        return arrays, meta

    def set_state(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        """Restore :meth:`get_state`'s output (what :meth:`resume` does with a checkpoint).

        The counters, generator state and component records are checked
        first; a component refusing its state leaves the experiment partly
        restored (``resume`` then discards it and tries an older checkpoint).
        """
        owner = "%s.set_state" % type(self).__name__
        if not isinstance(meta, dict) or not all(isinstance(meta.get(k), dict) for k in ("components", "rng", "log")):
            raise ValueError("%s: meta must be a dict with 'components', 'rng' and 'log' records. Got %.200r instead."
                             % (owner, meta))
        step = meta.get("current_step")
        if isinstance(step, bool) or not isinstance(step, int) or step < 0:
            raise ValueError("%s: 'current_step' must be a non-negative int. Got %.100r instead." % (owner, step))
        missing = [name for name in self._components() if not isinstance(meta["components"].get(name), dict)]
        if missing:
            raise ValueError("%s: meta has no component record for %s" % (owner, missing))
        check_rng_state(meta["rng"], self.rng, "rng", owner)
        for name, comp in self._components().items():
            prefix = name + "/"
            comp.set_state({k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)},
                           meta["components"][name])
        self.current_step = int(meta["current_step"])
        set_rng_state(self.rng, meta["rng"], "rng", owner)
        self._load_extra_state(meta["extra"])
        restore_log(self.log, {k[4:]: v for k, v in arrays.items() if k.startswith("log/")}, meta["log"])

    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _load_extra_state(self, extra: dict[str, Any]) -> None:
        pass

    def checkpoint(self, directory: str | os.PathLike | None = None) -> str:
        """Write a checkpoint now (to ``directory`` or ``checkpoint_dir``); returns its path.

        ``run`` writes them only at the canonical steps (every ``canonical_every``
        iterations); a checkpoint written by hand at another step canonicalises
        the world there, so the run then differs from one without it.

        The world is canonicalised first (the run continues from exactly the
        saved state). The two most recent checkpoints are kept.
        """
        if directory is not None:
            self.checkpoint_dir = os.fspath(directory)
        if self.checkpoint_dir is None:
            raise CheckpointError("no checkpoint directory: pass checkpoint_dir= or directory=")
        with self._checkpoint_lock():
            return self._write_checkpoint()

    def _write_checkpoint(self) -> str:
        assert self.checkpoint_dir is not None  # checkpoint() checked it
        self._prepare_checkpoint_dir()
        arrays, meta = self.get_state()
        meta["config_document"] = self._config_document()  # resume checks config.json against it
        path = os.path.join(self.checkpoint_dir, "ckpt-%09d.npz" % self.current_step)
        save_npz(path, arrays, meta, fmt=_FORMAT, version=_VERSION)
        atomic_write_text(os.path.join(self.checkpoint_dir, "latest.json"),
                          json.dumps({"checkpoint": os.path.basename(path), "step": self.current_step}))
        for old in self._checkpoints()[:-2]:
            os.unlink(old)
        return path

    @classmethod
    def resume(cls, checkpoint_dir: str | os.PathLike, progress: bool | None = None) -> BimanualExperiment:
        """Rebuild an experiment from ``checkpoint_dir`` and its latest checkpoint, ready to ``run`` on.

        The checkpoint ``latest.json`` names is used; if it (or ``latest.json``)
        is missing or damaged, the newest other valid checkpoint is, with a
        :class:`CheckpointWarning` naming the files. A directory with
        checkpoints none of which is usable raises :class:`FileFormatError`
        (a run is never silently restarted at step 0); one with a
        ``config.json`` but no checkpoint and no ``latest.json`` (a run stopped
        before its first checkpoint) starts at step 0.
        """
        d = os.fspath(checkpoint_dir)
        cfg_path = os.path.join(d, "config.json")
        if not os.path.exists(cfg_path):
            raise CheckpointError("%r is not a checkpoint directory (no config.json)" % d)
        doc = load_json(cfg_path, what="a checkpoint configuration (config.json)")
        target = _EXPERIMENTS.get(doc["class"]) if isinstance(doc.get("class"), str) else None
        if target is None or (cls is not BimanualExperiment and not issubclass(target, cls)):
            raise CheckpointError("%r holds a %.100s experiment, not a %s" % (d, doc.get("class"), cls.__name__))
        if not isinstance(doc.get("config"), dict):
            raise FileFormatError("%r: its 'config' record must be a JSON object; got %.100r" % (cfg_path,
                                                                                                doc.get("config")))
        config = {**target.legacy_defaults, **doc["config"]}
        config["checkpoint_dir"] = d
        config["progress"] = progress

        def build() -> BimanualExperiment:
            with file_contents(cfg_path, "checkpoint configuration"):
                return target(**config)

        named, why = _latest_checkpoint(d)
        found = sorted((f for f in os.listdir(d) if _CKPT_NAME.fullmatch(f)), reverse=True)
        candidates = ([named] if named else []) + [f for f in found if f != named]
        if not candidates:
            if why is not None and os.path.exists(os.path.join(d, "latest.json")):
                raise FileFormatError("%r: %s, and there is no checkpoint to resume from" % (d, why))
            return build()  # a run stopped before its first checkpoint
        failures = []
        for name in candidates:
            path = os.path.join(d, name)
            xp = build()
            try:
                arrays, meta = load_npz(path, fmt=_FORMAT, version=_VERSION)
                if not target._same_document(meta.get("config_document", doc), doc):
                    raise FileFormatError("%r was written by another configuration than %r holds (%.200r)"
                                          % (path, cfg_path, meta.get("config_document")))
                with file_contents(path, "checkpoint"):
                    xp.set_state(arrays, meta)
            except (FileFormatError, FileNotFoundError) as exc:
                failures.append("%s (%s)" % (name, exc))
                continue
            if failures or why is not None:
                warnings.warn("%r: resumed from %s: %s" % (d, name, "; ".join(
                    ([why] if why is not None else []) + ["checkpoint %s is unusable" % f for f in failures])),
                    CheckpointWarning, stacklevel=2)
            return xp
        old = {_old_version(os.path.join(d, name)) for name in candidates}
        if len(old) == 1 and None not in old:
            version = old.pop()
            assert version is not None
            raise CheckpointError("%r: its checkpoints are version %d, and %s" % (d, version, _OLD_VERSIONS[version]))
        raise FileFormatError("%r: no usable checkpoint (%s)" % (d, "; ".join(([why] if why else []) + failures)))


def _old_version(path: str) -> int | None:
    """The version of :data:`_OLD_VERSIONS` the checkpoint file ``path`` is, or None."""
    for version in _OLD_VERSIONS:
        try:
            load_npz(path, fmt=_FORMAT, version=version)
        except FileFormatError:
            continue
        return version
    return None


_CKPT_NAME = re.compile(r"ckpt-[0-9]{9}\.npz")


def _latest_checkpoint(d: str) -> tuple[str | None, str | None]:
    """``(name, None)`` for the checkpoint ``latest.json`` names, or ``(None, why)`` when it names none usable."""
    latest = os.path.join(d, "latest.json")
    if not os.path.exists(latest):
        return None, "latest.json is missing"
    try:
        doc = load_json(latest, what="a latest-checkpoint record (latest.json)")
    except FileFormatError as exc:
        return None, "latest.json is damaged (%s)" % exc
    name = doc.get("checkpoint")
    if not isinstance(name, str) or not _CKPT_NAME.fullmatch(name):  # (also: no path outside the directory)
        return None, "latest.json names no checkpoint file (%.100r)" % (name,)
    if not os.path.exists(os.path.join(d, name)):
        return None, "latest.json names %s, which is missing" % name
    return name, None


_EXPERIMENTS: dict[str, type[BimanualExperiment]] = {}


def register_experiment(cls: type[BimanualExperiment]) -> type[BimanualExperiment]:
    """Make ``cls`` resumable by name from a checkpoint directory."""
    _EXPERIMENTS[cls.__name__] = cls
    return cls


def make_agent(conf: Any, sm_model: Any, im_model: Any) -> Agent:
    """An explauto Agent holding the experiment's main models (for explauto's logs and tools)."""
    return Agent(conf, sm_model, im_model)


class NullSensorimotorModel:
    """The sensorimotor model of the explauto Agent of an experiment that learns in its own components."""

    def __init__(self, conf: Any) -> None:
        self.conf = conf
        self.mode = "exploit"

    def infer(self, in_dims: Sequence[int], out_dims: Sequence[int], x: Any) -> Any:  # pragma: no cover
        raise ExperimentConfigError("this experiment's agent has no sensorimotor model of its own")

    def update(self, m: Any, s: Any) -> None:  # pragma: no cover
        pass


class NullInterestModel:
    """The interest model of the explauto Agent of an experiment that chooses its goals itself."""

    def __init__(self, expl_dims: Sequence[int]) -> None:
        self.expl_dims = list(expl_dims)

    def sample(self) -> Any:  # pragma: no cover
        raise ExperimentConfigError("this experiment's agent has no interest model of its own")

    def update(self, xy: Any, ms: Any) -> None:  # pragma: no cover
        pass
