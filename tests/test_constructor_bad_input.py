"""Constructors and setters refuse what the rest of the API refuses, with the parameter's name.

Each case is (what is built or set, the exception, the parameter the message must name).
"""

import numpy as np
import pytest
from explauto.utils.config import make_configuration

from explauto_bimanual.environments import ArmSpec, BimanualTorso, MobilePusher, ObjectSpec, TorsoWorld, make_object
from explauto_bimanual.environments.sensing import SensorConfig
from explauto_bimanual.environments.torso_env import BimanualTorsoEnvironment
from explauto_bimanual.experiments import EventBasedLearning
from explauto_bimanual.experiments.event_based import EventLearner
from explauto_bimanual.interest_models import ContextDiscretizedProgress
from explauto_bimanual.sensorimotor_models import ContextNearestNeighbor


def _conf(n_m=1, n_s=2):
    return make_configuration(np.zeros(n_m), np.ones(n_m), np.zeros(n_s), np.ones(n_s))


def _set_nn_mode(value):
    model = ContextNearestNeighbor(_conf())
    model.mode = value


def _sample_given_context(c, c_dims):
    return ContextDiscretizedProgress(_conf(), [1, 2]).sample_given_context(c, c_dims)


CASES = {
    "object_pose outside the arena": (lambda: BimanualTorso(obj="box", object_pose=(50, 50, 0)), ValueError,
                                      "object_pose"),
    "pusher object_pose outside": (lambda: MobilePusher(object_pose=(0, -5, 0)), ValueError, "object_pose"),
    "tiny link lengths": (lambda: BimanualTorso(body=[1e-300] * 3), ValueError, "body"),
    "huge link lengths": (lambda: BimanualTorso(body=[1e6] * 3), ValueError, "body"),
    "no links": (lambda: BimanualTorso(body=[]), ValueError, "body"),
    "string link lengths": (lambda: BimanualTorso(body=["0.5", "0.5", "0.5"]), TypeError, "body"),
    "ArmSpec tiny link": (lambda: ArmSpec((0.0, 0.0), (1e-9,), (-1.0,), (1.0,)), ValueError, "lengths"),
    "ArmSpec width ratio": (lambda: ArmSpec((0.0, 0.0), (0.5,), (-1.0,), (1.0,), width_ratio=50.0), ValueError,
                            "width_ratio"),
    "unbounded gravity": (lambda: BimanualTorso(gravity=(0.0, -1e300)), ValueError, "gravity"),
    "infinite gravity": (lambda: TorsoWorld(gravity=(0.0, np.inf)), ValueError, "gravity"),
    "pusher radius": (lambda: MobilePusher(radius=1e308), ValueError, "radius"),
    "pusher start outside": (lambda: MobilePusher(start=(100.0, 100.0)), ValueError, "start"),
    "pusher force": (lambda: MobilePusher(max_force=1e300), ValueError, "max_force"),
    "object size": (lambda: make_object("box", 1e300), ValueError, "object_size"),
    "ObjectSpec size": (lambda: ObjectSpec("box", 1e300, (0.0, 0.0)), ValueError, "size"),
    "ObjectSpec kind": (lambda: ObjectSpec("sphere", 0.5, (0.0, 0.0)), ValueError, "kind"),
    "ObjectSpec density": (lambda: ObjectSpec("box", 0.5, (0.0, 0.0), density=-1.0), ValueError, "density"),
    "ObjectSpec marker": (lambda: ObjectSpec("box", 0.5, (50.0, 0.0)), ValueError, "marker"),
    "numeric strings to delta": (lambda: BimanualTorso().delta(["0.5"] * 6), TypeError, "dm"),
    "numeric strings to goto": (lambda: BimanualTorso().goto(["0.5"] * 6), TypeError, "targets"),
    "bytes to set_object_pose": (lambda: BimanualTorso(obj="box").set_object_pose([b"0", 1.3, 0.0]), TypeError,
                                 "pose"),
    "object array": (lambda: BimanualTorso().delta(np.array([object()] * 6)), TypeError, "dm"),
    "c_dims float": (lambda: _sample_given_context([0.5], [0.5]), TypeError, "c_dims"),
    "c_dims bool": (lambda: _sample_given_context([0.5], [True]), TypeError, "c_dims"),
    "c_dims string": (lambda: _sample_given_context([0.5], "0"), TypeError, "c_dims"),
    "c_dims out of range": (lambda: _sample_given_context([0.5], [7]), ValueError, "c_dims"),
    "c_dims set": (lambda: _sample_given_context([0.5], {0}), TypeError, "c_dims"),
    "c_dims 0-d array": (lambda: _sample_given_context([0.5], np.array(0)), TypeError, "c_dims"),
    "expl_dims float": (lambda: ContextDiscretizedProgress(_conf(), [1.5, 2]), TypeError, "expl_dims"),
    "expl_dims empty": (lambda: ContextDiscretizedProgress(_conf(), []), ValueError, "expl_dims"),
    "environment mode": (lambda: BimanualTorsoEnvironment(mode="bogus"), ValueError, "mode"),
    "model mode": (lambda: _set_nn_mode("bogus"), ValueError, "mode"),
    "sensor event kinds": (lambda: SensorConfig(event_kinds=["touched"]), ValueError, "event_kinds"),
    "learner event kinds": (lambda: EventLearner(8, event_kinds=["touched"]), ValueError, "event_kinds"),
    "learner event kinds as a string": (lambda: EventLearner(8, event_kinds="touch"), TypeError, "event_kinds"),
    "experiment event kinds": (lambda: EventBasedLearning("box", event_kinds=["touched"], n_tests=2,
                                                          reacher_samples=100), ValueError, "event_kinds"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_construction_or_setting_is_refused_by_name(case):
    build, error, parameter = CASES[case]
    with pytest.raises(error, match="'%s' parameter" % parameter):
        build()


def test_refused_setters_leave_the_robot_unchanged():
    pusher = MobilePusher()
    before = pusher.world.body_poses()
    with pytest.raises(ValueError, match="'position' parameter"):
        pusher.set_position([100.0, 100.0])
    np.testing.assert_array_equal(pusher.world.body_poses(), before)
    torso = BimanualTorso(obj="triangle")
    before = torso.world.body_poses()
    for bad in ([50.0, 50.0, 0.0], ["0", "1.3", "0"], [np.nan, 1.3, 0.0]):
        with pytest.raises((ValueError, TypeError), match="'pose' parameter"):
            torso.set_object_pose(bad)
    np.testing.assert_array_equal(torso.world.body_poses(), before)
    model = ContextNearestNeighbor(_conf())
    with pytest.raises(ValueError):
        model.mode = "bogus"
    assert model.mode == "explore"


def test_the_documented_numeric_inputs_still_work():
    torso = BimanualTorso(body=(0.7, 0.6, 0.5))
    torso.delta(np.zeros(6, dtype=np.float32))
    torso.delta([0, 0, 0, 0, 0, 0])
    torso.goto(np.zeros(6, dtype=int))
    assert ContextDiscretizedProgress(_conf(), range(1, 3)).sample_given_context([0.5], np.array([0])).shape == (1,)
