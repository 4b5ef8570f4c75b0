"""Behavior-Based Babbling: the authors' in-episode evaluation (Fig. 7d) and ``sliding_mean``."""

import inspect

import numpy as np
import pytest

import explauto_bimanual.experiments.behavior_based as bb
from explauto_bimanual._validation import rng_state
from explauto_bimanual.experiments import BehaviorBasedBabbling, BimanualExperiment, sliding_mean
from explauto_bimanual.experiments.behavior_based import (
    AUTHORS_EVAL_HAPTIC,
    AUTHORS_EVAL_MIN_DISPLACEMENT,
    authors_eval_entry,
)

from ._state import assert_same_models, model_arrays
from .test_checkpoints import assert_same_run, run_and_kill

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

#: A small run: delta maps from a short pretraining, episodes of 5 actions (so several resets), no evaluation of ours.
FAST = dict(obj="box", random_state=0, eval_every=0, pretrain_iterations=80, reacher_samples=2000,
            trials_per_episode=5)
N_ITER, EVERY = 24, 1


def generator_states(xp):
    """The generators the training draws from (the experiment's, the bimanual map's, the delta maps')."""
    states = {"rng": rng_state(xp.rng), "bimanual": rng_state(xp.bimanual.model.rng)}
    states.update({k: rng_state(m.rng) for k, m in xp.delta_models.items()})
    return states


def spied_run(**extra):
    """A run with the authors' evaluation every action, recording what each evaluation action saw and did."""
    xp = BehaviorBasedBabbling(progress=False, **FAST, authors_eval_every=EVERY, **extra)
    record = {"filter": [], "actions": [], "inverse": [], "resets": []}
    in_eval = [False]
    entry, evaluation, inverse = bb.authors_eval_entry, xp._authors_evaluation, xp.bimanual.inverse
    set_pose = xp.robot.set_object_pose

    def entry_spy(*args):
        out = entry(*args)
        record["filter"].append((args, out))
        return out

    def evaluation_spy():
        before = (xp.bimanual.size(), xp.im.get_state(), xp.bimanual.get_state()[0], xp.current_step)
        in_eval[0] = True
        try:
            evaluation()
        finally:
            in_eval[0] = False
        after = (xp.bimanual.size(), xp.im.get_state(), xp.bimanual.get_state()[0])
        modes = {k: m.mode for k, m in xp._exploit_models().items()}
        record["actions"].append((before, after, modes))

    def inverse_spy(*args, **kwargs):
        record["inverse"].append((in_eval[0], {k: m.mode for k, m in xp._exploit_models().items()}))
        return inverse(*args, **kwargs)

    def set_pose_spy(pose):
        record["resets"].append(np.array(pose, dtype=float))
        return set_pose(pose)

    xp._authors_evaluation = evaluation_spy
    xp.bimanual.inverse = inverse_spy
    xp.robot.set_object_pose = set_pose_spy
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(bb, "authors_eval_entry", entry_spy)
        xp.run(N_ITER)
    return xp, record


@pytest.fixture(scope="module")
def spied():
    return spied_run()


def test_one_evaluation_action_after_every_k_training_actions(spied):
    xp, record = spied
    assert [before[3] for before, _, _ in record["actions"]] == list(range(EVERY, N_ITER + 1, EVERY))
    assert len(record["filter"]) == N_ITER // EVERY
    assert xp.current_step == N_ITER and xp.log.counts["choice"] == N_ITER  # not iterations
    assert xp._trial == N_ITER  # nor trials of the episodes


def test_entries_are_logged_only_when_the_filter_passes(spied):
    xp, record = spied
    kept = [(args, out) for args, out in record["filter"] if out is not None]
    assert 0 < len(kept) < len(record["filter"])  # both outcomes happen in this run
    goals = xp.authors_evaluation_goals()
    drawn = set()
    for (goal, d_obj, d_l, d_r, h_l, h_r), out in record["filter"]:
        drawn.add(int(np.flatnonzero((goals == goal).all(axis=1))[0]))  # one of the 16 goals
        passes = (h_l > AUTHORS_EVAL_HAPTIC and h_r > AUTHORS_EVAL_HAPTIC
                  and min(np.linalg.norm(d) for d in (d_obj, d_l, d_r)) >= AUTHORS_EVAL_MIN_DISPLACEMENT)
        assert (out is not None) == passes
    assert len(drawn) > 5  # drawn at random, not one fixed goal
    logged = xp.log.logs["authors_eval"]
    assert len(logged) == len(kept) == xp.log.counts["authors_eval"]
    for message, (_, out) in zip(logged, kept):
        np.testing.assert_array_equal(message, out)
    steps = [before[3] for before, _, _ in record["actions"]]
    accepted = [s for s, (_, out) in zip(steps, record["filter"]) if out is not None]
    assert list(xp.log.logs["authors_eval_at"]) == accepted


def test_evaluation_actions_use_exploit_mode_and_restore_it(spied):
    xp, record = spied
    during = [modes for in_eval, modes in record["inverse"] if in_eval]
    outside = [modes for in_eval, modes in record["inverse"] if not in_eval]
    assert during and outside
    assert all(set(m.values()) == {"exploit"} for m in during)
    assert all(m["bimanual"] == "explore" for m in outside)  # the training's queries explore
    assert all(set(modes.values()) == {"explore"} for _, _, modes in record["actions"])  # restored after each
    assert all(m.mode == "explore" for m in xp._exploit_models().values())


def test_evaluation_actions_update_neither_the_map_nor_the_interest_model(spied):
    _, record = spied
    for (size0, im0, map0, _), (size1, im1, map1), _ in record["actions"]:
        assert size1 == size0
        for key in map0:
            np.testing.assert_array_equal(map0[key], map1[key], err_msg=key)
        (a0, m0), (a1, m1) = im0, im1
        assert a0.keys() == a1.keys() and m0 == m1
        for key in a0:
            np.testing.assert_array_equal(a0[key], a1[key], err_msg=key)


def test_the_filter_decides_only_what_is_logged(spied):
    """Forced to accept (or reject) every action, the run is the same; every (no) action is logged."""
    xp, _ = spied
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(bb, "AUTHORS_EVAL_HAPTIC", -1.0)
        mp.setattr(bb, "AUTHORS_EVAL_MIN_DISPLACEMENT", 0.0)
        accept = BehaviorBasedBabbling(progress=False, **FAST, authors_eval_every=EVERY)
        accept.run(N_ITER)
        mp.setattr(bb, "AUTHORS_EVAL_HAPTIC", 2.0)
        reject = BehaviorBasedBabbling(progress=False, **FAST, authors_eval_every=EVERY)
        reject.run(N_ITER)
    assert len(accept.log.logs["authors_eval"]) == N_ITER // EVERY
    assert "authors_eval" not in reject.log.logs and "authors_eval_at" not in reject.log.logs
    assert_same_models(accept, xp)
    assert_same_models(reject, xp)
    angles = np.array(accept.log.logs["authors_eval"])[:, 0]
    assert np.all((angles >= 0) & (angles <= np.pi))


def test_same_seed_same_log(spied):
    xp, _ = spied
    again = BehaviorBasedBabbling(progress=False, **FAST, authors_eval_every=EVERY)
    again.run(N_ITER)
    assert_same_models(again, xp)
    assert again.log.logs.keys() == xp.log.logs.keys()
    for topic in xp.log.logs:
        np.testing.assert_array_equal(again.log.logs[topic], xp.log.logs[topic], err_msg=topic)


def test_the_training_generators_draw_the_same_numbers_with_the_evaluation_on_or_off(spied):
    """The goals come from the evaluation's own generator (the world still differs: the object moved)."""
    xp, record = spied
    off = BehaviorBasedBabbling(progress=False, **FAST)
    resets = []
    set_pose = off.robot.set_object_pose
    off.robot.set_object_pose = lambda pose: (resets.append(np.array(pose, dtype=float)), set_pose(pose))[1]
    off.run(N_ITER)
    assert generator_states(off) == generator_states(xp)
    assert len(resets) == len(record["resets"]) == N_ITER // FAST["trials_per_episode"] + 1
    np.testing.assert_array_equal(np.array(resets), np.array(record["resets"]))
    assert not np.array_equal(model_arrays(off)["robot/world.poses"], model_arrays(xp)["robot/world.poses"])


def test_off_by_default_and_changes_nothing():
    default = inspect.signature(BehaviorBasedBabbling.__init__).parameters["authors_eval_every"].default
    assert default == 0
    plain = BehaviorBasedBabbling(progress=False, **FAST)
    plain.run(12)
    explicit = BehaviorBasedBabbling(progress=False, **FAST, authors_eval_every=0)
    explicit.run(12)
    assert plain.authors_eval_every == 0
    assert_same_models(plain, explicit)
    assert plain.log.logs.keys() == explicit.log.logs.keys()
    assert not any(k.startswith("authors_eval") for k in plain.log.logs)
    for topic in plain.log.logs:
        np.testing.assert_array_equal(plain.log.logs[topic], explicit.log.logs[topic], err_msg=topic)


def test_resumed_run_gives_the_same_log(tmp_path):
    kwargs = dict(FAST, trials_per_episode=11, eval_every=10, checkpoint_every=10, authors_eval_every=EVERY)
    plain = BehaviorBasedBabbling(progress=False, **{k: v for k, v in kwargs.items() if k != "checkpoint_every"})
    plain.run(40)
    run_and_kill("BehaviorBasedBabbling", kwargs, tmp_path / "killed", 25)
    resumed = BimanualExperiment.resume(tmp_path / "killed")
    assert resumed.current_step == 22
    at = list(plain.log.logs["authors_eval_at"])
    assert min(at) <= 22 < max(at)  # entries before and after the checkpoint
    resumed.run(40)
    assert_same_run(plain, resumed)


def test_a_checkpoint_without_the_evaluation_generator_still_loads():
    """A checkpoint written before the authors' evaluation existed has no 'authors_rng' (the option is then off)."""
    xp = BehaviorBasedBabbling(progress=False, **FAST)
    before = rng_state(xp._authors_rng)
    xp._load_extra_state({"trial": 3})
    assert xp._trial == 3 and rng_state(xp._authors_rng) == before
    with pytest.raises(ValueError, match="authors_rng"):
        xp._load_extra_state({"trial": 3, "authors_rng": {"bit_generator": "MT19937"}})


@pytest.mark.parametrize("value, error", [(-1, ValueError), (1.5, TypeError), (True, TypeError), ("2", TypeError),
                                          (None, TypeError)])
def test_bad_authors_eval_every(value, error):
    with pytest.raises(error, match=r"'authors_eval_every' parameter of BehaviorBasedBabbling must be an int in "
                                    r"\[0, 1000000000\]"):
        BehaviorBasedBabbling(authors_eval_every=value)


@pytest.mark.parametrize("value", [0.0, -0.2, float("nan")])
def test_bad_authors_eval_magnitude(value):
    with pytest.raises(ValueError, match="'authors_eval_magnitude' parameter"):
        BehaviorBasedBabbling(authors_eval_magnitude=value)


def test_authors_goals():
    xp = BehaviorBasedBabbling(progress=False, **FAST, authors_eval_magnitude=0.15)
    goals = xp.authors_evaluation_goals()
    assert goals.shape == (16, 2)
    np.testing.assert_allclose(np.linalg.norm(goals, axis=1), 0.15)
    np.testing.assert_allclose(np.arctan2(goals[:, 1], goals[:, 0]) % (2 * np.pi), np.arange(16) * np.pi / 8,
                               atol=1e-12)


# ---------------------------------------------------------------------------------------------- the filter
GOAL = np.array([0.2, 0.0])
MOVE = np.array([0.05, 0.02])


def test_entry_angle_and_distance():
    out = authors_eval_entry(GOAL, [0.0, 0.1], MOVE, MOVE, 0.5, 0.5)
    np.testing.assert_allclose(out, [np.pi / 2, np.hypot(0.2, 0.1)])
    np.testing.assert_allclose(authors_eval_entry(GOAL, [-0.1, 0.0], MOVE, MOVE, 0.5, 0.5), [np.pi, 0.3])
    np.testing.assert_allclose(authors_eval_entry(GOAL, [0.1, 0.0], MOVE, MOVE, 0.5, 0.5), [0.0, 0.1], atol=1e-12)
    # unsigned: the same angle either side of the goal
    a = authors_eval_entry(GOAL, [0.1, 0.1], MOVE, MOVE, 0.5, 0.5)
    b = authors_eval_entry(GOAL, [0.1, -0.1], MOVE, MOVE, 0.5, 0.5)
    np.testing.assert_allclose(a, b)
    np.testing.assert_allclose(a[0], np.pi / 4)


@pytest.mark.parametrize("h_left, h_right, kept", [(0.5, 0.5, True), (0.2, 0.5, False), (0.5, 0.2, False),
                                                    (0.2 + 1e-9, 0.2 + 1e-9, True), (0.0, 0.0, False)])
def test_entry_needs_both_haptics_above_0_2(h_left, h_right, kept):
    assert (authors_eval_entry(GOAL, MOVE, MOVE, MOVE, h_left, h_right) is not None) == kept


@pytest.mark.parametrize("which", [0, 1, 2])
@pytest.mark.parametrize("length, kept", [(0.001, True), (0.000999, False), (0.0, False)])
def test_entry_needs_every_displacement_at_least_0_001(which, length, kept):
    moves = [MOVE, MOVE, MOVE]
    moves[which] = np.array([0.0, length])
    assert (authors_eval_entry(GOAL, *moves, 0.5, 0.5) is not None) == kept


def test_entry_bad_input():
    with pytest.raises(ValueError, match="'goal' parameter of authors_eval_entry must be a non-zero"):
        authors_eval_entry([0.0, 0.0], MOVE, MOVE, MOVE, 0.5, 0.5)
    with pytest.raises(ValueError, match="'d_obj' parameter"):
        authors_eval_entry(GOAL, [0.1, 0.0, 0.0], MOVE, MOVE, 0.5, 0.5)
    with pytest.raises(ValueError, match="'d_right' parameter"):
        authors_eval_entry(GOAL, MOVE, MOVE, [np.nan, 0.0], 0.5, 0.5)
    with pytest.raises(TypeError, match="'h_left' parameter"):
        authors_eval_entry(GOAL, MOVE, MOVE, MOVE, "high", 0.5)


# ---------------------------------------------------------------------------------------------- sliding_mean
def brute_force(values, window, partial):
    out = [np.mean(values[max(0, i - window + 1): i + 1]) for i in range(len(values))]
    return np.array(out if partial else out[window - 1:])


@pytest.mark.parametrize("window", [1, 7, 100, 250, 300])
@pytest.mark.parametrize("partial", [True, False])
def test_sliding_mean_matches_a_loop(window, partial):
    values = np.random.default_rng(0).uniform(0, np.pi, 250)
    got = sliding_mean(values, window, partial=partial)
    expected = brute_force(values, window, partial)
    assert got.shape == expected.shape == ((250,) if partial else (max(250 - window + 1, 0),))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_sliding_mean_edges():
    np.testing.assert_allclose(sliding_mean([1.0, 3.0, 5.0, 7.0], 2), [1.0, 2.0, 4.0, 6.0])
    np.testing.assert_allclose(sliding_mean([1.0, 3.0, 5.0, 7.0], 2, partial=False), [2.0, 4.0, 6.0])
    assert sliding_mean([], 100).shape == (0,)
    assert sliding_mean([1.0, 2.0], 3, partial=False).shape == (0,)
    assert sliding_mean([1, 2, 3], 100).dtype == float  # ints are averaged as floats


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(values=[[1.0, 2.0]]), ValueError, "'values' parameter of sliding_mean"),
    (dict(values=[1.0, np.nan]), ValueError, "'values' parameter of sliding_mean"),
    (dict(values="abc"), TypeError, "'values' parameter of sliding_mean"),
    (dict(values=[1.0], window=0), ValueError, "'window' parameter of sliding_mean"),
    (dict(values=[1.0], window=2.5), TypeError, "'window' parameter of sliding_mean"),
    (dict(values=[1.0], partial="yes"), TypeError, "'partial' parameter of sliding_mean"),
])
def test_sliding_mean_bad_input(kwargs, error, match):
    with pytest.raises(error, match=match):
        sliding_mean(**kwargs)
