"""One writer per output folder: FolderLock, and two real study/sweep processes on one folder."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from explauto_bimanual import _lock
from explauto_bimanual._lock import LOCK_NAME, FolderLock, FolderLockedError, clear_folder, folder_entries

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
TIMEOUT = 900  # seconds: a hung subprocess fails the test instead of hanging the suite

HOLD = """
import sys, time
from explauto_bimanual._lock import FolderLock
FolderLock(sys.argv[1]).acquire()
print("locked", flush=True)
time.sleep(600)
"""


def _hold(directory):
    """A process holding the lock of ``directory`` (returned once it holds it)."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(directory), "holder-marker"], env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked", proc.stderr.read()
    return proc


def _can_lock_elsewhere(directory):
    """Whether another process can take the lock of ``directory`` now."""
    code = "import sys; from explauto_bimanual._lock import FolderLock; FolderLock(sys.argv[1]).acquire()"
    proc = subprocess.run([sys.executable, "-c", code, str(directory)], env=ENV, capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert proc.returncode == 0 or "FolderLockedError" in proc.stderr, proc.stderr
    return proc.returncode == 0


def _cli(*args):
    return [sys.executable, "-m", "explauto_bimanual", *map(str, args)]


def _wait_for_holder(directory, proc):
    """Wait until ``proc`` holds the lock of ``directory`` (its pid in the lock file); returns the record."""
    path = Path(directory) / LOCK_NAME
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        try:
            holder = json.loads(path.read_text())
        except (OSError, ValueError):
            holder = {}
        if holder.get("pid") == proc.pid:
            return holder
        time.sleep(0.05)
    raise AssertionError("%s never held %s" % (proc.pid, directory))


@pytest.mark.slow
def test_the_lock_is_reentrant_in_a_process_and_exclusive_across_processes(tmp_path):
    d = tmp_path / "run"
    outer = FolderLock(d).acquire()
    inner = FolderLock(str(d) + os.sep + ".").acquire()  # the same folder by another spelling
    assert outer.held and inner.held and d.is_dir()
    assert not _can_lock_elsewhere(d)
    inner.release()
    assert not _can_lock_elsewhere(d)  # the outer holder still holds it
    outer.release()
    outer.release()  # idempotent
    assert _can_lock_elsewhere(d)
    with FolderLock(d), FolderLock(d / "nested"):  # a nested folder has its own lock
        assert not _can_lock_elsewhere(d) and not _can_lock_elsewhere(d / "nested")
    assert _can_lock_elsewhere(d)


def test_the_holder_is_named_and_kill_9_frees_the_folder(tmp_path):
    d = tmp_path / "run"
    holder = _hold(d)
    try:
        with pytest.raises(FolderLockedError) as info:
            FolderLock(d).acquire()
        message = str(info.value)
        assert "\n" not in message and ("pid %d" % holder.pid) in message and "holder-marker" in message
        assert info.value.holder["pid"] == holder.pid and info.value.holder["host"]
        assert "since 20" in message  # the start time
    finally:
        holder.kill()  # SIGKILL: no clean-up in the holder
        holder.wait(timeout=TIMEOUT)
    assert holder.returncode == -signal.SIGKILL
    with FolderLock(d) as lock:  # no stale lock
        assert lock.held
    assert json.loads((d / LOCK_NAME).read_text())["pid"] == os.getpid()


def test_bad_paths_and_a_refusal_leave_the_folder_as_found(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError, match="'out' parameter of Study must be a folder"):
        FolderLock(tmp_path / "file", name="out", owner="Study")
    for bad in ("", "   "):
        with pytest.raises(ValueError, match="non-empty path"):
            FolderLock(bad)
    with pytest.raises(TypeError, match="must be a path"):
        FolderLock(3)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("keep")
    lock = FolderLock(mine).acquire()
    lock.discard()  # what a refusal does: the lock file it made goes
    assert sorted(os.listdir(mine)) == ["thesis.tex"]
    fresh = FolderLock(tmp_path / "fresh").acquire()
    fresh.discard()
    assert not (tmp_path / "fresh").exists()


def test_clear_folder_keeps_the_held_lock(tmp_path):
    d = tmp_path / "run"
    with FolderLock(d):
        (d / "sub").mkdir()
        (d / "sub" / "a.json").write_text("{}")
        (d / "b.npz").write_bytes(b"")
        assert sorted(folder_entries(d)) == ["b.npz", "sub"]
        clear_folder(d)
        assert os.listdir(d) == [LOCK_NAME] and folder_entries(d) == []
        assert not _can_lock_elsewhere(d)


def test_without_fcntl_an_exclusive_lock_file_with_a_pid(tmp_path, monkeypatch):
    monkeypatch.setattr(_lock, "fcntl", None)
    d = tmp_path / "run"
    d.mkdir()
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (d / LOCK_NAME).write_text(json.dumps({"pid": int(gone.stdout), "host": _lock.socket.gethostname()}))
    with FolderLock(d):  # its process is gone: taken over
        assert json.loads((d / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert not (d / LOCK_NAME).exists()  # released: removed
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    try:
        (d / LOCK_NAME).write_text(json.dumps({"pid": alive.pid, "host": _lock.socket.gethostname(),
                                               "started": "now", "command": "other"}))
        with pytest.raises(FolderLockedError, match="pid %d" % alive.pid):
            FolderLock(d).acquire()
    finally:
        alive.kill()
        alive.wait()


@pytest.mark.slow
def test_two_studies_on_one_folder(tmp_path):
    """The second process fails at once (status 2, one line naming the first); the first completes."""
    out = tmp_path / "run"
    first = subprocess.Popen(_cli("study", "--scale", "tiny", "--out", out, "--objects", "box", "--no-progress"),
                             env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_holder(out, first)
        first.send_signal(signal.SIGSTOP)  # paused, it still holds the folder however long the others take
        try:
            for extra in (["--resume"], ["--force"], ["--seed", "1", "--force"]):
                second = subprocess.run(_cli("study", "--scale", "tiny", "--out", out, "--no-progress", *extra),
                                        env=ENV, capture_output=True, text=True, timeout=TIMEOUT)
                assert second.returncode == 2, second.stderr
                lines = second.stderr.strip().splitlines()
                assert len(lines) == 1 and lines[0].startswith("explauto-bimanual: error: "), second.stderr
                assert ("in use by pid %d" % first.pid) in lines[0] and "study --scale tiny" in lines[0]
        finally:
            first.send_signal(signal.SIGCONT)
        stdout, stderr = first.communicate(timeout=TIMEOUT)
    finally:
        first.kill()
    assert first.returncode == 0, stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["seed"] == 0 and metrics["objects"] == ["box"]
    assert json.loads((out / "study.json").read_text())["seed"] == 0
    assert all((out / "stages" / s / "done.json").exists() for s in metrics["stage_seconds"])
    assert not list(out.rglob(".tmp-*"))


@pytest.mark.slow
def test_two_sweeps_on_one_folder(tmp_path):
    out = tmp_path / "sweep"
    args = ["sweep", "--configs", "delta_left", "--seeds", "0-1", "--n-iter", "300", "--n-jobs", "1", "--out", out,
            "--no-progress", "--param", "eval_every=50"]
    first = subprocess.Popen(_cli(*args), env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_holder(out, first)
        first.send_signal(signal.SIGSTOP)  # paused, it still holds the folder however long the second takes
        try:
            second = subprocess.run(_cli(*args, "--resume"), env=ENV, capture_output=True, text=True, timeout=TIMEOUT)
        finally:
            first.send_signal(signal.SIGCONT)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and ("in use by pid %d" % first.pid) in lines[0], second.stderr
        stdout, stderr = first.communicate(timeout=TIMEOUT)
    finally:
        first.kill()
    assert first.returncode == 0, stderr
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["configs"]["delta_left"]["seeds"] == [0, 1]
    assert sorted(os.listdir(out / "runs")) == ["cgb-delta_left-seed0.json", "cgb-delta_left-seed1.json"]


@pytest.mark.slow
def test_an_experiment_holds_its_checkpoint_directory_while_running(tmp_path):
    from explauto_bimanual.experiments import ContextGoalBabbling

    d = tmp_path / "ckpt"
    seen = []

    class Watching(ContextGoalBabbling):
        def _iteration(self):
            if self.current_step == 3:
                seen.append(_can_lock_elsewhere(d))
            super()._iteration()

    xp = Watching(random_state=0, eval_every=0, checkpoint_dir=d, checkpoint_every=2)
    xp.run(4)
    assert seen == [False]  # held while running
    assert _can_lock_elsewhere(d)  # free afterwards
    holder = _hold(d)
    try:
        with pytest.raises(FolderLockedError, match="pid %d" % holder.pid):
            xp.run(6)
        with pytest.raises(FolderLockedError):
            xp.checkpoint()
    finally:
        holder.kill()
        holder.wait(timeout=TIMEOUT)
    assert xp.current_step == 4
    xp.run(20)  # checkpoints go at the canonical steps (every 20 for this experiment)
    assert json.loads((d / "latest.json").read_text())["step"] == 20
