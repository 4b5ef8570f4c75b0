"""Event-Based Learning (paper Algorithm 2): sensory maps learned from sensory events.

For every event (a speed or haptic change) of a SIP s_i with causal context
C = {s_j : j != i, h_j > 0 or |v_j| > 0}::

    for s_j in C:                 error  = |<s_i, Δs_i> - f_ij(s_j, Δs_j, s_i)|, update f_ij if > th_error
    for s_j, s_k in C (j < k):    error2 = |<s_i, Δs_i> - f_ijk(s_j, s_k, Δs_j, Δs_k, s_i)|, update if > th_error

and a Gaussian goes to the reachability map of each SIP involved in an update
(the paper's "map of the involved interest point, causing the movement"; the
code's rule -- the event SIP, at its own position -- is ``map_policy='event'``).
Every causal pair is updated independently (the code's short-circuit, which
stopped after the first successful update, is not reproduced).

:class:`EventLearner` is the learning core; attach it to any robot
(``learner.attach(robot)``) to learn from another experiment's motion.
:class:`EventBasedLearning` is an explauto Experiment running the authors'
object-play behaviour: the object is put at a random pose and the hands reach
towards it from random directions.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from explauto_bimanual._io import expect_meta, file_contents, load_npz, save_npz
from explauto_bimanual._validation import check_array, check_choice, check_int, check_random_state, check_real
from explauto_bimanual.environments.sensing import EVENT_KINDS
from explauto_bimanual.interest_models import ReachabilityMaps
from explauto_bimanual.sensorimotor_models import SensoryMap, ThreeSIPMap, TwoPointMap, TwoSIPMap

from ._build import build_environment, object_configuration
from .base import (
    BimanualExperiment,
    NullInterestModel,
    NullSensorimotorModel,
    check_seed,
    make_agent,
    register_experiment,
    spawn_seeds,
)
from .behaviors import arm_reacher

if TYPE_CHECKING:
    from explauto_bimanual.environments import BimanualTorso, Event, Trajectory

__all__ = ["EventBasedLearning", "EventLearner", "pusher_play"]

_LEARNER_FORMAT = "explauto-bimanual/event-learner"


class EventLearner:
    """Learns the two- and three-SIP sensory maps from a robot's events.

    Parameters
    ----------
    n_sips : int
        Number of SIPs of the robot (8 for the torso with an object).
    targets : sequence of int, optional
        SIPs whose events train maps (default: every SIP).
    actuators : sequence of int, optional
        SIPs allowed as causes j, k (default: every SIP).
    triples_for : sequence of int, optional
        Targets for which three-SIP maps f_ijk are learned (default: none;
        e.g. the object SIPs (6, 7)).
    two_point : (int, int), optional
        The object's two SIPs (6, 7): on events of the first, learn the
        two-point maps f_{6,7,j}(s_j, Δs_j, s6, s7) = <s6, s7, Δs6, Δs7> (Fig. 6).
    th_error : float, default=0.01
        Update a map only when its prediction error exceeds this (the code's
        0.01 for sensory maps).
    event_kinds : sequence of str, optional
        Event kinds that trigger learning (default: all the sensor reports).
    map_policy : {'causal', 'event', 'both', 'none'}, default='causal'
    n_neighbors : int, default=1
        Neighbours averaged by the maps' predictions (1: the paper's nearest neighbour).
    reachability : ReachabilityMaps, optional
        Maps to deposit into (created over all SIPs by default).
    random_state : int or Generator
    """

    def __init__(self, n_sips: int, *, targets: Sequence[int] | None = None, actuators: Sequence[int] | None = None,
                 triples_for: Sequence[int] = (), two_point: Sequence[int] | None = None, th_error: float = 0.01,
                 event_kinds: Sequence[str] | None = None, map_policy: str = "causal",
                 reachability: ReachabilityMaps | None = None, n_neighbors: int = 1,
                 random_state: int | np.random.Generator | None = 0) -> None:
        owner = "EventLearner"
        self.n_sips = check_int(n_sips, "n_sips", low=2, high=1000, owner=owner)
        rng = range(self.n_sips)
        self.targets = tuple(rng) if targets is None else tuple(check_int(t, "targets", low=0, high=self.n_sips - 1,
                                                                          owner=owner) for t in targets)
        self.actuators = tuple(rng) if actuators is None else tuple(
            check_int(a, "actuators", low=0, high=self.n_sips - 1, owner=owner) for a in actuators)
        self.triples_for = tuple(check_int(t, "triples_for", low=0, high=self.n_sips - 1, owner=owner)
                                 for t in triples_for)
        self.two_point = None if two_point is None else tuple(
            check_int(t, "two_point", low=0, high=self.n_sips - 1, owner=owner) for t in two_point)
        if self.two_point is not None and len(self.two_point) != 2:
            raise ValueError("The 'two_point' parameter of %s must be two SIPs (e.g. (6, 7)). Got %r instead."
                             % (owner, two_point))
        self.th_error = check_real(th_error, "th_error", low=0.0, owner=owner)
        if event_kinds is not None:
            if isinstance(event_kinds, str):
                raise TypeError("The 'event_kinds' parameter of %s must be a sequence of event kinds (%s). Got %r "
                                "instead." % (owner, list(EVENT_KINDS), event_kinds))
        self.event_kinds = None if event_kinds is None else frozenset(
            check_choice(k, "event_kinds", EVENT_KINDS, owner=owner) for k in event_kinds)
        self.map_policy = check_choice(map_policy, "map_policy", ("causal", "event", "both", "none"), owner=owner)
        self.n_neighbors = check_int(n_neighbors, "n_neighbors", low=1, high=1000, owner=owner)
        self.random_state = random_state
        self.reach = reachability if reachability is not None else ReachabilityMaps(
            sips=rng, random_state=random_state, outside="clip")
        self.pairs: dict[tuple[int, int], SensoryMap] = {}
        self.triples: dict[tuple[int, int, int], SensoryMap] = {}
        self.two_points: dict[int, SensoryMap] = {}  # j -> f_{6,7,j}
        self.n_events = 0
        self.n_updates = 0
        self.errors: list[float] = []  # prequential squared velocity errors of f_ij, one per (event, j) with a map
        self._robot = None

    # ------------------------------------------------------------------ observing
    def attach(self, robot: Any) -> EventLearner:
        """Learn from every event ``robot`` senses from now on."""
        self.detach()
        robot.add_listener(self)
        self._robot = robot
        return self

    def detach(self) -> None:
        """Stop learning from the attached robot (if any)."""
        if self._robot is not None:
            self._robot.remove_listener(self)
            self._robot = None

    def __call__(self, trajectory: Trajectory) -> None:
        for e in trajectory.events:
            self.learn_event(e)

    # ------------------------------------------------------------------ learning
    def pair_map(self, i: int, j: int) -> SensoryMap:
        """f_ij, created empty on first use."""
        key = (int(i), int(j))
        if key not in self.pairs:
            self.pairs[key] = TwoSIPMap(i, j, random_state=0, n_neighbors=self.n_neighbors)
        return self.pairs[key]

    def triple_map(self, i: int, j: int, k: int) -> SensoryMap:
        """f_ijk (j, k in either order), created empty on first use."""
        low, high = sorted((int(j), int(k)))
        key = (int(i), low, high)
        if key not in self.triples:
            self.triples[key] = ThreeSIPMap(key[0], key[1], key[2], random_state=0, n_neighbors=self.n_neighbors)
        return self.triples[key]

    def two_point_map(self, j: int) -> SensoryMap:
        """f_{6,7,j} (the two object SIPs of ``two_point``), created empty on first use."""
        key = int(j)
        if self.two_point is None:
            raise ValueError("%s.two_point_map needs the 'two_point' parameter (two SIPs, e.g. (6, 7))."
                             % type(self).__name__)
        if key not in self.two_points:
            self.two_points[key] = TwoPointMap(key, targets=self.two_point, random_state=0,
                                               n_neighbors=self.n_neighbors)
        return self.two_points[key]

    def learn_event(self, event: Event) -> int:
        """Apply Algorithm 2 to one :class:`~explauto_bimanual.environments.Event`; returns the updates made."""
        i = event.sip
        if i not in self.targets or (self.event_kinds is not None and event.kind not in self.event_kinds):
            return 0
        self.n_events += 1
        p, v = event.positions, event.velocities
        context = [j for j in event.context if j in self.actuators and j != i]
        updated = []
        for j in context:
            f = self.pair_map(i, j)
            if f.size():
                # prequential error: the map's prediction of this event before learning it
                pred, _ = f.predict(actuator_vel=v[j], target_pos=p[i], actuator_pos=p[j])
                self.errors.append(float(np.sum((np.asarray(pred).ravel() - v[i]) ** 2)))
            if f.update(actuator_pos=p[j], actuator_vel=v[j], target_pos=p[i], target_vel=v[i],
                        threshold=self.th_error):
                updated.append(j)
        n = len(updated)
        if self.two_point is not None and i == self.two_point[0]:
            # two object points: how s6 and s7 move together when s_j pushes (rotations, Fig. 6)
            a, b = self.two_point
            for j in context:
                if j == b:
                    continue
                if self.two_point_map(j).update(actuator_pos=p[j], actuator_vel=v[j], target_pos=[p[a], p[b]],
                                                target_vel=[v[a], v[b]], threshold=self.th_error):
                    n += 1
        if i in self.triples_for:
            for j, k in itertools.combinations(sorted(context), 2):
                g = self.triple_map(i, j, k)
                if g.update(actuator_pos=[p[j], p[k]], actuator_vel=[v[j], v[k]], target_pos=p[i], target_vel=v[i],
                            threshold=self.th_error):
                    n += 1
                    updated.extend((j, k))
        if n:
            self.n_updates += n
            if self.map_policy in ("causal", "both"):
                for j in sorted(set(updated)):
                    if j in self.reach.maps:
                        self.reach.add(j, p[j])
            if self.map_policy in ("event", "both") and i in self.reach.maps:
                self.reach.add(i, p[i])
        return n

    # ------------------------------------------------------------------ read-outs
    def sizes(self) -> dict[str, int]:
        """Tuples per map: {'f_i_j': n, 'f_i_j_k': n}."""
        out = {"f_%d_%d" % k: m.size() for k, m in sorted(self.pairs.items())}
        out.update({"f_%d_%d_%d" % k: m.size() for k, m in sorted(self.triples.items())})
        if self.two_point is not None:
            out.update({"f_%d_%d__%d" % (self.two_point + (j,)): m.size() for j, m in sorted(self.two_points.items())})
        return out

    def prediction_errors(self, tests: Sequence[tuple]) -> list[float]:
        """Squared velocity-prediction error of f_ij for test tuples ``(i, j, p_j, v_j, p_i, v_i)``."""
        errors = []
        for i, j, pj, vj, pi, vi in tests:
            f = self.pairs.get((int(i), int(j)))
            if f is None or f.size() == 0:
                errors.append(float(np.sum(np.asarray(vi) ** 2)))  # no map: predicts no motion
                continue
            pred, _ = f.predict(actuator_vel=vj, target_pos=pi, actuator_pos=pj)
            errors.append(float(np.sum((np.asarray(pred).ravel() - vi) ** 2)))
        return errors

    # ------------------------------------------------------------------ state
    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Every map's, the reachability maps' and the counters' state as ``(arrays, JSON meta)``."""
        arrays: dict[str, np.ndarray] = {}
        meta: dict[str, Any] = {"pairs": [], "triples": [], "two_points": [], "n_events": self.n_events,
                                "n_updates": self.n_updates}
        arrays["errors"] = np.array(self.errors, dtype=float)
        for kind, maps in (("pairs", self.pairs), ("triples", self.triples),
                           ("two_points", {(j,): m for j, m in self.two_points.items()})):
            for key, m in sorted(maps.items()):
                a, mm = m.get_state()
                name = "%s_%s" % (kind, "_".join(map(str, key)))
                for k, val in a.items():
                    arrays["%s/%s" % (name, k)] = val
                meta[kind].append({"key": list(key), "meta": mm})
        a, mm = self.reach.get_state()
        arrays.update({"reach/" + k: v for k, v in a.items()})
        meta["reach"] = mm
        return arrays, meta

    def set_state(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        """Restore :meth:`get_state`'s output; everything is checked first (on error the learner is unchanged)."""
        owner = "EventLearner.set_state"
        counts = [meta.get(k) for k in ("n_events", "n_updates")]
        if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in counts):
            raise ValueError("%s: n_events and n_updates must be non-negative ints. Got %r instead." % (owner, counts))
        errors = check_array(arrays["errors"], "errors", shape=(None,), owner=owner)
        if np.any(errors < 0):
            raise ValueError("%s: the squared errors must be >= 0. Got %r instead." % (owner, errors.min()))
        names = {"errors"} | {k for k in arrays if k.startswith("reach/")}
        old = self.pairs, self.triples, self.two_points
        self.pairs, self.triples, self.two_points = {}, {}, {}
        try:
            for kind, make in (("pairs", self.pair_map), ("triples", self.triple_map),
                               ("two_points", self.two_point_map)):
                entries = meta[kind]
                if not isinstance(entries, list):
                    raise ValueError("%s: %r must be a list of maps. Got %.100r instead." % (owner, kind, entries))
                for entry in entries:
                    if not (isinstance(entry, dict) and isinstance(entry.get("key"), list)
                            and all(isinstance(v, int) and not isinstance(v, bool) for v in entry["key"])
                            and isinstance(entry.get("meta"), dict)):
                        raise ValueError("%s: a %s entry must hold an int 'key' list and a 'meta' record. Got %.100r "
                                         "instead." % (owner, kind, entry))
                    key = tuple(entry["key"])
                    m = make(*key)
                    name = "%s_%s/" % (kind, "_".join(map(str, key)))
                    part = {k[len(name):]: v for k, v in arrays.items() if k.startswith(name)}
                    names |= {name + k for k in part}
                    m.set_state(part, entry["meta"])
            if names != set(arrays):
                raise ValueError("%s: arrays %s belong to no map" % (owner, sorted(set(arrays) - names)[:5]))
            self.reach.set_state({k[6:]: v for k, v in arrays.items() if k.startswith("reach/")}, meta["reach"])
        except BaseException:
            self.pairs, self.triples, self.two_points = old
            raise
        self.n_events, self.n_updates = meta["n_events"], meta["n_updates"]
        self.errors = [float(e) for e in errors]

    def save(self, path: str | os.PathLike) -> None:
        """Write the learner (its parameters, maps and counters) to the npz file ``path``, atomically."""
        arrays, meta = self.get_state()
        meta["init"] = dict(n_sips=self.n_sips, targets=list(self.targets), actuators=list(self.actuators),
                            triples_for=list(self.triples_for),
                            two_point=None if self.two_point is None else list(self.two_point),
                            th_error=self.th_error, map_policy=self.map_policy, n_neighbors=self.n_neighbors)
        save_npz(path, arrays, meta, fmt=_LEARNER_FORMAT, version=1)

    @classmethod
    def load(cls, path: str | os.PathLike) -> EventLearner:
        """A learner read from a file :meth:`save` wrote (contents checked: FileFormatError naming the file)."""
        arrays, meta = load_npz(path, fmt=_LEARNER_FORMAT, version=1)
        init = expect_meta(meta, "init", path, dict)
        with file_contents(path, "event-learner file"):
            learner = cls(**init, random_state=0)
            learner.set_state(arrays, meta)
        return learner


def pusher_play(robot: Any, learner: EventLearner, n_pushes: int, rng: np.random.Generator, *,
                centre: Sequence[float] = (0.0, 1.3), spread: float = 0.3, n_steps: int = 60,
                speeds: tuple[float, float] = (1.0, 4.0), deviation: float = np.pi / 6) -> EventLearner:
    """Systematic pushes of a :class:`~explauto_bimanual.environments.MobilePusher` (the e-puck of Fig. 2).

    Each push: the object at a random pose around ``centre``, the pusher just
    outside it in a random direction, pushing towards the centre (within
    ``deviation``) at a random speed. ``learner`` (an :class:`EventLearner`
    over the pusher's SIPs) learns from the events.
    """
    learner.attach(robot)
    spec = robot.world.object_spec
    extent = spec.size if spec.kind == "circle" else spec.size / 2 * np.sqrt(2)
    try:
        for _ in range(int(n_pushes)):
            pose = np.array([centre[0] + rng.uniform(-spread, spread), centre[1] + rng.uniform(-spread, spread),
                             rng.uniform(-np.pi, np.pi)])
            robot.set_object_pose(pose)
            a = rng.uniform(-np.pi, np.pi)
            u = np.array([np.cos(a), np.sin(a)])
            robot.set_position(pose[:2] + (extent + robot.world.radius + rng.uniform(0.02, 0.2)) * u)
            b = a + np.pi + rng.uniform(-deviation, deviation)
            robot.push(rng.uniform(*speeds) * np.array([np.cos(b), np.sin(b)]), n_steps)
    finally:
        learner.detach()
    return learner


def _random_object_pose(robot: BimanualTorso, rng: np.random.Generator, centre: Sequence[float] = (0.0, 1.3),
                        spread: float = 0.65, tries: int = 50) -> np.ndarray:
    """A random pose around ``centre`` that does not overlap the arms."""
    for _ in range(tries):
        pose = np.array([centre[0] + rng.uniform(-spread, spread), centre[1] + rng.uniform(-spread, spread),
                         rng.uniform(-np.pi, np.pi)])
        robot.world.set_object_pose(pose)
        if robot.world.max_penetration(("object",)) == 0.0:
            return pose
    robot.world.set_object_pose((centre[0], centre[1], 0.0))
    return np.array([centre[0], centre[1], 0.0])


#: The sensor settings of EventBasedLearning's ``sensing``: SensorConfig keyword arguments.
SENSING: dict[str, dict[str, Any]] = {
    "authors": dict(event_kinds=("speed_up",), context_speed=float("inf"), context_haptic=0.3,
                    context_sips=(0, 1, 2, 3, 4, 5)),
    "text": {},
}


@register_experiment
class EventBasedLearning(BimanualExperiment):
    """Event-Based Learning during the authors' object play (Algorithm 2, Fig. 3, Fig. 5).

    Each iteration is one reach: the active arm (alternating) goes, with the
    original's position control, to the joint angles that put its hand at the
    object centre plus ``reach_offset`` times a random unit vector (through an
    inverse model of the arm). Every ``reaches_per_pose`` reaches the arms rest
    and the object is put at a new random pose (centre (0, 1.3) +- 0.65,
    angle uniform). The :class:`EventLearner` learns from every event.

    Evaluation: the squared error of the f_ij velocity predictions on a fixed
    set of held-out events (from a separate play session).

    Parameters
    ----------
    obj : {'box', 'circle', 'triangle'}
    body : {'human', 'long_forearm'}
    reaches_per_pose : int, default=4
    reach_offset : float, default=0.3
    targets, actuators, triples_for, th_error, map_policy
        See :class:`EventLearner` (default targets: the object SIPs 6, 7;
        actuators: every SIP; triples for the object centre).
    n_tests : int, default=200
        Held-out test tuples (events of a separate play session), kept as
        ``tests``: ``(i, j, p_j, v_j, p_i, v_i)`` tuples, as
        :meth:`EventLearner.prediction_errors` takes them.
    sensing : {'authors', 'text'}, default='authors'
        Which events and causal contexts the robot's sensor reports: the
        authors' code's (speed onsets only; the context of an event is the
        arm SIPs with haptic > 0.3, :meth:`SensorConfig.original`) or the
        paper's words taken literally (every event kind; the context is every
        other SIP with haptic or speed > 0.01, ``SensorConfig()``); see
        ``docs/fidelity.md``.
    test_events : {'contact', 'all'}, default='contact'
        Which (event, actuator) pairs are held-out tests: those where the
        actuator SIP touches the object (haptic >= the sensor's ``haptic_on``),
        or every actuator of the causal context (which also holds SIPs that
        merely move elsewhere, whose effect on the object is noise).
    eval_every : int, default=20
    reacher_samples : int, default=6000
        Size of the arms' inverse models (forward-kinematics samples).
    random_state, progress, checkpoint_dir, checkpoint_every, th_error_stop
    """

    kind = "event_based_learning"
    stop_parameter = "th_error_stop"  # `th_error` is the event learner's update threshold

    def __init__(self, obj: str = "box", body: str | Sequence[float] = "human", *, reaches_per_pose: int = 4,
                 reach_offset: float = 0.3, targets: Sequence[int] | None = (6, 7),
                 actuators: Sequence[int] | None = None, triples_for: Sequence[int] = (6,),
                 two_point: Sequence[int] | None = (6, 7), th_error: float = 0.01, map_policy: str = "causal",
                 event_kinds: Sequence[str] | None = None, sensing: str = "authors", n_tests: int = 200,
                 test_events: str = "contact", eval_every: int = 20, reacher_samples: int = 6000,
                 n_neighbors: int = 1,
                 random_state: int | None = 0, progress: bool | None = None,
                 checkpoint_dir: str | os.PathLike | None = None, checkpoint_every: int = 0,
                 th_error_stop: float | None = None) -> None:
        owner = "EventBasedLearning"
        check_seed(random_state, owner)
        check_choice(obj, "obj", ("box", "circle", "triangle"), owner=owner)
        self.obj, self.body = obj, body
        # the event learner's parameters, as given (the learner holds them checked and completed)
        self.targets = None if targets is None else tuple(targets)
        self.actuators = None if actuators is None else tuple(actuators)
        self.triples_for = tuple(triples_for)
        self.two_point = None if two_point is None else tuple(two_point)
        self.th_error, self.map_policy, self.n_neighbors = th_error, map_policy, n_neighbors
        self.event_kinds = None if event_kinds is None else tuple(event_kinds)
        self.sensing = check_choice(sensing, "sensing", tuple(SENSING), owner=owner)
        self.reacher_samples = reacher_samples
        self.reaches_per_pose = check_int(reaches_per_pose, "reaches_per_pose", low=1, high=10**6, owner=owner)
        # rebuilt at the end of a pose (the next reach starts from a teleport), about every 10 reaches
        self.canonical_every = self.reaches_per_pose * -(-10 // self.reaches_per_pose)
        self.reach_offset = check_real(reach_offset, "reach_offset", low=0.0, owner=owner)
        self.n_tests = check_int(n_tests, "n_tests", low=1, high=10**6, owner=owner)
        self.test_events = check_choice(test_events, "test_events", ("contact", "all"), owner=owner)
        self.eval_every = check_int(eval_every, "eval_every", low=0, high=10**9, owner=owner)
        seeds = spawn_seeds(check_random_state(random_state, owner=owner), 6)
        env = build_environment("bimanual_torso", "default", seeds[0], obj=obj, body=body,
                                sensor_kwargs=SENSING[self.sensing])
        robot = env.robot
        self.learner = EventLearner(robot.sensor.n_sips, targets=targets, actuators=actuators, triples_for=triples_for,
                                    two_point=two_point,
                                    th_error=th_error, event_kinds=event_kinds, map_policy=map_policy,
                                    n_neighbors=n_neighbors, random_state=seeds[1])
        self.reachers = (arm_reacher(robot, "left", reacher_samples, seeds[2] % 2**31),
                         arm_reacher(robot, "right", reacher_samples, seeds[3] % 2**31))
        agent = make_agent(env.conf, NullSensorimotorModel(env.conf), NullInterestModel(env.conf.s_dims))
        self._setup_common(env, agent, random_state, progress, checkpoint_dir, checkpoint_every,
                           th_error_stop)
        self.rng = np.random.default_rng(seeds[4])
        self._arm = 0
        self.tests = self._make_tests(seeds[5])
        self.learner.attach(robot)
        if self.eval_every:
            self.evaluate_at([])

    @property
    def robot(self) -> BimanualTorso:
        """The robot of the experiment's environment."""
        return self.env.robot

    def _play_reach(self, robot: BimanualTorso, rng: np.random.Generator, arm: int) -> tuple[np.ndarray, np.ndarray]:
        """One play reach of ``arm`` towards the object (shared by the learning run and the test set)."""
        pose = robot.object_pose()
        assert pose is not None  # the experiment's torso holds an object
        c = pose[:2]
        a = rng.uniform(-np.pi, np.pi)
        target = c + self.reach_offset * np.array([np.cos(a), np.sin(a)])
        q = robot.joint_angles().copy()
        sl = robot.world.arm_slices[arm]
        q[sl] = self.reachers[arm].inverse(target)
        return q, target

    def _new_pose(self, robot: BimanualTorso, rng: np.random.Generator) -> None:
        robot.rest()
        _random_object_pose(robot, rng)
        robot.reset_sensing()

    def _make_tests(self, seed: int) -> list[tuple]:
        """Held-out (i, j, p_j, v_j, p_i, v_i) tuples from events of a separate play session."""
        env = build_environment("bimanual_torso", "default", seed, obj=self.obj, body=self.body,
                                sensor_kwargs=SENSING[self.sensing])
        robot = env.robot
        rng = np.random.default_rng(seed)
        tests: list[tuple] = []
        events: list[Event] = []
        robot.add_listener(lambda traj: events.extend(traj.events))
        reach = 0
        targets = self.learner.targets
        touch = robot.sensor.config.haptic_on if self.test_events == "contact" else -np.inf
        while len(tests) < self.n_tests and reach < 50 * self.n_tests:
            if reach % self.reaches_per_pose == 0:
                self._new_pose(robot, rng)
            q, _ = self._play_reach(robot, rng, reach % 2)
            robot.goto(q)
            reach += 1
            for e in events:
                if e.sip in targets:
                    for j in e.context:
                        if j in self.learner.actuators and e.haptics[j] >= touch:
                            tests.append((e.sip, j, e.positions[j].copy(), e.velocities[j].copy(),
                                          e.positions[e.sip].copy(), e.velocities[e.sip].copy()))
            events.clear()
        return tests[: self.n_tests]

    def _iteration(self) -> None:
        robot, env = self.robot, self.env
        if (self.current_step - 1) % self.reaches_per_pose == 0:
            self._new_pose(robot, self.rng)
            env._sync_current()
        q, target = self._play_reach(robot, self.rng, self._arm)
        goal = env.current_sensori_position.copy()
        ee = 0 if self._arm == 0 else 1
        goal[2 * ee:2 * ee + 2] = target
        s = env.update(q, reset=False)
        self._arm = 1 - self._arm
        self.ag.emit("choice", goal)
        self.ag.emit("inference", q)
        self.ag.emit("perception", s)
        self.log.add("tuples", sum(m.size() for m in self.learner.pairs.values()))
        self.log.add("events", self.learner.n_events)

    def _evaluate(self) -> list[float]:
        return self.learner.prediction_errors(self.tests)

    def _components(self) -> dict[str, Any]:
        return {"env": self.env, "learner": self.learner}

    def _extra_state(self) -> dict[str, Any]:
        return {"arm": self._arm}

    def _load_extra_state(self, extra: dict[str, Any]) -> None:
        self._arm = int(extra["arm"])

    def set_state(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        """Restore a checkpoint's state (the learner keeps listening to the robot)."""
        self.learner.detach()
        super().set_state(arrays, meta)
        self.learner.attach(self.robot)

    @classmethod
    def from_settings(cls, settings: Any, **kwargs: Any) -> EventBasedLearning:
        """Build from explauto ``make_settings('bimanual_torso', ..., environment_config='box' | 'circle' | ...)``."""
        cfg = object_configuration(settings, "EventBasedLearning")
        return cls(cfg["obj"], cfg.get("body", "human"), **kwargs)
