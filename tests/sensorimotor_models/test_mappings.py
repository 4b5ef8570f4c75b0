"""The named mappings: layouts, forward/inverse/certainty in SIP terms, real data, persistence."""

import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso, BimanualTorsoEnvironment
from explauto_bimanual.sensorimotor_models import (
    AbsoluteMap,
    BimanualMap,
    DeltaMotorMap,
    SensoryMap,
    ThreeSIPMap,
    TwoPointMap,
    TwoSIPMap,
)
from explauto_bimanual.sensorimotor_models.mappings import _Map


def test_layouts():
    f = TwoSIPMap(6, 0)
    assert (f.conf.m_ndims, f.conf.s_ndims) == (4, 4)
    assert f.actuators == (0,) and f.targets == (6,)
    g = ThreeSIPMap(6, 0, 3)
    assert (g.conf.m_ndims, g.conf.s_ndims) == (8, 4)
    t = TwoPointMap(0)
    assert (t.conf.m_ndims, t.conf.s_ndims) == (4, 8)
    b = BimanualMap()
    assert (b.conf.m_ndims, b.conf.s_ndims) == (4, 5)
    assert b.rotation and not b.actuator_positions
    with pytest.raises(ValueError, match="distinct"):
        SensoryMap([6], [6])


def test_absolute_map_on_the_robot():
    env = BimanualTorsoEnvironment(random_state=0)
    f = AbsoluteMap(env.conf.m_mins, env.conf.m_maxs, n_sips=2)
    ms = env.random_motors(60)
    ss = np.array([env.update(m) for m in ms])
    for m, s in zip(ms, ss):
        f.update(m, s)
    np.testing.assert_array_equal(f.predict(ms[3]), ss[3])
    np.testing.assert_array_equal(f.inverse(ss[7]), ms[7])
    assert f.certainty(m=ms[3]) == 0.0 and f.certainty(s=ss[7] + 0.1) > 0
    np.testing.assert_array_equal(f.predict(ms[:5]), ss[:5])  # batch
    with pytest.raises(ValueError, match="exactly one"):
        f.certainty()


def test_delta_motor_map_forward_inverse():
    env = BimanualTorsoEnvironment(mode="delta", random_state=1)
    f = DeltaMotorMap(env.conf.m_mins[:6], env.conf.m_maxs[:6], n_sips=2)
    data = []
    for cmd in env.random_motors(80):
        m = env.current_motor_position.copy()
        sds = env.update(cmd, reset=False)
        f.update(m, cmd[6:], sds[:4], sds[4:])
        data.append((m, cmd[6:], sds[:4], sds[4:]))
    m, dm, s, ds = data[10]
    ps, pds = f.predict(m, dm)
    np.testing.assert_array_equal(ps, s)
    np.testing.assert_array_equal(pds, ds)
    np.testing.assert_array_equal(f.inverse(m, s, ds), dm)
    mm, mdm = f.inverse_from_sensory(s, ds)
    np.testing.assert_array_equal(mdm, dm)
    assert f.certainty(m, s=s, ds=ds) == 0.0
    assert f.certainty(m, dm=dm) == 0.0
    t = f.tuples()
    assert set(t) == {"m", "dm", "s", "ds"} and t["dm"].shape == (80, 6)


def test_sensory_map_from_real_pushes():
    # s6 moves when s3 (right hand) pushes it: learn a few tuples from the physics.
    from tests.environments._helpers import place_hand

    f = TwoSIPMap(6, 3, random_state=0)
    for y in (1.2, 1.3, 1.4):
        robot = BimanualTorso(obj="box", object_pose=(0.0, y, 0.0))
        place_hand(robot, 1, (0.75, y))
        robot.reset_sensing()
        for _ in range(4):
            robot.delta([0, 0, 0, 0.6, 0.6, 0.6])
            o = robot.observe()
            f.update(actuator_pos=o.positions[3], actuator_vel=o.velocities[3], target_pos=o.positions[6],
                     target_vel=o.velocities[6])
    assert f.size() == 12
    vel, alpha = f.predict(actuator_vel=[0.0, 0.0], target_pos=[0.0, 1.3], actuator_pos=[0.7, 1.3])
    assert vel.shape == (1, 2) and alpha is None
    pos, act_vel = f.inverse(target_pos=[0.0, 1.3], target_vel=[-0.1, 0.0])
    assert pos.shape == (1, 2) and act_vel.shape == (1, 2)


def test_bimanual_map_inverse_and_batches():
    b = BimanualMap(random_state=0)
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(40):
        vl, vr = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2)
        p6 = rng.uniform(-0.5, 0.5, 2) + [0, 1.3]
        v6 = (vl + vr) / 2
        alpha = float(vr[1] - vl[1])
        b.update(actuator_vel=[vl, vr], target_pos=p6, target_vel=v6, alpha=alpha)
        rows.append((vl, vr, p6, v6, alpha))
    vl, vr, p6, v6, alpha = rows[5]
    pos, vel = b.inverse(target_pos=p6, target_vel=v6, alpha=alpha)
    assert pos is None
    np.testing.assert_array_equal(vel, [vl, vr])
    pred_v, pred_a = b.predict(actuator_vel=[vl, vr], target_pos=p6)
    np.testing.assert_array_equal(pred_v[0], v6)
    assert pred_a == alpha
    # 16 goal directions at once (the original's evaluation set)
    angles = np.arange(16) * np.pi / 8
    goals = 0.2 * np.stack([np.cos(angles), np.sin(angles)], 1)
    _, vels = b.inverse(target_pos=[0.0, 1.3], target_vel=goals, alpha=np.zeros(16))
    assert vels.shape == (16, 2, 2)
    cert = b.inverse_certainty(target_pos=[0.0, 1.3], target_vel=goals, alpha=np.zeros(16))
    assert cert.shape == (16,) and np.all(cert > 0)
    with pytest.raises(ValueError, match="alpha"):
        b.inverse(target_pos=p6, target_vel=v6)


def test_threshold_updates_and_prediction_error():
    f = TwoSIPMap(6, 0, update_threshold=0.05)
    args = dict(actuator_pos=[0.5, 1.0], actuator_vel=[-0.3, 0.0], target_pos=[0.0, 1.0], target_vel=[-0.2, 0.0])
    assert f.update(**args)
    assert not f.update(**args)  # no prediction error
    assert f.prediction_error(**args) == 0.0
    assert f.update(**dict(args, target_vel=[-0.25, 0.1]))


@pytest.mark.parametrize("factory", [lambda: TwoPointMap(0), lambda: DeltaMotorMap([-1] * 3, [1] * 3, 1),
                                     lambda: AbsoluteMap([-1] * 3, [1] * 3, 1), BimanualMap])
def test_save_load_round_trip(factory, tmp_path):
    f = factory()
    rng = np.random.default_rng(0)
    for _ in range(15):
        f.model.update(f.conf.m_mins + f.conf.m_ranges * rng.random(f.conf.m_ndims),
                       f.conf.s_mins + f.conf.s_ranges * rng.random(f.conf.s_ndims))
    path = tmp_path / "map.npz"
    f.save(path)
    g = _Map.load(path)
    assert type(g) is type(f) and g.size() == 15
    for name, arr in f.tuples().items():
        np.testing.assert_array_equal(g.tuples()[name], arr)
    assert g._init_args() == f._init_args()
    with pytest.raises(ValueError, match="not a"):
        AbsoluteMap.load(path) if not isinstance(f, AbsoluteMap) else DeltaMotorMap.load(path)


def test_bad_inputs():
    f = TwoSIPMap(6, 0)
    with pytest.raises(ValueError, match="expected 2 values"):
        f.update(actuator_pos=[0.5, 1.0, 2.0], actuator_vel=[0, 0], target_pos=[0, 1], target_vel=[0, 0])
    with pytest.raises(ValueError, match="'inputs' parameter"):
        f.update(actuator_pos=[np.nan, 1.0], actuator_vel=[0, 0], target_pos=[0, 1], target_vel=[0, 0])
    with pytest.raises(ValueError, match="actuator_pos"):
        f.update(actuator_vel=[0, 0], target_pos=[0, 1], target_vel=[0, 0])
    assert f.size() == 0


def test_input_blocks_stack_alike_on_both_paths():
    # single blocks take the fast path; a batch, or anything it cannot vouch for, takes the validating one
    from explauto_bimanual.sensorimotor_models.layout import _stack_checked, _stack_single, stack_blocks

    blocks = [np.array([1.0, 2.0]), [3, 4], np.float32([5, 6]), np.array([[7.0], [8.0]]), 9.0]
    single = stack_blocks(blocks, [2, 2, 2, 2, 1], "X")
    np.testing.assert_array_equal(single, np.arange(1.0, 10.0))
    assert single.dtype == np.float64
    fast = _stack_single(blocks, [2, 2, 2, 2, 1])
    plain = _stack_checked(blocks, [2, 2, 2, 2, 1], "X")
    assert fast is not None and fast.dtype == plain.dtype and fast.tobytes() == plain.tobytes()
    batch = stack_blocks([np.array([1.0, 2.0]), np.array([[3.0, 4.0], [5.0, 6.0]])], [2, 2], "X")
    np.testing.assert_array_equal(batch, [[1, 2, 3, 4], [1, 2, 5, 6]])
    for bad, exc in (([np.array([1.0, np.nan]), [3, 4]], ValueError), ([[1.0, 2.0], [3, np.inf]], ValueError),
                     ([np.zeros(2), "ab"], TypeError), ([np.zeros(2), [[1.0], [2.0, 3.0]]], TypeError),
                     ([np.zeros(3), [3, 4]], ValueError)):
        assert _stack_single(bad, [2, 2]) is None
        with pytest.raises(exc, match="X|'inputs' parameter"):
            stack_blocks(bad, [2, 2], "X")
    a = np.array([1.0, 2.0])
    out = stack_blocks([a, [3.0, 4.0]], [2, 2], "X")
    out[0] = 99.0  # a fresh array: the caller's input is not a view of it
    assert a[0] == 1.0


@pytest.mark.parametrize("value", [1e151, 1e200, -1e300])
@pytest.mark.parametrize("block", ["actuator_pos", "actuator_vel", "target_pos", "target_vel"])
def test_a_huge_value_is_refused_and_the_mapping_keeps_answering(block, value):
    # (the issue: one huge finite value broke a context_nn model for good)
    f = TwoSIPMap(6, 0, random_state=0, update_threshold=0.01)
    kw = dict(actuator_pos=[[0.5, 1.0]], actuator_vel=[[-0.3, 0.0]], target_pos=[[0.0, 1.0]], target_vel=[[-0.2, 0.0]])
    assert f.update(**kw)
    bad = dict(kw, **{block: [[value, 0.0]]})
    with np.errstate(over="ignore"):  # (the paper's error of such an observation overflows to inf)
        with pytest.raises(ValueError, match=r"parameter of ContextNearestNeighbor\.(update|nearest_index) .*within"):
            f.update(**bad)
    assert f.size() == 1
    if block != "target_vel":  # (an output of predict, not an input)
        with pytest.raises(ValueError, match="'x' parameter"):
            f.predict(actuator_pos=bad["actuator_pos"], actuator_vel=bad["actuator_vel"], target_pos=bad["target_pos"])
    velocity, _ = f.predict(actuator_pos=[[0.5, 1.1]], actuator_vel=[[-0.3, 0.0]], target_pos=[[0.0, 1.0]])
    assert velocity.tolist() == [[-0.2, 0.0]]
