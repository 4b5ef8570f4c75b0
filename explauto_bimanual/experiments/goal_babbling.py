"""Context Goal Babbling (paper Algorithm 1) and the absolute goal-babbling baseline (Fig. 4d).

``ContextGoalBabbling`` learns the delta motor map f^Δm(m, Δm) = <m, s, Δs>
(both arms jointly, <s0, s3>, or one arm) by interleaving absolute and delta
goals::

    with probability p_abs:                       # absolute goal (line 1-2)
        s_goal <- sample the reachability maps
        m <- g_abs(s_goal); go to m
    <m, s> <- current state                        # line 3
    Δs_goal <- interest model given the context s  # line 4
    Δm <- g^Δm(m, s, Δs_goal)                      # line 5
    Δs <- execute Δm                               # line 6
    update f^Δm with <m, Δm>, <s, Δs>              # line 7
    update the interest model with <s, Δs_goal>    # line 8
    every eval point: forward and inverse errors on test goals (test_goals)

g_abs (an :class:`~explauto_bimanual.sensorimotor_models.AbsoluteMap`) and the
reachability maps of the end-effectors are learned along the way from every
position the arms reach (or passed in, e.g. from event-based learning).

Both experiments evaluate on fixed reachable test sets (``test_goals='reachable'``)
or with the authors' protocol (``'authors'``, :mod:`.authors_protocol`): goals
from fixed occupancy maps of the end-effectors, plus a uniform Δs for the
delta map, redrawn at every evaluation.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from explauto_bimanual._validation import check_array, check_choice, check_int, check_random_state, check_real
from explauto_bimanual.interest_models import ReachabilityMaps
from explauto_bimanual.sensorimotor_models import AbsoluteMap, exploiting

from ._build import build_environment, build_interest_model, build_sensorimotor_model
from .authors_protocol import check_test_goals, evaluate_absolute, evaluate_delta, occupancy_maps
from .base import BimanualExperiment, ExperimentConfigError, check_seed, make_agent, register_experiment, spawn_seeds

if TYPE_CHECKING:
    from explauto_bimanual.environments import BimanualTorso

__all__ = ["AbsoluteGoalBabbling", "ContextGoalBabbling"]


def _check_delta_env(env: Any, owner: str) -> None:
    if getattr(env, "mode", None) != "delta":
        raise ExperimentConfigError("%s needs a delta-mode bimanual_torso configuration (m, dm | s, ds); got an "
                                    "environment of mode %r" % (owner, getattr(env, "mode", None)))


@register_experiment
class ContextGoalBabbling(BimanualExperiment):
    """Context Goal Babbling of the delta motor map (paper Algorithm 1, Fig. 4e).

    Parameters
    ----------
    environment_config : str, default='delta'
        A delta configuration of ``'bimanual_torso'``: ``'delta'`` (both arms,
        f^Δm(m, Δm) = <m, s0, s3, Δs0, Δs3>), ``'delta_left'``, ``'delta_right'``,
        ``'long_forearm_delta'``...
    sensorimotor_model : (name, config), default=('context_nn', 'default')
        Registered explauto sensorimotor model for f^Δm (10 % exploration noise).
    interest_model : (name, config), default=('context_discretized_progress', 'default')
        Registered interest model with ``sample_given_context`` for the delta goals.
    p_abs : float in [0, 1], default=1/6
        Probability of an absolute goal before a delta goal (the original code
        interleaved 1 absolute goal per 5 delta goals: 1/6).
    schedule : {'random', 'fixed'}, default='random'
        'random': absolute goals with probability ``p_abs`` (the paper's
        th_abs); 'fixed': one every ``round(1 / p_abs)`` iterations (the code).
    absolute_goals : {'reachability', 'uniform'}, default='reachability'
        Absolute goals from the end-effectors' reachability maps (paper) or
        uniform in the sensory bounds (the code).
    n_bootstrap : int, default=5
        Random absolute postures before the first delta goal (g_abs and the
        maps start empty).
    n_tests : int, default=5
        Size of the inverse and forward test sets (the paper's 5 goals).
    test_goals : {'reachable', 'authors'}, default='reachable'
        'reachable': fixed test sets, each test a posture reached from rest
        and a delta command run from it (so every goal is reachable), errors
        as ``error`` says. 'authors': the authors' protocol
        (:mod:`.authors_protocol`), ``n_tests`` goals redrawn at every
        evaluation, positions from fixed occupancy maps of the end-effectors
        and Δs uniform in [-1, 1] per coordinate (mostly out of reach); the
        errors are the authors' whatever ``error`` says: unsquared norm for
        the inverse ('absolute') and 'context' measures, squared for
        'forward'. The goals of each evaluation are logged as ``eval_goals``.
    eval_every : int, default=5
        Evaluate every this many iterations (0: only through ``evaluate_at``).
    evaluation : {'absolute', 'context', 'forward'}, default='absolute'
        The measure reported as explauto's ``eval_errors`` (all three are
        logged, see :meth:`_evaluate`): 'absolute' is the authors' Fig. 4e
        evaluation, 'context' the pure g^Δm(m, s, Δs) query.
    error : {'squared', 'norm'}, default='squared'
        Evaluation error per test of the 'reachable' test goals: squared norm
        (the paper's MSE) or the unsquared norm (the code's delta-model
        inverse error).
    update_threshold : float, optional
        Store a tuple only if the forward prediction error exceeds it.
    initial_absolute_map : AbsoluteMap, optional
        Tuples to start g_abs with (e.g. an arm's reaching model).
    initial_reachability : ReachabilityMaps, optional
        Maps (indexed 0..n_sips-1 like this experiment's SIPs) to start the
        absolute-goal maps with (e.g. from event-based learning).
    random_state, progress, checkpoint_dir, checkpoint_every, th_error
        See :class:`~.base.BimanualExperiment`.
    """

    kind = "context_goal_babbling"
    canonical_every = 20  # an iteration is one delta command (~1.5 ms), a rebuild ~1 ms
    param_attributes = {"evaluation": "evaluation_kind"}  # explauto's Experiment holds its Evaluation as `evaluation`

    def __init__(self, environment_config: str = "delta",
                 sensorimotor_model: Sequence[str] = ("context_nn", "default"),
                 interest_model: Sequence[str] = ("context_discretized_progress", "default"), *,
                 p_abs: float = 1 / 6, schedule: str = "random", absolute_goals: str = "reachability",
                 n_bootstrap: int = 5, n_tests: int = 5, test_goals: str = "reachable", eval_every: int = 5,
                 evaluation: str = "absolute", error: str = "squared", update_threshold: float | None = None,
                 random_state: int | None = 0, progress: bool | None = None,
                 checkpoint_dir: str | os.PathLike | None = None, checkpoint_every: int = 0,
                 th_error: float | None = None, initial_absolute_map: AbsoluteMap | None = None,
                 initial_reachability: ReachabilityMaps | None = None) -> None:
        owner = "ContextGoalBabbling"
        check_seed(random_state, owner)
        sm_name, sm_conf = tuple(sensorimotor_model)
        im_name, im_conf = tuple(interest_model)
        self.environment_config = environment_config
        self.sensorimotor_model, self.interest_model = (sm_name, sm_conf), (im_name, im_conf)
        self.initial_absolute_map, self.initial_reachability = initial_absolute_map, initial_reachability
        self.p_abs = check_real(p_abs, "p_abs", low=0.0, high=1.0, owner=owner)
        self.schedule = check_choice(schedule, "schedule", ("random", "fixed"), owner=owner)
        self.absolute_goals = check_choice(absolute_goals, "absolute_goals", ("reachability", "uniform"), owner=owner)
        self.n_bootstrap = check_int(n_bootstrap, "n_bootstrap", low=0, high=10**6, owner=owner)
        self.n_tests = check_int(n_tests, "n_tests", low=1, high=10**5, owner=owner)
        self.test_goals = check_test_goals(test_goals, owner)
        self.eval_every = check_int(eval_every, "eval_every", low=0, high=10**9, owner=owner)
        self.error = check_choice(error, "error", ("squared", "norm"), owner=owner)
        self.evaluation_kind = check_choice(evaluation, "evaluation", ("absolute", "context", "forward"),
                                            owner=owner)
        self.update_threshold = None if update_threshold is None else check_real(
            update_threshold, "update_threshold", low=0.0, owner=owner)
        rng0 = check_random_state(random_state, owner=owner)
        seeds = spawn_seeds(rng0, 8)
        env = build_environment("bimanual_torso", environment_config, seeds[0])
        _check_delta_env(env, owner)
        sm = build_sensorimotor_model(env.conf, sm_name, sm_conf, seeds[1])
        im = build_interest_model(env.conf, env.conf.s_dims, im_name, im_conf, seeds[2])
        if not hasattr(im, "sample_given_context"):
            raise ExperimentConfigError("interest model %r cannot sample given a context" % im_name)
        self.n_joints = env.conf.m_ndims // 2
        self.n_s = env.conf.s_ndims // 2
        self.n_sips = self.n_s // 2
        self.abs_map = AbsoluteMap(env.conf.m_mins[: self.n_joints], env.conf.m_maxs[: self.n_joints],
                                   n_sips=self.n_sips, sigma_explo_ratio=0.05, random_state=seeds[3])
        self.reach = ReachabilityMaps(sips=range(self.n_sips), random_state=seeds[4], outside="clip")
        if initial_absolute_map is not None:
            m_init, s_init = initial_absolute_map.model.tuples()
            if m_init.shape[1] != self.n_joints or s_init.shape[1] != self.n_s:
                raise ExperimentConfigError("initial_absolute_map maps %d joints to %d values; this experiment needs "
                                            "%d -> %d" % (m_init.shape[1], s_init.shape[1], self.n_joints, self.n_s))
            self.abs_map.model.update_batch(m_init, s_init)
        if initial_reachability is not None:
            for k in range(self.n_sips):
                self.reach[k].grid = np.array(initial_reachability[k].grid, dtype=float)
        self.sm, self.im = sm, im
        agent = make_agent(env.conf, sm, im)
        self._setup_common(env, agent, random_state, progress, checkpoint_dir, checkpoint_every, th_error)
        self.rng = np.random.default_rng(seeds[5])
        self._authors_seed = seeds[7]
        if self.test_goals == "reachable":
            self._make_tests(seeds[6])
        else:
            occupancy_maps(environment_config)  # built now (once per process), not at the first evaluation
            self.tests = np.zeros((0, 2 * (self.n_joints + self.n_s)))
            self._test_states: list[Any] = []
        self._bootstrapped = False
        if self.eval_every:
            self.evaluate_at([])

    # ------------------------------------------------------------------ dims
    @property
    def robot(self) -> BimanualTorso:
        """The robot of the experiment's environment."""
        return self.env.robot

    def _m_dims(self) -> list[int]:
        return list(range(self.n_joints))

    def _dm_dims(self) -> list[int]:
        return list(range(self.n_joints, 2 * self.n_joints))

    def _inverse_in_dims(self) -> list[int]:
        return self._m_dims() + list(self.env.conf.s_dims)

    # ------------------------------------------------------------------ test sets
    def _make_tests(self, seed: int) -> None:
        """Fixed reachable tests: a posture reached from rest (goto), then a delta command.

        Each test keeps the robot state at its posture, so evaluations start
        from exactly the same physical state.
        """
        env = build_environment("bimanual_torso", self.environment_config, seed)
        rng = np.random.default_rng(seed)
        lo, hi = env.conf.m_mins[: self.n_joints], env.conf.m_maxs[: self.n_joints]
        arm = None if env.arm == "both" else env.arm
        tests, states = [], []
        for _ in range(self.n_tests):
            env.reset()
            env.robot.goto(lo + (hi - lo) * rng.random(self.n_joints), arm=arm)
            states.append(env.robot.snapshot())
            m = env.robot.joint_angles()[env._joints]
            dm = rng.uniform(-1, 1, self.n_joints)
            s = env._positions()
            env.robot.delta(dm, arm=arm)
            tests.append(np.concatenate([m, dm, s, env._positions() - s]))
        self.tests = np.array(tests)
        self._test_states = states

    @staticmethod
    def _full_angles(env: Any, m: npt.ArrayLike) -> np.ndarray:
        q = env.robot.joint_angles().copy()
        q[env._joints] = m
        return q

    def _testcases_for_log(self) -> list[np.ndarray]:
        n = self.n_joints
        return [t[2 * n:] for t in self.tests]

    # ------------------------------------------------------------------ algorithm
    def _absolute_goal(self) -> None:
        """Lines 1-2: a feasible absolute goal, reached through g_abs."""
        env, robot = self.env, self.robot
        conf = env.conf
        n = self.n_joints
        arm = None if env.arm == "both" else env.arm
        if self.abs_map.size() == 0 or not self._bootstrapped:
            m = conf.m_mins[:n] + (conf.m_maxs[:n] - conf.m_mins[:n]) * self.rng.random(n)
            goal = np.full(self.n_s, np.nan)
        else:
            if self.absolute_goals == "reachability":
                goal = self.reach.sample(range(self.n_sips), 1)[0]
            else:
                lo, hi = conf.s_mins[: self.n_s], conf.s_maxs[: self.n_s]
                goal = lo + (hi - lo) * self.rng.random(self.n_s)
            m = self.abs_map.inverse(goal)
        env.reset()
        robot.goto(m, arm=arm)
        env._sync_current()
        self._observe_absolute()
        self.log.add("absolute_goal", np.concatenate([goal, env.current_sensori_position]))

    def _observe_absolute(self) -> None:
        m = self.env.current_motor_position
        s = self.env.current_sensori_position
        self.abs_map.update(m, s)
        for k in range(self.n_sips):
            self.reach.add(k, s[2 * k:2 * k + 2])

    def _wants_absolute(self) -> bool:
        if not self._bootstrapped:
            if self.current_step <= self.n_bootstrap:
                return True  # motor babbling of absolute postures first
            self._bootstrapped = True
        if self.p_abs <= 0:
            return False
        if self.schedule == "fixed":
            period = max(1, int(round(1.0 / self.p_abs)))
            return self.current_step % period == 1 % period
        return self.rng.random() < self.p_abs

    def _iteration(self) -> None:
        env = self.env
        n, ns = self.n_joints, self.n_s
        if self._wants_absolute():
            self._absolute_goal()
        m = env.current_motor_position.copy()
        s = env.current_sensori_position.copy()
        ds_goal = np.asarray(self.im.sample_given_context(s, list(range(ns))), dtype=float)
        if self.sm.size() == 0:
            dm = env.conf.m_mins[n:] + (env.conf.m_maxs[n:] - env.conf.m_mins[n:]) * self.rng.random(n)
        else:
            dm = np.asarray(self.sm.infer(self._inverse_in_dims(), self._dm_dims(), np.concatenate([m, s, ds_goal])),
                            dtype=float)
        mdm = env.compute_motor_command(np.concatenate([m, dm]))
        sds = env.update(mdm, reset=False)
        if self.update_threshold is None:
            self.sm.update(mdm, sds)
        else:
            self.sm.update(mdm, sds, threshold=self.update_threshold)
        self.im.update(np.concatenate([mdm, s, ds_goal]), np.concatenate([mdm, sds]))
        self._observe_absolute()
        err = float(np.sum((sds[ns:] - ds_goal) ** 2))
        self.log.add("goal_error", err)
        self.log.add("tuples", self.sm.size())
        self._emit(np.concatenate([s, ds_goal]), mdm, sds, [], [])

    def _emit(self, choice: npt.ArrayLike, inference: npt.ArrayLike, perception: npt.ArrayLike, motor: npt.ArrayLike,
              sensori: npt.ArrayLike) -> None:
        ag = self.ag
        ag.emit("choice", np.array(choice, dtype=float))
        ag.emit("inference", np.array(inference, dtype=float))
        ag.emit("perception", np.array(perception, dtype=float))
        # motor/sensori were emitted by env.update

    # ------------------------------------------------------------------ evaluation
    def _evaluate(self) -> list[float]:
        """Errors on the test goals, logged; the kind named by ``evaluation`` is returned (``eval_errors``).

        Logs ``eval_forward``, ``eval_context`` and ``eval_absolute`` (one
        error per test), and with ``test_goals='authors'`` the goals drawn,
        ``eval_goals`` (n_tests x (s, Δs)).
        """
        errors, goals = self._evaluate_tests()
        for kind in ("forward", "context", "absolute"):
            self.log.add("eval_" + kind, np.array(errors[kind]))
        if goals is not None:
            self.log.add("eval_goals", goals)
        return errors[self.evaluation_kind]

    def evaluate_all(self) -> dict[str, list[float]]:
        """Errors of the current map on its test goals, without logging or changing the run.

        Returns ``{'forward': [...], 'context': [...], 'absolute': [...]}``, one
        error per test. With ``test_goals='reachable'`` (fixed reachable test
        set; ``error`` = 'squared' or 'norm'):

        * forward: f^Δm(m, Δm) vs the observed (s, Δs);
        * context: from the test posture, Δm = g^Δm(m, s, Δs_goal), executed; error on Δs;
        * absolute (the authors' evaluation, Fig. 4e): (m, Δm) = inverse of
          (s_goal, Δs_goal), executed from the rest posture; error on (s, Δs).

        With ``test_goals='authors'``: the same three measures on the goals of
        the authors' protocol for the current step (see
        :func:`.authors_protocol.evaluate_delta`).
        """
        return self._evaluate_tests()[0]

    def _evaluate_tests(self) -> tuple[dict[str, list[float]], np.ndarray | None]:
        """:meth:`evaluate_all`'s errors, and the authors' goals (None for the reachable test set)."""
        env, robot = self.env, self.robot
        n, ns = self.n_joints, self.n_s
        if not hasattr(self.sm, "mode"):
            raise ExperimentConfigError("the sensorimotor model has no explore/exploit mode")
        saved = robot.snapshot()
        saved_current = (env.current_motor_position.copy(), env.current_sensori_position.copy())
        context, absolute, forward = [], [], []
        arm = None if env.arm == "both" else env.arm
        m_dims, dm_dims = self._m_dims(), self._dm_dims()
        try:
            with exploiting(self.sm):
                if self.test_goals == "authors":
                    return evaluate_delta(self)
                eval_rng = np.random.default_rng(12345)  # untrained model: random commands (explauto's bootstrap)
                lo, hi = env.conf.m_mins[:n], env.conf.m_maxs[:n]
                for t, state in zip(self.tests, self._test_states):
                    m, dm, s, ds = t[:n], t[n:2 * n], t[2 * n:2 * n + ns], t[2 * n + ns:]
                    if self.sm.size() == 0:
                        forward.append(self._err(np.concatenate([s, ds])))
                        dm_hat = eval_rng.uniform(-1, 1, n)
                        m_abs, dm_abs = lo + (hi - lo) * eval_rng.random(n), eval_rng.uniform(-1, 1, n)
                    else:
                        pred = np.asarray(self.sm.forward_prediction(np.concatenate([m, dm])), dtype=float)
                        forward.append(self._err(pred - np.concatenate([s, ds])))
                        dm_hat = np.asarray(self.sm.infer(self._inverse_in_dims(), dm_dims,
                                                          np.concatenate([m, s, ds])), dtype=float)
                        mdm = np.asarray(self.sm.infer(list(env.conf.s_dims), m_dims + dm_dims,
                                                       np.concatenate([s, ds])), dtype=float)
                        m_abs, dm_abs = mdm[:n], mdm[n:]
                    robot.restore(state)
                    s0 = env._positions()
                    robot.delta(np.clip(dm_hat, -1, 1), arm=arm)
                    context.append(self._err(env._positions() - s0 - ds))
                    env.reset()
                    robot.goto(m_abs, arm=arm)
                    s1 = env._positions()
                    robot.delta(np.clip(dm_abs, -1, 1), arm=arm)
                    absolute.append(self._err(np.concatenate([s1 - s, env._positions() - s1 - ds])))
        finally:
            robot.restore(saved)
            env.current_motor_position, env.current_sensori_position = saved_current
        return {"forward": forward, "context": context, "absolute": absolute}, None

    def _err(self, diff: npt.ArrayLike) -> float:
        sq = float(np.sum(np.asarray(diff) ** 2))
        return sq if self.error == "squared" else float(np.sqrt(sq))

    # ------------------------------------------------------------------ state
    def _components(self) -> dict[str, Any]:
        comps = {"env": self.env, "sm": self.sm, "im": self.im, "abs_map": self.abs_map, "reach": self.reach}
        for name, c in comps.items():
            if not (hasattr(c, "get_state") and hasattr(c, "set_state")):
                raise ExperimentConfigError("component %r (%s) cannot be checkpointed" % (name, type(c).__name__))
        return comps

    def _extra_state(self) -> dict[str, Any]:
        return {"bootstrapped": self._bootstrapped}

    def _load_extra_state(self, extra: dict[str, Any]) -> None:
        self._bootstrapped = bool(extra["bootstrapped"])

    @classmethod
    def from_settings(cls, settings: Any, **kwargs: Any) -> ContextGoalBabbling:
        """Build from explauto ``make_settings(...)`` (environment ``'bimanual_torso'``, goal babbling)."""
        if settings.environment != "bimanual_torso" or settings.babbling_mode != "goal":
            raise ExperimentConfigError("ContextGoalBabbling needs settings for 'bimanual_torso' in 'goal' babbling; "
                                        "got %r / %r" % (settings.environment, settings.babbling_mode))
        return cls(settings.environment_config, (settings.sensorimotor_model, settings.sensorimotor_model_config),
                   (settings.interest_model, settings.interest_model_config), **kwargs)


@register_experiment
class AbsoluteGoalBabbling(BimanualExperiment):
    """Goal babbling of the absolute map f^abs(m) = <s0, s3> (the paper's Fig. 4d baseline).

    Each iteration: a goal from the interest model, m = g^abs(goal) (with
    exploration noise), a move from the rest posture to m, and an update with
    the joint angles actually reached. Evaluation: squared (or unsquared)
    error on fixed reachable goals, or the authors' protocol.

    Parameters
    ----------
    environment_config : str, default='default'
        An absolute configuration of ``'bimanual_torso'``.
    sensorimotor_model, interest_model : (name, config)
    test_goals : {'reachable', 'authors'}, default='reachable'
        'reachable': ``n_tests`` fixed goals, each the outcome of a random
        command from rest, errors as ``error`` says. 'authors': the authors'
        protocol (:func:`.authors_protocol.evaluate_absolute`), ``n_tests``
        goals redrawn at every evaluation from fixed occupancy maps of the
        end-effectors (logged as ``eval_goals``), squared error whatever
        ``error`` says.
    n_tests, eval_every, error, random_state, progress, checkpoint_dir, checkpoint_every, th_error
        As :class:`ContextGoalBabbling` (``error`` applies to the 'reachable' goals).
    """

    kind = "absolute_goal_babbling"

    def __init__(self, environment_config: str = "default",
                 sensorimotor_model: Sequence[str] = ("context_nn", "default"),
                 interest_model: Sequence[str] = ("context_discretized_progress", "default"), *, n_tests: int = 5,
                 test_goals: str = "reachable", eval_every: int = 5, error: str = "squared",
                 random_state: int | None = 0, progress: bool | None = None,
                 checkpoint_dir: str | os.PathLike | None = None, checkpoint_every: int = 0,
                 th_error: float | None = None) -> None:
        owner = "AbsoluteGoalBabbling"
        check_seed(random_state, owner)
        sm_name, sm_conf = tuple(sensorimotor_model)
        im_name, im_conf = tuple(interest_model)
        self.environment_config = environment_config
        self.sensorimotor_model, self.interest_model = (sm_name, sm_conf), (im_name, im_conf)
        self.n_tests = check_int(n_tests, "n_tests", low=1, high=10**5, owner=owner)
        self.test_goals = check_test_goals(test_goals, owner)
        self.eval_every = check_int(eval_every, "eval_every", low=0, high=10**9, owner=owner)
        self.error = check_choice(error, "error", ("squared", "norm"), owner=owner)
        rng0 = check_random_state(random_state, owner=owner)
        seeds = spawn_seeds(rng0, 6)
        env = build_environment("bimanual_torso", environment_config, seeds[0])
        if getattr(env, "mode", None) != "absolute":
            raise ExperimentConfigError("%s needs an absolute bimanual_torso configuration; %r is %r"
                                        % (owner, environment_config, getattr(env, "mode", None)))
        self.sm = build_sensorimotor_model(env.conf, sm_name, sm_conf, seeds[1])
        self.im = build_interest_model(env.conf, env.conf.s_dims, im_name, im_conf, seeds[2])
        agent = make_agent(env.conf, self.sm, self.im)
        self._setup_common(env, agent, random_state, progress, checkpoint_dir, checkpoint_every, th_error)
        self.rng = np.random.default_rng(seeds[3])
        from explauto_bimanual.environments import testcases

        self._authors_seed = seeds[5]
        if self.test_goals == "reachable":
            self.tests = testcases(environment_config, n_samples=self.n_tests, seed=seeds[4] % (2**31))
        else:
            occupancy_maps(environment_config)  # built now (once per process), not at the first evaluation
            self.tests = np.zeros((0, env.conf.s_ndims))
        if self.eval_every:
            self.evaluate_at([])

    def _testcases_for_log(self) -> list[np.ndarray]:
        return list(self.tests)

    def _iteration(self) -> None:
        env = self.env
        goal = np.asarray(self.im.sample(), dtype=float)
        if self.sm.size() == 0:
            m = env.conf.m_mins + env.conf.m_ranges * self.rng.random(env.conf.m_ndims)
        else:
            try:
                m = np.asarray(self.sm.inverse_prediction(goal), dtype=float)
            except Exception as exc:  # explauto bootstrap
                if type(exc).__name__ != "ExplautoBootstrapError":
                    raise
                m = env.conf.m_mins + env.conf.m_ranges * self.rng.random(env.conf.m_ndims)
        m = env.compute_motor_command(m)
        s = env.update(m, reset=True)
        reached = env.current_motor_position.copy()  # the joint angles actually reached
        reached = np.clip(reached, env.conf.m_mins, env.conf.m_maxs)
        self.sm.update(reached, s)
        self.im.update(np.concatenate([m, goal]), np.concatenate([reached, s]))
        self.log.add("goal_error", float(np.sum((s - goal) ** 2)))
        self.log.add("tuples", self.sm.size())
        self.ag.emit("choice", goal)
        self.ag.emit("inference", m)
        self.ag.emit("perception", s)

    def _evaluate(self) -> list[float]:
        """Inverse errors on the test goals (``eval_errors``); the authors' goals are logged as ``eval_goals``."""
        env, robot = self.env, self.env.robot
        saved = robot.snapshot()
        errors: list[float] = []
        try:
            with exploiting(self.sm):
                if self.test_goals == "authors":
                    errors, goals = evaluate_absolute(self)
                    self.log.add("eval_goals", goals)
                # the reachable test set (empty with the authors' goals)
                for g in self.tests:
                    if self.sm.size() == 0:
                        errors.append(float(np.sum(g**2)))
                        continue
                    m = env.compute_motor_command(np.asarray(self.sm.inverse_prediction(g), dtype=float))
                    s = env.update(m, reset=True, log=False)
                    sq = float(np.sum((s - g) ** 2))
                    errors.append(sq if self.error == "squared" else float(np.sqrt(sq)))
        finally:
            robot.restore(saved)
            env._sync_current()
        return errors

    def reach(self, goals: npt.ArrayLike) -> dict[str, np.ndarray]:
        """Reach each goal with the learned map as the evaluation does (exploit mode): examples of Fig. 4a-c.

        For each goal, m = g^abs(goal), then the rest posture and a move to m.

        Parameters
        ----------
        goals : (n, s_ndims) array
            Sensory goals (the end-effectors' positions, e.g. <s0, s3>).

        Returns
        -------
        dict
            ``goals`` (n, s_ndims), ``reached`` (n, s_ndims), ``commands`` (n, m_ndims) and ``body_poses``
            (n, n_bodies, 3): the world's bodies after each move. The robot's state and the model's mode are
            restored afterwards; nothing is logged or learned.
        """
        env, robot = self.env, self.env.robot
        goals = check_array(goals, "goals", shape=(None, env.conf.s_ndims), owner="AbsoluteGoalBabbling.reach")
        if len(goals) == 0:
            raise ValueError("The 'goals' parameter of AbsoluteGoalBabbling.reach must hold at least one goal. Got "
                             "an array of shape %s instead." % (goals.shape,))
        if self.sm.size() == 0:
            raise ValueError("AbsoluteGoalBabbling.reach: the map is empty; run the experiment first")
        saved = robot.snapshot()
        reached, commands, poses = [], [], []
        try:
            with exploiting(self.sm):
                for g in goals:
                    m = env.compute_motor_command(np.asarray(self.sm.inverse_prediction(g), dtype=float))
                    reached.append(env.update(m, reset=True, log=False))
                    commands.append(m)
                    poses.append(robot.world.body_poses())
        finally:
            robot.restore(saved)
            env._sync_current()
        return {"goals": goals.copy(), "reached": np.array(reached, dtype=float),
                "commands": np.array(commands, dtype=float), "body_poses": np.array(poses, dtype=float)}

    def _components(self) -> dict[str, Any]:
        return {"env": self.env, "sm": self.sm, "im": self.im}

    @classmethod
    def from_settings(cls, settings: Any, **kwargs: Any) -> AbsoluteGoalBabbling:
        """Build from explauto ``make_settings(...)`` (environment ``'bimanual_torso'``, an absolute configuration)."""
        if settings.environment != "bimanual_torso":
            raise ExperimentConfigError("AbsoluteGoalBabbling needs settings for 'bimanual_torso'")
        return cls(settings.environment_config, (settings.sensorimotor_model, settings.sensorimotor_model_config),
                   (settings.interest_model, settings.interest_model_config), **kwargs)
