"""The authors' evaluation protocol of the goal-babbling experiments (test_goals='authors', Figs. 4d and 4e)."""

import numpy as np
import pytest

from explauto_bimanual.experiments import AbsoluteGoalBabbling, ContextGoalBabbling
from explauto_bimanual.experiments.authors_protocol import (
    MAP_POSTURES,
    SUPPORT_THRESHOLD,
    authors_goals,
    evaluation_rng,
    occupancy_maps,
)


def assert_same_run(a, b):
    a_arrays, b_arrays = a.get_state()[0], b.get_state()[0]
    assert a_arrays.keys() == b_arrays.keys()
    for key in a_arrays:
        np.testing.assert_array_equal(a_arrays[key], b_arrays[key], err_msg=key)
    assert a.log.eval_errors == b.log.eval_errors and a.log.eval_at == b.log.eval_at
    assert a.log.logs.keys() == b.log.logs.keys()
    for topic in a.log.logs:
        np.testing.assert_array_equal(a.log.logs[topic], b.log.logs[topic], err_msg=topic)


def test_the_maps_are_fixed_and_hold_the_postures_reached():
    maps = occupancy_maps("delta")
    assert occupancy_maps("default") is maps  # the maps depend on the arms, not on the mode
    assert maps.n_sips == 2
    for k in range(2):
        m = maps.maps[k]
        assert m.n_added == MAP_POSTURES
        # the support is the cells above 1 % of the maximum, a part of the occupied cells
        assert 0 < len(maps.support[k]) < np.count_nonzero(m.grid)
        assert np.all(m.grid.flat[maps.support[k]] > SUPPORT_THRESHOLD * m.grid.max())
    left, right = (maps.maps[k].sample(2000) for k in range(2))
    assert np.mean(left[:, 0]) < np.mean(right[:, 0])  # the left hand's map lies left of the right hand's


def test_delta_goals_are_map_positions_and_uniform_displacements():
    maps = occupancy_maps("delta")
    goals = authors_goals(maps, 4000, np.random.default_rng(0), n_delta=4)
    assert goals.shape == (4000, 8)
    assert all(maps.in_support(g[:4]) for g in goals)
    ds = goals[:, 4:]
    assert ds.min() >= -1 and ds.max() <= 1
    quarters = np.stack([np.mean((ds >= lo) & (ds < lo + 0.5), axis=0) for lo in (-1, -0.5, 0, 0.5)])
    np.testing.assert_allclose(quarters, 0.25, atol=0.03)  # uniform in [-1, 1] per coordinate


def test_delta_evaluations_draw_n_tests_new_goals_each_time():
    xp = ContextGoalBabbling(random_state=0, eval_every=10, test_goals="authors", progress=False)
    xp.run(31)
    maps = occupancy_maps("delta")
    goals = np.array(xp.log.logs["eval_goals"])
    assert goals.shape == (4, 5, 8) and xp.tests.shape[0] == 0
    assert [len(e) for e in xp.log.eval_errors] == [5] * 4
    for kind in ("absolute", "context", "forward"):
        assert np.array(xp.log.logs["eval_" + kind]).shape == (4, 5)
    assert xp.log.eval_errors == [list(e) for e in xp.log.logs["eval_absolute"]]
    assert all(maps.in_support(g[:4]) for g in goals.reshape(-1, 8))
    assert np.all(np.abs(goals[..., 4:]) <= 1)
    assert len({g.tobytes() for g in goals}) == 4  # redrawn at every evaluation
    # the goals of a step come from the run's seed and the step alone
    again = authors_goals(maps, 5, evaluation_rng(xp._authors_seed, xp.log.eval_at[2]), n_delta=4)
    np.testing.assert_array_equal(goals[2], again)


def test_absolute_evaluations_draw_n_tests_map_goals():
    xp = AbsoluteGoalBabbling(random_state=0, eval_every=10, n_tests=4, test_goals="authors", progress=False)
    xp.run(21)
    maps = occupancy_maps("default")
    goals = np.array(xp.log.logs["eval_goals"])
    assert goals.shape == (3, 4, 4) and [len(e) for e in xp.log.eval_errors] == [4] * 3
    assert all(maps.in_support(g) for g in goals.reshape(-1, 4))
    assert len({g.tobytes() for g in goals}) == 3


class RestModel:
    """A trained-looking map that answers every inverse query with the rest posture and Δm = 0."""

    mode = "exploit"

    def __init__(self, rest):
        self.rest = np.asarray(rest, dtype=float)

    def size(self):
        return 10

    def infer(self, in_dims, out_dims, x):
        n = len(self.rest)
        return np.concatenate([self.rest, np.zeros(n)]) if len(out_dims) == 2 * n else np.zeros(n)  # (m, Δm) or Δm

    def inverse_prediction(self, goal):
        return self.rest

    def forward_prediction(self, m):
        return np.zeros(8)


def test_the_delta_error_is_the_unsquared_norm_over_s_and_ds():
    xp = ContextGoalBabbling(random_state=4, eval_every=0, test_goals="authors", error="squared", progress=False)
    xp.env.reset()
    s_rest = xp.env._positions()
    xp.sm = RestModel(xp.robot.joint_angles()[xp.env._joints])
    xp.evaluation_kind = "absolute"
    errors = xp.evaluate()
    goals = xp.log.logs["eval_goals"][-1]
    # the rest posture stays where it is and Δm = 0 moves nothing: reached (s_rest, 0)
    by_hand = [np.sqrt(np.sum((s_rest - g[:4]) ** 2) + np.sum(g[4:] ** 2)) for g in goals]
    np.testing.assert_allclose(errors, by_hand, atol=1e-8)  # unsquared, whatever `error` says
    np.testing.assert_allclose(xp.log.logs["eval_context"][-1], [np.linalg.norm(g[4:]) for g in goals], atol=1e-8)


def test_the_absolute_error_is_squared():
    xp = AbsoluteGoalBabbling(random_state=4, eval_every=0, test_goals="authors", error="norm", progress=False)
    xp.env.reset()
    s_rest = xp.env._positions()
    xp.sm = RestModel(xp.env.current_motor_position)
    errors = xp.evaluate()
    goals = xp.log.logs["eval_goals"][-1]
    np.testing.assert_allclose(errors, [np.sum((s_rest - g) ** 2) for g in goals], atol=1e-12)


@pytest.mark.parametrize("cls", [ContextGoalBabbling, AbsoluteGoalBabbling])
def test_unknown_test_goals_are_refused(cls):
    with pytest.raises(ValueError, match=r"'test_goals' parameter of %s must be one of \['authors', 'reachable'\]. "
                                         r"Got 'paper'" % cls.__name__):
        cls(test_goals="paper")


@pytest.mark.parametrize("cls, n_iter", [(ContextGoalBabbling, 41), (AbsoluteGoalBabbling, 21)])
def test_the_default_is_the_reachable_test_set(cls, n_iter):
    default = cls(random_state=5, eval_every=10, progress=False)
    default.run(n_iter)
    explicit = cls(random_state=5, eval_every=10, test_goals="reachable", progress=False)
    explicit.run(n_iter)
    assert_same_run(default, explicit)
    assert "eval_goals" not in default.log.logs


def test_the_authors_protocol_is_reproducible_and_leaves_the_run_alone():
    a = ContextGoalBabbling(random_state=6, eval_every=10, test_goals="authors", progress=False)
    a.run(41)
    b = ContextGoalBabbling(random_state=6, eval_every=10, test_goals="authors", progress=False)
    b.run(20)
    first = b.evaluate_all()
    assert b.evaluate_all() == first  # the same step draws the same goals
    b.run(41)  # (step 20 is canonical: the evaluation's restore there leaves the world as the run has it)
    assert_same_run(a, b)
    # the evaluation draws nothing from the run's generators: training is that of the reachable protocol
    reachable = ContextGoalBabbling(random_state=6, eval_every=10, progress=False)
    reachable.run(41)
    np.testing.assert_array_equal(np.array(a.log.logs["motor"]), np.array(reachable.log.logs["motor"]))
    other = ContextGoalBabbling(random_state=7, eval_every=10, test_goals="authors", progress=False)
    other.run(11)
    assert not np.array_equal(other.log.logs["eval_goals"][0], a.log.logs["eval_goals"][0])


def test_the_authors_first_delta_error_exceeds_the_reachable_one():
    errors = {}
    for goals in ("reachable", "authors"):
        xp = ContextGoalBabbling(random_state=0, eval_every=25, error="norm", test_goals=goals, progress=False)
        xp.run(26)
        errors[goals] = [float(np.mean(e)) for e in xp.log.logs["eval_absolute"]]
    # measured over seeds 0-2: untrained (step 1) 1.73 vs 1.33, after 25 iterations 1.39 vs 0.62
    assert errors["authors"][0] > errors["reachable"][0]
    assert errors["authors"][1] > errors["reachable"][1]
