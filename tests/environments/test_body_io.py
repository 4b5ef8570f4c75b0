"""The three body I/O paths (Chipmunk's C functions, pymunk's batch functions, per-body attributes) give the same
trajectories."""


import numpy as np
import pytest

from explauto_bimanual.environments import BimanualTorso, MobilePusher
from explauto_bimanual.environments.batch_io import BatchBodyIO
from explauto_bimanual.environments.body_io import PlainBodyIO
from explauto_bimanual.environments.chipmunk_io import ChipmunkBodyIO
from explauto_bimanual.environments.torso_world import TorsoWorld


def _sorted_rows(points):
    points = np.asarray(points).reshape(-1, 2)
    return points[np.lexsort(points.T[::-1])]


@pytest.mark.parametrize("fast", ["chipmunk", "batch"])
@pytest.mark.parametrize("n_substeps", [1, 3])
def test_fast_io_steps_the_world_as_the_plain_io(n_substeps, fast):
    a = TorsoWorld(obj="box", object_pose=(-1.6, 0.9, 0.3), n_substeps=n_substeps, body_io=fast)
    b = TorsoWorld(obj="box", object_pose=(-1.6, 0.9, 0.3), n_substeps=n_substeps, body_io="plain")
    assert isinstance(a._io, ChipmunkBodyIO if fast == "chipmunk" else BatchBodyIO)
    assert type(b._io) is PlainBodyIO
    assert type(TorsoWorld()._io) is ChipmunkBodyIO  # the default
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
def test_every_io_gives_the_same_robot_trajectories(make):
    sensed = []
    for body_io in ("chipmunk", "batch", "plain"):
        robot = make(body_io=body_io)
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
    assert sensed[0].equals(sensed[1]) and sensed[0].equals(sensed[2])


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


@pytest.mark.parametrize("body_io", ["chipmunk", "batch", "plain"])
def test_a_loop_that_ends_before_its_first_step_records_nothing(body_io):
    w = TorsoWorld(obj="box", body_io=body_io)
    before = w.body_poses()
    steps, poses, contacts = w.run(5, before_step=lambda t: True)
    assert steps.shape == (0,) and poses.shape == (0, w.n_bodies, 3) and len(contacts) == 0
    np.testing.assert_array_equal(w.body_poses(), before)
    _, poses, _ = w.run(2)  # and the next loop records as usual
    assert poses.shape == (2, w.n_bodies, 3)
    np.testing.assert_array_equal(w.body_poses(), poses[-1])


def test_only_chipmunk_io_uses_pymunk_private_names():
    """pymunk's private names (``_space``, ``ffi``/``lib``, ``Buffer``'s C arrays) appear in chipmunk_io.py only."""
    import pathlib
    import re

    import explauto_bimanual

    root = pathlib.Path(explauto_bimanual.__file__).parent
    private = re.compile(r"\._space\b|\bbatch\.(ffi|lib)\b|_float_arr|_int_arr|\bpymunk\._chipmunk|cpSpace\w+")
    users = sorted(str(p.relative_to(root)) for p in root.rglob("*.py") if private.search(p.read_text()))
    assert users == ["environments/chipmunk_io.py"], users
