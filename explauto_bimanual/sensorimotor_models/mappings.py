"""The paper's mappings, with named inputs and outputs (§2.1, §2.3, §3.3).

Each mapping wraps a :class:`~.context_nn.ContextNearestNeighbor` whose
sensorimotor vector is laid out in named blocks, and offers ``predict``
(forward), ``inverse`` and ``certainty`` in those terms:

===========================  ======================================================  ==============================
mapping                      paper                                                   layout (motor side | sensory)
===========================  ======================================================  ==============================
:class:`AbsoluteMap`         f^abs(m) = s_i; g^abs(s_i) = m                           m | s
:class:`DeltaMotorMap`       f^Δm(m, Δm) = <m, s_i, Δs_i>; g^Δm(m, s_i, Δs_i) = Δm    m, Δm | s, Δs
:func:`TwoSIPMap`            f_ij(s_j, Δs_j, s_i) = <s_i, Δs_i>                       p_j, v_j | p_i, v_i
:func:`ThreeSIPMap`          f_ijk(s_j, s_k, Δs_j, Δs_k, s_i) = <s_i, Δs_i>           p_j, p_k, v_j, v_k | p_i, v_i
:func:`TwoPointMap`          f_{6,7,j}(s_j, Δs_j, s6, s7) = <s6, s7, Δs6, Δs7>        p_j, v_j | p6, p7, v6, v7
:func:`BimanualMap`          f(Δs_0, Δs_3, s_6) = <s_6, Δs_6, α>                      v_0, v_3 | p_6, v_6, α
===========================  ======================================================  ==============================

``p`` are SIP positions, ``v`` SIP velocities (the sensing's ``|v| <= 1``
signal), ``Δs`` of the delta motor map is the displacement of the SIPs during
the delta command (as in the authors' code), ``α`` the object's rotation.
Context (the position of the SIP acted on) sits on the sensory side, as in
explauto's ``mdmsds`` convention, so the same tuple answers forward and
inverse queries.

Examples
--------
>>> f = TwoSIPMap(6, 0, random_state=0)
>>> f.update(actuator_pos=[[0.5, 1.0]], actuator_vel=[[-0.3, 0.0]], target_pos=[[0.0, 1.0]], target_vel=[[-0.2, 0.0]])
True
>>> velocity, alpha = f.predict(actuator_pos=[[0.5, 1.1]], actuator_vel=[[-0.3, 0.0]], target_pos=[[0.0, 1.0]])
>>> velocity.tolist(), alpha
([[-0.2, 0.0]], None)
>>> f.inverse(target_pos=[[0.0, 1.0]], target_vel=[[-0.2, 0.0]])[1].tolist()  # (positions, velocities) of s_0
[[-0.3, 0.0]]
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from explauto.utils.config import Configuration

from explauto_bimanual._io import (
    FileFormatError,
    expect_array,
    expect_meta,
    file_contents,
    load_npz,
    save_npz,
)
from explauto_bimanual._validation import RandomStateLike, check_array, check_int, check_real

from .context_nn import ContextNearestNeighbor
from .layout import Block, Layout, stack_blocks

__all__ = [
    "AbsoluteMap",
    "BimanualMap",
    "DeltaMotorMap",
    "Layout",
    "SensoryMap",
    "ThreeSIPMap",
    "TwoPointMap",
    "TwoSIPMap",
    "POSITION_BOUNDS",
]

#: Default bounds of SIP positions: the original's x_lim, y_lim.
POSITION_BOUNDS = ((-4.0, -1.5), (4.0, 5.5))
#: Default bound of SIP velocities used for the model's bounds (the original's v_lim).
V_LIM = 0.3
#: Bound of the object rotation during one action (the original's ±pi/4).
ALPHA_LIM = np.pi / 4

#: ((x_lo, y_lo), (x_hi, y_hi)) bounds of SIP positions.
Bounds = tuple[tuple[float, float], tuple[float, float]]

_FORMAT = "explauto-bimanual/sensorimotor-map"
_VERSION = 1

_M = TypeVar("_M", bound="_Map")


class _Map:
    """Common machinery of the named mappings."""

    layout: Layout

    def _init_args(self) -> dict[str, Any]:
        """The constructor arguments that rebuild this mapping (saved with it)."""
        raise NotImplementedError

    def _init_model(self, sigma_explo_ratio: float, normalize: bool, update_threshold: float | None,
                    random_state: RandomStateLike, k: int) -> None:
        self.sigma_explo_ratio = sigma_explo_ratio
        self.normalize = normalize
        self.update_threshold = update_threshold
        self.random_state = random_state
        # No random bootstrap outputs: a mapping answers from its first tuple on.
        self.model = ContextNearestNeighbor(self.layout.conf(), sigma_explo_ratio=sigma_explo_ratio,
                                            normalize=normalize, k=k, update_threshold=update_threshold,
                                            random_state=random_state, bootstrap_random=False)
        # (in names, out names) -> (in dims, out dims, in widths), computed once per query shape
        self._query_dims: dict[tuple[tuple[str, ...], tuple[str, ...]], tuple[list[int], list[int], list[int]]] = {}

    # the explauto model's conf describes the layout
    @property
    def conf(self) -> Configuration:
        """The model's configuration (the layout's bounds)."""
        return self.model.conf

    def size(self) -> int:
        """Number of stored tuples."""
        return self.model.size()

    def __len__(self) -> int:
        return self.model.size()

    @property
    def mode(self) -> str:
        """The model's mode, 'explore' or 'exploit'."""
        return self.model.mode

    @mode.setter
    def mode(self, value: str) -> None:
        self.model.mode = value

    def _query(self, in_names: list[str], in_values: list, out_names: list[str]) -> np.ndarray:
        key = (tuple(in_names), tuple(out_names))
        dims = self._query_dims.get(key)
        if dims is None:
            dims = self._query_dims[key] = (self.layout.of(*in_names), self.layout.of(*out_names),
                                            [self.layout.width(n) for n in in_names])
        in_dims, out_dims, widths = dims
        X = stack_blocks(in_values, widths, type(self).__name__)
        if X.ndim == 1:
            return self.model.infer(in_dims, out_dims, X)
        return self.model.infer_batch(in_dims, out_dims, X)

    def _certainty(self, in_names: list[str], in_values: list[Any], normalized: bool = True) -> np.ndarray:
        X = stack_blocks(in_values, [self.layout.width(n) for n in in_names], type(self).__name__)
        return self.model.certainty(self.layout.of(*in_names), X, normalized=normalized)

    def _update(self, values: list[Any], threshold: float | None) -> bool:
        vals = stack_blocks(values, [self.layout.width(n) for n, *_ in self.layout.motor + self.layout.sensory],
                            type(self).__name__)
        if vals.ndim != 1:
            raise ValueError("%s.update stores one tuple at a time" % type(self).__name__)
        return self.model.update(vals[: self.layout.n_motor], vals[self.layout.n_motor:], threshold=threshold)

    def tuples(self) -> dict[str, np.ndarray]:
        """The stored tuples as a dict of named arrays (n, width)."""
        data = self.model.store.data
        return {name: data[:, dims].copy() for name, dims in self.layout.dims.items()}

    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The model's state (see :meth:`ContextNearestNeighbor.get_state`)."""
        return self.model.get_state()

    def set_state(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        """Restore :meth:`get_state`'s output, whose model record must be this mapping's model's."""
        if not isinstance(meta, dict) or meta.get("params") != json.loads(json.dumps(self.model.get_params())):
            raise ValueError("%s.set_state: the model parameters %.200r are not this mapping's %r"
                             % (type(self).__name__, meta.get("params") if isinstance(meta, dict) else meta,
                                self.model.get_params()))
        conf = meta.get("conf")
        if not isinstance(conf, dict) or any(np.asarray(conf.get(k), dtype=float).tolist()
                                             != np.asarray(getattr(self.model.conf, k), dtype=float).tolist()
                                             for k in ("m_mins", "m_maxs", "s_mins", "s_maxs")):
            raise ValueError("%s.set_state: the model bounds %.200r are not this mapping's" % (type(self).__name__,
                                                                                              conf))
        self.model.set_state(arrays, meta)

    def save(self, path: str | os.PathLike) -> None:
        """Write the mapping to ``path`` (npz + JSON metadata; see :mod:`explauto_bimanual._io`)."""
        arrays, meta = self.model.get_state()
        meta["map"] = {"class": type(self).__name__, "init": self._init_args()}
        save_npz(path, arrays, meta, fmt=_FORMAT, version=_VERSION)

    @classmethod
    def load(cls: type[_M], path: str | os.PathLike) -> _M:
        """Read a mapping written by :meth:`save` (of this class or a subclass; never unpickles anything)."""
        arrays, meta = load_npz(path, fmt=_FORMAT, version=_VERSION)
        info = expect_meta(meta, "map", path, dict)
        classes = {c.__name__: c for c in (AbsoluteMap, DeltaMotorMap, SensoryMap)}
        name = info.get("class")
        if not isinstance(name, str) or name not in classes:
            raise FileFormatError("%r holds an unknown mapping class %.100r" % (path, name))
        if cls is not _Map and not issubclass(classes[name], cls):
            raise FileFormatError("%r holds a %s, not a %s" % (path, name, cls.__name__))
        init = expect_meta(info, "init", path, dict)
        expect_meta(meta, "rng", path, dict)
        with file_contents(path, "%s file" % name):
            obj = classes[name](**_json_to_init(init))
            expect_array(arrays, "rows", path, shape=(None, obj.model.conf.ndims))
            obj.set_state(arrays, meta)
        return cast(_M, obj)

    def _common_init(self) -> dict[str, Any]:
        return dict(sigma_explo_ratio=self.sigma_explo_ratio, normalize=self.normalize,
                    update_threshold=self.update_threshold, n_neighbors=self.model.k)


def _json_to_init(init: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in init.items():
        if isinstance(v, list):
            out[k] = [tuple(x) if isinstance(x, list) else x for x in v]
        else:
            out[k] = v
    return out


class AbsoluteMap(_Map):
    """f^abs(m) = <s_i>: joint angles to SIP positions (and its inverse g^abs).

    Parameters
    ----------
    m_mins, m_maxs : array-like
        Joint bounds (e.g. ``env.conf.m_mins``).
    n_sips : int
        Number of SIP positions in ``s`` (2 values each).
    position_bounds : ((x_lo, y_lo), (x_hi, y_hi))
    sigma_explo_ratio, normalize, update_threshold, random_state
        See :class:`~.context_nn.ContextNearestNeighbor`.
    n_neighbors : int, default=1
        Neighbours averaged per query (the model's ``k``).
    """

    def __init__(self, m_mins: npt.ArrayLike, m_maxs: npt.ArrayLike, n_sips: int = 2, *,
                 position_bounds: Bounds = POSITION_BOUNDS, sigma_explo_ratio: float = 0.0, normalize: bool = False,
                 update_threshold: float | None = None, random_state: RandomStateLike = None,
                 n_neighbors: int = 1) -> None:
        lo = check_array(m_mins, "m_mins", shape=(None,), owner="AbsoluteMap")
        hi = check_array(m_maxs, "m_maxs", shape=(len(lo),), owner="AbsoluteMap")
        self.n_sips = check_int(n_sips, "n_sips", low=1, high=1000, owner="AbsoluteMap")
        self.position_bounds = tuple(tuple(float(v) for v in b) for b in position_bounds)
        (xl, yl), (xh, yh) = self.position_bounds
        self.layout = Layout([("m", len(lo), lo, hi)],
                             [("s", 2 * self.n_sips, np.tile([xl, yl], self.n_sips), np.tile([xh, yh], self.n_sips))])
        self._m = (lo.tolist(), hi.tolist())
        self._init_model(sigma_explo_ratio, normalize, update_threshold, random_state, n_neighbors)

    def _init_args(self) -> dict[str, Any]:
        return dict(m_mins=self._m[0], m_maxs=self._m[1], n_sips=self.n_sips,
                    position_bounds=[list(b) for b in self.position_bounds], **self._common_init())

    def predict(self, m: npt.ArrayLike) -> np.ndarray:
        """SIP positions (flattened) predicted for joint angles ``m`` (one or a batch)."""
        return self._query(["m"], [m], ["s"])

    def inverse(self, s_goal: npt.ArrayLike) -> np.ndarray:
        """Joint angles whose stored outcome is nearest to ``s_goal``."""
        return self._query(["s"], [s_goal], ["m"])

    def inverse_lookup(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
        """``(rows, s_columns, m_columns, bound)`` when :meth:`inverse` is exactly ``rows[i, m_columns]`` of the
        stored tuple ``i`` whose ``rows[i, s_columns]`` is nearest to the goal (ties to the lowest index) for every
        finite goal within ``bound``; None when it is not a plain nearest-neighbour lookup (see
        :meth:`.ContextNearestNeighbor.nearest_lookup`). ``rows`` is a read-only view of the stored tuples, valid
        until the next update."""
        s_dims = self.layout.of("s")
        found = self.model.nearest_lookup(s_dims)
        if found is None:
            return None
        return found[0], np.array(s_dims), np.array(self.layout.of("m")), found[1]

    def certainty(self, m: npt.ArrayLike | None = None, s: npt.ArrayLike | None = None,
                  normalized: bool = True) -> np.ndarray:
        """Distance of ``m`` (forward) or ``s`` (inverse query) to the nearest stored one."""
        if (m is None) == (s is None):
            raise ValueError("AbsoluteMap.certainty needs exactly one of 'm' and 's'")
        return self._certainty(["m"], [m], normalized) if m is not None else self._certainty(["s"], [s], normalized)

    def update(self, m: npt.ArrayLike, s: npt.ArrayLike, threshold: float | None = None) -> bool:
        """Store ``(m, s)`` (with a threshold, only if the forward prediction error exceeds it)."""
        return self._update([m, s], threshold)


class DeltaMotorMap(_Map):
    """f^Δm(m, Δm) = <m, s, Δs> and g^Δm(m, s, Δs) = Δm (paper eq. 2).

    Tuples are ``(m, dm | s, ds)``: joint angles and delta command, SIP
    positions before the command and their displacement during it.

    Parameters
    ----------
    m_mins, m_maxs : array-like
        Joint bounds.
    n_sips : int
        SIPs in ``s`` (2 values each), e.g. 2 for <s0, s3>.
    dm_limit, ds_limit : float
        Bounds of ``dm`` (1) and ``ds`` (1).
    """

    def __init__(self, m_mins: npt.ArrayLike, m_maxs: npt.ArrayLike, n_sips: int = 2, *, dm_limit: float = 1.0,
                 ds_limit: float = 1.0, position_bounds: Bounds = POSITION_BOUNDS, sigma_explo_ratio: float = 0.0,
                 normalize: bool = False, update_threshold: float | None = None, random_state: RandomStateLike = None,
                 n_neighbors: int = 1) -> None:
        lo = check_array(m_mins, "m_mins", shape=(None,), owner="DeltaMotorMap")
        hi = check_array(m_maxs, "m_maxs", shape=(len(lo),), owner="DeltaMotorMap")
        self.n_sips = check_int(n_sips, "n_sips", low=1, high=1000, owner="DeltaMotorMap")
        self.dm_limit = check_real(dm_limit, "dm_limit", low=0, low_inclusive=False, owner="DeltaMotorMap")
        self.ds_limit = check_real(ds_limit, "ds_limit", low=0, low_inclusive=False, owner="DeltaMotorMap")
        self.position_bounds = tuple(tuple(float(v) for v in b) for b in position_bounds)
        (xl, yl), (xh, yh) = self.position_bounds
        n = len(lo)
        ns = 2 * self.n_sips
        self.layout = Layout([("m", n, lo, hi), ("dm", n, -self.dm_limit, self.dm_limit)],
                             [("s", ns, np.tile([xl, yl], self.n_sips), np.tile([xh, yh], self.n_sips)),
                              ("ds", ns, -self.ds_limit, self.ds_limit)])
        self._m = (lo.tolist(), hi.tolist())
        self._init_model(sigma_explo_ratio, normalize, update_threshold, random_state, n_neighbors)

    def _init_args(self) -> dict[str, Any]:
        return dict(m_mins=self._m[0], m_maxs=self._m[1], n_sips=self.n_sips, dm_limit=self.dm_limit,
                    ds_limit=self.ds_limit, position_bounds=[list(b) for b in self.position_bounds],
                    **self._common_init())

    @property
    def n_joints(self) -> int:
        """Number of joints (the width of ``m``)."""
        return self.layout.width("m")

    def predict(self, m: npt.ArrayLike, dm: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(s, ds) predicted for applying ``dm`` at joint angles ``m`` (forward f^Δm)."""
        out = self._query(["m", "dm"], [m, dm], ["s", "ds"])
        ns = 2 * self.n_sips
        return out[..., :ns], out[..., ns:]

    def inverse(self, m: npt.ArrayLike, s: npt.ArrayLike, ds_goal: npt.ArrayLike) -> np.ndarray:
        """Δm to apply at ``m`` (SIPs at ``s``) to move them by ``ds_goal`` (g^Δm)."""
        return self._query(["m", "s", "ds"], [m, s, ds_goal], ["dm"])

    def inverse_from_sensory(self, s: npt.ArrayLike, ds_goal: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(m, Δm) of the stored tuple nearest to ``(s, ds_goal)``: where to be and what to do."""
        out = self._query(["s", "ds"], [s, ds_goal], ["m", "dm"])
        n = self.n_joints
        return out[..., :n], out[..., n:]

    def certainty(self, m: npt.ArrayLike, s: npt.ArrayLike | None = None, ds: npt.ArrayLike | None = None,
                  dm: npt.ArrayLike | None = None, normalized: bool = True) -> np.ndarray:
        """Distance to the nearest stored input of the forward (``m, dm``) or inverse (``m, s, ds``) query."""
        if dm is not None:
            return self._certainty(["m", "dm"], [m, dm], normalized)
        if s is None or ds is None:
            raise ValueError("DeltaMotorMap.certainty needs 'dm' (forward) or 's' and 'ds' (inverse)")
        return self._certainty(["m", "s", "ds"], [m, s, ds], normalized)

    def update(self, m: npt.ArrayLike, dm: npt.ArrayLike, s: npt.ArrayLike, ds: npt.ArrayLike,
               threshold: float | None = None) -> bool:
        """Store ``(m, dm | s, ds)`` (with a threshold, only if the forward prediction error exceeds it)."""
        return self._update([m, dm, s, ds], threshold)


class SensoryMap(_Map):
    """A purely sensory mapping between actuator SIPs and target SIPs (paper eqs. 3-4, §3.3).

    Tuples are ``(actuator positions, actuator velocities | target positions,
    target velocities[, alpha])``: how the target SIPs (e.g. the object's s6,
    s7) move when the actuator SIPs (e.g. end-effectors s0, s3) move while at
    given positions.

    Parameters
    ----------
    actuators : sequence of int
        SIP indices of the actuators (``j``, ``k``).
    targets : sequence of int
        SIP indices of the targets (``i``; the object's centre and corner for a
        two-point map).
    actuator_positions : bool, default=True
        Include the actuators' positions as inputs (False for the simplified
        bimanual mapping f(Δs_0, Δs_3, s_6)).
    rotation : bool, default=False
        Add the object rotation α as a sensory output.
    v_limit, alpha_limit : float
        Model bounds of velocities (0.3, the original's v_lim) and of α (π/4).
    """

    def __init__(self, actuators: Sequence[int], targets: Sequence[int], *, actuator_positions: bool = True,
                 rotation: bool = False, position_bounds: Bounds = POSITION_BOUNDS, v_limit: float = V_LIM,
                 alpha_limit: float = ALPHA_LIM, sigma_explo_ratio: float = 0.0, normalize: bool = False,
                 update_threshold: float | None = None, random_state: RandomStateLike = None,
                 n_neighbors: int = 1) -> None:
        owner = "SensoryMap"
        self.actuators = tuple(check_int(a, "actuators", low=0, high=10**6, owner=owner) for a in actuators)
        self.targets = tuple(check_int(t, "targets", low=0, high=10**6, owner=owner) for t in targets)
        if not self.actuators or not self.targets:
            raise ValueError("The 'actuators' and 'targets' parameters of SensoryMap must not be empty.")
        if set(self.actuators) & set(self.targets) or len(set(self.actuators)) != len(self.actuators) or \
                len(set(self.targets)) != len(self.targets):
            raise ValueError("SensoryMap actuators %r and targets %r must be distinct SIPs"
                             % (self.actuators, self.targets))
        self.actuator_positions = bool(actuator_positions)
        self.rotation = bool(rotation)
        self.position_bounds = tuple(tuple(float(v) for v in b) for b in position_bounds)
        self.v_limit = check_real(v_limit, "v_limit", low=0, low_inclusive=False, owner=owner)
        self.alpha_limit = check_real(alpha_limit, "alpha_limit", low=0, low_inclusive=False, owner=owner)
        (xl, yl), (xh, yh) = self.position_bounds
        na, nt = len(self.actuators), len(self.targets)
        motor: list[Block] = []
        if self.actuator_positions:
            motor.append(("actuator_pos", 2 * na, np.tile([xl, yl], na), np.tile([xh, yh], na)))
        motor.append(("actuator_vel", 2 * na, -self.v_limit, self.v_limit))
        sensory: list[Block] = [("target_pos", 2 * nt, np.tile([xl, yl], nt), np.tile([xh, yh], nt)),
                   ("target_vel", 2 * nt, -self.v_limit, self.v_limit)]
        if self.rotation:
            sensory.append(("alpha", 1, -self.alpha_limit, self.alpha_limit))
        self.layout = Layout(motor, sensory)
        self._init_model(sigma_explo_ratio, normalize, update_threshold, random_state, n_neighbors)

    def _init_args(self) -> dict[str, Any]:
        return dict(actuators=list(self.actuators), targets=list(self.targets),
                    actuator_positions=self.actuator_positions, rotation=self.rotation,
                    position_bounds=[list(b) for b in self.position_bounds], v_limit=self.v_limit,
                    alpha_limit=self.alpha_limit, **self._common_init())

    def _in_forward(self, actuator_pos: Any, actuator_vel: Any, target_pos: Any) -> tuple[list[str], list[Any]]:
        names: list[str] = []
        vals: list[Any] = []
        if self.actuator_positions:
            if actuator_pos is None:
                raise ValueError("%s needs 'actuator_pos'" % type(self).__name__)
            names.append("actuator_pos")
            vals.append(actuator_pos)
        names += ["actuator_vel", "target_pos"]
        vals += [actuator_vel, target_pos]
        return names, vals

    def predict(self, actuator_vel: npt.ArrayLike, target_pos: npt.ArrayLike,
                actuator_pos: npt.ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Target velocities (and α) predicted for actuator velocities at given positions (forward).

        Returns ``(target_vel, alpha)`` with ``alpha`` None without rotation;
        ``target_vel`` has shape (n_targets, 2) (or a batch of them).
        """
        names, vals = self._in_forward(actuator_pos, actuator_vel, target_pos)
        outs = ["target_vel"] + (["alpha"] if self.rotation else [])
        out = self._query(names, vals, outs)
        nt = len(self.targets)
        vel = out[..., : 2 * nt].reshape(out.shape[:-1] + (nt, 2))
        return vel, (out[..., 2 * nt] if self.rotation else None)

    def inverse(self, target_pos: npt.ArrayLike, target_vel: npt.ArrayLike, alpha: npt.ArrayLike | None = None,
                actuator_pos: npt.ArrayLike | None = None) -> tuple[np.ndarray | None, np.ndarray]:
        """Actuator movement that makes the targets move with ``target_vel`` (and rotate by ``alpha``).

        With ``actuator_pos`` given (and part of the inputs) only velocities
        are inferred; otherwise both where to act and how.

        Returns ``(actuator_pos, actuator_vel)``, each (n_actuators, 2) (or
        batched); ``actuator_pos`` is the given one when provided, None when
        positions are not part of this mapping.
        """
        names = ["target_pos", "target_vel"]
        vals: list[Any] = [target_pos, target_vel]
        if self.rotation:
            if alpha is None:
                raise ValueError("%s.inverse needs 'alpha' (the wanted rotation)" % type(self).__name__)
            names.append("alpha")
            vals.append(np.asarray(alpha, dtype=float)[..., None] if np.ndim(alpha) else [alpha])
        outs = ["actuator_vel"]
        given_pos = actuator_pos is not None and self.actuator_positions
        if given_pos:
            names.append("actuator_pos")
            vals.append(actuator_pos)
        elif self.actuator_positions:
            outs = ["actuator_pos", "actuator_vel"]
        out = self._query(names, vals, outs)
        na = len(self.actuators)
        shape = out.shape[:-1] + (na, 2)
        if outs[0] == "actuator_pos":
            return out[..., : 2 * na].reshape(shape), out[..., 2 * na:].reshape(shape)
        vel = out.reshape(shape)
        return (np.asarray(actuator_pos, dtype=float) if given_pos else None), vel

    def certainty(self, actuator_vel: npt.ArrayLike, target_pos: npt.ArrayLike,
                  actuator_pos: npt.ArrayLike | None = None, normalized: bool = True) -> np.ndarray:
        """Distance of a forward query's input to the nearest stored input (small = certain)."""
        names, vals = self._in_forward(actuator_pos, actuator_vel, target_pos)
        return self._certainty(names, vals, normalized)

    def inverse_certainty(self, target_pos: npt.ArrayLike, target_vel: npt.ArrayLike,
                          alpha: npt.ArrayLike | None = None, normalized: bool = True) -> np.ndarray:
        """Distance of an inverse query's input (target positions, velocities[, α]) to the nearest stored one."""
        names = ["target_pos", "target_vel"] + (["alpha"] if self.rotation else [])
        vals: list[Any] = [target_pos, target_vel]
        if self.rotation:
            vals.append(np.asarray(alpha, dtype=float)[..., None] if alpha is not None and np.ndim(alpha) else [alpha])
        return self._certainty(names, vals, normalized)

    def update(self, actuator_vel: npt.ArrayLike, target_pos: npt.ArrayLike, target_vel: npt.ArrayLike,
               actuator_pos: npt.ArrayLike | None = None, alpha: float | None = None,
               threshold: float | None = None) -> bool:
        """Store one observed tuple; with a ``threshold`` (or ``update_threshold``) only when
        :meth:`prediction_error` exceeds it. Returns True when stored."""
        vals = []
        if self.actuator_positions:
            if actuator_pos is None:
                raise ValueError("%s.update needs 'actuator_pos'" % type(self).__name__)
            vals.append(actuator_pos)
        vals += [actuator_vel, target_pos, target_vel]
        if self.rotation:
            if alpha is None:
                raise ValueError("%s.update needs 'alpha'" % type(self).__name__)
            vals.append([alpha])
        v = stack_blocks(vals, [self.layout.width(n) for n, *_ in self.layout.motor + self.layout.sensory],
                         type(self).__name__)
        if v.ndim != 1:
            raise ValueError("%s.update stores one tuple at a time" % type(self).__name__)
        th = self.update_threshold if threshold is None else threshold
        if th is None:
            return self.model.update(v[: self.layout.n_motor], v[self.layout.n_motor:])
        if self.size() > 0 and self._error(v) <= th:
            return False
        # the threshold was applied with the paper's error: the model stores the tuple without its own test
        saved, self.model.update_threshold = self.model.update_threshold, None
        try:
            return self.model.update(v[: self.layout.n_motor], v[self.layout.n_motor:])
        finally:
            self.model.update_threshold = saved

    def _error(self, v: np.ndarray) -> float:
        """:meth:`prediction_error` of one whole tuple ``v`` (layout order: its index is the layout's dim)."""
        in_dims = self._forward_dims()
        out_dims = self.layout.of(*self._outputs())
        i = self.model.nearest_index(in_dims, v[in_dims])
        diff = self.model.store.data[i, out_dims] - v[out_dims]
        if self.normalize:
            diff = diff / self.model._ranges[out_dims]
        return float(np.sqrt(diff @ diff))

    def _forward_dims(self) -> list[int]:
        names = (["actuator_pos"] if self.actuator_positions else []) + ["actuator_vel", "target_pos"]
        return self.layout.of(*names)

    def _outputs(self) -> list[str]:
        return ["target_pos", "target_vel"] + (["alpha"] if self.rotation else [])

    def prediction_error(self, actuator_vel: npt.ArrayLike, target_pos: npt.ArrayLike, target_vel: npt.ArrayLike,
                         actuator_pos: npt.ArrayLike | None = None, alpha: float | None = None) -> float:
        """The paper's error |<s_i, Δs_i> - f(s_j, Δs_j, s_i)| of one observation (inf while empty).

        The forward query uses the actuators and the target positions; the
        error compares the stored (target positions, velocities[, α]) of the
        nearest tuple with the observed ones.
        """
        if self.size() == 0:
            return np.inf
        names, vals = self._in_forward(actuator_pos, actuator_vel, target_pos)
        outs = self._outputs()
        x = stack_blocks(vals, [self.layout.width(n) for n in names], type(self).__name__)
        in_dims = self.layout.of(*names)
        if x.ndim == 1:
            i = self.model.nearest_index(in_dims, x)
        else:  # a batch: the first observation's error
            i = int(np.ravel(self.model.nearest(in_dims, x)[0])[0])
        pred = self.model.store.data[i, self.layout.of(*outs)]
        obs = [target_pos, target_vel] + ([[alpha]] if self.rotation else [])
        o = stack_blocks(obs, [self.layout.width(n) for n in outs], type(self).__name__)
        diff = pred - o
        if self.normalize:
            diff = diff / self.model._ranges[self.layout.of(*outs)]
        return float(np.sqrt(diff @ diff))


def TwoSIPMap(i: int, j: int, **kwargs: Any) -> SensoryMap:
    """f_ij(s_j, Δs_j, s_i) = <s_i, Δs_i>: how SIP ``i`` moves when SIP ``j`` moves (paper eq. 3)."""
    return SensoryMap([j], [i], **kwargs)


def ThreeSIPMap(i: int, j: int, k: int, **kwargs: Any) -> SensoryMap:
    """f_ijk(s_j, s_k, Δs_j, Δs_k, s_i) = <s_i, Δs_i>: two actuators ``j``, ``k`` act on ``i`` (eq. 4)."""
    return SensoryMap([j, k], [i], **kwargs)


def TwoPointMap(j: int, targets: Sequence[int] = (6, 7), **kwargs: Any) -> SensoryMap:
    """f_{6,7,j}(s_j, Δs_j, s6, s7) = <s6, s7, Δs6, Δs7>: two object points, so rotations show (Fig. 6)."""
    return SensoryMap([j], list(targets), **kwargs)


def BimanualMap(left: int = 0, right: int = 3, target: int = 6, **kwargs: Any) -> SensoryMap:
    """The simplified bimanual mapping f(Δs_0, Δs_3, s_6) = <s_6, Δs_6, α> (§3.3)."""
    kwargs.setdefault("rotation", True)
    kwargs.setdefault("actuator_positions", False)
    return SensoryMap([left, right], [target], **kwargs)
