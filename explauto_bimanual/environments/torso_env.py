"""Explauto environments over the bimanual torso and the mobile pusher.

Registered in explauto as ``'bimanual_torso'`` and ``'mobile_pusher'`` (see
:data:`CONFIGURATIONS` and :data:`PUSHER_CONFIGURATIONS`), so that::

    import explauto_bimanual
    from explauto import Environment, Experiment
    from explauto.experiment import make_settings

    env = Environment.from_configuration('bimanual_torso', 'default')
    settings = make_settings('bimanual_torso', 'goal', 'discretized_progress', 'nearest_neighbor')
    xp = Experiment.from_settings(settings)

runs stock explauto goal babbling on the paper's robot.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from explauto import Environment
from explauto.environment import environments
from explauto.utils.observer import Observable
from numpy.typing import ArrayLike

from explauto_bimanual._validation import (
    RandomStateLike,
    check_array,
    check_choice,
    check_int,
    check_random_state,
    check_rng_state,
    rng_state,
    set_rng_state,
)

from .reach import AUTHORS_DS, AUTHORS_X, AUTHORS_Y, SENSORY_BOUNDS, pusher_bounds, torso_bounds
from .robots import BimanualTorso, ControlConfig, MobilePusher
from .sensing import SensorConfig
from .specs import BODIES, OBJECTS

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .robots import RobotState
    from .sensing import Observation

__all__ = [
    "BimanualTorsoEnvironment",
    "CONFIGURATIONS",
    "MobilePusherEnvironment",
    "PUSHER_CONFIGURATIONS",
    "pusher_testcases",
    "testcases",
]

#: Bounds of SIP positions (the original's figure limits x_lim, y_lim).
X_LIM = AUTHORS_X
Y_LIM = AUTHORS_Y
#: Bounds of the displacement of a SIP during one delta command.
DS_LIM = AUTHORS_DS
#: Bounds of delta motor commands.
DM_LIM = 1.0
MODES = ("absolute", "delta")
ARMS = ("both", "left", "right")


def _rounded_joint_limits(robot: BimanualTorso, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint limits rounded to 2 decimals (the original's learning bounds)."""
    lo = np.round(robot.joint_mins[joints], 2) + 0.0
    hi = np.round(robot.joint_maxs[joints], 2) + 0.0
    return lo, hi


class _RobotEnvironment(Environment):
    """What the torso and pusher environments share: validation, sampling, read-outs, state, pickling."""

    robot: BimanualTorso | MobilePusher
    sips: tuple[int, ...]
    current_motor_position: np.ndarray
    current_sensori_position: np.ndarray
    _rng: np.random.Generator
    _initial_state: RobotState

    @property
    def current_context(self) -> list[float]:
        """The object's position ``[x, y]`` (explauto's environment context, ``mcs`` mode); empty without object."""
        pose = self.robot.world.object_pose()
        return [] if pose is None else [float(pose[0]), float(pose[1])]

    @classmethod
    def check_explauto_settings(cls, name: str, config: Mapping[str, Any],
                                context_mode: Mapping[str, Any] | None) -> None:
        """Refuse explauto settings under which configuration ``name``'s commands would not mean what they say.

        Explauto's ``Experiment.from_settings`` calls this (see
        :mod:`explauto_bimanual.registration`). A delta configuration already
        is explauto's ``mdmsds`` convention, ``(m, dm) -> (s, ds)``:

        - explauto's ``context_mode`` would wrap it in a second
          ``ContextEnvironment``, which sends absolute commands of half the
          length;
        - without ``context_mode``, explauto's ``Experiment`` runs every
          command with ``update(m, reset=True)``: unless the configuration
          chooses its motor context (``choose_m=True``), every command would
          start from the rest posture and the context part of every outcome
          would be the same.
        """
        mode = config.get("mode", inspect.signature(cls.__init__).parameters["mode"].default)
        if mode != "delta":
            return
        registered = next((k for k, v in environments.items() if v[0] is cls), cls.__name__)
        absolute = [k for k, v in environments[registered][1].items() if v.get("mode", mode) == "absolute"] \
            if registered in environments else []
        choosing = [k for k, v in environments[registered][1].items() if v.get("mode", mode) == "delta"
                    and v.get("choose_m")] if registered in environments else []
        if context_mode is not None:
            raise ValueError(
                "The environment configuration %r of %r is a delta configuration, (m, dm) -> (s, ds) already; "
                "explauto's context_mode would wrap it in a second ContextEnvironment. Use an absolute "
                "configuration (%s) with context_mode (explauto adds the deltas), or, without context_mode, a "
                "delta configuration that chooses its motor context (%s)." % (
                    name, registered, ", ".join(map(repr, absolute)) or "mode='absolute'",
                    ", ".join(map(repr, choosing)) or "choose_m=True"))
        if not config.get("choose_m", False):
            raise ValueError(
                "The environment configuration %r of %r is a delta configuration whose commands start from the "
                "current state, but explauto's Experiment resets the environment before every command "
                "(update(m, reset=True)): every command would start from the rest posture and the context part "
                "of every outcome would be the same. Use %s (each command first moves to its motor context m), "
                "an absolute configuration (%s) with context_mode=dict(mode='mdmsds', ...), or this package's "
                "ContextGoalBabbling." % (name, registered, " or ".join(map(repr, choosing)) or "choose_m=True",
                                          ", ".join(map(repr, absolute)) or "mode='absolute'"))

    def reset(self) -> None:
        """Restore the initial state exactly (rest posture, object at its initial pose)."""
        self.robot.restore(self._initial_state)
        self._sync_current()

    def compute_motor_command(self, m_ag: ArrayLike) -> np.ndarray:
        """Validate ``m_ag`` and clip it to the motor bounds."""
        m = check_array(m_ag, "m_ag", shape=(self.conf.m_ndims,), owner="%s.compute_motor_command"
                        % type(self).__name__)
        return np.clip(m, self.conf.m_mins, self.conf.m_maxs)

    def update(self, m_ag: ArrayLike, reset: bool = True, log: bool = True) -> np.ndarray:
        """Run motor command(s) ``m_ag`` (see explauto's ``Environment.update``).

        Validates the whole command before anything moves.
        """
        arr = np.asarray(m_ag) if not isinstance(m_ag, (str, bytes)) else m_ag
        shape = (None, self.conf.m_ndims) if getattr(arr, "ndim", 1) == 2 else (self.conf.m_ndims,)
        check_array(m_ag, "m_ag", shape=shape, owner="%s.update" % type(self).__name__)
        return Environment.update(self, m_ag, reset=reset, log=log)

    def random_motors(self, n: int = 1) -> np.ndarray:
        """``n`` motor commands uniform in the motor bounds, from this environment's generator."""
        n = check_int(n, "n", low=1, high=10**8, owner="%s.random_motors" % type(self).__name__)
        lo, hi = self.conf.m_mins, self.conf.m_maxs
        return lo + (hi - lo) * self._rng.random((n, self.conf.m_ndims))

    def observe(self) -> Observation:
        """The robot's current :class:`~.sensing.Observation` (positions, velocities, haptics, object pose, events)."""
        return self.robot.observe()

    def plot(self, ax: Axes, m: ArrayLike | None = None, s: ArrayLike | None = None, **kwargs: Any) -> Axes:
        """Draw the current world on a matplotlib ``ax`` (see :func:`~.drawing.draw_robot`)."""
        from .drawing import draw_robot

        return draw_robot(ax, self.robot, **kwargs)

    # ------------------------------------------------------------------ state
    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays + JSON metadata of the dynamic state (robot, generator), for checkpoints."""
        arrays = self.robot.snapshot().to_arrays()
        meta = {"rng": rng_state(self._rng)}
        return arrays, meta

    def set_state(self, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> None:
        """Restore :meth:`get_state`'s output (the generator's state is checked before anything changes)."""
        from .robots import RobotState

        owner = "%s.set_state" % type(self).__name__
        check_rng_state(meta["rng"], self._rng, "rng", owner)
        self.robot.restore(RobotState.from_arrays(arrays))
        set_rng_state(self._rng, meta["rng"], "rng", owner)
        self._sync_current()

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["subscribers"] = None  # observers (e.g. a running Experiment) are not part of the environment
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        Observable.__init__(self)


class BimanualTorsoEnvironment(_RobotEnvironment):
    """The paper's two-arm torso as an Explauto environment.

    Description
        A fixed torso with two 3-joint arms on a table (pymunk, top-down),
        optionally with an object (box, circle, triangle) to push. Sensing is
        through 8 sensory interest points (SIPs): s0-s2 left end-effector,
        wrist, elbow; s3-s5 the same for the right arm; s6 object centre; s7
        object corner (box, triangle) or lateral point (circle).

    Motor space m
        ``mode='absolute'``: target joint angles of the commanded arm(s)
        (left m0..m2 = shoulder, elbow, wrist; right m3..m5), bounded by the
        joint limits rounded to 2 decimals::

            left  [-1.26, -2.73, -2.73] .. [1.26, 0.00, 0.63]
            right [-1.26,  0.00, -0.63] .. [1.26, 2.73, 2.73]

        reached with the original's position control (see
        :meth:`~.robots.BimanualTorso.goto`).
        ``mode='delta'``: explauto's ``mdmsds`` convention, ``(m, dm)``: the
        current joint angles ``m`` (context) and a delta command ``dm`` in
        [-1, 1]^n (joint speeds 12 dm for 10 steps, braked, 25 steps). With
        ``choose_m=False`` (default, explauto's meaning) the given ``m`` is
        ignored and ``dm`` is applied from the current state; with
        ``choose_m=True`` the arms first go to ``m``.
        Finite out-of-range commands are clipped to the bounds (as explauto's
        ``compute_motor_command``); NaN/inf, wrong lengths and non-numeric
        commands raise ``ValueError``/``TypeError`` and leave the world unchanged.

    Sensory space s
        Positions of the selected SIPs (``sips``). In delta mode ``(s, ds)``:
        the positions before the command and their displacement during it.
        The bounds (``sensory_bounds``) are by default what each SIP can
        reach (``'measured'``: e.g. the left hand x in [-2.21, 1.44], y in
        [-1.0, 1.87]; see :mod:`.reach` for how they are measured), or the
        authors' model bounds (``'authors'``: x in [-4, 4], y in [-1.5, 5.5],
        ds in [-1, 1]), which this package's experiments use.

    Context
        Delta mode keeps its state between updates when ``update(..,
        reset=False)`` is used (``current_motor_position``,
        ``current_sensori_position``, as explauto's ``ContextEnvironment``).
        ``current_context`` is the environment context of explauto's ``mcs``
        context mode: the object's position ``[x, y]`` (empty without object).

    Events
        Every command is sensed step by step; :meth:`observe` returns the SIP
        positions, velocities, haptics, object pose and the events of the last
        command (see :mod:`explauto_bimanual.environments.sensing`).

    Reset
        :meth:`reset` restores the initial state exactly (arms at the rest
        posture, object at its initial pose). Explauto's ``update(m)`` resets
        before every command by default (``reset=True``).

    Arguments
        mode : {'absolute', 'delta'}
        arm : {'both', 'left', 'right'} -- the commanded arm(s); the other rests.
        sips : sequence of str or int -- SIPs in the sensory vector, e.g. ('s0', 's3').
        obj : {'none', 'box', 'circle', 'triangle'}
        object_pose : (x, y, angle)
        body : {'human', 'long_forearm'} or link lengths
        choose_m : bool -- delta mode only.
        m_mins, m_maxs, s_mins, s_maxs : array-like, optional -- override the bounds.
        random_state : None, int or numpy.random.Generator -- for ``random_motors``.
        world_kwargs, sensor_kwargs, control_kwargs : dict, optional --
        passed to :class:`~.physics.TorsoWorld`, :class:`~.sensing.SensorConfig`
        and :class:`~.robots.ControlConfig`.
        sensory_bounds : {'measured', 'authors'} -- the default ``s_mins``/``s_maxs`` (see Sensory space).

    Version history
        v0: first release.
    """

    use_process = True
    robot: BimanualTorso

    def __init__(self, m_mins: ArrayLike | None = None, m_maxs: ArrayLike | None = None,
                 s_mins: ArrayLike | None = None, s_maxs: ArrayLike | None = None, *,
                 mode: Literal["absolute", "delta"] = "absolute", arm: Literal["both", "left", "right"] = "both",
                 sips: Sequence[str | int] | None = None, obj: Literal["none", "box", "circle", "triangle"] = "none",
                 object_pose: ArrayLike = (0.0, 1.3, 0.0), body: str | Sequence[float] = "human",
                 choose_m: bool = False, random_state: RandomStateLike = None,
                 world_kwargs: Mapping[str, Any] | None = None, sensor_kwargs: Mapping[str, Any] | None = None,
                 control_kwargs: Mapping[str, Any] | None = None,
                 sensory_bounds: Literal["measured", "authors"] = "measured") -> None:
        owner = "BimanualTorsoEnvironment"
        self.sensory_bounds = check_choice(sensory_bounds, "sensory_bounds", SENSORY_BOUNDS, owner=owner)
        self.mode = check_choice(mode, "mode", MODES, owner=owner)
        self.arm = check_choice(arm, "arm", ARMS, owner=owner)
        self.obj = check_choice(obj, "obj", OBJECTS + ("none",), owner=owner)
        if isinstance(body, str):
            check_choice(body, "body", tuple(BODIES), owner=owner)
        self.body = body
        self.choose_m = bool(choose_m)
        self.object_pose_init = tuple(check_array(object_pose, "object_pose", shape=(3,), owner=owner))
        self.random_state = random_state
        self._rng = check_random_state(random_state, owner=owner)
        self.world_kwargs = dict(world_kwargs or {})
        self.sensor_kwargs = dict(sensor_kwargs or {})
        self.control_kwargs = dict(control_kwargs or {})
        self.robot = BimanualTorso(body, obj=self.obj, object_pose=self.object_pose_init,
                                   sensor_config=SensorConfig(**self.sensor_kwargs),
                                   control_config=ControlConfig(**self.control_kwargs), **self.world_kwargs)
        robot = self.robot
        if sips is None:
            left, right = robot.arm_sip_slices[0].start, robot.arm_sip_slices[1].start
            ee = {"both": [left, right], "left": [left], "right": [right]}[self.arm]
            sips = ee + (list(robot.object_sips) if robot.world.has_object else [])
        self.sips = tuple(self._sip_index(s) for s in sips)
        if not self.sips:
            raise ValueError("The 'sips' parameter of %s must name at least one SIP." % owner)
        self._joints = robot._joints_for(None if self.arm == "both" else self.arm, owner)
        jlo, jhi = _rounded_joint_limits(robot, self._joints)
        lo, hi, ds = torso_bounds(robot, self.sips, self.sensory_bounds)
        pos_lo, pos_hi, ds = lo.ravel(), hi.ravel(), np.repeat(ds, 2)
        if self.mode == "absolute":
            d_m_lo, d_m_hi, d_s_lo, d_s_hi = jlo, jhi, pos_lo, pos_hi
        else:
            n_j = len(self._joints)
            d_m_lo = np.concatenate([jlo, -DM_LIM * np.ones(n_j)])
            d_m_hi = np.concatenate([jhi, DM_LIM * np.ones(n_j)])
            d_s_lo = np.concatenate([pos_lo, -ds])
            d_s_hi = np.concatenate([pos_hi, ds])
        bounds = []
        for name, value, default in (("m_mins", m_mins, d_m_lo), ("m_maxs", m_maxs, d_m_hi),
                                     ("s_mins", s_mins, d_s_lo), ("s_maxs", s_maxs, d_s_hi)):
            bounds.append(default if value is None else
                          check_array(value, name, shape=(len(default),), owner=owner))
        Environment.__init__(self, *bounds)
        if np.any(self.conf.m_mins >= self.conf.m_maxs) or np.any(self.conf.s_mins >= self.conf.s_maxs):
            raise ValueError("%s bounds must satisfy mins < maxs. Got m %s..%s, s %s..%s." % (
                owner, self.conf.m_mins, self.conf.m_maxs, self.conf.s_mins, self.conf.s_maxs))
        self._initial_state = robot.snapshot()
        self._sync_current()

    # ------------------------------------------------------------------ helpers
    def _sip_index(self, sip: str | int) -> int:
        try:
            return self.robot.sensor.index(sip)
        except ValueError as exc:
            raise ValueError("The 'sips' parameter of BimanualTorsoEnvironment: %s" % exc) from None

    def _positions(self) -> np.ndarray:
        return self.robot.sip_positions()[list(self.sips)].ravel()

    def _sync_current(self) -> None:
        self.current_motor_position = self.robot.joint_angles()[self._joints]
        self.current_sensori_position = self._positions()

    @property
    def n_joints(self) -> int:
        """The number of commanded joints."""
        return len(self._joints)

    # ------------------------------------------------------------------ explauto API
    def compute_sensori_effect(self, m_env: ArrayLike) -> np.ndarray:
        """Run the (validated, clipped) command ``m_env`` on the robot; the sensory vector it gives."""
        m = check_array(m_env, "m_env", shape=(self.conf.m_ndims,), owner="%s.compute_sensori_effect"
                        % type(self).__name__)
        robot = self.robot
        arm = None if self.arm == "both" else self.arm
        if self.mode == "absolute":
            robot.goto(m, arm=arm)
            self._sync_current()
            return self.current_sensori_position.copy()
        n = self.n_joints
        if self.choose_m:
            robot.goto(m[:n], arm=arm)
        s_before = self._positions()
        robot.delta(m[n:], arm=arm)
        self._sync_current()
        return np.concatenate([s_before, self.current_sensori_position - s_before])

def _config(**kwargs: Any) -> dict[str, Any]:
    return kwargs


#: Registered configurations of ``'bimanual_torso'``.
CONFIGURATIONS = {
    "default": _config(mode="absolute", arm="both"),
    "left_arm": _config(mode="absolute", arm="left"),
    "right_arm": _config(mode="absolute", arm="right"),
    "delta": _config(mode="delta", arm="both"),
    "delta_left": _config(mode="delta", arm="left"),
    "delta_right": _config(mode="delta", arm="right"),
    "delta_choose_m": _config(mode="delta", arm="both", choose_m=True),
    "box": _config(mode="absolute", arm="both", obj="box"),
    "circle": _config(mode="absolute", arm="both", obj="circle"),
    "triangle": _config(mode="absolute", arm="both", obj="triangle"),
    "box_delta": _config(mode="delta", arm="both", obj="box"),
    "circle_delta": _config(mode="delta", arm="both", obj="circle"),
    "triangle_delta": _config(mode="delta", arm="both", obj="triangle"),
    "long_forearm": _config(mode="absolute", arm="both", body="long_forearm"),
    "long_forearm_delta": _config(mode="delta", arm="both", body="long_forearm"),
}


@functools.lru_cache(maxsize=64)
def _testcases_cached(config_name: str, n_samples: int, seed: int) -> np.ndarray:
    kwargs: dict[str, Any] = {**CONFIGURATIONS[config_name], "random_state": seed}
    env = BimanualTorsoEnvironment(**kwargs)
    goals = []
    for m in env.random_motors(n_samples):
        goals.append(env.update(m, reset=True, log=False))
    out = np.array(goals)
    out.flags.writeable = False
    return out


def testcases(config_name: str, n_samples: int = 100, seed: int = 0) -> np.ndarray:
    """Reachable sensory goals of a configuration (``n_samples`` x s_ndims).

    Each is the outcome of a random motor command executed from the reset
    state, so every goal is reachable. Deterministic (``seed``) and cached.
    """
    check_choice(config_name, "config_name", tuple(CONFIGURATIONS), owner="testcases")
    n = check_int(n_samples, "n_samples", low=1, high=100000, owner="testcases")
    return np.array(_testcases_cached(config_name, n, int(seed)))


class MobilePusherEnvironment(_RobotEnvironment):
    """An e-puck-like disc pushing an object, as an Explauto environment.

    Description
        The freely moving pusher of the paper's Fig. 2 / Fig. 6 (right): a
        disc that can push the object from any direction. SIPs: p0 the pusher
        centre, then the object centre (s1) and marker (s2), with the same
        velocity, haptic and event definitions as the torso.

    Motor space m
        ``mode='delta'`` (default), explauto's ``mdmsds`` convention: ``(m, dm)``
        where ``m`` is the pusher position (context, x in [-2.8, 2.8], y in
        [-0.6, 4.6]) and ``dm`` in [-1, 1]^2 a velocity command (5 dm units/s
        for 10 steps, braked, 25 steps). ``choose_m=True`` first drives the
        pusher to ``m``. ``mode='absolute'``: a target position.

    Sensory space s
        Positions of the SIPs (pusher, object centre, object marker); in delta
        mode followed by their displacement during the command. Bounds as
        :class:`BimanualTorsoEnvironment`'s ``sensory_bounds`` (measured: the
        arena, and how far the pusher moves in one command).

    Arguments
        mode, obj, object_pose, choose_m, random_state, m_mins..s_maxs as for
        :class:`BimanualTorsoEnvironment`; pusher_kwargs for
        :class:`~.robots.MobilePusher`.

    Version history
        v0: first release.
    """

    use_process = True
    robot: MobilePusher

    def __init__(self, m_mins: ArrayLike | None = None, m_maxs: ArrayLike | None = None,
                 s_mins: ArrayLike | None = None, s_maxs: ArrayLike | None = None, *,
                 mode: Literal["absolute", "delta"] = "delta",
                 obj: Literal["none", "box", "circle", "triangle"] = "box",
                 object_pose: ArrayLike = (0.0, 1.3, 0.0), choose_m: bool = False,
                 random_state: RandomStateLike = None, pusher_kwargs: Mapping[str, Any] | None = None,
                 sensor_kwargs: Mapping[str, Any] | None = None,
                 sensory_bounds: Literal["measured", "authors"] = "measured") -> None:
        owner = "MobilePusherEnvironment"
        self.sensory_bounds = check_choice(sensory_bounds, "sensory_bounds", SENSORY_BOUNDS, owner=owner)
        self.mode = check_choice(mode, "mode", MODES, owner=owner)
        self.obj = check_choice(obj, "obj", OBJECTS + ("none",), owner=owner)
        self.choose_m = bool(choose_m)
        self.object_pose_init = tuple(check_array(object_pose, "object_pose", shape=(3,), owner=owner))
        self.random_state = random_state
        self._rng = check_random_state(random_state, owner=owner)
        self.pusher_kwargs = dict(pusher_kwargs or {})
        self.sensor_kwargs = dict(sensor_kwargs or {})
        self.robot = MobilePusher(obj=self.obj, object_pose=self.object_pose_init,
                                  sensor_config=SensorConfig(**self.sensor_kwargs), **self.pusher_kwargs)
        n_sips = self.robot.sensor.n_sips
        self.sips = tuple(range(n_sips))
        p_lo, p_hi = np.array([-2.8, -0.6]), np.array([2.8, 4.6])
        lo, hi, ds = pusher_bounds(self.robot, n_sips, self.sensory_bounds)
        pos_lo, pos_hi, ds = lo.ravel(), hi.ravel(), np.repeat(ds, 2)
        if self.mode == "absolute":
            d = (p_lo, p_hi, pos_lo, pos_hi)
        else:
            d = (np.concatenate([p_lo, -np.ones(2)]), np.concatenate([p_hi, np.ones(2)]),
                 np.concatenate([pos_lo, -ds]), np.concatenate([pos_hi, ds]))
        bounds = []
        for name, value, default in zip(("m_mins", "m_maxs", "s_mins", "s_maxs"), (m_mins, m_maxs, s_mins, s_maxs), d):
            bounds.append(default if value is None else check_array(value, name, shape=(len(default),), owner=owner))
        Environment.__init__(self, *bounds)
        self._initial_state = self.robot.snapshot()
        self._sync_current()

    def _positions(self) -> np.ndarray:
        return self.robot.sip_positions().ravel()

    def _sync_current(self) -> None:
        self.current_motor_position = self.robot.position()
        self.current_sensori_position = self._positions()

    def compute_sensori_effect(self, m_env: ArrayLike) -> np.ndarray:
        """Run the (validated, clipped) command ``m_env`` on the pusher; the sensory vector it gives."""
        m = check_array(m_env, "m_env", shape=(self.conf.m_ndims,), owner="%s.compute_sensori_effect"
                        % type(self).__name__)
        if self.mode == "absolute":
            self.robot.goto(m)
            self._sync_current()
            return self.current_sensori_position.copy()
        if self.choose_m:
            self.robot.goto(m[:2])
        s_before = self._positions()
        self.robot.delta(m[2:])
        self._sync_current()
        return np.concatenate([s_before, self.current_sensori_position - s_before])


#: Registered configurations of ``'mobile_pusher'``.
PUSHER_CONFIGURATIONS = {
    "default": _config(mode="delta", obj="box"),
    "box": _config(mode="delta", obj="box"),
    "circle": _config(mode="delta", obj="circle"),
    "triangle": _config(mode="delta", obj="triangle"),
    "absolute": _config(mode="absolute", obj="box"),
    "delta_choose_m": _config(mode="delta", obj="box", choose_m=True),
}


@functools.lru_cache(maxsize=16)
def _pusher_testcases_cached(config_name: str, n_samples: int, seed: int) -> np.ndarray:
    kwargs: dict[str, Any] = {**PUSHER_CONFIGURATIONS[config_name], "random_state": seed}
    env = MobilePusherEnvironment(**kwargs)
    out = np.array([env.update(m, reset=True, log=False) for m in env.random_motors(n_samples)])
    out.flags.writeable = False
    return out


def pusher_testcases(config_name: str, n_samples: int = 100, seed: int = 0) -> np.ndarray:
    """Reachable sensory goals of a ``'mobile_pusher'`` configuration."""
    check_choice(config_name, "config_name", tuple(PUSHER_CONFIGURATIONS), owner="pusher_testcases")
    n = check_int(n_samples, "n_samples", low=1, high=100000, owner="pusher_testcases")
    return np.array(_pusher_testcases_cached(config_name, n, int(seed)))
