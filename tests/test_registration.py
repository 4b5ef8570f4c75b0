"""The registration mechanism: entries reach explauto's registries, conflicts are refused."""

import subprocess
import sys
import textwrap

import explauto.environment
import explauto.interest_model
import explauto.sensorimotor_model
import numpy as np
import pytest
from explauto import Environment
from explauto.experiment import Experiment, make_settings
from explauto.interest_model.random import RandomInterest
from explauto.sensorimotor_model.non_parametric import NonParametric

from explauto_bimanual import registration
from explauto_bimanual.registration import (
    RegistryConflictError,
    register_environment,
    register_interest_model,
    register_sensorimotor_model,
)
from tests import _toy_plugin


@pytest.fixture
def clean_registries():
    saved = [dict(r) for r in (explauto.environment.environments, explauto.sensorimotor_model.sensorimotor_models,
                               explauto.interest_model.interest_models)]
    yield
    for reg, old in zip((explauto.environment.environments, explauto.sensorimotor_model.sensorimotor_models,
                         explauto.interest_model.interest_models), saved):
        reg.clear()
        reg.update(old)


def test_register_and_use_through_explauto_factories(clean_registries):
    _toy_plugin.register()
    env = Environment.from_configuration("toy2d", "default")
    assert isinstance(env, _toy_plugin.Toy2D)
    settings = make_settings("toy2d", "goal", "toy_random", "toy_nn")
    xp = Experiment.from_settings(settings)
    xp.evaluate_at([5, 20], settings.default_testcases)
    xp.run()
    assert len(xp.log.eval_errors) == 2


def test_reregistering_the_same_class_is_idempotent(clean_registries):
    _toy_plugin.register()
    _toy_plugin.register()
    assert explauto.environment.environments["toy2d"][0] is _toy_plugin.Toy2D


def test_name_collision_with_another_class_is_refused(clean_registries):
    class Other(_toy_plugin.Toy2D):
        pass

    with pytest.raises(RegistryConflictError, match="simple_arm.*SimpleArmEnvironment"):
        register_environment("simple_arm", Other, _toy_plugin.CONFIGURATIONS, _toy_plugin.testcases)
    assert explauto.environment.environments["simple_arm"][0].__name__ == "SimpleArmEnvironment"
    with pytest.raises(RegistryConflictError, match="nearest_neighbor"):
        register_sensorimotor_model("nearest_neighbor", _toy_plugin.ToyNN, {"default": {}})
    with pytest.raises(RegistryConflictError, match="discretized_progress"):
        register_interest_model("discretized_progress", _toy_plugin.ToyRandom, {"default": {}})


def test_bad_registrations(clean_registries):
    with pytest.raises(TypeError, match="'cls' parameter of register_environment"):
        register_environment("x", int, {"default": {}}, _toy_plugin.testcases)
    with pytest.raises(ValueError, match="'default' configuration"):
        register_environment("x", _toy_plugin.Toy2D, {"other": {}}, _toy_plugin.testcases)
    with pytest.raises(TypeError, match="'testcases' parameter"):
        register_environment("x", _toy_plugin.Toy2D, _toy_plugin.CONFIGURATIONS, None)
    with pytest.raises(TypeError, match="'name' parameter"):
        register_sensorimotor_model(3, NonParametric, {"default": {}})
    with pytest.raises(TypeError, match="InterestModel subclass"):
        register_interest_model("y", NonParametric, {"default": {}})
    assert "x" not in explauto.environment.environments


def test_package_entries_are_registered():
    for name, (_module, cls, _, _) in registration.ENVIRONMENTS.items():
        assert explauto.environment.environments[name][0].__name__ == cls
    for name, (_module, cls, _) in registration.SENSORIMOTOR_MODELS.items():
        assert explauto.sensorimotor_model.sensorimotor_models[name][0].__name__ == cls
    for name, (_module, cls, _) in registration.INTEREST_MODELS.items():
        assert explauto.interest_model.interest_models[name][0].__name__ == cls


def test_registry_entries_are_picklable():
    import pickle

    for reg in (explauto.environment.environments, explauto.sensorimotor_model.sensorimotor_models,
                explauto.interest_model.interest_models):
        for name in registration.ENVIRONMENTS.keys() | registration.SENSORIMOTOR_MODELS.keys() | \
                registration.INTEREST_MODELS.keys():
            if name in reg:
                pickle.loads(pickle.dumps(reg[name]))


@pytest.mark.parametrize("method", ["fork", "spawn", "forkserver"])
def test_plugin_registrations_reach_pool_children(method, tmp_path):
    # A plugin that registers at import time, imported at the top of the main
    # script, is visible to explauto's ExperimentPool workers under every
    # start method (spawn/forkserver children re-import the main script).
    import os

    script = tmp_path / "run_pool.py"
    script.write_text(textwrap.dedent(
        """
        import multiprocessing as mp
        import explauto_bimanual
        from tests import _toy_plugin
        _toy_plugin.register()
        from explauto import ExperimentPool
        if __name__ == '__main__':
            mp.set_start_method(%r, force=True)
            p = ExperimentPool.from_settings_product([('toy2d', 'default')], ['goal'], [('toy_random', 'default')],
                                                     [('toy_nn', 'default')], evaluate_at=[3, 9], same_testcases=True)
            logs = p.run(processes=1)
            print(len(logs.flatten()[0].eval_errors))
        """ % method
    ))
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=root,
                          env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "2"


def test_toy_models_are_real():
    conf = _toy_plugin.Toy2D(**_toy_plugin.CONFIGURATIONS["default"]).conf
    im = RandomInterest(conf, conf.s_dims)
    assert np.shape(im.sample()) == (2,)
