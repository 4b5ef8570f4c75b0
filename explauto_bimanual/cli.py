"""Command-line interface: ``explauto-bimanual <command> ...``."""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


def _cmd_demo(args):
    from explauto_bimanual.demo import run_demo

    report = run_demo(args.out, seed=args.seed, quick=not args.full)
    print("Demo finished. Report: %s" % report)
    return 0


def build_parser():
    parser = argparse.ArgumentParser(prog="explauto-bimanual", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="a short real run that writes figures and a report")
    demo.add_argument("--out", default="demo-output", help="output directory (default: demo-output)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    demo.add_argument("--full", action="store_true", help="longer run")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
