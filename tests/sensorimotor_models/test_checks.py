"""The conformance checker, run on context_nn and on explauto's own nearest_neighbor."""

import pytest
from explauto import SensorimotorModel
from explauto.utils.config import make_configuration

from explauto_bimanual.sensorimotor_models.checks import CHECKS, check_sensorimotor_model

CONFS = {
    "6m4s": make_configuration([-1.0] * 6, [1.0] * 6, [-2.0] * 4, [2.0] * 4),
    "3m2s": make_configuration([-1.0, -2.0, 0.0], [1.0, 0.0, 3.0], [-1.0, -1.0], [1.0, 2.0]),
}
MODELS = [("context_nn", "default"), ("context_nn", "exact"), ("context_nn", "normalized"),
          ("nearest_neighbor", "default"), ("nearest_neighbor", "exact")]


@pytest.mark.parametrize("conf", sorted(CONFS))
@pytest.mark.parametrize("name, config", MODELS)
@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_conformance(name, config, conf, check):
    c = CONFS[conf]
    check(lambda: SensorimotorModel.from_configuration(c, name, config))


def test_check_sensorimotor_model_entry_point():
    c = CONFS["3m2s"]
    assert check_sensorimotor_model(lambda: SensorimotorModel.from_configuration(c, "context_nn"))
    with pytest.raises(TypeError, match="'factory'"):
        check_sensorimotor_model(3)


def test_checks_catch_a_broken_model():
    c = CONFS["3m2s"]

    class Broken(SensorimotorModel):
        def __init__(self, conf):
            SensorimotorModel.__init__(self, conf)

        def infer(self, in_dims, out_dims, x):
            return [0.0] * len(out_dims)

        def update(self, m, s):
            pass

    with pytest.raises(AssertionError):
        check_sensorimotor_model(lambda: Broken(c))


def test_checks_leave_numpy_global_generator_as_it_was():
    """The checks seed numpy's global generator (explauto's models draw from it) and put it back afterwards."""
    import numpy as np

    c = CONFS["3m2s"]
    np.random.seed(123)
    expected = np.random.random(3)
    np.random.seed(123)
    check_sensorimotor_model(lambda: SensorimotorModel.from_configuration(c, "nearest_neighbor"))
    np.testing.assert_array_equal(np.random.random(3), expected)
