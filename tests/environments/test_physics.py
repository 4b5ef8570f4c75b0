"""The pymunk worlds: geometry, masses, damping, motors, limits, collisions, snapshots."""

import pickle

import numpy as np
import pytest

from explauto_bimanual.environments.contacts import ContactBlock
from explauto_bimanual.environments.pusher_world import PusherWorld
from explauto_bimanual.environments.specs import (
    ARENA,
    BODIES,
    HUMAN_LENGTHS,
    ArmSpec,
    human_arm,
    lateralised_limits,
    make_object,
)
from explauto_bimanual.environments.state import WorldState
from explauto_bimanual.environments.torso_world import TorsoWorld


def test_human_arm_geometry_and_masses():
    np.testing.assert_allclose(HUMAN_LENGTHS, [0.6667, 0.6061, 0.5510], atol=1e-4)
    w = TorsoWorld()
    masses = [b.mass for b in w._bodies]
    np.testing.assert_allclose(masses, [0.0889, 0.0735, 0.0607] * 2, atol=1e-3)
    assert w.n_joints == 6
    assert w.body_names[:3] == ["left_link0", "left_link1", "left_link2"]


@pytest.mark.parametrize("kind, mass", [("box", 0.49), ("circle", 0.636), ("triangle", 0.405)])
def test_object_masses(kind, mass):
    w = TorsoWorld(obj=kind)
    assert w._object_body.mass == pytest.approx(mass, abs=2e-3)
    np.testing.assert_allclose(w.object_pose(), [0.0, 1.3, 0.0])


def test_joint_limits_follow_the_original():
    lo, hi = lateralised_limits("left")
    np.testing.assert_allclose(lo, np.array([-0.4, -0.87, -0.87]) * np.pi)
    np.testing.assert_allclose(hi, np.array([0.4, 0.0, 0.2]) * np.pi)
    lo, hi = lateralised_limits("right")
    np.testing.assert_allclose(lo, np.array([-0.4, 0.0, -0.2]) * np.pi)
    np.testing.assert_allclose(hi, np.array([0.4, 0.87, 0.87]) * np.pi)


def test_rest_posture():
    w = TorsoWorld()
    np.testing.assert_allclose(w.joint_angles(), [0.4 * np.pi, 0, 0, -0.4 * np.pi, 0, 0], atol=1e-12)


def test_damping_per_step_matches_box2d():
    # A free object in an empty world: v <- v / (1 + h c) per step, linear and angular separately.
    w = TorsoWorld(obj="circle", object_pose=(0.0, 3.0, 0.0), gravity=(0.0, 0.0), arms=[human_arm("left")])
    b = w._object_body
    b.velocity = (1.0, 0.0)
    b.angular_velocity = 2.0
    w.step(5)
    assert b.velocity.x == pytest.approx((1 / (1 + 0.002 * 70)) ** 5, rel=1e-9)
    assert b.angular_velocity == pytest.approx(2.0 * (1 / (1 + 0.002 * 50)) ** 5, rel=1e-9)


def test_motor_sign_is_box2d_convention():
    w = TorsoWorld()
    before = w.joint_angles()
    w.set_motor_speeds(np.array([-1.0, -1.0, -1.0, 1.0, 1.0, 1.0]))
    w.run(20)
    after = w.joint_angles()
    # positive speed = counter-clockwise = increasing relative angle
    assert np.all(after[[0, 1, 2]] < before[[0, 1, 2]])
    assert np.all(after[[3, 4, 5]] > before[[3, 4, 5]])
    # 20 steps at 1 rad/s: about 0.04 rad
    np.testing.assert_allclose(after[1] - before[1], -0.04, atol=0.01)


def test_rotary_limits_hold():
    w = TorsoWorld()
    w.set_motor_speeds(np.full(6, 10.0))
    w.run(400)
    a = w.joint_angles()
    assert np.all(a <= w.joint_maxs + 0.05) and np.all(a >= w.joint_mins - 0.05)
    w.set_motor_speeds(np.full(6, -10.0))
    w.run(400)
    a = w.joint_angles()
    assert np.all(a <= w.joint_maxs + 0.05) and np.all(a >= w.joint_mins - 0.05)


def test_links_do_not_interpenetrate_when_folding_fast():
    w = TorsoWorld()
    worst = 0.0
    for _ in range(10):
        w.set_motor_speeds(np.array([0, 0, 0, 12.0, 12.0, 12.0]))
        w.run(10)
        w.stop()
        w.run(15)
        worst = max(worst, w.max_penetration())
    assert worst < 0.02


def test_walls_contain_the_object():
    w = TorsoWorld(obj="box", object_pose=(2.5, 4.4, 0.0))
    w._object_body.velocity = (60.0, 60.0)  # 0.12 units per step
    w.run(300)
    x, y, _ = w.object_pose()
    xmin, xmax, ymin, ymax = ARENA
    assert xmin < x < xmax and ymin < y < ymax


def test_snapshot_restore_is_bit_identical():
    w = TorsoWorld(obj="box")
    w.set_motor_speeds(np.array([-3.0, 1.0, 0.5, 2.0, 1.0, 0.0]))
    w.run(100)
    state = w.snapshot()
    rng = np.random.default_rng(0)
    speeds = rng.uniform(-8, 8, (20, 6))

    def play():
        for s in speeds:
            w.set_motor_speeds(s)
            w.run(10)
        return w.snapshot()

    first = play()
    w.restore(state)
    second = play()
    assert first.equals(second)
    assert first.steps == state.steps + 200


def test_world_state_arrays_round_trip():
    w = TorsoWorld(obj="triangle")
    w.run(10)
    state = w.snapshot()
    again = WorldState.from_arrays(state.to_arrays())
    assert again.equals(state)
    w2 = TorsoWorld(obj="triangle")
    w2.restore(again)
    np.testing.assert_array_equal(w2.body_poses(), w.body_poses())


def test_restore_rejects_foreign_states():
    w = TorsoWorld(obj="box")
    other = TorsoWorld(obj=None).snapshot()
    with pytest.raises(ValueError, match="shapes"):
        w.restore(other)
    with pytest.raises(TypeError, match="WorldState"):
        w.restore("state")


def test_pickle_world():
    w = TorsoWorld(obj="circle")
    w.set_motor_speeds(np.ones(6))
    w.run(30)
    clone = pickle.loads(pickle.dumps(w))
    np.testing.assert_array_equal(clone.body_poses(), w.body_poses())
    clone.run(10)
    w.run(10)
    np.testing.assert_array_equal(clone.body_poses(), w.body_poses())


def test_custom_bodies():
    assert BODIES["long_forearm"][1] == pytest.approx(1.5 * HUMAN_LENGTHS[1])
    w = TorsoWorld(arms=[human_arm("left", lengths=(0.5, 0.5, 0.5, 0.5)), human_arm("right", (1.0, 1.0))])
    assert w.n_joints == 6
    assert [a.n_joints for a in w.arms] == [4, 2]
    ends = w.link_ends()
    np.testing.assert_allclose(ends.shape, (6, 2))


def test_object_pose_teleport_and_bad_input():
    w = TorsoWorld(obj="box")
    w.set_object_pose((0.5, 2.0, 0.3))
    np.testing.assert_allclose(w.object_pose(), [0.5, 2.0, 0.3])
    before = w.object_pose()
    with pytest.raises(ValueError, match="'pose' parameter"):
        w.set_object_pose((np.nan, 1.0, 0.0))
    with pytest.raises(ValueError, match="inside the arena"):
        w.set_object_pose((10.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="shape"):
        w.set_object_pose((1.0, 1.0))
    np.testing.assert_array_equal(w.object_pose(), before)
    with pytest.raises(RuntimeError, match="no object"):
        TorsoWorld().set_object_pose((0, 1, 0))


@pytest.mark.parametrize("kwargs, match", [
    (dict(obj="sphere"), "'object' parameter"),
    (dict(dt=-1.0), "'dt' parameter"),
    (dict(iterations=0), "'iterations' parameter"),
    (dict(link_damping=(1.0,)), "'link_damping' parameter"),
    (dict(initial_angles=[0.0] * 5), "'initial_angles' parameter"),
    (dict(arms=["left"]), "'arms' parameter"),
])
def test_bad_world_parameters(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        TorsoWorld(**kwargs)


def test_arm_spec_validation():
    with pytest.raises(ValueError, match="one entry per link"):
        ArmSpec(base=(0, 0), lengths=(1.0, 1.0), joint_mins=(0.0,), joint_maxs=(1.0, 1.0))
    with pytest.raises(ValueError, match="joint_mins < joint_maxs"):
        ArmSpec(base=(0, 0), lengths=(1.0,), joint_mins=(1.0,), joint_maxs=(0.0,))
    with pytest.raises(ValueError, match="object_size"):
        make_object("box", size=-1)


def test_pusher_world_drives_and_pushes():
    w = PusherWorld(obj="box", start=(0.0, 0.3))
    w.set_velocity((0.0, 2.0))
    w.run(400)
    assert w.pusher_position()[1] > 0.6
    assert w.object_pose()[1] > 1.3 + 0.05  # pushed up
    w.stop()
    w.run(200)
    p = w.pusher_position()
    w.run(50)
    np.testing.assert_allclose(w.pusher_position(), p, atol=1e-3)


def test_worlds_survive_garbage_collection_in_another_thread():
    """pymunk objects are freed by the cyclic collector, in any order and in any thread (e.g. a Dask thread):
    worlds built, rebuilt (snapshot, restore, servos engaged), stepped and dropped while another thread
    collects must leave the process intact."""
    import gc
    import threading

    from explauto_bimanual.environments import BimanualTorso, MobilePusher

    stop = threading.Event()

    def collect():
        while not stop.is_set():
            gc.collect(0)
            stop.wait(0.002)

    t = threading.Thread(target=collect)
    t.start()
    threshold = gc.get_threshold()
    gc.set_threshold(5, 1, 1)
    try:
        for i in range(16):
            robot = BimanualTorso(obj=("box", "circle", "triangle")[i % 3]) if i % 4 else MobilePusher(obj="box")
            robot.restore(robot.snapshot())
            robot.delta([0.4] * (6 if isinstance(robot, BimanualTorso) else 2))
            if isinstance(robot, BimanualTorso):
                robot.world.engage_servos([0, 1, 2], [0.3, -0.3, -0.2])
                robot.world.run(3)
            del robot
    finally:
        gc.set_threshold(*threshold)
        stop.set()
        t.join()


def test_worlds_survive_a_collector_thread(tmp_path):
    """A thread's garbage collection frees the pymunk objects of dropped worlds while the main thread steps
    others (Chipmunk aborts, e.g. "Cannot remove a body that was not added to the space", or segfaults, if
    a Python object outlives its C counterpart or the reverse)."""
    import subprocess
    import sys

    script = tmp_path / "stress.py"
    script.write_text(
        "import gc, threading, time\n"
        "import numpy as np\n"
        "from explauto_bimanual.environments import BimanualTorso\n"
        "stop = threading.Event()\n"
        "def collect():\n"
        "    while not stop.is_set():\n"
        "        gc.collect()\n"
        "        time.sleep(0.0005)\n"
        "threading.Thread(target=collect, daemon=True).start()\n"
        "t0 = time.time()\n"
        "i = 0\n"
        "while time.time() - t0 < 8.0:\n"
        "    robot = BimanualTorso(obj=('box', 'circle', 'triangle')[i % 3])\n"
        "    for _ in range(3):\n"
        "        robot.restore(robot.snapshot())\n"
        "        robot.delta([0.4, -0.3, 0.2, -0.4, 0.3, -0.2])\n"
        "    robot.track([0.5, -0.5, -0.3, -0.5, 0.5, 0.3], 5)\n"
        "    robot.world.engage_servos([0, 1, 2], [0.3, -0.3, -0.2])\n"  # dropped (or rebuilt) while engaged
        "    robot.world.run(3)\n"
        "    if i % 2:\n"
        "        robot.restore(robot.snapshot())\n"
        "    np.random.rand(20000, 13).astype(np.float32) @ np.random.rand(13, 4).astype(np.float32)\n"
        "    del robot\n"
        "    i += 1\n"
        "stop.set()\n"
        "print('ok', i)\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, (out.returncode, out.stderr[-2000:])
    assert out.stdout.startswith("ok")


# ---------------------------------------------------------------- ContactBlock
def test_contact_block_is_a_sequence_of_per_step_arrays():
    per_step = [np.zeros((0, 2)), np.array([[1.0, 2.0], [3.0, 4.0]]), np.zeros((0, 2)), np.array([[5.0, 6.0]])]
    block = ContactBlock.from_arrays(per_step)
    assert len(block) == 4
    for got, want in zip(block, per_step):
        np.testing.assert_array_equal(got, want)
        assert got.shape == want.reshape(-1, 2).shape
    np.testing.assert_array_equal(block[-1], per_step[-1])
    np.testing.assert_array_equal(block.counts(), [0, 2, 0, 1])
    np.testing.assert_array_equal(block.step_index, [1, 1, 3])
    assert not block.points.flags.writeable and not block[1].flags.writeable
    sub = block[1:4]
    assert isinstance(sub, ContactBlock) and len(sub) == 3
    np.testing.assert_array_equal(sub[0], per_step[1])
    with pytest.raises(IndexError):
        block[4]
    both = ContactBlock.concatenate([block, per_step[:2], ContactBlock.empty(2)])
    assert len(both) == 8
    np.testing.assert_array_equal(both.counts(), [0, 2, 0, 1, 0, 2, 0, 0])
    np.testing.assert_array_equal(both[5], per_step[1])
    assert ContactBlock.from_arrays(block) is block
    assert len(ContactBlock.empty(3)) == 3 and len(ContactBlock.empty(3)[2]) == 0


def test_contact_block_rejects_unsorted_or_mismatched_indices():
    with pytest.raises(ValueError, match="sorted"):
        ContactBlock(np.zeros((2, 2)), [1, 0], 2)
    with pytest.raises(ValueError, match=r"\[0, 2\)"):
        ContactBlock(np.zeros((1, 2)), [2], 2)
    with pytest.raises(ValueError, match="2 points"):
        ContactBlock(np.zeros((2, 2)), [0], 2)


def test_run_contacts_match_the_live_contact_points():
    """The recorded block holds, step by step, what object_contacts() reports after that step."""
    w = TorsoWorld(obj="box", object_pose=(-1.6, 0.9, 0.3))  # just beside the left forearm
    w.set_motor_speeds(np.array([-3.0, 0.0, 0.0, 0.0, 0.0, 0.0]))  # swing the left arm into it
    live = []
    _, _, contacts = w.run(60, stop=lambda t: live.append(w.object_contacts()) and False)
    assert isinstance(contacts, ContactBlock) and len(contacts) == 60
    assert sum(len(c) for c in live) > 0
    for got, want in zip(contacts, live):
        np.testing.assert_array_equal(got, want)


# ---------------------------------------------------------------- position servos
def _rebuilt_in_order(world, engaged, targets, servo_before_limit=True):
    """``world`` with every joint constraint taken out and added back, joint by joint, in the given order."""
    space = world.space
    space.remove(*[c for cs in world._joint_constraints for c in cs])
    for j, (motor, limit, pivot) in enumerate(world._joint_constraints):
        drive = world._servos[j] if j in engaged else motor
        if j in engaged:
            drive.phase = targets[engaged.index(j)]
        space.add(*((drive, limit, pivot) if servo_before_limit else (limit, drive, pivot)))
    return world


def _run_poses(world, n=60):
    return world.run(n)[1]


# a servo target beyond joint 1's and joint 4's limits: the servo presses them against the limits
_PAST_LIMITS = ([1, 4], [0.5, -0.5])


def test_servos_take_the_motors_place_in_the_solving_order():
    """Engaged servos are solved where their motors were: before the joint's limit and pivot (Box2D's order)."""
    joints, targets = _PAST_LIMITS
    engaged = TorsoWorld(obj="box")
    engaged.engage_servos(joints, targets)
    assert engaged.servos_engaged == (1, 4)
    reference = _rebuilt_in_order(TorsoWorld(obj="box"), joints, targets)
    wrong = _rebuilt_in_order(TorsoWorld(obj="box"), joints, targets, servo_before_limit=False)
    got, want, other = _run_poses(engaged), _run_poses(reference), _run_poses(wrong)
    np.testing.assert_array_equal(got, want)
    assert not np.array_equal(got, other)  # the order matters here: the test can tell
    a = engaged.joint_angles()
    assert np.all(a <= engaged.joint_maxs + 0.02) and np.all(a >= engaged.joint_mins - 0.02)


@pytest.mark.parametrize("sequence", [([3, 4, 5], [0, 1, 2], [5], [0], list(range(6)), [2, 3], [4, 5], [0, 5], [1])])
def test_servo_swaps_keep_the_solving_order_whatever_the_joint_sets(sequence):
    """Engaging one set after another, with or without releasing, always gives the built order."""
    w = TorsoWorld(obj="box")
    w.set_motor_speeds(np.array([-3.0, 2.0, 1.0, 3.0, -2.0, -1.0]))
    rng = np.random.default_rng(0)
    for joints in sequence:
        targets = rng.uniform(-0.5, 0.5, len(joints)).tolist()
        w.engage_servos(joints, targets)  # engaging releases the previous set first
        reference = pickle.loads(pickle.dumps(w))  # the same state, constraints built afresh
        w.release_servos()
        w.engage_servos(joints, targets)
        _rebuilt_in_order(reference, list(joints), targets)
        np.testing.assert_array_equal(_run_poses(w, 5), _run_poses(reference, 5))
        if rng.random() < 0.5:
            w.release_servos()
    w.release_servos()
    fresh = pickle.loads(pickle.dumps(w))
    np.testing.assert_array_equal(_run_poses(w, 20), _run_poses(fresh, 20))


def test_released_servos_give_the_motors_back():
    a, b = TorsoWorld(obj="box"), TorsoWorld(obj="box")
    for w in (a, b):
        w.set_motor_speeds(np.array([-3.0, 2.0, 1.0, 3.0, -2.0, -1.0]))
    a.engage_servos([1, 4], [0.3, -0.2])
    a.release_servos()
    assert a.servos_engaged == ()
    a.release_servos()  # no-op
    np.testing.assert_array_equal(_run_poses(a), _run_poses(b))


def _relative_speeds(w):
    vel = w.body_velocities()[: w.n_joints, 2]
    return vel - np.where(w._has_parent, vel[w._parent_index], 0.0)


def test_servo_is_the_original_p_control_evaluated_in_chipmunk():
    """An engaged servo steps exactly like a motor whose speed is -K (angle - target), K = 7 (joint 0), 14 (joint 4).

    The angle is the one after the step's position update (Chipmunk integrates
    positions first): the angle read after the previous step plus dt times
    the joint's speed. That is the angle Box2D's motor saw in the original.
    """
    gains = np.array([7.0, 14.0])
    runs = {}
    for mode in ("servo", "motor"):
        w = TorsoWorld(self_collisions=False)
        target = w.joint_angles()[[0, 4]] + [-0.3, 0.4]
        if mode == "servo":
            w.engage_servos([0, 4], target)
        out = []
        for _ in range(60):
            if mode == "motor":
                q = w.joint_angles() + w.dt * _relative_speeds(w)
                speeds = np.zeros(6)
                speeds[[0, 4]] = -gains * (q[[0, 4]] - target)
                w.set_motor_speeds(speeds)
            w.run(1)
            out.append(np.r_[w.joint_angles(), _relative_speeds(w)])
        runs[mode] = np.array(out)
    np.testing.assert_allclose(runs["servo"], runs["motor"], rtol=0, atol=1e-12)
    assert np.abs(runs["servo"][-1, [0, 4]] - target).max() < 0.5 * 0.4  # and it moves toward the target


def test_servos_bad_input_leaves_the_world_unchanged():
    w = TorsoWorld()
    for joints, targets in (([0, 0], [0.1, 0.1]), ([6], [0.1]), ([], []), ([1], [np.nan]), ([1, 2], [0.1])):
        with pytest.raises(ValueError):
            w.engage_servos(joints, targets)
        assert w.servos_engaged == ()
    np.testing.assert_array_equal(_run_poses(w), _run_poses(TorsoWorld()))


def test_rebuilding_or_dropping_a_world_with_engaged_servos_is_safe():
    import gc

    w = TorsoWorld(obj="box")
    w.engage_servos([0, 1, 2], [0.2, -0.3, -0.2])
    w.run(5)
    state = w.snapshot()  # rebuilds the space: the servos of the old one are detached with it
    assert w.servos_engaged == ()
    w.release_servos()  # stale: a no-op
    w.run(5)
    w.engage_servos([3], [-0.5])
    w.restore(state)
    assert w.servos_engaged == ()
    w.engage_servos([5], [0.3])
    del w
    gc.collect()


def _contact_frictions(world):
    """The friction of every contact of the world's object (its arbiters after the last step)."""
    frictions = []
    world._object_body.each_arbiter(lambda arbiter: frictions.append(arbiter.friction))
    return frictions


@pytest.mark.parametrize("mixing, friction, expected", [("box2d", 0.3, 0.3), ("chipmunk", 0.3, 0.09),
                                                        ("box2d", 0.5, 0.5), ("chipmunk", 0.5, 0.25)])
def test_contact_friction_is_mixed_as_box2d_does(mixing, friction, expected):
    # the pusher drives into the box: one contact between two shapes that both have `friction`
    w = PusherWorld(obj="box", start=(0.0, 0.3), friction=friction, friction_mixing=mixing)
    w.set_velocity((0.0, 2.0))
    w.run(300)
    frictions = _contact_frictions(w)
    assert frictions, "the pusher never touched the box"
    np.testing.assert_allclose(frictions, expected, rtol=1e-12)
    assert w.friction == friction and w.friction_mixing == mixing


def test_contact_friction_survives_snapshot_and_restore():
    w = TorsoWorld(obj="box", object_pose=(2.6, 1.3, 0.0))  # pushed into the right wall
    w._object_body.velocity = (60.0, 0.0)
    w.run(20)
    state = w.snapshot()
    w.run(1)
    before = _contact_frictions(w)
    assert before, "the box never touched the wall"
    np.testing.assert_allclose(before, 0.3, rtol=1e-12)
    w.restore(state)
    w.run(1)
    frictions = _contact_frictions(w)
    assert frictions
    np.testing.assert_allclose(frictions, 0.3, rtol=1e-12)


def test_friction_mixing_changes_the_trajectory_of_a_sliding_contact():
    # the pusher drives diagonally into the box's lower face: the friction carries the box sideways
    def run(mixing):
        w = PusherWorld(obj="box", start=(-0.3, 0.3), friction_mixing=mixing)
        w.set_velocity((1.0, 2.0))
        w.run(400)
        return w.object_pose()
    box2d, chipmunk = run("box2d"), run("chipmunk")
    assert box2d[0] - chipmunk[0] > 0.01  # more friction drags the box further along the pusher's x motion


@pytest.mark.parametrize("mixing, per_shape", [("box2d", np.sqrt(0.3)), ("chipmunk", 0.3)])
def test_every_shape_of_every_world_gets_the_mixed_friction(mixing, per_shape):
    worlds = [TorsoWorld(obj="triangle", friction_mixing=mixing), PusherWorld(obj="circle", friction_mixing=mixing)]
    for w in worlds:
        for rebuilt in (False, True):
            if rebuilt:
                w.restore(w.snapshot())
            roles = {}
            for shape in w.space.shapes:
                roles.setdefault(w._roles[shape], []).append(shape.friction)
            # walls, the object, and the torso and links or the pusher: nothing keeps pymunk's default of 0
            assert {"wall", "object"} <= set(roles) and len(roles) >= 3, roles
            np.testing.assert_allclose(np.concatenate([v for v in roles.values()]), per_shape, rtol=1e-15)
    w = TorsoWorld(obj="box", friction_mixing=mixing)
    w.friction = 0.5  # a changed coefficient holds at the next rebuild
    w.restore(w.snapshot())
    np.testing.assert_allclose([s.friction for s in w.space.shapes], np.sqrt(0.5) if mixing == "box2d" else 0.5)


def test_bad_friction_mixing_is_refused():
    with pytest.raises(ValueError, match=r"'friction_mixing' parameter of TorsoWorld.*'box2d'.*'sticky'"):
        TorsoWorld(obj="box", friction_mixing="sticky")
