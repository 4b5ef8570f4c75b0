"""Random-command fuzzing: the short run of the suite, and the checker's own ability to see failures."""

import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso, MobilePusher
from explauto_bimanual.environments import fuzz as fuzz_module
from explauto_bimanual.environments.fuzz import FuzzReport, fuzz_robot


@pytest.mark.parametrize("obj", ["box", "circle", "triangle", None])
def test_torso_survives_random_commands(obj):
    report = fuzz_robot(BimanualTorso(obj=obj), 120, random_state=7)
    assert report.ok, report.failures[:5]
    assert report.commands == 120 and report.snapshots > 5


@pytest.mark.parametrize("obj", ["box", "triangle"])
def test_pusher_survives_random_commands(obj):
    report = fuzz_robot(MobilePusher(obj=obj), 80, random_state=8)
    assert report.ok, report.failures[:5]


def test_same_seed_same_fuzz():
    a = fuzz_robot(BimanualTorso(obj="box"), 30, random_state=3)
    b = fuzz_robot(BimanualTorso(obj="box"), 30, random_state=3)
    assert a.as_dict() == b.as_dict()


def test_the_checker_sees_escapes_limits_and_non_finite_values():
    robot = BimanualTorso(obj="box")
    state = robot.snapshot()
    obj = robot.world.object_index
    state.world.poses[obj, :2] = (10.0, 10.0)  # outside the walls
    robot.restore(state)
    report = FuzzReport()
    fuzz_module._check(robot, report, "test", 0.05)
    assert report.escapes == 1 and not report.ok
    q = robot.rest_angles()
    q[0] = robot.joint_maxs[0] + 0.2
    state = robot.snapshot()
    robot.world.set_joint_angles(robot.rest_angles())  # angles are clipped: bend the link by hand instead
    poses = robot.world.body_poses()
    state.world.poses[:, :] = poses
    state.world.poses[0, 2] = q[0]
    robot.restore(state)
    report = FuzzReport()
    fuzz_module._check(robot, report, "test", 0.05)
    assert report.limit_violations == 1 and report.max_limit_excess > 0.1
    bad = robot.snapshot()
    bad.world.velocities[obj, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        robot.restore(bad)
    robot.world._object_body.velocity = (np.nan, 0.0)  # what a diverging solver would leave
    robot.world._io.refresh()
    report = FuzzReport()
    fuzz_module._check(robot, report, "test", 0.05)
    assert report.non_finite == 1


def test_bad_fuzz_arguments():
    with pytest.raises(TypeError, match="'robot' parameter"):
        fuzz_robot("torso", 10)
    with pytest.raises(ValueError, match="'n_commands' parameter"):
        fuzz_robot(BimanualTorso(), -1)
