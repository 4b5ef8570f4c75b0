"""Sensing on synthetic trajectories: velocity formula, clipping, haptics, events, causal context."""

import numpy as np
import pytest

from explauto_bimanual.environments.sensing import SensorConfig, SIPSensor, SIPSpec


def sensor(n=2, **cfg):
    sips = [SIPSpec("a", 0, (0.0, 0.0)), SIPSpec("b", 1, (0.0, 0.0))][:n]
    return SIPSensor(sips, SensorConfig(**cfg))


def poses_line(T, v_per_step, start=(0.0, 0.0), n_bodies=2):
    poses = np.zeros((T, n_bodies, 3))
    t = np.arange(1, T + 1)
    poses[:, 0, 0] = start[0] + v_per_step * t
    poses[:, 0, 1] = start[1]
    poses[:, 1, 0] = 5.0
    return poses


def run(s, poses, contacts=None, start_step=1):
    T = len(poses)
    steps = np.arange(start_step, start_step + T)
    return s.process(steps, poses, contacts if contacts is not None else [np.zeros((0, 2))] * T)


def test_velocity_formula_and_warmup():
    s = sensor()
    traj = run(s, poses_line(20, 0.004))
    v = traj.velocities[:, 0, 0]
    assert np.all(v[:7] == 0.0)  # fewer than 8 samples since reset
    np.testing.assert_allclose(v[7:], 5 * 7 * 0.004)  # gain 5, lag 7 steps: 0.14
    assert np.all(traj.velocities[:, 1] == 0.0)


def test_speed_is_clipped_to_one():
    s = sensor()
    traj = run(s, poses_line(20, 0.1))
    speeds = np.linalg.norm(traj.velocities[:, 0], axis=1)
    assert speeds.max() == pytest.approx(1.0)
    np.testing.assert_allclose(traj.velocities[10, 0], [1.0, 0.0])


def test_velocity_continues_across_blocks():
    a, b = sensor(), sensor()
    poses = poses_line(30, 0.003)
    whole = run(a, poses)
    run(b, poses[:11], start_step=1)
    part = run(b, poses[11:], start_step=12)
    np.testing.assert_allclose(part.velocities, whole.velocities[11:])


def test_rotating_and_world_axes_offsets():
    sips = [SIPSpec("corner", 0, (1.0, 0.0), True), SIPSpec("lateral", 0, (1.0, 0.0), False)]
    s = SIPSensor(sips)
    poses = np.array([[[0.0, 0.0, np.pi / 2]]])
    pos = s.sip_positions(poses)[0]
    np.testing.assert_allclose(pos[0], [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(pos[1], [1.0, 0.0], atol=1e-12)


def test_haptic_contact_and_decay():
    s = sensor()
    T = 12
    poses = np.zeros((T, 2, 3))
    poses[:, 1, 0] = 5.0
    contacts = [np.zeros((0, 2))] * T
    contacts[2] = np.array([[0.1, 0.0], [0.3, 0.0]])  # nearest at 0.1 from SIP a
    traj = run(s, poses, contacts)
    h = traj.haptics[:, 0]
    assert h[0] == 0 and h[1] == 0
    assert h[2] == pytest.approx(1 - 0.1 / 0.5)
    np.testing.assert_allclose(h[3:6], 0.8 / 1.3 ** np.arange(1, 4))
    assert np.all(traj.haptics[:, 1] == 0)  # b is 5 away
    assert np.all((traj.haptics >= 0) & (traj.haptics <= 1))


def test_speed_events_onset_and_stop_with_context():
    s = sensor()
    T = 60
    poses = np.zeros((T, 2, 3))
    poses[:, 1, 0] = 5.0
    x = np.zeros(T)
    x[20:40] = np.cumsum(np.full(20, 0.01))  # moves 0.01/step for 20 steps: |v| = 0.35
    x[40:] = x[39]
    poses[:, 0, 0] = x
    # b moves slowly all along: it is in a's causal context (|v| > 0.01) but never fires.
    poses[:, 1, 1] = np.arange(T) * 0.001
    traj = run(s, poses)
    kinds = [(e.sip, e.kind) for e in traj.events]
    assert kinds == [(0, "speed_up"), (0, "speed_down")]
    up, down = traj.events
    assert up.step == 1 + 23  # first index with |v| >= 0.2: x[23] - x[16] = 0.04
    assert up.context == (1,)
    np.testing.assert_allclose(up.positions, traj.positions[23])
    assert down.step > up.step
    assert not up.positions.flags.writeable


def test_haptic_events_hysteresis():
    s = sensor()
    T = 30
    poses = np.zeros((T, 2, 3))
    poses[:, 1, 0] = 5.0
    contacts = [np.zeros((0, 2))] * T
    for t in range(5, 10):
        contacts[t] = np.array([[0.05, 0.0]])  # h = 0.9
    traj = run(s, poses, contacts)
    assert [(e.sip, e.kind) for e in traj.events] == [(0, "touch"), (0, "release")]
    touch, release = traj.events
    assert touch.step == 6
    # decays 0.9 / 1.3^k below 0.1 after 9 steps
    assert release.step == 6 + 4 + 9


def test_original_configuration_fires_onsets_only():
    s = SIPSensor([SIPSpec("a", 0), SIPSpec("b", 1)], SensorConfig.original(arm_sips=(1,)))
    T = 60
    poses = np.zeros((T, 2, 3))
    x = np.zeros(T)
    x[20:40] = np.cumsum(np.full(20, 0.01))
    x[40:] = x[39]
    poses[:, 0, 0] = x
    poses[:, 1, 0] = 0.2
    contacts = [np.array([[0.2, 0.05]])] * T  # b touches (h = 0.9 > 0.3)
    traj = run(s, poses, contacts)
    events = [e for e in traj.events if e.sip == 0]
    assert [e.kind for e in events] == ["speed_up"]
    assert events[0].context == (1,)


def test_reset_and_state_round_trip():
    s = sensor()
    run(s, poses_line(15, 0.004))
    state = s.get_state()
    a = run(s, poses_line(10, 0.004, start=(0.06, 0.0)), start_step=16)
    s.set_state(state)
    b = run(s, poses_line(10, 0.004, start=(0.06, 0.0)), start_step=16)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    s.reset()
    c = run(s, poses_line(10, 0.004))
    assert np.all(c.velocities[:7] == 0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(velocity_lag=0), "velocity_lag"),
    (dict(haptic_decay=0.5), "haptic_decay"),
    (dict(speed_off=0.5), "speed_off"),
    (dict(event_kinds=("jump",)), "event_kinds"),
    (dict(haptic_on=2.0), "haptic_on"),
])
def test_bad_sensor_config(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SensorConfig(**kwargs)


def test_events_behave_like_the_named_tuple_and_pickle():
    import pickle

    from explauto_bimanual.environments import BimanualTorso
    from explauto_bimanual.environments.sensing import Event

    robot = BimanualTorso(obj="box")
    robot.delta([0.9, -0.5, -0.5, -0.9, 0.5, 0.5])
    events = robot.events
    assert events
    e = events[0]
    step, sip, kind, context, positions, velocities, haptics, object_pose = e  # unpacks like a tuple
    assert len(e) == 8 and e[0] == step == e.step and e[4] is not None and e._fields[4] == "positions"
    np.testing.assert_array_equal(positions, e.positions)
    assert positions.shape == (8, 2) and not positions.flags.writeable  # read-only rows of the sensed block
    np.testing.assert_array_equal(e.haptics, robot.last_trajectory.haptics[e.step - robot.last_trajectory.steps[0]])
    back = pickle.loads(pickle.dumps(e))
    assert (back.step, back.sip, back.kind, back.context) == (e.step, e.sip, e.kind, e.context)
    np.testing.assert_array_equal(back.velocities, e.velocities)
    made = Event(3, 1, "touch", (0,), np.zeros((8, 2)), np.ones((8, 2)), np.zeros(8), None)
    assert made.object_pose is None and made.velocities[0, 0] == 1.0 and "touch" in repr(made)


def test_event_blocks_are_lazy_sequences_sorted_by_step():
    from explauto_bimanual.environments import BimanualTorso
    from explauto_bimanual.environments.sensing import Event, EventBlock

    robot = BimanualTorso(obj="box")
    blocks = []
    robot.add_listener(lambda traj: blocks.append(traj.events))
    for dm in np.random.default_rng(3).uniform(-1, 1, (6, 6)):
        robot.delta(dm)
    block = next(b for b in blocks if isinstance(b, EventBlock) and len(b) > 3)
    assert block._items is None  # nothing made yet
    n = len(block)
    assert bool(block) and n == len(list(block)) and isinstance(block[0], Event)
    keys = [(e.step, e.sip) for e in block]
    assert keys == sorted(keys)
    mid = block[n // 2].step
    tail = block.since(mid)
    assert [(e.step, e.sip, e.kind, e.context) for e in tail] == \
        [(e.step, e.sip, e.kind, e.context) for e in block if e.step >= mid]
    assert block.since(-1) is block and len(block.since(10**9)) == 0
    assert isinstance(robot.events, tuple) and isinstance(robot.observe().events, tuple)
    assert "EventBlock(%d events)" % n == repr(block)


@pytest.mark.parametrize("decay", [1.0, 1.0001, 1.05, 1.3, 2.0])
def test_decay_factors_are_numpys_power_bit_for_bit(decay):
    from explauto_bimanual.environments.sensing import _decay_factors

    rng = np.random.default_rng(3)
    ages = np.concatenate([np.arange(5000.0), rng.integers(0, 10**6, 2000).astype(float), [2840.0, 2841.0, 1e9]])
    for shape in [(len(ages),), (len(ages) // 7, 7)]:
        a = ages[: np.prod(shape)].reshape(shape)
        want = np.power(decay, -a)
        got = _decay_factors(decay, a)
        assert got.shape == want.shape
        assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_a_glance_after_blocks_is_what_process_holds_at_their_end():
    """glance_after over any split of the steps gives the positions, haptics and object pose that one process of
    them all (what the robot does when it syncs), and process over the same split, hold: bit for bit."""
    rng = np.random.default_rng(4)
    T = 40
    poses = np.zeros((T, 2, 3))
    poses[:, 0, :2] = np.cumsum(rng.normal(0, 0.05, (T, 2)), axis=0)
    poses[:, 0, 2] = np.cumsum(rng.normal(0, 0.1, T))
    poses[:, 1, :2] = [0.3, 0.1]
    contacts = [rng.uniform(-0.6, 0.6, (int(rng.integers(0, 3)), 2)) if rng.random() < 0.4 else np.zeros((0, 2))
                for _ in range(T)]
    sips = [SIPSpec("a", 0, (0.2, 0.0), True), SIPSpec("b", 1, (0.0, 0.0)), SIPSpec("c", 0, (0.1, 0.1), False)]
    # decay 1.00001: ages beyond the factor table, where process falls back to np.power
    for decay, start_age in ((1.3, 0.0), (1.00001, 70000.0)):
        cfg = SensorConfig(haptic_decay=decay)
        for cuts in ([], [1], [3, 4, 17], list(range(1, T))):
            whole, processed, glancing = (SIPSensor(sips, cfg, object_body=1) for _ in range(3))
            for sensor_ in (whole, processed, glancing):
                sensor_._hap_value[:] = 0.5
                sensor_._hap_age[:] = start_age
            run(whole, poses, contacts)
            glance = glancing.glance()
            for a, b in zip([0] + cuts, cuts + [T]):
                run(processed, poses[a:b], contacts[a:b], start_step=a + 1)
                glance = glancing.glance_after(glance, poses[a:b], contacts[a:b])
                np.testing.assert_array_equal(glance.positions, processed.positions)
                np.testing.assert_array_equal(glance.haptics, processed.haptics)
                np.testing.assert_array_equal(glance.object_pose, processed.object_pose)
            for got in (glance.positions, glance.haptics, glance.object_pose):
                assert not got.flags.writeable
            np.testing.assert_array_equal(glance.positions, whole.positions)
            np.testing.assert_array_equal(glance.haptics, whole.haptics)
            np.testing.assert_array_equal(glance.hap_age, whole.get_state()["hap_age"])
            assert glancing.get_state()["hap_age"][0] == start_age  # a glance commits nothing
            assert processed.haptics.max() > 0  # the steps had contacts within the radius
    with pytest.raises(ValueError, match="one contact array per pose"):
        glancing.glance_after(glance, poses[:3], contacts[:2])
