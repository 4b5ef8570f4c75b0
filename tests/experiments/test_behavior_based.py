"""Behavior-Based Babbling: the grasp reflex, the bimanual map's learning, options."""

import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso
from explauto_bimanual.experiments import (
    BEHIND_GRASP,
    GRASP_DISTANCE,
    BehaviorBasedBabbling,
    GraspReflex,
    arm_reacher,
)
from explauto_bimanual.experiments.base import ExperimentConfigError


@pytest.fixture(scope="module")
def reachers():
    probe = BimanualTorso()
    return arm_reacher(probe, "left", 6000, 0), arm_reacher(probe, "right", 6000, 1)


#: Start poses of the reflex test: a 3 x 3 grid over where the study's episodes start.
REFLEX_STARTS = [(x, y) for x in (-0.2, 0.0, 0.2) for y in (1.1, 1.25, 1.4)]


#: The fewest grasps of the 9 start poses the test accepts; measured with either friction: box 8, circle 6,
#: triangle 6-7.
REFLEX_LEAST_GRASPS = {"box": 7, "circle": 5, "triangle": 5}


@pytest.mark.parametrize("friction_mixing", ["box2d", pytest.param("chipmunk", marks=pytest.mark.slow)])
@pytest.mark.parametrize("obj", ["box", "circle", "triangle"])
def test_reflex_reaches_two_hand_contact_from_rest(obj, friction_mixing, reachers):
    # From one pose a grasp is an anecdote: whether both hands touch in the same frame depends on the timing of
    # the contacts, so the test counts grasps over a grid of start poses
    grasps = 0
    for x, y in REFLEX_STARTS:
        robot = BimanualTorso(obj=obj, object_pose=(x, y, 0.0), friction_mixing=friction_mixing)
        reflex = GraspReflex(robot, reachers, ini_far=GRASP_DISTANCE[obj])
        frames, grasped = reflex.run(max_frames=240)
        o = robot.observe()
        if grasped:
            grasps += 1
            assert o.haptics[0] >= 0.85 and o.haptics[3] >= 0.85
        assert np.linalg.norm(robot.object_pose()[:2] - [x, y]) < 0.3  # held, not thrown away
    assert grasps >= REFLEX_LEAST_GRASPS[obj], "two-hand contact from %d of %d start poses" % (grasps,
                                                                                             len(REFLEX_STARTS))


def test_reflex_run_is_its_rule_tracked_frame_by_frame(reachers):
    """The reflex's servo loop moves the world as its rule's targets tracked one control period per command,
    and stops at the same grasp."""
    def per_frame(reflex, max_frames):
        robot, obs, frames = reflex.robot, reflex.robot.glance(), 0
        while frames < max_frames:
            robot.track(reflex.targets(obs, reflex.ini_far), reflex.control_period)
            frames += 1
            obs = robot.glance()
            if frames > reflex.min_frames and reflex.grasped(obs):
                return frames, True
        return frames, reflex.grasped(obs)

    out = {}
    for name in ("run", "per_frame"):
        robot = BimanualTorso(obj="box", object_pose=(0.0, 1.25, 0.0))
        reflex = GraspReflex(robot, reachers, ini_far=GRASP_DISTANCE["box"])
        result = reflex.run(max_frames=240) if name == "run" else per_frame(reflex, 240)
        out[name] = result, robot.snapshot()
    (run, run_state), (ref, ref_state) = out["run"], out["per_frame"]
    assert run == ref and run[1] and run[0] < 240
    assert run_state.equals(ref_state)


def test_reacher_inverse_is_accurate(reachers):
    robot = BimanualTorso()
    q = robot.rest_angles()
    q[:3] = reachers[0].inverse([-0.8, 1.2])
    assert np.linalg.norm(robot.forward_kinematics(q)[0] - [-0.8, 1.2]) < 0.08


@pytest.mark.slow
def test_behavior_based_babbling_learns_the_bimanual_map():
    """Over three seeds (one seed's curve is an anecdote: a trajectory can lose its grasp for a while)."""
    first, last, first_angle, last_angle = [], [], [], []
    for seed in range(3):
        xp = BehaviorBasedBabbling("box", random_state=seed, eval_every=60, pretrain_iterations=1500)
        xp.run(241)
        errors = [float(np.mean(e)) for e in xp.log.eval_errors]
        angles = [float(np.mean(a)) for a in xp.log.logs["eval_angle"]]
        first.append(errors[0])
        last.append(errors[-1])
        first_angle.append(angles[0])
        last_angle.append(angles[-1])
        assert xp.bimanual.size() == 241
        assert xp.log.counts["choice"] == 241
    assert np.mean(last) < 0.75 * np.mean(first)
    # The angle error is the study's measure (Fig. 7d, over seeds at paper scale): at this size it moves either
    # way (the reflex's back-off at firm contact, the authors' rule, leaves it flat here: 1.30 -> 1.32).
    assert all(0.0 <= a <= np.pi for a in first_angle + last_angle)


def test_original_options_run():
    xp = BehaviorBasedBabbling("circle", random_state=1, eval_every=0, pretrain_iterations=100,
                               hand_control="absolute", context="post", arm_mode="joint")
    xp.run(5)
    assert xp.bimanual.size() == 5


def test_bad_parameters():
    with pytest.raises(ValueError, match="'arm_mode' parameter"):
        BehaviorBasedBabbling(arm_mode="three")
    with pytest.raises(ExperimentConfigError, match="delta_maps"):
        BehaviorBasedBabbling(delta_maps={"both": "x.npz"})
    with pytest.raises(ValueError, match="'obj' parameter"):
        BehaviorBasedBabbling("sphere")
    for bad in (-0.1, float("nan"), "0.1"):
        with pytest.raises((ValueError, TypeError), match="'sigma_explo_ratio' parameter of BehaviorBasedBabbling"):
            BehaviorBasedBabbling(sigma_explo_ratio=bad)


@pytest.mark.slow
def test_the_authors_exploration_noise_keeps_the_map_from_repeating_moves_that_let_go():
    """A small box run that, without exploration noise, learns tuples that hardly move the box (its 1-NN inverse
    repeats hand moves that let go of it: 0.009 per tuple) learns to move it with the authors' noise (0.098)."""
    moved = {}
    for sigma in (0.0, 0.1):
        xp = BehaviorBasedBabbling("box", pretrain_iterations=1200, random_state=0, eval_every=0,
                                   sigma_explo_ratio=sigma, progress=False)
        xp.run(250)
        moved[sigma] = float(np.linalg.norm(xp.bimanual.tuples()["target_vel"], axis=1).mean())
    assert moved[0.0] < 0.03 < moved[0.1]


class _RecordingReacher:
    def __init__(self):
        self.targets = []

    def inverse(self, target):
        self.targets.append(np.asarray(target, dtype=float))
        return np.zeros(3)


@pytest.mark.parametrize("haptic, backs_off", [(0.5, False), (0.84, False), (0.86, True), (0.89, True)])
def test_reflex_backs_off_on_strong_contact(haptic, backs_off):
    """Above the grasp haptic (0.85; our haptic tops out at 0.89) a hand aims 2.5 times farther, as the
    original's h > 0.9 did; the original's own 0.9 could never fire here."""
    from explauto_bimanual.environments.sensing import Observation

    robot = BimanualTorso(obj="box", object_pose=(0.0, 1.2, 0.0))
    left, right = _RecordingReacher(), _RecordingReacher()
    reflex = GraspReflex(robot, (left, right), ini_far=0.35)
    positions = np.zeros((8, 2))
    positions[0], positions[3] = (-0.35, 1.2), (0.35, 1.2)  # both hands at their grasp points: d = 0
    haptics = np.zeros(8)
    haptics[0] = haptic
    obs = Observation(positions, np.zeros((8, 2)), haptics, np.array([0.0, 1.2, 0.0]), (), robot.sip_names)
    reflex.targets(obs, 0.35)
    expected = 0.0 - 0.35 * (2.5 if backs_off else 1.0)
    assert left.targets[-1] == pytest.approx([expected, 1.2])
    assert right.targets[-1] == pytest.approx([0.35, 1.2])  # the other hand (no contact) is unchanged
    assert GraspReflex(robot, (left, right), backoff_haptic=0.95).backoff_haptic == 0.95
    with pytest.raises(ValueError, match="backoff_haptic"):
        GraspReflex(robot, (left, right), backoff_haptic=1.5)


# ---------------------------------------------------------------------- the reflex's placement
def _observation(robot, centre, left, right, h_left=0.0, h_right=0.0):
    from explauto_bimanual.environments.sensing import Observation

    positions = np.zeros((8, 2))
    positions[0], positions[3] = left, right
    haptics = np.zeros(8)
    haptics[0], haptics[3] = h_left, h_right
    return Observation(positions, np.zeros((8, 2)), haptics, np.array([*centre, 0.0]), (), robot.sip_names)


def _authors_rule(c, p, h, sign, ini_far, backoff=0.85):
    """The authors' side reflex, written out here independently of GraspReflex."""
    d = min(float(np.hypot(*(np.asarray(p) - (c[0] + sign * ini_far, c[1])))), 2.0) / 1.9
    ini = ini_far * (2.5 if h > backoff else 1.0)
    if d < 0.1 and h < 0.05:
        ini -= 2 * d
    return np.array([c[0] + sign * (ini + d), c[1]])


def test_sides_targets_are_the_authors_rule():
    robot = BimanualTorso(obj="box", object_pose=(0.0, 1.2, 0.0))
    rng = np.random.default_rng(3)
    left, right = _RecordingReacher(), _RecordingReacher()
    default = GraspReflex(robot, (left, right), ini_far=0.35)
    explicit = GraspReflex(robot, (_RecordingReacher(), _RecordingReacher()), ini_far=0.35, placement="sides")
    for _ in range(40):
        c = rng.uniform([-0.3, 0.9], [0.3, 1.5])
        p_l, p_r = c + rng.uniform(-0.6, 0.6, 2), c + rng.uniform(-0.6, 0.6, 2)
        h_l, h_r = rng.choice([0.0, 0.03, 0.5, 0.89], 2)
        obs = _observation(robot, c, p_l, p_r, h_l, h_r)
        default.targets(obs, 0.35)
        explicit.targets(obs, 0.35)
        np.testing.assert_allclose(left.targets[-1], _authors_rule(c, p_l, h_l, -1.0, 0.35))
        np.testing.assert_allclose(right.targets[-1], _authors_rule(c, p_r, h_r, 1.0, 0.35))
        np.testing.assert_array_equal(explicit.reachers[0].targets[-1], left.targets[-1])
        np.testing.assert_array_equal(explicit.reachers[1].targets[-1], right.targets[-1])


@pytest.mark.parametrize("where", ["at rest", "under their points", "touching", "beside the object"])
def test_behind_targets_are_below_the_centre_and_either_side_of_it(where):
    robot = BimanualTorso(obj="box", object_pose=(0.1, 1.3, 0.0))
    left, right = _RecordingReacher(), _RecordingReacher()
    reflex = GraspReflex(robot, (left, right), ini_far=0.41, placement="behind", spread=0.245)
    c = np.array([0.1, 1.3])
    hands = {"at rest": ((-2.13, 0.56), (2.13, 0.56)),
             "under their points": ((0.1 - 0.245, 1.3 - 0.5), (0.1 + 0.245, 1.3 - 0.5)),
             "touching": ((0.1 - 0.245, 1.3 - 0.41), (0.1 + 0.245, 1.3 - 0.41)),
             "beside the object": ((0.1 - 0.5, 1.3), (0.1 + 0.5, 1.3))}[where]
    h = 0.89 if where == "touching" else 0.0
    reflex.targets(_observation(robot, c, *hands, h, h), 0.41)
    t_l, t_r = left.targets[-1], right.targets[-1]
    assert t_l[1] < c[1] - 0.41 + 1e-9 and t_r[1] < c[1] - 0.41 + 1e-9  # at or below the near face's resting line
    assert t_l[0] == pytest.approx(c[0] - 0.245) and t_r[0] == pytest.approx(c[0] + 0.245)
    if where in ("at rest", "beside the object"):  # not under its point yet: in under the object first
        assert t_l[1] == pytest.approx(c[1] - 0.41 - reflex.clearance)
    if where == "touching":  # firm contact: back off towards the torso
        assert t_l[1] == pytest.approx(c[1] - 2.5 * 0.41)


def test_behind_close_hand_aims_at_its_resting_point():
    """No hand on the far side to press against: a close, untouching hand aims at its point, not into the object."""
    robot = BimanualTorso(obj="box", object_pose=(0.0, 1.2, 0.0))
    left, right = _RecordingReacher(), _RecordingReacher()
    reflex = GraspReflex(robot, (left, right), ini_far=0.41, placement="behind", spread=0.245)
    reflex.targets(_observation(robot, (0.0, 1.2), (-0.245, 1.2 - 0.41 - 0.1), (0.245, 1.2 - 0.41 - 0.05)), 0.41)
    assert left.targets[-1] == pytest.approx([-0.245, 1.2 - 0.41])
    assert right.targets[-1] == pytest.approx([0.245, 1.2 - 0.41])


def test_behind_reflex_reaches_two_hand_contact_below_the_object_from_rest():
    """At the babbling's centre (0, 1.2); farther out (y 1.3-1.5) an arm is often blocked on the box before
    its hand touches (see benchmarks/reflex_placement.py for the rates)."""
    probe = BimanualTorso()
    reachers = arm_reacher(probe, "left", 6000, 0), arm_reacher(probe, "right", 6000, 1)
    robot = BimanualTorso(obj="box", object_pose=(0.0, 1.2, 0.0))
    reflex = GraspReflex(robot, reachers, ini_far=BEHIND_GRASP["box"][0], placement="behind",
                         spread=BEHIND_GRASP["box"][1])
    _, grasped = reflex.run(max_frames=240)
    o = robot.observe()
    pose = robot.object_pose()
    assert grasped
    assert o.positions[0][0] < pose[0] < o.positions[3][0]
    assert o.positions[0][1] < pose[1] - 0.2 and o.positions[3][1] < pose[1] - 0.2  # below, not at the sides
    assert np.linalg.norm(pose[:2] - [0.0, 1.2]) < 0.1  # held, not knocked away


def test_reflex_placement_bad_input():
    robot = BimanualTorso(obj="box")
    reachers = (_RecordingReacher(), _RecordingReacher())
    with pytest.raises(ValueError, match=r"'placement' parameter of GraspReflex.*'behind', 'sides'.*'top'"):
        GraspReflex(robot, reachers, placement="top")
    with pytest.raises(ValueError, match="'spread' parameter of GraspReflex is for placement='behind'"):
        GraspReflex(robot, reachers, spread=0.2)
    with pytest.raises(ValueError, match="'clearance' parameter of GraspReflex is for placement='behind'"):
        GraspReflex(robot, reachers, clearance=0.2)
    with pytest.raises(ValueError, match="'spread' parameter"):
        GraspReflex(robot, reachers, placement="behind", spread=-0.1)
    with pytest.raises(ValueError, match="'reflex_placement' parameter of BehaviorBasedBabbling"):
        BehaviorBasedBabbling(reflex_placement="top")
    assert GraspReflex(robot, reachers, ini_far=0.5, placement="behind").spread == pytest.approx(0.3)


def _behind_bbb(**kwargs):
    return BehaviorBasedBabbling("box", reflex_placement="behind", random_state=2, eval_every=0,
                                 pretrain_iterations=40, reacher_samples=1000, trials_per_episode=5, progress=False,
                                 **kwargs)


def test_behind_babbling_is_deterministic_and_learns_tuples():
    a, b = _behind_bbb(), _behind_bbb()
    assert a.reflex.placement == "behind" and (a.reflex.ini_far, a.reflex.spread) == BEHIND_GRASP["box"]
    a.run(12)
    b.run(12)
    assert a.bimanual.size() == 12
    for name, values in a.bimanual.tuples().items():
        np.testing.assert_array_equal(values, b.bimanual.tuples()[name], err_msg=name)
    np.testing.assert_array_equal(a.robot.joint_angles(), b.robot.joint_angles())
    for k, m in a.delta_models.items():
        np.testing.assert_array_equal(m.tuples()[0], b.delta_models[k].tuples()[0], err_msg=k)


def test_behind_placement_survives_checkpoint_and_resume(tmp_path):
    from explauto_bimanual.experiments import BimanualExperiment

    plain = _behind_bbb()
    plain.run(15)
    checkpointed = _behind_bbb(checkpoint_dir=tmp_path / "run", checkpoint_every=5)
    checkpointed.run(10)
    resumed = BimanualExperiment.resume(tmp_path / "run")
    assert resumed.reflex_placement == "behind" and resumed.reflex.placement == "behind"
    assert (resumed.reflex.ini_far, resumed.reflex.spread) == BEHIND_GRASP["box"]
    assert resumed.current_step == 10
    resumed.run(15)
    for name, values in plain.bimanual.tuples().items():
        np.testing.assert_array_equal(values, resumed.bimanual.tuples()[name], err_msg=name)


def test_reflex_run_bad_input_names_its_parameters(reachers):
    robot = BimanualTorso(obj="box")
    reflex = GraspReflex(robot, reachers)
    before = robot.snapshot()
    with pytest.raises(ValueError, match="'max_frames' parameter of GraspReflex.run"):
        reflex.run(max_frames=-1)
    with pytest.raises(ValueError, match="'ini_far' parameter of GraspReflex.run"):
        reflex.run(ini_far=float("nan"))
    assert robot.snapshot().equals(before)
