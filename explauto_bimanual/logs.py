"""Persistence of explauto's ``ExperimentLog``: npz arrays + JSON metadata, never pickle.

:func:`save_log` and :func:`load_log` are what ``ExperimentLog.save`` and
``ExperimentLog.from_file`` do once :mod:`explauto_bimanual.compat` has installed
them on explauto's class (explauto's own versions write text-mode pickles, which
fail on Python 3 and are unsafe to load). :func:`log_state` and
:func:`restore_log` are the same contents inside an experiment checkpoint.

Every loader checks a file's contents (:func:`checked_log_contents`) before it
changes a log: a damaged file raises ``FileFormatError`` naming it.

Explauto's ``'pickle'`` mode (its old default, which its tutorials use) is
accepted: ``save(name, 'pickle')`` writes the npz format under a name that says
so (``x.pkl`` becomes ``x.npz``) and warns once with the name it used
(:class:`LogFormatWarning`); ``from_file(name, 'pickle')`` reads that file back.
No pickle is ever written or loaded.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np

from explauto_bimanual._io import conf_from_meta, file_contents, load_npz, save_npz

__all__ = ["LogFormatWarning", "checked_log_contents", "load_log", "log_state", "log_topic_arrays", "log_widths",
           "npz_log_name", "restore_log", "save_log"]

_LOG_FORMAT = "explauto-bimanual/experiment-log"
_LOG_VERSION = 1
_MODES = ("npz", "pickle")
#: Suffixes of pickle files: a log saved under one is written as ``.npz`` instead.
_PICKLE_SUFFIXES = (".pkl", ".pickle", ".p")


class LogFormatWarning(UserWarning):
    """An ExperimentLog was saved or read in the npz format where pickle was asked for or named."""


def npz_log_name(filename: str | os.PathLike[str], mode: str = "npz") -> str:
    """The name :func:`save_log` writes for ``filename``: a pickle suffix (in pickle mode, any suffix) becomes .npz."""
    name = os.fspath(filename)
    root, ext = os.path.splitext(name)
    if ext.lower() in _PICKLE_SUFFIXES:
        return root + ".npz"
    if mode == "pickle" and ext.lower() != ".npz":
        return name + ".npz"
    return name


def _check_mode(mode: Any, owner: str) -> str:
    if mode not in _MODES:
        raise ValueError("The 'mode' parameter of %s must be 'npz' or 'pickle' (which writes and reads the npz format "
                         "too: no pickle is ever written or loaded). Got %r instead." % (owner, mode))
    return str(mode)


def log_topic_arrays(log: Any) -> tuple[dict[str, np.ndarray], dict[str, list]]:
    """An ExperimentLog's topics as ``({'topic:<name>': float array}, {name: nested lists})``.

    Topics whose messages stack into one float array go to the first dict, the
    others (ragged) to the second, JSON-able.
    """
    arrays, ragged = {}, {}
    for topic, messages in log._logs.items():
        try:
            arr = np.asarray(messages, dtype=float)
            if arr.dtype == object:
                raise ValueError
            arrays["topic:" + topic] = arr
        except (ValueError, TypeError):
            ragged[topic] = [np.asarray(m, dtype=float).tolist() for m in messages]
    return arrays, ragged


def save_log(log: Any, filename: str | os.PathLike[str], mode: str = "npz") -> None:
    """Save the ExperimentLog ``log`` atomically (``ExperimentLog.save``), to :func:`npz_log_name` ``(filename, mode)``.

    ``mode`` is ``'npz'`` or ``'pickle'``; both write the npz format. When the
    name written differs from ``filename`` or pickle was asked for, a
    :class:`LogFormatWarning` says which name was used.
    """
    mode = _check_mode(mode, "ExperimentLog.save")
    target = npz_log_name(filename, mode)
    if mode == "pickle" or target != os.fspath(filename):
        warnings.warn("ExperimentLog.save wrote explauto-bimanual's npz log format to %r (no pickle is ever written "
                      "or loaded; ExperimentLog.from_file(%r) reads it)" % (target, target), LogFormatWarning,
                      stacklevel=2)
    arrays, ragged = log_topic_arrays(log)
    conf = log.conf
    meta = {
        "conf": None
        if conf is None
        else {k: np.asarray(getattr(conf, k)).tolist() for k in ("m_mins", "m_maxs", "s_mins", "s_maxs")},
        "expl_dims": [int(d) for d in log.expl_dims],
        "inf_dims": [int(d) for d in log.inf_dims],
        "counts": {k: int(v) for k, v in log.counts.items()},
        "eval_errors": [np.asarray(e, dtype=float).tolist() for e in log.eval_errors],
        "eval_at": [int(t) for t in getattr(log, "eval_at", [])] if hasattr(log, "eval_at") else None,
        "n_purge": int(log.n_purge),
        "ragged_topics": ragged,
        "topics": sorted(log._logs),
    }
    save_npz(target, arrays, meta, fmt=_LOG_FORMAT, version=_LOG_VERSION)


def checked_log_contents(arrays: dict[str, np.ndarray], topics: Any, ragged: Any, counts: Any, eval_errors: Any,
                         eval_at: Any, n_purge: Any, widths: dict[str, int]
                         ) -> tuple[dict[str, list[np.ndarray]], dict[str, int], list[list[float]], list[int] | None]:
    """A saved log's contents, checked: ``(logs, counts, eval_errors, eval_at)``; ValueError if inconsistent.

    ``widths`` maps topics to their message width (``choice``, ``inference``,
    ``motor``, ``sensori``). Values are not checked for finiteness: logs are
    records, and NaN marks e.g. a step without a goal.
    """
    if not (isinstance(topics, list) and all(isinstance(t, str) for t in topics) and isinstance(ragged, dict)):
        raise ValueError("'topics' must be a list of names and 'ragged_topics' a JSON object")
    if not (isinstance(counts, dict) and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0
                                             for v in counts.values())):
        raise ValueError("'counts' must map topics to non-negative ints")
    if isinstance(n_purge, bool) or not isinstance(n_purge, int) or n_purge < 0:
        raise ValueError("'n_purge' must be a non-negative int")
    unlisted = sorted(k for k in arrays if not k.startswith("topic:") or k[6:] not in topics or k[6:] in ragged)
    if unlisted or not set(ragged) <= set(topics):
        raise ValueError("arrays %s (or ragged topics) are not among the listed topics" % unlisted[:5])
    logs = {}
    for topic in topics:
        if topic in ragged:
            if not isinstance(ragged[topic], list):
                raise ValueError("ragged topic %.100r must be a list of messages" % topic)
            messages = [np.asarray(m, dtype=float) for m in ragged[topic]]
        else:
            arr = arrays.get("topic:" + topic)
            if arr is None or arr.ndim < 1:
                raise ValueError("topic %.100r has no array of messages" % topic)
            if topic in widths and (arr.ndim != 2 or arr.shape[1] != widths[topic]):
                raise ValueError("topic %r must hold (n, %d) messages; got shape %s" % (topic, widths[topic],
                                                                                        arr.shape))
            messages = list(arr.astype(float))
        # messages added since the last purge (explauto's add counts each): all of them if never purged
        if len(messages) > counts.get(topic, 0) or (n_purge == 0 and len(messages) != counts.get(topic, 0)):
            raise ValueError("topic %.100r holds %d messages but its count is %.20r"
                             % (topic, len(messages), counts.get(topic)))
        logs[topic] = messages
    if not (isinstance(eval_errors, list) and all(isinstance(e, list) for e in eval_errors)):
        raise ValueError("'eval_errors' must be a list of lists of errors")
    eval_errors = [[float(v) for v in e] for e in eval_errors]
    if eval_at is not None and not (isinstance(eval_at, list) and all(
            isinstance(t, int) and not isinstance(t, bool) and t >= 0 for t in eval_at)):
        raise ValueError("'eval_at' must be a list of non-negative ints")
    return logs, counts, eval_errors, eval_at


def log_widths(conf: Any, expl_dims: list[int], inf_dims: list[int]) -> dict[str, int]:
    """Message widths of explauto's standard log topics."""
    widths = {"choice": len(expl_dims), "inference": len(inf_dims)}
    if conf is not None:
        widths.update(motor=conf.m_ndims, sensori=conf.s_ndims)
    return widths


def load_log(cls: type, filename: str | os.PathLike[str], mode: str = "npz") -> Any:
    """An ExperimentLog (of class ``cls``) read from a file :func:`save_log` wrote (``ExperimentLog.from_file``).

    ``filename`` is read if it exists (it must be in the npz format: a pickle is
    refused with ``FileFormatError``, never loaded); otherwise the name
    :func:`save_log` wrote for it (``x.pkl`` -> ``x.npz``), with a
    :class:`LogFormatWarning`.
    """
    mode = _check_mode(mode, "ExperimentLog.from_file")
    name = os.fspath(filename)
    written = npz_log_name(name, mode)
    if not os.path.exists(name) and written != name and os.path.exists(written):
        warnings.warn("ExperimentLog.from_file read %r, the npz file ExperimentLog.save writes for %r"
                      % (written, name), LogFormatWarning, stacklevel=2)
        filename = written
    arrays, meta = load_npz(filename, fmt=_LOG_FORMAT, version=_LOG_VERSION)
    with file_contents(filename, "ExperimentLog file"):
        c = meta["conf"]
        conf = None if c is None else conf_from_meta(c, filename)
        dims = meta["expl_dims"], meta["inf_dims"]
        if not all(isinstance(d, list) and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in d)
                   for d in dims):
            raise ValueError("expl_dims and inf_dims must be lists of non-negative ints")
        n_purge = meta["n_purge"]
        logs, counts, eval_errors, eval_at = checked_log_contents(
            arrays, meta["topics"], meta["ragged_topics"], meta["counts"], meta["eval_errors"], meta["eval_at"],
            n_purge, log_widths(conf, *dims))
        log = cls(conf, *dims)
    log._logs.clear()
    log._logs.update(logs)
    log.counts.update(counts)
    log.eval_errors = eval_errors
    if eval_at is not None:
        log.eval_at = eval_at
    log.n_purge = n_purge
    return log


def log_state(log: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """A log's contents as ``(arrays, meta)`` for an experiment checkpoint (:func:`restore_log` reads them)."""
    arrays, ragged = log_topic_arrays(log)
    meta = {"counts": {k: int(v) for k, v in log.counts.items()},
            "eval_errors": [[float(e) for e in errs] for errs in log.eval_errors],
            "eval_at": [int(t) for t in getattr(log, "eval_at", [])],
            "topics": sorted(log._logs), "ragged": ragged}
    return arrays, meta


def restore_log(log: Any, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Replace a log's contents by :func:`log_state`'s output, checked first (ValueError, log unchanged)."""
    logs, counts, eval_errors, eval_at = checked_log_contents(
        arrays, meta["topics"], meta["ragged"], meta["counts"], meta["eval_errors"], meta["eval_at"], log.n_purge,
        log_widths(log.conf, log.expl_dims, log.inf_dims))
    if eval_at is None:
        raise ValueError("the log's 'eval_at' must be a list of steps. Got None instead.")
    log._logs.clear()
    log._logs.update(logs)
    log.counts.clear()
    log.counts.update(counts)
    log.eval_errors = eval_errors
    log.eval_at = eval_at
