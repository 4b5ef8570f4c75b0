"""The whole study of the paper, reproducibly: ``explauto-bimanual study --scale quick|paper --out DIR``.

Stages (each resumable; experiments inside checkpoint as they run):

1. ``delta_maps`` -- Context Goal Babbling of the two-arm delta map (Fig. 4e) and of
   each arm's (used by the bimanual controller);
2. ``absolute_map`` -- goal babbling of the absolute map (Fig. 4d);
3. ``events`` -- Event-Based Learning during object play, per object: the object
   maps f_{6,j}, f_{7,j}, two-point maps, reachability maps (Fig. 3);
4. ``pusher`` -- systematic pushes of the mobile pusher, per object (Fig. 6 right);
5. ``affordances`` -- AGs (Figs. 5-6), their validation against executed probes,
   motor equivalence;
6. ``bimanual`` -- Behavior-Based Babbling per object (Fig. 7);
7. ``tasks`` -- peg-in-hole and pull-toward success rates, bimanual vs single arm,
   and an animation of an episode (Fig. 8);
8. ``transfer`` -- a longer forearm: motor maps must be relearned, sensory maps hold;
9. ``report`` -- ``metrics.json`` and ``report.md`` (our numbers next to the paper's).
"""

from __future__ import annotations

import json
import os
import time
import weakref

import numpy as np

from explauto_bimanual._io import atomic_write_text, expect_meta, file_contents, load_json, load_npz, save_npz
from explauto_bimanual._lock import FolderLock, clear_folder, folder_entries
from explauto_bimanual._validation import check_choice, check_int

__all__ = ["SCALES", "Study", "StudyDirectoryError", "run_study"]

#: Sizes of each stage per scale.
SCALES = {
    "tiny": dict(cgb=40, cgb_arm=120, agb=30, ebl={"box": 60, "circle": 30, "triangle": 30}, pusher=50,
                 bbb={"box": 24, "circle": 12, "triangle": 12}, task_targets=2, task_actions=8, transfer_cgb=40,
                 transfer_ebl=30, eval_every=10, n_tests=5, ebl_tests=60, probes=8, reacher_samples=2000,
                 checkpoint_every=20),
    "quick": dict(cgb=500, cgb_arm=1200, agb=300, ebl={"box": 500, "circle": 250, "triangle": 250}, pusher=300,
                  bbb={"box": 250, "circle": 250, "triangle": 250}, task_targets=20, task_actions=40,
                  transfer_cgb=400, transfer_ebl=200, eval_every=25, n_tests=20, ebl_tests=300, probes=20,
                  reacher_samples=6000, checkpoint_every=100),
    "paper": dict(cgb=2500, cgb_arm=2500, agb=2500, ebl={"box": 6500, "circle": 1500, "triangle": 1500},
                  pusher=1000, bbb={"box": 5700, "circle": 1500, "triangle": 1500}, task_targets=50,
                  task_actions=40, transfer_cgb=2500, transfer_ebl=1000, eval_every=5, n_tests=5, ebl_tests=500,
                  probes=20, reacher_samples=6000, checkpoint_every=250),
}

OBJECTS = ("box", "circle", "triangle")
STAGES = ("delta_maps", "absolute_map", "events", "pusher", "affordances", "bimanual", "tasks", "transfer")

#: Numbers reported in (or read from) the paper and the authors' data, for the report.
PAPER = {
    "delta_map_tuples": 2501,
    "absolute_map_tuples": "1816-1950 (per arm)",
    "f_6_0": 8553, "f_6_1": 1146, "f_6_2": 567, "f_6_3": 7404,
    "bimanual_tuples": 5720,
    "fig4d_absolute_squared_error": "0.7 -> 0.15",
    "fig4e_delta_norm_error": "1.37 -> 1.05",
    "bimanual_angle_error": "1.15 -> 0.6-0.7 rad",
    "ebl_time": "about 3 h on a quad-core i7 laptop (the object models)",
}

_MODEL_FORMAT = "explauto-bimanual/event-learner"
_IDENTITY = ("scale", "seed", "objects", "bbb_delta", "n_neighbors")


class StudyDirectoryError(RuntimeError):
    """The output directory holds another run's results."""


def _save_learner(path, learner):
    arrays, meta = learner.get_state()
    meta["init"] = dict(n_sips=learner.n_sips, targets=list(learner.targets), actuators=list(learner.actuators),
                        triples_for=list(learner.triples_for),
                        two_point=None if learner.two_point is None else list(learner.two_point),
                        th_error=learner.th_error, map_policy=learner.map_policy, n_neighbors=learner.n_neighbors)
    save_npz(path, arrays, meta, fmt=_MODEL_FORMAT, version=1)


def _load_learner(path):
    from explauto_bimanual.experiments import EventLearner

    arrays, meta = load_npz(path, fmt=_MODEL_FORMAT, version=1)
    init = expect_meta(meta, "init", path, dict)
    with file_contents(path, "event-learner file"):
        learner = EventLearner(**init, random_state=0)
        learner.set_state(arrays, meta)
    return learner


def _curve(log, key=None):
    errors = log.eval_errors if key is None else list(log.logs[key])
    return [float(np.mean(e)) for e in errors]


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
    restart_stale : bool, default=False
        When resuming a run made by other code, start again instead of
        raising :class:`StudyDirectoryError` (``make demo`` does this).

    The study holds the lock of ``out`` (see :mod:`explauto_bimanual._lock`)
    from construction until :meth:`close` (or until it is garbage collected):
    another process using ``out`` meanwhile gets ``FolderLockedError``.
    """

    def __init__(self, out, scale="quick", seed=0, resume=False, force=False, progress=None, objects=OBJECTS,
                 bbb_delta="grasp_region", n_neighbors=3, restart_stale=False):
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
        self.metrics = {}
        self.timings = {}
        lock = FolderLock(self.out, name="out", owner="Study").acquire()
        try:
            self._prepare(resume, force, restart_stale)
        except BaseException:
            lock.discard()  # a refused folder is left as it was found
            raise
        self._unlock = weakref.finalize(self, lock.release)

    def close(self):
        """Release the lock of the output directory (idempotent)."""
        self._unlock()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ directory
    def _doc(self):
        from explauto_bimanual import __version__

        return {"study": "explauto-bimanual", "scale": self.scale, "seed": self.seed, "objects": list(self.objects),
                "bbb_delta": self.bbb_delta, "n_neighbors": self.n_neighbors, "version": __version__,
                "code": code_fingerprint()}

    def _prepare(self, resume, force, restart_stale=False):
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
        os.makedirs(self._path("figures"), exist_ok=True)
        atomic_write_text(path, json.dumps(self._doc(), indent=2))

    def _path(self, *parts):
        return os.path.join(self.out, *parts)

    def _stage_dir(self, name):
        d = self._path("stages", name)
        os.makedirs(d, exist_ok=True)
        return d

    def _done(self, name):
        return os.path.exists(os.path.join(self._stage_dir(name), "done.json"))

    def _finish(self, name, metrics):
        atomic_write_text(os.path.join(self._stage_dir(name), "done.json"), json.dumps(metrics, indent=2,
                                                                                        default=_json))

    def _load_metrics(self, name):
        return load_json(os.path.join(self._stage_dir(name), "done.json"), what="a stage's metrics (done.json)")

    def _run_experiment(self, make, directory, n_iter):
        """Run an experiment with checkpoints in ``directory``, resuming one found there."""
        from explauto_bimanual.experiments import BimanualExperiment

        if os.path.exists(os.path.join(directory, "config.json")):
            xp = BimanualExperiment.resume(directory, progress=self.progress)
        else:
            xp = make(checkpoint_dir=directory)
        xp.run(n_iter)
        return xp

    # ------------------------------------------------------------------ run
    def run(self, stages=STAGES):
        """Run (or resume) the stages, then write the report. Returns the report path."""
        from tqdm import tqdm

        stages = [check_choice(s, "stages", STAGES, owner="Study.run") for s in stages]
        t_all = time.perf_counter()
        disable = None if self.progress is None else not self.progress
        for name in tqdm(stages, desc="study (%s)" % self.scale, unit="stage", disable=disable):
            t0 = time.perf_counter()
            if self._done(name):
                self.metrics[name] = self._load_metrics(name)
            else:
                self.metrics[name] = getattr(self, "stage_" + name)()
                self.metrics[name]["seconds"] = time.perf_counter() - t0
                self._finish(name, self.metrics[name])
            self.timings[name] = self.metrics[name].get("seconds", 0.0)
        self.metrics["total_seconds_this_run"] = time.perf_counter() - t_all
        return self.write_report()

    # ------------------------------------------------------------------ stages
    def stage_delta_maps(self):
        from explauto_bimanual.experiments import ContextGoalBabbling

        d = self._stage_dir("delta_maps")
        c = self.cfg
        xp = self._run_experiment(lambda **kw: ContextGoalBabbling(
            "delta", random_state=self.seed, eval_every=c["eval_every"], n_tests=c["n_tests"], progress=self.progress,
            checkpoint_every=c["checkpoint_every"], error="norm", **kw), os.path.join(d, "both"), c["cgb"])
        xp.sm.save(os.path.join(d, "delta_both.npz"))
        metrics = {"tuples": xp.sm.size(), "eval_at": xp.log.eval_at, "absolute": _curve(xp.log, "eval_absolute"),
                   "context": _curve(xp.log, "eval_context"), "forward": _curve(xp.log, "eval_forward")}
        for k, arm in enumerate(("left", "right")):
            arm_xp = self._run_experiment(lambda arm=arm, k=k, **kw: ContextGoalBabbling(
                "delta_" + arm, random_state=self.seed + 1 + k, eval_every=0, progress=self.progress,
                checkpoint_every=c["checkpoint_every"], **kw), os.path.join(d, arm), c["cgb_arm"])
            arm_xp.sm.save(os.path.join(d, "delta_%s.npz" % arm))
            metrics["tuples_" + arm] = arm_xp.sm.size()
        return metrics

    def stage_absolute_map(self):
        from explauto_bimanual.experiments import AbsoluteGoalBabbling

        d = self._stage_dir("absolute_map")
        c = self.cfg
        xp = self._run_experiment(lambda **kw: AbsoluteGoalBabbling(
            random_state=self.seed, eval_every=c["eval_every"], n_tests=c["n_tests"], progress=self.progress,
            checkpoint_every=c["checkpoint_every"], **kw), os.path.join(d, "run"), c["agb"])
        errors = [list(map(float, e)) for e in xp.log.eval_errors]
        return {"tuples": xp.sm.size(), "eval_at": xp.log.eval_at, "mean": [float(np.mean(e)) for e in errors],
                "min": [float(np.min(e)) for e in errors], "max": [float(np.max(e)) for e in errors]}

    def stage_events(self):
        from explauto_bimanual.experiments import EventBasedLearning

        d = self._stage_dir("events")
        c = self.cfg
        metrics = {}
        for k, obj in enumerate(self.objects):
            xp = self._run_experiment(lambda obj=obj, k=k, **kw: EventBasedLearning(
                obj, random_state=self.seed + k, eval_every=max(1, c["ebl"][obj] // 10), n_tests=c["ebl_tests"],
                reacher_samples=c["reacher_samples"], n_neighbors=self.n_neighbors, progress=self.progress,
                checkpoint_every=c["checkpoint_every"], **kw), os.path.join(d, obj), c["ebl"][obj])
            _save_learner(os.path.join(d, "learner_%s.npz" % obj), xp.learner)
            metrics[obj] = {"reaches": xp.current_step, "events": xp.learner.n_events,
                            "updates": xp.learner.n_updates, "sizes": xp.learner.sizes(),
                            "eval_at": xp.log.eval_at, "heldout_error": _curve(xp.log),
                            "heldout_final": float(np.mean(xp.evaluate())),
                            "zero_baseline": float(np.mean([np.sum(t[5] ** 2) for t in xp._tests])),
                            "prequential_error": _chunks(xp.learner.errors, 10)}
        return metrics

    def stage_pusher(self):
        from explauto_bimanual.environments import MobilePusher
        from explauto_bimanual.experiments import EventLearner
        from explauto_bimanual.experiments.event_based import pusher_play

        d = self._stage_dir("pusher")
        metrics = {}
        for k, obj in enumerate(self.objects):
            robot = MobilePusher(obj=obj)
            learner = EventLearner(3, targets=(1, 2), two_point=(1, 2), n_neighbors=3, random_state=self.seed)
            pusher_play(robot, learner, self.cfg["pusher"], np.random.default_rng(self.seed + k))
            _save_learner(os.path.join(d, "learner_%s.npz" % obj), learner)
            metrics[obj] = {"pushes": self.cfg["pusher"], "sizes": learner.sizes()}
        return metrics

    def stage_affordances(self):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from explauto_bimanual import affordances as A
        from explauto_bimanual.environments import BimanualTorso, MobilePusher, make_object
        from explauto_bimanual.experiments import arm_reacher

        c = self.cfg
        learners = {o: _load_learner(self._path("stages", "events", "learner_%s.npz" % o)) for o in self.objects}
        pushers = {o: _load_learner(self._path("stages", "pusher", "learner_%s.npz" % o)) for o in self.objects}
        metrics = {"validation": {}, "motor_equivalence": []}
        box = learners.get("box", next(iter(learners.values())))
        # Fig. 5: AG_6,j of the torso for j = 0..3 at two object positions
        positions = [(0.0, 1.0, 0.0), (0.5, 1.0, 0.0)]
        spec = make_object("box")
        fig, axes = plt.subplots(len(positions), 4, figsize=(13, 6.5))
        for r, pos in enumerate(positions):
            for j in range(4):
                ax = axes[r, j]
                f = box.pairs.get((6, j))
                if f is None or f.size() == 0:
                    ax.set_axis_off()
                    continue
                ag = A.affordance_gradient(f, pos)
                A.plot_gradient(ax, ag, object_spec=spec, scale=2.0, title="AG_6,%d at %s (%d tuples)"
                                % (j, pos[:2], f.size()))
        fig.tight_layout()
        fig.savefig(self._path("figures", "fig5_affordance_gradients.png"), dpi=90)
        plt.close(fig)
        # validation against executed pushes (hands and pusher)
        torso = BimanualTorso(obj="box")
        reachers = (arm_reacher(torso, "left", c["reacher_samples"], 0), arm_reacher(torso, "right",
                                                                                     c["reacher_samples"], 1))
        for obj in self.objects:
            torso = BimanualTorso(obj=obj)
            rows = {}
            for j, arm in ((0, "left"), (3, "right")):
                f = learners[obj].pairs.get((6, j))
                if f is None or f.size() == 0:
                    continue
                agree = []
                for pos in positions:
                    probe = A.probe_gradient(torso, pos, actuator=arm, n_directions=c["probes"],
                                             reacher=reachers[0 if arm == "left" else 1])
                    agree.append(A.direction_agreement(A.predict_probes(f, probe).effect, probe.effect))
                rows["hand_%s" % arm] = _nanmean(agree)
            pusher = MobilePusher(obj=obj)
            f = pushers[obj].pairs.get((1, 0))
            if f is not None and f.size():
                probe = A.probe_gradient(pusher, (0.0, 1.3, 0.0), n_directions=c["probes"])
                rows["pusher"] = A.direction_agreement(A.predict_probes(f, probe).effect, probe.effect)
            metrics["validation"][obj] = rows
        # Fig. 6: per object, the torso's two-point AG (rotations) next to the pusher's
        fig, axes = plt.subplots(len(self.objects), 2, figsize=(8, 3.6 * len(self.objects)), squeeze=False)
        for r, obj in enumerate(self.objects):
            spec = make_object(obj)
            tp = learners[obj].two_points.get(0)
            if tp is not None and tp.size():
                ag = A.two_point_gradient(tp, (0.0, 1.0, 0.0), marker=spec.marker, marker_rotates=spec.marker_rotates)
                A.plot_gradient(axes[r, 0], ag, object_spec=spec, scale=2.0, rotation_scale=0.5,
                                title="torso %s: AG_6,7,0 (%d tuples)" % (obj, tp.size()))
            else:
                axes[r, 0].set_axis_off()
            ptp = pushers[obj].two_points.get(0)
            if ptp is not None and ptp.size():
                ag = A.two_point_gradient(ptp, (0.0, 1.3, 0.0), marker=spec.marker,
                                          marker_rotates=spec.marker_rotates, radius=0.6)
                A.plot_gradient(axes[r, 1], ag, object_spec=spec, scale=2.0, rotation_scale=0.5,
                                title="mobile pusher %s (%d tuples)" % (obj, ptp.size()))
            else:
                axes[r, 1].set_axis_off()
        fig.tight_layout()
        fig.savefig(self._path("figures", "fig6_objects_vs_pusher.png"), dpi=90)
        plt.close(fig)
        # motor equivalence: which actuators move the box right/up at (0, 1)?
        maps = {j: box.pairs[(6, j)] for j in range(6) if (6, j) in box.pairs}
        for goal in ((0.2, 0.0), (0.0, 0.2), (0.0, -0.2)):
            eq = A.motor_equivalence(maps, (0.0, 1.0, 0.0), goal, tolerance=0.1)
            achieving = [e["actuator"] for e in eq if e["achieves"]]
            metrics["motor_equivalence"].append({"goal": goal, "achieving": achieving,
                                                 "errors": {str(e["actuator"]): e["error"] for e in eq}})
        return metrics

    def stage_bimanual(self):
        """Behaviour-Based Babbling per object.

        The per-arm delta maps it turns hand goals into joint commands with are
        learned by Context Goal Babbling whose absolute goals come from the hand
        positions of reflex grasps (``BehaviorBasedBabbling``'s pretraining, as
        many goals as stage 1's per-arm maps): the postures BBB acts from. Stage
        1's whole-workspace maps are the option ``bbb_delta='workspace'``.
        """
        from explauto_bimanual.experiments import BehaviorBasedBabbling

        d = self._stage_dir("bimanual")
        c = self.cfg
        workspace = {arm: self._path("stages", "delta_maps", "delta_%s.npz" % arm) for arm in ("left", "right")}
        metrics = {}
        for k, obj in enumerate(self.objects):
            delta = workspace if self.bbb_delta == "workspace" else None
            xp = self._run_experiment(lambda obj=obj, k=k, delta=delta, **kw: BehaviorBasedBabbling(
                obj, delta_maps=delta, pretrain_iterations=c["cgb_arm"], random_state=self.seed + k,
                eval_every=max(1, c["bbb"][obj] // 8), reacher_samples=c["reacher_samples"], progress=self.progress,
                checkpoint_every=c["checkpoint_every"], **kw), os.path.join(d, obj), c["bbb"][obj])
            xp.bimanual.save(os.path.join(d, "bimanual_%s.npz" % obj))
            for arm, model in xp.delta_models.items():
                model.save(os.path.join(d, "delta_%s_%s.npz" % (obj, arm)))
            metrics[obj] = {"tuples": xp.bimanual.size(), "eval_at": xp.log.eval_at, "mse": _curve(xp.log),
                            "angle": _curve(xp.log, "eval_angle"),
                            "delta_tuples": {arm: m.size() for arm, m in xp.delta_models.items()},
                            "goal_error": _chunks(list(xp.log.logs["goal_error"]), 10)}
        return metrics

    def _trained_bbb(self, obj):
        from explauto_bimanual.experiments import BehaviorBasedBabbling
        from explauto_bimanual.sensorimotor_models.mappings import _Map

        d = self._path("stages", "bimanual")
        delta = {arm: os.path.join(d, "delta_%s_%s.npz" % (obj, arm)) for arm in ("left", "right")}
        bbb = BehaviorBasedBabbling(obj, delta_maps=delta, random_state=self.seed, eval_every=0,
                                    reacher_samples=self.cfg["reacher_samples"], progress=False)
        trained = _Map.load(os.path.join(d, "bimanual_%s.npz" % obj))
        bbb.bimanual.set_state(*trained.get_state())
        return bbb

    def stage_tasks(self):
        from explauto_bimanual import tasks
        from explauto_bimanual.environments.drawing import save_animation

        c = self.cfg
        metrics = {}
        rng = np.random.default_rng(self.seed)
        budget = c["task_actions"]
        for obj in self.objects:
            bbb = self._trained_bbb(obj)
            learner = _load_learner(self._path("stages", "events", "learner_%s.npz" % obj))
            maps = {j: learner.pairs[(6, j)] for j in (0, 3) if (6, j) in learner.pairs}
            pairs = tasks.random_targets(c["task_targets"], rng)
            bi = tasks.evaluate_task(lambda s, t, bbb=bbb: tasks.peg_in_hole(bbb, s, t, max_actions=budget), pairs)
            single = tasks.evaluate_task(lambda s, t, bbb=bbb, maps=maps: tasks.single_arm_push(
                bbb, maps, s, t, max_actions=budget), pairs) if maps else {"success_rate": float("nan"), "n": 0}
            pull_bi = tasks.pull_toward_body(bbb, max_actions=c["task_actions"])
            pull_single = tasks.pull_toward_body(bbb, method="single_arm", maps=maps,
                                                 max_actions=c["task_actions"]) if maps else None
            metrics[obj] = {"peg_in_hole": {"bimanual": _summary(bi), "single_arm": _summary(single)},
                            "pull_toward": {"bimanual": pull_bi.to_dict(),
                                            "single_arm": None if pull_single is None else pull_single.to_dict()}}
            if obj == self.objects[0]:
                # the figure and animation show the first successful episode (the first one if none succeeded)
                ok = [k for k, r in enumerate(bi["results"]) if r["success"]]
                start, target = pairs[ok[0] if ok else 0]
                episode = tasks.peg_in_hole(bbb, start, target, max_actions=c["task_actions"], record=True)
                if episode.trajectory is not None:
                    shape = [g for g in bbb.robot.world.geometry() if g.get("role") == "object"]
                    for g in shape:
                        g["body"] = -1
                    save_animation(bbb.robot, episode.trajectory, self._path("figures", "peg_in_hole.gif"),
                                   every=12, fps=15, target={"geometry": shape, "pose": target},
                                   limits=(-2.2, 2.2, -0.6, 2.6))
                self._plot_episode(bbb, episode)
                metrics["animation_episode"] = episode.to_dict()
        return metrics

    def _plot_episode(self, bbb, episode):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from explauto_bimanual.affordances import _object_outline

        spec = bbb.robot.world.object_spec
        fig, ax = plt.subplots(figsize=(5, 5))
        for k, pose in enumerate(episode.path):
            _object_outline(ax, spec, pose, edgecolor=plt.cm.viridis(k / max(1, len(episode.path) - 1)), lw=0.8)
        _object_outline(ax, spec, episode.target, edgecolor="k", ls="--", lw=1.5)
        ax.plot(episode.path[:, 0], episode.path[:, 1], "-", color="0.4", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlim(-1.6, 1.6)
        ax.set_ylim(-0.2, 2.6)
        ax.set_title("peg-in-hole: %d actions, %s (error %.2f)" % (episode.actions,
                                                                  "success" if episode.success else "not reached",
                                                                  episode.position_error), fontsize=9)
        fig.savefig(self._path("figures", "fig8_peg_in_hole.png"), dpi=90)
        plt.close(fig)

    def stage_transfer(self):
        from explauto_bimanual import affordances as A
        from explauto_bimanual.environments import BimanualTorso
        from explauto_bimanual.experiments import ContextGoalBabbling, EventBasedLearning, arm_reacher
        from explauto_bimanual.sensorimotor_models import ContextNearestNeighbor

        c = self.cfg
        d = self._stage_dir("transfer")
        human = ContextNearestNeighbor.load(self._path("stages", "delta_maps", "delta_both.npz"))
        # motor maps: the human body's delta map on the long-forearm body's tests, then relearned
        probe = ContextGoalBabbling("long_forearm_delta", random_state=self.seed + 7, eval_every=0,
                                    n_tests=max(10, c["n_tests"]), error="norm", progress=False)
        fresh_sm = probe.sm
        probe.sm = human
        before = probe.evaluate_all()
        relearn = self._run_experiment(lambda **kw: ContextGoalBabbling(
            "long_forearm_delta", random_state=self.seed + 7, eval_every=0, n_tests=max(10, c["n_tests"]),
            error="norm", progress=self.progress, checkpoint_every=c["checkpoint_every"], **kw),
            os.path.join(d, "relearn"), c["transfer_cgb"])
        after = relearn.evaluate_all()
        probe.sm = fresh_sm
        same_body = ContextGoalBabbling("delta", random_state=self.seed + 7, eval_every=0,
                                        n_tests=max(10, c["n_tests"]), error="norm", progress=False)
        same_body.sm = human
        reference = same_body.evaluate_all()
        # sensory maps: the human body's object maps on the long-forearm body's held-out events
        learner = _load_learner(self._path("stages", "events", "learner_box.npz"))
        long_play = EventBasedLearning("box", body="long_forearm", random_state=self.seed + 8, eval_every=0,
                                       n_tests=c["ebl_tests"], reacher_samples=c["reacher_samples"], progress=False)
        human_play = EventBasedLearning("box", random_state=self.seed + 8, eval_every=0, n_tests=c["ebl_tests"],
                                        reacher_samples=c["reacher_samples"], progress=False)
        sensory_new = float(np.mean(learner.prediction_errors(long_play._tests)))
        sensory_same = float(np.mean(learner.prediction_errors(human_play._tests)))
        no_map = float(np.mean([float(np.sum(t[5] ** 2)) for t in long_play._tests]))
        # AG validity on the new body: the human-learned f_6,3 against pushes by the long arm, and (the
        # reference) by the human arm, same poses and procedure
        f = learner.pairs.get((6, 3))
        agreement = {}
        for body in ("human", "long_forearm"):
            robot = BimanualTorso(body, obj="box")
            reacher = arm_reacher(robot, "right", c["reacher_samples"], 3)
            values = []
            for pose in ((0.5, 1.0, 0.0), (0.3, 1.3, 0.0)):
                if f is None or not f.size():
                    continue
                probe_ag = A.probe_gradient(robot, pose, actuator="right", n_directions=c["probes"], reacher=reacher)
                values.append(A.direction_agreement(A.predict_probes(f, probe_ag).effect, probe_ag.effect))
            agreement[body] = _nanmean(values)
        return {"motor": {"human_map_on_human_body": float(np.mean(reference["absolute"])),
                          "human_map_on_long_forearm": float(np.mean(before["absolute"])),
                          "relearned_on_long_forearm": float(np.mean(after["absolute"])),
                          "relearn_iterations": relearn.current_step},
                "sensory": {"human_maps_on_human_events": sensory_same,
                            "human_maps_on_long_forearm_events": sensory_new, "no_map_baseline": no_map},
                "ag_agreement_long_forearm": agreement["long_forearm"], "ag_agreement_human": agreement["human"]}

    # ------------------------------------------------------------------ report
    def write_report(self):
        from explauto_bimanual.reporting import make_figures, make_report

        make_figures(self)
        metrics = dict(self.metrics)
        metrics["scale"], metrics["seed"], metrics["objects"] = self.scale, self.seed, list(self.objects)
        metrics["stage_seconds"] = self.timings
        metrics["paper"] = PAPER
        atomic_write_text(self._path("metrics.json"), json.dumps(metrics, indent=2, default=_json))
        path = self._path("report.md")
        atomic_write_text(path, make_report(self, metrics))
        return path


def _nanmean(values):
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def _chunks(values, n):
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return []
    return [float(c.mean()) for c in np.array_split(v, min(n, len(v)))]


def _summary(result):
    return {k: v for k, v in result.items() if k != "results"}


def _json(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    raise TypeError(repr(obj))


def run_study(out, scale="quick", seed=0, resume=False, force=False, progress=None, objects=OBJECTS,
              restart_stale=False):
    """Run the study; returns the path of ``report.md``."""
    with Study(out, scale, seed, resume=resume, force=force, progress=progress, objects=objects,
               restart_stale=restart_stale) as study:
        return study.run()


def code_fingerprint():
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


_FINGERPRINT = None
