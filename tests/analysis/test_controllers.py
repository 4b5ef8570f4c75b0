"""Task controllers: each reaches near targets on a small trained run, leaves the maps alone, repeats with its seed."""

import numpy as np
import pytest

from explauto_bimanual import controllers as C
from explauto_bimanual import tasks

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

#: Near targets (displacements of at most 3 x 0.05). On the 250-tuple run of ``trained_bbb`` the guided,
#: scripted and oracle controllers solved 10 of 10 such targets within 20 actions, the paper's 5 of 10.
NEAR = tasks.random_targets(3, np.random.default_rng(0), d=0.05)


def _state(bbb):
    arrays, _ = bbb.bimanual.get_state()
    deltas = {name: m.size() for name, m in bbb.delta_models.items()}
    return {k: v.copy() for k, v in arrays.items()}, deltas, bbb.robot.snapshot().world.poses.copy()


@pytest.mark.parametrize("name", ["guided", "scripted", "oracle"])
def test_each_controller_reaches_near_targets_and_changes_no_map(trained_bbb, name):
    arrays, deltas, poses = _state(trained_bbb)
    results = [tasks.peg_in_hole(trained_bbb, s, t, controller=name, max_actions=20, random_state=1) for s, t in NEAR]
    assert sum(r.success for r in results) >= 2, [r.to_dict() for r in results]
    for r in results:
        if r.success:
            assert r.position_error < 0.1 and r.angle_error < 0.1
    after_arrays, after_deltas, after_poses = _state(trained_bbb)
    assert after_deltas == deltas and np.array_equal(after_poses, poses)
    assert set(after_arrays) == set(arrays) and all(np.array_equal(after_arrays[k], arrays[k]) for k in arrays)


@pytest.mark.parametrize("name", ["guided", "oracle"])
def test_same_seed_same_episode(trained_bbb, name):
    start, target = np.array([0.15, 1.05, 0.0]), np.array([-0.05, 1.3, 0.0])
    runs = [tasks.peg_in_hole(trained_bbb, start, target, controller=name, max_actions=4, random_state=5)
            for _ in range(2)]
    assert np.array_equal(runs[0].path, runs[1].path)
    # the seed matters: its random candidates differ (the chosen moves may still coincide)
    a = C.make_controller(name, random_state=5)
    b = C.make_controller(name, random_state=6)
    a.start(trained_bbb)
    b.start(trained_bbb)
    pose = trained_bbb.robot.object_pose()
    goal = np.array([0.1, 0.0])
    assert not np.array_equal(a.candidates(trained_bbb, pose, goal), b.candidates(trained_bbb, pose, goal))


def test_the_paper_controller_is_the_default(trained_bbb):
    start, target = np.array([0.1, 1.0, 0.0]), np.array([0.0, 1.2, 0.0])
    default = tasks.peg_in_hole(trained_bbb, start, target, max_actions=3)
    paper = tasks.peg_in_hole(trained_bbb, start, target, max_actions=3, controller=C.PaperController())
    assert np.array_equal(default.path, paper.path)


@pytest.mark.parametrize("name", ["guided", "oracle"])
def test_record_keeps_every_command_of_the_episode(trained_bbb, name):
    """Every command the episode executed, the reflex's included; not the oracle's simulated look-ahead."""
    start, target = np.array([0.1, 1.0, 0.0]), np.array([0.0, 1.2, 0.0])
    res = tasks.peg_in_hole(trained_bbb, start, target, controller=name, max_actions=3, record=True, random_state=0)
    plain = tasks.peg_in_hole(trained_bbb, start, target, controller=name, max_actions=3, random_state=0)
    assert np.array_equal(res.path, plain.path)  # recording does not change the episode
    steps = res.trajectory.steps
    assert np.all(np.diff(steps) == 1), "the recorded steps have gaps"  # the reflex's commands included
    assert np.allclose(res.trajectory.positions[-1, 6], res.path[-1, :2])  # s6, the object's centre


def test_forward_model_returns_a_stored_outcome_at_its_own_input(trained_bbb):
    model = C.BimanualForwardModel(trained_bbb.bimanual, n_neighbors=1)
    t = trained_bbb.bimanual.tuples()
    for i in (0, 17, trained_bbb.bimanual.size() - 1):
        motion, alpha, unc = model.predict(np.ravel(t["actuator_vel"][i]), t["target_pos"][i])
        assert np.allclose(motion[0], t["target_vel"][i])
        assert alpha[0] == pytest.approx(float(np.ravel(t["alpha"][i])[0]))
        assert unc[0] == pytest.approx(0.0, abs=1e-12)
    five = C.BimanualForwardModel(trained_bbb.bimanual, n_neighbors=5)
    motion, _, _ = five.predict(np.zeros((3, 4)), [0.0, 1.2])
    assert motion.shape == (3, 2) and np.all(np.isfinite(motion))


def test_hand_gains_are_the_least_squares_ratio_with_its_prior():
    ctrl = C.GuidedController(gain_prior=0.05)
    assert np.array_equal(ctrl.hand_gains, np.ones(4))  # before any action: a command is the move
    ctrl.record_hand_move([0.1, 0.2, 0.0, -0.1], [0.05, 0.1, 0.01, -0.05])
    ctrl.record_hand_move([0.2, 0.0, 0.1, 0.1], [0.04, 0.0, 0.05, 0.02])
    c = np.array([[0.1, 0.2, 0.0, -0.1], [0.2, 0.0, 0.1, 0.1]])
    m = np.array([[0.05, 0.1, 0.01, -0.05], [0.04, 0.0, 0.05, 0.02]])
    assert np.allclose(ctrl.hand_gains, ((c * m).sum(0) + 0.05) / ((c * c).sum(0) + 0.05))
    with pytest.raises(ValueError, match="'made'"):
        ctrl.record_hand_move([0.1, 0.2, 0.0, -0.1], [0.05, np.nan, 0.0, 0.0])
    assert len(ctrl.hand_moves) == 2  # the refused move left the estimate as it was


def test_the_guided_controller_predicts_from_the_moves_it_expects(trained_bbb, monkeypatch):
    start, target = np.array([0.1, 1.0, 0.0]), np.array([0.0, 1.3, 0.0])
    arrays, deltas, poses = _state(trained_bbb)
    executed = []  # (command, hands before, hands after) of each hand move, around the real move_hands

    def watched(bbb, ds_left, ds_right, **kwargs):
        before = C._hand_positions(bbb.robot)
        real(bbb, ds_left, ds_right, **kwargs)
        executed.append((np.concatenate([ds_left, ds_right]), before, C._hand_positions(bbb.robot)))

    real = C.move_hands
    monkeypatch.setattr(C, "move_hands", watched)
    ctrl = C.GuidedController(random_state=0)
    res = tasks.peg_in_hole(trained_bbb, start, target, controller=ctrl, max_actions=3)
    monkeypatch.undo()
    assert res.actions >= 1 and len(ctrl.hand_moves) == res.actions == len(executed)
    moves = np.array(ctrl.hand_moves)
    # each record: the executed command and the hands' displacement over its move only (not the regrasp's)
    for row, (command, before, after) in zip(moves, executed):
        assert np.array_equal(row[:4], command) and np.allclose(row[4:], after - before)
    assert np.all(np.abs(moves[:, 4:]).sum(1) > 0)  # the hands moved
    gains = ctrl.hand_gains
    assert not np.allclose(gains, 1.0)
    cand, pose = np.array([[0.05, 0.02, -0.03, 0.04], [0.0, 0.1, 0.0, 0.1]]), np.array([0.0, 1.1, 0.0])
    expected = ctrl._model.predict(cand * gains, pose[:2])
    assert all(np.array_equal(a, b) for a, b in zip(ctrl.predict(cand, pose), expected))
    ctrl.start(trained_bbb)
    assert ctrl.hand_moves == [] and np.array_equal(ctrl.hand_gains, np.ones(4))  # each episode starts afresh
    after_arrays, after_deltas, after_poses = _state(trained_bbb)
    assert after_deltas == deltas and np.array_equal(after_poses, poses)
    assert all(np.array_equal(after_arrays[k], arrays[k]) for k in arrays)
    # without the model the command is the map's input, whatever was recorded
    off = C.GuidedController(execution_model=False, random_state=0)
    off.start(trained_bbb)
    off.record_hand_move([0.1, 0.1, 0.1, 0.1], [0.0, 0.0, 0.0, 0.0])
    direct = off._model.predict(cand, pose[:2])
    assert all(np.array_equal(a, b) for a, b in zip(off.predict(cand, pose), direct))
    assert off.get_params()["execution_model"] is False


def test_an_empty_map_is_refused(trained_bbb):
    from explauto_bimanual.sensorimotor_models import BimanualMap

    with pytest.raises(ValueError, match="empty"):
        C.BimanualForwardModel(BimanualMap())


def test_bad_parameters_are_named(trained_bbb):
    start, target = np.array([0.1, 1.0, 0.0]), np.array([0.0, 1.2, 0.0])
    with pytest.raises(ValueError, match="controller given by name"):
        tasks.peg_in_hole(trained_bbb, start, target, controller=C.GuidedController(), random_state=1)
    with pytest.raises(TypeError, match="'random_state'"):
        tasks.peg_in_hole(trained_bbb, start, target, controller="paper", random_state="seven")
    with pytest.raises(ValueError, match="'ds_left'"):
        C.move_hands(trained_bbb, [0.1, 0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="'gain'"):
        C.move_hands(trained_bbb, [0.1, 0.0], [0.0, 0.0], gain=-1.0)
    steps = trained_bbb.robot.world.steps
    with pytest.raises(ValueError, match="'frames'"):  # beyond one track command's 10**7 steps
        C.move_hands(trained_bbb, [0.1, 0.0], [0.0, 0.0], frames=10**7)
    assert trained_bbb.robot.world.steps == steps
    with pytest.raises(ValueError, match="'hands'"):
        C.BimanualForwardModel(trained_bbb.bimanual).predict(np.zeros((2, 3)), [0.0, 1.2])
    with pytest.raises(ValueError, match="'along' and 'n_random'"):
        C.GuidedController(along=(), n_random=0)
    with pytest.raises(ValueError, match="'controller'"):
        C.make_controller("greedy")
    with pytest.raises(ValueError, match="'n_neighbors'"):
        C.GuidedController(n_neighbors=0)
    with pytest.raises(ValueError, match="'execution'"):
        C.GuidedController(execution="torque")
    with pytest.raises(ValueError, match="'regrasp'"):
        C.GuidedController(regrasp="never")
    with pytest.raises(ValueError, match="'step'"):
        C.ScriptedController(step=0.0)
    with pytest.raises(ValueError, match="'execution'"):
        C.ScriptedController(execution="torque")
    with pytest.raises(ValueError, match="'n_candidates'"):
        C.OracleController(n_candidates=0)
    with pytest.raises(ValueError, match="parameters"):
        C.make_controller(C.PaperController(), step=0.2)
    with pytest.raises(TypeError, match="'random_state'"):
        C.GuidedController(random_state="seven")
    with pytest.raises(TypeError, match="'execution_model'"):
        C.GuidedController(execution_model="yes")
    with pytest.raises(ValueError, match="'gain_prior'"):
        C.GuidedController(gain_prior=0.0)


def test_delta_execution_runs_through_the_delta_maps(trained_bbb):
    start, target = np.array([0.1, 1.0, 0.0]), np.array([0.0, 1.2, 0.0])
    ctrl = C.GuidedController(execution="delta", random_state=0)
    res = tasks.peg_in_hole(trained_bbb, start, target, controller=ctrl, max_actions=3)
    pos = tasks.peg_in_hole(trained_bbb, start, target, controller="guided", max_actions=3, random_state=0)
    assert res.actions >= 1 and not np.array_equal(res.path, pos.path)


def _grasped(bbb, start=(0.1, 1.15, 0.0)):
    tasks._setup(bbb.robot, bbb.reflex, np.array(start))
    return bbb.robot.snapshot()


def test_closed_loop_hands_without_correction_are_position_control(trained_bbb):
    """With ``correction=0`` every period aims at the goals themselves: the same world as one held track."""
    saved = _grasped(trained_bbb)
    ends = {}
    for execution, kw in (("position", {}), ("closed_loop", {"correction": 0.0})):
        trained_bbb.robot.restore(saved)
        C.move_hands(trained_bbb, [0.08, 0.05], [0.08, 0.05], execution=execution, **kw)
        ends[execution] = trained_bbb.robot.snapshot()
    trained_bbb.robot.restore(saved)
    assert ends["position"].equals(ends["closed_loop"]) and not ends["position"].equals(saved)


def test_closed_loop_hands_make_more_of_their_move_against_the_object(trained_bbb):
    """Pressing on the box, a position-controlled hand falls short of its goal; aimed past it by its remaining
    error each period it gets closer (over 6 moves from a grasp: mean errors 0.069 and 0.134 when written)."""
    saved = _grasped(trained_bbb)
    rng = np.random.default_rng(3)
    errors = {"position": [], "closed_loop": []}
    for ds in rng.uniform(-0.1, 0.1, (6, 2)):
        for execution in errors:
            trained_bbb.robot.restore(saved)
            before = C._hand_positions(trained_bbb.robot)
            C.move_hands(trained_bbb, ds, ds, execution=execution)
            made = C._hand_positions(trained_bbb.robot) - before
            errors[execution].append(np.linalg.norm(made - np.tile(ds, 2)))
    trained_bbb.robot.restore(saved)
    assert np.mean(errors["closed_loop"]) < 0.8 * np.mean(errors["position"]), errors


def test_closed_loop_bad_parameters_are_named(trained_bbb):
    steps = trained_bbb.robot.world.steps
    for name in ("correction", "max_correction"):
        with pytest.raises(ValueError, match="'%s'" % name):
            C.move_hands(trained_bbb, [0.1, 0.0], [0.0, 0.0], execution="closed_loop", **{name: -0.1})
    assert trained_bbb.robot.world.steps == steps


def test_the_scripted_controller_with_closed_loop_hands_reaches_near_targets(trained_bbb):
    ctrl = C.ScriptedController(execution="closed_loop")
    assert ctrl.get_params()["execution"] == "closed_loop"
    results = [tasks.peg_in_hole(trained_bbb, s, t, controller=ctrl, max_actions=20) for s, t in NEAR]
    assert sum(r.success for r in results) >= 2, [r.to_dict() for r in results]
