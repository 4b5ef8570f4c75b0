"""Body I/O and the step loop through Chipmunk's C functions: :class:`~.batch_io.BatchBodyIO`, minus its overhead.

This is the one module that uses pymunk's private names (``Space._space``,
``pymunk.batch.ffi`` / ``lib`` and the C structs behind ``batch.Buffer``). It
exists because it pays: Context Goal Babbling runs 28 % and Event-Based
Learning 17 % more iterations per second with it than with ``BatchBodyIO``
(``python -m benchmarks.ab_body_io``; ``docs/benchmarks.md``). What it does
differently from ``BatchBodyIO``:

- pymunk writes every body's velocities straight into a numpy array owned
  here (a ``pmFloatArray`` struct over that array's memory), and appends
  every step's poses to one numpy array per command, so a pymunk step costs
  three C calls and one numpy multiply, with no Python buffer objects in
  between;
- :meth:`ChipmunkBodyIO.loop` runs a command's steps with those calls inlined.

pymunk grows a ``pmFloatArray`` (``realloc``) when a push comes within two
floats of its capacity; every array handed to it here has ``_SLACK`` floats
more than pymunk will ever write, and :meth:`ChipmunkBodyIO.loop` checks that
the arrays are still this module's after each command. The ``Space`` object
is kept, never its C pointer alone, so the C space never outlives the Python
one. ``setup.cfg`` pins the pymunk versions this was tested on (the layouts
are checked at import), and ``tests/environments/test_body_io.py`` checks that
all three I/O classes give the same trajectories.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pymunk
import pymunk.batch as batch

from .batch_io import BatchBodyIO

__all__ = ["ChipmunkBodyIO"]

_BF = batch.BodyFields
_ffi: Any = batch.ffi
_lib: Any = batch.lib
_POSE_FIELDS = _BF.ANGLE | _BF.POSITION
_VEL_FIELDS = _BF.VELOCITY | _BF.ANGULAR_VELOCITY
_FORCE_FIELDS = _BF.FORCE | _BF.TORQUE


def _check_layout(fields: batch.BodyFields, order: Sequence[batch.BodyFields]) -> None:
    layout = batch.get_body_layout(fields)
    got = [layout[f][0] for f in order]
    if layout.float_stride != 3 or got != sorted(got) or got[0] != 0:
        raise ImportError("pymunk.batch packs %s differently from pymunk 7.4; chipmunk_io.py was written for 7.4"
                          % fields)


_check_layout(_POSE_FIELDS, [_BF.ANGLE, _BF.POSITION])  # (angle, x, y)
_check_layout(_VEL_FIELDS, [_BF.VELOCITY, _BF.ANGULAR_VELOCITY])  # (vx, vy, w)
_check_layout(_FORCE_FIELDS, [_BF.FORCE, _BF.TORQUE])  # (fx, fy, torque)
_POSE_COLS = np.array([1, 2, 0])  # x, y, angle of an (angle, x, y) record


class ChipmunkBodyIO(BatchBodyIO):
    """Body I/O and the step loop through Chipmunk's C functions (the interface of ``BatchBodyIO``)."""

    #: floats past the end of every array handed to pymunk (it reallocates within 2 of the end)
    _SLACK = 8

    def __init__(self, space: pymunk.Space, bodies: Sequence[pymunk.Body], lin: np.ndarray, ang: np.ndarray,
                 object_body: pymunk.Body | None, h: float) -> None:
        self._get_fn = _ffi.addressof(_lib, "pmSpaceBodyGetIteratorFuncBatched")
        self._set_fn = _ffi.addressof(_lib, "pmSpaceBodySetIteratorFuncBatched")
        self._no_ints_mem = _ffi.new("uintptr_t[]", self._SLACK)  # no integer field is read or written
        self._no_ints = _ffi.new("pmIntArray *")
        self._no_ints.arr = self._no_ints_mem
        self._no_ints.max = self._SLACK
        self._recording = np.zeros(0)
        self._recorded_steps = 0
        self._pose_data: Any = None  # (BatchBodyIO.__init__ refreshes before the arrays below exist)
        super().__init__(space, bodies, lin, ang, object_body, h)
        n3 = 3 * self._n_rows
        self._n3 = n3
        # pymunk's row order, as BatchBodyIO's: the current pose (angle, x, y) and velocity of every row
        self._pose_mem = np.zeros(n3 + self._SLACK)
        self._vel_mem = np.zeros(n3 + self._SLACK)
        self._force_mem = np.zeros(n3 + self._SLACK)
        self._pose_rows = self._pose_mem[:n3].reshape(-1, 3)
        self._vel_rows = self._vel_mem[:n3].reshape(-1, 3)
        self._force_rows = self._force_mem[:n3].reshape(-1, 3)
        self._pose_arr, self._pose_data = self._float_array(_POSE_FIELDS, self._pose_mem)
        self._vel_arr, self._vel_data = self._float_array(_VEL_FIELDS, self._vel_mem)
        self._force_arr, self._force_data = self._float_array(_FORCE_FIELDS, self._force_mem)
        self.refresh()

    def _float_array(self, fields: batch.BodyFields, mem: np.ndarray) -> tuple[Any, Any]:
        """A ``pmFloatArray`` over ``mem`` and the ``pmBatchedData`` that reads or writes ``fields`` through it."""
        arr = _ffi.new("pmFloatArray *")
        arr.arr = _ffi.cast("cpFloat *", _ffi.from_buffer(mem))
        arr.max = len(mem)
        arr.num = 0
        data = _ffi.new("pmBatchedData *")
        data.fields = fields.value
        data.floatArray = arr
        data.intArray = self._no_ints
        return arr, data

    def _read(self, data: Any, arr: Any) -> None:
        arr.num = 0
        _lib.cpSpaceEachBody(self._pymunk_space._space, self._get_fn, data)

    def refresh(self) -> None:
        if self._pose_data is None:
            return
        self._read(self._pose_data, self._pose_arr)
        self._read(self._vel_data, self._vel_arr)
        if self._pose_arr.num != self._n3 or self._vel_arr.num != self._n3:
            raise RuntimeError("pymunk's space holds %d bodies; this world was built with %d"
                               % (self._vel_arr.num // 3, self._n_rows))

    def apply_damping(self) -> None:
        np.multiply(self._vel_rows, self._coef, out=self._force_rows)
        self._force_arr.num = 0  # (a write reads from index num on)
        _lib.cpSpaceEachBody(self._pymunk_space._space, self._set_fn, self._force_data)

    def _current_pose_rows(self) -> np.ndarray:
        """(n_rows, 3) current (angle, x, y): the last recorded step's while a loop runs."""
        k = self._recorded_steps
        if k:
            return self._recording[(k - 1) * self._n3:k * self._n3].reshape(-1, 3)
        return self._pose_rows

    def poses(self) -> np.ndarray:
        return self._current_pose_rows()[self._rows[:, None], _POSE_COLS[None, :]]

    def velocities(self) -> np.ndarray:
        return self._vel_rows[self._rows]

    def angles(self) -> np.ndarray:
        return self._current_pose_rows()[self._rows, 0]

    def angular_velocities(self) -> np.ndarray:
        return self._vel_rows[self._rows, 2]

    def start_recording(self) -> None:
        raise NotImplementedError("ChipmunkBodyIO records inside loop()")

    def record(self) -> None:
        raise NotImplementedError("ChipmunkBodyIO records inside loop()")

    def loop(self, step: Callable[[float], None], h: float, n_substeps: int, n_steps: int,
             before_step: Callable[[int], bool | None] | None = None,
             stop: Callable[[int], bool | None] | None = None,
             at: Mapping[int, Callable[[], Any]] | None = None) -> int:
        """:func:`~.body_io.run_loop` with every per-step call inlined; ``step`` (``Space.step``) is not used.

        Chipmunk's ``cpSpaceStep`` is called directly: ``Space.step`` adds only
        the bookkeeping of bodies, shapes and callbacks added or removed during
        a step, which no world does.
        """
        self.refresh()
        n3 = self._n3
        recording = np.zeros(n_steps * n3 + self._SLACK)  # every step's poses, appended by pymunk
        pose_arr = self._pose_arr
        pose_arr.arr = _ffi.cast("cpFloat *", _ffi.from_buffer(recording))
        pose_arr.max = len(recording)
        pose_arr.num = 0
        self._recording = recording
        self._recorded_steps = 0
        self._poses = []
        self._marks = []
        self._arb_buf.clear()
        cp = self._pymunk_space._space
        each_body, cp_step = _lib.cpSpaceEachBody, _lib.cpSpaceStep
        get_fn, set_fn = self._get_fn, self._set_fn
        pose_data, vel_data, force_data = self._pose_data, self._vel_data, self._force_data
        vel_arr, force_arr = self._vel_arr, self._force_arr
        vel, coef, force = self._vel_rows, self._coef, self._force_rows
        multiply = np.multiply
        track = self._object_id is not None
        substeps = range(n_substeps)
        t = 0
        try:
            while t < n_steps:
                if at is not None and t in at:
                    at[t]()
                if before_step is not None and before_step(t):
                    break
                for _ in substeps:
                    multiply(vel, coef, out=force)  # damping forces from the current velocities
                    force_arr.num = 0
                    each_body(cp, set_fn, force_data)
                    cp_step(cp, h)
                    vel_arr.num = 0
                    each_body(cp, get_fn, vel_data)
                each_body(cp, get_fn, pose_data)  # appends this step's poses to the recording
                self._recorded_steps = t = t + 1
                if track:
                    self.record_arbiters()
                if stop is not None and stop(t - 1):
                    break
        finally:
            moved = pose_arr.arr != _ffi.cast("cpFloat *", _ffi.from_buffer(recording))
            self._recorded_steps = 0
            if t:
                self._pose_rows[...] = recording[(t - 1) * n3:t * n3].reshape(-1, 3)
            pose_arr.arr = _ffi.cast("cpFloat *", _ffi.from_buffer(self._pose_mem))
            pose_arr.max = len(self._pose_mem)
            pose_arr.num = n3
        if moved or vel_arr.arr != _ffi.cast("cpFloat *", _ffi.from_buffer(self._vel_mem)):
            raise RuntimeError("pymunk reallocated an array of this module's: chipmunk_io.py needs more _SLACK")
        self._poses = [recording[:t * n3].reshape(t, n3)]
        return t
