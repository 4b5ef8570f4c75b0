"""Safe, atomic persistence: npz arrays plus a JSON metadata record.

Every file this package writes is a numpy ``.npz`` archive holding plain
numeric arrays and one extra member, ``__meta__``, a 0-d unicode array with a
JSON document::

    {"format": "<what this file is>", "version": <int>, ...payload...}

Writes go to a temporary file in the destination directory, are flushed and
fsynced, then renamed over the destination (``os.replace``), so a reader or a
killed process never sees a half-written file.

Reading (:func:`load_npz`, :func:`load_json`) treats every file as possibly
damaged or hostile: anything wrong with it raises :class:`FileFormatError`
naming the file, never a raw ``EOFError``, ``zlib.error``, ``KeyError``...

* Only regular files are read; object arrays are refused from the ``.npy``
  header, before any data is read, so nothing is ever unpickled.
* **Allocation bound.** Each member's ``.npy`` header (shape, dtype) is read
  first, and its data size must equal what the zip directory declares for the
  member, which in turn must be at most ``DEFLATE_MAX_RATIO`` (1032) times the
  member's compressed size (deflate cannot expand more: its longest match, 258
  bytes, costs at least 2 bits), and the compressed sizes must add up to at
  most the file's size. So a file of ``n`` bytes never makes the loader
  allocate more than about ``1032 n`` bytes, and no genuine file is refused
  (other compression methods, e.g. bzip2 with far larger ratios, are refused).
* The JSON metadata must be an object nested at most ``MAX_JSON_DEPTH`` (64)
  levels; JSON files are read only up to ``MAX_JSON_BYTES`` (64 MiB).

Loaders then check the contents they use (shapes, dtypes, finiteness, signs,
sizes) with :func:`expect_array` and :func:`file_contents` before building
anything, so a failed load leaves existing objects as they were.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import stat
import tempfile
import tokenize
import zipfile
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import IO, TYPE_CHECKING, Any, Literal, TypeAlias, TypeVar, overload

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from explauto.utils.config import Configuration

__all__ = ["CONTENT_ERRORS", "DEFLATE_MAX_RATIO", "FileFormatError", "atomic_write_bytes", "atomic_write_text",
           "conf_from_meta", "expect_array", "expect_meta", "file_contents", "load_json", "load_npz", "save_npz"]

META_KEY = "__meta__"

#: A file system path as this package's functions take it.
StrPath: TypeAlias = "str | os.PathLike[str]"
_T = TypeVar("_T")


class FileFormatError(ValueError):
    """A file is not of the expected format or version, or is damaged."""


#: Deflate's largest possible expansion (RFC 1951): the allocation bound per compressed byte.
DEFLATE_MAX_RATIO = 1032
#: Deepest nesting of JSON metadata accepted (this package writes at most 5 levels).
MAX_JSON_DEPTH = 64
#: Largest JSON file read (this package's are a few kB).
MAX_JSON_BYTES = 64 * 2**20
_NUMERIC_KINDS = "biuf"
# what a damaged file can make zipfile, zlib, numpy's header parser or json raise
_READ_ERRORS = (OSError, EOFError, ValueError, TypeError, KeyError, IndexError, OverflowError, RecursionError,
                MemoryError, NotImplementedError, SyntaxError, UnicodeError, zipfile.BadZipFile,
                zipfile.LargeZipFile, zlib.error, tokenize.TokenError)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic_write(path: StrPath, write: Callable[[IO[bytes]], object]) -> None:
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


def atomic_write_bytes(path: StrPath, data: bytes) -> None:
    """Atomically write ``data`` (bytes) to ``path``."""
    _atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path: StrPath, text: str) -> None:
    """Atomically write ``text`` (UTF-8) to ``path``."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _json_default(obj: object) -> object:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError("%r is not JSON serialisable" % (obj,))


def save_npz(path: StrPath, arrays: Mapping[str, ArrayLike], meta: Mapping[str, Any], *, fmt: str,
             version: int) -> None:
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
    # (values typed Any: numpy's stubs give savez_compressed's **kwds its bool allow_pickle keyword too)
    payload: dict[str, Any] = {}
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

    def write(f: IO[bytes]) -> None:
        np.savez_compressed(f, **payload)

    _atomic_write(path, write)


def _regular_file(path: StrPath, what: str) -> int:
    """``path``'s size; FileNotFoundError if missing, FileFormatError unless a regular file."""
    path = os.fspath(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError("no such file: %r" % path) from None
    except OSError as exc:
        raise FileFormatError("%r cannot be read as %s: %s" % (path, what, exc)) from None
    if stat.S_ISDIR(st.st_mode):
        raise FileFormatError("%r is a directory, not %s" % (path, what))
    if not stat.S_ISREG(st.st_mode):
        raise FileFormatError("%r is not a regular file; expected %s" % (path, what))
    if st.st_size == 0:
        raise FileFormatError("%r is empty (0 bytes); expected %s" % (path, what))
    return st.st_size


def _json_depth_ok(doc: object, limit: int = MAX_JSON_DEPTH) -> bool:
    """True when ``doc`` (parsed JSON) nests at most ``limit`` containers deep (iterative: no recursion)."""
    stack = [(doc, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, (dict, list)):
            if depth > limit:
                return False
            stack.extend((v, depth + 1) for v in (node.values() if isinstance(node, dict) else node))
    return True


def _parse_json(text: str, path: str, what: str) -> Any:
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise FileFormatError("%r: its %s is not valid JSON (%s)" % (path, what, type(exc).__name__ + ": "
                                                                      + str(exc)[:200])) from None
    if not _json_depth_ok(doc):
        raise FileFormatError("%r: its %s nests deeper than %d levels" % (path, what, MAX_JSON_DEPTH))
    return doc


@overload
def load_json(path: StrPath, *, what: str = ...) -> dict[str, Any]: ...
@overload
def load_json(path: StrPath, *, what: str = ..., kind: type[_T]) -> _T: ...
def load_json(path: StrPath, *, what: str = "a JSON file", kind: type = dict) -> Any:
    """Read a JSON document (atomic writes make it whole or absent); FileFormatError if damaged.

    ``kind`` is the type the document must have (a dict by default). At most
    :data:`MAX_JSON_BYTES` are read.
    """
    path = os.fspath(path)
    size = _regular_file(path, what)
    if size > MAX_JSON_BYTES:
        raise FileFormatError("%r is %d bytes, larger than any %s this package writes (at most %d)"
                              % (path, size, what, MAX_JSON_BYTES))
    try:
        with open(path, "rb") as f:
            text = f.read(MAX_JSON_BYTES + 1).decode("utf-8")
    except (OSError, UnicodeError) as exc:
        raise FileFormatError("%r cannot be read as %s: %s" % (path, what, exc)) from None
    doc = _parse_json(text, path, what)
    if not isinstance(doc, kind):
        raise FileFormatError("%r must hold a JSON %s; got %s" % (path, "object" if kind is dict else kind.__name__,
                                                                  type(doc).__name__))
    return doc


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: str, budget: int) -> np.ndarray:
    """One ``.npy`` member, its header checked before its data is read (see the module docstring)."""
    name = info.filename
    if info.flag_bits & 0x1:
        raise FileFormatError("%r: member %r is encrypted" % (path, name))
    if info.compress_type == zipfile.ZIP_STORED:
        limit = info.compress_size
    elif info.compress_type == zipfile.ZIP_DEFLATED:
        limit = DEFLATE_MAX_RATIO * info.compress_size + 64
    else:
        raise FileFormatError("%r: member %r uses compression method %d; only stored and deflated members are "
                              "read" % (path, name, info.compress_type))
    if info.compress_size > budget:
        raise FileFormatError("%r: member %r claims %d compressed bytes, more than the file holds"
                              % (path, name, info.compress_size))
    if info.file_size > limit:
        raise FileFormatError("%r: member %r declares %d bytes, more than %d compressed bytes can hold (ratio %d)"
                              % (path, name, info.file_size, info.compress_size, DEFLATE_MAX_RATIO))
    with zf.open(info) as f:
        major, minor = np.lib.format.read_magic(f)
        if (major, minor) == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif (major, minor) == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise FileFormatError("%r: member %r is .npy version %d.%d; expected 1.0 or 2.0" % (path, name, major,
                                                                                                minor))
        header = f.tell()
    if dtype.hasobject:
        raise FileFormatError("%r: member %r holds Python objects (a pickle); such files are never loaded"
                              % (path, name))
    if dtype.kind not in _NUMERIC_KINDS + "U" or dtype.fields is not None or dtype.subdtype is not None:
        raise FileFormatError("%r: member %r has dtype %s; expected a plain numeric array" % (path, name, dtype))
    if any(n < 0 for n in shape):
        raise FileFormatError("%r: member %r declares a negative shape %s" % (path, name, shape))
    nbytes = math.prod(shape) * dtype.itemsize
    if header + nbytes != info.file_size:
        raise FileFormatError("%r: member %r declares shape %s of %s (%d bytes) but holds %d bytes of data"
                              % (path, name, shape, dtype, nbytes, info.file_size - header))
    with zf.open(info) as f:
        arr = np.lib.format.read_array(f, allow_pickle=False)
        if f.read(1):  # (reading to the end also makes zipfile check the member's CRC)
            raise FileFormatError("%r: member %r has data past its array" % (path, name))
    return arr


def load_npz(path: StrPath, *, fmt: str, version: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load a file written by :func:`save_npz`, checking its format and version.

    The whole file is checked as described in the module docstring (its
    allocation is bounded by its size); the arrays' contents are the
    caller's to check (see :func:`expect_array`).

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
        If the file is not an npz archive of format ``fmt`` and version ``version``, or is damaged.
    """
    path = os.fspath(path)
    what = "an npz file of format %r" % fmt
    size = _regular_file(path, what)
    arrays = {}
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            names = [i.filename for i in infos]
            if len(set(names)) != len(names):
                raise FileFormatError("%r holds duplicate members; expected %s" % (path, what))
            budget = size
            for info in infos:
                if not info.filename.endswith(".npy") or len(info.filename) == 4:
                    raise FileFormatError("%r: member %r is not a .npy array; expected %s" % (path, info.filename,
                                                                                                what))
                arrays[info.filename[:-4]] = _read_member(zf, info, path, budget)
                budget -= info.compress_size
    except FileFormatError:
        raise
    except _READ_ERRORS as exc:
        raise FileFormatError("%r is not a readable npz file of format %r (damaged or of another kind): %s: %s"
                              % (path, fmt, type(exc).__name__, str(exc)[:200])) from None
    meta = arrays.pop(META_KEY, None)
    if meta is None:
        raise FileFormatError("%r is not an explauto-bimanual file (no %s record); expected format %r"
                              % (path, META_KEY, fmt))
    if meta.dtype.kind != "U" or meta.shape != ():
        raise FileFormatError("%r: its %s record is not a JSON string (dtype %s, shape %s)"
                              % (path, META_KEY, meta.dtype, meta.shape))
    for key, arr in arrays.items():
        if arr.dtype.kind not in _NUMERIC_KINDS:
            raise FileFormatError("%r: member %r has dtype %s; expected a numeric array" % (path, key, arr.dtype))
    document = _parse_json(str(meta[()]), path, "metadata")
    if not isinstance(document, dict):
        raise FileFormatError("%r: its metadata must be a JSON object; got %s" % (path, type(document).__name__))
    found_fmt = document.pop("format", None)
    found_version = document.pop("version", None)
    if found_fmt != fmt:
        raise FileFormatError("%r holds format %r; expected format %r" % (path, found_fmt, fmt))
    if found_version != version or isinstance(found_version, bool):
        raise FileFormatError(
            "%r is format %r version %r; this explauto-bimanual reads version %r"
            % (path, fmt, found_version, version)
        )
    return arrays, document


def expect_array(arrays: Mapping[str, ArrayLike], name: str, path: StrPath, *, ndim: int | None = None,
                 shape: Sequence[int | None] | None = None, kind: Literal["f", "i"] = "f", finite: bool = True,
                 low: float | None = None) -> np.ndarray:
    """Member ``name`` of a loaded file, checked: FileFormatError naming the file and the member otherwise.

    Parameters
    ----------
    ndim, shape : int, tuple or None
        Expected number of dims / shape (``None`` entries match any length).
    kind : {'f', 'i'}
        'f': any real numbers, returned as float64; 'i': integers (or
        integral floats), returned as int64.
    finite : bool
        Refuse NaN and infinities.
    low : float or None
        Smallest value allowed (e.g. 0 for counts).
    """
    if name not in arrays:
        raise FileFormatError("%r has no member %r; the file is damaged or of another kind" % (path, name))
    a = np.asarray(arrays[name])
    if a.dtype.kind not in _NUMERIC_KINDS:
        raise FileFormatError("%r: member %r has dtype %s; expected numbers" % (path, name, a.dtype))
    if ndim is not None and a.ndim != ndim:
        raise FileFormatError("%r: member %r has %d dims (shape %s); expected %d" % (path, name, a.ndim, a.shape,
                                                                                     ndim))
    if shape is not None and (a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape))):
        raise FileFormatError("%r: member %r has shape %s; expected %s" % (path, name, a.shape, shape))
    out = a.astype(np.float64)
    if (finite or kind == "i") and not np.isfinite(out).all():
        raise FileFormatError("%r: member %r holds NaN or infinite values" % (path, name))
    if kind == "i":
        if not np.array_equal(out, np.round(out)) or (out.size and np.abs(out).max() > 2**53):
            raise FileFormatError("%r: member %r must hold integers" % (path, name))
        out = out.astype(np.int64)
    if low is not None and out.size and np.min(out) < low:
        raise FileFormatError("%r: member %r holds %r, below its minimum %r" % (path, name, np.min(out).item(), low))
    return out


#: What checking a loaded file's contents (constructors, ``set_state``) may raise on bad values.
CONTENT_ERRORS = (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError, RecursionError,
                  ZeroDivisionError)


@contextlib.contextmanager
def file_contents(path: StrPath, what: str) -> Iterator[None]:
    """Turn a bad value found while using a loaded file's contents into a FileFormatError naming the file.

    Loaders build their objects from a file's contents inside this context;
    the objects' own validation (constructors, ``set_state``) names what is
    wrong, this names the file.
    """
    try:
        yield
    except FileFormatError:
        raise
    except CONTENT_ERRORS as exc:
        raise FileFormatError("%r is not a valid %s: %s: %s" % (os.fspath(path), what, type(exc).__name__,
                                                               str(exc)[:500])) from exc


def conf_from_meta(c: object, path: StrPath) -> Configuration:
    """An explauto Configuration from a file's ``{"m_mins", "m_maxs", "s_mins", "s_maxs"}`` record, checked."""
    from explauto.utils.config import make_configuration

    if not isinstance(c, dict):
        raise FileFormatError("%r: its 'conf' record must be a JSON object; got %s" % (os.fspath(path),
                                                                                      type(c).__name__))
    vals = {}
    for key in ("m_mins", "m_maxs", "s_mins", "s_maxs"):
        v = c.get(key)
        if not isinstance(v, list) or not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                       and math.isfinite(x) for x in v):
            raise FileFormatError("%r: conf %r must be a non-empty list of finite numbers; got %.100r"
                                  % (os.fspath(path), key, v))
        vals[key] = v
    if len(vals["m_mins"]) != len(vals["m_maxs"]) or len(vals["s_mins"]) != len(vals["s_maxs"]):
        raise FileFormatError("%r: conf mins and maxs have different lengths" % os.fspath(path))
    if any(a >= b for a, b in zip(vals["m_mins"] + vals["s_mins"], vals["m_maxs"] + vals["s_maxs"])):
        raise FileFormatError("%r: conf needs mins < maxs on every dim" % os.fspath(path))
    return make_configuration(vals["m_mins"], vals["m_maxs"], vals["s_mins"], vals["s_maxs"])


def expect_meta(meta: object, key: str, path: StrPath, kind: type[_T], *, low: float | None = None) -> _T:
    """``meta[key]``, of JSON type ``kind`` (``int`` excludes bools; ``float`` accepts ints), else FileFormatError."""
    if not isinstance(meta, dict) or key not in meta:
        raise FileFormatError("%r: its metadata has no %r entry; the file is damaged or of another kind"
                              % (os.fspath(path), key))
    v = meta[key]
    if kind is float:
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    elif kind is int:
        ok = isinstance(v, int) and not isinstance(v, bool)
    else:
        ok = isinstance(v, kind)
    if not ok or (low is not None and v < low):
        raise FileFormatError("%r: metadata entry %r must be %s%s; got %.100r"
                              % (os.fspath(path), key, getattr(kind, "__name__", kind),
                                 "" if low is None else " >= %r" % low, v))
    return v
