"""Command-line interface: ``explauto-bimanual <command> ...``.

Commands:

* ``study`` -- the whole pipeline of the paper at a scale (``tiny``, ``quick``, ``paper``);
* ``demo`` -- the study at ``quick`` scale into ``demo-output`` (what ``make demo`` runs);
* ``sweep`` -- seeds x configurations of one algorithm in parallel (joblib, or a Dask cluster);
* ``view`` -- random delta babbling in a pygame window (or off-screen with ``--headless``).

Errors made by the user (bad arguments, a folder holding another run or in use by
another process, a damaged file, a path that cannot be written) are one line on
stderr, ``explauto-bimanual: error: ...``, with exit status 2; Ctrl-C is one line
with status 130 and leaves the folder resumable; anything else is a bug and
shows its traceback (status 1).
"""

from __future__ import annotations

import _thread
import argparse
import contextlib
import errno
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn

__all__ = ["build_parser", "main"]

PROG = "explauto-bimanual"


class _UserError(Exception):
    """A user error found by a command (printed as one line, status 2)."""


@contextlib.contextmanager
def _validating() -> Iterator[None]:
    """ValueError/TypeError raised inside are the library's validation of the user's input."""
    try:
        yield
    except (ValueError, TypeError) as exc:
        raise _UserError(str(exc)) from None


def _progress(args: argparse.Namespace) -> bool | None:
    return False if args.no_progress else None


def _cmd_study(args: argparse.Namespace) -> int:
    from explauto_bimanual.study import Study

    if args.seeds is not None:
        return _cmd_study_seeds(args)
    with _validating():  # construction validates the arguments and the folder
        study = Study(args.out, scale=args.scale, seed=args.seed, resume=args.resume, force=args.force,
                      progress=_progress(args), objects=tuple(args.objects), n_jobs=args.n_jobs)
    with study:  # a ValueError while running is a bug, not the user's
        report = study.run()
    print("Study finished (scale %s, seed %d). Report: %s" % (args.scale, args.seed, report))
    return 0


def _cmd_study_seeds(args: argparse.Namespace) -> int:
    from explauto_bimanual.multiseed import run_seeds
    from explauto_bimanual.study import StudyDirectoryError

    try:
        summary = run_seeds(args.out, scale=args.scale, seeds=args.seeds, n_jobs=args.n_jobs, resume=args.resume,
                            force=args.force, objects=tuple(args.objects), scheduler=args.scheduler)
    except StudyDirectoryError as exc:
        raise _UserError(str(exc)) from None
    print("Study finished (scale %s, seeds %s). Summary: %s (and summary.json beside it)"
          % (args.scale, ",".join(map(str, args.seeds)), summary))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from explauto_bimanual.study import Study

    with _validating():
        study = Study(args.out, scale=args.scale, seed=args.seed, resume=True, force=args.force,
                      progress=_progress(args), restart_stale=True, n_jobs=args.n_jobs)
    with study:
        report = study.run()
    print("Demo finished. Report: %s (figures in %s/figures)" % (report, args.out))
    return 0


def _parse_params(items: Sequence[str] | None) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError("--param %r: expected KEY=VALUE (VALUE as JSON, e.g. eval_every=20 or "
                             "evaluation='\"context\"')" % item)
        key, value = item.split("=", 1)
        if not key.isidentifier():
            raise ValueError("--param %r: KEY must be a parameter name, e.g. eval_every=20" % item)
        if key in params:
            raise ValueError("--param %r: %s is given twice" % (item, key))
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value  # a bare string
    return params


def _cmd_sweep(args: argparse.Namespace) -> int:
    from explauto_bimanual.sweep import run_sweep

    # every ValueError/TypeError is the user's here: --param values reach the experiments' own
    # validation only in the worker processes
    with _validating():
        summary = run_sweep(args.out, args.algorithm, args.configs, args.seeds, args.n_iter,
                            params=_parse_params(args.param), n_jobs=args.n_jobs, scheduler=args.scheduler,
                            connect_timeout=args.connect_timeout, resume=args.resume, force=args.force,
                            progress=_progress(args))
    for config, s in summary.items():
        if s["final_error_mean"] is None:
            print("%-14s no evaluations" % config)
        else:
            print("%-14s final error %.4f +- %.4f (95%% CI, %d seeds)" % (config, s["final_error_mean"],
                                                                      s["final_error_ci95"], len(s["seeds"])))
    print("Sweep results: %s/sweep.json, %s/sweep.png" % (args.out, args.out))
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    import numpy as np

    from explauto_bimanual.environments import BimanualTorso, MobilePusher
    from explauto_bimanual.environments.viewer import LiveViewer, ViewerUnavailableError

    if not args.headless and not _display_available():
        raise _UserError("view: no display to open a window on (DISPLAY and WAYLAND_DISPLAY are unset); pass "
                         "--headless to draw off-screen (with --save PNG to keep the last frame)")
    obj = None if args.object == "none" else args.object
    with _validating():
        robot: MobilePusher | BimanualTorso
        if args.robot == "pusher":
            robot = MobilePusher(obj=obj or "box")
        else:
            robot = BimanualTorso(obj=obj)
        rng = np.random.default_rng(args.seed)
        n_dm = 2 if isinstance(robot, MobilePusher) else robot.n_joints
        try:
            viewer = LiveViewer(robot, real_time=None if args.speed <= 0 else args.speed, headless=args.headless)
        except ViewerUnavailableError as exc:
            raise _UserError(str(exc)) from None
    with viewer:
        for _ in range(args.commands):
            robot.delta(rng.uniform(-1.0, 1.0, n_dm))
            if viewer.closed:
                break
        if args.save:
            try:
                viewer.save(args.save)
            except OSError as exc:  # the user's path
                raise _UserError("--save %r: cannot write it (%s)" % (args.save, _os_message(exc))) from None
            print("last frame: %s" % args.save)
        print("%d frames of %d random delta commands" % (viewer.frames, args.commands))
    return 0


def _display_available() -> bool:
    """Whether SDL can open a real window here (X11 or Wayland on Linux; always on macOS and Windows)."""
    if sys.platform in ("win32", "darwin"):
        return True
    driver = os.environ.get("SDL_VIDEODRIVER", "").strip().lower()
    if driver:
        return driver not in ("dummy", "offscreen")
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


# ---------------------------------------------------------------------- argument types
MAX_SEED = 2**31 - 1


def _int_in(low: int, high: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError("expected an integer in [%d, %d], got %r" % (low, high, text)) from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError("expected an integer in [%d, %d], got %r" % (low, high, text))
        return value
    return parse


def _n_jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not (value == -1 or 1 <= value <= 4096):
        raise argparse.ArgumentTypeError("expected -1 (all cores) or a number of processes in [1, 4096], got %r"
                                         % text)
    return value


def _real_in(low: float, high: float, low_inclusive: bool = True) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = math.isfinite(value) and (value >= low if low_inclusive else value > low) and value <= high
        if not ok:
            raise argparse.ArgumentTypeError("expected a number in %s%g, %g], got %r"
                                             % ("[" if low_inclusive else "(", low, high, text))
        return value
    return parse


def _nonempty(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a non-empty value, got %r" % text)
    return text


def _out_dir(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a folder path, got the empty string %r" % text)
    if os.path.exists(text) and not os.path.isdir(text):
        raise argparse.ArgumentTypeError("%r is a file; expected a folder (absent, empty or holding a run)" % text)
    return text


def _png_path(text: str) -> str:
    if not text.strip() or not text.lower().endswith(".png"):
        raise argparse.ArgumentTypeError("expected a path ending in .png, got %r" % text)
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError("%r is a folder; expected a PNG file path" % text)
    parent = os.path.dirname(os.path.abspath(text))
    while not os.path.exists(parent):  # the closest existing ancestor must be a writable folder
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent) or not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError("%r cannot be written (%r is not a writable folder)" % (text, parent))
    return text


def _seeds(text: str) -> list[int]:
    from explauto_bimanual.sweep import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line: ``explauto-bimanual: error: <command>: <message>``."""

    def error(self, message: str) -> NoReturn:
        command = self.prog[len(PROG):].strip()
        where = "%s: " % command if command else ""
        self.exit(2, "%s: error: %s%s (see %s --help)\n" % (PROG, where, " ".join(message.split()), self.prog))


def build_parser() -> argparse.ArgumentParser:
    from explauto_bimanual._version import __version__
    from explauto_bimanual.study import OBJECTS, SCALES
    from explauto_bimanual.sweep import ALGORITHMS, MAX_SEEDS

    parser = _Parser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version="%s %s" % (PROG, __version__))
    sub = parser.add_subparsers(dest="command", required=True)
    seed = _int_in(0, MAX_SEED)

    study = sub.add_parser("study", help="run the paper's whole pipeline and write figures, metrics.json, report.md")
    study.add_argument("--scale", choices=sorted(SCALES), default="quick", help="size of every stage (default: quick)")
    study.add_argument("--out", required=True, type=_out_dir, help="output directory")
    seeds = study.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=seed, default=0, help="random seed in [0, 2**31-1] (default: 0)")
    seeds.add_argument("--seeds", default=None, type=_seeds,
                       help="several seeds, e.g. 0-4: one study per seed in OUT/seed_N, run in parallel, then "
                            "OUT/summary.json and summary.md (means with 95 %% confidence intervals)")
    study.add_argument("--n-jobs", type=_n_jobs, default=-1,
                       help="local worker processes the stages' parts run on (default: -1, every core); the "
                            "results are the same for any number")
    study.add_argument("--scheduler", default=None, metavar="ADDRESS", type=_nonempty,
                       help="with --seeds: Dask scheduler address (needs explauto-bimanual[dask])")
    study.add_argument("--objects", nargs="+", choices=OBJECTS, default=list(OBJECTS), help="objects to study")
    g = study.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true", help="continue the run found in --out")
    g.add_argument("--force", action="store_true", help="delete what --out holds first")
    study.add_argument("--no-progress", action="store_true", help="no progress bars")
    study.set_defaults(func=_cmd_study)

    demo = sub.add_parser("demo", help="the study at quick scale (resumes a finished or interrupted demo made by "
                                       "the same code, else starts again)")
    demo.add_argument("--out", default="demo-output", type=_out_dir, help="output directory (default: demo-output)")
    demo.add_argument("--seed", type=seed, default=0, help="random seed (default: 0)")
    demo.add_argument("--scale", choices=sorted(SCALES), default="quick", help=argparse.SUPPRESS)
    demo.add_argument("--force", action="store_true", help="start again from scratch")
    demo.add_argument("--n-jobs", type=_n_jobs, default=-1, help="worker processes (default: -1, every core)")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    demo.set_defaults(func=_cmd_demo)

    sweep = sub.add_parser("sweep", help="seeds x configurations in parallel (joblib processes or a Dask cluster)")
    sweep.add_argument("--algorithm", choices=sorted(ALGORITHMS), default="cgb",
                       help="cgb: context goal babbling, agb: absolute goal babbling, ebl: event-based learning, "
                            "bbb: behaviour-based babbling (default: cgb)")
    sweep.add_argument("--configs", nargs="+", default=["delta"], type=_nonempty,
                       help="environment configurations (cgb, agb) or objects (ebl, bbb)")
    sweep.add_argument("--seeds", default="0-4", type=_seeds,
                       help="e.g. 0-4 or 1,5,9, at most %d seeds (default: 0-4)" % MAX_SEEDS)
    sweep.add_argument("--n-iter", type=_int_in(1, 10**9), default=200, help="iterations per run (default: 200)")
    sweep.add_argument("--param", action="append", metavar="KEY=VALUE",
                       help="experiment keyword argument (JSON value), repeatable: --param eval_every=20")
    sweep.add_argument("--out", required=True, type=_out_dir, help="output directory")
    sweep.add_argument("--n-jobs", type=_n_jobs, default=-1, help="local worker processes (default: -1, all cores)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS", type=_nonempty,
                       help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (needs explauto-bimanual[dask])")
    sweep.add_argument("--connect-timeout", type=_real_in(0.0, 86400.0, low_inclusive=False), default=10.0,
                       help="seconds to wait for the scheduler (default: 10)")
    g = sweep.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true", help="keep the runs found in --out, run the missing ones")
    g.add_argument("--force", action="store_true", help="delete what --out holds first")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bars")
    sweep.set_defaults(func=_cmd_sweep)

    view = sub.add_parser("view", help="watch random delta babbling live in a pygame window (extra 'viewer')")
    view.add_argument("--robot", choices=["torso", "pusher"], default="torso", help="default: torso")
    view.add_argument("--object", choices=["box", "circle", "triangle", "none"], default="box", help="default: box")
    view.add_argument("--commands", type=_int_in(1, 10**7), default=200, help="random delta commands (default: 200)")
    view.add_argument("--seed", type=seed, default=0, help="random seed (default: 0)")
    view.add_argument("--speed", type=_real_in(0.0, 1e6), default=1.0,
                      help="multiple of real time; 0: as fast as possible (default: 1)")
    view.add_argument("--headless", action="store_true",
                      help="no window (draws off-screen), e.g. with --save; required where there is no display")
    view.add_argument("--save", metavar="PNG", type=_png_path, help="write the last frame to this PNG")
    view.set_defaults(func=_cmd_view)
    return parser


# ---------------------------------------------------------------------- errors
#: OSErrors about the user's paths or disk (other OSErrors are bugs and keep their traceback).
_USER_OS_ERRORS = (PermissionError, IsADirectoryError, NotADirectoryError, FileExistsError, FileNotFoundError)
_USER_ERRNOS = {errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.ENAMETOOLONG, errno.ELOOP}


def _os_message(exc: OSError) -> str:
    if exc.filename is not None and exc.strerror:
        return "%s: %r" % (exc.strerror, exc.filename)
    return str(exc)


def _user_errors() -> tuple[type[BaseException], ...]:
    """The exception classes that are the user's errors whatever the command (one line, status 2)."""
    from explauto_bimanual._io import FileFormatError
    from explauto_bimanual._lock import FolderLockedError
    from explauto_bimanual.experiments.base import CheckpointError
    from explauto_bimanual.study import StudyDirectoryError
    from explauto_bimanual.sweep import SchedulerUnavailableError, SweepDirectoryError

    return (_UserError, FileFormatError, json.JSONDecodeError, FolderLockedError, CheckpointError,
            StudyDirectoryError, SweepDirectoryError, SchedulerUnavailableError, ImportError)


def _resume_command(argv: Sequence[str], command: str | None) -> str | None:
    """The command line that continues an interrupted ``study``/``sweep``/``demo`` (None for the others)."""
    if command not in ("study", "sweep", "demo"):
        return None
    words = [w for w in argv if w != "--force"]
    if command != "demo" and "--resume" not in words:
        words.append("--resume")
    return shlex.join([PROG] + words)


def _fail(message: object) -> int:
    print("%s: error: %s" % (PROG, " ".join(str(message).split())), file=sys.stderr)
    return 2


def _interrupt_main_soon() -> None:
    time.sleep(0.05)
    _thread.interrupt_main()


@contextlib.contextmanager
def _interrupts_not_swallowed() -> Iterator[None]:
    """Ctrl-C during a C callback (pymunk's ``each_arbiter``, through cffi) would only be printed there and lost:
    raise it again in the main thread instead."""
    previous = sys.unraisablehook

    def hook(unraisable: sys.UnraisableHookArgs) -> None:
        if isinstance(unraisable.exc_type, type) and issubclass(unraisable.exc_type, KeyboardInterrupt):
            # from another thread, once this hook has returned: raised while the hook still runs, the interrupt
            # would be reported as unraisable again and lost
            _thread.start_new_thread(_interrupt_main_soon, ())
        else:
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous


def main(argv: Sequence[str | os.PathLike] | None = None) -> int:
    """Entry point; returns the exit status (see the module docstring: 2 user error, 130 Ctrl-C)."""
    with _interrupts_not_swallowed():
        return _main(argv)


def _main(argv: Sequence[str | os.PathLike[str]] | None) -> int:
    argv = sys.argv[1:] if argv is None else [os.fspath(a) for a in argv]
    command = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = args.command
        user_errors = _user_errors()
        try:
            return args.func(args)
        except user_errors as exc:
            return _fail(exc)
        except OSError as exc:
            if isinstance(exc, _USER_OS_ERRORS) or exc.errno in _USER_ERRNOS:
                return _fail(_os_message(exc))
            raise
    except KeyboardInterrupt:
        resume = _resume_command(argv, command)
        print("%s: interrupted%s" % (PROG, "; resume with: %s" % resume if resume else ""), file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
