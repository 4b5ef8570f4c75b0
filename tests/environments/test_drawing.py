"""Drawing: figures and animations render, and the simulation never imports matplotlib."""

import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from explauto_bimanual.environments import BimanualTorso, BimanualTorsoEnvironment, MobilePusher  # noqa: E402
from explauto_bimanual.environments.drawing import draw_robot, save_animation  # noqa: E402


def test_simulation_does_not_import_rendering():
    code = ("import sys, explauto_bimanual.environments.robots as r, explauto_bimanual.environments.world, "
            "explauto_bimanual.environments.sensing; "
            "b = r.BimanualTorso(obj='box'); b.delta([0.3] * 6); b.observe(); "
            "print(any(m.startswith(('explauto_bimanual.environments.drawing', 'explauto_bimanual.environments.viewer',"
            " 'pygame')) for m in sys.modules))")  # (matplotlib: explauto's own cma module imports it)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_draw_robot_and_env_plot(tmp_path):
    r = BimanualTorso(obj="triangle")
    r.delta([0.8, -0.5, -0.5, -0.8, 0.5, 0.5])
    fig, ax = plt.subplots()
    draw_robot(ax, r)
    assert len(ax.patches) >= 8  # walls, torso, 6 links, object
    fig.savefig(tmp_path / "robot.png")
    plt.close(fig)
    env = BimanualTorsoEnvironment(obj="circle")
    fig, ax = plt.subplots()
    env.plot(ax)
    plt.close(fig)
    fig, ax = plt.subplots()
    draw_robot(ax, MobilePusher())
    plt.close(fig)
    assert (tmp_path / "robot.png").stat().st_size > 1000


def test_save_gif_animation(tmp_path):
    r = BimanualTorso(obj="box")
    r.goto([0.8, -0.8, -0.5, -0.8, 0.8, 0.5])
    path = save_animation(r, r.last_trajectory, str(tmp_path / "move.gif"), every=40, fps=10)
    from PIL import Image

    with Image.open(path) as im:
        assert im.n_frames >= 2
    with pytest.raises(ValueError, match="'path' parameter"):
        save_animation(r, r.last_trajectory, str(tmp_path / "move.avi"))
    assert not any(p.name.startswith(".tmp-") for p in tmp_path.iterdir())


@pytest.mark.parametrize("limits", ["arena", "auto"])
def test_an_animation_frame_shows_its_step_only(tmp_path, limits):
    """Each frame is drawn over the last one's axes: nothing of the earlier frames stays, and 'auto' limits fit
    the frame's own artists, so a frame is the same picture as that step animated alone."""
    from PIL import Image, ImageSequence

    from explauto_bimanual.environments import Trajectory

    r = BimanualTorso(obj="box", walls=False)  # no walls: 'auto' limits follow the arms
    r.goto([0.8, -0.8, -0.5, -0.8, 0.8, 0.5])
    t = r.last_trajectory
    k = len(t.steps) - 1
    target = {"geometry": [g for g in r.world.geometry() if g.get("role") == "object"], "pose": (0.0, 2.5, 0.3)}

    def frames(trajectory, path, **kwargs):
        save_animation(r, trajectory, str(path), every=k, limits=limits, title="t", **kwargs)
        with Image.open(path) as im:
            return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]

    both = frames(t, tmp_path / "both.gif", target=target)
    alone = frames(Trajectory(t.steps[k:], t.body_poses[k:], t.positions[k:], t.velocities[k:], t.haptics[k:], ()),
                   tmp_path / "alone.gif", target=target)
    assert len(both) == 2 and len(alone) == 1
    assert not np.array_equal(both[0], both[1])  # the arms moved
    assert np.array_equal(both[1], alone[0])


def test_animation_temporary_file_is_unique(tmp_path):
    """Another process writing the same GIF meanwhile has its own temporary file: neither clobbers the other's."""
    r = BimanualTorso(obj="box")
    r.goto([0.8, -0.8, -0.5, -0.8, 0.8, 0.5])
    theirs = tmp_path / ".tmp-move.gif"  # the fixed name every writer used
    theirs.write_bytes(b"frames of another process")
    save_animation(r, r.last_trajectory, str(tmp_path / "move.gif"), every=40, fps=10)
    assert theirs.read_bytes() == b"frames of another process"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".tmp-move.gif", "move.gif"]


def test_velocities_and_haptics_are_drawn():
    p = MobilePusher(obj="box", start=(0.0, 0.5))
    p.push((0.0, 4.0), 40)
    obs = p.observe()
    assert np.linalg.norm(obs.velocities[0]) > 0 and obs.haptics[0] > 0
    fig, ax = plt.subplots()
    draw_robot(ax, p)
    assert ax.collections  # scatter + quiver + haptic rings
    plt.close(fig)
