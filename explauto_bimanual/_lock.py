"""One writer per output folder: an advisory lock file, ``<folder>/.lock``.

A study, a sweep and an experiment writing checkpoints each hold the lock of
the folder they write while they use it, so a second process pointed at the
same folder fails at once with :class:`FolderLockedError` naming the holder
(pid, host, start time, command) instead of mixing two runs' files.

On POSIX the lock is ``fcntl.flock`` on ``.lock``: the kernel releases it when
the holding process exits in any way, ``kill -9`` included, so an interrupted
folder can be resumed at once and there are no stale locks to clean up. The
file stays in the folder (it is only a name to lock) and records the holder for
the error message. Where ``fcntl`` does not exist (Windows, not a target of this
package), ``.lock`` is created exclusively instead and holds the pid; a lock
file whose process is gone (same host) is taken over.

The lock is per process and re-entrant: the same process may lock a folder it
already holds (a study resuming its own stage, ``checkpoint()`` inside
``run()``) and the folder is released when the outermost holder releases it.
Folders nested in a locked folder have locks of their own.
"""

from __future__ import annotations

import datetime
import errno
import json
import os
import shutil
import socket
import sys
import threading
from collections.abc import Mapping
from typing import Any

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX
    fcntl = None  # type: ignore[assignment]  # no fcntl: FolderLock uses an exclusively created file instead

__all__ = ["LOCK_NAME", "FolderLock", "FolderLockedError", "clear_folder", "folder_entries"]

LOCK_NAME = ".lock"

_HELD: dict[str, _Held] = {}  # realpath -> _Held, the folders this process holds
_GUARD = threading.Lock()


class FolderLockedError(RuntimeError):
    """Another process is using the folder (its holder is in ``holder``)."""

    def __init__(self, message: str, path: str | None = None, holder: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.path = path
        self.holder: dict[str, Any] = holder or {}


class _Held:
    def __init__(self, fd: int, pid: int, created_file: bool, created_dir: bool) -> None:
        self.fd = fd
        self.pid = pid
        self.count = 1
        self.created_file = created_file
        self.created_dir = created_dir


def _holder_info() -> dict[str, Any]:
    command = " ".join([os.path.basename(sys.argv[0]) or "python"] + sys.argv[1:]) if sys.argv else "python"
    started = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return {"pid": os.getpid(), "host": socket.gethostname(), "started": started, "command": command}


def _describe(holder: Mapping[str, Any]) -> str:
    if not holder:
        return "another process (it is starting: no holder recorded yet)"
    text = "pid %s on host %s since %s (command: %s)" % (holder.get("pid"), holder.get("host"),
                                                         holder.get("started"), holder.get("command"))
    return " ".join(text.split())  # one line whatever the command held


def _read_holder(fd: int) -> dict[str, Any]:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        data = os.read(fd, 65536)
        holder = json.loads(data.decode("utf-8"))
    except (OSError, ValueError):
        return {}
    return holder if isinstance(holder, dict) else {}


def _check_path(path: object, name: str, owner: str) -> str:
    if not isinstance(path, (str, bytes, os.PathLike)):
        raise TypeError("The %r parameter of %s must be a path. Got %r instead." % (name, owner, path))
    path = os.fspath(path)
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not path.strip():
        raise ValueError("The %r parameter of %s must be a non-empty path. Got %r instead." % (name, owner, path))
    if os.path.exists(path) and not os.path.isdir(path):
        raise NotADirectoryError("The %r parameter of %s must be a folder. Got %r instead, which is a file."
                                 % (name, owner, path))
    return path


class FolderLock:
    """The lock of folder ``path`` for this process (see the module docstring).

    Parameters
    ----------
    path : path-like
        The folder; created (with its parents) by :meth:`acquire` if absent.
    name, owner : str
        The parameter and the function it belongs to, for error messages.

    Use as a context manager or call :meth:`acquire` / :meth:`release`.
    """

    def __init__(self, path: str | os.PathLike[str], *, name: str = "path", owner: str = "FolderLock") -> None:
        self.path = _check_path(path, name, owner)
        self._key: str | None = None

    @property
    def held(self) -> bool:
        return self._key is not None

    def acquire(self) -> FolderLock:
        """Take the lock (re-entrant in this process); raises :class:`FolderLockedError` if another holds it."""
        if self._key is not None:
            return self
        created_dir = not os.path.isdir(self.path)
        os.makedirs(self.path, exist_ok=True)
        key = os.path.realpath(self.path)
        with _GUARD:
            held = _HELD.get(key)
            if held is not None and held.pid == os.getpid():
                held.count += 1
                self._key = key
                return self
            lock_path = os.path.join(key, LOCK_NAME)
            fd, created_file = (_flock if fcntl is not None else _exclusive)(lock_path, self.path)
            _HELD[key] = _Held(fd, os.getpid(), created_file, created_dir)
            self._key = key
        return self

    def release(self) -> None:
        """Release the lock (the folder is free once its outermost holder in this process releases it)."""
        self._release(discard=False)

    def discard(self) -> None:
        """Release, and remove the lock file (and the folder) if this lock created them and nothing else is there.

        For a refusal before anything was written: the folder is left as it was found.
        """
        self._release(discard=True)

    def _release(self, discard: bool) -> None:
        key, self._key = self._key, None
        if key is None:
            return
        with _GUARD:
            held = _HELD.get(key)
            if held is None or held.pid != os.getpid():  # e.g. in a forked child: the parent's lock, not ours
                return
            held.count -= 1
            if held.count > 0:
                return
            del _HELD[key]
            lock_path = os.path.join(key, LOCK_NAME)
            if discard and held.created_file:
                try:
                    os.unlink(lock_path)  # while still locked: a process that opened it re-checks the inode
                except OSError:
                    pass
            elif fcntl is None:
                _unlink_own(lock_path)
            os.close(held.fd)
            if discard and held.created_dir:
                try:
                    os.rmdir(key)  # only if empty
                except OSError:
                    pass

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _locked_error(folder: str, holder: dict[str, Any]) -> FolderLockedError:
    return FolderLockedError("%r is in use by %s; wait for it to finish or stop it (a folder has one writer at a "
                             "time)" % (folder, _describe(holder)), path=folder, holder=holder)


def _flock(lock_path: str, folder: str) -> tuple[int, bool]:
    """Open and flock ``lock_path``; returns (fd, created)."""
    while True:
        created = True
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            created = False
            try:
                fd = os.open(lock_path, os.O_RDWR)
            except FileNotFoundError:  # removed meanwhile (a discarded lock): try again
                continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _read_holder(fd)
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise _locked_error(folder, holder) from None
            raise
        try:
            same = os.stat(lock_path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if not same:  # we locked a file that was removed meanwhile: lock the one there now
            os.close(fd)
            continue
        data = json.dumps(_holder_info()).encode("utf-8")
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
        return fd, created


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _exclusive(lock_path: str,  # pragma: no cover - exercised with fcntl hidden (tests) or off POSIX
               folder: str) -> tuple[int, bool]:
    """Create ``lock_path`` exclusively with this process's holder record; returns (fd, True)."""
    for _ in range(3):
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            try:
                with open(lock_path, "rb") as f:
                    holder = json.loads(f.read().decode("utf-8") or "{}")
            except FileNotFoundError:
                continue
            except (OSError, ValueError):
                holder = {}
            pid = holder.get("pid") if isinstance(holder, dict) else None
            if isinstance(pid, int) and holder.get("host") == socket.gethostname() and not _pid_alive(pid):
                try:
                    os.unlink(lock_path)  # its process is gone: a stale lock
                except FileNotFoundError:
                    pass
                continue
            raise _locked_error(folder, holder if isinstance(holder, dict) else {}) from None
        os.write(fd, json.dumps(_holder_info()).encode("utf-8"))
        return fd, True
    raise _locked_error(folder, {})


def _unlink_own(lock_path: str) -> None:  # pragma: no cover - off POSIX
    try:
        with open(lock_path, "rb") as f:
            holder = json.loads(f.read().decode("utf-8") or "{}")
        if isinstance(holder, dict) and holder.get("pid") == os.getpid():
            os.unlink(lock_path)
    except (OSError, ValueError):
        pass


def folder_entries(path: str | os.PathLike[str]) -> list[str]:
    """The names in folder ``path`` other than its lock file (empty if ``path`` does not exist)."""
    if not os.path.exists(path):
        return []
    return [name for name in os.listdir(path) if name != LOCK_NAME]


def clear_folder(path: str | os.PathLike[str]) -> None:
    """Delete everything in folder ``path`` except its lock file (which its holder keeps holding)."""
    for name in folder_entries(path):
        full = os.path.join(path, name)
        if os.path.isdir(full) and not os.path.islink(full):
            shutil.rmtree(full)
        else:
            os.unlink(full)
