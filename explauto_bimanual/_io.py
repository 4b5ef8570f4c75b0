"""Safe, atomic persistence: npz arrays plus a JSON metadata record.

Every file this package writes is a numpy ``.npz`` archive holding plain
numeric arrays and one extra member, ``__meta__``, a 0-d unicode array with a
JSON document::

    {"format": "<what this file is>", "version": <int>, ...payload...}

Files are read with ``allow_pickle=False``, so loading never executes code.
Writes go to a temporary file in the destination directory, are flushed and
fsynced, then renamed over the destination (``os.replace``), so a reader or a
killed process never sees a half-written file.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile

import numpy as np

__all__ = ["FileFormatError", "atomic_write_bytes", "atomic_write_text", "load_npz", "save_npz"]

META_KEY = "__meta__"


class FileFormatError(ValueError):
    """A file is not of the expected format or version."""


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic_write(path, write):
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.basename(path), dir=directory)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_bytes(path, data):
    """Atomically write ``data`` (bytes) to ``path``."""
    _atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path, text):
    """Atomically write ``text`` (UTF-8) to ``path``."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _json_default(obj):
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError("%r is not JSON serialisable" % (obj,))


def save_npz(path, arrays, meta, *, fmt, version):
    """Atomically save ``arrays`` and ``meta`` to the npz file ``path``.

    Parameters
    ----------
    path : path-like
        Destination. Written exactly there (no ``.npz`` suffix is added).
    arrays : dict of str to array-like
        Numeric arrays. Object arrays are refused.
    meta : dict
        JSON-serialisable metadata.
    fmt : str
        Format identifier stored in the metadata and checked on load.
    version : int
        Format version stored in the metadata and checked on load.
    """
    payload = {}
    for key, value in arrays.items():
        if key == META_KEY:
            raise ValueError("array name %r is reserved" % META_KEY)
        arr = np.asarray(value)
        if arr.dtype == object:
            raise TypeError("array %r has dtype object; only numeric arrays can be saved" % key)
        payload[key] = arr
    document = dict(meta)
    document["format"] = fmt
    document["version"] = int(version)
    payload[META_KEY] = np.array(json.dumps(document, default=_json_default, allow_nan=True))

    def write(f):
        np.savez_compressed(f, **payload)

    _atomic_write(path, write)


def load_npz(path, *, fmt, version):
    """Load a file written by :func:`save_npz`, checking its format and version.

    Returns
    -------
    arrays : dict of str to ndarray
    meta : dict
        The metadata, without the ``format`` and ``version`` keys.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    FileFormatError
        If the file is not an npz archive of format ``fmt`` and version ``version``.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError("no such file: %r" % path)
    try:
        with np.load(path, allow_pickle=False) as data:
            if META_KEY not in data.files:
                raise FileFormatError(
                    "%r is not an explauto-bimanual file (no %s record); expected format %r"
                    % (path, META_KEY, fmt)
                )
            document = json.loads(str(data[META_KEY][()]))
            arrays = {k: data[k] for k in data.files if k != META_KEY}
    except FileFormatError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise FileFormatError("%r is not a readable npz file of format %r: %s" % (path, fmt, exc)) from None
    found_fmt = document.pop("format", None)
    found_version = document.pop("version", None)
    if found_fmt != fmt:
        raise FileFormatError("%r holds format %r; expected format %r" % (path, found_fmt, fmt))
    if found_version != version:
        raise FileFormatError(
            "%r is format %r version %r; this explauto-bimanual reads version %r"
            % (path, fmt, found_version, version)
        )
    return arrays, document
