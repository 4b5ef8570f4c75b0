"""The learned task controllers as Gymnasium policies, from observations only.

:class:`LearnedPolicy` (the bimanual controllers: a grasp phase and an act phase) and :class:`SingleArmPolicy`
(the single-arm pushes of :func:`explauto_bimanual.tasks.single_arm_push`: rest, approach, push).

:class:`LearnedPolicy` plays :class:`~.envs.PegInHoleEnv` and :class:`~.envs.PullTowardBodyEnv` with the maps
of a trained :class:`~explauto_bimanual.experiments.BehaviorBasedBabbling` (``bbb``)::

    policy = LearnedPolicy(env, bbb, controller="guided", random_state=0)
    obs, info = env.reset(seed=0)
    policy.reset()
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break

It reads only the observation and the bbb's learned parts (its reachers g^abs, bimanual map, delta motor
maps and the grasp reflex's parameters); it never reads or commands the bbb's robot (the environment has
its own) and never changes a map: queries run in ``'exploit'`` mode (no exploration noise, no draw from a
map's generator), the maps' modes are put back after each query.

How it differs from :func:`explauto_bimanual.tasks.peg_in_hole` (the controllers' own episodes):

* **Time.** One action of the environment is one motor command of 25 world steps; the reflex of
  :class:`~explauto_bimanual.experiments.GraspReflex` updates its targets every ``control_period`` (2)
  world steps. Here the reflex's target rule is applied once per environment step and tracked for its
  25 steps (:class:`~.policies.JointTracking`), so the grasp is a coarser loop than the reflex's.
* **Budgets.** The reflex's frame budgets become step budgets: ``initial_grasp_steps`` (20 steps, 500
  world steps; the task's initial grasp is 240 frames, 480 steps) and ``grasp_steps`` before each action
  (5 steps, 125 world steps; the controllers' 60 frames, 120 steps). The environment's ``TimeLimit``
  counts every step, grasp and act alike, where ``tasks.peg_in_hole`` counts actions (40).
* **Execution.** ``execution='position'``: each arm is driven to ``reacher.inverse(hand + gain * Δs)`` for
  ``act_steps`` steps (2, 50 world steps; :func:`~explauto_bimanual.controllers.move_hands` tracks 36) on
  either action type. ``execution='delta'`` (delta action type only): the bbb's delta motor maps turn the
  hand moves into one Δm command, computed from the observation's joints and hands (what
  ``bbb._delta_command`` computes from the bbb's robot), executed as one step.
* **Start.** The environment starts the robot at rest with the object placed, as the task does; the
  object may still move during the first steps (the contact solver settles it) before the grasp.

Controllers:

* ``'guided'``: :meth:`~explauto_bimanual.controllers.GuidedController.choose` on the observed object pose
  (its forward model of the bimanual map, its candidates drawn from the policy's generator); its
  ``regrasp`` option (``'always'`` or ``'when_lost'``) sets when the grasp phase runs. At the end of each
  act phase the hands' observed displacement goes to its execution model
  (:meth:`~explauto_bimanual.controllers.GuidedController.record_hand_move`); :meth:`LearnedPolicy.reset`
  forgets it.
* ``'paper'``: the bimanual map's 1-NN inverse for the wanted motion (the error clipped to ``step``, the
  angle to ``alpha_step`` where the rotation counts), a grasp phase before every action.
"""

from __future__ import annotations

import types
from typing import Any

import numpy as np

from explauto_bimanual._validation import (
    RandomStateLike,
    check_choice,
    check_int,
    check_random_state,
    check_real,
)
from explauto_bimanual.controllers import GuidedController, wanted_motion
from explauto_bimanual.sensorimotor_models import exploiting

from .base import ObsType, TorsoTaskEnv
from .policies import JointTracking, _unwrapped

__all__ = ["LEARNED_CONTROLLERS", "LearnedPolicy", "SingleArmPolicy"]

#: the controllers :class:`LearnedPolicy` plays
LEARNED_CONTROLLERS = ("guided", "paper")


def _object_task(env: Any, learner: Any, name: str, kind: type[Any], owner: str) -> TorsoTaskEnv:
    """The unwrapped object-task environment of ``env``, after checking that ``learner`` (parameter ``name``) is a
    ``kind`` that learned on its object."""
    base = _unwrapped(env, owner)
    if base.task not in ("peg_in_hole", "pull_toward_body"):
        raise ValueError("The 'env' parameter of %s must be a PegInHole or PullTowardBody environment (an "
                         "object task). Got %s instead." % (owner, type(base).__name__))
    if not isinstance(learner, kind):
        raise TypeError("The %r parameter of %s must be a trained %s. Got %r instead."
                        % (name, owner, kind.__name__, learner))
    if learner.obj != getattr(base, "obj", None):
        raise ValueError("The %r parameter of %s must have learned on the environment's object %r. Got a %s that "
                         "learned on %r instead." % (name, owner, getattr(base, "obj", None), kind.__name__,
                                                     learner.obj))
    return base


class LearnedPolicy:
    """A learned task controller of a trained bbb as a policy of an object-task environment (see the module).

    Each action of the controller is a grasp phase then an act phase. **Grasp**: every step, each hand's
    target is the grasp reflex's (:meth:`~explauto_bimanual.experiments.GraspReflex.targets`, applied to
    the observed object centre, hands and haptics with the reflex's ``ini_far`` and ``backoff_haptic``),
    turned into joint angles by the bbb's reachers and into the action by :class:`~.policies.JointTracking`;
    it ends when both end-effector haptics reach the reflex's ``grasp_haptic`` (after at least
    ``min_grasp_steps`` steps) or after its step budget. **Act**: the controller chooses the hand moves
    (Δs_left, Δs_right) from the observed object pose and the target, executed by ``execution``.

    Parameters
    ----------
    env : PegInHoleEnv or PullTowardBodyEnv, wrapped or not
        Read once: its task, object, action type, arms and observation layout.
    bbb : BehaviorBasedBabbling
        Trained (a non-empty bimanual map) on the environment's object. Not changed.
    controller : {'guided', 'paper'}, default='guided'
    execution : {'position', 'delta'}, optional
        How the hand moves are executed; default ``'position'`` for ``'guided'`` (its default) and, for
        ``'paper'``, the bbb's ``hand_control`` (``'delta'`` by default: the paper's execution) on a
        delta environment and ``'position'`` on an absolute one. ``'delta'`` needs ``action_type='delta'``.
    hand_gain : float, optional
        Position execution's target ``hand + hand_gain * Δs``; default 1 for ``'guided'``
        (:func:`~explauto_bimanual.controllers.move_hands`) and 3 for ``'paper'`` (the bbb's own position
        execution).
    step : float, default=0.1
        Wanted object displacement per action at most.
    alpha_step : float, default=0.2
        Wanted rotation per action at most (``'paper'``).
    regrasp : {'always', 'when_lost'}, default='always'
        Grasp before every action (the paper's loop), or only when a hand's haptic is below
        ``contact_haptic`` (the guided controller's option); for either controller.
    contact_haptic : float, default=0.2
    initial_grasp_steps : int, default=20
    grasp_steps : int, default=5
    min_grasp_steps : int, default=0
        Grasp steps before the haptics may end a grasp phase (0: a phase starting with both hands in contact
        acts at once; the reflex's ``min_frames`` would make it a step of the reflex's rule, whose back-off
        above ``backoff_haptic`` then lasts a whole 25-step command and loses the grasp).
    act_steps : int, default=2
        Steps of a position execution (a delta execution is one step).
    gain : float, default=0.5
        :class:`~.policies.JointTracking`'s gain, in both phases. Below 1 because one command covering the
        whole joint error overshoots with delta actions (the joints coast while braking) and makes the
        reflex's back-off a leap away from the object: with gain 1 on the delta action type, the guided
        controller solved 1 of 4 peg-in-hole box episodes (seeds 3-6) where 0.5 solved 4.
    guided_params : dict, optional
        Further parameters of the :class:`~explauto_bimanual.controllers.GuidedController` (``n_random``,
        ``along``, ``angle_weight``...).
    random_state : None, int or numpy.random.Generator
        The guided controller's candidates are drawn from it; ``reset(seed=...)`` reseeds it.
    """

    def __init__(self, env: Any, bbb: Any, controller: str = "guided", *, execution: str | None = None,
                 hand_gain: float | None = None, step: float = 0.1, alpha_step: float = 0.2,
                 regrasp: str = "always", contact_haptic: float = 0.2, initial_grasp_steps: int = 20,
                 grasp_steps: int = 5, min_grasp_steps: int = 0, act_steps: int = 2, gain: float = 0.5,
                 guided_params: dict[str, Any] | None = None, random_state: RandomStateLike = None) -> None:
        from explauto_bimanual.experiments import BehaviorBasedBabbling

        owner = "LearnedPolicy"
        base = _object_task(env, bbb, "bbb", BehaviorBasedBabbling, owner)
        if bbb.bimanual.size() == 0:
            raise ValueError("The 'bbb' parameter of %s must be trained (its bimanual map is empty): run it first, "
                             "e.g. bbb.run(250)." % owner)
        self.env = base
        self.bbb = bbb
        self.controller = check_choice(controller, "controller", LEARNED_CONTROLLERS, owner=owner)
        default_execution = "position" if controller == "guided" else bbb.hand_control
        if default_execution == "absolute" or base.action_type != "delta":
            default_execution = "position"  # (a Δm command is a delta action: absolute actions track positions)
        self.execution = check_choice(default_execution if execution is None else execution, "execution",
                                      ("position", "delta"), owner=owner)
        if self.execution == "delta" and base.action_type != "delta":
            raise ValueError("The 'execution' parameter of %s is 'delta' (one Δm command per action), which needs "
                             "an environment with action_type='delta'. Got action_type=%r." % (owner, base.action_type))
        self.hand_gain = (1.0 if controller == "guided" else 3.0) if hand_gain is None else check_real(
            hand_gain, "hand_gain", low=0.0, low_inclusive=False, owner=owner)
        self.step = check_real(step, "step", low=0.0, low_inclusive=False, owner=owner)
        self.alpha_step = check_real(alpha_step, "alpha_step", low=0.0, owner=owner)
        self.regrasp = check_choice(regrasp, "regrasp", ("always", "when_lost"), owner=owner)
        self.contact_haptic = check_real(contact_haptic, "contact_haptic", low=0.0, high=1.0, owner=owner)
        self.initial_grasp_steps = check_int(initial_grasp_steps, "initial_grasp_steps", low=0, high=10**5,
                                             owner=owner)
        self.grasp_steps = check_int(grasp_steps, "grasp_steps", low=0, high=10**5, owner=owner)
        self.min_grasp_steps = check_int(min_grasp_steps, "min_grasp_steps", low=0, high=10**5, owner=owner)
        self.act_steps = check_int(act_steps, "act_steps", low=1, high=10**5, owner=owner)
        self.gain = check_real(gain, "gain", low=0.0, low_inclusive=False, high=10.0, owner=owner)
        if guided_params is not None and not isinstance(guided_params, dict):
            raise TypeError("The 'guided_params' parameter of %s must be a dict or None. Got %r instead."
                            % (owner, guided_params))
        taken = sorted({"step", "random_state"} & set(guided_params or {}))
        if taken:
            raise ValueError("The 'guided_params' parameter of %s must not hold %s: they are LearnedPolicy's own "
                             "parameters. Got %r." % (owner, taken, guided_params))
        self.rng = check_random_state(random_state, owner=owner)
        self._guided: GuidedController | None = None
        if self.controller == "guided":
            self._guided = GuidedController(step=self.step, random_state=self.rng, **(guided_params or {}))
            self._guided.start(bbb)  # its forward model: built from a copy of the bimanual map's tuples
        reflex = bbb.reflex
        self._ini_far = reflex.ini_far
        robot = base.robot
        self._hands = [sl.start for sl in robot.arm_sip_slices]
        self._arm_slices = list(robot.world.arm_slices)
        self._tracking = JointTracking(base, self.gain)
        self._dm_limit = robot.control.dm_limit
        self._rotation_visible = bool(getattr(base, "rotation_visible", False))
        self.reset()

    # ------------------------------------------------------------------ the episode's state
    def reset(self, seed: int | None = None) -> None:
        """Start an episode (an initial grasp next); ``seed`` reseeds the policy's generator."""
        if seed is not None:
            fresh = check_random_state(seed, "seed", owner="LearnedPolicy.reset")
            self.rng.bit_generator.state = fresh.bit_generator.state
        self._phase = "grasp"
        self._left = self.initial_grasp_steps
        self._done = 0  # steps of the current phase so far
        self._wanted: np.ndarray | None = None  # the act phase's joint targets (position execution)
        self._moves: np.ndarray | None = None  # the act phase's hand moves and the hands where it began
        self._act_from: np.ndarray | None = None
        if self._guided is not None:
            self._guided.start(self.bbb)  # a new episode: no hand move seen yet

    def __call__(self, observation: ObsType) -> np.ndarray:
        obs = self.env.observation_dict(observation)
        if self._phase == "grasp":
            grasped = self._grasped(obs)
            if (self._done >= self.min_grasp_steps and grasped) or self._done >= self._left:
                self._start_act(obs)
            else:
                self._done += 1
                return self._tracking(self.grasp_targets(obs), obs["joints"])
        return self._act_step(obs)

    # ------------------------------------------------------------------ grasp
    def grasp_targets(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The grasp reflex's joint targets (6,) for an observation (:meth:`GraspReflex.targets` on the observed
        object pose, hands and haptics, from the observed joints: the bbb's robot is not read)."""
        seen = types.SimpleNamespace(object_pose=obs["object_pose"], positions=obs["positions"],
                                     haptics=obs["haptics"])
        return np.asarray(self.bbb.reflex.targets(seen, self._ini_far, joints=obs["joints"]))

    def _grasped(self, obs: dict[str, np.ndarray]) -> bool:
        return bool(self.bbb.reflex.grasped(types.SimpleNamespace(haptics=obs["haptics"])))

    def _next_grasp(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """After an act phase: a grasp phase, unless ``regrasp='when_lost'`` and both hands still touch."""
        h = obs["haptics"]
        if self.regrasp == "when_lost" and min(h[self._hands[0]], h[self._hands[1]]) >= self.contact_haptic:
            self._start_act(obs)
            return self._act_step(obs)
        self._phase, self._left, self._done = "grasp", self.grasp_steps, 0
        return self(obs)

    # ------------------------------------------------------------------ act
    def choose(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The controller's hand moves (4,): (Δs_left, Δs_right) at the observed object pose."""
        pose, target = obs["object_pose"], obs["target"]
        with exploiting(self.bbb.bimanual):
            if self._guided is not None:
                return self._guided.choose(self.bbb, pose, target, self._rotation_visible)
            goal, alpha = wanted_motion(pose, target, self.step, self.alpha_step, self._rotation_visible)
            _, hands = self.bbb.bimanual.inverse(target_pos=pose[:2], target_vel=goal, alpha=alpha)
        return np.asarray(hands, dtype=float).reshape(4)

    def _start_act(self, obs: dict[str, np.ndarray]) -> None:
        moves = self.choose(obs)
        self._phase, self._done = "act", 0
        self._moves, self._act_from = moves, self._hand_positions(obs)
        if self.execution == "delta":
            self._wanted = self.delta_command(obs, moves[:2], moves[2:])
            return
        q = obs["joints"].copy()
        for k, ee in enumerate(self._hands):
            goal = obs["positions"][ee] + self.hand_gain * moves[2 * k:2 * k + 2]
            q[self._arm_slices[k]] = self.bbb.reachers[k].inverse(goal)
        self._wanted = q

    def _act_step(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        budget = 1 if self.execution == "delta" else self.act_steps
        if self._done >= budget:
            if self._guided is not None and self._moves is not None and self._act_from is not None:
                self._guided.record_hand_move(self._moves, self._hand_positions(obs) - self._act_from)
            return self._next_grasp(obs)
        self._done += 1
        assert self._wanted is not None
        if self.execution == "delta":
            return np.clip(self._wanted / self._dm_limit, -1.0, 1.0).astype(np.float32)
        return self._tracking(self._wanted, obs["joints"])

    def _hand_positions(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([obs["positions"][self._hands[0]], obs["positions"][self._hands[1]]])

    def delta_command(self, obs: dict[str, np.ndarray], ds_left: np.ndarray, ds_right: np.ndarray) -> np.ndarray:
        """Δm (6,) of the bbb's delta motor maps for the hand moves, at the observed joints and hands."""
        bbb = self.bbb
        q = obs["joints"]
        s_l, s_r = obs["positions"][self._hands[0]], obs["positions"][self._hands[1]]
        if bbb.arm_mode == "individual":
            dm = []
            for k, (name, s, ds) in enumerate((("left", s_l, ds_left), ("right", s_r, ds_right))):
                sm = bbb.delta_models[name]
                sl = self._arm_slices[k]
                n = sl.stop - sl.start
                in_dims = list(range(n)) + list(range(2 * n, 2 * n + 4))
                with exploiting(sm):
                    dm.append(sm.infer(in_dims, list(range(n, 2 * n)), np.concatenate([q[sl], s, ds])))
            return np.clip(np.concatenate(dm), -1.0, 1.0)
        sm = bbb.delta_models["both"]
        in_dims = list(range(6)) + list(range(12, 20))
        with exploiting(sm):
            out = sm.infer(in_dims, list(range(6, 12)), np.concatenate([q, s_l, s_r, ds_left, ds_right]))
        return np.clip(out, -1.0, 1.0)


class SingleArmPolicy:
    """The single-arm controller (:func:`explauto_bimanual.tasks.single_arm_push`) as a policy of an object task.

    Each action of the controller is three phases of environment steps, each tracked by
    :class:`~.policies.JointTracking`:

    * **rest**: both arms back to the rest posture, until every joint is within ``tolerance`` of it or
      ``rest_steps`` steps have passed (the task teleports the arms to rest; here they move, and may touch
      the object on the way);
    * **approach**: the controller's choice, from the object pose observed now: the wanted motion is the
      push speed toward the target, :func:`~explauto_bimanual.affordances.motor_equivalence` of the hand
      maps f_6,0 / f_6,3 names the hand, where it should be and how it should move (the map whose forward
      prediction best matches); that arm goes to 0.1 before the push point along the push direction
      (the other stays at rest), until within ``tolerance`` or ``approach_steps`` steps;
    * **push**: the arm is driven to 0.4 past the push point for ``push_steps`` steps (the task's 40 world
      steps are 1.6 steps of 25).

    Angles are not controlled, as in the task. The maps are queried in ``'exploit'`` mode and not changed.

    Parameters
    ----------
    env : PegInHoleEnv or PullTowardBodyEnv, wrapped or not
    ebl : EventBasedLearning
        Trained on the environment's object: its event learner's hand maps f_6,0 and f_6,3 (at least one
        non-empty) and, unless ``reachers`` is given, its arms' reachers. Not changed.
    reachers : pair of AbsoluteMap, optional
        The (left, right) arm reachers (e.g. a ``BehaviorBasedBabbling``'s ``reachers``); default the ebl's.
    push_speed : float, optional
        The wanted object speed of a push; default the median actuator speed of the maps' tuples (as the task).
    rest_steps, approach_steps : int, default=8
    push_steps : int, default=2
    tolerance : float, default=0.05
        Largest joint error (rad) that ends the rest and approach phases early.
    gain : float, default=0.5
        :class:`~.policies.JointTracking`'s gain (see :class:`LearnedPolicy`).
    """

    def __init__(self, env: Any, ebl: Any, reachers: Any = None, *, push_speed: float | None = None,
                 rest_steps: int = 8, approach_steps: int = 8, push_steps: int = 2, tolerance: float = 0.05,
                 gain: float = 0.5) -> None:
        from explauto_bimanual.experiments import EventBasedLearning

        owner = "SingleArmPolicy"
        base = _object_task(env, ebl, "ebl", EventBasedLearning, owner)
        robot = base.robot
        hands = [sl.start for sl in robot.arm_sip_slices]
        self.maps = {j: ebl.learner.pairs[(6, j)] for j in hands
                     if (6, j) in ebl.learner.pairs and ebl.learner.pairs[(6, j)].size()}
        if not self.maps:
            raise ValueError("The 'ebl' parameter of %s must be trained: its hand maps f_6,%d / f_6,%d are empty. "
                             "Run it first, e.g. ebl.run(1000)." % (owner, hands[0], hands[1]))
        self.reachers = tuple(ebl.reachers if reachers is None else reachers)
        if len(self.reachers) != 2:
            raise ValueError("The 'reachers' parameter of %s must be a (left, right) pair. Got %r instead."
                             % (owner, reachers))
        if push_speed is None:
            push_speed = float(np.median([np.median(np.linalg.norm(f.tuples()["actuator_vel"], axis=1))
                                          for f in self.maps.values()]))
        self.push_speed = check_real(push_speed, "push_speed", low=0.0, low_inclusive=False, owner=owner)
        self.rest_steps = check_int(rest_steps, "rest_steps", low=0, high=10**5, owner=owner)
        self.approach_steps = check_int(approach_steps, "approach_steps", low=0, high=10**5, owner=owner)
        self.push_steps = check_int(push_steps, "push_steps", low=1, high=10**5, owner=owner)
        self.tolerance = check_real(tolerance, "tolerance", low=0.0, owner=owner)
        self.gain = check_real(gain, "gain", low=0.0, low_inclusive=False, high=10.0, owner=owner)
        self.env = base
        self._hands = hands
        self._arm_slices = list(robot.world.arm_slices)
        self._rest = np.asarray(robot.world.rest_angles(), dtype=float).copy()
        self._tracking = JointTracking(base, self.gain)
        self.reset()

    def reset(self) -> None:
        """Start an episode: a rest phase next."""
        self._phase, self._done = "rest", 0
        self._wanted = self._rest
        self._push: np.ndarray | None = None

    def choose(self, obs: dict[str, np.ndarray]) -> tuple[int, np.ndarray, np.ndarray] | None:
        """``(arm, push point, push direction)`` for the observed object pose, or None if no map answers."""
        from explauto_bimanual.affordances import motor_equivalence

        pose, target = obs["object_pose"], obs["target"]
        err = target[:2] - pose[:2]
        wanted = self.push_speed * err / max(float(np.linalg.norm(err)), 1e-9)
        with exploiting(*self.maps.values()):
            options = motor_equivalence(self.maps, pose, wanted)
        if not options:
            return None
        best = options[0]
        arm = self._hands.index(best["actuator"])
        direction = best["velocity"] / max(float(np.linalg.norm(best["velocity"])), 1e-9)
        return arm, np.asarray(best["position"], dtype=float), direction

    def _arm_target(self, arm: int, point: np.ndarray) -> np.ndarray:
        q = self._rest.copy()
        q[self._arm_slices[arm]] = self.reachers[arm].inverse(point)
        return q

    def __call__(self, observation: ObsType) -> np.ndarray:
        obs = self.env.observation_dict(observation)
        q = obs["joints"]
        close = float(np.max(np.abs(self._wanted - q))) <= self.tolerance
        if self._phase == "rest" and (close or self._done >= self.rest_steps):
            choice = self.choose(obs)
            if choice is not None:
                arm, point, direction = choice
                self._phase, self._done = "approach", 0
                self._wanted = self._arm_target(arm, point - 0.1 * direction)
                self._push = self._arm_target(arm, point + 0.4 * direction)
                close = False
            else:
                self._done = 0  # no map answers: rest again
        elif self._phase == "approach" and (close or self._done >= self.approach_steps):
            assert self._push is not None
            self._phase, self._done, self._wanted = "push", 0, self._push
        elif self._phase == "push" and self._done >= self.push_steps:
            self._phase, self._done, self._wanted = "rest", 0, self._rest
        self._done += 1
        return self._tracking(self._wanted, q)
