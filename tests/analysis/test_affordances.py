"""Affordance gradients against ground truth: the same pushes executed on a snapshot of the world."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from explauto_bimanual import affordances as A  # noqa: E402
from explauto_bimanual.environments import BimanualTorso, MobilePusher, make_object  # noqa: E402
from explauto_bimanual.experiments import EventLearner  # noqa: E402
from explauto_bimanual.experiments.event_based import pusher_play  # noqa: E402
from explauto_bimanual.sensorimotor_models import BimanualMap, TwoSIPMap  # noqa: E402

POSE = (0.0, 1.3, 0.0)


@pytest.fixture(scope="module", params=["box", "circle"])
def pusher_maps(request):
    robot = MobilePusher(obj=request.param)
    learner = EventLearner(3, targets=(1, 2), two_point=(1, 2), n_neighbors=3, random_state=0)
    pusher_play(robot, learner, 300, np.random.default_rng(0))
    return robot, learner


def test_probe_ground_truth_is_physical():
    """Pushing a circle through its centre moves it along the push, from every direction."""
    robot = MobilePusher(obj="circle")
    probe = A.probe_gradient(robot, POSE, n_directions=12)
    push = -A._unit(probe.directions)
    assert np.isfinite(probe.effect).all()
    assert A.direction_agreement(push, probe.effect) > 0.98
    assert np.all(np.linalg.norm(probe.effect, axis=1) > 0.02)


def test_probe_leaves_the_robot_as_it_was():
    robot = BimanualTorso(obj="box")
    robot.goto([0.3, -0.5, -0.4, -0.3, 0.5, 0.4])
    before = robot.snapshot()
    probe = A.probe_gradient(robot, (0.5, 1.0, 0.0), actuator="right", n_directions=8)
    after = robot.snapshot()
    assert np.array_equal(before.world.poses, after.world.poses)
    # the right hand can push the box from its right side; from behind the box, the arm would cross it
    ok = np.isfinite(probe.effect).all(axis=1)
    assert ok[0] and not ok.all()
    assert probe.effect[0, 0] < 0  # pushed from +x, the box moves towards -x


def test_learned_pusher_ag_matches_executed_pushes(pusher_maps):
    robot, learner = pusher_maps
    f = learner.pairs[(1, 0)]
    probe = A.probe_gradient(robot, POSE, n_directions=12)
    # the map queried with the actuator states the probes produced ...
    assert A.direction_agreement(A.predict_probes(f, probe).effect, probe.effect) > 0.9
    # ... and the AG's own designed queries (incidence at radius 0.6, moving to the centre)
    ag = A.affordance_gradient(f, POSE, n_directions=12, radius=0.6)
    assert A.direction_agreement(ag.effect, probe.effect) > 0.9
    assert ag.effect.shape == (12, 2) and ag.incidence.shape == (12, 2)


def test_certainty_grows_away_from_experience(pusher_maps):
    _, learner = pusher_maps
    f = learner.pairs[(1, 0)]
    near = A.affordance_gradient(f, POSE, n_directions=8)
    far = A.affordance_gradient(f, (3.0, 4.5, 0.0), n_directions=8)
    assert np.all(far.certainty > near.certainty.max())
    assert near.confident(near.certainty.max()).all() and not far.confident(near.certainty.max()).any()


def test_two_point_gradient_reports_rotation(pusher_maps):
    robot, learner = pusher_maps
    spec = robot.world.object_spec
    tp = A.two_point_gradient(learner.two_points[0], POSE, marker=spec.marker, marker_rotates=spec.marker_rotates,
                              radius=0.6, n_directions=12)
    assert tp.rotation.shape == (12,) and np.isfinite(tp.rotation).all()
    assert tp.second_effect.shape == (12, 2)
    if spec.kind == "box":
        assert np.abs(tp.rotation).max() > 0.01  # off-centre pushes turn the box


def test_inverse_gradient_and_motor_equivalence(pusher_maps):
    _, learner = pusher_maps
    f = learner.pairs[(1, 0)]
    inv = A.inverse_gradient(f, POSE, magnitude=0.2, n_directions=8)
    assert inv.incidence.shape == (8, 2)
    # where the inverse says to push, the forward map predicts the wanted motion
    goals = 0.2 * A._unit(inv.directions)
    pred, _ = f.predict(actuator_vel=inv.actuator_velocity, target_pos=np.tile(POSE[:2], (8, 1)),
                        actuator_pos=inv.incidence)
    assert A.direction_agreement(np.asarray(pred).reshape(8, 2), goals) > 0.7
    empty = TwoSIPMap(1, 2)
    eq = A.motor_equivalence({0: f, 2: empty}, POSE, (0.15, 0.0), tolerance=0.1)
    assert [e["actuator"] for e in eq] == [0]  # the map without experience offers nothing
    assert set(eq[0]) >= {"position", "velocity", "predicted", "error", "certainty", "achieves"}


def test_bimanual_gradient_shapes_and_plots():
    bm = BimanualMap(random_state=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        bm.update(actuator_vel=rng.uniform(-0.2, 0.2, 4), target_pos=rng.uniform([-1, 0.5], [1, 2]),
                  target_vel=rng.uniform(-0.2, 0.2, 2), alpha=rng.uniform(-0.3, 0.3))
    positions = np.array([[0.0, 1.0], [0.5, 1.5]])
    bg = A.bimanual_gradient(bm, positions, (0.0, 0.1))
    assert bg["left"].shape == bg["right"].shape == (2, 2) and bg["certainty"].shape == (2,)
    fig, axes = plt.subplots(1, 2)
    A.plot_bimanual_gradient(axes[0], bg, object_spec=make_object("box"))
    with pytest.raises(ValueError, match="positions"):
        A.bimanual_gradient(bm, np.zeros((2, 3)), (0.0, 0.1))
    with pytest.raises(ValueError, match="goal"):
        A.bimanual_gradient(bm, positions, (0.0, np.nan))
    plt.close(fig)


def test_the_bimanual_gradient_is_what_the_map_learned_without_its_exploration_noise():
    # a map learning with the authors' noise (explore mode, as Behaviour-Based Babbling saves it) answers the AG's
    # queries as the same tuples without noise do, and keeps its mode
    rng = np.random.default_rng(1)
    rows = [(rng.uniform(-0.2, 0.2, 4), rng.uniform([-1, 0.5], [1, 2]), rng.uniform(-0.2, 0.2, 2)) for _ in range(50)]
    noisy, plain = BimanualMap(sigma_explo_ratio=0.1, random_state=0), BimanualMap(random_state=0)
    for m in (noisy, plain):
        for hands, pos, vel in rows:
            m.update(actuator_vel=hands, target_pos=pos, target_vel=vel, alpha=0.0)
    positions = np.array([[0.0, 1.0], [0.5, 1.5], [-0.5, 0.8]])
    assert noisy.mode == "explore"
    got, want = A.bimanual_gradient(noisy, positions, (0.0, 0.1)), A.bimanual_gradient(plain, positions, (0.0, 0.1))
    assert noisy.mode == "explore"
    for key in ("left", "right", "certainty"):
        np.testing.assert_array_equal(got[key], want[key])
    _, hands = noisy.inverse(target_pos=positions[0], target_vel=(0.0, 0.1), alpha=0.0)  # explore: noisy
    exact = np.stack([want["left"][0], want["right"][0]])
    _, plain_hands = plain.inverse(target_pos=positions[0], target_vel=(0.0, 0.1), alpha=0.0)
    np.testing.assert_array_equal(np.asarray(plain_hands).reshape(2, 2), exact)  # the layout compared below
    assert not np.array_equal(np.asarray(hands).reshape(2, 2), exact)


def test_plot_gradient(pusher_maps):
    robot, learner = pusher_maps
    ag = A.affordance_gradient(learner.pairs[(1, 0)], POSE, n_directions=8)
    fig, ax = plt.subplots()
    A.plot_gradient(ax, ag, object_spec=robot.world.object_spec, title="t")
    assert ax.get_title() == "t" and len(ax.patches) + len(ax.collections) > 0
    plt.close(fig)


def test_bad_input():
    robot = MobilePusher(obj="box")
    with pytest.raises(ValueError, match="actuator"):
        A.probe_gradient(robot, POSE, actuator="foot")
    with pytest.raises(ValueError, match="n_directions"):
        A.probe_gradient(robot, POSE, n_directions=0)
    f = TwoSIPMap(1, 0)
    with pytest.raises(ValueError, match="radius"):
        A.affordance_gradient(f, POSE, radius=-1)
    with pytest.raises(ValueError, match="object_pose"):
        A.affordance_gradient(f, (np.nan, 1.0))
    with pytest.raises(ValueError, match="Unknown SIP 'hand'"):
        robot.sensor.index("hand")
    assert BimanualTorso(obj="box").sensor.index("object_centre") == 6
