"""Command-line interface: ``explauto-bimanual <command> ...``.

Commands:

* ``study`` -- the whole pipeline of the paper at a scale (``tiny``, ``quick``, ``paper``);
* ``demo`` -- the study at ``quick`` scale into ``demo-output`` (what ``make demo`` runs);
* ``sweep`` -- seeds x configurations of one algorithm in parallel (joblib, or a Dask cluster).
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["build_parser", "main"]


def _cmd_study(args):
    from explauto_bimanual.study import run_study

    report = run_study(args.out, scale=args.scale, seed=args.seed, resume=args.resume, force=args.force,
                       progress=False if args.no_progress else None, objects=tuple(args.objects))
    print("Study finished (scale %s, seed %d). Report: %s" % (args.scale, args.seed, report))
    return 0


def _cmd_demo(args):
    from explauto_bimanual.study import run_study

    report = run_study(args.out, scale=args.scale, seed=args.seed, resume=True, force=args.force,
                       progress=False if args.no_progress else None, restart_stale=True)
    print("Demo finished. Report: %s (figures in %s/figures)" % (report, args.out))
    return 0


def _parse_params(items):
    params = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError("--param %r: expected KEY=VALUE (VALUE as JSON, e.g. eval_every=20 or "
                             "evaluation='\"context\"')" % item)
        key, value = item.split("=", 1)
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value  # a bare string
    return params


def _cmd_sweep(args):
    from explauto_bimanual.sweep import parse_seeds, run_sweep

    seeds = parse_seeds(args.seeds)
    summary = run_sweep(args.out, args.algorithm, args.configs, seeds, args.n_iter, params=_parse_params(args.param),
                        n_jobs=args.n_jobs, scheduler=args.scheduler, connect_timeout=args.connect_timeout,
                        resume=args.resume, force=args.force, progress=False if args.no_progress else None)
    for config, s in summary.items():
        if s["final_error_mean"] is None:
            print("%-14s no evaluations" % config)
        else:
            print("%-14s final error %.4f +- %.4f (95%% CI, %d seeds)" % (config, s["final_error_mean"],
                                                                      s["final_error_ci95"], len(s["seeds"])))
    print("Sweep results: %s/sweep.json, %s/sweep.png" % (args.out, args.out))
    return 0


def _cmd_view(args):
    import numpy as np

    from explauto_bimanual.environments import BimanualTorso, MobilePusher
    from explauto_bimanual.environments.viewer import LiveViewer, ViewerUnavailableError

    obj = None if args.object == "none" else args.object
    if args.robot == "pusher":
        robot = MobilePusher(obj=obj or "box")
    else:
        robot = BimanualTorso(obj=obj)
    rng = np.random.default_rng(args.seed)
    n_dm = 2 if args.robot == "pusher" else robot.n_joints
    try:
        viewer = LiveViewer(robot, real_time=None if args.speed <= 0 else args.speed, headless=args.headless)
    except ViewerUnavailableError as exc:
        raise _ViewerUnavailable(str(exc)) from None
    with viewer:
        for _ in range(args.commands):
            robot.delta(rng.uniform(-1.0, 1.0, n_dm))
            if viewer.closed:
                break
        if args.save:
            viewer.save(args.save)
            print("last frame: %s" % args.save)
        print("%d frames of %d random delta commands" % (viewer.frames, args.commands))
    return 0


def build_parser():
    from explauto_bimanual.study import OBJECTS, SCALES
    from explauto_bimanual.sweep import ALGORITHMS

    parser = argparse.ArgumentParser(prog="explauto-bimanual", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)

    study = sub.add_parser("study", help="run the paper's whole pipeline and write figures, metrics.json, report.md")
    study.add_argument("--scale", choices=sorted(SCALES), default="quick", help="size of every stage (default: quick)")
    study.add_argument("--out", required=True, help="output directory")
    study.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    study.add_argument("--objects", nargs="+", choices=OBJECTS, default=list(OBJECTS), help="objects to study")
    g = study.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true", help="continue the run found in --out")
    g.add_argument("--force", action="store_true", help="delete what --out holds first")
    study.add_argument("--no-progress", action="store_true", help="no progress bars")
    study.set_defaults(func=_cmd_study)

    demo = sub.add_parser("demo", help="the study at quick scale (resumes a finished or interrupted demo made by "
                                       "the same code, else starts again)")
    demo.add_argument("--out", default="demo-output", help="output directory (default: demo-output)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    demo.add_argument("--scale", choices=sorted(SCALES), default="quick", help=argparse.SUPPRESS)
    demo.add_argument("--force", action="store_true", help="start again from scratch")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    demo.set_defaults(func=_cmd_demo)

    sweep = sub.add_parser("sweep", help="seeds x configurations in parallel (joblib processes or a Dask cluster)")
    sweep.add_argument("--algorithm", choices=sorted(ALGORITHMS), default="cgb",
                       help="cgb: context goal babbling, agb: absolute goal babbling, ebl: event-based learning, "
                            "bbb: behaviour-based babbling (default: cgb)")
    sweep.add_argument("--configs", nargs="+", default=["delta"],
                       help="environment configurations (cgb, agb) or objects (ebl, bbb)")
    sweep.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 1,5,9 (default: 0-4)")
    sweep.add_argument("--n-iter", type=int, default=200, help="iterations per run (default: 200)")
    sweep.add_argument("--param", action="append", metavar="KEY=VALUE",
                       help="experiment keyword argument (JSON value), repeatable: --param eval_every=20")
    sweep.add_argument("--out", required=True, help="output directory")
    sweep.add_argument("--n-jobs", type=int, default=-1, help="local worker processes (default: all cores)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (needs explauto-bimanual[dask])")
    sweep.add_argument("--connect-timeout", type=float, default=10.0, help="seconds to wait for the scheduler")
    g = sweep.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true", help="keep the runs found in --out, run the missing ones")
    g.add_argument("--force", action="store_true", help="delete what --out holds first")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bars")
    sweep.set_defaults(func=_cmd_sweep)

    view = sub.add_parser("view", help="watch random delta babbling live in a pygame window (extra 'viewer')")
    view.add_argument("--robot", choices=["torso", "pusher"], default="torso", help="default: torso")
    view.add_argument("--object", choices=["box", "circle", "triangle", "none"], default="box", help="default: box")
    view.add_argument("--commands", type=int, default=200, help="random delta commands (default: 200)")
    view.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    view.add_argument("--speed", type=float, default=1.0, help="multiple of real time; 0: as fast as possible")
    view.add_argument("--headless", action="store_true", help="no window (draws off-screen), e.g. with --save")
    view.add_argument("--save", metavar="PNG", help="write the last frame to this PNG")
    view.set_defaults(func=_cmd_view)
    return parser


class _ViewerUnavailable(Exception):
    """Stands for viewer.ViewerUnavailableError without importing pygame for the other commands."""


def main(argv=None):
    """Entry point; returns the exit status (errors are printed, not raised, with status 2)."""
    from explauto_bimanual.study import StudyDirectoryError
    from explauto_bimanual.sweep import SchedulerUnavailableError, SweepDirectoryError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (StudyDirectoryError, SweepDirectoryError, SchedulerUnavailableError, ValueError, ImportError,
            _ViewerUnavailable) as exc:
        print("explauto-bimanual %s: error: %s" % (args.command, exc), file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
