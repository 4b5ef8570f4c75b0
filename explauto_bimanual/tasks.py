"""Tasks solved with the learned maps: peg-in-hole (paper Fig. 8) and "pull toward the body".

The bimanual controller (:func:`peg_in_hole`) sets goals greedily: at each
action the reflex (re)grasps the object, the wanted object displacement is the
remaining error (clipped to ``step``) and the wanted rotation the remaining
angle (clipped to ``alpha_step``); the bimanual map's inverse gives the hands'
displacements and the delta motor maps the Δm. The single-arm baseline
(:func:`single_arm_push`) uses one hand and a two-SIP map f_6,j: its inverse
says where to put the hand and which way to move it, the arm's g^abs reaches
there and pushes.

Success: position error below ``pos_tol`` (0.1) and, for objects whose
rotation is visible (box, triangle), angle error below ``angle_tol`` (0.1 rad)
within ``max_actions`` actions. Targets (:func:`random_targets`) follow the
authors' placement rule: target = (0, 1.2) + r, start = (0, 1.2) - 2 r, r uniform
in [-d, d]^2, target angle 0; with d = 0.2 by default, where the authors used 0.4.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from explauto_bimanual._validation import (
    RandomStateLike,
    check_array,
    check_choice,
    check_int,
    check_random_state,
    check_real,
)
from explauto_bimanual.controllers import make_controller, object_pose, wrap_angle
from explauto_bimanual.sensorimotor_models import exploiting

if TYPE_CHECKING:
    from explauto_bimanual.controllers import Controller
    from explauto_bimanual.environments.robots import BimanualTorso
    from explauto_bimanual.environments.sensing import Trajectory
    from explauto_bimanual.experiments import BehaviorBasedBabbling, GraspReflex
    from explauto_bimanual.sensorimotor_models import SensoryMap

__all__ = ["TaskResult", "evaluate_task", "peg_in_hole", "pull_toward_body", "random_targets", "single_arm_push",
           "summarize_results"]


@dataclasses.dataclass
class TaskResult:
    """The outcome of one task episode: success, actions used, final errors and the object's path."""

    success: bool
    actions: int
    position_error: float
    angle_error: float
    start: np.ndarray
    target: np.ndarray
    path: np.ndarray  # (actions + 1, 3) object poses
    trajectory: Trajectory | None = None  # the concatenated sensing Trajectory when recorded

    def to_dict(self) -> dict[str, Any]:
        return {"success": self.success, "actions": self.actions, "position_error": self.position_error,
                "angle_error": self.angle_error, "start": self.start.tolist(), "target": self.target.tolist()}


def random_targets(n: int, rng: np.random.Generator, d: float = 0.2,
                   centre: Sequence[float] = (0.0, 1.2)) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` (start, target) pose pairs by the authors' rule: displacement 3 r, r in [-d, d]^2, about ``centre``.

    The authors used ``d = 0.4`` (displacements up to 1.2 per axis); the default
    0.2 is this package's (easier) placement; the study measures both (stages
    ``tasks`` and ``peg_in_hole_authors``).
    """
    n = check_int(n, "n", low=1, high=10**6, owner="random_targets")
    out = []
    for _ in range(n):
        r = rng.uniform(-d, d, 2)
        target = np.array([centre[0] + r[0], centre[1] + r[1], 0.0])
        start = np.array([centre[0] - 2 * r[0], centre[1] - 2 * r[1], 0.0])
        out.append((start, target))
    return out


def _rotation_visible(robot: BimanualTorso, owner: str) -> bool:
    """Whether the object's angle is seen (not a circle); a robot without an object is refused."""
    spec = robot.world.object_spec
    if spec is None:
        raise ValueError("%s needs a robot with an object; this one has none" % owner)
    return spec.kind != "circle"


def _errors(robot: BimanualTorso, target: np.ndarray, rotation_visible: bool) -> tuple[float, float]:
    pose = object_pose(robot)
    pos = float(np.linalg.norm(target[:2] - pose[:2]))
    ang = float(abs(wrap_angle(target[2] - pose[2]))) if rotation_visible else 0.0
    return pos, ang


def _episode(robot: BimanualTorso, start: np.ndarray, target: np.ndarray, rotation_visible: bool, max_actions: int,
             pos_tol: float, angle_tol: float, act: Callable[[], bool]) -> TaskResult:
    """Act (``act()`` returns False to give up) until the object is at ``target`` or the budget is spent."""
    path = [robot.object_pose()]
    success = False
    while True:
        pos_err, ang_err = _errors(robot, target, rotation_visible)
        if pos_err < pos_tol and ang_err < angle_tol:
            success = True
            break
        if len(path) - 1 >= max_actions or not act():
            break
        path.append(robot.object_pose())
    return TaskResult(success, len(path) - 1, pos_err, ang_err, start, target, np.array(path))


def _place(robot: BimanualTorso, start: np.ndarray) -> None:
    """The episode's start: the arms at rest, the object at ``start``, and the world rebuilt from that state.

    A teleport moves the bodies in the space that was there: its contact caches and
    the order in which its broad phase finds contacts still depend on where the
    bodies were before, and the episode would depend (in its last digits, and then
    in its outcome) on what the robot did before it. The rebuild
    (:meth:`~explauto_bimanual.environments.world.PhysicsWorld.snapshot` canonicalises
    the live world) makes it a function of the start, the target, the maps and the
    seed alone.
    """
    robot.rest()
    robot.set_object_pose(start)
    robot.snapshot()


def _setup(robot: BimanualTorso, reflex: GraspReflex, start: np.ndarray) -> None:
    _place(robot, start)
    reflex.run(max_frames=240)


def peg_in_hole(bbb: BehaviorBasedBabbling, start: ArrayLike, target: ArrayLike, *,
                controller: str | Controller = "paper", max_actions: int = 40, pos_tol: float = 0.1,
                angle_tol: float = 0.1, step: float = 0.1, alpha_step: float = 0.2, record: bool = False,
                random_state: RandomStateLike = None) -> TaskResult:
    """Bring the object from ``start`` to ``target`` (x, y, angle) with both hands.

    ``bbb`` is a trained :class:`~explauto_bimanual.experiments.BehaviorBasedBabbling`
    (its robot, reflex, reachers and maps are used; its learning state is not
    changed). ``controller`` is a name of :data:`~explauto_bimanual.controllers.CONTROLLERS`
    (``'paper'``: the paper's greedy controller; ``'guided'``, ``'scripted'``,
    ``'oracle'``: see :mod:`explauto_bimanual.controllers`) built with ``step``
    (and ``alpha_step`` for ``'paper'``) and ``random_state``, or a
    :class:`~explauto_bimanual.controllers.Controller`. ``record=True`` keeps
    the whole episode's sensing (every command, the reflex's included) in the
    result's ``trajectory``; it does not change the episode.
    """
    owner = "peg_in_hole"
    start = check_array(start, "start", shape=(3,), owner=owner)
    target = check_array(target, "target", shape=(3,), owner=owner)
    max_actions = check_int(max_actions, "max_actions", low=1, high=10**5, owner=owner)
    if isinstance(controller, str):
        params: dict[str, Any] = {"step": step}
        if controller == "paper":
            params["alpha_step"] = alpha_step
        if random_state is not None:
            check_random_state(random_state, owner=owner)  # refused here even for a controller that draws nothing
        ctrl = make_controller(controller, random_state, **params)
    else:
        if random_state is not None or step != 0.1 or alpha_step != 0.2:
            raise ValueError("peg_in_hole: random_state, step and alpha_step are for a controller given by name; "
                             "a Controller instance (%r) has its own" % (type(controller).__name__,))
        ctrl = make_controller(controller)
    if bbb.bimanual.size() == 0 and ctrl.name != "scripted":
        raise ValueError("peg_in_hole: the bimanual map is empty; train the BehaviorBasedBabbling first")
    robot = bbb.robot
    saved = robot.snapshot()
    rotation_visible = _rotation_visible(robot, owner)
    parts: list[Trajectory] = []
    listening = False
    try:
        with exploiting(bbb.bimanual, *bbb.delta_models.values()):
            _setup(robot, bbb.reflex, start)
            ctrl.start(bbb)
            if record:
                robot.add_listener(parts.append)
                listening = True
            result = _episode(robot, start, target, rotation_visible, max_actions, pos_tol, angle_tol,
                              lambda: ctrl.act(bbb, target, rotation_visible))
    finally:
        if listening:
            robot.remove_listener(parts.append)  # (it first hands the last command's sensing to the listener)
        robot.restore(saved)
    if record:
        from explauto_bimanual.environments.sensing import Trajectory

        result.trajectory = Trajectory.concatenate(parts)
    return result


def single_arm_push(bbb: BehaviorBasedBabbling, maps: Mapping[int, SensoryMap], start: ArrayLike, target: ArrayLike,
                    *, max_actions: int = 40, pos_tol: float = 0.1, angle_tol: float = 0.1,
                    push_speed: float | None = None, push_steps: int = 40) -> TaskResult:
    """The single-arm baseline: each action one hand pushes, where and how a two-SIP map's inverse says.

    ``maps`` is ``{j: f_6,j}`` for the end-effectors (0 left, 3 right); the
    hand (and map) whose forward prediction best matches the wanted motion
    is used (motor equivalence). Angles are not controlled.
    """
    from explauto_bimanual.affordances import motor_equivalence

    robot = bbb.robot
    start = check_array(start, "start", shape=(3,), owner="single_arm_push")
    target = check_array(target, "target", shape=(3,), owner="single_arm_push")
    max_actions = check_int(max_actions, "max_actions", low=1, high=10**5, owner="single_arm_push")
    saved = robot.snapshot()
    rotation_visible = _rotation_visible(robot, "single_arm_push")
    speeds = [float(np.median(np.linalg.norm(f.tuples()["actuator_vel"], axis=1))) for f in maps.values()
              if f.size()]
    speed = push_speed if push_speed is not None else (float(np.median(speeds)) if speeds else 0.2)

    def act() -> bool:
        pose = object_pose(robot)
        err = target[:2] - pose[:2]
        wanted = speed * err / max(float(np.linalg.norm(err)), 1e-9)
        options = motor_equivalence(maps, pose, wanted)
        if not options:
            return False
        best = options[0]
        arm = 0 if best["actuator"] in robot.arm_sips[:3] else 1
        sl = robot.world.arm_slices[arm]
        reacher = bbb.reachers[arm]
        direction = best["velocity"] / max(float(np.linalg.norm(best["velocity"])), 1e-9)
        robot.rest()
        q = robot.joint_angles().copy()
        q[sl] = reacher.inverse(best["position"] - 0.1 * direction)
        robot.goto(q)
        q[sl] = reacher.inverse(best["position"] + 0.4 * direction)
        robot.track(q, push_steps)
        return True

    try:
        _place(robot, start)
        return _episode(robot, start, target, rotation_visible, max_actions, pos_tol, angle_tol, act)
    finally:
        robot.restore(saved)


def pull_toward_body(bbb: BehaviorBasedBabbling, *, start: ArrayLike = (0.0, 1.6, 0.0), distance: float = 0.5,
                     max_actions: int = 30, pos_tol: float = 0.1,
                     method: Literal["bimanual", "single_arm"] = "bimanual",
                     maps: Mapping[int, SensoryMap] | None = None, record: bool = False,
                     controller: str | Controller = "paper", random_state: RandomStateLike = None) -> TaskResult:
    """Pull the object ``distance`` toward the torso (the paper's "pull toward" affordance).

    ``method='bimanual'`` runs :func:`peg_in_hole` with ``controller`` (and
    ``random_state``) and no angle tolerance; ``record=True`` (bimanual only)
    keeps the episode's sensing trajectory in the result's ``trajectory``, as
    :func:`peg_in_hole` does; it does not change the episode.
    """
    method = check_choice(method, "method", ("bimanual", "single_arm"), owner="pull_toward_body")
    distance = check_real(distance, "distance", low=0.0, low_inclusive=False, owner="pull_toward_body")
    s = np.asarray(start, dtype=float)
    target = s - np.array([0.0, distance, 0.0])
    if method == "bimanual":
        return peg_in_hole(bbb, s, target, max_actions=max_actions, pos_tol=pos_tol, angle_tol=np.inf,
                           record=bool(record), controller=controller, random_state=random_state)
    if record:
        raise ValueError("pull_toward_body: record=True is available with method='bimanual' only; got "
                         "method='single_arm'")
    if maps is None:
        raise ValueError("pull_toward_body(method='single_arm') needs the two-SIP 'maps'")
    return single_arm_push(bbb, maps, s, target, max_actions=max_actions, pos_tol=pos_tol, angle_tol=np.inf)


def evaluate_task(run_episode: Callable[[np.ndarray, np.ndarray], TaskResult],
                  pairs: Iterable[tuple[np.ndarray, np.ndarray]]) -> dict[str, Any]:
    """Run ``run_episode(start, target) -> TaskResult`` on every pair; summary dict with the success rate."""
    return summarize_results([run_episode(s, t) for s, t in pairs])


def summarize_results(results: Sequence[TaskResult]) -> dict[str, Any]:
    """The summary :func:`evaluate_task` returns, of episodes already run: ``n``, ``success_rate``,
    ``mean_actions``, ``mean_position_error`` and every episode's ``results`` (their :meth:`TaskResult.to_dict`)."""
    ok = [r.success for r in results]
    return {"n": len(results), "success_rate": float(np.mean(ok)) if results else float("nan"),
            "mean_actions": float(np.mean([r.actions for r in results])) if results else float("nan"),
            "mean_position_error": float(np.mean([r.position_error for r in results])) if results else float("nan"),
            "results": [r.to_dict() for r in results]}
