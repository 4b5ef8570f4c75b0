"""Sensorimotor models: ``context_nn`` against explauto's own ``nearest_neighbor``, same data, same run.

Data: delta-map tuples of the paper's torso, 12-D motor (m, dm) and 8-D
sensory (s0, s3, ds0, ds3), from the analytic forward kinematics (the same
kind of low-dimensional manifold the learning produces).

* **context query**: s given (m, dm, s) -- explauto's ``predict_given_context``
  (a kd-tree built from Python lists at every call) vs ``infer`` of context_nn;
  and dm given (m, s, ds) (explauto's ``infer`` dM route, same rebuild);
* **online loop**: update + forward + inverse per step, growing to 20k tuples;
* **scaling**: context_nn query time at 50k vs 1k tuples (every view is one
  float32 scan, so the time grows with the rows), and memory vs raw data; for
  reference, the same growth for the low-dimensional absolute map, and for
  scipy's compiled kd-tree on the context queries' data (see
  :func:`scaling_references`).

The numbers are reported, not targets: what a user feels is measured end to
end (``benchmarks.bench_experiments``, the study).
"""

from __future__ import annotations

import time

import numpy as np
from explauto import SensorimotorModel
from explauto.utils.config import Configuration, make_configuration
from scipy.spatial import cKDTree

from explauto_bimanual.environments import BimanualTorso
from explauto_bimanual.environments.torso_env import X_LIM, Y_LIM


def delta_tuples(n: int, seed: int = 0) -> tuple[Configuration, np.ndarray, np.ndarray]:
    """n (m, dm, s, ds) tuples from the torso's forward kinematics."""
    robot = BimanualTorso()
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_mins, robot.joint_maxs
    m = lo + (hi - lo) * rng.random((n, 6))
    dm = rng.uniform(-1, 1, (n, 6))
    m2 = np.clip(m + 0.24 * 0.9 * dm, lo, hi)
    s = np.array([robot.forward_kinematics(q)[[0, 3]].ravel() for q in m])
    s2 = np.array([robot.forward_kinematics(q)[[0, 3]].ravel() for q in m2])
    conf = make_configuration(np.r_[np.round(lo, 2), -np.ones(6)], np.r_[np.round(hi, 2), np.ones(6)],
                              np.r_[np.tile([X_LIM[0], Y_LIM[0]], 2), -np.ones(4)],
                              np.r_[np.tile([X_LIM[1], Y_LIM[1]], 2), np.ones(4)])
    return conf, np.hstack([m, dm]), np.hstack([s, s2 - s])


def absolute_tuples(n: int, seed: int = 0) -> tuple[Configuration, np.ndarray, np.ndarray]:
    """n (m, <s0, s3>) tuples of the absolute map f_abs (6-D motor, 4-D sensory)."""
    robot = BimanualTorso()
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_mins, robot.joint_maxs
    m = lo + (hi - lo) * rng.random((n, 6))
    s = np.array([robot.forward_kinematics(q)[[0, 3]].ravel() for q in m])
    conf = make_configuration(np.round(lo, 2), np.round(hi, 2), np.tile([X_LIM[0], Y_LIM[0]], 2),
                              np.tile([X_LIM[1], Y_LIM[1]], 2))
    return conf, m, s


def _fill(model, M, S):
    for mi, si in zip(M, S):
        model.update(mi, si)


def _time_per_call(fn, args_list, min_time=0.2):
    n = 0
    t0 = time.perf_counter()
    while True:
        for a in args_list:
            fn(*a)
            n += 1
        el = time.perf_counter() - t0
        if el >= min_time:
            return el / n


def run(quick: bool = False) -> list[dict]:
    sizes = (1000, 8000) if quick else (1000, 8000, 50000)
    conf, M_all, S_all = delta_tuples(max(sizes) + 200)
    rows = []
    print("%-44s %8s %14s %14s %10s" % ("benchmark", "tuples", "explauto", "context_nn", "speed-up"))
    rng = np.random.default_rng(1)
    ours_query = {}
    for n in sizes:
        M, S = M_all[:n], S_all[:n]
        ours = SensorimotorModel.from_configuration(conf, "context_nn", "exact")
        np.random.seed(0)
        theirs = SensorimotorModel.from_configuration(conf, "nearest_neighbor", "exact")
        _fill(ours, M, S)
        _fill(theirs, M, S)
        theirs.mode = ours.mode = "exploit"
        q = M_all[n:n + 50]
        qs = S_all[n:n + 50]
        # s(ds dims) given (m, dm) and context s -- predict_given_context
        c_dims = [0, 1, 2, 3]
        args = [(q[i], qs[i, :4]) for i in range(len(q))]
        in_dims = conf.m_dims + [12, 13, 14, 15]
        out_dims = [16, 17, 18, 19]
        t_theirs = _time_per_call(lambda x, c: theirs.predict_given_context(x, c, c_dims), args[:3],
                                  min_time=0.0 if n > 10000 else 0.3)
        t_ours = _time_per_call(lambda x, c: ours.infer(in_dims, out_dims, np.r_[x, c]), args)
        for x, c in args[:5]:  # same answers
            a = np.asarray(theirs.predict_given_context(x, c, c_dims))[4:]
            b = ours.infer(in_dims, out_dims, np.r_[x, c])
            assert np.array_equal(a, b), "context answers differ"
        ours_query.setdefault("s", {})[n] = t_ours
        rows.append(dict(benchmark="context query s | (m, dm, s)", tuples=n, explauto_s=t_theirs, ours_s=t_ours,
                         speedup=t_theirs / t_ours))
        print("%-44s %8d %12.2f ms %12.1f us %9.0fx" % (rows[-1]["benchmark"], n, 1e3 * t_theirs, 1e6 * t_ours,
                                                       t_theirs / t_ours))
        # dm given (m, s, ds): explauto's mdmsds inverse route
        dm_in = list(range(6)) + list(range(12, 20))
        dm_out = list(range(6, 12))
        args = [(np.r_[q[i, :6], qs[i]],) for i in range(len(q))]
        t_theirs = _time_per_call(lambda x: theirs.infer(dm_in, dm_out, x), args[:3],
                                  min_time=0.0 if n > 10000 else 0.3)
        t_ours = _time_per_call(lambda x: ours.infer(dm_in, dm_out, x), args)
        rows.append(dict(benchmark="context query dm | (m, s, ds)", tuples=n, explauto_s=t_theirs, ours_s=t_ours,
                         speedup=t_theirs / t_ours))
        print("%-44s %8d %12.2f ms %12.1f us %9.0fx" % (rows[-1]["benchmark"], n, 1e3 * t_theirs, 1e6 * t_ours,
                                                       t_theirs / t_ours))
        if n == max(sizes):
            fresh = SensorimotorModel.from_configuration(conf, "context_nn", "exact")
            _fill(fresh, M, S)
            fresh.forward_prediction(q[0])
            fresh.inverse_prediction(qs[0])
            raw = n * conf.ndims * 8
            rows.append(dict(benchmark="memory / raw data (forward+inverse indexes)", tuples=n,
                             ratio=fresh.store.nbytes() / raw))
            print("%-44s %8d %29.2f" % (rows[-1]["benchmark"], n, rows[-1]["ratio"]))
            rows.append(dict(benchmark="memory / raw data (+2 context indexes)", tuples=n,
                             ratio=ours.store.nbytes() / raw))
            print("%-44s %8d %29.2f" % (rows[-1]["benchmark"], n, rows[-1]["ratio"]))
        ours_query.setdefault("dm", {})[n] = t_ours
    for key, label in (("s", "s | (m, dm, s)"), ("dm", "dm | (m, s, ds)")):
        scale = ours_query[key][max(sizes)] / ours_query[key][min(sizes)]
        rows.append(dict(benchmark="query %s time %dk / %dk" % (label, max(sizes) // 1000, min(sizes) // 1000),
                         ratio=scale))
        print("%-44s %8s %29.2f" % (rows[-1]["benchmark"], "", scale))
    rows += scaling_references(sizes, M_all, S_all)

    rows += online_loop(5000 if quick else 20000, conf, M_all, S_all)
    del rng
    return rows


def scaling_references(sizes: tuple[int, ...], M_all: np.ndarray, S_all: np.ndarray) -> list[dict]:
    """Query-time growth where it can be small, and where nothing exact is: two references for the rows above.

    * the absolute map f_abs (6-D m, 4-D s): low intrinsic dimension, where a
      kd-tree would prune well (the store scans all the same);
    * scipy's compiled ``cKDTree`` on the context queries' own data and dims,
      queried in one batch (no Python overhead): how an exact kd-tree grows on
      10-12-D intrinsic data.
    """
    rows = []
    lo, hi = min(sizes), max(sizes)
    conf, am, asv = absolute_tuples(hi + 200)
    t = {}
    for n in (lo, hi):
        model = SensorimotorModel.from_configuration(conf, "context_nn", "exact")
        model.update_batch(am[:n], asv[:n])
        qm, qs = am[n:n + 100], asv[n:n + 100]
        model.forward_prediction(qm[0])  # (builds the views' scan blocks)
        model.inverse_prediction(qs[0])
        t["m -> s", n] = _time_per_call(model.forward_prediction, [(x,) for x in qm], 0.3)
        t["s -> m", n] = _time_per_call(model.inverse_prediction, [(x,) for x in qs], 0.3)
    for label in ("m -> s", "s -> m"):
        rows.append(dict(benchmark="absolute map %s query time %dk / %dk" % (label, hi // 1000, lo // 1000),
                         ours_lo_s=t[label, lo], ours_hi_s=t[label, hi], ratio=t[label, hi] / t[label, lo]))
        print("%-44s %8s %29.2f" % (rows[-1]["benchmark"], "", rows[-1]["ratio"]))
    X = np.hstack([M_all, S_all])
    for label, dims in (("s | (m, dm, s)", list(range(16))), ("dm | (m, s, ds)", list(range(6)) + list(range(12, 20)))):
        per = {}
        for n in (lo, hi):
            tree = cKDTree(X[:n, dims], leafsize=16, balanced_tree=False, compact_nodes=False)
            Q = X[n:n + 200, dims]
            per[n] = min(_time_per_call(lambda: tree.query(Q, k=2), [()], 0.1) for _ in range(3)) / len(Q)
        rows.append(dict(benchmark="scipy cKDTree %s time %dk / %dk" % (label, hi // 1000, lo // 1000),
                         lo_s=per[lo], hi_s=per[hi], ratio=per[hi] / per[lo]))
        print("%-44s %8s %29.2f   (%.1f -> %.1f us, batched)" % (rows[-1]["benchmark"], "", rows[-1]["ratio"],
                                                                  1e6 * per[lo], 1e6 * per[hi]))
    return rows


def online_loop(n_total: int, conf: Configuration | None = None, M_all: np.ndarray | None = None,
                S_all: np.ndarray | None = None) -> list[dict]:
    """update + forward + inverse per step, growing to ``n_total`` tuples: ours vs explauto's, same steps."""
    if conf is None:
        conf, M_all, S_all = delta_tuples(n_total + 2)
    rows = []
    checkpoints = [1000, n_total // 4, n_total // 2, n_total]
    abs_conf, abs_m, abs_s = absolute_tuples(n_total + 2)
    for label, c, MM, SS in (("delta map 12-D m, 8-D s", conf, M_all, S_all),
                             ("absolute map 6-D m, 4-D s", abs_conf, abs_m, abs_s)):
        ours = SensorimotorModel.from_configuration(c, "context_nn", "default")
        np.random.seed(0)
        theirs = SensorimotorModel.from_configuration(c, "nearest_neighbor", "default")
        # the two models advance in alternating chunks of 250 steps, so that drifts of the machine's speed
        # hit both alike; each clock only runs while its own model works
        totals = {"context_nn": {}, "explauto": {}}
        elapsed = {"context_nn": 0.0, "explauto": 0.0}
        for start in range(0, n_total, 250):
            for name, model in (("context_nn", ours), ("explauto", theirs)):
                t0 = time.perf_counter()
                for i in range(start, min(start + 250, n_total)):
                    model.update(MM[i], SS[i])
                    model.forward_prediction(MM[i + 1])
                    model.inverse_prediction(SS[i + 1])
                elapsed[name] += time.perf_counter() - t0
                if min(start + 250, n_total) in checkpoints:
                    totals[name][min(start + 250, n_total)] = elapsed[name]
        for cp in checkpoints:
            t_e, t_o = totals["explauto"][cp], totals["context_nn"][cp]
            rows.append(dict(benchmark="online loop, %s" % label, tuples=cp, explauto_s=t_e, ours_s=t_o,
                             speedup=t_e / t_o))
            print("%-44s %8d %12.2f s  %12.2f s  %8.1fx" % (rows[-1]["benchmark"], cp, totals["explauto"][cp],
                                                           totals["context_nn"][cp], rows[-1]["speedup"]))
    return rows


if __name__ == "__main__":
    run()
