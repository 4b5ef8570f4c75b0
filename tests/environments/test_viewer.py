"""The live pygame viewer (extra 'viewer'): draws every sensed block, off-screen here, and detaches cleanly."""

import numpy as np
import pytest

pytest.importorskip("pygame")

from explauto_bimanual.cli import main  # noqa: E402
from explauto_bimanual.environments import BimanualTorso, MobilePusher  # noqa: E402
from explauto_bimanual.environments.viewer import LiveViewer, ViewerUnavailableError, pygame_available  # noqa: E402

ARM = np.array([59, 110, 165])


def test_frames_follow_commands_and_show_the_arms(tmp_path):
    robot = BimanualTorso(obj="box")
    with LiveViewer(robot, headless=True, real_time=None, every=5, size=(200, 200)) as viewer:
        assert pygame_available()
        assert viewer.frames == 1  # the current state, at once
        first = viewer.pixels()
        assert first.shape == (200, 200, 3)
        assert (np.abs(first.astype(int) - ARM).sum(axis=2) == 0).sum() > 50  # arm pixels
        robot.delta([0.9, 0.5, 0.5, -0.9, -0.5, -0.5])
        assert viewer.frames == 1 + 5  # 25 steps, one frame every 5
        assert not np.array_equal(viewer.pixels(), first)  # the arms moved
        path = viewer.save(tmp_path / "frame.png")
        assert (tmp_path / "frame.png").stat().st_size > 0 and path.endswith("frame.png")
    assert viewer.closed and robot._listeners == []
    viewer.close()  # idempotent
    robot.delta([0.1] * 6)
    assert viewer.frames == 6  # closed: no more frames


def test_viewing_does_not_change_the_simulation():
    a, b = BimanualTorso(obj="circle"), BimanualTorso(obj="circle")
    dms = np.random.default_rng(2).uniform(-1, 1, (15, 6))
    with LiveViewer(b, headless=True, real_time=None):
        for dm in dms:
            a.delta(dm)
            b.delta(dm)
            assert [e.step for e in a.events] == [e.step for e in b.events]
    np.testing.assert_array_equal(a.world.body_poses(), b.world.body_poses())
    np.testing.assert_array_equal(a.observe().haptics, b.observe().haptics)


def test_pusher_and_pacing():
    robot = MobilePusher(obj="triangle")
    viewer = LiveViewer(robot, headless=True, real_time=50.0, every=25)
    robot.delta([1.0, 0.0])
    assert viewer.frames >= 2
    viewer.close()


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(size=(8, 8)), ValueError, "'size' parameter"),
    (dict(size="big"), ValueError, "'size' parameter"),
    (dict(limits=(1, 0, 0, 1)), ValueError, "'limits' parameter"),
    (dict(every=0), ValueError, "'every' parameter"),
    (dict(real_time=-1.0), ValueError, "'real_time' parameter"),
])
def test_bad_input(kwargs, exc, match):
    robot = BimanualTorso()
    with pytest.raises(exc, match=match):
        LiveViewer(robot, headless=True, **kwargs)
    assert robot._listeners == []  # nothing left attached


def test_saved_frame_temporary_file_is_unique(tmp_path):
    theirs = tmp_path / ".tmp-frame.png"  # the fixed name every writer used: another process's file
    theirs.write_bytes(b"another process's frame")
    with LiveViewer(BimanualTorso(), headless=True) as viewer:
        viewer.save(tmp_path / "frame.png")
    assert theirs.read_bytes() == b"another process's frame"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".tmp-frame.png", "frame.png"]


def test_no_window_when_sdl_falls_back_to_offscreen(monkeypatch):
    """Without a display SDL quietly picks its off-screen driver; a viewer asked for a window says so."""
    import pygame

    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    monkeypatch.setattr(pygame.display, "set_mode", lambda size: pygame.Surface(size))
    monkeypatch.setattr(pygame.display, "get_driver", lambda: "offscreen")
    robot = BimanualTorso()
    with pytest.raises(ViewerUnavailableError, match="no display"):
        LiveViewer(robot)
    assert robot._listeners == []


def test_bad_robot_and_path(tmp_path):
    with pytest.raises(TypeError, match="'robot' parameter"):
        LiveViewer(object(), headless=True)
    with LiveViewer(BimanualTorso(), headless=True) as viewer, pytest.raises(ValueError, match="'path' parameter"):
        viewer.save(tmp_path / "frame.jpg")


def test_cli_view_headless(tmp_path, capsys):
    out = tmp_path / "last.png"
    assert main(["view", "--headless", "--speed", "0", "--commands", "4", "--save", str(out)]) == 0
    assert out.exists()
    assert "frames of 4 random delta commands" in capsys.readouterr().out


def test_no_display_is_a_clear_error(monkeypatch):
    import pygame

    def no_display(*args, **kwargs):
        raise pygame.error("No available video device")

    monkeypatch.setattr(pygame.display, "set_mode", no_display)
    robot = BimanualTorso()
    with pytest.raises(ViewerUnavailableError, match="headless=True"):
        LiveViewer(robot)
    assert robot._listeners == []
    assert not pygame.display.get_init()  # a failed viewer leaves the display as it found it
    assert main(["view", "--commands", "1"]) == 2  # the CLI prints the message, status 2
