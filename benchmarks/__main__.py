"""Run every benchmark module (``python -m benchmarks [name ...]``) and print its table.

Each module exposes ``run(quick: bool) -> list[dict]``; results are also
written to ``benchmarks/results/<name>.json``.
"""

import argparse
import importlib
import json
import os
import pkgutil
import sys

import benchmarks


def main(argv=None):
    names = sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if m.name.startswith("bench_"))
    parser = argparse.ArgumentParser(prog="python -m benchmarks")
    parser.add_argument("names", nargs="*", help="benchmarks to run (default: all): %s" % ", ".join(names))
    parser.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    args = parser.parse_args(argv)
    selected = args.names or names
    out_dir = os.path.join(os.path.dirname(__file__), "results")
    os.makedirs(out_dir, exist_ok=True)
    for name in selected:
        module = importlib.import_module("benchmarks." + (name if name.startswith("bench_") else "bench_" + name))
        print("== %s ==" % module.__name__)
        rows = module.run(quick=args.quick)
        with open(os.path.join(out_dir, module.__name__.split(".")[-1] + ".json"), "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
