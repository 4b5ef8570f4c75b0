"""Snapshots, restores and teleports without a physics step never move a body.

Every checkpoint, ``get_state``, probe and evaluation snapshots the world, so a
pose that shifted there (as the triangle's did, by its centre-of-gravity
offset) would change the data of every run that checkpoints or probes.
"""

import copy
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from explauto_bimanual.environments import BimanualTorso, MobilePusher
from explauto_bimanual.environments.specs import OBJECTS, make_object

# One operation of a sequence: (name, x, y, angle) -- the numbers are used by 'teleport' only.
OPS = st.tuples(st.sampled_from(["snapshot", "restore", "teleport", "robot_snapshot", "robot_restore", "copy",
                                 "pickle"]),
                st.floats(-1.5, 1.5), st.floats(0.8, 2.2), st.floats(-np.pi, np.pi))


def _moved(robot, seed):
    """A robot after a few random commands: nonzero velocities, contacts, an object off its start."""
    rng = np.random.default_rng(seed)
    n = 2 if isinstance(robot, MobilePusher) else robot.n_joints
    for _ in range(3):
        robot.delta(rng.uniform(-1, 1, n))
    return robot


def _play(robot, ops):
    """Apply ``ops``; after each, every body pose must be the expected one, bit for bit."""
    expected = robot.world.body_poses()
    world_states, robot_states = [robot.world.snapshot()], [robot.snapshot()]
    expected_velocities = robot.world.body_velocities()
    steps = robot.world.steps
    for name, x, y, a in ops:
        if name == "snapshot":
            world_states.append(robot.world.snapshot())
        elif name == "restore":
            robot.world.restore(world_states[-1])
        elif name == "robot_snapshot":
            robot_states.append(robot.snapshot())
        elif name == "robot_restore":
            robot.restore(robot_states[-1])
        elif name == "copy":
            robot = copy.deepcopy(robot)
        elif name == "pickle":
            robot = pickle.loads(pickle.dumps(robot))
        elif name == "teleport" and robot.world.has_object:
            robot.set_object_pose([x, y, a])
            expected[robot.world.object_index] = (x, y, a)
            expected_velocities[robot.world.object_index] = 0.0
            # later restores go back to states taken before the teleport: take fresh ones
            world_states.append(robot.world.snapshot())
            robot_states.append(robot.snapshot())
        assert np.array_equal(robot.world.body_poses(), expected), name
        assert np.array_equal(robot.world.body_velocities(), expected_velocities), name
        assert robot.world.steps == steps
    return robot


@pytest.mark.parametrize("obj", OBJECTS)
def test_the_papers_example_stays_put(obj):
    """``set_object_pose([0, 1.3, -2.0])`` then 8 snapshots: the pose is exactly the one given."""
    robot = BimanualTorso(obj=obj)
    robot.set_object_pose([0.0, 1.3, -2.0])
    assert np.array_equal(robot.object_pose(), [0.0, 1.3, -2.0])
    for _ in range(8):
        robot.snapshot()
    assert np.array_equal(robot.object_pose(), [0.0, 1.3, -2.0])


@pytest.mark.parametrize("obj", OBJECTS)
def test_objects_turn_about_their_origin(obj):
    """Every object's centre of gravity is its body origin (the pose's (x, y))."""
    robot = BimanualTorso(obj=obj)
    assert tuple(robot.world._object_body.center_of_gravity) == (0.0, 0.0)


def test_triangle_geometry_is_centred_on_its_centroid():
    spec = make_object("triangle")
    v = np.array(spec.vertices())
    assert np.allclose(v.mean(axis=0), 0.0)
    assert np.ptp(v[:, 0]) == pytest.approx(0.9) and np.ptp(v[:, 1]) == pytest.approx(0.9)
    assert spec.marker == tuple(v[0])  # s7 is the bottom-left corner


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(obj=st.sampled_from(OBJECTS + ("none",)), seed=st.integers(0, 2**16), ops=st.lists(OPS, max_size=12))
def test_no_sequence_of_snapshots_restores_and_teleports_moves_a_torso_body(obj, seed, ops):
    _play(_moved(BimanualTorso(obj=obj), seed), ops)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(obj=st.sampled_from(OBJECTS), seed=st.integers(0, 2**16), ops=st.lists(OPS, max_size=12))
def test_no_sequence_of_snapshots_restores_and_teleports_moves_a_pusher_body(obj, seed, ops):
    _play(_moved(MobilePusher(obj=obj), seed), ops)


def test_a_rebuild_interrupted_half_way_leaves_a_world_that_restore_rebuilds(monkeypatch):
    """Ctrl-C may land inside a rebuild; the ``finally: restore(saved)`` of a probe must still work."""
    from explauto_bimanual.environments import world as physics

    robot = BimanualTorso(obj="triangle")
    robot.delta(np.full(6, 0.5))
    saved = robot.snapshot()
    calls = []
    original = physics.set_pose

    def interrupted(body, pose):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        original(body, pose)

    monkeypatch.setattr(physics, "set_pose", interrupted)
    with pytest.raises(KeyboardInterrupt):
        robot.restore(saved)
    monkeypatch.setattr(physics, "set_pose", original)
    robot.restore(saved)
    assert robot.world.snapshot().equals(saved.world)
    robot.delta(np.full(6, -0.5))
    assert np.all(np.isfinite(robot.world.body_poses()))
