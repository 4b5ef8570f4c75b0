"""Tasks: peg-in-hole with the learned bimanual map above a stated floor; the single-arm baseline; bad input."""

import numpy as np
import pytest

from explauto_bimanual import tasks
from explauto_bimanual.experiments import EventBasedLearning

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

#: Peg-in-hole success floor on near targets (box, seed 0, 20 targets with displacements of at most
#: 3 x 0.05: 8/20 measured). At the authors' d = 0.2 the greedy controller solves 0-3 of 10 at this scale.
FLOOR = 0.2


@pytest.fixture(scope="module")
def trained(trained_bbb):
    ebl = EventBasedLearning("box", random_state=0, eval_every=0, n_tests=10, reacher_samples=4000, progress=False,
                             n_neighbors=3)
    ebl.run(150)
    maps = {j: ebl.learner.pairs[(6, j)] for j in (0, 3)}
    return trained_bbb, maps


def test_random_targets_follow_the_authors_layout():
    pairs = tasks.random_targets(20, np.random.default_rng(1), d=0.2, centre=(0.0, 1.2))
    for start, target in pairs:
        r = target[:2] - np.array([0.0, 1.2])
        assert np.all(np.abs(r) <= 0.2)
        assert np.allclose(start[:2], np.array([0.0, 1.2]) - 2 * r)
    with pytest.raises(ValueError, match="'n'"):
        tasks.random_targets(0, np.random.default_rng(0))


def test_peg_in_hole_success_above_floor(trained):
    bbb, _ = trained
    pairs = tasks.random_targets(20, np.random.default_rng(0), d=0.05)
    before = bbb.robot.snapshot()
    size = bbb.bimanual.size()
    summary = tasks.evaluate_task(lambda s, t: tasks.peg_in_hole(bbb, s, t, max_actions=40), pairs)
    assert summary["n"] == 20
    assert summary["success_rate"] >= FLOOR, summary["success_rate"]
    # the task uses the learned maps without changing them or the robot
    assert bbb.bimanual.size() == size
    assert np.array_equal(bbb.robot.snapshot().world.poses, before.world.poses)
    for r in summary["results"]:
        if r["success"]:
            assert r["position_error"] < 0.1 and r["angle_error"] < 0.1
        else:
            assert r["actions"] == 40


def test_episode_record_and_path(trained):
    bbb, _ = trained
    start, target = np.array([0.1, 1.0, 0.0]), np.array([0.0, 1.2, 0.0])
    res = tasks.peg_in_hole(bbb, start, target, max_actions=5, record=True)
    assert res.path.shape == (res.actions + 1, 3)
    assert res.trajectory is not None and len(res.trajectory.steps) > 0
    again = tasks.peg_in_hole(bbb, start, target, max_actions=5)
    assert np.array_equal(again.path, res.path)  # deterministic: exploit mode, world restored
    d = res.to_dict()
    assert set(d) == {"success", "actions", "position_error", "angle_error", "start", "target"}


def _elsewhere(bbb):
    """Leave the robot's world as a user's earlier calls could: a grasp of the object elsewhere, then the arms
    driven to another posture."""
    robot = bbb.robot
    robot.rest()
    robot.set_object_pose(np.array([0.3, 1.5, 0.0]))
    bbb.reflex.run(max_frames=50)
    robot.goto(robot.joint_angles() + 0.3)


def test_an_episode_does_not_depend_on_what_the_robot_did_before(trained):
    """The same start, target and seed give the same episode to the last digit whatever the world went through
    before. A teleport keeps the space the bodies were in, whose broad phase and contact caches remember where
    they were: without the rebuild after the start's teleports (``tasks._place``) this guided episode, run
    first, ended 0.08 from the target after 8 actions, and after the grasp and the go-to 0.16 after 10."""
    bbb, _ = trained
    start, target = np.array([-0.244, 0.954, 0.0]), np.array([0.122, 1.323, 0.0])
    saved = bbb.robot.snapshot()
    try:
        first = tasks.peg_in_hole(bbb, start, target, controller="guided", max_actions=10, random_state=4)
        _elsewhere(bbb)
        again = tasks.peg_in_hole(bbb, start, target, controller="guided", max_actions=10, random_state=4)
        assert again.path.shape == first.path.shape and np.array_equal(again.path, first.path)
    finally:
        bbb.robot.restore(saved)


def test_single_arm_baseline_and_pull(trained):
    bbb, maps = trained
    moved = []
    for start in [(0.0, 1.1, 0.0), (0.1, 1.2, 0.0), (-0.1, 1.0, 0.0)]:
        res = tasks.single_arm_push(bbb, maps, start, (0.2, 1.3, 0.0), max_actions=4)
        assert res.actions <= 4 and res.path.shape[1] == 3
        moved.append(np.linalg.norm(res.path[-1, :2] - res.path[0, :2]))
    # the pushes reach the object (a greedy pick from a small map can be a rare outcome that does not repeat and misses)
    assert max(moved) > 0.01, moved
    pull = tasks.pull_toward_body(bbb, max_actions=6)
    assert pull.target[1] == pytest.approx(1.1)
    with pytest.raises(ValueError, match="maps"):
        tasks.pull_toward_body(bbb, method="single_arm")


def test_pull_toward_body_records_without_changing_the_episode(trained):
    """Fig. 8's pull is recorded in the study: recording must not change its outcome (the study's metrics)."""
    bbb, maps = trained
    plain = tasks.pull_toward_body(bbb, max_actions=4)
    recorded = tasks.pull_toward_body(bbb, max_actions=4, record=True)
    assert plain.trajectory is None and recorded.trajectory is not None
    assert len(recorded.trajectory.steps) == len(recorded.trajectory.body_poses) > 0
    np.testing.assert_array_equal(recorded.path, plain.path)
    assert recorded.to_dict() == plain.to_dict()
    with pytest.raises(ValueError, match="record"):
        tasks.pull_toward_body(bbb, method="single_arm", maps=maps, record=True)


def test_bad_input(trained):
    bbb, maps = trained
    with pytest.raises(ValueError, match="method"):
        tasks.pull_toward_body(bbb, method="kick")
    with pytest.raises(ValueError, match="target"):
        tasks.peg_in_hole(bbb, (0, 1, 0), (0, 1), max_actions=3)
    with pytest.raises(ValueError, match="max_actions"):
        tasks.peg_in_hole(bbb, (0, 1, 0), (0, 1.1, 0), max_actions=0)
    with pytest.raises(ValueError, match="start"):
        tasks.single_arm_push(bbb, maps, (np.nan, 1, 0), (0, 1.1, 0))
    with pytest.raises(ValueError, match="max_actions"):
        tasks.single_arm_push(bbb, maps, (0, 1, 0), (0, 1.1, 0), max_actions=-3)
    # an untrained bimanual map: a clear error, and the models' modes are left as they were
    from explauto_bimanual.sensorimotor_models import BimanualMap

    trained_map, modes = bbb.bimanual, [m.mode for m in bbb.delta_models.values()]
    bbb.bimanual = BimanualMap(random_state=0)
    try:
        with pytest.raises(ValueError, match="bimanual map is empty"):
            tasks.peg_in_hole(bbb, (0, 1, 0), (0, 1.1, 0))
        assert [m.mode for m in bbb.delta_models.values()] == modes
    finally:
        bbb.bimanual = trained_map
