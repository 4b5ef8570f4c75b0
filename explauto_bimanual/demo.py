"""``explauto-bimanual demo``: a short, real run that writes figures and a report."""

from __future__ import annotations

import json
import os
import time

import numpy as np

from explauto_bimanual._io import atomic_write_text

__all__ = ["run_demo"]


def run_demo(out, seed=0, quick=True):
    """Run stock explauto goal babbling through this package and report.

    Returns the path of the written ``report.md``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from explauto import Experiment
    from explauto.experiment import make_settings

    os.makedirs(out, exist_ok=True)
    np.random.seed(seed)  # stock explauto models draw from numpy's global state
    n_iter = 400 if quick else 3000
    settings = make_settings("simple_arm", "goal", "discretized_progress", "nearest_neighbor",
                             environment_config="low_dimensional")
    xp = Experiment.from_settings(settings)
    eval_at = sorted(set(np.linspace(10, n_iter - 1, 10).astype(int).tolist()))
    xp.evaluate_at(eval_at, settings.default_testcases)
    t0 = time.perf_counter()
    xp.run()
    elapsed = time.perf_counter() - t0

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    xp.log.plot_learning_curve(axes[0])
    xp.log.scatter_plot(axes[1], (("sensori", [0, 1]),), color="tab:blue", alpha=0.3, markersize=3)
    axes[1].set_title("Reached hand positions")
    fig.tight_layout()
    fig_path = os.path.join(out, "goal_babbling.png")
    fig.savefig(fig_path, dpi=100)
    plt.close(fig)

    errors = [float(np.mean(e)) for e in xp.log.eval_errors]
    metrics = {"n_iter": n_iter, "seed": seed, "seconds": elapsed, "eval_at": eval_at, "mean_error": errors}
    atomic_write_text(os.path.join(out, "metrics.json"), json.dumps(metrics, indent=2))
    report = os.path.join(out, "report.md")
    atomic_write_text(report, "\n".join([
        "# explauto-bimanual demo",
        "",
        "Stock explauto goal babbling (`discretized_progress` + `nearest_neighbor`) on `simple_arm`,",
        "run through the compatibility layer: %d iterations in %.1f s." % (n_iter, elapsed),
        "",
        "Mean inverse error: %.3f at iteration %d -> %.3f at iteration %d." % (
            errors[0], eval_at[0], errors[-1], eval_at[-1]),
        "",
        "![goal babbling](goal_babbling.png)",
        "",
    ]))
    return report
