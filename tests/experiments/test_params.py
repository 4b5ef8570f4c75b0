"""Experiment configurations are read from the constructor's signature (``get_params``), as scikit-learn does."""

import inspect
import json

import numpy as np
import pytest

from explauto_bimanual.experiments import (
    AbsoluteGoalBabbling,
    BehaviorBasedBabbling,
    BimanualExperiment,
    ContextGoalBabbling,
    EventBasedLearning,
    ExperimentConfigError,
)

#: Every registered experiment with small, non-default parameters.
CASES = {
    "cgb": (ContextGoalBabbling, dict(environment_config="delta_left", p_abs=0.25, n_tests=3, eval_every=7,
                                      evaluation="context", error="norm", random_state=3, checkpoint_every=40,
                                      th_error=0.5)),
    "agb": (AbsoluteGoalBabbling, dict(n_tests=3, eval_every=4, error="norm", random_state=2, th_error=0.1)),
    "ebl": (EventBasedLearning, dict(obj="circle", reaches_per_pose=3, targets=(6,), th_error=0.05, n_tests=5,
                                     reacher_samples=300, n_neighbors=2, random_state=4, th_error_stop=0.2)),
    "bbb": (BehaviorBasedBabbling, dict(obj="triangle", pretrain_iterations=5, trials_per_episode=5, goal_limit=0.2,
                                        reacher_samples=300, normalize=False, eval_every=3, authors_eval_every=2,
                                        authors_eval_magnitude=0.15, reflex_placement="behind", random_state=5)),
}


def as_json(value):
    return json.loads(json.dumps(value))


@pytest.fixture(scope="module", params=sorted(CASES))
def experiment(request):
    cls, kwargs = CASES[request.param]
    return cls(progress=False, **kwargs), kwargs


def test_get_params_holds_every_constructor_parameter(experiment):
    xp, kwargs = experiment
    params = xp.get_params()
    signature = inspect.signature(type(xp).__init__).parameters
    assert list(params) == [p for p in list(signature)[1:] if p not in ("progress", "checkpoint_dir")]
    for name, value in kwargs.items():
        assert as_json(params[name]) == as_json(value), name


def test_the_config_round_trips(experiment):
    xp, _ = experiment
    params = xp.get_params()
    again = type(xp)(progress=False, **params)
    assert as_json(again.get_params()) == as_json(params)
    doc = xp._config_document()
    assert doc["class"] == type(xp).__name__ and doc["config"] == as_json(params)
    rebuilt = type(xp)(progress=False, **doc["config"])  # what resume does with config.json
    assert rebuilt._config_document() == doc


class _Toy(BimanualExperiment):
    """The smallest experiment: nothing learned, an error that halves at each evaluation."""

    kind = "toy"

    def __init__(self, size=2, *, rate=0.5, random_state=0, progress=None, checkpoint_dir=None, checkpoint_every=0,
                 th_error=None):
        self.size, self.rate = size, rate
        self._setup_common(_Stub(size), _Stub(size), random_state, progress, checkpoint_dir, checkpoint_every,
                           th_error)


class _Stub:
    """What explauto's ``Experiment`` reads of its environment and agent."""

    def __init__(self, size):
        from explauto.utils.config import make_configuration

        self.conf = make_configuration([0.0] * size, [1.0] * size, [0.0], [1.0])
        self.expl_dims, self.inf_dims = self.conf.s_dims, self.conf.m_dims

    def subscribe(self, topic, observer):
        pass


class _ToyWithMore(_Toy):
    kind = "toy_with_more"

    def __init__(self, size=2, *, rate=0.5, label="new", random_state=0, progress=None, checkpoint_dir=None,
                 checkpoint_every=0, th_error=None):
        super().__init__(size, rate=rate, random_state=random_state, progress=progress, checkpoint_dir=checkpoint_dir,
                         checkpoint_every=checkpoint_every, th_error=th_error)
        self.label = label


def test_a_new_constructor_parameter_appears_without_extra_code():
    assert _Toy(3, rate=0.25).get_params() == dict(size=3, rate=0.25, random_state=0, checkpoint_every=0,
                                                   th_error=None)
    assert _ToyWithMore(label="x").get_params() == dict(size=2, rate=0.5, label="x", random_state=0,
                                                        checkpoint_every=0, th_error=None)


def test_a_folder_written_before_a_parameter_existed_is_the_same_configuration():
    old = {"kind": "toy_with_more", "class": "_ToyWithMore", "config": _Toy().get_params()}
    assert _ToyWithMore._same_document(old, _ToyWithMore()._config_document())
    assert not _ToyWithMore._same_document(old, _ToyWithMore(label="other")._config_document())
    assert not _ToyWithMore._same_document(old, _ToyWithMore(rate=0.1)._config_document())


class _ToyWithLegacy(_ToyWithMore):
    """A parameter whose default is not what the runs saved before it had (they had 'old')."""

    kind = "toy_with_legacy"
    legacy_defaults = {"label": "old"}


def test_a_folder_written_before_a_parameter_with_a_new_default_is_the_old_configuration():
    old = {"kind": "toy_with_legacy", "class": "_ToyWithLegacy", "config": _Toy().get_params()}
    assert not _ToyWithLegacy._same_document(old, _ToyWithLegacy()._config_document())
    assert _ToyWithLegacy._same_document(old, _ToyWithLegacy(label="old")._config_document())


def test_bbb_runs_saved_before_its_exploration_noise_resume_without_it(tmp_path):
    # a run checkpointed before sigma_explo_ratio existed (its config.json lacks it: no noise) resumes as that run
    kw = dict(pretrain_iterations=5, reacher_samples=300, trials_per_episode=3, eval_every=0, random_state=1,
              sigma_explo_ratio=0.0, progress=False)
    assert BehaviorBasedBabbling(**{**kw, "sigma_explo_ratio": 0.1}).bimanual.model.sigma_explo_ratio == 0.1
    whole = BehaviorBasedBabbling(**kw)
    whole.run(8)
    BehaviorBasedBabbling(checkpoint_dir=tmp_path, checkpoint_every=3, **kw).run(7)  # checkpoints at 3 and 6
    doc = json.loads((tmp_path / "config.json").read_text())
    del doc["config"]["sigma_explo_ratio"]
    (tmp_path / "config.json").write_text(json.dumps(doc))
    resumed = BimanualExperiment.resume(tmp_path, progress=False)
    assert resumed.current_step == 6 and resumed.bimanual.model.sigma_explo_ratio == 0.0
    resumed.run(8)  # on to step 8
    np.testing.assert_array_equal(resumed.bimanual.tuples()["actuator_vel"], whole.bimanual.tuples()["actuator_vel"])


def test_parameters_that_are_not_stored_or_not_json_are_named():
    class Forgetful(_Toy):
        def __init__(self, size=2, *, rate=0.5, forgotten=1, random_state=0, progress=None, checkpoint_dir=None,
                     checkpoint_every=0, th_error=None):
            super().__init__(size, rate=rate, random_state=random_state, progress=progress,
                             checkpoint_dir=checkpoint_dir, checkpoint_every=checkpoint_every, th_error=th_error)

    with pytest.raises(AttributeError, match="'forgotten'"):
        Forgetful().get_params()

    class Starred(_Toy):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)

    with pytest.raises(TypeError, match="Starred.__init__ must name each of its parameters"):
        Starred().get_params()
    with pytest.raises(ExperimentConfigError, match="'rate' is array"):
        _Toy(rate=np.array([0.5, 0.25]))._config_document()
