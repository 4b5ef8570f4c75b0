"""A live pygame viewer: watch a robot's world while it moves (optional extra ``viewer``).

Install with ``pip install "explauto-bimanual[viewer]"``. Like
:mod:`~.drawing`, this module works from plain data (``world.geometry()``,
recorded body poses and SIP signals) and is imported only when viewing; the
simulation never imports it, nor pygame.

Usage::

    from explauto_bimanual.environments import BimanualTorso
    from explauto_bimanual.environments.viewer import LiveViewer

    robot = BimanualTorso(obj="box")
    with LiveViewer(robot) as viewer:      # a window; frames follow every command
        for dm in np.random.default_rng(0).uniform(-1, 1, (100, 6)):
            robot.delta(dm)
            if viewer.closed:              # the user closed the window
                break

or from the command line: ``explauto-bimanual view --object box``.

The viewer registers itself as a robot listener (see
``BimanualTorso.add_listener``): every sensed block of steps is drawn, one
frame every ``every`` world steps, paced to ``real_time`` times the simulated
time (``None``: as fast as possible). ``headless=True`` draws into an
off-screen surface (no display or video driver involved), for tests and for
saving frames with :meth:`LiveViewer.save` without a display.
"""

from __future__ import annotations

import os
import tempfile
import time
import types
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from explauto_bimanual._io import _umask
from explauto_bimanual._validation import check_int, check_real

if TYPE_CHECKING:
    import pygame

    from .robot import Robot
    from .sensing import Trajectory

__all__ = ["LiveViewer", "ViewerUnavailableError", "pygame_available"]


class ViewerUnavailableError(RuntimeError):
    """No window can be opened here (no display); ``headless=True`` still works."""

_COLORS = {"wall": (127, 127, 127), "torso": (77, 77, 77), "arm": (59, 110, 165), "object": (217, 140, 43),
           "pusher": (90, 158, 75)}
_SIP_COLORS = {"arm": (31, 59, 115), "object": (140, 59, 12), "pusher": (47, 95, 39)}
_BACKGROUND = (250, 250, 247)
_OFFSCREEN_DRIVERS = ("offscreen", "dummy")  # SDL video drivers that open no window


def pygame_available() -> bool:
    """True when pygame can be imported (the ``viewer`` extra is installed)."""
    try:
        import pygame  # noqa: F401
    except ImportError:
        return False
    return True


def _import_pygame() -> types.ModuleType:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError:
        raise ImportError("The live viewer needs pygame: pip install 'explauto-bimanual[viewer]' "
                          "(or pip install 'pygame>=2.4').") from None
    return pygame


class LiveViewer:
    """A pygame window drawing a robot's world: shapes, SIPs, velocity arrows and haptic rings.

    Parameters
    ----------
    robot : BimanualTorso or MobilePusher
        The robot to watch; the viewer listens to its sensed steps.
    size : (int, int), default=(640, 640)
        Window size in pixels.
    limits : (xmin, xmax, ymin, ymax), default=(-3.3, 3.3, -1.3, 5.3)
        World rectangle shown (the arena by default).
    every : int, default=5
        Draw one frame every ``every`` world steps.
    real_time : float or None, default=1.0
        Pace frames to this multiple of simulated time (2.0: twice as fast as
        real time); None draws as fast as possible.
    velocity_scale : float, default=0.5
        World units of arrow per unit of SIP velocity.
    headless : bool, default=False
        Draw off-screen (no window), e.g. in tests.
    title : str, optional
        Window caption.
    """

    def __init__(self, robot: Robot, *, size: tuple[int, int] = (640, 640),
                 limits: Sequence[float] = (-3.3, 3.3, -1.3, 5.3), every: int = 5, real_time: float | None = 1.0,
                 velocity_scale: float = 0.5, headless: bool = False, title: str = "explauto-bimanual") -> None:
        owner = "LiveViewer"
        if not (hasattr(robot, "add_listener") and hasattr(robot, "world") and hasattr(robot, "sensor")):
            raise TypeError("The 'robot' parameter of LiveViewer must be a BimanualTorso or MobilePusher. "
                            "Got %r instead." % (robot,))
        try:
            w, h = (int(v) for v in size)
        except (TypeError, ValueError):
            raise ValueError("The 'size' parameter of LiveViewer must be two ints. Got %r instead." % (size,)) \
                from None
        if w < 16 or h < 16:
            raise ValueError("The 'size' parameter of LiveViewer must be at least 16 x 16. Got %r instead." % (size,))
        lim = np.asarray(limits, dtype=float)
        if lim.shape != (4,) or not np.all(np.isfinite(lim)) or lim[0] >= lim[1] or lim[2] >= lim[3]:
            raise ValueError("The 'limits' parameter of LiveViewer must be (xmin, xmax, ymin, ymax) with min < max. "
                             "Got %r instead." % (limits,))
        self.robot = robot
        self.size = (w, h)
        self.limits = tuple(lim.tolist())
        self.every = check_int(every, "every", low=1, high=10**6, owner=owner)
        self.real_time = None if real_time is None else check_real(real_time, "real_time", low=1e-6, owner=owner)
        self.velocity_scale = check_real(velocity_scale, "velocity_scale", low=0.0, owner=owner)
        self.headless = bool(headless)
        self.frames = 0
        self.closed = False
        self._pg = _import_pygame()
        pg = self._pg
        self._screen: pygame.Surface
        if self.headless:  # a plain surface: no display, no video driver needed
            self._screen = pg.Surface(self.size)
        else:
            try:
                pg.display.init()
                self._screen = pg.display.set_mode(self.size)
            except pg.error as exc:
                pg.display.quit()  # not left initialized with whatever driver SDL chose: a later viewer starts afresh
                raise ViewerUnavailableError("LiveViewer could not open a window (%s); without a display use "
                                             "headless=True (or the CLI's --headless)." % exc) from None
            driver = pg.display.get_driver()
            if driver in _OFFSCREEN_DRIVERS and os.environ.get("SDL_VIDEODRIVER", "").lower() != driver:
                # SDL fell back to drawing off-screen by itself: no window would appear
                pg.display.quit()
                raise ViewerUnavailableError("LiveViewer found no display (SDL video driver %r); without a display "
                                             "use headless=True (or the CLI's --headless)." % driver)
            pg.display.set_caption(title)
        self._geometry = robot.world.geometry()
        self._groups = [s.group for s in robot.sensor.sips]
        self._dt = robot.world.dt
        self._last_frame: float | None = None
        # scale: the same factor on both axes (equal aspect), world y up
        xmin, xmax, ymin, ymax = self.limits
        self._scale = min(w / (xmax - xmin), h / (ymax - ymin))
        self._origin = (w / 2 - self._scale * (xmin + xmax) / 2, h / 2 + self._scale * (ymin + ymax) / 2)
        robot.add_listener(self._on_block)
        obs = robot.observe()
        self.draw(robot.world.body_poses(), obs.positions, obs.velocities, obs.haptics)

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop listening to the robot and close the window (idempotent)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.robot.remove_listener(self._on_block)
        except ValueError:
            pass
        if not self.headless:
            self._pg.display.quit()

    # ------------------------------------------------------------------ drawing
    def _to_screen(self, xy: npt.ArrayLike) -> np.ndarray:
        xy = np.asarray(xy, dtype=float)
        ox, oy = self._origin
        s = self._scale
        return np.stack([ox + s * xy[..., 0], oy - s * xy[..., 1]], axis=-1)

    def draw(self, poses: npt.ArrayLike, positions: npt.ArrayLike | None = None,
             velocities: npt.ArrayLike | None = None, haptics: npt.ArrayLike | None = None) -> pygame.Surface:
        """Draw one frame: body ``poses`` (n_bodies, 3) and optional SIP signals; returns the surface."""
        pg = self._pg
        screen = self._screen
        screen.fill(_BACKGROUND)
        poses = np.asarray(poses, dtype=float)
        s = self._scale
        for shape in self._geometry:
            pose = (0.0, 0.0, 0.0) if shape["body"] < 0 else poses[shape["body"]]
            color = _COLORS.get(shape.get("role", "wall"), (153, 153, 153))
            c, sn = np.cos(pose[2]), np.sin(pose[2])
            if shape["kind"] == "circle":
                ox, oy = shape.get("offset", (0.0, 0.0))
                centre = (pose[0] + c * ox - sn * oy, pose[1] + sn * ox + c * oy)
                cx, cy = self._to_screen(centre)
                r = max(1, int(round(shape["radius"] * s)))
                pg.draw.circle(screen, color, (cx, cy), r)
                pg.draw.circle(screen, (0, 0, 0), (cx, cy), r, 1)
                tip = self._to_screen((centre[0] + c * shape["radius"], centre[1] + sn * shape["radius"]))
                pg.draw.line(screen, (0, 0, 0), (cx, cy), tuple(tip), 1)
            else:
                v = np.asarray(shape["vertices"], dtype=float)
                world = np.stack([pose[0] + c * v[:, 0] - sn * v[:, 1], pose[1] + sn * v[:, 0] + c * v[:, 1]], 1)
                pts = [tuple(p) for p in self._to_screen(world)]
                pg.draw.polygon(screen, color, pts)
                pg.draw.polygon(screen, (0, 0, 0), pts, 1)
        if positions is not None:
            p = self._to_screen(positions)
            if haptics is not None:
                for (x, y), hv in zip(p, np.asarray(haptics, dtype=float)):
                    if hv > 0.01:
                        pg.draw.circle(screen, (192, 57, 43), (x, y), int(4 + 14 * hv), 2)
            if velocities is not None and self.velocity_scale > 0:
                tips = self._to_screen(np.asarray(positions) + self.velocity_scale * np.asarray(velocities))
                for a, b in zip(p, tips):
                    if np.hypot(*(b - a)) >= 1.0:
                        pg.draw.line(screen, (44, 122, 44), tuple(a), tuple(b), 2)
            for (x, y), g in zip(p, self._groups):
                pg.draw.circle(screen, _SIP_COLORS.get(g, (0, 0, 0)), (x, y), 4)
        self.frames += 1
        if not self.headless:
            pg.display.flip()
        return screen

    def _on_block(self, trajectory: Trajectory | None) -> None:
        if self.closed or trajectory is None or not len(trajectory.steps):
            return
        pg = self._pg
        for i in range(0, len(trajectory.steps), self.every):
            if not self.headless:
                for event in pg.event.get():
                    if event.type == pg.QUIT:
                        self.close()
                        return
            self.draw(trajectory.body_poses[i], trajectory.positions[i], trajectory.velocities[i],
                      trajectory.haptics[i])
            self._pace()

    def _pace(self) -> None:
        if self.real_time is None:
            return
        period = self.every * self._dt / self.real_time
        now = time.perf_counter()
        if self._last_frame is not None:
            wait = self._last_frame + period - now
            if wait > 0:
                time.sleep(wait)
                now += wait
        self._last_frame = now

    def pixels(self) -> np.ndarray:
        """The current frame as an (height, width, 3) uint8 array (copy)."""
        return np.transpose(self._pg.surfarray.array3d(self._screen), (1, 0, 2)).copy()

    def save(self, path: str | os.PathLike[str]) -> str:
        """Write the current frame as a PNG (atomically)."""
        path = os.fspath(path)
        if not path.lower().endswith(".png"):
            raise ValueError("The 'path' parameter of LiveViewer.save must end in .png. Got %r instead." % path)
        directory = os.path.dirname(os.path.abspath(path))
        os.makedirs(directory, exist_ok=True)
        # a unique temporary name (two processes may write the same path), ending in .png (pygame's format choice)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix="-" + os.path.basename(path), dir=directory)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600; the result gets the usual mode
        try:
            self._pg.image.save(self._screen, tmp)
            os.replace(tmp, path)
        except BaseException as exc:
            if os.path.exists(tmp):
                os.unlink(tmp)
            if isinstance(exc, self._pg.error):
                raise OSError("LiveViewer.save could not write %r (%s)" % (path, exc)) from None
            raise
        return path
