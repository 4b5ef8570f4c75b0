"""The sensory bounds of the explauto environments: where each SIP can be, and how far one command moves it.

Explauto's interest models draw goals uniformly in an environment's
``s_mins``/``s_maxs``, so those should be the bounds of what each sensory
dimension can reach. ``sensory_bounds='measured'`` (the environments'
default) sets them so:

- **arm SIPs** (end-effector, wrist, elbow): the bounding box of the SIP over
  a grid of ``grid`` postures per joint spanning the joint limits (forward
  kinematics), padded by ``PAD`` on each side;
- **object SIPs and the pusher**: the arena inside its walls
  (:data:`~.specs.ARENA`, where an object or the pusher can be pushed);
- **displacements in one delta command** (``ds``): each joint turns at most
  ``1.1 * gain * dm_limit * hold * dt`` (the speed command held for ``hold``
  steps; 1.1 covers the overshoot of the damped chain, see
  ``tests/environments/test_robots.py::test_delta_command_excursion``), so an
  arm SIP moves at most that angle times the sum, over the joints before it,
  of the link lengths between the joint and the SIP; object SIPs move at most
  as far as the farthest arm SIP (they only move when pushed); the pusher
  moves at most ``speed_gain * hold * dt``. Each is padded by ``PAD``.

``tests/environments/test_reach.py`` executes random commands through the
environments and checks that every outcome lies in these bounds and that
the outcomes span most of them. ``sensory_bounds='authors'`` gives the
authors' model bounds instead, (-4, 4) x (-1.5, 5.5) per SIP position and
[-1, 1] per displacement (``original-implementation-facts.md`` section 5.2):
this package's experiments use those, as the paper's models did.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .specs import ARENA

if TYPE_CHECKING:
    from .pusher_robot import MobilePusher
    from .torso_robot import BimanualTorso

__all__ = ["AUTHORS_DS", "AUTHORS_X", "AUTHORS_Y", "PAD", "SENSORY_BOUNDS", "pusher_bounds", "torso_bounds"]

#: the authors' model bounds (x_lim, y_lim, and the displacement bound of their delta maps)
AUTHORS_X = (-4.0, 4.0)
AUTHORS_Y = (-1.5, 5.5)
AUTHORS_DS = 1.0
#: margin added on each side of a measured bound
PAD = 0.05
SENSORY_BOUNDS = ("measured", "authors")
#: overshoot of a held speed command through the damped chain
_OVERSHOOT = 1.1


def _authors(n_sips: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo = np.tile([AUTHORS_X[0], AUTHORS_Y[0]], (n_sips, 1))
    hi = np.tile([AUTHORS_X[1], AUTHORS_Y[1]], (n_sips, 1))
    return lo, hi, np.full(n_sips, AUTHORS_DS)


def _arena(n: int) -> tuple[np.ndarray, np.ndarray]:
    x0, x1, y0, y1 = ARENA
    return np.tile([x0, y0], (n, 1)), np.tile([x1, y1], (n, 1))


def torso_bounds(robot: BimanualTorso, sips: Sequence[int], kind: str = "measured",
                 grid: int = 21) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lo, hi, ds)`` for the SIPs ``sips`` of a :class:`~.torso_robot.BimanualTorso`.

    ``lo``/``hi`` are ``(n, 2)`` position bounds, ``ds`` the ``(n,)`` bound of
    each coordinate's displacement in one delta command (see the module).
    """
    sips = list(sips)
    if kind == "authors":
        return _authors(len(sips))
    world = robot.world
    control = robot.control
    turn = _OVERSHOOT * control.delta_speed_gain * control.dm_limit * control.delta_hold_steps * world.dt
    lo, hi = _arena(len(sips))
    ds = np.zeros(len(sips))
    arm_ds = []
    for arm, sl_j, sl_s in zip(world.arms, world.arm_slices, robot.arm_sip_slices):
        axes = [np.linspace(a, b, grid) for a, b in zip(world.joint_mins[sl_j], world.joint_maxs[sl_j])]
        q = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes))
        phi = np.cumsum(q, axis=1)
        lengths = np.asarray(arm.lengths)
        steps = lengths[None, :, None] * np.stack([-np.sin(phi), np.cos(phi)], -1)
        ends = np.asarray(arm.base) + np.cumsum(steps, axis=1)  # (postures, links, 2): each link's far end
        n = len(lengths)
        for j, sip in enumerate(range(sl_s.start, sl_s.stop)):  # SIP j of an arm is the end of link n - 1 - j
            link = n - 1 - j
            reach = turn * sum(lengths[i:link + 1].sum() for i in range(link + 1)) + PAD
            arm_ds.append(reach)
            if sip in sips:
                i = sips.index(sip)
                lo[i] = ends[:, link].min(axis=0) - PAD
                hi[i] = ends[:, link].max(axis=0) + PAD
                ds[i] = reach
    for sip in robot.object_sips:
        if sip in sips:
            ds[sips.index(sip)] = max(arm_ds)
    return lo, hi, ds


def pusher_bounds(robot: MobilePusher, n_sips: int,
                  kind: str = "measured") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lo, hi, ds)`` for every SIP of a :class:`~.pusher_robot.MobilePusher` (see :func:`torso_bounds`)."""
    if kind == "authors":
        return _authors(n_sips)
    lo, hi = _arena(n_sips)
    ds = np.full(n_sips, robot.speed_gain * robot.hold_steps * robot.world.dt + PAD)
    return lo, hi, ds
