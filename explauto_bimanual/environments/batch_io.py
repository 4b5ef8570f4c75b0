"""Body I/O through ``pymunk.batch``: the interface of :class:`~.body_io.PlainBodyIO`, one call per step.

pymunk's batch module reads or writes one field set of every body of a
space in one call (and the arbiters' contact points in another). It is
documented as experimental and may change in any pymunk release, so this
module is the only user of it, ``setup.cfg`` pins the pymunk versions it was
tested on, and ``tests/environments/test_body_io.py`` checks that both I/O
classes give the same trajectories. Only the public functions
(``get_space_bodies``, ``set_space_bodies``, ``get_space_arbiters``,
``Buffer``, the layouts) are used; every read is copied out of pymunk's
buffers before the next call may reallocate them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymunk
import pymunk.batch as batch

from .body_io import BodyIO, damping_coefficients
from .contacts import ContactBlock

__all__ = ["BatchBodyIO"]

_BF = batch.BodyFields
_AF = batch.ArbiterFields
_READ = _BF.ANGLE | _BF.POSITION | _BF.VELOCITY | _BF.ANGULAR_VELOCITY
_WRITE = _BF.FORCE | _BF.TORQUE
_ARBITERS = _AF.BODY_A_ID | _AF.BODY_B_ID | _AF.CONTACT_COUNT | _AF.POINT_A_1 | _AF.POINT_B_1 | _AF.POINT_A_2 \
    | _AF.POINT_B_2


def _span(layout: batch.Layout, fields: Sequence[batch.BodyFields]) -> slice:
    """The columns of ``fields``, which must be adjacent in this order in ``layout``'s records."""
    start = layout[fields[0]][0]
    stop = start
    for f in fields:
        offset, size = layout[f]
        if offset != stop:
            raise ImportError("pymunk.batch packs %s apart; this module was written for pymunk 7.4's layout" % fields)
        stop += size
    return slice(start, stop)


def _columns(layout: batch.Layout, fields: Sequence[tuple[batch.BodyFields | batch.ArbiterFields, int]]) -> list[int]:
    return [layout[f][0] + k for f, k in fields]


_READ_LAYOUT = batch.get_body_layout(_READ)
_VELOCITY = _span(_READ_LAYOUT, [_BF.VELOCITY, _BF.ANGULAR_VELOCITY])  # (vx, vy, w)
_POSE = _span(_READ_LAYOUT, [_BF.ANGLE, _BF.POSITION])  # (angle, x, y)
_WRITE_LAYOUT = batch.get_body_layout(_WRITE)
_FORCE = _span(_WRITE_LAYOUT, [_BF.FORCE, _BF.TORQUE])  # (fx, fy, torque)
#: (x, y, angle) and (vx, vy, w) columns of a read record
_POSE_COLS = np.array(_columns(_READ_LAYOUT, [(_BF.POSITION, 0), (_BF.POSITION, 1), (_BF.ANGLE, 0)]))
_VEL_COLS = np.arange(_VELOCITY.start, _VELOCITY.stop)
_ANGLE_COL = _READ_LAYOUT[_BF.ANGLE][0]
_ANGULAR_VELOCITY_COL = _READ_LAYOUT[_BF.ANGULAR_VELOCITY][0]
_ARB_LAYOUT = batch.get_arbiter_layout(_ARBITERS)
_ARB_INTS = _columns(_ARB_LAYOUT, [(_AF.BODY_A_ID, 0), (_AF.BODY_B_ID, 0), (_AF.CONTACT_COUNT, 0)])
_ARB_POINTS = _columns(_ARB_LAYOUT, [(_AF.POINT_A_1, 0), (_AF.POINT_A_1, 1), (_AF.POINT_B_1, 0), (_AF.POINT_B_1, 1),
                                     (_AF.POINT_A_2, 0), (_AF.POINT_A_2, 1), (_AF.POINT_B_2, 0), (_AF.POINT_B_2, 1)])


class BatchBodyIO(BodyIO):
    """Body I/O through pymunk's batch functions (see :class:`~.body_io.PlainBodyIO` for the interface).

    pymunk lists the space's bodies in its own order (rows); ``self._rows[i]``
    is the row of the world's body ``i``. Per pymunk step one call writes
    every body's damping force and torque and one reads every pose and
    velocity; per world step one call appends every arbiter's contact points
    to a buffer that is parsed once at the end of the command.
    """

    def __init__(self, space: pymunk.Space, bodies: Sequence[pymunk.Body], lin: np.ndarray, ang: np.ndarray,
                 object_body: pymunk.Body | None, h: float) -> None:
        self._pymunk_space = space
        ids = batch.Buffer()
        batch.get_space_bodies(space, _BF.BODY_ID, ids)
        row_of = {body_id: row for row, body_id in enumerate(np.frombuffer(ids.int_buf(), dtype=np.uintp).tolist())}
        self._rows = np.array([row_of[b.id] for b in bodies], dtype=np.intp)
        self._n_rows = len(row_of)
        self._read_buf = batch.Buffer()
        self._read_stride = _READ_LAYOUT.float_stride
        self._raw = np.zeros((self._n_rows, self._read_stride))  # the last read, in pymunk's row order
        self._marks: list[int] = []
        coef = np.zeros((self._n_rows, 3))
        coef[self._rows] = damping_coefficients(bodies, lin, ang, h)
        self._coef = coef
        self._forces = np.zeros((self._n_rows, _WRITE_LAYOUT.float_stride))
        self._force_view = self._forces[:, _FORCE]
        self._write_buf = batch.Buffer()
        self._write_buf.set_float_buf(self._forces)  # written in place before every write call
        self._object_id = None if object_body is None else object_body.id
        self._arb_buf = batch.Buffer()
        self._poses: list[np.ndarray] = []
        self.refresh()

    def refresh(self) -> None:
        buf = self._read_buf
        buf.clear()
        batch.get_space_bodies(self._pymunk_space, _READ, buf)
        # a view of pymunk's buffer, valid until the next read (which may reallocate it): only copies leave
        self._raw = np.frombuffer(buf.float_buf(), dtype=float).reshape(self._n_rows, self._read_stride)

    def apply_damping(self) -> None:
        np.multiply(self._raw[:, _VELOCITY], self._coef, out=self._force_view)
        batch.set_space_bodies(self._pymunk_space, _WRITE, self._write_buf)

    def _state(self, cols: np.ndarray | int) -> np.ndarray:
        return self._raw[self._rows[:, None] if isinstance(cols, np.ndarray) else self._rows, cols]

    def poses(self) -> np.ndarray:
        return self._state(_POSE_COLS)

    def velocities(self) -> np.ndarray:
        return self._state(_VEL_COLS)

    def angles(self) -> np.ndarray:
        return self._state(_ANGLE_COL)

    def angular_velocities(self) -> np.ndarray:
        return self._state(_ANGULAR_VELOCITY_COL)

    def start_recording(self) -> None:
        self._poses = []
        self._marks = []
        self._arb_buf.clear()

    def record(self) -> None:
        self._poses.append(self._raw[:, _POSE].copy())  # (angle, x, y) per row, reordered once at the end
        self.record_arbiters()

    def record_arbiters(self) -> None:
        """Append the current arbiters to the command's (one call per world step; nothing without object)."""
        if self._object_id is not None:
            batch.get_space_arbiters(self._pymunk_space, _ARBITERS, self._arb_buf)
            self._marks.append(len(self._arb_buf.int_buf()))

    def recorded(self) -> tuple[np.ndarray, ContactBlock]:
        flat = np.array(self._poses).reshape(-1, self._n_rows * 3)  # one (angle, x, y) triple per row and step
        t = len(flat)
        order = _POSE_COLS - _POSE.start
        poses = flat.reshape(t, self._n_rows, 3)[:, self._rows[:, None], order[None, :]]
        if self._object_id is None or not self._marks or not self._marks[-1]:
            return poses, ContactBlock.empty(t)
        ints, floats = self._arbiters(self._arb_buf)
        per_step = np.diff(np.array(self._marks, dtype=np.int64), prepend=0) // (ints.itemsize * ints.shape[1])
        return poses, self._contact_block(t, ints, floats, np.repeat(np.arange(t, dtype=np.int64), per_step))

    @staticmethod
    def _arbiters(buf: batch.Buffer) -> tuple[np.ndarray, np.ndarray]:
        """(n, 3) body ids and counts and (n, 8) points of the arbiters in ``buf``, copied out of it."""
        ints = np.frombuffer(buf.int_buf(), dtype=np.uintp).reshape(-1, _ARB_LAYOUT.int_stride)[:, _ARB_INTS]
        floats = np.frombuffer(buf.float_buf(), dtype=float).reshape(-1, _ARB_LAYOUT.float_stride)[:, _ARB_POINTS]
        return ints, floats

    def _contact_block(self, t: int, ints: np.ndarray, floats: np.ndarray, step_of: np.ndarray) -> ContactBlock:
        """The object's contact points (midpoint of each contact's two points), per step in arbiter order."""
        oid = self._object_id
        mask = ((ints[:, 0] == oid) | (ints[:, 1] == oid)) & (ints[:, 2] > 0)
        if not mask.any():
            return ContactBlock.empty(t)
        sel, count, steps = floats[mask], ints[mask, 2], step_of[mask]
        p1 = (sel[:, 0:2] + sel[:, 2:4]) / 2
        p2 = (sel[:, 4:6] + sel[:, 6:8]) / 2
        pts = np.stack([p1, p2], axis=1).reshape(-1, 2)  # each arbiter's first point, then its second
        keep = np.stack([np.ones(len(count), dtype=bool), count >= 2], axis=1).ravel()
        return ContactBlock.from_sorted_arrays(pts[keep], np.repeat(steps, 2)[keep].astype(np.int64), t)

    def contacts(self) -> np.ndarray:
        if self._object_id is None:
            return np.zeros((0, 2))
        buf = batch.Buffer()
        batch.get_space_arbiters(self._pymunk_space, _ARBITERS, buf)
        if not len(buf.int_buf()):
            return np.zeros((0, 2))
        ints, floats = self._arbiters(buf)
        return np.array(self._contact_block(1, ints, floats, np.zeros(len(ints), dtype=np.int64))[0])
