"""The two body I/O paths (pymunk's batch functions, per-body attributes) give the same trajectories."""


import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso, MobilePusher
from explauto_bimanual.environments.batch_io import BatchBodyIO
from explauto_bimanual.environments.body_io import PlainBodyIO
from explauto_bimanual.environments.torso_world import TorsoWorld


def _sorted_rows(points):
    points = np.asarray(points).reshape(-1, 2)
    return points[np.lexsort(points.T[::-1])]


@pytest.mark.parametrize("n_substeps", [1, 3])
def test_plain_and_batch_io_step_the_same_world(n_substeps):
    a = TorsoWorld(obj="box", object_pose=(-1.6, 0.9, 0.3), n_substeps=n_substeps)
    b = TorsoWorld(obj="box", object_pose=(-1.6, 0.9, 0.3), n_substeps=n_substeps, batch_io=False)
    assert isinstance(a._io, BatchBodyIO) and isinstance(b._io, PlainBodyIO)
    runs = []
    for w in (a, b):
        w.set_motor_speeds(np.array([-3.0, -2.0, 1.0, -1.0, 2.0, -1.0]))
        seen = []

        def inside(t, w=w, seen=seen):  # state read inside the loop is the last step's
            seen.append((w.joint_angles(), w.joint_speeds(), w.body_poses()))
            return False

        _, poses, contacts = w.run(40, before_step=inside)
        runs.append((poses, contacts, seen, w.body_poses(), w.body_velocities(), w.object_contacts()))
    (pa, ca, sa, fa, va, la), (pb, cb, sb, fb, vb, lb) = runs
    np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(fa, fb)
    np.testing.assert_array_equal(va, vb)
    assert ca.counts().sum() > 0 and ca.counts().tolist() == cb.counts().tolist()
    for t in range(len(ca)):  # the same points; each path lists a step's arbiters in its own order
        np.testing.assert_array_equal(_sorted_rows(ca[t]), _sorted_rows(cb[t]))
    np.testing.assert_array_equal(_sorted_rows(la), _sorted_rows(lb))
    for t, ((ja, wa, ba), (jb, wb, bb)) in enumerate(zip(sa, sb)):
        np.testing.assert_array_equal(ja, jb)
        np.testing.assert_array_equal(wa, wb)
        np.testing.assert_array_equal(ba, bb)
        if t:  # before step t: the poses recorded after step t - 1
            np.testing.assert_array_equal(ba, pa[t - 1])


@pytest.mark.parametrize("make", [lambda **k: BimanualTorso(obj="triangle", **k),
                                  lambda **k: MobilePusher(obj="circle", **k)])
def test_plain_and_batch_io_give_the_same_robot_trajectories(make):
    sensed = []
    for batch_io in (True, False):
        robot = make(batch_io=batch_io)
        rng = np.random.default_rng(3)
        n = 6 if isinstance(robot, BimanualTorso) else 2
        for i in range(12):
            if isinstance(robot, BimanualTorso) and i % 3 == 0:
                robot.goto(rng.uniform(robot.joint_mins, robot.joint_maxs))
            else:
                robot.delta(rng.uniform(-1, 1, n))
            if i == 6:
                robot.restore(robot.snapshot())
        robot.observe()
        sensed.append(robot.snapshot())
    assert sensed[0].equals(sensed[1])


def _imports(module):
    """Absolute names of the modules ``module``'s source imports."""
    import ast
    import importlib.util

    spec = importlib.util.find_spec(module)
    tree = ast.parse(open(spec.origin).read())
    package = module.rsplit(".", 1)[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add(("%s.%s" % (package, node.module) if node.level else node.module) if node.module else package)
    return names


def test_sensing_and_contacts_do_not_import_pymunk():
    """Sensing, its contact blocks and the plain data (specs, states) import neither pymunk nor the worlds."""
    seen, todo = set(), ["explauto_bimanual.environments.sensing", "explauto_bimanual.environments.state"]
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        todo.extend(m for m in _imports(module) if m.startswith("explauto_bimanual."))
    imported = set().union(*(_imports(m) for m in seen))
    assert "explauto_bimanual.environments.contacts" in seen and "explauto_bimanual.environments.specs" not in seen
    assert not any(m == "pymunk" or m.startswith("pymunk.") for m in imported), sorted(imported)
    assert not _imports("explauto_bimanual.environments.specs") & {"pymunk"}
