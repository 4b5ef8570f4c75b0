"""Behavior-Based Babbling (paper Algorithm 3): learning the bimanual map while a reflex holds the object.

Each iteration is one action::

    <s_l, s_r, s_obj> <- ReactiveBehaviorLoop()          # line 11: grasp reflex, both hands on the object
    <Δs_obj, α>_goal <- interest model given s_obj       # line 12
    <Δs_l, Δs_r> <- g^Δs(s_obj, Δs_obj, α)              # line 13: the bimanual map's inverse
    Δm <- g_l^Δm(m_l, s_l, Δs_l) ∪ g_r^Δm(m_r, s_r, Δs_r)  # line 14 (IndividualArmMode)
          or g^Δm(m, s_l, s_r, Δs_l, Δs_r)               # line 15 (joint mode)
    execute Δm, observe <Δs_l, Δs_r, Δs_obj, α>          # line 16
    update f^Δs with <Δs_l, Δs_r, s_obj> -> <s_obj, Δs_obj, α>   # line 17 (only the sensory map)
    update the interest model                             # line 18

Δs are displacements over the 25-step delta command, so the bimanual map's
hand movements are what the delta motor maps (g^Δm) take as goals. The delta
motor maps come from Context Goal Babbling: saved maps are loaded
(``delta_maps=``) or, by default, learned first with
:class:`~.goal_babbling.ContextGoalBabbling` (``pretrain_iterations``).

Evaluation, two protocols:

* ours (``eval_every``): the 16 fixed directions of the authors' code (object
  displacement of ``eval_magnitude`` at angles k π/8, α = 0) from one fixed
  grasp, on a snapshot of the world: the squared error of <Δs_obj, α>
  (``eval_errors``) and the angle between the goal and the observed object
  motion (``'eval_angle'``);
* the authors' (``authors_eval_every``, off by default; their Fig. 7d): one
  evaluation action after every k training actions, inside the running
  episode, from wherever the reflex holds the object. The goal is one of the
  16 directions (magnitude ``authors_eval_magnitude``, α = 0) drawn at random,
  the maps are queried in exploit mode and nothing is updated. The entry
  [angle between goal and object displacement (rad), ‖goal − displacement‖] is
  logged (``'authors_eval'``, with the training step in ``'authors_eval_at'``)
  only when both end-effector haptics exceed 0.2 and the object's and both
  hands' displacements are at least 0.001, as the authors' filter did.
  :func:`sliding_mean` gives the figure's 100-entry curve.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from explauto_bimanual._validation import (
    check_array,
    check_choice,
    check_int,
    check_random_state,
    check_real,
    rng_state,
    set_rng_state,
)
from explauto_bimanual.environments import BimanualTorso
from explauto_bimanual.interest_models import ReachabilityMaps
from explauto_bimanual.sensorimotor_models import AbsoluteMap, BimanualMap, ContextNearestNeighbor, exploiting

from ._build import build_interest_model, object_configuration
from .base import (
    BimanualExperiment,
    ExperimentConfigError,
    NullSensorimotorModel,
    check_seed,
    make_agent,
    register_experiment,
    spawn_seeds,
)
from .behaviors import GraspReflex, arm_reacher
from .goal_babbling import ContextGoalBabbling

if TYPE_CHECKING:
    from explauto_bimanual.environments import RobotState

__all__ = ["AUTHORS_EVAL_HAPTIC", "AUTHORS_EVAL_MIN_DISPLACEMENT", "BEHIND_GRASP", "BehaviorBasedBabbling",
           "GRASP_DISTANCE", "authors_eval_entry", "sliding_mean"]

#: Reflex hand distance from the object centre per object (half width at the centre's height).
GRASP_DISTANCE = {"box": 0.35, "circle": 0.45, "triangle": 0.3}

#: The 'behind' reflex's ``(ini_far, spread)`` per object: the hands 0.7 of the near face's half width from the
#: centre in x (box 0.35, circle 0.45, the triangle's base 0.45) and, in y, at the near face there (box 0.35,
#: circle sqrt(0.45² − 0.315²) = 0.32, the triangle's base 0.45) plus the last link's half width (0.055, rounded
#: up to 0.06), which touches the face with its upper side.
BEHIND_GRASP = {"box": (0.41, 0.245), "circle": (0.38, 0.315), "triangle": (0.51, 0.315)}

#: The authors' evaluation keeps an action only if both end-effector haptics exceed this (h0, h3 > 0.2).
AUTHORS_EVAL_HAPTIC = 0.2
#: ... and the object's and both hands' displacements are at least this long (their ``>= 0.001``).
AUTHORS_EVAL_MIN_DISPLACEMENT = 0.001


def authors_eval_entry(goal: npt.ArrayLike, d_obj: npt.ArrayLike, d_left: npt.ArrayLike, d_right: npt.ArrayLike,
                       h_left: float, h_right: float) -> np.ndarray | None:
    """The authors' evaluation entry of one action, or None when their filter drops it.

    Parameters
    ----------
    goal : array-like (2,)
        Wanted object displacement.
    d_obj, d_left, d_right : array-like (2,)
        Observed displacements of the object and of the left and right end-effectors.
    h_left, h_right : float
        Haptic signals of the end-effectors (SIPs 0 and 3) after the action.

    Returns
    -------
    ndarray (2,) or None
        ``[angle, distance]``: the unsigned angle (rad, in [0, π]) between
        ``goal`` and ``d_obj`` and ``‖goal − d_obj‖``; None unless both haptics
        are above :data:`AUTHORS_EVAL_HAPTIC` and all three displacement norms
        are at least :data:`AUTHORS_EVAL_MIN_DISPLACEMENT`.
    """
    owner = "authors_eval_entry"
    g = check_array(goal, "goal", shape=(2,), owner=owner)
    if not np.linalg.norm(g) > 0:
        raise ValueError("The 'goal' parameter of %s must be a non-zero displacement (its angle with the object's "
                         "is measured). Got %r instead." % (owner, goal))
    v = check_array(d_obj, "d_obj", shape=(2,), owner=owner)
    hands = [check_array(d, name, shape=(2,), owner=owner) for d, name in ((d_left, "d_left"), (d_right, "d_right"))]
    haptics = [check_real(h, name, owner=owner) for h, name in ((h_left, "h_left"), (h_right, "h_right"))]
    if not all(h > AUTHORS_EVAL_HAPTIC for h in haptics):
        return None
    if not all(np.linalg.norm(d) >= AUTHORS_EVAL_MIN_DISPLACEMENT for d in [v, *hands]):
        return None
    cos = float(g @ v) / (float(np.linalg.norm(g)) * float(np.linalg.norm(v)))
    return np.array([float(np.arccos(np.clip(cos, -1.0, 1.0))), float(np.linalg.norm(g - v))])


def sliding_mean(values: npt.ArrayLike, window: int = 100, *, partial: bool = True) -> np.ndarray:
    """Mean of each entry's trailing window: the learning curve of the authors' Fig. 7d (window 100).

    Parameters
    ----------
    values : array-like (n,)
        Finite values in logging order (e.g. the angle column of ``'authors_eval'``).
    window : int, default=100
        Entries per window.
    partial : bool, default=True
        True: ``n`` means, the ``i``-th over ``values[max(0, i - window + 1) : i + 1]``
        (the first ``window - 1`` over fewer entries). False: only the full
        windows, ``max(n - window + 1, 0)`` means, the ``j``-th over
        ``values[j : j + window]``. The authors' notebook 12 plotted full
        windows only (its loop, ``range(n - w)``, also leaves out the last one).

    Returns
    -------
    ndarray
        The means, in order.
    """
    owner = "sliding_mean"
    x = check_array(values, "values", shape=(None,), owner=owner)
    w = check_int(window, "window", low=1, owner=owner)
    if not isinstance(partial, (bool, np.bool_)):
        raise TypeError("The 'partial' parameter of %s must be a bool. Got %r instead." % (owner, partial))
    sums = np.concatenate([[0.0], np.cumsum(x)])
    ends = np.arange(1, len(x) + 1)
    starts = np.maximum(ends - w, 0)
    means = (sums[ends] - sums[starts]) / (ends - starts)
    return means if partial else means[w - 1:]


@register_experiment
class BehaviorBasedBabbling(BimanualExperiment):
    """Behavior-Based Babbling of the bimanual map f(Δs_0, Δs_3, s_6) = <s_6, Δs_6, α>.

    Parameters
    ----------
    obj : {'box', 'circle', 'triangle'}, default='box'
    arm_mode : {'individual', 'joint'}, default='individual'
        IndividualArmMode (per-arm g^Δm, line 14) or the two-arm g^Δm (line 15).
    hand_control : {'delta', 'absolute'}, default='delta'
        'delta': the paper (hand movements turned into Δm by g^Δm);
        'absolute': the authors' code (each hand driven by its absolute inverse
        model towards its position + ``absolute_gain`` Δs for 18 control frames).
    context : {'pre', 'post'}, default='pre'
        Object position stored as context: before the action (paper) or after (code).
    delta_maps : dict, optional
        Saved :class:`~explauto_bimanual.sensorimotor_models.ContextNearestNeighbor`
        files of the delta maps: ``{'left': path, 'right': path}`` (individual)
        or ``{'both': path}`` (joint). Default: learned first.
    pretrain_iterations : int, default=600
        Context Goal Babbling iterations per delta map when ``delta_maps`` is not given.
    trials_per_episode : int, default=11
        Actions between resets of the object (the code's 11).
    goal_limit, alpha_limit : float
        Bounds of the object displacement (0.3) and rotation (π/8) goals.
    eval_magnitude : float, default=0.1
        Object displacement of the 16 evaluation goals (our fixed-grasp evaluation).
    authors_eval_every : int, default=0
        The authors' in-episode evaluation (see the module docstring): one
        evaluation action after every ``authors_eval_every`` training actions
        (0 = never). An evaluation action re-grasps, acts and releases as a
        training action does, and the episode goes on from where it leaves the
        object; it is not an iteration, does not count towards
        ``trials_per_episode`` and updates no model. Its goal is drawn from
        its own generator, so the training's generators draw the same numbers
        with it on or off (the trajectory still differs: the object moved).
        Entries go to the log's ``'authors_eval'`` (``[angle, distance]``, see
        :func:`authors_eval_entry`) and ``'authors_eval_at'`` (the number of
        training actions before it). The authors switched between training
        and evaluation by hand; 2 gives their ratio of training actions to
        logged evaluations (5740 : 2880) when the filter passes every
        evaluation action (our inference, see ``docs/fidelity.md``).
    authors_eval_magnitude : float, default=0.2
        Object displacement of the authors' evaluation goals (their 0.2).
    update_threshold : float, optional
        Update the bimanual map only above this prediction error (code: 0.01).
    normalize : bool, default=True
        Bimanual-map distances scaled by the bounds. With raw distances (the
        original) the object position, spread over ~1 unit, outweighs goals of
        ~0.1 and the inverse ignores the goal.
    n_neighbors : int, default=1
        Neighbours averaged by the bimanual map.
    sigma_explo_ratio : float, default=0.1
        Exploration noise of the bimanual map's inverse while it learns (its ``'explore'`` mode): Gaussian, with
        a standard deviation of this fraction of each hand-velocity range (``2 goal_limit``), clipped to the
        bounds; evaluations and tasks query it in ``'exploit'`` mode, without noise. 0.1 is explauto's
        ``nearest_neighbor`` default, the authors' model. With 0 (this package before the option) the 1-NN inverse
        can repeat hand moves that let go of the object: a small run of the box (seed 0, 250 actions) then
        learns tuples that move it 0.009 on average, against 0.098 with the noise.
    reflex_placement : {'sides', 'behind'}, default='sides'
        Where the grasp reflex puts the hands (see :class:`~.behaviors.GraspReflex`): on the object's left and
        right sides (the authors' reflex) or both on its torso-facing side (ours, the other reflex the paper's
        discussion anticipates: :data:`BEHIND_GRASP` per object). The map is learned from whichever holds the
        object; the release after each action uses ``ini_far=0.6`` with either (the hands 0.2-0.3 back from the
        object: outwards for 'sides', towards the torso for 'behind').
    interest_model : (name, config)
    eval_every, random_state, progress, checkpoint_dir, checkpoint_every, th_error
        See :class:`~.base.BimanualExperiment`.
    """

    kind = "behavior_based_babbling"
    #: Runs saved before ``sigma_explo_ratio`` existed learned without exploration noise.
    legacy_defaults = {"sigma_explo_ratio": 0.0}

    def __init__(self, obj: str = "box", *, arm_mode: str = "individual", hand_control: str = "delta",
                 context: str = "pre", delta_maps: dict[str, str] | None = None, pretrain_iterations: int = 600,
                 trials_per_episode: int = 11, goal_limit: float = 0.3, alpha_limit: float = np.pi / 8,
                 eval_magnitude: float = 0.1, authors_eval_every: int = 0, authors_eval_magnitude: float = 0.2,
                 update_threshold: float | None = None,
                 interest_model: Sequence[str] = ("context_discretized_progress", "default"),
                 reacher_samples: int = 6000, normalize: bool = True, n_neighbors: int = 1,
                 sigma_explo_ratio: float = 0.1, reflex_placement: str = "sides", eval_every: int = 20,
                 random_state: int | None = 0, progress: bool | None = None,
                 checkpoint_dir: str | os.PathLike | None = None, checkpoint_every: int = 0,
                 th_error: float | None = None) -> None:
        owner = "BehaviorBasedBabbling"
        check_seed(random_state, owner)
        self.obj = check_choice(obj, "obj", tuple(GRASP_DISTANCE), owner=owner)
        self.arm_mode = check_choice(arm_mode, "arm_mode", ("individual", "joint"), owner=owner)
        self.hand_control = check_choice(hand_control, "hand_control", ("delta", "absolute"), owner=owner)
        self.context = check_choice(context, "context", ("pre", "post"), owner=owner)
        self.reflex_placement = check_choice(reflex_placement, "reflex_placement", GraspReflex.PLACEMENTS,
                                             owner=owner)
        self.pretrain_iterations = check_int(pretrain_iterations, "pretrain_iterations", low=0, high=10**7,
                                             owner=owner)
        self.trials_per_episode = check_int(trials_per_episode, "trials_per_episode", low=1, high=10**6, owner=owner)
        # the world is rebuilt at the end of an episode, just before the arms and the object are teleported for
        # the next one: never while the reflex holds the object (a rebuild drops the contacts' warm start)
        self.canonical_every = self.trials_per_episode
        self.goal_limit = check_real(goal_limit, "goal_limit", low=0.0, low_inclusive=False, owner=owner)
        self.alpha_limit = check_real(alpha_limit, "alpha_limit", low=0.0, low_inclusive=False, owner=owner)
        self.eval_magnitude = check_real(eval_magnitude, "eval_magnitude", low=0.0, low_inclusive=False, owner=owner)
        self.authors_eval_every = check_int(authors_eval_every, "authors_eval_every", low=0, high=10**9, owner=owner)
        self.authors_eval_magnitude = check_real(authors_eval_magnitude, "authors_eval_magnitude", low=0.0,
                                                 low_inclusive=False, owner=owner)
        self.update_threshold = None if update_threshold is None else check_real(
            update_threshold, "update_threshold", low=0.0, owner=owner)
        self.eval_every = check_int(eval_every, "eval_every", low=0, high=10**9, owner=owner)
        self.sigma_explo_ratio = check_real(sigma_explo_ratio, "sigma_explo_ratio", low=0.0, owner=owner)
        if delta_maps is not None:
            if not isinstance(delta_maps, dict):
                raise ExperimentConfigError("The 'delta_maps' parameter of %s must be a dict of paths. Got %r instead."
                                            % (owner, delta_maps))
            needed = {"left", "right"} if self.arm_mode == "individual" else {"both"}
            if set(delta_maps) != needed:
                raise ExperimentConfigError("%s in %r arm mode needs delta_maps for %s. Got %s."
                                            % (owner, self.arm_mode, sorted(needed), sorted(delta_maps)))
        im_name, im_conf = tuple(interest_model)
        self.delta_maps, self.interest_model = delta_maps, (im_name, im_conf)
        self.reacher_samples, self.normalize, self.n_neighbors = reacher_samples, bool(normalize), n_neighbors
        seeds = spawn_seeds(check_random_state(random_state, owner=owner), 10)
        robot = BimanualTorso(obj=obj, object_pose=(0.0, 1.2, 0.0))
        self._robot = robot
        self.reachers = (arm_reacher(robot, "left", reacher_samples, seeds[0] % 2**31),
                         arm_reacher(robot, "right", reacher_samples, seeds[1] % 2**31))
        if self.reflex_placement == "sides":
            self.reflex = GraspReflex(robot, self.reachers, ini_far=GRASP_DISTANCE[obj])
        else:
            ini_far, spread = BEHIND_GRASP[obj]
            self.reflex = GraspReflex(robot, self.reachers, ini_far=ini_far, placement="behind", spread=spread)
        self.bimanual = BimanualMap(position_bounds=((-2.0, 0.0), (2.0, 3.0)), v_limit=self.goal_limit,
                                    alpha_limit=self.alpha_limit, update_threshold=self.update_threshold,
                                    normalize=bool(normalize), n_neighbors=n_neighbors,
                                    sigma_explo_ratio=self.sigma_explo_ratio, random_state=seeds[2])
        conf = self.bimanual.conf
        # goal space of the interest model: (object position = context, displacement, rotation)
        expl = self.bimanual.layout.of("target_pos", "target_vel", "alpha")
        self.im = build_interest_model(conf, expl, im_name, im_conf, seeds[3])
        self.delta_models = self._delta_models(delta_maps, seeds[4])
        agent = make_agent(conf, NullSensorimotorModel(conf), self.im)
        env = _BimanualLogEnvironment(conf, robot)
        self._setup_common(env, agent, random_state, progress, checkpoint_dir, checkpoint_every, th_error)
        self.rng = np.random.default_rng(seeds[5])
        self._trial = 0
        self._eval_state = self._fixed_grasp(seeds[6])
        # the authors' evaluation goals (and its random hands while the map cannot answer): a stream of its own
        self._authors_rng = np.random.default_rng(seeds[7])
        if self.eval_every:
            self.evaluate_at([])

    @property
    def robot(self) -> BimanualTorso:
        """The torso the reflex and the babbling act on."""
        return self._robot

    # ------------------------------------------------------------------ delta motor maps
    def _delta_models(self, paths: dict[str, str] | None, seed: int) -> dict[str, Any]:
        if paths is not None:
            return {k: ContextNearestNeighbor.load(p) for k, p in paths.items()}
        maps, postures = self._grasp_region(seed)
        models: dict[str, Any] = {}
        if self.arm_mode == "individual":
            for k, (name, cfg) in enumerate((("left", "delta_left"), ("right", "delta_right"))):
                region = ReachabilityMaps(sips=[0], random_state=0, outside="clip")
                region[0].grid = maps[k].grid.copy()
                cgb = ContextGoalBabbling(cfg, eval_every=0, random_state=int(seed + k) % 2**31, progress=False,
                                          n_bootstrap=0, initial_absolute_map=self.reachers[k],
                                          initial_reachability=region)
                cgb.run(self.pretrain_iterations)
                models[name] = cgb.sm
        else:
            both = AbsoluteMap(self.robot.joint_mins, self.robot.joint_maxs, n_sips=2)
            for q, s in postures:
                both.update(q, s)
            region = ReachabilityMaps(sips=[0, 1], random_state=0, outside="clip")
            region[0].grid, region[1].grid = maps[0].grid.copy(), maps[1].grid.copy()
            cgb = ContextGoalBabbling("delta", eval_every=0, random_state=int(seed) % 2**31, progress=False,
                                      n_bootstrap=0, initial_absolute_map=both, initial_reachability=region)
            cgb.run(self.pretrain_iterations)
            models["both"] = cgb.sm
        for m in models.values():
            m.mode = "explore"
        return models

    def _grasp_region(self, seed: int, n_episodes: int = 12
                      ) -> tuple[ReachabilityMaps, list[tuple[np.ndarray, np.ndarray]]]:
        """Hand positions and postures of reflex grasps at random object positions (where actions start)."""
        rng = np.random.default_rng(seed)
        maps = ReachabilityMaps(sips=[0, 1], random_state=0, outside="clip")
        postures: list[tuple[np.ndarray, np.ndarray]] = []
        state = self.robot.snapshot()
        for _ in range(n_episodes):
            self._reset_episode(rng)
            for _ in range(3):
                q = self.robot.joint_angles().copy()
                s_l, s_r = self._hands()
                maps.add(0, s_l)
                maps.add(1, s_r)
                postures.append((q, np.concatenate([s_l, s_r])))
                self.robot.delta(rng.uniform(-0.5, 0.5, 6))
                self.reflex.run(max_frames=40)
        self.robot.restore(state)
        return maps, postures

    # ------------------------------------------------------------------ behaviour
    def _reset_episode(self, rng: np.random.Generator) -> int:
        robot = self.robot
        robot.rest()
        offset = rng.uniform(-0.1, 0.1, 2)
        robot.set_object_pose((0.0 - 2 * offset[0], 1.2 - 2 * offset[1], 0.0))
        frames, _ = self.reflex.run(max_frames=240)
        return frames

    def _fixed_grasp(self, seed: int) -> RobotState:
        """The evaluation's start: object at (0, 1.2), grasped by the reflex."""
        state = self.robot.snapshot()
        self.robot.rest()
        self.robot.set_object_pose((0.0, 1.2, 0.0))
        self.reflex.run(max_frames=240)
        grasp = self.robot.snapshot()
        self.robot.restore(state)
        return grasp

    def _object_pose(self) -> np.ndarray:
        """The object's (x, y, angle): this experiment's torso always holds one."""
        pose = self.robot.object_pose()
        assert pose is not None
        return pose

    def _hands(self) -> tuple[np.ndarray, np.ndarray]:
        pos = self.robot.sip_positions()
        return pos[0].copy(), pos[3].copy()

    def _delta_command(self, ds_l: npt.ArrayLike, ds_r: npt.ArrayLike) -> np.ndarray:
        """Δm for wanted hand displacements through the delta motor maps (lines 14-15)."""
        robot = self.robot
        q = robot.joint_angles()
        s_l, s_r = self._hands()
        if self.arm_mode == "individual":
            dm = []
            for k, (name, s, ds) in enumerate((("left", s_l, ds_l), ("right", s_r, ds_r))):
                sm = self.delta_models[name]
                sl = robot.world.arm_slices[k]
                n = sl.stop - sl.start
                in_dims = list(range(n)) + list(range(2 * n, 2 * n + 4))
                dm.append(sm.infer(in_dims, list(range(n, 2 * n)), np.concatenate([q[sl], s, ds])))
            return np.clip(np.concatenate(dm), -1, 1)
        sm = self.delta_models["both"]
        in_dims = list(range(6)) + list(range(12, 20))
        return np.clip(sm.infer(in_dims, list(range(6, 12)), np.concatenate([q, s_l, s_r, ds_l, ds_r])), -1, 1)

    def _act(self, ds_l: npt.ArrayLike, ds_r: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Execute wanted hand displacements; returns observed (Δs_l, Δs_r, Δs_obj, α)."""
        robot = self.robot
        s_l, s_r = self._hands()
        pose0 = self._object_pose()
        if self.hand_control == "delta":
            robot.delta(self._delta_command(ds_l, ds_r))
        else:
            q = robot.joint_angles().copy()
            for k, (s, ds) in enumerate(((s_l, ds_l), (s_r, ds_r))):
                sl = robot.world.arm_slices[k]
                q[sl] = self.reachers[k].inverse(s + 3.0 * np.asarray(ds))
            robot.track(q, 18 * self.reflex.control_period)  # the targets hold for the whole move: one command
        e_l, e_r = self._hands()
        pose1 = self._object_pose()
        return e_l - s_l, e_r - s_r, pose1[:2] - pose0[:2], float(pose1[2] - pose0[2])

    # ------------------------------------------------------------------ algorithm
    def _iteration(self) -> None:
        if self._trial % self.trials_per_episode == 0:
            self._reset_episode(self.rng)
        else:
            self.reflex.run(max_frames=90)  # line 11: (re)grasp
        self._trial += 1
        p_obj = self._object_pose()[:2].copy()
        goal = np.asarray(self.im.sample_given_context(p_obj, [0, 1]), dtype=float)  # (Δs_obj, α)
        ds_goal, a_goal = goal[:2], float(goal[2])
        if self.bimanual.size() == 0:
            hands = self.rng.uniform(-self.goal_limit, self.goal_limit, (2, 2))
        else:
            _, hands = self.bimanual.inverse(target_pos=p_obj, target_vel=ds_goal, alpha=a_goal)
            hands = np.asarray(hands).reshape(2, 2)
        d_l, d_r, d_obj, alpha = self._act(hands[0], hands[1])
        ctx = p_obj if self.context == "pre" else self._object_pose()[:2].copy()
        stored = self.bimanual.update(actuator_vel=[d_l, d_r], target_pos=ctx, target_vel=d_obj, alpha=alpha)
        xy = np.concatenate([hands.ravel(), p_obj, ds_goal, [a_goal]])
        ms = np.concatenate([d_l, d_r, ctx, d_obj, [alpha]])
        self.im.update(xy, ms)
        self.log.add("goal_error", float(np.sum((d_obj - ds_goal) ** 2) + (alpha - a_goal) ** 2))
        self.log.add("tuples", self.bimanual.size())
        self.log.add("stored", float(stored))
        self.ag.emit("choice", np.concatenate([p_obj, ds_goal, [a_goal]]))
        self.ag.emit("inference", hands.ravel())
        self.ag.emit("perception", np.concatenate([ctx, d_obj, [alpha]]))
        self.env.emit("motor", np.concatenate([d_l, d_r]))
        self.env.emit("sensori", np.concatenate([ctx, d_obj, [alpha]]))
        # release: the reflex pulls the hands back a little (the code's 12 steps at ini_far 0.6)
        self.reflex.run(max_frames=6, ini_far=0.6, until_grasp=False)
        if self.authors_eval_every and self.current_step % self.authors_eval_every == 0:
            self._authors_evaluation()

    # ------------------------------------------------------------------ evaluation
    def evaluation_goals(self) -> np.ndarray:
        """The 16 fixed goals: displacement ``eval_magnitude`` at angles k π / 8, α = 0."""
        a = np.arange(16) * np.pi / 8
        return self.eval_magnitude * np.stack([np.cos(a), np.sin(a)], axis=1)

    def authors_evaluation_goals(self) -> np.ndarray:
        """The authors' 16 goals: displacement ``authors_eval_magnitude`` at angles k π / 8, α = 0."""
        a = np.arange(16) * np.pi / 8
        return self.authors_eval_magnitude * np.stack([np.cos(a), np.sin(a)], axis=1)

    def _exploit_models(self) -> dict[str, Any]:
        """The models an evaluation queries, whose exploration noise it switches off."""
        return {"bimanual": self.bimanual, **{"delta_%s" % k: m for k, m in self.delta_models.items()}}

    def _authors_evaluation(self) -> None:
        """One evaluation action of the authors' protocol, in the running episode (see the module docstring)."""
        self.reflex.run(max_frames=90)  # (re)grasp, as before every action
        p_obj = self._object_pose()[:2].copy()
        goals = self.authors_evaluation_goals()
        goal = goals[int(self._authors_rng.integers(len(goals)))]
        with exploiting(*self._exploit_models().values()):
            model = self.bimanual.model
            if self.bimanual.size() == 0 or (not model.bootstrapped_s and model.bootstrap_random):
                # the map cannot answer yet (explauto then returns random motor values): random hand movements,
                # from this evaluation's generator so that the map's own stays the training's
                hands = self._authors_rng.uniform(-self.goal_limit, self.goal_limit, (2, 2))
            else:
                _, hands = self.bimanual.inverse(target_pos=p_obj, target_vel=goal, alpha=0.0)
                hands = np.asarray(hands).reshape(2, 2)
            d_l, d_r, d_obj, _ = self._act(hands[0], hands[1])
        haptics = self.robot.observe().haptics
        entry = authors_eval_entry(goal, d_obj, d_l, d_r, float(haptics[self.reflex.left_ee]),
                                   float(haptics[self.reflex.right_ee]))
        if entry is not None:
            self.log.add("authors_eval", entry)
            self.log.add("authors_eval_at", int(self.current_step))
        self.reflex.run(max_frames=6, ini_far=0.6, until_grasp=False)  # the training action's release

    def _evaluate(self) -> list[float]:
        robot = self.robot
        saved = robot.snapshot()
        errors, angles = [], []
        eval_rng = np.random.default_rng(999)
        try:
            for g in self.evaluation_goals():
                robot.restore(self._eval_state)
                p_obj = self._object_pose()[:2]
                if self.bimanual.size() == 0:
                    hands = eval_rng.uniform(-self.goal_limit, self.goal_limit, (2, 2))
                else:
                    with exploiting(self.bimanual):
                        _, hands = self.bimanual.inverse(target_pos=p_obj, target_vel=g, alpha=0.0)
                    hands = np.asarray(hands).reshape(2, 2)
                with exploiting(*self.delta_models.values()):
                    _, _, d_obj, alpha = self._act(hands[0], hands[1])
                errors.append(float(np.sum((d_obj - g) ** 2) + alpha**2))
                norm = np.linalg.norm(d_obj)
                angles.append(float(np.arccos(np.clip(d_obj @ g / (norm * np.linalg.norm(g)), -1, 1)))
                              if norm > 1e-9 else float(np.pi))
        finally:
            robot.restore(saved)
        self.log.add("eval_angle", np.array(angles))
        return errors

    # ------------------------------------------------------------------ state
    def _components(self) -> dict[str, Any]:
        comps = {"robot": _RobotComponent(self.robot), "bimanual": self.bimanual, "im": self.im}
        comps.update({"delta_%s" % k: m for k, m in self.delta_models.items()})
        return comps

    @classmethod
    def from_settings(cls, settings: Any, **kwargs: Any) -> BehaviorBasedBabbling:
        """Build from explauto ``make_settings('bimanual_torso', 'goal', <interest model>, ...,
        environment_config='box' | 'circle' | 'triangle' | '*_delta')``."""
        cfg = object_configuration(settings, "BehaviorBasedBabbling")
        return cls(cfg["obj"], interest_model=(settings.interest_model, settings.interest_model_config), **kwargs)

    def _extra_state(self) -> dict[str, Any]:
        return {"trial": self._trial, "authors_rng": rng_state(self._authors_rng)}

    def _load_extra_state(self, extra: dict[str, Any]) -> None:
        self._trial = int(extra["trial"])
        if "authors_rng" in extra:  # absent from checkpoints of runs without the authors' evaluation state
            set_rng_state(self._authors_rng, extra["authors_rng"], "authors_rng", "BehaviorBasedBabbling.set_state")


class _RobotComponent:
    def __init__(self, robot: BimanualTorso) -> None:
        self.robot = robot

    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        return self.robot.snapshot().to_arrays(), {}

    def set_state(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        from explauto_bimanual.environments import RobotState

        self.robot.restore(RobotState.from_arrays(arrays))


class _BimanualLogEnvironment:
    """Observable stand-in environment for explauto's log topics ('motor', 'sensori')."""

    subscribers: dict[str, list[Any]]  # set by explauto's Observable.__init__

    def __init__(self, conf: Any, robot: BimanualTorso) -> None:
        from explauto.utils.observer import Observable

        Observable.__init__(self)
        self.conf = conf
        self.robot = robot

    def subscribe(self, topic: str, subscriber: Any) -> None:
        self.subscribers[topic].append(subscriber)

    def emit(self, topic: str, message: Any) -> None:
        for s in self.subscribers[topic]:
            s._wrapped_handle_notification(topic, message)
