"""The five seeds' oracle results of ``benchmarks.controllers --oracle-targets 50`` as means with 95 % CIs.

    python -m benchmarks.oracle_summary benchmarks/results/oracle_all_targets_seed*.json

Prints, per object and placement, the oracle's success over seeds (mean and CI as the study's summary computes
them, :func:`explauto_bimanual.multiseed.ci95`) and how many targets above / below their start it solved over all
seeds; writes them to ``benchmarks/results/oracle_all_targets_summary.json`` (``--out``).
"""

from __future__ import annotations

import argparse
import json
import os
from typing import Any

from explauto_bimanual.multiseed import ci95


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per ``<object>.<placement>``: mean, ci95, per-seed rates, [solved, of] above and below the start, seconds."""
    out = {}
    for key in runs[0]["rates"]:
        cells = [r["rates"][key] for r in runs]
        rates = [c["oracle"] for c in cells]
        mean, ci = ci95(rates)
        out[key] = {"mean": mean, "ci95": ci, "per_seed": rates,
                    "away_solved_of": [sum(c["oracle_away"][i] for c in cells) for i in (0, 1)],
                    "toward_solved_of": [sum(c["oracle_toward"][i] for c in cells) for i in (0, 1)],
                    "seconds": sum(c["oracle_seconds"] for c in cells)}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", help="the per-seed results of benchmarks.controllers")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results",
                                                  "oracle_all_targets_summary.json"))
    args = ap.parse_args(argv)
    runs = [json.load(open(f)) for f in args.files]
    summary = summarize(runs)
    for key, s in summary.items():
        print("%-14s oracle %.3f [%.3f, %.3f]  above the start %d/%d  below %d/%d" % (
            key, s["mean"], s["ci95"][0], s["ci95"][1], *s["away_solved_of"], *s["toward_solved_of"]))
    with open(args.out, "w") as f:
        json.dump(summary, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
