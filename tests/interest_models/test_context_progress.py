"""ContextDiscretizedProgress: progress arithmetic, sampling law, eps_random, context sampling, explauto use."""

import numpy as np
import pytest
from explauto import Agent, Experiment, InterestModel
from explauto.environment import environments
from explauto.environment.context_environment import ContextEnvironment
from explauto.experiment import make_settings
from explauto.utils.config import make_configuration

from explauto_bimanual.interest_models import ContextDiscretizedProgress
from explauto_bimanual.interest_models.checks import CHECKS, check_interest_model

CONF2 = make_configuration([0.0], [1.0], [0.0, 0.0], [1.0, 1.0])  # explored: dims 1, 2 (s)


def model(conf=CONF2, dims=(1, 2), **kw):
    kw.setdefault("random_state", 0)
    return ContextDiscretizedProgress(conf, list(dims), **kw)


def test_grid_and_cells():
    im = model(x_card=16)
    assert im.cardinalities == (4, 4) and im.n_cells == 16
    assert im.cell_index([0.1, 0.1]) == 0
    assert im.cell_index([0.3, 0.1]) == 4  # C order: first explored dim is the slow one
    assert im.cell_index([0.1, 0.3]) == 1
    assert im.cell_index([1.0, 1.0]) == 15 and im.cell_index([5.0, -5.0]) == 12  # clipped to the edges
    lo, hi = im.cell_bounds(6)
    np.testing.assert_allclose(lo, [0.25, 0.5])
    np.testing.assert_allclose(hi, [0.5, 0.75])
    # explauto's int(64 ** (1/3)) == 3; we get the intended 4
    assert model(conf=make_configuration([0], [1], [0] * 3, [1] * 3), dims=(1, 2, 3), x_card=64).cardinalities == \
        (4, 4, 4)


def test_progress_against_a_hand_computed_window():
    im = model(x_card=4, win_size=4)  # 2 x 2 cells, window 4
    cell_goal = np.array([0.2, 0.2])
    d = im.dist_max  # cell diagonal
    # competence_dist clipped to [-d, -d/10], normalised (v - c_min) / (c_max - c_min)
    c_max, c_min = -d / 10, -d

    def norm(v):
        return (v - c_min) / (c_max - c_min)

    im.update_goal(cell_goal, cell_goal)  # reached its cell: competence enters, so no novelty bonus on top
    q = [0.0, 0.0, 0.0, norm(c_max)]  # window oldest -> newest
    assert im.progress()[0] == pytest.approx(np.mean(q[:2]) - np.mean(q[2:]))
    im.update_goal(cell_goal, cell_goal + [0.1, 0.0])  # distance 0.1, still in the cell
    q = q[1:] + [norm(max(-d, min(-d / 10, -0.1)))]
    assert im.progress()[0] == pytest.approx(np.mean(q[:2]) - np.mean(q[2:]))
    im.update_goal(cell_goal, [0.9, 0.9])  # missed: no competence for the goal cell, novelty for cell 3
    assert im.progress()[0] == pytest.approx(np.mean(q[:2]) - np.mean(q[2:]))
    q3 = [0.0, 0.0, 0.0, 1.0]
    assert im.progress()[3] == pytest.approx(np.mean(q3[:2]) - np.mean(q3[2:]))
    np.testing.assert_allclose(im.competence()[0], np.mean(q))


def test_sampling_frequencies_follow_abs_progress():
    im = model(x_card=4, win_size=4, eps_random=0.0, random_state=3)
    im._progress[:] = [0.1, -0.3, 0.0, 0.6]
    n = 20000
    cells = np.array([im.cell_index(im.sample()) for _ in range(n)])
    freq = np.bincount(cells, minlength=4) / n
    np.testing.assert_allclose(freq, [0.1, 0.3, 0.0, 0.6], atol=0.015)
    assert freq[2] == 0.0


def test_eps_random_and_uniform_when_no_progress():
    im = model(x_card=4, win_size=4, eps_random=0.5, random_state=4)
    im._progress[:] = [0.0, 0.0, 0.0, 1.0]
    n = 20000
    freq = np.bincount([im.cell_index(im.sample()) for _ in range(n)], minlength=4) / n
    np.testing.assert_allclose(freq, [0.125, 0.125, 0.125, 0.625], atol=0.015)
    flat = model(x_card=4, eps_random=0.0, random_state=5)
    freq = np.bincount([flat.cell_index(flat.sample()) for _ in range(8000)], minlength=4) / 8000
    np.testing.assert_allclose(freq, 0.25, atol=0.02)


@pytest.mark.parametrize("n_free", [1, 2, 3])
def test_context_sampling_stays_in_the_context_cell(n_free):
    d = n_free + 2
    conf = make_configuration([0.0], [1.0], [-1.0] * d, [1.0] * d)
    im = ContextDiscretizedProgress(conf, list(range(1, d + 1)), x_card=3**d, eps_random=0.3, random_state=1)
    rng = np.random.default_rng(0)
    im._progress[:] = rng.random(im.n_cells) * (rng.random(im.n_cells) < 0.3)
    c_dims = [0, 2]  # two context dims of the explored space, the others free
    free = [k for k in range(d) if k not in c_dims]
    for _ in range(300):
        c = rng.uniform(-1, 1, 2)
        values = im.sample_given_context(c, c_dims)
        assert values.shape == (n_free,)
        point = np.zeros(d)
        point[c_dims] = c
        point[free] = values
        cell = im.cell_multi_index(point)
        np.testing.assert_array_equal(cell[c_dims], im.cell_multi_index(np.where(np.isin(np.arange(d), c_dims),
                                                                                 point, 0.0))[c_dims])
        assert np.all(np.abs(values) <= 1)
    cells, fr = im.context_cells([0.1, -0.9], c_dims)
    assert len(cells) == 3**n_free and fr == free


def test_context_sampling_weights_follow_progress():
    conf = make_configuration([0.0], [1.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    im = ContextDiscretizedProgress(conf, [1, 2, 3], x_card=27, eps_random=0.0, random_state=2)
    im._progress[:] = 0.0
    im._progress[5] = 1.0   # (0, 1, 2)
    im._progress[6] = -0.5  # (0, 2, 0)
    im._progress[20] = 9.0  # (2, 0, 2): another context, never drawn for x0 in bin 0
    draws = []
    for _ in range(6000):
        yz = im.sample_given_context([0.1], [0])
        draws.append(int(im.cell_index(np.r_[0.1, yz])))
    freq = np.bincount(draws, minlength=27) / len(draws)
    assert set(np.flatnonzero(freq)) <= {5, 6}
    assert freq[5] == pytest.approx(2 / 3, abs=0.02)


def test_explauto_conformance_and_registry():
    conf = make_configuration([-1.0] * 3, [1.0] * 3, [-1.0, -2.0], [1.0, 2.0])
    for dims in (conf.s_dims, conf.m_dims):
        assert check_interest_model(lambda dims=dims: InterestModel.from_configuration(
            conf, dims, "context_discretized_progress"), conf)
    for check in CHECKS:  # explauto's own models pass the same checks
        check(lambda: InterestModel.from_configuration(conf, conf.s_dims, "discretized_progress"), conf)


def test_goal_babbling_with_explauto_experiment():
    np.random.seed(0)
    settings = make_settings("simple_arm", "goal", "context_discretized_progress", "nearest_neighbor",
                             environment_config="low_dimensional")
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([5, 150, 299], settings.default_testcases[:10])
    xp.run()
    errors = [np.mean(e) for e in xp.log.eval_errors]
    assert errors[-1] < errors[0]
    im = xp.ag.interest_model
    assert im.n_updates == 300 and np.abs(im.progress()).sum() > 0


@pytest.mark.parametrize("choose_m", [False, True])
def test_inside_explauto_agent_mdmsds(choose_m):
    np.random.seed(1)
    context_mode = dict(mode="mdmsds", choose_m=choose_m, rest_position=[0.0] * 3,
                        dm_bounds=[[-0.2] * 3, [0.2] * 3], ds_bounds=[[-0.2] * 2, [0.2] * 2])
    settings = make_settings("simple_arm", "goal", "context_discretized_progress", "context_nn",
                             environment_config="low_dimensional", context_mode=context_mode)
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([5, 59], np.hstack((np.zeros((4, 2)), np.full((4, 2), 0.05))))
    xp.run()
    assert xp.log.counts["perception"] == 60


def test_inside_explauto_agent_mcs():
    from tests.compat.test_stock_explauto import MCS, HalfLazyArm

    np.random.seed(2)
    env = ContextEnvironment(HalfLazyArm, environments["simple_arm"][1]["low_dimensional"], MCS)
    im = ContextDiscretizedProgress(env.conf, env.conf.s_dims, random_state=0)
    from explauto_bimanual.sensorimotor_models import ContextNearestNeighbor

    sm = ContextNearestNeighbor(env.conf, random_state=0)
    agent = Agent(env.conf, sm, im, context_mode=MCS)
    xp = Experiment(env, agent, MCS)
    xp.evaluate_at([10, 59], np.array([[0.5, 0.3], [0.2, -0.4]]), mode="mcs")
    xp.run(60)
    assert im.n_updates == 60


def test_save_load(tmp_path):
    im = model(x_card=16, random_state=9)
    rng = np.random.default_rng(0)
    for _ in range(200):
        g = im.sample()
        im.update_goal(g, np.clip(g + rng.normal(0, 0.1, 2), 0, 1))
    path = tmp_path / "im.npz"
    im.save(path)
    again = ContextDiscretizedProgress.load(path)
    np.testing.assert_array_equal(again.progress(), im.progress())
    np.testing.assert_array_equal(again.competence(), im.competence())
    for _ in range(20):
        np.testing.assert_array_equal(again.sample(), im.sample())
        g = im.sample_given_context([0.4], [0])
        np.testing.assert_array_equal(again.sample_given_context([0.4], [0]), g)


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(x_card=0), ValueError, "'x_card' parameter"),
    (dict(x_card=2.5), TypeError, "'x_card' parameter"),
    (dict(win_size=3), ValueError, "even int"),
    (dict(win_size=0), ValueError, "'win_size' parameter"),
    (dict(eps_random=1.5), ValueError, "'eps_random' parameter"),
    (dict(eps_random=-0.1), ValueError, "'eps_random' parameter"),
    (dict(measure=3), TypeError, "'measure' parameter"),
    (dict(dims=(1, 7)), ValueError, "'expl_dims' parameter"),
])
def test_bad_parameters(kwargs, exc, match):
    dims = kwargs.pop("dims", (1, 2))
    with pytest.raises(exc, match=match):
        model(dims=dims, **kwargs)


def test_bad_context_and_updates_leave_the_model_unchanged():
    im = model()
    before = im.progress()
    with pytest.raises(ValueError, match="'c' parameter"):
        im.sample_given_context([0.1, 0.2], [0])
    with pytest.raises(ValueError, match="'c_dims' parameter"):
        im.sample_given_context([0.1, 0.2], [0, 1])  # no free dim left
    with pytest.raises(ValueError, match="'c' parameter"):
        im.sample_given_context([np.nan], [0])
    with pytest.raises(ValueError, match="'xy' parameter"):
        im.update([0.1, 0.2], [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="'reached' parameter"):
        im.update_goal([0.1, 0.2], [np.inf, 0.0])
    np.testing.assert_array_equal(im.progress(), before)
