"""The authors' evaluation protocol of the robot maps (Fig. 4d, 4e): test goals drawn from occupancy maps.

The authors evaluated their absolute and delta two-arm maps on 5 goals
redrawn at every evaluation (``original-implementation-facts.md`` §6.5): the
left goal sampled from the s0 occupancy map, the right one from the s3 map
and, for the delta map, a displacement Δs uniform in [-1, 1]^4 (most such
goals are out of reach). Each inverse test starts at the rest posture, goes
to the inverse's m (blocking) and, for the delta map, runs the 25-step delta
command, in exploit mode. The delta map's error is the unsquared norm over
the whole (s, Δs) goal, the absolute map's the squared norm; the forward
test runs 5 random (m, Δm) the same way and its error is squared.

The authors loaded occupancy maps learned during arm play. Here the maps are
a fixed artefact of each robot configuration, as the authors' stored maps
were: :func:`occupancy_maps` drives the arms from the rest posture to
``MAP_POSTURES`` postures uniform in the joint limits (seed ``MAP_SEED``) and
deposits each reached SIP position in that SIP's map. They do not depend on a
run's seed or learning, and are built once per process. :class:`TestMaps`
samples them as the authors' ``sampleMat`` did: uniformly over the cells
whose occupancy exceeds ``SUPPORT_THRESHOLD`` times the map's maximum.

The goals of an evaluation come from :func:`evaluation_rng` ``(seed, step)``:
a run, the same run resumed from a checkpoint, and ``evaluate_all`` called by
hand at the same step draw the same goals. The goals are not drawn from the
run's generators; the model's own exploit-mode queries draw from its
generator as the reachable protocol's do (a model not yet bootstrapped answers
randomly), the same number of times, so training is the same under either.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from explauto_bimanual._validation import check_choice, check_int
from explauto_bimanual.environments.reach import AUTHORS_DS
from explauto_bimanual.interest_models import ReachabilityMaps

if TYPE_CHECKING:
    from .goal_babbling import AbsoluteGoalBabbling, ContextGoalBabbling

__all__ = ["MAP_POSTURES", "MAP_SEED", "SUPPORT_THRESHOLD", "TEST_GOALS", "TestMaps", "authors_goals",
           "evaluate_absolute", "evaluate_delta", "evaluation_rng", "occupancy_maps"]

#: The test-goal protocols of the goal-babbling experiments.
TEST_GOALS = ("reachable", "authors")
#: Postures (uniform in the joint limits) whose reached SIP positions make the occupancy maps.
MAP_POSTURES = 1000
#: Seed of those postures (one fixed map per configuration, like the authors' stored maps).
MAP_SEED = 0
#: The authors' sampler accepts a cell whose occupancy exceeds this fraction of the map's maximum.
SUPPORT_THRESHOLD = 0.01


def check_test_goals(value: Any, owner: str) -> str:
    """``value`` if it names a protocol of :data:`TEST_GOALS` (ValueError naming the parameter otherwise)."""
    return str(check_choice(value, "test_goals", TEST_GOALS, owner=owner))


@dataclass(frozen=True)
class TestMaps:
    """Occupancy maps of the SIPs of a sensory vector (map k = SIP k of the vector) and their samplable support.

    Attributes
    ----------
    maps : ReachabilityMaps
        One map per SIP, indexed 0..n-1 in the sensory vector's order. Read-only.
    support : tuple of ndarray
        Per map, the flat indices of the cells above ``SUPPORT_THRESHOLD`` times its maximum.
    """

    maps: ReachabilityMaps
    support: tuple[np.ndarray, ...]

    __test__ = False  # not a pytest test class

    @property
    def n_sips(self) -> int:
        """Number of maps (SIPs)."""
        return len(self.support)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` position goals (n, 2 * n_sips): per SIP, a cell uniform over its support, a point uniform inside it."""
        n = check_int(n, "n", low=1, high=10**8, owner="TestMaps.sample")
        parts = []
        for k, cells in enumerate(self.support):
            m = self.maps[k]
            i, j = np.unravel_index(cells[rng.integers(0, len(cells), size=n)], m.shape)
            u = rng.random((n, 2))
            parts.append(np.stack([m.extent[0] + (i + u[:, 0]) * m.cell, m.extent[2] + (j + u[:, 1]) * m.cell], 1))
        return np.hstack(parts)

    def in_support(self, positions: Sequence[float]) -> bool:
        """Whether each SIP's part of ``positions`` (2 * n_sips) lies on a cell of its map's support."""
        p = np.asarray(positions, dtype=float)
        for k in range(self.n_sips):
            m = self.maps[k]
            x0, x1, y0, y1 = m.extent
            x, y = p[2 * k], p[2 * k + 1]
            if not (x0 <= x <= x1 and y0 <= y <= y1):
                return False
            if m.occupancy((x, y)) <= SUPPORT_THRESHOLD * float(m.grid.max()):
                return False
        return True


def _map_key(config_name: str) -> tuple[tuple[str, Any], ...]:
    """What the maps of a configuration depend on: its body, arms, object and SIPs (not its mode)."""
    from explauto_bimanual.environments.torso_env import CONFIGURATIONS

    return tuple(sorted((k, v) for k, v in CONFIGURATIONS[config_name].items() if k not in ("mode", "choose_m")))


def occupancy_maps(config_name: str) -> TestMaps:
    """The fixed occupancy maps of the ``'bimanual_torso'`` configuration ``config_name`` (built once per process).

    Each of ``MAP_POSTURES`` postures, uniform in the configuration's joint
    bounds (seed ``MAP_SEED``), is reached from the rest posture with the
    blocking go-to; the positions the SIPs of the sensory vector reach are
    deposited in their maps (:class:`~explauto_bimanual.interest_models.ReachabilityMap`:
    Gaussian kernel, cap 100, x in [-5, 5], y in [-1.5, 6]). Configurations
    differing only in mode (``'default'`` and ``'delta'``) share their maps.
    """
    from explauto_bimanual.environments.torso_env import CONFIGURATIONS

    check_choice(config_name, "config_name", tuple(CONFIGURATIONS), owner="occupancy_maps")
    return _occupancy_maps(_map_key(config_name))


@functools.lru_cache(maxsize=16)
def _occupancy_maps(key: tuple[tuple[str, Any], ...]) -> TestMaps:
    from explauto_bimanual.environments.torso_env import BimanualTorsoEnvironment

    env = BimanualTorsoEnvironment(**dict(key), mode="absolute", sensory_bounds="authors", random_state=MAP_SEED)
    rng = np.random.default_rng(MAP_SEED)
    lo, hi = env.conf.m_mins, env.conf.m_maxs
    arm = None if env.arm == "both" else env.arm
    n_sips = len(env.sips)
    maps = ReachabilityMaps(sips=range(n_sips), random_state=MAP_SEED, outside="clip")
    for _ in range(MAP_POSTURES):
        env.reset()
        env.robot.goto(lo + (hi - lo) * rng.random(len(lo)), arm=arm)
        s = env._positions()
        for k in range(n_sips):
            maps.add(k, s[2 * k:2 * k + 2])
    support = []
    for k in range(n_sips):
        grid = maps[k].grid
        grid.flags.writeable = False
        support.append(np.flatnonzero(grid > SUPPORT_THRESHOLD * grid.max()))
    return TestMaps(maps, tuple(support))


def evaluation_rng(seed: int, step: int) -> np.random.Generator:
    """The generator of the goals (and untrained-model commands) of the evaluation at ``step`` of a run."""
    return np.random.default_rng([int(seed), int(step)])


def authors_goals(maps: TestMaps, n: int, rng: np.random.Generator, n_delta: int = 0) -> np.ndarray:
    """``n`` goals (n, 2 * n_sips + n_delta): positions from the maps, then Δs uniform in [-1, 1]^n_delta."""
    goals = maps.sample(n, rng)
    if n_delta:
        goals = np.hstack([goals, rng.uniform(-AUTHORS_DS, AUTHORS_DS, (n, n_delta))])
    return goals


def _norm(diff: np.ndarray) -> float:
    return float(np.sqrt(np.sum(diff**2)))


def _squared(diff: np.ndarray) -> float:
    return float(np.sum(diff**2))


def evaluate_delta(xp: ContextGoalBabbling) -> tuple[dict[str, list[float]], np.ndarray]:
    """The authors' evaluation of a Context Goal Babbling map at its current step: ``(errors, goals)``.

    ``errors`` = ``{'forward', 'context', 'absolute'}``, one error per test:

    * absolute (the authors' inverse test, Fig. 4e): (m, Δm) = inverse of the
      goal (s, Δs); rest, go to m, run Δm; unsquared norm of (s, Δs) reached
      minus the goal;
    * context: from the posture the absolute test reached, Δm = g^Δm(m, s, Δs_goal)
      with that posture's (m, s), run; unsquared norm of Δs reached minus Δs_goal;
    * forward (the authors' forward test): random (m, Δm); rest, go to m, run
      Δm; squared norm of f^Δm(m, Δm) minus the (s, Δs) reached.

    An untrained map (no tuple) answers with random commands. The caller
    saves and restores the robot and sets exploit mode.
    """
    env, robot, sm = xp.env, xp.robot, xp.sm
    n, ns = xp.n_joints, xp.n_s
    arm = None if env.arm == "both" else env.arm
    m_dims, dm_dims = xp._m_dims(), xp._dm_dims()
    lo, hi = env.conf.m_mins[:n], env.conf.m_maxs[:n]
    rng = evaluation_rng(xp._authors_seed, xp.current_step)
    goals = authors_goals(occupancy_maps(xp.environment_config), xp.n_tests, rng, n_delta=ns)
    motors = [(lo + (hi - lo) * rng.random(n), rng.uniform(-1, 1, n)) for _ in range(xp.n_tests)]
    absolute, context, forward = [], [], []
    for goal, (m_f, dm_f) in zip(goals, motors):
        s_g, ds_g = goal[:ns], goal[ns:]
        if sm.size() == 0:
            m, dm = lo + (hi - lo) * rng.random(n), rng.uniform(-1, 1, n)
        else:
            mdm = np.asarray(sm.infer(list(env.conf.s_dims), m_dims + dm_dims, goal), dtype=float)
            m, dm = mdm[:n], mdm[n:]
        env.reset()
        robot.goto(m, arm=arm)
        reached = robot.snapshot()
        s1, m1 = env._positions(), robot.joint_angles()[env._joints]
        if sm.size() == 0:
            dm_c = rng.uniform(-1, 1, n)
        else:
            dm_c = np.asarray(sm.infer(xp._inverse_in_dims(), dm_dims, np.concatenate([m1, s1, ds_g])), dtype=float)
        robot.delta(np.clip(dm_c, -1, 1), arm=arm)
        context.append(_norm(env._positions() - s1 - ds_g))
        robot.restore(reached)
        robot.delta(np.clip(dm, -1, 1), arm=arm)
        absolute.append(_norm(np.concatenate([s1 - s_g, env._positions() - s1 - ds_g])))
        env.reset()
        robot.goto(m_f, arm=arm)
        s_f = env._positions()
        robot.delta(dm_f, arm=arm)
        reached_f = np.concatenate([s_f, env._positions() - s_f])
        if sm.size() == 0:
            forward.append(_squared(reached_f))
        else:
            pred = np.asarray(sm.forward_prediction(np.concatenate([m_f, dm_f])), dtype=float)
            forward.append(_squared(pred - reached_f))
    return {"forward": forward, "context": context, "absolute": absolute}, goals


def evaluate_absolute(xp: AbsoluteGoalBabbling) -> tuple[list[float], np.ndarray]:
    """The authors' inverse test of the absolute map (Fig. 4d) at its current step: ``(errors, goals)``.

    Per goal: m = inverse of the goal (random for an untrained map); rest, go
    to m; squared norm of the positions reached minus the goal. The caller
    saves and restores the robot and sets exploit mode.
    """
    env, sm = xp.env, xp.sm
    rng = evaluation_rng(xp._authors_seed, xp.current_step)
    goals = authors_goals(occupancy_maps(xp.environment_config), xp.n_tests, rng)
    errors = []
    for g in goals:
        if sm.size() == 0:
            m = env.conf.m_mins + env.conf.m_ranges * rng.random(env.conf.m_ndims)
        else:
            m = env.compute_motor_command(np.asarray(sm.inverse_prediction(g), dtype=float))
        s = env.update(m, reset=True, log=False)
        errors.append(_squared(s - g))
    return errors, goals
