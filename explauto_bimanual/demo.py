"""``explauto-bimanual demo``: a short, real run that writes figures and a report.

Until the full study exists this runs stock explauto goal babbling
(``discretized_progress`` + ``nearest_neighbor``) on the registered
``'bimanual_torso'`` environment, i.e. the absolute map f(m) = <s0, s3> of the
paper's two-arm torso, and draws the robot with its SIPs.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from explauto_bimanual._io import atomic_write_text

__all__ = ["run_demo"]


def run_demo(out, seed=0, quick=True):
    """Run the demo into directory ``out``; returns the path of the written ``report.md``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from explauto import Experiment
    from explauto.experiment import make_settings
    from tqdm import tqdm

    from explauto_bimanual.environments import BimanualTorso, testcases
    from explauto_bimanual.environments.drawing import draw_robot, save_animation

    os.makedirs(out, exist_ok=True)
    np.random.seed(seed)  # stock explauto models draw from numpy's global state
    n_iter = 300 if quick else 2500
    settings = make_settings("bimanual_torso", "goal", "discretized_progress", "nearest_neighbor")
    xp = Experiment.from_settings(settings)
    goals = testcases("default", n_samples=20, seed=seed)
    eval_at = sorted(set(np.linspace(2, n_iter - 1, 12).astype(int).tolist()))
    xp.evaluate_at(eval_at, goals)
    t0 = time.perf_counter()
    chunk = 25
    with tqdm(total=n_iter, desc="goal babbling", unit="goal", disable=None) as bar:
        xp._init()
        for _ in range(n_iter):
            xp._step()
            bar.update(1)
            if xp.current_step % chunk == 0 and xp.log.eval_errors:
                bar.set_postfix(error="%.3f" % np.mean(xp.log.eval_errors[-1]))
    elapsed = time.perf_counter() - t0

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    xp.log.plot_learning_curve(axes[0])
    axes[0].set_title("Inverse error on 20 reachable goals (f_abs(m) = <s0, s3>)")
    reached = xp.log.logs["sensori"]
    axes[1].plot(reached[:, 0], reached[:, 1], ".", ms=3, alpha=0.5, label="s0 (left)")
    axes[1].plot(reached[:, 2], reached[:, 3], ".", ms=3, alpha=0.5, label="s3 (right)")
    axes[1].set_aspect("equal")
    axes[1].set_title("Reached end-effector positions")
    axes[1].legend(loc="upper right")
    robot = BimanualTorso(obj="box", object_pose=(0.2, 1.45, 0.4))
    robot.goto([0.9, -0.6, -0.4, -0.9, 0.6, 0.4])
    robot.delta([0.6, -0.6, -0.6, -0.2, 0.3, 0.3])
    draw_robot(axes[2], robot)
    axes[2].set_title("The torso, its 8 SIPs (s0..s7)")
    fig.tight_layout()
    fig_path = os.path.join(out, "goal_babbling.png")
    fig.savefig(fig_path, dpi=90)
    plt.close(fig)

    # A short animation: both hands reach up and sweep the box.
    movie = BimanualTorso(obj="box", object_pose=(0.0, 1.3, 0.0))
    movie.goto([0.5, -1.2, -0.9, -0.5, 1.2, 0.9])
    parts = [movie.last_trajectory]
    for _ in range(6):
        movie.delta([-0.8, 0.4, 0.4, -0.8, 0.4, 0.4])
        parts.append(movie.last_trajectory)
    from explauto_bimanual.environments.sensing import Trajectory

    gif = save_animation(movie, Trajectory.concatenate(parts), os.path.join(out, "torso.gif"), every=8, fps=12)

    errors = [float(np.mean(e)) for e in xp.log.eval_errors]
    metrics = {"n_iter": n_iter, "seed": seed, "seconds": elapsed, "eval_at": eval_at, "mean_error": errors}
    atomic_write_text(os.path.join(out, "metrics.json"), json.dumps(metrics, indent=2))
    report = os.path.join(out, "report.md")
    atomic_write_text(report, "\n".join([
        "# explauto-bimanual demo",
        "",
        "Stock explauto goal babbling (`discretized_progress` interest model, `nearest_neighbor` sensorimotor",
        "model) on the registered `bimanual_torso` environment: the absolute map f(m) = <s0, s3> of the paper's",
        "two-arm torso (pymunk), %d goals in %.1f s (%.1f ms per goal, each an absolute move from the rest posture)."
        % (n_iter, elapsed, 1e3 * elapsed / n_iter),
        "",
        "Mean inverse error on 20 reachable goals: %.3f at iteration %d -> %.3f at iteration %d." % (
            errors[0], eval_at[0], errors[-1], eval_at[-1]),
        "",
        "![goal babbling](goal_babbling.png)",
        "",
        "![torso](%s)" % os.path.basename(gif),
        "",
    ]))
    return report
