"""``random_state=None`` draws one seed from numpy's global generator, as documented, for every stochastic object.

So ``numpy.random.seed(...)`` at the top of a script makes a study reproducible,
as with explauto's stock models; an int seed ignores the global generator.
"""

import numpy as np
import pytest

from explauto_bimanual.environments.torso_env import BimanualTorsoEnvironment, MobilePusherEnvironment
from explauto_bimanual.experiments import BehaviorBasedBabbling, ContextGoalBabbling, EventBasedLearning
from explauto_bimanual.interest_models import ContextDiscretizedProgress, ReachabilityMaps
from explauto_bimanual.sensorimotor_models import ContextNearestNeighbor


def _conf(n_m, n_s):
    from explauto.utils.config import make_configuration

    return make_configuration(np.zeros(n_m), np.ones(n_m), np.zeros(n_s), np.ones(n_s))


def _nn(random_state):
    model = ContextNearestNeighbor(_conf(2, 2), sigma_explo_ratio=0.1, random_state=random_state)
    model.update(np.array([0.5, 0.5]), np.array([1.0, 1.0]))
    return np.array([model.inverse_prediction(np.array([1.0, 1.0])) for _ in range(5)])


def _progress(random_state):
    im = ContextDiscretizedProgress(_conf(1, 2), [1, 2], random_state=random_state)
    return np.array([im.sample() for _ in range(5)])


def _reach(random_state):
    maps = ReachabilityMaps(sips=[0], random_state=random_state)
    maps.add(0, [0.0, 1.0])
    maps.add(0, [1.0, 2.0])
    return maps.sample([0], 5)


def _torso_env(random_state):
    return BimanualTorsoEnvironment(random_state=random_state).random_motors(3)


def _pusher_env(random_state):
    return MobilePusherEnvironment(random_state=random_state).random_motors(3)


def _digest(xp):
    """Every model and counter array of an experiment, flattened (the run's learned state)."""
    arrays, _ = xp.get_state()
    return np.concatenate([np.ravel(np.asarray(v, dtype=float)) for k, v in sorted(arrays.items())
                           if np.asarray(v).dtype.kind in "fiub"])


def _cgb(random_state):
    xp = ContextGoalBabbling(random_state=random_state, eval_every=0, n_tests=3, progress=False)
    xp.run(8)
    return _digest(xp)


def _ebl(random_state):
    xp = EventBasedLearning("box", random_state=random_state, eval_every=0, n_tests=2, reacher_samples=200,
                            progress=False)
    xp.run(2)
    return _digest(xp)


def _bbb(random_state):
    xp = BehaviorBasedBabbling("box", random_state=random_state, eval_every=0, pretrain_iterations=20,
                               reacher_samples=200, progress=False)
    xp.run(1)
    return _digest(xp)


def _guided(random_state):
    from types import SimpleNamespace

    from explauto_bimanual.controllers import GuidedController
    from explauto_bimanual.sensorimotor_models import BimanualMap

    bimanual = BimanualMap(random_state=0)
    for i in range(6):
        bimanual.update(actuator_vel=[[0.05 * i, 0.0], [0.0, 0.05]], target_pos=[0.0, 1.2], target_vel=[0.01 * i, 0.0],
                        alpha=0.0)
    controller = GuidedController(n_random=4, random_state=random_state)
    bbb = SimpleNamespace(bimanual=bimanual)  # the candidates read only the bimanual map
    controller.start(bbb)
    return controller.candidates(bbb, np.array([0.0, 1.2, 0.0]), np.array([0.1, 0.0]))


@pytest.fixture(autouse=True)
def _keep_numpys_global_state():
    state = np.random.get_state()
    yield
    np.random.set_state(state)


FACTORIES = {"context_nn": _nn, "context_progress": _progress, "reachability": _reach, "torso_env": _torso_env,
             "pusher_env": _pusher_env, "cgb": _cgb, "ebl": _ebl, "bbb": _bbb, "guided_controller": _guided}


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_none_follows_numpys_global_seed(name):
    make = FACTORIES[name]
    np.random.seed(11)
    a = make(None)
    np.random.seed(11)
    b = make(None)
    np.random.seed(12)
    c = make(None)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_an_int_seed_ignores_the_global_generator(name):
    make = FACTORIES[name]
    np.random.seed(1)
    a = make(3)
    np.random.seed(2)
    b = make(3)
    np.testing.assert_array_equal(a, b)


def test_rng_state_round_trips_through_json_and_refusals_leave_the_generator_unchanged():
    import json

    from explauto_bimanual._validation import check_rng_state, rng_state, set_rng_state

    rng = np.random.default_rng(3)
    state = json.loads(json.dumps(rng_state(rng)))
    expected = rng.random(4)
    set_rng_state(rng, state)
    assert np.array_equal(rng.random(4), expected)
    before = rng_state(rng)
    for bad in (None, [], {"bit_generator": "MT19937"}, {"bit_generator": "PCG64", "state": "x"}):
        with pytest.raises(ValueError, match="'rng' parameter of owner"):
            set_rng_state(rng, bad, "rng", "owner")
        assert rng_state(rng) == before
    assert check_rng_state(state, rng) is state


def test_conformance_checks_leave_numpy_global_generator_alone():
    from explauto.utils.config import make_configuration

    from explauto_bimanual.interest_models import ContextDiscretizedProgress
    from explauto_bimanual.interest_models.checks import check_interest_model

    conf = make_configuration([0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [1.0, 1.0])
    np.random.seed(123)
    expected = np.random.random(3)
    np.random.seed(123)
    check_interest_model(lambda: ContextDiscretizedProgress(conf, conf.s_dims, random_state=0), conf)
    assert np.array_equal(np.random.random(3), expected)
