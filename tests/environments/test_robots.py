"""The robots: the original's controllers, sensing of pushes, events, snapshots, bad input."""

import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso, ControlConfig, MobilePusher
from explauto_bimanual.environments.sensing import Trajectory
from tests.environments._helpers import ik, place_hand


def test_sip_order_and_names():
    r = BimanualTorso(obj="box")
    assert r.sip_labels == ("s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7")
    assert r.sip_names[:3] == ("left_end_effector", "left_wrist", "left_elbow")
    assert r.sip_names[6:] == ("object_centre", "object_marker")
    pos = r.observe().positions
    # at rest the left end-effector is far left, the right far right; the box corner is its bottom-left
    assert pos[0, 0] < -2 and pos[3, 0] > 2
    np.testing.assert_allclose(pos[6], [0.0, 1.3], atol=1e-6)
    np.testing.assert_allclose(pos[7], [-0.35, 0.95], atol=1e-6)


def test_circle_marker_is_a_world_axes_lateral_point():
    r = BimanualTorso(obj="circle", object_pose=(0.0, 1.5, 1.0))
    np.testing.assert_allclose(r.observe().positions[7], [-0.45, 1.5], atol=1e-9)


def test_goto_reaches_targets():
    r = BimanualTorso()
    target = np.array([0.6, -0.8, -0.5, -0.6, 0.8, 0.5])
    res = r.goto(target)
    assert res.reason in ("converged", "stalled")
    assert res.steps <= 500
    np.testing.assert_allclose(r.joint_angles(), target, atol=0.06)


def test_goto_one_arm_keeps_the_other_still():
    r = BimanualTorso()
    before = r.joint_angles()
    r.goto([0.5, -0.5, -0.3], arm="left")
    after = r.joint_angles()
    np.testing.assert_allclose(after[3:], before[3:], atol=1e-3)
    np.testing.assert_allclose(after[:3], [0.5, -0.5, -0.3], atol=0.06)


def test_goto_max_steps_and_sequential_mode():
    r = BimanualTorso(control_config=ControlConfig(goto_max_steps=30))
    res = r.goto([-1.0, -2.0, -2.0, 1.0, 2.0, 2.0])
    assert res.steps == 30 and res.reason == "max_steps"
    s = BimanualTorso(control_config=ControlConfig(goto_sequential=True))
    res = s.goto([0.6, -0.8, -0.5, -0.6, 0.8, 0.5])
    np.testing.assert_allclose(s.joint_angles(), [0.6, -0.8, -0.5, -0.6, 0.8, 0.5], atol=0.06)


def test_goto_clips_targets_to_joint_limits():
    r = BimanualTorso()
    r.goto([5.0, 5.0, 5.0, -5.0, -5.0, -5.0])
    a = r.joint_angles()
    assert np.all(a <= r.joint_maxs + 0.02) and np.all(a >= r.joint_mins - 0.02)


def test_delta_command_excursion():
    r = BimanualTorso()
    r.goto([0.0, -1.0, -1.0, 0.0, 1.0, 1.0])
    before = r.joint_angles()
    steps = r.world.steps
    r.delta([0.5, 0.5, 0.5, -0.5, -0.5, -0.5])
    assert r.world.steps - steps == 25
    moved = (r.joint_angles() - before) * np.array([1, 1, 1, -1, -1, -1])
    # 12 * 0.5 rad/s for 10 steps of 2 ms: 0.12 rad per joint (at most 0.24 for |dm| = 1). The
    # 40-iteration solver reaches 80-100 % of it through the heavily damped chain; the pivots, solved after
    # the motors (Box2D's order), can carry a distal joint a few per cent further (here the wrists: 1.02, 1.05).
    assert np.all(moved > 0.75 * 0.12) and np.all(moved <= 1.1 * 0.12)
    np.testing.assert_allclose(r.world.motor_speeds(), 0.0)
    precise = BimanualTorso(iterations=400)
    precise.goto([0.0, -1.0, -1.0, 0.0, 1.0, 1.0])
    before = precise.joint_angles()
    precise.delta([0.5, 0.5, 0.5, -0.5, -0.5, -0.5])
    moved = (precise.joint_angles() - before) * np.array([1, 1, 1, -1, -1, -1])
    np.testing.assert_allclose(moved, 0.12, atol=0.005)


def test_delta_is_clipped():
    a, b = BimanualTorso(), BimanualTorso()
    for r in (a, b):
        r.goto([0.0, -1.0, -1.0, 0.0, 1.0, 1.0])
    a.delta([5.0] * 6)
    b.delta([1.0] * 6)
    np.testing.assert_array_equal(a.joint_angles(), b.joint_angles())


def test_rest_exact_and_driven():
    r = BimanualTorso()
    r.goto([0.0, -1.0, -1.0, 0.0, 1.0, 1.0])
    r.rest()
    np.testing.assert_allclose(r.joint_angles(), r.rest_angles(), atol=1e-12)
    r.goto([0.0, -1.0, -1.0, 0.0, 1.0, 1.0])
    res = r.rest(exact=False)
    np.testing.assert_allclose(r.joint_angles(), r.rest_angles(), atol=0.06)
    assert res.steps > 0


def push_setup(obj="box"):
    r = BimanualTorso(obj=obj, object_pose=(0.0, 1.3, 0.0))
    place_hand(r, 1, (0.75, 1.3))
    r.reset_sensing()
    return r


def test_a_push_moves_the_object_and_raises_the_pushing_haptic():
    r = push_setup()
    start = r.object_pose()
    q = r.joint_angles()
    for x in np.linspace(0.7, 0.0, 8):
        q[3:] = ik(r, 1, (x, 1.3), q[3:])
        r.goto(q)
    moved = r.object_pose() - start
    assert moved[0] < -0.1  # pushed to the left
    obs = r.observe()
    assert obs.haptics[3] > 0.5  # right end-effector (s3) touches
    assert obs.haptics[6] > 0.0  # the object centre feels the contact too
    assert obs.haptics[0] == 0.0  # the left hand is far away
    assert r.world.max_penetration() < 0.02


def test_events_fire_on_push_onset_and_stop():
    p = MobilePusher(obj="box", start=(0.0, 0.3))
    p.push((0.0, 4.0), 120)  # drive up into the box for 0.24 s
    p.push((0.0, 0.0), 120)
    traj_events = p.events
    p2 = MobilePusher(obj="box", start=(0.0, 0.3))
    p2.max_pending_steps = 1  # sense after every block: same events
    got = []
    p2.add_listener(lambda traj: got.extend(traj.events))
    p2.push((0.0, 4.0), 120)
    p2.push((0.0, 0.0), 120)
    obj_events = [e for e in got if e.sip == 1]
    kinds = [e.kind for e in obj_events]
    assert "speed_up" in kinds and "speed_down" in kinds
    assert kinds.index("speed_up") < kinds.index("speed_down")
    onset = obj_events[kinds.index("speed_up")]
    assert 0 in onset.context  # the pusher (moving, touching) caused it
    assert onset.haptics[0] > 0
    # touch/release events of the pusher
    assert "touch" in [e.kind for e in got if e.sip == 0]
    assert len(traj_events) > 0  # last command (the stop) has the offset events
    assert all(e.step > 120 for e in traj_events)


def test_same_seed_same_trajectory_and_lazy_sensing_is_exact():
    rng = np.random.default_rng(3)
    cmds = rng.uniform(-1, 1, (30, 6))
    runs = []
    for pending in (10**9, 1):
        r = BimanualTorso(obj="box")
        r.max_pending_steps = pending
        got = []
        r.add_listener(lambda traj, got=got: got.extend(traj.events)) if pending == 1 else None
        r.goto([0.3, -1.0, -1.0, -0.3, 1.0, 1.0])
        for c in cmds:
            r.delta(c)
        obs = r.observe()
        runs.append((r.world.body_poses(), obs.positions, obs.velocities, obs.haptics))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)


def test_snapshot_commands_restore_commands_is_bit_identical():
    r = BimanualTorso(obj="triangle")
    r.goto([0.3, -1.0, -1.0, -0.3, 1.0, 1.0])
    state = r.snapshot()
    cmds = np.random.default_rng(1).uniform(-1, 1, (15, 6))

    def play():
        for c in cmds:
            r.delta(c)
        r.goto([0.0, -0.5, -0.5, 0.0, 0.5, 0.5])
        return r.snapshot(), r.observe()

    s1, o1 = play()
    r.restore(state)
    s2, o2 = play()
    assert s1.equals(s2)
    for name in ("positions", "velocities", "haptics"):
        np.testing.assert_array_equal(getattr(o1, name), getattr(o2, name))
    assert [(e.step, e.sip, e.kind) for e in o1.events] == [(e.step, e.sip, e.kind) for e in o2.events]


def test_robot_state_array_round_trip():
    from explauto_bimanual.environments import RobotState

    r = BimanualTorso(obj="box")
    r.delta([0.2] * 6)
    st = r.snapshot()
    again = RobotState.from_arrays(st.to_arrays())
    assert again.equals(st)


def test_observation_does_not_alias():
    r = BimanualTorso(obj="box")
    r.delta([0.5] * 6)
    o = r.observe()
    o.positions[:] = 99.0
    o.haptics[:] = 99.0
    o2 = r.observe()
    assert not np.any(o2.positions == 99.0) and not np.any(o2.haptics == 99.0)


@pytest.mark.parametrize("bad, exc", [
    ([np.nan] * 6, ValueError), ([np.inf] + [0.0] * 5, ValueError), ([0.0] * 5, ValueError),
    ("abcdef", TypeError), (["a"] * 6, TypeError), ([[0.0] * 6], ValueError),
])
def test_bad_commands_leave_the_robot_unchanged(bad, exc):
    r = BimanualTorso(obj="box")
    r.delta([0.3] * 6)
    before = r.snapshot()
    with pytest.raises(exc, match="'(dm|targets)' parameter"):
        r.delta(bad)
    with pytest.raises(exc, match="'(dm|targets)' parameter"):
        r.goto(bad)
    assert r.snapshot().equals(before)


def test_bad_robot_parameters():
    with pytest.raises(ValueError, match="'body' parameter"):
        BimanualTorso("robot")
    with pytest.raises(ValueError, match="'obj' parameter"):
        BimanualTorso(obj="cube")
    with pytest.raises(ValueError, match="'arm' parameter"):
        BimanualTorso().delta([0.0] * 3, arm="middle")
    with pytest.raises(TypeError, match="'listener'"):
        BimanualTorso().add_listener(3)


def test_long_forearm_body():
    r = BimanualTorso("long_forearm")
    h = BimanualTorso("human")
    assert r.world.arms[0].lengths[1] == pytest.approx(1.5 * h.world.arms[0].lengths[1])
    q = np.array([0.0, -0.5, -0.5, 0.0, 0.5, 0.5])
    r.set_joint_angles(q)
    h.set_joint_angles(q)
    assert np.linalg.norm(r.end_effectors()[0]) > np.linalg.norm(h.end_effectors()[0])


def test_pusher_goto_and_delta():
    p = MobilePusher(obj="box", start=(0.0, 0.3))
    res = p.goto((-1.5, 2.0))
    assert res.reason == "converged"
    np.testing.assert_allclose(p.position(), [-1.5, 2.0], atol=0.02)
    before = p.position()
    p.delta((1.0, 0.0))
    assert p.position()[0] - before[0] == pytest.approx(5.0 * 10 * 0.002, abs=0.02)
    assert p.sip_labels == ("p0", "s1", "s2")


# ---------------------------------------------------------------- position control
def _reference_goto_steps(q_init, poses, world, joints, tgt, cc):
    """The original's errorMinWorldLoop, replayed on the recorded angles: steps taken and reason per arm."""
    a = poses[:, : world.n_joints, 2]
    q = a - np.where(world._has_parent, a[:, world._parent_index], 0.0)
    Q = np.vstack([q_init, q])[:, joints]
    groups = [np.flatnonzero((joints >= sl.start) & (joints < sl.stop)) for sl in world.arm_slices]
    groups = [g for g in groups if len(g)]
    reasons = ["max_steps"] * len(groups)
    moves = np.ones((len(groups), cc.goto_stall_steps))
    for t in range(len(Q)):
        if t > 0:
            for k, g in enumerate(groups):
                moves[k, t % cc.goto_stall_steps] = np.linalg.norm(Q[t, g] - Q[t - 1, g])
                if reasons[k] != "max_steps":
                    continue
                if np.abs(Q[t, g] - tgt[g]).sum() <= cc.goto_tolerance:
                    reasons[k] = "converged"
                elif moves[k].sum() <= cc.goto_stall_tolerance:
                    reasons[k] = "stalled"
            if "max_steps" not in reasons:
                return t, reasons
    return len(Q) - 1, reasons


def test_goto_stops_at_the_first_step_the_settling_rule_allows():
    cc = ControlConfig()
    r = BimanualTorso(obj="box", control_config=cc)
    rng = np.random.default_rng(5)
    seen = set()
    for i in range(12):
        arm = (None, "left", "right")[i % 3]
        joints = r._joints_for(arm, "test")
        tgt = rng.uniform(r.joint_mins[joints], r.joint_maxs[joints])
        q_init = r.joint_angles()
        res = r.goto(tgt, arm=arm)
        traj = r.last_trajectory
        assert len(traj.steps) == res.steps
        steps, reasons = _reference_goto_steps(q_init, traj.body_poses, r.world, joints, tgt, cc)
        assert res.steps == steps
        worst = "max_steps" if "max_steps" in reasons else "stalled" if "stalled" in reasons else "converged"
        assert res.reason == worst
        seen.update(reasons)
    assert {"converged", "stalled"} <= seen


def test_goto_and_track_reach_their_targets_and_give_the_motors_back():
    target = np.array([0.6, -0.8, -0.5, -0.6, 0.8, 0.5])
    r = BimanualTorso()
    res = r.goto(target)
    assert res.reason == "converged" and res.error <= 2 * ControlConfig().goto_tolerance + 1e-12  # two arms
    assert r.world.servos_engaged == ()
    np.testing.assert_array_equal(r.world.motor_speeds(), 0.0)
    r.track(target + 0.1, 120)
    assert r.world.servos_engaged == ()
    np.testing.assert_allclose(r.joint_angles(), target + 0.1, atol=0.05)  # (P-control: K = 7 on joint 0)


def test_a_listener_snapshotting_during_goto_is_safe():
    r = BimanualTorso(obj="box")  # listeners see each command block inside goto, servos still engaged
    snaps = []
    r.add_listener(lambda traj: snaps.append(r.snapshot()))
    res = r.goto([0.6, -0.8, -0.5, -0.6, 0.8, 0.5])
    assert snaps and res.steps > 0 and r.world.servos_engaged == ()
    r.restore(snaps[0])
    r.goto([0.5, -0.5, -0.3, -0.5, 0.5, 0.3])


def test_the_glance_is_the_observation_and_leaves_sensing_lazy():
    """The grasp reflex's per-frame glance equals observe() at every frame, and processes nothing."""
    r, ref = BimanualTorso(obj="box"), BimanualTorso(obj="box")
    q = np.array([0.6, -1.2, -1.0, -0.6, 1.2, 1.0])
    for robot in (r, ref):
        robot.goto([0.3, -1.0, -1.0, -0.3, 1.0, 1.0])
    touched = False
    for frame in range(60):
        target = q + 0.4 * np.sin(0.1 * frame)
        r.track(target, 2)
        ref.track(target, 2)
        glance = r.glance()
        assert r._pending  # the sensing of the frames is still pending
        obs = ref.observe()
        np.testing.assert_array_equal(glance.positions, obs.positions)
        np.testing.assert_array_equal(glance.haptics, obs.haptics)
        np.testing.assert_array_equal(glance.object_pose, obs.object_pose)
        touched |= bool(obs.haptics[:6].max() > 0)
        assert r.glance() is glance  # nothing new: the same glance
    assert touched  # the arms touched the object, so haptics were compared
    state = r.snapshot()  # processes the pending sensing: the same as the robot that observed every frame
    np.testing.assert_array_equal(r.observe().velocities, ref.observe().velocities)
    np.testing.assert_array_equal(r.glance().haptics, ref.observe().haptics)
    # a cached glance, then a restore or a teleport, then more steps: the glance follows
    for change in (lambda robot: robot.restore(state), lambda robot: robot.set_object_pose((0.2, 1.1, 0.3))):
        for robot in (r, ref):
            robot.track(q, 2)
        r.glance()
        for robot in (r, ref):
            change(robot)
            robot.track(q - 0.2, 2)
        np.testing.assert_array_equal(r.glance().haptics, ref.observe().haptics)
        np.testing.assert_array_equal(r.glance().object_pose, ref.observe().object_pose)
    r.reset_sensing()
    np.testing.assert_array_equal(r.glance().positions, r.observe().positions)


def test_a_held_track_split_into_periods_is_the_same_trajectory():
    """Tracking fixed targets for 40 periods of 2 steps moves the world exactly as one track of 80 steps, step
    by step (the same servos, with their solver state, drive the joints throughout, and nothing steps between
    the calls); the hand reaches and pushes the box, so contacts and haptics matter."""
    def pressed():
        r = push_setup()
        q = r.joint_angles()
        q[3:] = ik(r, 1, (0.1, 1.3), q[3:])  # inside the box (its right face is at x = 0.35)
        sensed = []
        r.add_listener(sensed.append)
        return r, q, sensed

    split, q, split_sensed = pressed()
    start = split.object_pose()
    for _ in range(40):
        split.track(q, 2)
    whole, _, whole_sensed = pressed()
    whole.track(q, 80)
    a, b = Trajectory.concatenate(split_sensed), Trajectory.concatenate(whole_sensed)
    for name in ("steps", "body_poses", "positions", "velocities", "haptics"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    def events(t):
        return [(e.step, e.sip, e.kind, e.context) for e in t.events]

    assert events(a) == events(b) and len(events(a)) > 0
    np.testing.assert_array_equal(split.world.body_velocities(), whole.world.body_velocities())
    assert a.haptics[-1, 3] > 0.5 and split.object_pose()[0] < start[0] - 0.05


def _reactive_push(r, calls=None):
    """A closed-loop policy for the right hand: press into the box until its haptic passes 0.3, then back off
    (``calls`` collects which it chose at each frame)."""
    q = r.joint_angles()
    q_in, q_out = q.copy(), q.copy()
    q_in[3:] = ik(r, 1, (0.1, 1.3), q[3:])
    q_out[3:] = ik(r, 1, (0.6, 1.3), q[3:])

    def policy(g):
        out = g.haptics[3] > 0.3
        if calls is not None:
            calls.append(out)
        return q_out if out else q_in

    return policy


def _sensed_run(loop):
    r = push_setup()
    calls = []
    policy = _reactive_push(r, calls)
    sensed = []
    r.add_listener(sensed.append)
    out = loop(r, policy)
    return r, out, Trajectory.concatenate(sensed), calls


def test_servo_loop_moves_the_world_as_a_track_command_per_frame():
    """servo_loop is the loop of glances and one-period track commands that its docstring names, step by step
    (sensing, haptics and events), with a policy whose targets switch with the haptics and a stop rule."""
    def stop(frames, g):
        return frames >= 40 and g.haptics[3] > 0.3

    def per_frame(r, policy):
        g = r.glance()
        for frames in range(1, 81):
            r.track(policy(g), 3)
            g = r.glance()
            if stop(frames, g):
                break
        return frames, g

    def fused(r, policy):
        return r.servo_loop(policy, 3, 80, stop)

    a_robot, (a_frames, a_glance), a, a_calls = _sensed_run(per_frame)
    b_robot, (b_frames, b_glance), b, b_calls = _sensed_run(fused)
    assert a_frames == b_frames and 40 <= a_frames < 80 and a_calls == b_calls
    switches = sum(x != y for x, y in zip(b_calls, b_calls[1:]))
    assert switches >= 2, "the policy's targets never changed: %s" % b_calls
    for name in ("steps", "body_poses", "positions", "velocities", "haptics"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert [(e.step, e.sip, e.kind) for e in a.events] == [(e.step, e.sip, e.kind) for e in b.events]
    np.testing.assert_array_equal(a_glance.haptics, b_glance.haptics)
    assert a_robot.snapshot().equals(b_robot.snapshot())
    assert b_robot.world.servos_engaged == () and np.all(b_robot.world.motor_speeds() == 0)
    # one command: its trajectory covers every frame
    assert len(b_robot.last_trajectory.steps) == 3 * b_frames and len(a_robot.last_trajectory.steps) == 3


def test_servo_loop_without_a_stop_runs_every_frame_and_zero_frames_runs_nothing():
    r = push_setup()
    policy = _reactive_push(r)
    before = r.snapshot()
    frames, g = r.servo_loop(policy, 2, 0)
    assert frames == 0 and r.snapshot().equals(before)
    frames, g = r.servo_loop(policy, 2, 25)
    assert frames == 25 and r.world.steps == before.world.steps + 50
    np.testing.assert_array_equal(g.positions, r.observe().positions)
    seen = []
    r.servo_loop(policy, 2, 4, lambda frames, g: seen.append(frames))
    assert seen == [1, 2, 3, 4]  # stop sees every frame, the last one too


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"policy": "left"}, TypeError, "'policy' parameter"),
    ({"policy": None}, TypeError, "'policy' parameter"),
    ({"stop": 3}, TypeError, "'stop' parameter"),
    ({"period": 0}, ValueError, "'period' parameter"),
    ({"max_frames": -1}, ValueError, "'max_frames' parameter"),
    ({"period": 10**6, "max_frames": 11}, ValueError, "'max_frames' parameter"),
    ({"policy": lambda g: [np.nan] * 6}, ValueError, r"'policy\(glance\)' parameter"),
    ({"policy": lambda g: [0.0] * 5}, ValueError, r"'policy\(glance\)' parameter"),
])
def test_servo_loop_bad_input_leaves_the_robot_unchanged(kwargs, exc, match):
    r = push_setup()
    before = r.snapshot()
    args = {"policy": _reactive_push(r), "period": 2, "max_frames": 5, "stop": None, **kwargs}
    with pytest.raises(exc, match=match):
        r.servo_loop(**args)
    assert r.snapshot().equals(before) and r.world.servos_engaged == ()


def test_servo_loop_bad_targets_later_stop_it_with_the_servos_released():
    r = push_setup()
    policy = _reactive_push(r)
    frames = []

    def going_bad(g):
        frames.append(len(frames))
        return policy(g) if len(frames) < 3 else [np.nan] * 6

    steps = r.world.steps
    with pytest.raises(ValueError, match=r"'policy\(glance\)' parameter"):
        r.servo_loop(going_bad, 2, 10)
    assert r.world.steps == steps + 4 and r.world.servos_engaged == () and np.all(r.world.motor_speeds() == 0)


def test_servo_loop_refuses_a_policy_that_commands_the_robot():
    r = push_setup()
    policy = _reactive_push(r)

    def commanding(g):
        r.track(policy(g), 1)
        return policy(g)

    with pytest.raises(RuntimeError, match="engaged servos"):
        r.servo_loop(commanding, 2, 5)
    assert r.world.servos_engaged == ()


def test_retarget_servos_sets_the_engaged_servos_targets_in_the_callers_order():
    r = BimanualTorso(obj="box")
    with pytest.raises(RuntimeError, match="engaged servos"):
        r.world.retarget_servos([3, 4, 5], [0.0] * 3)
    r.world.engage_servos([5, 3, 4], [0.5, 0.3, 0.4])
    for joints, targets, match in (([3, 4, 5, 0], [0.0] * 4, "'joints'"), ([0, 1, 2], [0.0] * 3, "'joints'"),
                                   ([3, 4, 5], [0.0] * 2, "'targets'"), ([3, 4, 5], [np.nan] * 3, "'targets'")):
        with pytest.raises(ValueError, match=match):
            r.world.retarget_servos(joints, targets)
    assert [r.world._servos[j].phase for j in (3, 4, 5)] == [0.3, 0.4, 0.5]  # refused: unchanged
    r.world.retarget_servos([4, 5, 3], [0.6, 0.7, 0.8])
    assert [r.world._servos[j].phase for j in (3, 4, 5)] == [0.8, 0.6, 0.7]
    assert r.world.servos_engaged == (3, 4, 5)
