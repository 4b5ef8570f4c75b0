"""The base of the torso's Gymnasium environments: spaces, stepping, observations, rendering.

Every environment (the tasks are in :mod:`.envs`) wraps one
:class:`~explauto_bimanual.environments.BimanualTorso` (the paper's robot: a fixed torso, two 3-joint arms,
optionally an object). One ``step`` is one motor command of the robot,
25 world steps (0.05 s of simulated time):

* ``action_type="delta"`` (default): :meth:`BimanualTorso.delta` -- joint speeds ``12 * a`` for 10
  steps, then braked for 15 (the paper's delta motor command, ``a`` in [-1, 1]^6, at most about 0.24 rad
  per joint and step);
* ``action_type="absolute"``: the action maps linearly onto the joint limits (-1 the minimum, +1 the
  maximum) and :meth:`BimanualTorso.track` drives the joints toward those angles with the robot's
  proportional position control for the same 25 world steps.

Observations are the robot's sensing (its SIPs) plus the task's target, as one ``float32`` ``Box``
(``observation_type="box"``, default) or a ``Dict`` of the same arrays (``observation_type="dict"``);
the flat ``Box`` is the ``Dict``'s arrays flattened and concatenated in the ``Dict``'s key order, so
``FlattenObservation`` of the ``Dict`` environment gives exactly the ``Box`` environment's observations.
The classes' docstrings give each key, its shape and its bounds.

Randomness: everything random in an episode (the start and target poses) is drawn from
``self.np_random`` in :meth:`reset`, so ``reset(seed=s)`` followed by the same actions gives the same
trajectory bit for bit (every reset restores the same snapshot of the world, whose solver caches are
rebuilt from scratch; the physics itself draws nothing).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np
from gymnasium import spaces
from gymnasium.core import Env
from numpy.typing import ArrayLike

from explauto_bimanual._validation import check_array, check_choice, check_int, check_real
from explauto_bimanual.controllers import wrap_angle
from explauto_bimanual.environments.reach import PAD, torso_bounds
from explauto_bimanual.environments.robots import BimanualTorso, RobotState
from explauto_bimanual.environments.specs import ARENA

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from explauto_bimanual.environments.viewer import LiveViewer

__all__ = ["ACTION_TYPES", "OBSERVATION_TYPES", "ObsType", "RENDER_MODES", "TorsoTaskEnv"]

ACTION_TYPES = ("delta", "absolute")
OBSERVATION_TYPES = ("box", "dict")
RENDER_MODES = ("human", "rgb_array")

#: An observation: the flat array or the dict of arrays.
ObsType = np.ndarray | dict[str, np.ndarray]


class TorsoTaskEnv(Env[ObsType, np.ndarray]):
    """What the torso's task environments share: the robot, the spaces, stepping, rendering and closing.

    Subclasses set the task: :meth:`_target_space` (bounds of the ``target`` entry), :meth:`_new_task`
    (the start of an episode, drawn from ``self.np_random``) and :meth:`_evaluate` (reward terms,
    success and info). Not registered itself.

    Parameters
    ----------
    obj : {'box', 'circle', 'triangle'} or None
        The object on the table (None: no object).
    action_type : {'delta', 'absolute'}, default='delta'
    observation_type : {'box', 'dict'}, default='box'
    render_mode : {None, 'human', 'rgb_array'}, default=None
        ``'rgb_array'`` draws with matplotlib (:mod:`explauto_bimanual.environments.drawing`), ``'human'``
        opens the live pygame viewer (:mod:`explauto_bimanual.environments.viewer`, extra ``viewer``);
        neither module is imported unless its mode is asked for.
    success_bonus : float, default=10.0
        Added to the reward of the step that reaches success.
    render_size : int, default=400
        Side in pixels of the ``rgb_array`` frames (and of the viewer's window).
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 20}
    #: the task's name ('peg_in_hole', 'pull_toward_body', 'reach'), for policies serving several tasks
    task: ClassVar[str] = ""

    def __init__(self, obj: str | None, *, action_type: str = "delta", observation_type: str = "box",
                 render_mode: str | None = None, success_bonus: float = 10.0, render_size: int = 400) -> None:
        owner = type(self).__name__
        self.action_type = check_choice(action_type, "action_type", ACTION_TYPES, owner=owner)
        self.observation_type = check_choice(observation_type, "observation_type", OBSERVATION_TYPES, owner=owner)
        self.render_mode = check_choice(render_mode, "render_mode", RENDER_MODES + (None,), owner=owner)
        self.success_bonus = check_real(success_bonus, "success_bonus", low=0.0, owner=owner)
        self.render_size = check_int(render_size, "render_size", low=16, high=4096, owner=owner)
        robot = BimanualTorso(obj=obj)
        self._robot: BimanualTorso | None = robot
        self._initial: RobotState = robot.snapshot()
        self._n_steps = robot.control.delta_total_steps
        self.metadata = dict(self.metadata, render_fps=1.0 / (self._n_steps * robot.world.dt))
        self._q_lo, self._q_hi = robot.joint_mins, robot.joint_maxs
        self._dm_limit = robot.control.dm_limit
        n_sips, n_joints = robot.sensor.n_sips, robot.n_joints
        self.n_sips = n_sips
        self.sip_names = robot.sip_names
        self.action_space = spaces.Box(-1.0, 1.0, (n_joints,), dtype=np.float32)
        pos_lo, pos_hi, _ = torso_bounds(robot, range(n_sips))
        speed = robot.sensor.config.max_speed
        entries: list[tuple[str, np.ndarray, np.ndarray]] = [
            ("positions", pos_lo, pos_hi),
            ("velocities", np.full((n_sips, 2), -speed), np.full((n_sips, 2), speed)),
            ("haptics", np.zeros(n_sips), np.ones(n_sips)),
            ("joints", self._q_lo - PAD, self._q_hi + PAD),
        ]
        if robot.world.has_object:
            x0, x1, y0, y1 = ARENA
            entries.append(("object_pose", np.array([x0, y0, -np.pi]), np.array([x1, y1, np.pi])))
        entries.append(("target", *self._target_space(robot)))
        boxes = OrderedDict((k, spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32))
                            for k, lo, hi in entries)
        self._dict_space = spaces.Dict(list(boxes.items()))  # a sequence: its order is kept
        self._bounds = {k: (b.low.astype(float), b.high.astype(float)) for k, b in boxes.items()}  # in float64
        self._slices: dict[str, slice] = {}
        start = 0
        for k, b in boxes.items():
            self._slices[k] = slice(start, start + b.low.size)
            start += b.low.size
        self._layout = {k: (self._slices[k], b.shape) for k, b in boxes.items()}
        self._flat_space = spaces.Box(np.concatenate([b.low.ravel() for b in boxes.values()]),
                                      np.concatenate([b.high.ravel() for b in boxes.values()]), dtype=np.float32)
        # the float32 bounds in float64, to clip against before the cast (which then stays within them)
        self._flat_lo, self._flat_hi = self._flat_space.low.astype(float), self._flat_space.high.astype(float)
        # (a Dict is typed as a space of dicts of spaces: cast to the dicts of arrays it holds)
        self.observation_space = cast("spaces.Space[ObsType]", self._dict_space if observation_type == "dict"
                                      else self._flat_space)
        self._target = np.zeros(self._bounds["target"][0].shape)
        self._viewer: LiveViewer | None = None
        self._figure: tuple[FigureCanvasAgg, Axes] | None = None

    # ------------------------------------------------------------------ the task (subclasses)
    def _target_space(self, robot: BimanualTorso) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the ``target`` entry."""
        raise NotImplementedError

    def _new_task(self, robot: BimanualTorso, options: Mapping[str, Any]) -> np.ndarray:
        """Set up a new episode on ``robot`` (at rest, freshly restored); return the target."""
        raise NotImplementedError

    def _evaluate(self, robot: BimanualTorso) -> tuple[float, bool, dict[str, Any]]:
        """(shaped reward without the bonus, success, info) in the current state."""
        raise NotImplementedError

    # ------------------------------------------------------------------ API
    @property
    def robot(self) -> BimanualTorso:
        """The simulated robot (read it, do not command it between steps); refused once closed."""
        if self._robot is None:
            raise RuntimeError("%s is closed; make a new environment" % type(self).__name__)
        return self._robot

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[ObsType, dict[str, Any]]:
        """Start an episode: the robot at rest, the task drawn from ``self.np_random`` (see the class).

        Parameters
        ----------
        seed : int, optional
            Reseeds ``self.np_random`` (Gymnasium's seeding).
        options : dict, optional
            Task-specific choices that replace the random draw (see the class docstring).
        """
        super().reset(seed=seed)
        owner = "%s.reset" % type(self).__name__
        if options is None:
            options = {}
        elif not isinstance(options, Mapping):
            raise TypeError("The 'options' parameter of %s must be a dict or None. Got %r instead."
                            % (owner, options))
        robot = self.robot
        robot.restore(self._initial)
        self._target = self._new_task(robot, options)
        _, success, info = self._evaluate(robot)
        info["is_success"] = success
        if self.render_mode == "human":
            self.render()
        return self._observation(robot), info

    def step(self, action: ArrayLike) -> tuple[ObsType, float, bool, bool, dict[str, Any]]:
        """One motor command (25 world steps); see the class docstring for reward and termination."""
        robot = self.robot
        a = check_array(action, "action", shape=self.action_space.shape, owner="%s.step" % type(self).__name__)
        np.clip(a, -1.0, 1.0, out=a)
        if self.action_type == "delta":
            robot.delta(a * self._dm_limit)
        else:
            robot.track(self._q_lo + (a + 1.0) * 0.5 * (self._q_hi - self._q_lo), self._n_steps)
        shaped, success, info = self._evaluate(robot)
        info["is_success"] = success
        reward = shaped + (self.success_bonus if success else 0.0)
        if self.render_mode == "human":
            self.render()
        return self._observation(robot), reward, success, False, info

    def _observation(self, robot: BimanualTorso) -> ObsType:
        sensed = robot.observe()
        parts = [sensed.positions.ravel(), sensed.velocities.ravel(), sensed.haptics, robot.joint_angles()]
        if sensed.object_pose is not None:
            pose = sensed.object_pose.copy()
            pose[2] = float(wrap_angle(float(pose[2])))
            parts.append(pose)
        parts.append(self._target.ravel())
        flat = np.concatenate(parts)
        # clipped to the documented bounds (a safety net: the robot's joint limits and the walls keep every
        # value inside them; see the class docstring) before the cast to float32
        np.minimum(np.maximum(flat, self._flat_lo, out=flat), self._flat_hi, out=flat)
        obs = flat.astype(np.float32)
        if self.observation_type == "dict":
            return {k: obs[sl].reshape(shape) for k, (sl, shape) in self._layout.items()}
        return obs

    def observation_dict(self, observation: ObsType) -> dict[str, np.ndarray]:
        """The named arrays (float64, their ``Dict`` shapes) of one observation of this environment, flat or dict.

        For policies that read a flat observation by name (``positions``, ``joints``, ``target``...).
        """
        owner = "%s.observation_dict" % type(self).__name__
        if isinstance(observation, Mapping):
            missing = [k for k in self._bounds if k not in observation]
            if missing:
                raise ValueError("The 'observation' parameter of %s must hold the keys %s. Got %r instead."
                                 % (owner, list(self._bounds), sorted(observation)))
            return {k: check_array(observation[k], "observation[%r]" % k, shape=lo.shape, owner=owner)
                    for k, (lo, _) in self._bounds.items()}
        flat = check_array(observation, "observation", shape=self._flat_space.shape, owner=owner)
        return {k: flat[self._slices[k]].reshape(lo.shape) for k, (lo, _) in self._bounds.items()}

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """``'rgb_array'``: the current frame, (render_size, render_size, 3) uint8; ``'human'``: draw it."""
        if self.render_mode == "rgb_array":
            return self._render_rgb()
        if self.render_mode == "human":
            self._render_human()
        return None

    def _ghost(self, robot: BimanualTorso) -> dict[str, Any]:
        """The target drawn dashed: the object at its target pose (overridden for reaching)."""
        return {"geometry": [g for g in robot.world.geometry() if g.get("role") == "object"],
                "pose": tuple(float(v) for v in self._target)}

    def _render_rgb(self) -> np.ndarray:
        from explauto_bimanual.environments.drawing import draw_robot

        robot = self.robot
        if self._figure is None:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            dpi = 100
            fig = Figure(figsize=(self.render_size / dpi, self.render_size / dpi), dpi=dpi)
            canvas = FigureCanvasAgg(fig)  # a canvas of its own: no pyplot, no backend chosen
            ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
            self._figure = (canvas, ax)
        canvas, ax = self._figure
        ax.clear()
        draw_robot(ax, robot, labels=False, target=self._ghost(robot))
        ax.set_axis_off()
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def _render_human(self) -> None:
        robot = self.robot
        if self._viewer is None:
            from explauto_bimanual.environments.viewer import LiveViewer

            # real time: each step's frames are paced to the simulated time, as 'human' rendering asks
            self._viewer = LiveViewer(robot, size=(self.render_size, self.render_size), real_time=1.0,
                                      title="explauto_bimanual: %s" % type(self).__name__)
        viewer = self._viewer
        if not viewer.closed:
            sensed = robot.observe()
            viewer.draw(robot.world.body_poses(), sensed.positions, sensed.velocities, sensed.haptics)

    def close(self) -> None:
        """Close the viewer and the figure and release the pymunk world (idempotent)."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self._figure = None
        self._robot = None
        super().close()
