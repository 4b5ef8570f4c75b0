"""A minimal third-party plugin, used to test the registration mechanism."""

import numpy as np
from explauto import Environment
from explauto.interest_model.random import RandomInterest
from explauto.sensorimotor_model.non_parametric import NonParametric
from explauto.utils import bounds_min_max

from explauto_bimanual.registration import register_environment, register_interest_model, register_sensorimotor_model


class Toy2D(Environment):
    """s = gain * m, on [-1, 1]^2."""

    use_process = True

    def __init__(self, m_mins, m_maxs, s_mins, s_maxs, gain):
        Environment.__init__(self, m_mins, m_maxs, s_mins, s_maxs)
        self.gain = gain

    def compute_motor_command(self, m):
        return bounds_min_max(m, self.conf.m_mins, self.conf.m_maxs)

    def compute_sensori_effect(self, m):
        return self.gain * np.asarray(m)


class ToyNN(NonParametric):
    pass


class ToyRandom(RandomInterest):
    pass


CONFIGURATIONS = {"default": dict(m_mins=[-1, -1], m_maxs=[1, 1], s_mins=[-2, -2], s_maxs=[2, 2], gain=2.0)}
SM_CONFIGURATIONS = {"default": {"fwd": "NN", "inv": "NN", "sigma_explo_ratio": 0.05}}
IM_CONFIGURATIONS = {"default": {}}


def testcases(config_name, n_samples=10):
    return np.linspace(-1.5, 1.5, 2 * n_samples).reshape(n_samples, 2)


def register():
    register_environment("toy2d", Toy2D, CONFIGURATIONS, testcases)
    register_sensorimotor_model("toy_nn", ToyNN, SM_CONFIGURATIONS)
    register_interest_model("toy_random", ToyRandom, IM_CONFIGURATIONS)
