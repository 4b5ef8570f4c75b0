"""Physical invariants under thousands of random and adversarial commands (hypothesis)."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from explauto_bimanual.environments import BimanualTorso, MobilePusher
from explauto_bimanual.environments.specs import ARENA

value = st.one_of(st.floats(-3.0, 3.0, allow_nan=False), st.sampled_from([-3.0, -1.0, 0.0, 1.0, 3.0]))
delta_cmd = st.tuples(st.just("delta"), st.sampled_from([None, "left", "right"]), st.lists(value, min_size=6,
                                                                                          max_size=6))
goto_cmd = st.tuples(st.just("goto"), st.sampled_from([None, "left", "right"]),
                     st.lists(st.floats(-4.0, 4.0, allow_nan=False), min_size=6, max_size=6))
commands = st.lists(st.one_of(delta_cmd, delta_cmd, delta_cmd, goto_cmd), min_size=20, max_size=40)
objects = st.sampled_from(["box", "circle", "triangle"])
poses = st.tuples(st.floats(-0.8, 0.8), st.floats(0.7, 1.8), st.floats(-np.pi, np.pi))

TOL_ANGLE = 0.06  # rotary limits are soft constraints in the solver
# Links are 0.110-0.133 wide (0.2 x length): an overlap below the thinnest half-width (0.055) is a
# contact being resolved, not a pass-through. A sharp triangle corner wedged between a sweeping arm
# and the torso reaches ~0.04 for a few steps (found by hypothesis; it resolves within one command).
TOL_OVERLAP = 0.05


def check_invariants(robot, traj):
    w = robot.world
    poses_all = traj.body_poses if traj is not None else w.body_poses()[None]
    assert np.all(np.isfinite(poses_all)), "NaN in the world"
    a = robot.joint_angles()
    assert np.all(a >= w.joint_mins - TOL_ANGLE) and np.all(a <= w.joint_maxs + TOL_ANGLE), a
    if w.has_object:
        xy = poses_all[:, w.object_index, :2]
        xmin, xmax, ymin, ymax = ARENA
        assert np.all((xy[:, 0] > xmin) & (xy[:, 0] < xmax) & (xy[:, 1] > ymin) & (xy[:, 1] < ymax))
    assert w.max_penetration() < TOL_OVERLAP, w.max_penetration()
    o = robot.observe()
    assert np.all(np.linalg.norm(o.velocities, axis=1) <= 1.0 + 1e-9)
    assert np.all((o.haptics >= 0) & (o.haptics <= 1))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(obj=objects, pose=poses, cmds=commands)
def test_torso_invariants(obj, pose, cmds):
    robot = BimanualTorso(obj=obj, object_pose=pose)
    if robot.world.max_penetration() > 0.0:
        return  # the object was placed overlapping an arm; not a reachable state
    for kind, arm, vals in cmds:
        n = 6 if arm is None else 3
        if kind == "delta":
            robot.delta(vals[:n], arm=arm)
        else:
            robot.goto(vals[:n], arm=arm)
        check_invariants(robot, robot.last_trajectory)


@settings(max_examples=25, deadline=None)
@given(cmds=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=20, max_size=60), obj=objects)
def test_pusher_invariants(cmds, obj):
    p = MobilePusher(obj=obj, start=(0.0, 0.3))
    for d in cmds:
        p.delta(d)
    traj = p.last_trajectory
    assert np.all(np.isfinite(traj.body_poses))
    xmin, xmax, ymin, ymax = ARENA
    for idx in (p.world.object_index, p.world.pusher_index):
        xy = p.world.body_poses()[idx, :2]
        assert xmin < xy[0] < xmax and ymin < xy[1] < ymax
    assert p.world.max_penetration() < TOL_OVERLAP
