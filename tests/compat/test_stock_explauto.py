"""Stock explauto 1.4.0 features that must work once the layer is applied.

Each test exercises explauto's own classes (not this package's), so together
they show that the compatibility layer repairs explauto on this numpy.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from explauto import Agent, Environment, Experiment, ExperimentPool, InterestModel, SensorimotorModel  # noqa: E402
from explauto.environment import environments  # noqa: E402
from explauto.environment.context_environment import ContextEnvironment  # noqa: E402
from explauto.environment.simple_arm import SimpleArmEnvironment  # noqa: E402
from explauto.experiment import make_settings  # noqa: E402
from explauto.experiment.log import ExperimentLog  # noqa: E402
from explauto.interest_model.discrete_progress import DiscretizedProgress  # noqa: E402
from explauto.interest_model.random import RandomInterest  # noqa: E402
from explauto.sensorimotor_model.non_parametric import NonParametric  # noqa: E402

SIMPLE_ARM_CONFIGS = sorted(environments["simple_arm"][1])
SM_MODELS = ["nearest_neighbor", "WNN", "LWLR-BFGS", "LWLR-CMAES"]
IM_MODELS = ["random", "misc_random", "discretized_progress", "tree", "gmm_progress_beta"]


@pytest.fixture(autouse=True)
def _seed_global_numpy():
    # explauto's stock models draw from numpy's global state.
    np.random.seed(0)


@pytest.mark.parametrize("config", SIMPLE_ARM_CONFIGS)
def test_simple_arm_configurations(config):
    env = Environment.from_configuration("simple_arm", config)
    m = env.random_motors(5)
    s = env.update(m)
    assert s.shape == (5, env.conf.s_ndims)
    assert np.all(np.isfinite(s))
    s1 = env.update(m[0])
    assert s1.shape == (env.conf.s_ndims,)
    fig, ax = plt.subplots()
    env.plot(ax, m[0], s1)
    plt.close(fig)
    tests = environments["simple_arm"][2](config, n_samples=20)
    assert tests.ndim == 2 and tests.shape[1] == env.conf.s_ndims


@pytest.mark.parametrize("model", SM_MODELS)
def test_sensorimotor_models(model):
    env = Environment.from_configuration("simple_arm", "low_dimensional")
    sm = SensorimotorModel.from_configuration(env.conf, model)
    for m in env.random_motors(100):
        sm.update(m, env.update(m))
    assert sm.size() == 100
    m = env.random_motors()[0]
    s_pred = sm.forward_prediction(m)
    assert np.shape(s_pred) == (env.conf.s_ndims,) and np.all(np.isfinite(s_pred))
    goal = env.update(m)
    for mode in ("explore", "exploit"):
        sm.mode = mode
        m_inv = np.asarray(sm.inverse_prediction(goal), dtype=float)
        assert m_inv.shape == (env.conf.m_ndims,)
        assert np.all(m_inv >= env.conf.m_mins - 1e-9) and np.all(m_inv <= env.conf.m_maxs + 1e-9)


def test_nearest_neighbor_exact_on_stored_points():
    env = Environment.from_configuration("simple_arm", "low_dimensional")
    env.noise = 0.0
    sm = SensorimotorModel.from_configuration(env.conf, "nearest_neighbor", "exact")
    ms = env.random_motors(50)
    ss = env.update(ms)
    for m, s in zip(ms, ss):
        sm.update(m, s)
    np.testing.assert_allclose(sm.forward_prediction(ms[7]), ss[7])
    np.testing.assert_allclose(sm.inverse_prediction(ss[11]), ms[11])


@pytest.mark.parametrize("model", IM_MODELS)
def test_interest_models_sample_and_update(model):
    env = Environment.from_configuration("simple_arm", "low_dimensional")
    for expl_dims in (env.conf.s_dims, env.conf.m_dims):
        im = InterestModel.from_configuration(env.conf, expl_dims, model)
        for _ in range(30):
            x = np.asarray(im.sample(), dtype=float).flatten()
            assert x.shape == (len(expl_dims),)
            bounds = env.conf.bounds[:, expl_dims]
            assert np.all(x >= bounds[0] - 1e-9) and np.all(x <= bounds[1] + 1e-9)
            m = env.random_motors()[0]
            s = env.update(m)
            xy = np.hstack((m, s))
            xy[expl_dims] = x
            im.update(xy, np.hstack((m, s)))


@pytest.mark.parametrize("n_context", [1, 2])
def test_discrete_progress_sample_given_context_many_free_dims(n_context):
    # 4-D goal space: 1 or 2 context dims leave 3 or 2 free dims (explauto crashed for >= 2).
    env = Environment.from_configuration("simple_arm", "low_dimensional")
    conf = env.conf
    from explauto.utils.config import make_configuration

    conf = make_configuration(conf.m_mins, conf.m_maxs, [-1, -1, -1, -1], [1, 1, 1, 1])
    im = DiscretizedProgress(conf, conf.s_dims, x_card=256, win_size=10, eps_random=0.3,
                             measure=__import__("explauto").interest_model.competences.competence_dist)
    assert list(im.space.cardinalities) == [4, 4, 4, 4]
    rng = np.random.default_rng(0)
    # Give progress to a few cells.
    for cell in (3, 77, 200):
        for k in range(10):
            im.discrete_progress.update_from_index_and_competence(cell, float(k % 2))
    c_dims = list(range(n_context))
    progressing = np.array([3, 77, 200])
    multi = np.array(np.unravel_index(progressing, (4, 4, 4, 4)))  # (4, 3)
    hits = 0
    for _ in range(200):
        c = rng.uniform(-1, 1, size=n_context)
        free = im.sample_given_context(c, c_dims)
        assert free.shape == (4 - n_context,)
        assert np.all(np.abs(free) <= 1)
        full = np.hstack([c, free])
        cell = im.space.index(full)
        c_bins = im.space.discretize(full, c_dims)
        matching = progressing[np.all(multi[c_dims, :] == c_bins[:, None], axis=0)]
        if len(matching):
            # Only the progressing cells of this context can be drawn.
            assert cell in matching
            hits += 1
    assert hits > 0


def test_discrete_progress_context_weights_follow_progress():
    from explauto.interest_model.competences import competence_dist
    from explauto.utils.config import make_configuration

    conf = make_configuration([0], [1], [0, 0, 0], [1, 1, 1])
    im = DiscretizedProgress(conf, conf.s_dims, x_card=27, win_size=4, eps_random=0.0, measure=competence_dist)
    dp = im.discrete_progress
    # Context x0 in bin 0: cells (0, j, k) -> index j*3 + k. Progress only in (0, 1, 2) and (0, 2, 0).
    for comp in (1.0, 1.0, 0.0, 0.0):
        dp.update_from_index_and_competence(5, comp)
    for comp in (1.0, 0.0, 0.0, 0.0):
        dp.update_from_index_and_competence(6, comp)
    counts = {}
    for _ in range(600):
        idx = dp.sample_given_context([0.1], [0], im.space)
        counts[idx] = counts.get(idx, 0) + 1
    assert set(counts) <= {5, 6}
    # |progress| 1.0 vs 0.5: about 2/3 of the draws go to cell 5.
    assert 0.58 < counts[5] / 600 < 0.75


@pytest.mark.parametrize("babbling", ["goal", "motor"])
@pytest.mark.parametrize("im", IM_MODELS)
def test_experiment_from_settings(babbling, im):
    settings = make_settings("simple_arm", babbling, im, "nearest_neighbor", environment_config="low_dimensional")
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([10, 40, 79], settings.default_testcases[:10])
    xp.run()
    assert len(xp.log.eval_errors) == 3
    assert xp.log.counts["perception"] == 80
    fig, ax = plt.subplots()
    xp.log.plot_learning_curve(ax)
    xp.log.scatter_plot(ax, (("sensori", [0, 1]),))
    xp.log.density_plot(ax, (("sensori", [0, 1]),))
    plt.close(fig)


@pytest.mark.parametrize("model", SM_MODELS)
def test_experiment_with_each_sm_model(model):
    settings = make_settings("simple_arm", "goal", "random", model, environment_config="low_dimensional")
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([5, 29], settings.default_testcases[:5])
    xp.run()
    assert len(xp.log.eval_errors) == 2


def test_scatter_plot_3d_and_log_round_trip(tmp_path):
    settings = make_settings("simple_arm", "motor", "random", "nearest_neighbor", environment_config="low_dimensional")
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([10, 30], settings.default_testcases[:6])
    xp.run()
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    xp.log.scatter_plot(ax, (("motor", [0, 1, 2]),))
    plt.close(fig)
    path = tmp_path / "log.npz"
    xp.log.save(path)
    log = ExperimentLog.from_file(path)
    for topic, arr in xp.log.logs.items():
        np.testing.assert_array_equal(log.logs[topic], arr)
    assert log.eval_errors == [list(map(float, e)) for e in xp.log.eval_errors]
    assert log.eval_at == [10, 30]
    assert dict(log.counts) == dict(xp.log.counts)
    np.testing.assert_array_equal(log.conf.bounds, xp.log.conf.bounds)
    fig, ax = plt.subplots()
    log.plot_learning_curve(ax)
    log.scatter_plot(ax, (("sensori", [0, 1]),))
    plt.close(fig)


def test_log_pickle_mode_writes_and_reads_the_npz_format(tmp_path):
    """Explauto's 'pickle' mode (its tutorials' idiom) works, with no pickle written or loaded."""
    from explauto_bimanual._io import FileFormatError
    from explauto_bimanual.logs import LogFormatWarning

    settings = make_settings("simple_arm", "motor", "random", "nearest_neighbor", environment_config="low_dimensional")
    xp = Experiment.from_settings(settings)
    xp.run(20)
    with pytest.warns(LogFormatWarning, match="x.npz") as record:
        xp.log.save(str(tmp_path / "x.pkl"), "pickle")
    assert len(record) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.npz"]
    with pytest.warns(LogFormatWarning, match="x.npz"):
        log = ExperimentLog.from_file(str(tmp_path / "x.pkl"), "pickle")
    for topic, arr in xp.log.logs.items():
        np.testing.assert_array_equal(log.logs[topic], arr)
    with pytest.warns(LogFormatWarning, match="y.npz"):  # a pickle name without the mode: the name says npz too
        xp.log.save(tmp_path / "y.pickle")
    with pytest.warns(LogFormatWarning, match="z.npz"):  # pickle mode on a name without suffix
        xp.log.save(tmp_path / "z", mode="pickle")
    assert (tmp_path / "z.npz").exists() and not (tmp_path / "z").exists()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        xp.log.save(tmp_path / "w.npz")  # the npz mode and name: no warning
        ExperimentLog.from_file(tmp_path / "w.npz")
    import pickle

    (tmp_path / "real.pkl").write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(FileFormatError):
        ExperimentLog.from_file(str(tmp_path / "real.pkl"), "pickle")
    for bad in ("json", None):
        with pytest.raises(ValueError, match="'mode' parameter of ExperimentLog.save"):
            xp.log.save(tmp_path / "v.npz", mode=bad)
        with pytest.raises(ValueError, match="'mode' parameter of ExperimentLog.from_file"):
            ExperimentLog.from_file(tmp_path / "w.npz", mode=bad)
    assert not (tmp_path / "v.npz").exists()


def test_log_from_file_rejects_other_files(tmp_path):
    from explauto_bimanual._io import FileFormatError, save_npz

    other = tmp_path / "other.npz"
    save_npz(other, {"a": np.zeros(3)}, {}, fmt="something-else", version=1)
    with pytest.raises(FileFormatError, match="something-else"):
        ExperimentLog.from_file(other)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(FileFormatError):
        ExperimentLog.from_file(junk)
    plain = tmp_path / "plain.npz"
    np.savez(plain, a=np.zeros(2))
    with pytest.raises(FileFormatError, match="not an explauto-bimanual file"):
        ExperimentLog.from_file(plain)


@pytest.mark.parametrize("use_thread", [False, True])
def test_experiment_pool(use_thread, request):
    if not use_thread:  # explauto's default start method: fork on Linux before Python 3.14
        request.getfixturevalue("fork_with_blas_threads_only")
    pool = ExperimentPool.from_settings_product(
        environments=[("simple_arm", "low_dimensional")],
        babblings=["goal", "motor"],
        interest_models=[("random", "default")],
        sensorimotor_models=[("nearest_neighbor", "default")],
        evaluate_at=[5, 20],
        same_testcases=True,
    )
    assert len(pool.settings) == 2
    logs = pool.run(repeat=2, processes=2, use_thread=use_thread)
    assert logs.shape == (2, 2)
    assert all(len(log.eval_errors) == 2 for log in logs.flatten())


def test_experiment_pool_without_shared_testcases():
    # explauto 1.4.0 crashed here (testcases=None); each experiment now builds its own.
    pool = ExperimentPool.from_settings_product(
        environments=[("simple_arm", "low_dimensional")],
        babblings=["goal"],
        interest_models=[("random", "default")],
        sensorimotor_models=[("nearest_neighbor", "default")],
        evaluate_at=[5, 10],
    )
    logs = pool.run(processes=1, use_thread=True)
    assert len(logs.flatten()[0].eval_errors) == 2


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_experiment_pool_with_start_method(method, tmp_path):
    # explauto's ExperimentPool.run uses the default start method; set it in a fresh interpreter.
    import subprocess
    import sys
    import textwrap

    script = tmp_path / "pool_script.py"
    script.write_text(textwrap.dedent(
        """
        import multiprocessing

        import explauto_bimanual  # noqa: F401  (first: repairs explauto, also in the children)
        from explauto import ExperimentPool

        if __name__ == "__main__":
            multiprocessing.set_start_method(%r)
            pool = ExperimentPool.from_settings_product(
                environments=[("simple_arm", "low_dimensional")],
                babblings=["goal", "motor"],
                interest_models=[("random", "default")],
                sensorimotor_models=[("nearest_neighbor", "default")],
                evaluate_at=[5, 20],
                same_testcases=True,
            )
            logs = pool.run(repeat=1, processes=2)
            print(multiprocessing.get_start_method(), [len(log.eval_errors) for log in logs.flatten()])
        """ % method
    ))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path, env={**__import__("os").environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [method, "[2,", "2]"]


def test_bfgs_inverse_model_without_scipy_warnings():
    import warnings

    env = Environment.from_configuration("simple_arm", "low_dimensional")
    sm = SensorimotorModel.from_configuration(env.conf, "LWLR-BFGS")
    for m in env.random_motors(20):
        sm.update(m, env.update(m))
    assert "disp" not in sm.model.imodel.conf  # disp=False is scipy's default; scipy >= 1.18 rejects it
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = sm.inverse_prediction(env.update(env.random_motors()[0]))
    assert np.shape(m) == (env.conf.m_ndims,)
    from explauto.sensorimotor_model.inverse.sciopt import BFGSInverseModel

    imodel = sm.model.imodel
    asked = BFGSInverseModel(imodel.dim_x, imodel.dim_y, fmodel=imodel.fmodel, constraints=imodel.constraints,
                             disp=True)
    assert asked.conf["disp"] is True  # asked for: passed on to scipy


def test_pool_worker_in_spawn_child():
    # A spawn child starts from a bare interpreter: the pickled worker is a
    # function of this package, so the child imports it (and the layer) first.
    import multiprocessing

    from explauto.experiment import pool as pool_module

    settings = make_settings("simple_arm", "goal", "random", "nearest_neighbor", environment_config="low_dimensional")
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(1) as p:
        logs = p.map(pool_module._f, [(settings, [3, 8], None)])
    assert len(logs[0].eval_errors) == 2


# ---------------------------------------------------------------------------
# Context modes, as explauto's learning_with_sensorimotor_context and
# learning_with_environment_context notebooks use them.
# ---------------------------------------------------------------------------
def _mdmsds(choose_m):
    return dict(mode="mdmsds", choose_m=choose_m, rest_position=[0.0] * 3,
                dm_bounds=[[-0.2] * 3, [0.2] * 3], ds_bounds=[[-0.2] * 2, [0.2] * 2])


@pytest.mark.parametrize("choose_m", [False, True])
def test_mdmsds_manual_loop(choose_m):
    env_conf = environments["simple_arm"][1]["low_dimensional"]
    context_mode = _mdmsds(choose_m)
    env = ContextEnvironment(SimpleArmEnvironment, env_conf, context_mode)
    assert env.conf.m_ndims == 6 and env.conf.s_ndims == 4
    dms = env.random_dm(5)
    assert dms.shape == (5, 3)
    sm = SensorimotorModel.from_configuration(env.conf, "nearest_neighbor")
    im = RandomInterest(env.conf, env.conf.s_dims)
    for dm in env.random_dm(40):
        m = env.current_motor_position
        mdm = np.hstack((env.current_motor_position if not choose_m else env.random_motors()[0][:3], dm))
        sds = env.update(mdm, reset=False)
        assert sds.shape == (4,)
        sm.update(np.hstack((m, dm)), sds)
    # dm given (m, s, ds): explauto's context inverse route.
    m = env.current_motor_position
    s = env.current_sensori_position
    in_dims = list(range(3)) + list(range(6, 10))
    dm = sm.infer(in_dims, list(range(3, 6)), np.hstack((m, s, [0.05, 0.0])))
    assert np.shape(dm) == (3,)
    assert np.all(np.abs(dm) <= 0.2 + 1e-9)
    ds_goal = im.sample_given_context(s, [0, 1])
    assert np.shape(ds_goal) == (2,)


@pytest.mark.parametrize("choose_m", [False, True])
@pytest.mark.parametrize("im", ["random", "discretized_progress"])
def test_mdmsds_experiment(choose_m, im):
    context_mode = _mdmsds(choose_m)
    settings = make_settings("simple_arm", "goal", im, "nearest_neighbor",
                             environment_config="low_dimensional", context_mode=context_mode)
    xp = Experiment.from_settings(settings)
    testcases = np.hstack((np.zeros((5, 2)), np.random.uniform(-0.1, 0.1, (5, 2))))
    xp.evaluate_at([5, 30, 59], testcases)
    xp.run()
    assert len(xp.log.eval_errors) == 3
    assert xp.log.counts["perception"] == 60
    fig, ax = plt.subplots()
    xp.log.scatter_plot(ax, (("sensori", [0, 1]),))
    xp.log.plot_learning_curve(ax)
    plt.close(fig)


def test_mdmsds_agent_from_classes_loop():
    context_mode = _mdmsds(False)
    env = ContextEnvironment(SimpleArmEnvironment, environments["simple_arm"][1]["low_dimensional"], context_mode)
    agent = Agent.from_classes(
        DiscretizedProgress, dict(x_card=400, win_size=10, eps_random=0.3,
                                  measure=__import__("explauto").interest_model.competences.competence_dist),
        env.conf.s_dims, NonParametric, dict(fwd="NN", inv="NN", sigma_explo_ratio=0.1), env.conf.m_dims,
        env.conf.m_mins, env.conf.m_maxs, env.conf.s_mins, env.conf.s_maxs, context_mode=context_mode)
    for _ in range(30):
        m = env.current_motor_position
        s = env.current_sensori_position
        mdm = agent.produce(list(m) + list(s))
        sds = env.update(mdm, reset=False)
        agent.perceive(sds, context=s)
    assert agent.t == 30


class HalfLazyArm(SimpleArmEnvironment):
    """An arm that moves normally every other time and a quarter as much otherwise."""

    def __init__(self, **kwargs):
        SimpleArmEnvironment.__init__(self, **kwargs)
        self.current_context = [0]

    def compute_motor_command(self, m):
        return np.asarray(m) if self.current_context[0] else np.asarray(m) / 4.0

    def compute_sensori_effect(self, m):
        s = SimpleArmEnvironment.compute_sensori_effect(self, m)
        self.current_context[0] = 1 - self.current_context[0]
        return s


MCS = dict(mode="mcs", reset_iterations=10, context_n_dims=1, context_sensory_bounds=[[0], [1]])


def test_mcs_manual_loop():
    env = ContextEnvironment(HalfLazyArm, environments["simple_arm"][1]["low_dimensional"], MCS)
    sm = SensorimotorModel.from_configuration(env.conf, "nearest_neighbor")
    im = InterestModel.from_configuration(env.conf, env.conf.s_dims, "discretized_progress")
    for m in env.random_motors(50):
        cs = env.update(m, reset=False)
        assert cs.shape == (3,)
        sm.update(m, cs)
    context = env.get_current_context()
    s_goal = im.sample_given_context(context, [0])
    m = sm.infer(env.conf.s_dims, env.conf.m_dims, np.hstack((context, s_goal)))
    assert np.shape(m) == (3,)


@pytest.mark.parametrize("im", ["random", "discretized_progress"])
def test_mcs_agent_and_experiment(im):
    from explauto.interest_model import interest_models
    from explauto.sensorimotor_model import sensorimotor_models

    env = ContextEnvironment(HalfLazyArm, environments["simple_arm"][1]["low_dimensional"], MCS)
    im_cls, im_confs = interest_models[im]
    sm_cls, sm_confs = sensorimotor_models["nearest_neighbor"]
    agent = Agent.from_classes(im_cls, im_confs["default"], env.conf.s_dims, sm_cls, sm_confs["default"],
                               env.conf.m_dims, env.conf.m_mins, env.conf.m_maxs, env.conf.s_mins, env.conf.s_maxs,
                               context_mode=MCS)
    xp = Experiment(env, agent, MCS)
    testcases = np.array([[0.5, 0.3], [0.2, -0.4], [0.7, 0.1]])
    xp.evaluate_at([10, 50], testcases, mode="mcs")
    xp.run(80)
    assert len(xp.log.eval_errors) == 2
    assert xp.log.counts["perception"] == 80


def test_cma_accepts_numpy_array_bounds():
    """Explauto's bundled cma with ``options={'bounds': [array, array]}`` (the direct-optimisation tutorial)."""
    from explauto.sensorimotor_model.inverse import cma

    lo, hi = np.array([-1.0, 0.5]), np.array([1.0, 1.0])
    best = cma.fmin(lambda x: float(np.sum((np.asarray(x) - 0.3) ** 2)), [0.0, 0.75], 0.2,
                    options={"bounds": [lo, hi], "verb_disp": 0, "verb_log": 0, "maxfevals": 600, "seed": 1})[0]
    assert np.all(best >= lo - 1e-9) and np.all(best <= hi + 1e-9)
    assert np.allclose(best, [0.3, 0.5], atol=1e-3)  # the second coordinate sits on its lower bound
    assert cma.BoundaryHandlerBase([lo, hi]).has_bounds()
    assert not cma.BoundaryHandlerBase(None).has_bounds()
    assert not cma.BoundaryHandlerBase([None, None]).has_bounds()
    assert not cma.BoundaryHandlerBase([[-np.inf], [np.inf]]).has_bounds()


def test_nonparametric_infer_accepts_range_dims():
    """``infer(range(3, 5), range(3), x)``, the Python 2 idiom of explauto's context tutorials."""
    from explauto.utils.config import make_configuration

    conf = make_configuration([0, 0, 0], [1, 1, 1], [0, 0], [1, 1])
    model = NonParametric(conf, fwd="NN", inv="NN", sigma_explo_ratio=0.0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        m = rng.random(3)
        model.update(m, m[:2] * 0.5)
    x = np.array([0.25, 0.25])
    assert np.array_equal(model.infer(range(3, 5), range(3), x), model.infer([3, 4], [0, 1, 2], x))
    m = np.full(3, 0.5)
    assert np.array_equal(model.infer(range(3), (3, 4), m), model.infer([0, 1, 2], [3, 4], m))
    assert np.array_equal(model.infer(np.arange(3), np.array([3, 4]), m), model.infer([0, 1, 2], [3, 4], m))
