"""Other forward models inside the guided controller, on a finished study's maps and held-out targets.

    python -m benchmarks.guided_variants --study DIR [--objects box,circle] [--targets 30]
                                         [--variants knn,commanded,memory,local_linear,lwlr,when_lost]
                                         [--actions N]

Each variant is :class:`~explauto_bimanual.controllers.GuidedController` (the same candidates, cost, reflex
and position-controlled hands); all but ``commanded`` feed the prediction the moves the hands are expected
to make (the command times the episode's :attr:`~explauto_bimanual.controllers.GuidedController.hand_gains`):

================ ========================================================================================
``knn``           the controller as it is: the mean of the 5 nearest tuples of the bimanual map
``commanded``     the same with ``execution_model=False``: the command itself is the map's input (this run
                  also logs, per action, what the hands made and the map's error of the object's motion
                  fed the command or the made move: ``prediction`` in the results)
``memory``        ``knn`` with the outcomes the controller saw in this episode among the neighbours (after
                  each action: the moves the hands made, the object position before, the motion made)
``local_linear``  object motion and rotation linear in the hand moves, fitted (ridge 1e-3) on the 200 tuples
                  nearest in object position, the episode's outcomes weighing 5 each
``lwlr``          explauto's locally weighted linear regression: per candidate, its 50 nearest tuples in
                  the scaled (hands, object position) space, Gaussian weights, a ridge fit evaluated at it
``when_lost``     ``knn`` with ``regrasp='when_lost'`` (the reflex only when a hand lost contact)
``closed_loop``   ``knn`` with ``execution='closed_loop'`` (the hands aimed past their goals by their remaining
                  error at every control period, :func:`~explauto_bimanual.controllers.move_hands`)
``closed_loop=X`` the same with ``correction=X`` (1 above)
``scripted``      not a variant: the study's scripted baseline (no map), for comparison
``scripted_closed_loop`` the scripted baseline with ``execution='closed_loop'``
``step=X``        ``knn`` with ``step=X`` (the along-goal candidates scaled from a wanted displacement of at
                  most X per action instead of 0.1)
================ ========================================================================================

The targets are drawn as the study's are (``tasks.random_targets``, d = 0.2 and 0.4), but from generators
the study never uses (``default_rng([seed, 99, 10 d, object index])``), so that a variant chosen here is not
chosen on the study's own targets; target ``i`` of every variant draws its candidates from
``default_rng([seed, 98, i])``. ``--actions N`` above the study's budget (40) also gives, from the same episodes,
the success within the study's budget: whether the failures are out of actions or stuck. Results go to
``benchmarks/results/guided_variants.json`` (``--out``).
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np

from benchmarks.controllers import save_json, study_context
from explauto_bimanual import controllers as C
from explauto_bimanual import task_stages
from explauto_bimanual import tasks as T
from explauto_bimanual.study import OBJECTS

VARIANTS = ("knn", "commanded", "memory", "local_linear", "lwlr", "when_lost", "closed_loop", "scripted",
            "scripted_closed_loop")


class _Remembering(C.GuidedController):
    """The guided controller keeping this episode's outcomes (made hand moves, position before, motion, rotation)."""

    def start(self, bbb: Any) -> None:
        super().start(bbb)
        self.seen: list[np.ndarray] = []

    def act(self, bbb: Any, target: np.ndarray, rotation_visible: bool) -> bool:
        if self._model is None:
            self.start(bbb)
        self._regrasp(bbb)
        before, hands0 = C.object_pose(bbb.robot), C._hand_positions(bbb.robot)
        hands = self.choose(bbb, before, target, rotation_visible)
        C.move_hands(bbb, hands[:2], hands[2:], execution=self.execution)
        after, made = C.object_pose(bbb.robot), C._hand_positions(bbb.robot) - hands0
        self.record_hand_move(hands, made)
        self.observed(hands, made, before, after)
        self.seen.append(np.concatenate([made, before[:2], after[:2] - before[:2],
                                         [C.wrap_angle(after[2] - before[2])]]))
        return True

    def observed(self, hands: np.ndarray, made: np.ndarray, before: np.ndarray, after: np.ndarray) -> None:
        """Called after each action (its command, the hands' made move, the object's poses before and after)."""

    def _seen(self) -> np.ndarray:
        return np.array(self.seen, dtype=float).reshape(-1, 9)

    def knn(self, hands: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """(n, 3) motion and rotation: the mean of the 5 nearest among the map's tuples and ``seen``."""
        m = self._model
        assert m is not None
        x = np.hstack([hands, np.broadcast_to(pose[:2], (len(hands), 2))]) / m.scale
        dist, idx = m._tree.query(x, k=m.n_neighbors)
        dist, idx = dist.reshape(len(x), -1), idx.reshape(len(x), -1)
        out = np.concatenate([m.motion[idx], m.alpha[idx][:, :, None]], axis=2)
        seen = self._seen()
        if len(seen):
            d = np.linalg.norm(x[:, None, :] - seen[None, :, :6] / m.scale, axis=2)
            dist = np.concatenate([dist, d], axis=1)
            out = np.concatenate([out, np.broadcast_to(seen[:, 6:], (len(x),) + seen[:, 6:].shape)], axis=1)
            near = np.argsort(dist, axis=1, kind="stable")[:, :m.n_neighbors]
            out = np.take_along_axis(out, near[:, :, None], axis=1)
        return out.mean(axis=1)

    def local_linear(self, hands: np.ndarray, pose: np.ndarray, n_near: int = 200, seen_weight: float = 5.0,
                     ridge: float = 1e-3) -> np.ndarray:
        """(n, 3): linear in the hand moves, fitted on the tuples nearest in object position and ``seen``."""
        m = self._model
        assert m is not None
        near = np.argsort(np.linalg.norm((m.context - pose[:2]) / m.scale[4:], axis=1))[:n_near]
        h, y = m.hands[near], np.hstack([m.motion[near], m.alpha[near, None]])
        w = np.ones(len(near))
        seen = self._seen()
        if len(seen):
            h, y = np.vstack([h, seen[:, :4]]), np.vstack([y, seen[:, 6:]])
            w = np.concatenate([w, np.full(len(seen), seen_weight)])
        x = np.hstack([h / m.scale[:4], np.ones((len(h), 1))])
        coef = np.linalg.solve(x.T @ (x * w[:, None]) + ridge * np.eye(5), x.T @ (y * w[:, None]))
        return np.hstack([hands / m.scale[:4], np.ones((len(hands), 1))]) @ coef

    def lwlr(self, hands: np.ndarray, pose: np.ndarray, k: int = 50, ridge: float = 1e-2) -> np.ndarray:
        """(n, 3): per candidate, a Gaussian-weighted ridge fit on its k nearest tuples, evaluated at it."""
        m = self._model
        assert m is not None
        q = np.hstack([hands, np.broadcast_to(pose[:2], (len(hands), 2))]) / m.scale
        dist, idx = m._tree.query(q, k=k)
        x = np.hstack([m.hands, m.context])[idx] / m.scale - q[:, None, :]  # centred: the intercept predicts
        y = np.concatenate([m.motion[idx], m.alpha[idx][:, :, None]], axis=2)
        w = np.exp(-(dist / np.maximum(dist[:, -1:], 1e-9)) ** 2)
        x1 = np.concatenate([np.ones(x.shape[:2] + (1,)), x], axis=2)
        xtw = np.transpose(x1 * w[:, :, None], (0, 2, 1))
        penalty = ridge * np.diag([1e-7] + [1.0] * 6)
        return np.linalg.solve(xtw @ x1 + penalty[None], xtw @ y)[:, 0, :]


class Variant(_Remembering):
    """:class:`~explauto_bimanual.controllers.GuidedController` predicting by ``method`` (see the module)."""

    def __init__(self, method: str, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.method = method

    def predict(self, hands: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        expected = hands * self.hand_gains
        if self.method == "memory":
            out = self.knn(expected, pose)
        elif self.method == "local_linear":
            out = self.local_linear(expected, pose)
        elif self.method == "lwlr":
            out = self.lwlr(expected, pose)
        else:
            raise ValueError("unknown method %r" % self.method)
        return out[:, :2], out[:, 2], np.zeros(len(hands))


class _Commanded(_Remembering):
    """``execution_model=False``, logging per action the command, the made hand moves, the object's motion and
    the map's predictions of it from either (logging does not change the episode)."""

    log: list[np.ndarray] = []  # shared by the instances of one run (one per target)

    def observed(self, hands: np.ndarray, made: np.ndarray, before: np.ndarray, after: np.ndarray) -> None:
        assert self._model is not None
        from_command = self._model.predict(hands, before[:2])[0][0]
        from_made = self._model.predict(made, before[:2])[0][0]
        self.log.append(np.concatenate([hands, made, after[:2] - before[:2], from_command, from_made]))


class _ClosedLoop(C.GuidedController):
    """``execution='closed_loop'`` with another ``correction`` of :func:`~explauto_bimanual.controllers.move_hands`."""

    def __init__(self, correction: float, **kwargs: Any) -> None:
        super().__init__(execution="closed_loop", **kwargs)
        if not np.isfinite(correction) or correction < 0:
            raise ValueError("closed_loop=X needs a finite correction X >= 0; got %r" % correction)
        self.correction = correction

    def execute(self, bbb: Any, hands: np.ndarray) -> None:
        C.move_hands(bbb, hands[:2], hands[2:], execution="closed_loop", correction=self.correction)


def prediction_summary(log: list[np.ndarray]) -> dict[str, Any]:
    """What :class:`_Commanded` logged: the made / commanded slope per hand coordinate and the map's prediction
    error of the object's motion fed the command or the made move."""
    a = np.array(log).reshape(-1, 14)
    cmd, made, motion, from_command, from_made = a[:, :4], a[:, 4:8], a[:, 8:10], a[:, 10:12], a[:, 12:14]
    return {"actions": len(a),
            "made_over_commanded": [float((c * m).sum() / (c * c).sum()) for c, m in zip(cmd.T, made.T)],
            "motion": float(np.linalg.norm(motion, axis=1).mean()),
            "error_from_command": float(np.linalg.norm(from_command - motion, axis=1).mean()),
            "error_from_made": float(np.linalg.norm(from_made - motion, axis=1).mean())}


def make(variant: str, rng: np.random.Generator) -> C.Controller:
    if variant == "knn":
        return C.GuidedController(random_state=rng)
    if variant == "commanded":
        return _Commanded(execution_model=False, random_state=rng)
    if variant == "when_lost":
        return C.GuidedController(regrasp="when_lost", random_state=rng)
    if variant.startswith("step="):
        return C.GuidedController(step=float(variant[len("step="):]), random_state=rng)
    if variant == "closed_loop":
        return C.GuidedController(execution="closed_loop", random_state=rng)
    if variant == "scripted":
        return C.ScriptedController()
    if variant == "scripted_closed_loop":
        return C.ScriptedController(execution="closed_loop")
    if variant.startswith("closed_loop="):
        return _ClosedLoop(float(variant[len("closed_loop="):]), random_state=rng)
    return Variant(variant, random_state=rng)


def _rates(results: dict[str, Any], key: str, variant: str, budget: int, study_budget: int) -> str:
    """The success rate within ``budget`` actions, preceded by the rate within the study's budget when it is less."""
    ok, used = results["success"][key][variant], results["actions_used"][key][variant]
    rate = "%.2f" % np.mean(ok)
    if budget <= study_budget:
        return rate
    return "%.2f (%d actions: %s)" % (np.mean([s and n <= study_budget for s, n in zip(ok, used)]), budget, rate)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", required=True, help="a finished study folder (its stages bimanual and events)")
    ap.add_argument("--objects", default="box,circle")
    ap.add_argument("--targets", type=int, default=30)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--actions", type=int, default=None,
                    help="the action budget of an episode (default: the study's); above it the table also gives the "
                         "success within the study's budget (the first actions of an episode do not depend on it)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "guided_variants.json"))
    args = ap.parse_args(argv)
    ctx = study_context(args.study)
    variants = args.variants.split(",")
    unknown = sorted(v for v in set(variants) - set(VARIANTS) if not v.startswith(("step=", "closed_loop=")))
    if unknown:
        ap.error("--variants: unknown %s (known: %s)" % (unknown, ", ".join(VARIANTS)))
    seed, study_budget = ctx.seed, ctx.cfg["task_actions"]
    budget = study_budget if args.actions is None else args.actions
    if budget < 1:
        ap.error("--actions must be at least 1, got %d" % budget)
    results: dict[str, Any] = {"study": os.path.abspath(args.study), "seed": seed, "targets": args.targets,
                               "actions": budget, "success": {}, "actions_used": {}, "seconds": {}, "prediction": {}}
    print("| object | placement | " + " | ".join(variants) + " |")
    print("|---|---|" + "---|" * len(variants))
    for obj in args.objects.split(","):
        bbb, _ = task_stages._task_models(ctx, obj)
        for d in (0.2, 0.4):
            rng = np.random.default_rng([seed, 99, int(round(10 * d)), OBJECTS.index(obj)])
            pairs = T.random_targets(args.targets, rng, d=d)
            key = "%s.d%02d" % (obj, int(round(10 * d)))
            results["success"][key], results["seconds"][key], results["actions_used"][key] = {}, {}, {}
            for v in variants:
                _Commanded.log = []
                t0 = time.perf_counter()
                episodes = [T.peg_in_hole(bbb, s, g, controller=make(v, np.random.default_rng([seed, 98, i])),
                                          max_actions=budget) for i, (s, g) in enumerate(pairs)]
                results["success"][key][v] = [bool(e.success) for e in episodes]
                results["actions_used"][key][v] = [int(e.actions) for e in episodes]
                results["seconds"][key][v] = time.perf_counter() - t0
                if v == "commanded":
                    results["prediction"][key] = prediction_summary(_Commanded.log)
            print("| %s | d = %.1f | %s |" % (obj, d, " | ".join(_rates(results, key, v, budget, study_budget)
                                                                 for v in variants)), flush=True)
    for key, p in results["prediction"].items():
        print("%s, commanded: %d actions; made / commanded per coordinate %s; the map's error of the object's "
              "motion (mean %.3f) fed the command %.3f, fed the made move %.3f"
              % (key, p["actions"], " ".join("%.2f" % g for g in p["made_over_commanded"]), p["motion"],
                 p["error_from_command"], p["error_from_made"]))
    save_json(args.out, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
