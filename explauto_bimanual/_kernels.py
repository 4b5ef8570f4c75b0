"""Compiled kernels (numba) for the grasp reflex's frame: the same numbers as the numpy code, faster.

Two computations run at every frame of the grasp reflex (:class:`~.experiments.GraspReflex`), which is about
half of a study's time:

- :func:`glance_state`: the SIP positions, haptic values and ages at the end of a block of world steps, as
  :meth:`.SIPSensor.glance_after` computes them with numpy (``sip_positions`` and ``_haptic_rows``);
- :func:`reflex_targets`: the reflex's rule for both hands and the reachers' nearest-neighbour inverse, as
  :meth:`.GraspReflex.targets` computes them through :meth:`.AbsoluteMap.inverse`.

The numpy code stays the reference: every kernel performs the same floating-point operations in the same order
(no fused multiply-adds, libm's ``cos``/``sin``), so the results are equal bit for bit where numpy computes
them so too (``einsum`` and ``norm`` of 2-vectors as ``a * a + b * b``, its ``cos``/``sin`` as libm's: so on the
machines this was measured on); ``tests/test_kernels.py`` checks it on random inputs and on whole reflex runs,
and fails where it does not hold. The kernels pay
for themselves end to end (``docs/benchmarks.md``).

They are used when numba is importable, each unless switched off: the environment variable
``EXPLAUTO_BIMANUAL_KERNELS`` names the kernels to use (``glance``, ``reflex``, comma-separated; ``0`` for
none; unset: all), and :func:`set_enabled` switches them for a process (the benchmarks' A/B runs, the tests).
Without them the numpy code runs; the results are the same.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

numba: Any
try:
    import numba
except (ImportError, OSError):  # numba missing or unusable here (e.g. beside an older numpy): the numpy code runs
    numba = None

#: Whether numba could be imported.
AVAILABLE = numba is not None
#: The kernels there are: ``glance`` (:func:`glance_state`) and ``reflex`` (:func:`reflex_targets`).
KERNELS = ("glance", "reflex")


def _from_environment(value: str | None) -> frozenset[str]:
    if value is None or value.strip() in ("", "1"):
        return frozenset(KERNELS)
    if value.strip() == "0":
        return frozenset()
    names = frozenset(v.strip() for v in value.split(",") if v.strip())
    unknown = sorted(names - set(KERNELS))
    if unknown:
        raise ValueError("The environment variable EXPLAUTO_BIMANUAL_KERNELS names kernels from %s, or is 0 or 1. "
                         "Got %r (unknown: %s)." % (", ".join(KERNELS), value, ", ".join(unknown)))
    return names


#: The kernels the callers use (see :func:`set_enabled`); empty without numba.
ENABLED: frozenset[str] = _from_environment(os.environ.get("EXPLAUTO_BIMANUAL_KERNELS")) if AVAILABLE \
    else frozenset()


def set_enabled(kernels: bool | np.bool_ | str | tuple[str, ...] | frozenset[str]) -> frozenset[str]:
    """Use these kernels (True: all, False: none, or their names) where numba is available, the numpy code for
    the others; returns the previous setting (which this function accepts back)."""
    global ENABLED
    if isinstance(kernels, (bool, np.bool_)):
        names = frozenset(KERNELS) if kernels else frozenset()
    else:
        names = frozenset([kernels] if isinstance(kernels, str) else kernels)
    unknown = sorted(names - set(KERNELS))
    if unknown:
        raise ValueError("The 'kernels' parameter of set_enabled must be a bool or names from %s. Got %r."
                         % (", ".join(KERNELS), kernels))
    previous = ENABLED
    ENABLED = names if AVAILABLE else frozenset()
    return previous


def _jit(f: Any, **options: Any) -> Any:
    """``f`` compiled (when used first; the machine code cached beside this module), or None without numba."""
    return numba.njit(cache=True, **options)(f) if AVAILABLE else None


def _sip_xy(poses: np.ndarray, t: int, body: int, rotates: bool, ox: float, oy: float) -> tuple[float, float]:
    # SIPSensor.sip_positions: x = px + c ox - s oy, y = py + s ox + c oy, in that order
    a = poses[t, body, 2] if rotates else 0.0
    c = math.cos(a)
    s = math.sin(a)
    return poses[t, body, 0] + c * ox - s * oy, poses[t, body, 1] + s * ox + c * oy


_sip_xy_c = _jit(_sip_xy, inline="always")


def _glance_state(poses: np.ndarray, bodies: np.ndarray, rotates: np.ndarray, offsets: np.ndarray,
                  points: np.ndarray, step_index: np.ndarray, value0: np.ndarray, age0: np.ndarray,
                  radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n_steps = poses.shape[0]
    n = bodies.shape[0]
    value = value0.copy()
    age = age0 + float(n_steps)  # no contact in the block: the last value, the block's steps older
    k = 0
    while k < points.shape[0]:  # the steps with contact points, in order: the last one within radius wins
        t = step_index[k]
        end = k
        while end < points.shape[0] and step_index[end] == t:
            end += 1
        for i in range(n):
            x, y = _sip_xy_c(poses, t, bodies[i], rotates[i], offsets[i, 0], offsets[i, 1])
            best = np.inf
            for j in range(k, end):
                dx = x - points[j, 0]
                dy = y - points[j, 1]
                d2 = dx * dx + dy * dy
                if d2 < best or math.isnan(d2):  # NaN, once met, stays the least (as np.minimum's)
                    best = d2
            dmin = math.sqrt(best)
            if dmin < radius:
                value[i] = 1.0 - dmin / radius
                age[i] = float(n_steps - 1 - t)
        k = end
    pos = np.empty((n, 2))
    for i in range(n):
        pos[i, 0], pos[i, 1] = _sip_xy_c(poses, n_steps - 1, bodies[i], rotates[i], offsets[i, 0], offsets[i, 1])
    return pos, value, age


_glance_state_c = _jit(_glance_state)


def glance_state(poses: np.ndarray, bodies: np.ndarray, rotates: np.ndarray, offsets: np.ndarray,
                 points: np.ndarray, step_index: np.ndarray, value0: np.ndarray, age0: np.ndarray,
                 radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The SIP positions ``(n, 2)``, haptic values and ages ``(n,)`` after a block of world steps.

    ``poses`` ``(T, n_bodies, 3)`` are the bodies' (x, y, angle) after each step, ``bodies``, ``rotates`` and
    ``offsets`` the SIPs' bodies and offsets, ``points`` ``(K, 2)`` and ``step_index`` ``(K,)`` the block's contact
    points and their steps (sorted), ``value0`` and ``age0`` the haptic state before the block. Equal bit for bit
    to ``sip_positions(poses)[-1]`` and the last row of ``_haptic_rows`` (:mod:`.environments.sensing`).
    """
    return _glance_state_c(poses, bodies, rotates, offsets, points, step_index, value0, age0, radius)


def _nearest(rows: np.ndarray, c0: int, c1: int, qx: float, qy: float) -> int:
    # NNStore's answer: the least sqrt(dx*dx + dy*dy), the lowest index among equal distances. The squares are
    # compared first; rows whose square is within rounding of the least may share its square root.
    least = np.inf
    for r in range(rows.shape[0]):
        dx = rows[r, c0] - qx
        dy = rows[r, c1] - qy
        d2 = dx * dx + dy * dy
        if d2 < least:
            least = d2
    d = math.sqrt(least)
    limit = least * (1.0 + 1e-15)  # sqrt(d2) == d needs d2 <= least (1 + 2^-51)
    for r in range(rows.shape[0]):
        dx = rows[r, c0] - qx
        dy = rows[r, c1] - qy
        d2 = dx * dx + dy * dy
        if d2 <= limit and math.sqrt(d2) == d:
            return r
    return -1


_nearest_c = _jit(_nearest, inline="always")


def _reflex_targets(cx: float, cy: float, positions: np.ndarray, haptics: np.ndarray, ees: np.ndarray,
                    ini_far: float, backoff: float, behind: bool, spread: float, clearance: float, tolerance: float,
                    rows_left: np.ndarray, rows_right: np.ndarray, s_cols: np.ndarray, m_cols: np.ndarray,
                    starts: np.ndarray, bound: float, q: np.ndarray, targets: np.ndarray) -> bool:
    for k in range(2):
        sign = -1.0 if k == 0 else 1.0
        px = positions[ees[k], 0]
        py = positions[ees[k], 1]
        h = haptics[ees[k]]
        if behind:
            gx = cx + sign * spread
            gy = cy + -ini_far
        else:
            gx = cx + sign * ini_far
            gy = cy + 0.0
        dx = px - gx
        dy = py - gy
        norm = math.sqrt(dx * dx + dy * dy)
        d = (2.0 if 2.0 < norm else norm) / 1.9  # min(norm, 2.0), NaN kept as Python's min keeps it
        ini = ini_far
        if h > backoff:
            ini *= 2.5
        if d < 0.1 and h < 0.05:
            ini -= d if behind else 2 * d
        if not behind:
            tx = cx + sign * (ini + d)
            ty = cy
        elif abs(px - gx) > tolerance:
            tx = gx
            ty = cy - (ini + clearance)
        else:
            tx = gx
            ty = cy - (ini + d)
        targets[2 * k] = tx
        targets[2 * k + 1] = ty
        if not (abs(tx) <= bound and abs(ty) <= bound):  # NaN or out of the map's bound: the reference decides
            return False
        rows = rows_left if k == 0 else rows_right
        r = _nearest_c(rows, s_cols[0], s_cols[1], tx, ty)
        if r < 0:
            return False
        for j in range(m_cols.shape[0]):
            q[starts[k] + j] = rows[r, m_cols[j]]
    return True


_reflex_targets_c = _jit(_reflex_targets)


def reflex_targets(cx: float, cy: float, positions: np.ndarray, haptics: np.ndarray, ees: np.ndarray,
                   ini_far: float, backoff: float, behind: bool, spread: float, clearance: float, tolerance: float,
                   rows_left: np.ndarray, rows_right: np.ndarray, s_cols: np.ndarray, m_cols: np.ndarray,
                   starts: np.ndarray, bound: float, q: np.ndarray, targets: np.ndarray) -> bool:
    """The grasp reflex's joint targets of both arms written into ``q`` (at ``starts[k]`` for arm ``k``), and the
    end-effector targets the rule chose into ``targets`` (4,); False (``q`` partly written) where the numpy code
    must answer instead (a target not finite or beyond ``bound``).

    The object centre ``(cx, cy)``, the glance's ``positions`` and ``haptics``, the end-effector SIPs ``ees`` and
    the rule's parameters are :meth:`.GraspReflex.targets`'; ``rows_left`` / ``rows_right`` are the reachers'
    stored tuples, ``s_cols`` (2,) and ``m_cols`` their end-effector and joint columns
    (:meth:`.AbsoluteMap.inverse_lookup`). Equal bit for bit to :meth:`.GraspReflex.targets` where it returns True.
    """
    return bool(_reflex_targets_c(cx, cy, positions, haptics, ees, ini_far, backoff, behind, spread, clearance,
                                  tolerance, rows_left, rows_right, s_cols, m_cols, starts, bound, q, targets))
