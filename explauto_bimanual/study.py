"""The whole study of the paper, reproducibly: ``explauto-bimanual study --scale tiny|quick|paper --out DIR``.

:class:`Study` owns the output folder (its lock, ``study.json``, resume) and runs the
stages of :mod:`explauto_bimanual.stages`, each resumable (the experiments inside
checkpoint as they run, a finished part of a stage leaves
``stages/<name>/parts/<part>.json``, a finished stage ``stages/<name>/done.json``).
The stages' parts are jobs of a graph (:mod:`explauto_bimanual.jobs`) that runs on
``n_jobs`` processes; the results do not depend on ``n_jobs``.
Then it writes ``metrics.json`` and has :mod:`explauto_bimanual.reporting` draw the
figures and write ``report.md`` (our numbers next to the paper's) from the folder.
"""

from __future__ import annotations

import functools
import json
import os
import time
import weakref
from collections.abc import Sequence
from typing import Any

from explauto_bimanual._io import atomic_write_text, load_json
from explauto_bimanual._lock import FolderLock, clear_folder, folder_entries
from explauto_bimanual._validation import check_choice, check_int
from explauto_bimanual.jobs import Job, effective_n_jobs, run_jobs
from explauto_bimanual.stages import (
    STAGES,
    StageContext,
    load_part,
    part_cost,
    part_deps,
    run_part,
    stage_parts,
    to_json,
)

__all__ = ["OBJECTS", "SCALES", "STAGES", "Study", "StudyDirectoryError", "code_fingerprint", "run_study"]

#: Sizes of each stage per scale.
SCALES: dict[str, dict[str, Any]] = {
    "tiny": dict(cgb=40, cgb_arm=120, agb=30, ebl={"box": 60, "circle": 30, "triangle": 30}, pusher=50,
                 bbb={"box": 24, "circle": 12, "triangle": 12}, task_targets=2, task_actions=8, oracle_targets=1,
                 task_controllers=("guided", "scripted", "oracle"),
                 transfer_cgb=40, transfer_ebl=30, eval_every=10, n_tests=5, ebl_tests=60, probes=8,
                 reacher_samples=2000, checkpoint_every=20),
    "quick": dict(cgb=500, cgb_arm=1200, agb=300, ebl={"box": 500, "circle": 250, "triangle": 250}, pusher=300,
                  bbb={"box": 250, "circle": 250, "triangle": 250}, task_targets=20, task_actions=40,
                  oracle_targets=5, task_controllers=("guided",), transfer_cgb=400, transfer_ebl=200, eval_every=25,
                  n_tests=20, ebl_tests=300,
                  probes=20, reacher_samples=6000, checkpoint_every=100),
    "paper": dict(cgb=2500, cgb_arm=2500, agb=2500, ebl={"box": 6500, "circle": 1500, "triangle": 1500},
                  pusher=1000, bbb={"box": 5700, "circle": 1500, "triangle": 1500}, task_targets=50,
                  task_actions=40, oracle_targets=10, task_controllers=("guided", "scripted", "oracle"),
                  transfer_cgb=2500, transfer_ebl=1000, eval_every=5, n_tests=5,
                  ebl_tests=500, probes=20, reacher_samples=6000, checkpoint_every=250),
}

OBJECTS = ("box", "circle", "triangle")

_IDENTITY = ("scale", "seed", "objects", "bbb_delta", "n_neighbors")


class StudyDirectoryError(RuntimeError):
    """The output directory holds another run's results."""


class Study:
    """The study in ``out`` at ``scale`` with ``seed`` (see the module docstring).

    Parameters
    ----------
    out : str
        Output directory.
    scale : {'tiny', 'quick', 'paper'}
    seed : int
    resume : bool
        Continue a run found in ``out`` (same scale and seed, made by the same
        code: see :func:`code_fingerprint`).
    force : bool
        Delete whatever ``out`` holds first.
    objects : sequence of {'box', 'circle', 'triangle'}
    bbb_delta : {'grasp_region', 'workspace'}
        Delta maps of Behaviour-Based Babbling: learned by Context Goal Babbling
        around reflex grasps (default), or stage 1's whole-workspace per-arm maps.
    n_neighbors : int, default=3
        Neighbours averaged by the object maps of event-based learning (explauto's
        ``nearest_neighbor`` uses 1; single events are noisy, see docs/fidelity.md).
    progress : bool or None
        tqdm bars (None: on a TTY).
    n_jobs : int or None, default=None
        Processes the stages' parts run on (None: one, here; -1: every core);
        see :mod:`explauto_bimanual.jobs`. The results are the same for any value.
    restart_stale : bool, default=False
        When resuming a run made by other code, start again instead of
        raising :class:`StudyDirectoryError` (``make demo`` does this).

    The study holds the lock of ``out`` (see :mod:`explauto_bimanual._lock`)
    from construction until :meth:`close` (or until it is garbage collected):
    another process using ``out`` meanwhile gets ``FolderLockedError``.
    """

    def __init__(self, out: str | os.PathLike, scale: str = "quick", seed: int = 0, resume: bool = False,
                 force: bool = False, progress: bool | None = None, objects: Sequence[str] = OBJECTS,
                 bbb_delta: str = "grasp_region", n_neighbors: int = 3, restart_stale: bool = False,
                 n_jobs: int | None = None) -> None:
        self.scale = check_choice(scale, "scale", tuple(SCALES), owner="Study")
        self.seed = check_int(seed, "seed", low=0, high=2**31 - 1, owner="Study")
        self.out = os.fspath(out)
        self.cfg = dict(SCALES[self.scale])
        self.progress = progress
        self.objects = tuple(check_choice(o, "objects", OBJECTS, owner="Study") for o in objects)
        if not self.objects or len(set(self.objects)) != len(self.objects):
            raise ValueError("Study: objects=%r must be distinct names among %s" % (objects, OBJECTS))
        self.bbb_delta = check_choice(bbb_delta, "bbb_delta", ("grasp_region", "workspace"), owner="Study")
        self.n_neighbors = check_int(n_neighbors, "n_neighbors", low=1, high=100, owner="Study")
        self.n_jobs = effective_n_jobs(n_jobs)
        self.metrics: dict[str, Any] = {}
        self.timings: dict[str, float] = {}
        lock = FolderLock(self.out, name="out", owner="Study").acquire()
        try:
            self._prepare(resume, force, restart_stale)
        except BaseException:
            lock.discard()  # a refused folder is left as it was found
            raise
        self._unlock = weakref.finalize(self, lock.release)

    def close(self) -> None:
        """Release the lock of the output directory (idempotent)."""
        self._unlock()

    def __enter__(self) -> Study:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ directory
    def _doc(self) -> dict[str, Any]:
        from explauto_bimanual._version import __version__

        return {"study": "explauto-bimanual", "scale": self.scale, "seed": self.seed, "objects": list(self.objects),
                "bbb_delta": self.bbb_delta, "n_neighbors": self.n_neighbors, "version": __version__,
                "code": code_fingerprint()}

    def _prepare(self, resume: bool, force: bool, restart_stale: bool = False) -> None:
        path = os.path.join(self.out, "study.json")
        if folder_entries(self.out):
            if force:
                clear_folder(self.out)
            elif not os.path.exists(path):
                raise StudyDirectoryError("%r is not empty and holds no study; refusing to write there (use "
                                          "--force to replace its contents)" % self.out)
            else:
                existing = load_json(path, what="a study record (study.json)")
                if {k: existing.get(k) for k in _IDENTITY} != {k: self._doc()[k] for k in _IDENTITY}:
                    raise StudyDirectoryError("%r holds another run (scale %r, seed %r); use --force to replace it"
                                              % (self.out, existing.get("scale"), existing.get("seed")))
                if not resume:
                    raise StudyDirectoryError("%r already holds this study's results; use --resume to continue it "
                                              "or --force to start again" % self.out)
                if existing.get("code") != code_fingerprint():
                    if not restart_stale:
                        raise StudyDirectoryError(
                            "%r holds results of other code (fingerprint %s, this code %s): resuming would mix "
                            "them; use --force to start again" % (self.out, existing.get("code"), code_fingerprint()))
                    clear_folder(self.out)
        os.makedirs(self.out, exist_ok=True)
        os.makedirs(self.path("figures"), exist_ok=True)
        atomic_write_text(path, json.dumps(self._doc(), indent=2))

    def path(self, *parts: str) -> str:
        """The path of ``parts`` inside the output directory."""
        return os.path.join(self.out, *parts)

    def stage_dir(self, name: str) -> str:
        """``stages/<name>`` of the output directory, created if absent: where stage ``name`` saves."""
        return self.context().stage_dir(name)

    def context(self, progress: bool | None = None) -> StageContext:
        """What the stages need of this study (:class:`~explauto_bimanual.stages.StageContext`)."""
        return StageContext(self.out, self.scale, self.seed, dict(self.cfg), self.objects, self.bbb_delta,
                            self.n_neighbors, self.progress if progress is None else progress)

    def _done(self, name: str) -> bool:
        return os.path.exists(os.path.join(self.stage_dir(name), "done.json"))

    def _load_metrics(self, name: str) -> dict[str, Any]:
        return load_json(os.path.join(self.stage_dir(name), "done.json"), what="a stage's metrics (done.json)")

    # ------------------------------------------------------------------ run
    def jobs(self, stages: Sequence[str] = STAGES, key: Any = None) -> list[Job]:
        """The parts of ``stages`` still to run, as jobs (keys ``(key, stage, part)``).

        In worker processes the experiments show no progress bars of their own.
        """
        ctx = self.context(progress=False if self.n_jobs > 1 else None)
        out = []
        for name in stages:
            if self._done(name):
                continue
            for part in stage_parts(ctx, name):
                if load_part(ctx, name, part) is None:
                    deps = tuple((key, n, p) for n, p in part_deps(ctx, name, part) if n in stages)
                    out.append(Job((key, name, part), functools.partial(run_part, ctx, name, part), deps,
                                   part_cost(ctx, name, part)))
        return out

    def collect(self, stages: Sequence[str] = STAGES) -> None:
        """Merge the finished parts of ``stages`` into ``stages/<name>/done.json`` and :attr:`metrics`.

        A stage's ``seconds`` are its parts' (the work, whichever processes did it).
        """
        ctx = self.context()
        for name in stages:
            if not self._done(name):
                metrics: dict[str, Any] = {}
                seconds = 0.0
                for part in stage_parts(ctx, name):
                    record = load_part(ctx, name, part)
                    if record is None:
                        raise RuntimeError("Study: part %r of stage %r has not run" % (part, name))
                    metrics.update(record["metrics"])
                    seconds += float(record["seconds"])
                metrics["seconds"] = seconds
                atomic_write_text(os.path.join(self.stage_dir(name), "done.json"),
                                  json.dumps(metrics, indent=2, default=to_json))
            self.metrics[name] = self._load_metrics(name)
            self.timings[name] = self.metrics[name].get("seconds", 0.0)

    def run(self, stages: Sequence[str] = STAGES) -> str:
        """Run (or resume) the stages on :attr:`n_jobs` processes, then write the report. Returns the report path."""
        from tqdm import tqdm

        stages = [check_choice(s, "stages", STAGES, owner="Study.run") for s in stages]
        t_all = time.perf_counter()
        disable = None if self.progress is None else not self.progress
        jobs = self.jobs(stages)
        with tqdm(total=len(jobs), desc="study (%s)" % self.scale, unit="job", disable=disable) as bar:
            def done(job: Job, _: Any) -> None:
                bar.set_postfix_str("%s/%s" % job.key[1:])
                bar.update()
            run_jobs(jobs, self.n_jobs, on_done=done)
        self.collect(stages)
        self.metrics["total_seconds_this_run"] = time.perf_counter() - t_all
        return self.write_report()

    # ------------------------------------------------------------------ report
    def write_report(self) -> str:
        """Write ``metrics.json``, then the figures and ``report.md`` (by :mod:`~explauto_bimanual.reporting`,
        from the folder); returns the report's path."""
        from explauto_bimanual import reporting

        self.write_metrics()
        reporting.make_figures(self.out)
        return reporting.write_report(self.out)

    def write_metrics(self) -> None:
        """Write ``metrics.json``: every stage's metrics, the stage times and the paper's numbers."""
        from explauto_bimanual import reporting

        metrics = dict(self.metrics)
        metrics["scale"], metrics["seed"], metrics["objects"] = self.scale, self.seed, list(self.objects)
        metrics["stage_seconds"] = self.timings
        metrics["n_jobs"] = self.n_jobs
        metrics["paper"] = reporting.PAPER
        atomic_write_text(self.path("metrics.json"), json.dumps(metrics, indent=2, default=to_json))


def run_study(out: str | os.PathLike, scale: str = "quick", seed: int = 0, resume: bool = False,
              force: bool = False, progress: bool | None = None, objects: Sequence[str] = OBJECTS,
              restart_stale: bool = False, n_jobs: int | None = None) -> str:
    """Run the study; returns the path of ``report.md``."""
    with Study(out, scale, seed, resume=resume, force=force, progress=progress, objects=objects,
               restart_stale=restart_stale, n_jobs=n_jobs) as study:
        return study.run()


def code_fingerprint() -> str:
    """SHA-256 (first 16 hex digits) of this package's Python sources, by relative path and content.

    A study directory records it, so that resuming never mixes results of
    different code (a changed controller changes every trajectory).
    """
    global _FINGERPRINT
    if _FINGERPRINT is None:
        import hashlib

        root = os.path.dirname(os.path.abspath(__file__))
        h = hashlib.sha256()
        for dirpath, dirnames, filenames in os.walk(root):
            dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
            for name in sorted(filenames):
                if name.endswith(".py"):
                    path = os.path.join(dirpath, name)
                    h.update(os.path.relpath(path, root).replace(os.sep, "/").encode() + b"\0")
                    with open(path, "rb") as f:
                        h.update(f.read() + b"\0")
        _FINGERPRINT = h.hexdigest()[:16]
    return _FINGERPRINT


_FINGERPRINT: str | None = None
