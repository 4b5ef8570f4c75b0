"""The compiled kernels (explauto_bimanual._kernels) against the numpy code they replace: equal bit for bit."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from explauto_bimanual import _kernels
from explauto_bimanual.environments import BimanualTorso
from explauto_bimanual.environments.contacts import ContactBlock
from explauto_bimanual.environments.sensing import Observation, SIPSensor, SIPSpec, _haptic_rows
from explauto_bimanual.experiments import GRASP_DISTANCE, GraspReflex, arm_reacher
from explauto_bimanual.sensorimotor_models import AbsoluteMap

needs_numba = pytest.mark.skipif(not _kernels.AVAILABLE, reason="numba is not installed")


@pytest.fixture
def calls(monkeypatch):
    """Counts of the kernels' calls (and of the reflex kernel's True answers) while a test runs."""
    counts = {"glance_state": 0, "reflex_targets": 0, "reflex_targets_true": 0}
    for name in ("glance_state", "reflex_targets"):
        original = getattr(_kernels, name)

        def counted(*args, _original=original, _name=name):
            counts[_name] += 1
            out = _original(*args)
            if _name == "reflex_targets" and out:
                counts["reflex_targets_true"] += 1
            return out
        monkeypatch.setattr(_kernels, name, counted)
    return counts


@pytest.fixture
def kernels():
    """Switch the kernels on or off inside a test (``kernels(flag)``); the setting is restored after it."""
    previous = _kernels.ENABLED
    yield _kernels.set_enabled
    _kernels.set_enabled(previous)


def _sensor(rng, n_bodies):
    sips = [SIPSpec("s%d" % i, int(rng.integers(n_bodies)), tuple(rng.uniform(-0.5, 0.5, 2)), bool(rng.random() < 0.7))
            for i in range(int(rng.integers(1, 9)))]
    return SIPSensor(sips)


@needs_numba
@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_steps=st.integers(1, 5), n_bodies=st.integers(1, 6))
def test_glance_state_is_the_numpy_code(seed, n_steps, n_bodies):
    rng = np.random.default_rng(seed)
    sensor = _sensor(rng, n_bodies)
    n = sensor.n_sips
    poses = np.concatenate([rng.uniform(-2, 2, (n_steps, n_bodies, 2)),
                            rng.uniform(-7, 7, (n_steps, n_bodies, 1))], axis=2)
    pos = sensor.sip_positions(poses)
    # contacts: near the SIPs (inside and outside the haptic radius), none at some steps, several at others
    steps = []
    for t in range(n_steps):
        k = int(rng.integers(0, 4))
        near = pos[t, rng.integers(n, size=k)] + rng.normal(0, 0.4, (k, 2))
        steps.append(near if rng.random() < 0.8 else np.zeros((0, 2)))
    block = ContactBlock.from_arrays(steps)
    value0, age0 = rng.uniform(0, 1, n), rng.integers(0, 30, n).astype(float)
    radius = sensor.config.haptic_radius
    got = _kernels.glance_state(poses, sensor._bodies, sensor._rotates, sensor._offsets, block.points,
                                block.step_index, value0, age0, radius)
    values, ages = _haptic_rows(value0, age0, pos, block, radius)
    for a, b in zip(got, (pos[-1], values[-1], ages[-1])):
        assert a.dtype == b.dtype and np.array_equal(a, b)


def _map(rng, n, duplicates):
    amap = AbsoluteMap([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], n_sips=1, random_state=0)
    s = rng.uniform(-1, 1, (n, 2)) + [0.0, 1.2]
    if duplicates:  # equal end-effector positions with other joints: the lowest index must answer
        s[rng.integers(n, size=n // 3)] = s[0]
    for row in s:
        amap.update(rng.uniform(-1, 1, 3), row)
    amap.mode = "exploit"
    return amap


@needs_numba
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 300), duplicates=st.booleans())
def test_the_kernels_nearest_row_is_the_maps_inverse(seed, n, duplicates):
    rng = np.random.default_rng(seed)
    amap = _map(rng, n, duplicates)
    rows, s_cols, m_cols, bound = amap.inverse_lookup()
    stored = rows[rng.integers(n, size=5)][:, s_cols]
    queries = np.vstack([rng.uniform(-1.5, 1.5, (20, 2)) + [0.0, 1.2], stored,  # on stored (maybe tied) points
                         stored + np.spacing(stored)])  # an ulp beside them
    for q in queries:
        r = _kernels._nearest_c(rows, s_cols[0], s_cols[1], q[0], q[1])
        assert np.array_equal(rows[r, m_cols], amap.inverse(q))


@needs_numba
def test_squares_apart_whose_roots_tie_go_to_the_lower_index():
    """Row 0 is farther in square (1 + 2^-52) than row 1 (1.0), but both square roots are 1.0: NNStore's distance
    ties, and the lower index answers (a plain argmin of the squares would answer row 1)."""
    amap = AbsoluteMap([-1.0] * 3, [1.0] * 3, n_sips=1, position_bounds=((-2.0, -2.0), (2.0, 2.0)))
    amap.update([0.1, 0.1, 0.1], [1.0, np.sqrt(1.5) * 2 ** -26.5])
    amap.update([0.2, 0.2, 0.2], [1.0, 0.0])
    amap.mode = "exploit"
    rows, s_cols, m_cols, _ = amap.inverse_lookup()
    d2 = ((rows[:, s_cols] - [0.0, 0.0]) ** 2).sum(axis=1)
    assert d2[0] > d2[1] and np.sqrt(d2[0]) == np.sqrt(d2[1])  # the case itself
    assert _kernels._nearest_c(rows, s_cols[0], s_cols[1], 0.0, 0.0) == 0
    assert np.array_equal(amap.inverse([0.0, 0.0]), [0.1, 0.1, 0.1])


@needs_numba
def test_nan_contacts_count_as_none_at_their_step(kernels):
    """np.minimum propagates NaN: a step with a NaN contact point has no contact for the reference, and so for the
    kernel."""
    sensor = SIPSensor([SIPSpec("a", 0, (0.0, 0.0), True)])
    poses = np.zeros((2, 1, 3))
    block = ContactBlock.from_arrays([np.array([[0.1, 0.0], [np.nan, 0.0]]), np.array([[0.2, 0.0]])])
    got = _kernels.glance_state(poses, sensor._bodies, sensor._rotates, sensor._offsets, block.points,
                                block.step_index, np.zeros(1), np.zeros(1), 0.5)
    values, ages = _haptic_rows(np.zeros(1), np.zeros(1), sensor.sip_positions(poses), block, 0.5)
    assert np.array_equal(got[1], values[-1]) and np.array_equal(got[2], ages[-1])
    block = ContactBlock.from_arrays([np.array([[0.1, 0.0], [np.nan, 0.0]]), np.zeros((0, 2))])
    got = _kernels.glance_state(poses, sensor._bodies, sensor._rotates, sensor._offsets, block.points,
                                block.step_index, np.zeros(1), np.zeros(1), 0.5)
    values, ages = _haptic_rows(np.zeros(1), np.zeros(1), sensor.sip_positions(poses), block, 0.5)
    assert np.array_equal(got[1], values[-1]) and np.array_equal(got[2], ages[-1]) and got[1][0] == 0.0


@needs_numba
def test_glance_after_leaves_other_inputs_to_the_numpy_code(kernels, calls):
    sensor = SIPSensor([SIPSpec("a", 0, (0.1, 0.0), True), SIPSpec("b", 1, (0.0, 0.2), False)])
    glance = sensor.glance()
    poses = np.array([[[0.0, 0.0, 0.3], [0.5, 0.1, 0.0]]] * 2)
    contacts = [np.array([[0.1, 0.05]]), np.zeros((0, 2))]
    kernels(True)
    fast = sensor.glance_after(glance, poses, contacts)
    assert calls["glance_state"] == 1
    for other in (poses.astype(np.float32), poses[:, :1]):  # float32 poses; too few bodies (the reference raises)
        kernels(False)
        try:
            ref = sensor.glance_after(glance, other, contacts)
        except IndexError:
            kernels(True)
            with pytest.raises(IndexError):
                sensor.glance_after(glance, other, contacts)
            continue
        kernels(True)
        got = sensor.glance_after(glance, other, contacts)
        assert all(np.array_equal(a, b) for a, b in zip(dataclasses.astuple(got), dataclasses.astuple(ref)))
    assert calls["glance_state"] == 1  # neither went to the kernel
    kernels(False)
    ref = sensor.glance_after(glance, poses, contacts)
    assert all(np.array_equal(a, b) for a, b in zip(dataclasses.astuple(fast), dataclasses.astuple(ref)))


def test_inverse_lookup_only_where_inverse_is_a_plain_nearest_row():
    rng = np.random.default_rng(0)
    amap = _map(rng, 50, False)
    rows, s_cols, m_cols, bound = amap.inverse_lookup()
    assert np.array_equal(rows, amap.model.store.data) and not rows.flags.writeable
    assert s_cols.tolist() == [3, 4] and m_cols.tolist() == [0, 1, 2] and bound > 1e6
    assert AbsoluteMap([-1.0] * 3, [1.0] * 3, n_sips=1).inverse_lookup() is None  # empty
    noisy = AbsoluteMap([-1.0] * 3, [1.0] * 3, n_sips=1, sigma_explo_ratio=0.1)
    noisy.update([0.0, 0.0, 0.0], [0.0, 1.0])
    assert noisy.inverse_lookup() is None  # explore mode adds noise
    noisy.mode = "exploit"
    assert noisy.inverse_lookup() is not None
    for kwargs in ({"n_neighbors": 2}, {"normalize": True}):
        other = AbsoluteMap([-1.0] * 3, [1.0] * 3, n_sips=1, **kwargs)
        other.update([0.0, 0.0, 0.0], [0.0, 1.0])
        other.mode = "exploit"
        assert other.inverse_lookup() is None


@pytest.fixture(scope="module")
def reachers():
    probe = BimanualTorso()
    return arm_reacher(probe, "left", 1500, 0), arm_reacher(probe, "right", 1500, 1)


@needs_numba
@pytest.mark.parametrize("placement", ["sides", "behind"])
def test_reflex_targets_are_the_numpy_rule(placement, reachers, kernels, calls, monkeypatch):
    robot = BimanualTorso(obj="box", object_pose=(0.0, 1.2, 0.0))
    reflex = GraspReflex(robot, reachers, ini_far=0.35, placement=placement)
    asked = []  # the targets the numpy rule asks its reachers for
    for reacher in reachers:
        def inverse(target, _inverse=reacher.inverse):
            asked.append(np.array(target, dtype=float))
            return _inverse(target)
        monkeypatch.setattr(reacher, "inverse", inverse)
    rng = np.random.default_rng(5)
    for _ in range(300):
        c = rng.uniform([-0.4, 0.8], [0.4, 1.6])
        positions = c + rng.uniform(-0.8, 0.8, (8, 2))
        if rng.random() < 0.3:  # a hand at its resting point: the squeeze and the 'under' branches
            positions[0] = c + ([-0.35, 0.0] if placement == "sides" else [-reflex.spread, -0.35])
            positions[0] += rng.normal(0, 0.03, 2)
        haptics = rng.choice([0.0, 0.03, 0.05, 0.5, 0.85, 0.89], 8)
        obs = Observation(positions, np.zeros((8, 2)), haptics, np.array([*c, 0.3]), (), robot.sip_names)
        joints, ini_far = rng.uniform(-1, 1, 6), float(rng.choice([0.35, 0.6]))
        kernels(True)
        fast = reflex.targets(obs, ini_far, joints)
        chosen = reflex._kernel_targets.copy()
        kernels(False)
        asked.clear()
        assert np.array_equal(fast, reflex.targets(obs, ini_far, joints))
        assert np.array_equal(chosen, np.concatenate(asked))  # the rule's end-effector targets, bit for bit
    assert calls["reflex_targets_true"] == 300


@needs_numba
@pytest.mark.parametrize("obj, placement", [("box", "sides"), ("triangle", "sides"), ("box", "behind")])
def test_a_reflex_run_is_the_same_with_and_without_kernels(obj, placement, reachers, kernels, calls):
    """The whole loop: the same frames, grasp, sensing and world state, step for step."""
    out = {}
    for flag in (True, False):
        kernels(flag)
        robot = BimanualTorso(obj=obj, object_pose=(0.1, 1.25, 0.2))
        reflex = GraspReflex(robot, reachers, ini_far=GRASP_DISTANCE[obj], placement=placement)
        result = reflex.run(max_frames=120)
        trajectory = robot.last_trajectory
        out[flag] = result, robot.snapshot(), trajectory.positions, trajectory.haptics, robot.observe().haptics
        if flag:  # the run with kernels used them at every frame (the rule: all but the last)
            assert calls["reflex_targets_true"] >= result[0] and calls["glance_state"] >= result[0]
    (run_k, state_k, *sensing_k), (run_n, state_n, *sensing_n) = out[True], out[False]
    assert run_k == run_n and run_k[0] > 10
    assert state_k.equals(state_n)
    for a, b in zip(sensing_k, sensing_n):
        assert np.array_equal(a, b)


@needs_numba
def test_what_the_kernels_leave_to_the_numpy_code_fails_as_it_does(reachers, kernels):
    robot = BimanualTorso(obj="box", object_pose=(0.0, 1.2, 0.0))
    reflex = GraspReflex(robot, reachers, ini_far=0.35)
    positions = np.tile([0.0, 1.2], (8, 1))
    errors = {}
    for flag in (True, False):
        kernels(flag)
        bad = Observation(positions, np.zeros((8, 2)), np.zeros(8), np.array([np.nan, 1.2, 0.0]), (),
                          robot.sip_names)
        with pytest.raises(ValueError) as info:
            reflex.targets(bad, 0.35)
        errors[flag] = str(info.value)
        # other shapes and types are not read by the kernel: the numpy code answers (here: the same targets)
        lists = Observation(positions.tolist(), np.zeros((8, 2)), [0.0] * 8, np.array([0.0, 1.2, 0.0]), (),
                            robot.sip_names)
        assert np.array_equal(reflex.targets(lists, 0.35), reflex.targets(
            Observation(positions, np.zeros((8, 2)), np.zeros(8), np.array([0.0, 1.2, 0.0]), (), robot.sip_names),
            0.35))
    assert errors[True] == errors[False]


@needs_numba
def test_set_enabled_returns_the_previous_setting(kernels):
    kernels(True)
    assert kernels(False) == frozenset(_kernels.KERNELS) and _kernels.ENABLED == frozenset()
    assert kernels("glance") == frozenset() and _kernels.ENABLED == {"glance"}
    assert kernels(("glance", "reflex")) == {"glance"} and _kernels.ENABLED == set(_kernels.KERNELS)
    assert kernels(np.False_) == set(_kernels.KERNELS) and kernels(np.True_) == frozenset()
    with pytest.raises(ValueError, match="'kernels'.*Got 'glances'"):
        kernels("glances")
    assert _kernels.ENABLED == set(_kernels.KERNELS)  # unchanged


@pytest.mark.parametrize("value, names", [(None, {"glance", "reflex"}), ("1", {"glance", "reflex"}), ("0", set()),
                                          ("glance", {"glance"}), (" reflex, glance ", {"glance", "reflex"})])
def test_the_environment_variable_names_the_kernels(value, names):
    assert _kernels._from_environment(value) == names


@pytest.mark.parametrize("value, unknown", [("glances,reflex", "glances"), ("0,glance", "0")])
def test_an_unknown_kernel_in_the_environment_variable_is_refused(value, unknown):
    with pytest.raises(ValueError, match="EXPLAUTO_BIMANUAL_KERNELS.*unknown: %s" % unknown):
        _kernels._from_environment(value)


@needs_numba
@pytest.mark.parametrize("kernel", _kernels.KERNELS)
def test_each_kernel_alone_gives_the_same_reflex_run(kernel, reachers, kernels):
    out = {}
    for flag in (kernel, False):
        kernels(flag)
        robot = BimanualTorso(obj="circle", object_pose=(-0.1, 1.3, 0.0))
        reflex = GraspReflex(robot, reachers, ini_far=GRASP_DISTANCE["circle"])
        out[flag] = reflex.run(max_frames=60), robot.snapshot()
    assert out[kernel][0] == out[False][0] and out[kernel][1].equals(out[False][1])
