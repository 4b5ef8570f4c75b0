"""Bimanual controllers for the tasks: one action per call, each from what the robot sees.

Every controller acts on a trained :class:`~explauto_bimanual.experiments.BehaviorBasedBabbling`
(its robot, grasp reflex, reachers and maps) and never changes its maps. An
action is: the grasp reflex (re)grasps the object, the controller chooses a
displacement for each hand, the hands execute it. The controllers differ in
how they choose and execute:

==============  =============================================  ============================================
name            chooses the hands' displacements               executes them
==============  =============================================  ============================================
``'paper'``     greedy 1-NN inverse of the bimanual map         open loop through the delta motor maps g^Δm
                (the paper's controller, Fig. 8)
``'guided'``    model-predictive: candidates scored by a        position control (default) or g^Δm
                k-NN forward model of the bimanual map, fed
                the moves the hands are expected to make (the
                command times ratios estimated in the episode)
``'scripted'``  both hands along the goal (no learned map)      position control
``'oracle'``    a one-step look-ahead in the simulator over     position control
                32 candidates (along the goal and random): it
                uses the simulator, not the maps
==============  =============================================  ============================================

Position control moves each hand toward ``its position + gain * Δs`` through
the arm's reacher (g^abs) with the proportional tracking of the authors'
code (``frames`` control periods). The wanted object motion of an action is the
remaining error clipped to ``step`` (and the remaining angle clipped to
``alpha_step`` where the rotation is visible).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from explauto_bimanual._validation import (
    RandomStateLike,
    check_array,
    check_choice,
    check_int,
    check_random_state,
    check_real,
)

if TYPE_CHECKING:
    from explauto_bimanual.environments.robots import BimanualTorso
    from explauto_bimanual.experiments import BehaviorBasedBabbling

__all__ = ["CONTROLLERS", "EXECUTIONS", "BimanualForwardModel", "Controller", "GuidedController", "OracleController",
           "PaperController", "ScriptedController", "make_controller", "move_hands"]

#: The controllers :func:`make_controller` builds, by name.
CONTROLLERS = ("paper", "guided", "scripted", "oracle")


def wrap_angle(a: ArrayLike) -> Any:
    """Angles wrapped to [-π, π)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def object_pose(robot: BimanualTorso) -> np.ndarray:
    """The object's (x, y, angle); the tasks' robots always hold an object."""
    pose = robot.object_pose()
    assert pose is not None
    return pose


def wanted_motion(pose: np.ndarray, target: np.ndarray, step: float, alpha_step: float,
                  rotation_visible: bool) -> tuple[np.ndarray, float]:
    """This action's wanted object displacement (the error clipped to ``step``) and rotation."""
    err = target[:2] - pose[:2]
    norm = float(np.linalg.norm(err))
    goal = err if norm <= step else err * (step / norm)
    alpha = float(np.clip(wrap_angle(target[2] - pose[2]), -alpha_step, alpha_step)) if rotation_visible else 0.0
    return goal, alpha


#: How :func:`move_hands` executes hand displacements.
EXECUTIONS = ("position", "delta", "closed_loop")


def move_hands(bbb: BehaviorBasedBabbling, ds_left: ArrayLike, ds_right: ArrayLike, *, execution: str = "position",
               gain: float = 1.0, frames: int = 18, correction: float = 1.0,
               max_correction: float = 0.3) -> None:
    """Move the hands by ``ds_left`` / ``ds_right``: by position control, closed loop, or open loop through g^Δm.

    'position': each arm tracks ``reacher.inverse(hand + gain * Δs)`` for
    ``frames`` periods of the reflex's ``control_period`` steps. 'closed_loop':
    the same goals ``g = hand + gain * Δs`` for as long, but every period each
    arm aims at ``g + correction * (g - hand)`` as the hand is seen then (the
    correction at most ``max_correction`` long): a hand that the object it
    presses on holds back is aimed past its goal, and pressed on toward it.
    'delta': the experiment's delta motor maps turn the displacements into one
    Δm command (the paper's execution).
    """
    owner = "move_hands"
    execution = check_choice(execution, "execution", EXECUTIONS, owner=owner)
    ds_left = check_array(ds_left, "ds_left", shape=(2,), owner=owner)
    ds_right = check_array(ds_right, "ds_right", shape=(2,), owner=owner)
    gain = check_real(gain, "gain", low=0.0, owner=owner)
    correction = check_real(correction, "correction", low=0.0, owner=owner)
    max_correction = check_real(max_correction, "max_correction", low=0.0, owner=owner)
    robot = bbb.robot
    period = bbb.reflex.control_period
    frames = check_int(frames, "frames", low=0, high=10**7 // period, owner=owner)  # one track of frames * period
    if execution == "delta":
        robot.delta(bbb._delta_command(ds_left, ds_right))
        return
    pos = robot.sip_positions()
    ees = (robot.arm_sip_slices[0].start, robot.arm_sip_slices[1].start)
    goals = [pos[ee] + gain * ds for ee, ds in zip(ees, (ds_left, ds_right))]
    q = robot.joint_angles().copy()
    for k, goal in enumerate(goals):
        q[robot.world.arm_slices[k]] = bbb.reachers[k].inverse(goal)
    if not frames:
        return
    if execution == "position":
        robot.track(q, frames * period)  # the targets hold for the whole move: one command
        return

    def aim(glance: Any) -> np.ndarray:
        for k, (ee, goal) in enumerate(zip(ees, goals)):
            c = correction * (goal - glance.positions[ee])
            norm = float(np.linalg.norm(c))
            if norm > max_correction:
                c = c * (max_correction / norm)
            q[robot.world.arm_slices[k]] = bbb.reachers[k].inverse(goal + c)
        return q

    robot.servo_loop(aim, period, frames)


class BimanualForwardModel:
    """k-nearest-neighbour forward model of a bimanual map: (Δs_left, Δs_right, s_obj) -> (Δs_obj, α).

    Built once from the map's tuples (a copy: the map is not changed). Inputs
    are scaled by the map's bounds (hand moves by ``v_limit``, the object's
    position by the extent of ``position_bounds``, 4 and 3 by default: a hand
    move differing by 0.1 weighs as much as the object displaced by about 1.3,
    so the neighbours are chosen by the hand moves first); the prediction is the
    mean outcome of the ``n_neighbors`` nearest tuples and its uncertainty their
    mean scaled distance.
    """

    def __init__(self, bimanual: Any, n_neighbors: int = 5) -> None:
        owner = "BimanualForwardModel"
        if bimanual.size() == 0:
            raise ValueError("%s: the bimanual map is empty; train the BehaviorBasedBabbling first" % owner)
        self.n_neighbors = min(check_int(n_neighbors, "n_neighbors", low=1, high=1000, owner=owner), bimanual.size())
        t = bimanual.tuples()
        self.hands = np.asarray(t["actuator_vel"], dtype=float).reshape(-1, 4)
        self.context = np.asarray(t["target_pos"], dtype=float).reshape(-1, 2)
        self.motion = np.asarray(t["target_vel"], dtype=float).reshape(-1, 2)
        self.alpha = np.asarray(t["alpha"], dtype=float).reshape(-1)
        (xl, yl), (xh, yh) = bimanual.position_bounds
        self.scale = np.array([bimanual.v_limit] * 4 + [xh - xl, yh - yl], dtype=float)
        self._tree = cKDTree(np.hstack([self.hands, self.context]) / self.scale)

    def predict(self, hands: ArrayLike, context: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Δs_obj (n, 2), α (n,), uncertainty (n,))`` of hand moves ``hands`` (n, 4) at object position
        ``context``."""
        owner = "BimanualForwardModel.predict"
        h = np.atleast_2d(check_array(hands, "hands", owner=owner))
        if h.ndim != 2 or h.shape[1] != 4:
            raise ValueError("The 'hands' parameter of %s must be of shape (4,) or (n, 4) (Δs_left, Δs_right). "
                             "Got shape %s instead." % (owner, np.shape(hands)))
        c = check_array(context, "context", shape=(2,), owner=owner)
        x = np.hstack([h, np.broadcast_to(c, (len(h), 2))]) / self.scale
        dist, idx = self._tree.query(x, k=self.n_neighbors)
        dist, idx = dist.reshape(len(h), -1), idx.reshape(len(h), -1)
        return self.motion[idx].mean(1), self.alpha[idx].mean(1), dist.mean(1)

    def stored_near(self, context: ArrayLike, radius: float) -> np.ndarray:
        """The stored hand moves (m, 4) whose object position lies within ``radius`` of ``context``."""
        near = np.linalg.norm(self.context - np.asarray(context, dtype=float), axis=1) < radius
        return self.hands[near]


class Controller:
    """A task controller: :meth:`act` performs one action toward ``target``; False gives up."""

    name = "controller"

    def start(self, bbb: BehaviorBasedBabbling) -> None:
        """Prepare an episode on ``bbb`` (called once per episode, before the first action)."""

    def act(self, bbb: BehaviorBasedBabbling, target: np.ndarray, rotation_visible: bool) -> bool:
        raise NotImplementedError

    def get_params(self) -> dict[str, Any]:
        """The constructor's parameters (but ``random_state``)."""
        return {}


def _check_common(owner: str, step: float, alpha_step: float, regrasp_frames: int) -> tuple[float, float, int]:
    return (check_real(step, "step", low=0.0, low_inclusive=False, owner=owner),
            check_real(alpha_step, "alpha_step", low=0.0, owner=owner),
            check_int(regrasp_frames, "regrasp_frames", low=0, high=10**5, owner=owner))


class PaperController(Controller):
    """The paper's greedy controller: the bimanual map's 1-NN inverse for the wanted motion, executed through g^Δm.

    Parameters
    ----------
    step, alpha_step : float
        Wanted object displacement (0.1) and rotation (0.2 rad) per action at most.
    regrasp_frames : int, default=60
        Reflex frames before each action.
    """

    name = "paper"

    def __init__(self, step: float = 0.1, alpha_step: float = 0.2, regrasp_frames: int = 60) -> None:
        self.step, self.alpha_step, self.regrasp_frames = _check_common("PaperController", step, alpha_step,
                                                                        regrasp_frames)

    def get_params(self) -> dict[str, Any]:
        return {"step": self.step, "alpha_step": self.alpha_step, "regrasp_frames": self.regrasp_frames}

    def act(self, bbb: BehaviorBasedBabbling, target: np.ndarray, rotation_visible: bool) -> bool:
        bbb.reflex.run(max_frames=self.regrasp_frames)
        pose = object_pose(bbb.robot)
        goal, alpha = wanted_motion(pose, target, self.step, self.alpha_step, rotation_visible)
        _, hands = bbb.bimanual.inverse(target_pos=pose[:2], target_vel=goal, alpha=alpha)
        hands = np.asarray(hands).reshape(2, 2)
        bbb._act(hands[0], hands[1])
        return True


class ScriptedController(Controller):
    """No learned map: both hands move along the wanted displacement (``gain`` times it), by position control.

    Parameters
    ----------
    step : float, default=0.1
    gain : float, default=1.0
        Hand displacement = ``gain`` × wanted object displacement.
    regrasp_frames : int, default=60
    execution : {'position', 'closed_loop', 'delta'}, default='position'
        How the hands' moves are executed (see :func:`move_hands`).
    """

    name = "scripted"

    def __init__(self, step: float = 0.1, gain: float = 1.0, regrasp_frames: int = 60,
                 execution: str = "position") -> None:
        self.step, _, self.regrasp_frames = _check_common("ScriptedController", step, 0.0, regrasp_frames)
        self.gain = check_real(gain, "gain", low=0.0, low_inclusive=False, owner="ScriptedController")
        self.execution = check_choice(execution, "execution", EXECUTIONS, owner="ScriptedController")

    def get_params(self) -> dict[str, Any]:
        return {"step": self.step, "gain": self.gain, "regrasp_frames": self.regrasp_frames,
                "execution": self.execution}

    def act(self, bbb: BehaviorBasedBabbling, target: np.ndarray, rotation_visible: bool) -> bool:
        bbb.reflex.run(max_frames=self.regrasp_frames)
        goal, _ = wanted_motion(object_pose(bbb.robot), target, self.step, 0.0, False)
        move_hands(bbb, self.gain * goal, self.gain * goal, execution=self.execution)
        return True


class GuidedController(Controller):
    """Visually guided control: model-predictive choice of the hands' moves on the learned bimanual map.

    At each action, after the reflex, the controller sees the object's pose and
    scores candidate hand moves (Δs_left, Δs_right) by the object pose that a
    :class:`BimanualForwardModel` of the bimanual map predicts for the moves
    the hands are expected to make (see ``execution_model``)::

        cost = |target_xy - (s_obj + Δs_obj)| + angle_weight |wrap(target_angle - angle - α)|
               + uncertainty_weight * uncertainty

    (the angle term only where the rotation is visible), executes the best and
    sees the result at the next action. Candidates: both hands along the
    wanted displacement at scales ``along``, the stored hand moves recorded
    within ``context_radius`` of the object's position, and ``n_random``
    moves uniform in the map's velocity bounds (drawn from the controller's
    own generator).

    Parameters
    ----------
    n_neighbors : int, default=5
        Tuples averaged by the forward model.
    step : float, default=0.1
        Wanted displacement per action at most (it sets the along-goal candidates).
    along : sequence of float, default=(0.5, 1, 1.5, 2, 3)
    context_radius : float, default=0.15
    n_random : int, default=128
    angle_weight : float, default=0.3
    uncertainty_weight : float, default=0.0
    execution : {'position', 'delta'}, default='position'
        How the chosen moves are executed (see :func:`move_hands`).
    regrasp : {'always', 'when_lost'}, default='always'
        Run the reflex before every action (the paper's loop) or only when a
        hand has lost contact (haptic below ``contact_haptic``).
    contact_haptic : float, default=0.2
        The authors' contact threshold of both hands.
    regrasp_frames : int, default=60
    execution_model : bool, default=True
        The bimanual map's hand moves are the displacements the hands *made*
        in Behaviour-Based Babbling; a position-controlled hand pressing on
        the object makes less than it is commanded (on the paper-scale maps
        0.2-0.7 of it, least in x, the squeezing direction). With True the
        controller estimates, from its own actions in the episode, the ratio
        of made to commanded displacement of each hand coordinate
        (:attr:`hand_gains`) and predicts a candidate command's effect from
        the moves it expects the hands to make (the command times the
        ratios). :meth:`start` forgets the episode's moves. False: a command
        is taken for the move the hands make.
    gain_prior : float, default=0.05
        The weight of the prior ratio 1 in the estimate, in squared units of
        command (a command of 0.2 per coordinate weighs 0.04).
    random_state : None, int or numpy.random.Generator
    """

    name = "guided"

    def __init__(self, n_neighbors: int = 5, step: float = 0.1, along: Sequence[float] = (0.5, 1.0, 1.5, 2.0, 3.0),
                 context_radius: float = 0.15, n_random: int = 128, angle_weight: float = 0.3,
                 uncertainty_weight: float = 0.0, execution: str = "position", regrasp: str = "always",
                 contact_haptic: float = 0.2, regrasp_frames: int = 60, execution_model: bool = True,
                 gain_prior: float = 0.05, random_state: RandomStateLike = None) -> None:
        owner = "GuidedController"
        self.step, _, self.regrasp_frames = _check_common(owner, step, 0.0, regrasp_frames)
        self.n_neighbors = check_int(n_neighbors, "n_neighbors", low=1, high=1000, owner=owner)
        self.along = tuple(check_real(a, "along", low=0.0, low_inclusive=False, owner=owner) for a in along)
        self.context_radius = check_real(context_radius, "context_radius", low=0.0, owner=owner)
        self.n_random = check_int(n_random, "n_random", low=0, high=10**6, owner=owner)
        self.angle_weight = check_real(angle_weight, "angle_weight", low=0.0, owner=owner)
        self.uncertainty_weight = check_real(uncertainty_weight, "uncertainty_weight", low=0.0, owner=owner)
        self.execution = check_choice(execution, "execution", EXECUTIONS, owner=owner)
        self.regrasp = check_choice(regrasp, "regrasp", ("always", "when_lost"), owner=owner)
        self.contact_haptic = check_real(contact_haptic, "contact_haptic", low=0.0, high=1.0, owner=owner)
        if not isinstance(execution_model, (bool, np.bool_)):
            raise TypeError("The 'execution_model' parameter of %s must be a bool. Got %r instead."
                            % (owner, execution_model))
        self.execution_model = bool(execution_model)
        self.gain_prior = check_real(gain_prior, "gain_prior", low=0.0, low_inclusive=False, owner=owner)
        self.hand_moves: list[np.ndarray] = []
        if not self.along and not self.n_random:
            raise ValueError("%s: 'along' and 'n_random' are both empty; the stored moves near the object alone "
                             "may be none: give along-goal scales or random candidates" % owner)
        self.random_state = random_state
        self.rng = check_random_state(random_state, owner=owner)
        self._model: BimanualForwardModel | None = None
        self._model_of: Any = None

    def get_params(self) -> dict[str, Any]:
        return {"n_neighbors": self.n_neighbors, "step": self.step, "along": list(self.along),
                "context_radius": self.context_radius, "n_random": self.n_random, "angle_weight": self.angle_weight,
                "uncertainty_weight": self.uncertainty_weight, "execution": self.execution, "regrasp": self.regrasp,
                "contact_haptic": self.contact_haptic, "regrasp_frames": self.regrasp_frames,
                "execution_model": self.execution_model, "gain_prior": self.gain_prior}

    def start(self, bbb: BehaviorBasedBabbling) -> None:
        self.hand_moves = []
        # the forward model is rebuilt when the map has changed since (a map grows only: its size tells)
        key = (id(bbb.bimanual), bbb.bimanual.size())
        if self._model is None or self._model_of != key:
            self._model = BimanualForwardModel(bbb.bimanual, self.n_neighbors)
            self._model_of = key

    def _regrasp(self, bbb: BehaviorBasedBabbling) -> None:
        robot = bbb.robot
        if self.regrasp == "when_lost":
            h = robot.observe().haptics
            if min(h[robot.arm_sip_slices[0].start], h[robot.arm_sip_slices[1].start]) >= self.contact_haptic:
                return
        bbb.reflex.run(max_frames=self.regrasp_frames)

    def candidates(self, bbb: BehaviorBasedBabbling, pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The candidate hand moves (n, 4) of an action at object ``pose`` with wanted displacement ``goal``."""
        assert self._model is not None  # start() ran
        v = bbb.bimanual.v_limit
        parts = [np.array([np.concatenate([a * goal, a * goal]) for a in self.along]).reshape(-1, 4),
                 self._model.stored_near(pose[:2], self.context_radius),
                 self.rng.uniform(-v, v, (self.n_random, 4))]
        return np.clip(np.concatenate(parts), -v, v)

    def cost(self, pose: np.ndarray, target: np.ndarray, motion: np.ndarray, alpha: np.ndarray,
             rotation_visible: bool) -> np.ndarray:
        """The cost of predicted (or simulated) object motions ``motion`` (n, 2) and rotations ``alpha`` (n,)."""
        c = np.linalg.norm(target[:2] - (pose[:2] + motion), axis=1)
        if rotation_visible:
            c = c + self.angle_weight * np.abs(wrap_angle(target[2] - pose[2] - alpha))
        return np.asarray(c, dtype=float)

    def choose(self, bbb: BehaviorBasedBabbling, pose: np.ndarray, target: np.ndarray,
               rotation_visible: bool) -> np.ndarray:
        """The hand moves (4,) this controller executes at ``pose``."""
        assert self._model is not None
        goal, _ = wanted_motion(pose, target, self.step, 0.0, False)
        cand = self.candidates(bbb, pose, goal)
        if not len(cand):
            raise ValueError("GuidedController: no candidate hand move at %s (no stored move within "
                             "context_radius=%g, and along and n_random are empty)" % (pose[:2], self.context_radius))
        motion, alpha, uncertainty = self.predict(cand, pose)
        cost = self.cost(pose, target, motion, alpha, rotation_visible) + self.uncertainty_weight * uncertainty
        return np.asarray(cand[int(np.argmin(cost))])

    def predict(self, hands: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The object motions (n, 2), rotations (n,) and uncertainties (n,) predicted for candidate hand moves
        ``hands`` (n, 4) at object ``pose``: the :class:`BimanualForwardModel`'s (a subclass may predict otherwise)."""
        assert self._model is not None  # start() ran
        return self._model.predict(hands * self.hand_gains if self.execution_model else hands, pose[:2])

    @property
    def hand_gains(self) -> np.ndarray:
        """Per hand coordinate (x_left, y_left, x_right, y_right), the estimated ratio of the displacement a hand
        makes to the one commanded: ``(Σ c m + gain_prior) / (Σ c² + gain_prior)`` over this episode's
        :attr:`hand_moves` (commanded c, made m); 1 before the first action."""
        moves = np.array(self.hand_moves, dtype=float).reshape(-1, 8)
        c, m = moves[:, :4], moves[:, 4:]
        return ((c * m).sum(axis=0) + self.gain_prior) / ((c * c).sum(axis=0) + self.gain_prior)

    def record_hand_move(self, commanded: ArrayLike, made: ArrayLike) -> None:
        """Add an action's commanded and made hand displacements (4,) each to :attr:`hand_moves`."""
        owner = "GuidedController.record_hand_move"
        self.hand_moves.append(np.concatenate([check_array(commanded, "commanded", shape=(4,), owner=owner),
                                               check_array(made, "made", shape=(4,), owner=owner)]))

    def execute(self, bbb: BehaviorBasedBabbling, hands: np.ndarray) -> None:
        """Execute the hand moves ``hands`` (4,) by this controller's ``execution`` (see :func:`move_hands`)."""
        move_hands(bbb, hands[:2], hands[2:], execution=self.execution)

    def act(self, bbb: BehaviorBasedBabbling, target: np.ndarray, rotation_visible: bool) -> bool:
        if self._model is None:
            self.start(bbb)
        self._regrasp(bbb)
        before = _hand_positions(bbb.robot)
        hands = self.choose(bbb, object_pose(bbb.robot), target, rotation_visible)
        self.execute(bbb, hands)
        self.record_hand_move(hands, _hand_positions(bbb.robot) - before)
        return True


def _hand_positions(robot: BimanualTorso) -> np.ndarray:
    """(x, y) of the left and then the right end-effector (4,): the hands of the bimanual map."""
    pos = robot.sip_positions()
    return np.concatenate([pos[robot.arm_sip_slices[0].start], pos[robot.arm_sip_slices[1].start]])


class OracleController(GuidedController):
    """A one-step look-ahead in the simulator: each candidate is simulated (snapshot, run, restore), the best run.

    It predicts with the simulator, not the learned maps: a baseline of what
    choosing among such moves can do with perfect one-action predictions and
    the same reflex and hand execution. The candidates are the along-goal
    moves of :class:`GuidedController` and random moves from the controller's
    own generator, ``n_candidates`` in all (not the guided controller's stored
    moves, and one action ahead only, so it is not a bound on every policy).
    Listeners of the robot (a recording) do not see the simulated moves. The
    guided controller's parameters of prediction (``n_neighbors``,
    ``uncertainty_weight``, ``execution_model``, ``gain_prior``) are not used.
    """

    name = "oracle"

    def __init__(self, n_candidates: int = 32, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.n_candidates = check_int(n_candidates, "n_candidates", low=1, high=10**4, owner="OracleController")

    def get_params(self) -> dict[str, Any]:
        return dict(super().get_params(), n_candidates=self.n_candidates)

    def start(self, bbb: BehaviorBasedBabbling) -> None:
        if bbb.bimanual.size():
            super().start(bbb)

    def candidates(self, bbb: BehaviorBasedBabbling, pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
        v = bbb.bimanual.v_limit
        along = np.array([np.concatenate([a * goal, a * goal]) for a in self.along]).reshape(-1, 4)
        rnd = self.rng.uniform(-v, v, (max(self.n_candidates - len(along), 0), 4))
        return np.clip(np.concatenate([along, rnd])[: self.n_candidates], -v, v)

    def choose(self, bbb: BehaviorBasedBabbling, pose: np.ndarray, target: np.ndarray,
               rotation_visible: bool) -> np.ndarray:
        robot = bbb.robot
        goal, _ = wanted_motion(pose, target, self.step, 0.0, False)
        cand = self.candidates(bbb, pose, goal)
        saved = robot.snapshot()
        outcomes = []
        with robot.listeners_paused():
            try:
                for hands in cand:
                    self.execute(bbb, hands)
                    outcomes.append(object_pose(robot) - pose)
                    robot.restore(saved)
            finally:
                robot.restore(saved)
        out = np.array(outcomes)
        cost = self.cost(pose, target, out[:, :2], out[:, 2], rotation_visible)
        return np.asarray(cand[int(np.argmin(cost))])

    def act(self, bbb: BehaviorBasedBabbling, target: np.ndarray, rotation_visible: bool) -> bool:
        self._regrasp(bbb)
        hands = self.choose(bbb, object_pose(bbb.robot), target, rotation_visible)
        self.execute(bbb, hands)
        return True


def make_controller(controller: str | Controller, random_state: RandomStateLike = None, **params: Any) -> Controller:
    """A controller by name (:data:`CONTROLLERS`) with its ``params``, or ``controller`` itself if it is one."""
    if isinstance(controller, Controller):
        if params:
            raise ValueError("make_controller: parameters %s given with a Controller instance" % sorted(params))
        return controller
    name = check_choice(controller, "controller", CONTROLLERS, owner="make_controller")
    if name == "paper":
        return PaperController(**params)
    if name == "scripted":
        return ScriptedController(**params)
    if name == "guided":
        return GuidedController(random_state=random_state, **params)
    return OracleController(random_state=random_state, **params)
