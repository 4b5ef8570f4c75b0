"""Random-command fuzzing of the robots: no NaN, no escape, joints within their limits.

:func:`fuzz_robot` drives a robot with random commands of every kind (delta,
absolute, tracking and closed-loop (servo-loop) moves with targets inside and far outside the limits,
teleports of the object and of the arms, rests), interleaved with snapshots,
restores and pickling, and checks after every command that

* every body pose and velocity and every observed signal is finite;
* no body has left the arena (the inside of the walls);
* no joint is past its limit by more than ``joint_tolerance`` (Chipmunk's
  rotary limits are solved like contacts: a fast fold may overshoot a little
  for a step before the limit's bias pushes it back);
* a restore reproduces the snapshot's state exactly.

A teleport (of the object, the pusher, or the arms to their rest posture)
that leaves shapes overlapping is undone and counted: the contact solver would
separate them at the next step as violently as the overlap is deep. The arms
are teleported only to the rest posture, as the algorithms do: teleported to
arbitrary angles they can cross each other, and their motors then drive them
through one another (joints 0.3-0.5 rad past their limits, a hand pushed
through a wall), a state no sequence of commands reaches.

The test suite runs a few hundred commands per object; ``python -m
benchmarks.fuzz_world`` runs 100 000 and more on demand.
"""

from __future__ import annotations

import dataclasses
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np

from explauto_bimanual._validation import RandomStateLike, check_int, check_random_state, check_real

from .robots import BimanualTorso, MobilePusher
from .specs import ARENA

__all__ = ["FuzzReport", "fuzz_robot"]

#: How far past a joint limit a joint may be after a command (rad); see the module docstring.
JOINT_TOLERANCE = 0.05
#: Overlap (world units) below which shapes count as touching, not overlapping (Chipmunk's collision slop).
OVERLAP_SLOP = 0.01


@dataclasses.dataclass
class FuzzReport:
    """What a fuzz run found (counts of commands and of each kind of failure)."""

    commands: int = 0
    snapshots: int = 0
    non_finite: int = 0
    escapes: int = 0
    limit_violations: int = 0
    replay_mismatches: int = 0
    overlapping_teleports: int = 0
    max_limit_excess: float = 0.0
    failures: list[str] = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when no failure of any kind was found."""
        return not (self.non_finite or self.escapes or self.limit_violations or self.replay_mismatches)

    def merge(self, other: FuzzReport) -> FuzzReport:
        """Add ``other``'s counts and failures to this report; returns this report."""
        for f in ("commands", "snapshots", "non_finite", "escapes", "limit_violations", "replay_mismatches",
                  "overlapping_teleports"):
            setattr(self, f, getattr(self, f) + getattr(other, f))
        self.max_limit_excess = max(self.max_limit_excess, other.max_limit_excess)
        self.failures.extend(other.failures)
        return self

    def as_dict(self) -> dict[str, Any]:
        """The report as plain data (at most 20 failures listed)."""
        d = dataclasses.asdict(self)
        d["failures"] = d["failures"][:20]
        d["ok"] = self.ok
        return d


def _targets(robot: BimanualTorso, rng: np.random.Generator) -> np.ndarray:
    """Joint targets: inside the limits mostly, sometimes far outside (they are clipped)."""
    lo, hi = robot.joint_mins, robot.joint_maxs
    if rng.random() < 0.2:
        return rng.uniform(lo - 3.0, hi + 3.0)
    return rng.uniform(lo, hi)


def _arena_pose(rng: np.random.Generator, margin: float = 0.6) -> np.ndarray:
    xmin, xmax, ymin, ymax = ARENA
    return np.array([rng.uniform(xmin + margin, xmax - margin), rng.uniform(ymin + margin, ymax - margin),
                     rng.uniform(-np.pi, np.pi)])


#: Commands that teleport bodies; one that leaves shapes overlapping is undone (see :func:`_teleport`).
TELEPORTS = frozenset(("teleport_object", "teleport_pusher", "rest"))


def _torso_command(robot: BimanualTorso, rng: np.random.Generator) -> str:
    kind = str(rng.choice(["delta", "delta", "delta", "extreme_delta", "goto", "track", "servo_loop",
                           "teleport_object", "rest", "arm_delta"]))
    n = robot.n_joints
    if kind == "delta":
        robot.delta(rng.uniform(-1, 1, n))
    elif kind == "extreme_delta":
        robot.delta(rng.choice([-1.0, 1.0, -50.0, 50.0], n))  # clipped to [-1, 1]
    elif kind == "arm_delta":
        robot.delta(rng.uniform(-1, 1, n // 2), arm=str(rng.choice(["left", "right"])))
    elif kind == "goto":
        robot.goto(_targets(robot, rng))
    elif kind == "track":
        robot.track(_targets(robot, rng), int(rng.integers(1, 40)))
    elif kind == "servo_loop":  # new random targets every few steps
        robot.servo_loop(lambda glance: _targets(robot, rng), int(rng.integers(1, 6)), int(rng.integers(1, 20)))
    elif kind == "teleport_object" and robot.world.has_object:
        robot.set_object_pose(_arena_pose(rng))
    elif kind == "rest":
        robot.rest(exact=bool(rng.random() < 0.5))
    return kind


def _pusher_command(robot: MobilePusher, rng: np.random.Generator) -> str:
    kind = str(rng.choice(["delta", "delta", "push", "goto", "teleport_object", "teleport_pusher"]))
    if kind == "delta":
        robot.delta(rng.uniform(-1.5, 1.5, 2))
    elif kind == "push":
        robot.push(rng.uniform(-5, 5, 2), int(rng.integers(1, 60)))
    elif kind == "goto":
        robot.goto(_arena_pose(rng, margin=0.3)[:2])
    elif kind == "teleport_object" and robot.world.has_object:
        robot.set_object_pose(_arena_pose(rng))
    elif kind == "teleport_pusher":
        robot.set_position(_arena_pose(rng, margin=0.3)[:2])
    return kind


def _check(robot: BimanualTorso | MobilePusher, report: FuzzReport, where: str, joint_tolerance: float) -> None:
    world = robot.world
    poses, velocities = world.body_poses(), world.body_velocities()
    obs = robot.observe()
    signals = (poses, velocities, obs.positions, obs.velocities, obs.haptics)
    if not all(np.all(np.isfinite(a)) for a in signals):
        report.non_finite += 1
        report.failures.append("non-finite state after %s" % where)
        return
    xmin, xmax, ymin, ymax = ARENA
    inside = (poses[:, 0] > xmin) & (poses[:, 0] < xmax) & (poses[:, 1] > ymin) & (poses[:, 1] < ymax)
    # bodies without shapes (the pusher's kinematic drive point) collide with nothing and may leave the arena
    solid = np.zeros(len(poses), dtype=bool)
    solid[[g["body"] for g in world.geometry() if g["body"] >= 0]] = True
    inside |= ~solid
    if not inside.all():
        report.escapes += 1
        report.failures.append("bodies %s outside the arena after %s: %s"
                               % ([world.body_names[i] for i in np.flatnonzero(~inside)], where,
                                  poses[~inside].tolist()))
    if isinstance(robot, BimanualTorso):
        q = robot.joint_angles()
        excess = float(np.max(np.maximum(robot.joint_mins - q, q - robot.joint_maxs)))
        report.max_limit_excess = max(report.max_limit_excess, excess)
        if excess > joint_tolerance:
            report.limit_violations += 1
            report.failures.append("joint past its limit by %.4f rad after %s" % (excess, where))


def _run_command(robot: Any, command: Callable[[Any, np.random.Generator], str], rng: np.random.Generator,
                 report: FuzzReport) -> str:
    """Send one random command; undo it (and count it) if it teleported a body into an overlap."""
    before = robot.snapshot() if robot.world.max_penetration() <= OVERLAP_SLOP else None
    kind = command(robot, rng)
    if kind in TELEPORTS and before is not None and robot.world.max_penetration() > OVERLAP_SLOP:
        # a teleport into an overlap is resolved by the contact solver at once, as violently as the
        # overlap is deep (joints pass their limits, links can be pushed through a wall): not a command
        # a controller would send, so it is undone and counted
        robot.restore(before)
        report.overlapping_teleports += 1
    return kind


def fuzz_robot(robot: BimanualTorso | MobilePusher, n_commands: int, random_state: RandomStateLike = None,
               snapshot_every: int = 7, joint_tolerance: float = JOINT_TOLERANCE) -> FuzzReport:
    """Drive ``robot`` with ``n_commands`` random commands and check it after each one.

    Parameters
    ----------
    robot : BimanualTorso or MobilePusher
    n_commands : int
    random_state : None, int or numpy.random.Generator
    snapshot_every : int
        On average, one snapshot (then a restore, a copy or a replay check) every
        this many commands.
    joint_tolerance : float
        Allowed excess of a joint over its limit (rad).

    Returns
    -------
    FuzzReport
    """
    if not isinstance(robot, (BimanualTorso, MobilePusher)):
        raise TypeError("The 'robot' parameter of fuzz_robot must be a BimanualTorso or a MobilePusher. Got %r "
                        "instead." % (robot,))
    n_commands = check_int(n_commands, "n_commands", low=0, high=10**9, owner="fuzz_robot")
    snapshot_every = check_int(snapshot_every, "snapshot_every", low=1, high=10**9, owner="fuzz_robot")
    joint_tolerance = check_real(joint_tolerance, "joint_tolerance", low=0.0, owner="fuzz_robot")
    rng = check_random_state(random_state, owner="fuzz_robot")
    command: Callable[[Any, np.random.Generator], str]
    if isinstance(robot, MobilePusher):
        command = _pusher_command
    else:
        command = _torso_command
    report = FuzzReport()
    for k in range(n_commands):
        kind = _run_command(robot, command, rng, report)
        report.commands += 1
        _check(robot, report, "command %d (%s)" % (k, kind), joint_tolerance)
        if rng.random() < 1.0 / snapshot_every:
            report.snapshots += 1
            state = robot.snapshot()
            what = rng.choice(["restore", "replay", "pickle"])
            if what == "pickle":
                robot = pickle.loads(pickle.dumps(robot))
            elif what == "replay":
                # the same command from the same state twice: identical outcomes
                seed = int(rng.integers(2**63))
                _run_command(robot, command, np.random.default_rng(seed), report)
                first = robot.snapshot()
                robot.restore(state)
                _run_command(robot, command, np.random.default_rng(seed), report)
                second = robot.snapshot()
                if not first.world.equals(second.world):
                    report.replay_mismatches += 1
                    report.failures.append("replay from a snapshot differs after command %d" % k)
            else:
                robot.restore(state)
                if not robot.world.snapshot().equals(state.world):
                    report.replay_mismatches += 1
                    report.failures.append("restore did not reproduce the snapshot after command %d" % k)
            _check(robot, report, "snapshot after command %d (%s)" % (k, what), joint_tolerance)
    return report
