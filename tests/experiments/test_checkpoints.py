"""Checkpoints: a run killed mid-way and resumed ends exactly like an uninterrupted one."""

import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from explauto_bimanual._lock import LOCK_NAME
from explauto_bimanual.experiments import (
    AbsoluteGoalBabbling,
    BehaviorBasedBabbling,
    BimanualExperiment,
    CheckpointError,
    ContextGoalBabbling,
    EventBasedLearning,
)

from ._state import assert_same_models

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

CASES = {
    "cgb": ("ContextGoalBabbling", dict(random_state=3, eval_every=15, checkpoint_every=20), 100, 70),
    "cgb_authors": ("ContextGoalBabbling", dict(random_state=3, eval_every=15, checkpoint_every=20,
                                                test_goals="authors"), 100, 70),
    "agb_authors": ("AbsoluteGoalBabbling", dict(random_state=2, eval_every=15, checkpoint_every=20,
                                                 test_goals="authors"), 60, 45),
    "ebl": ("EventBasedLearning", dict(obj="box", random_state=4, eval_every=15, checkpoint_every=20, n_tests=40,
                                       reacher_samples=2000), 80, 50),
    "bbb": ("BehaviorBasedBabbling", dict(obj="box", random_state=5, eval_every=10, checkpoint_every=10,
                                          pretrain_iterations=80, reacher_samples=2000), 40, 25),
}


def run_and_kill(cls_name, kwargs, directory, kill_at):
    """In a child process: run with checkpoints, then SIGKILL itself at iteration ``kill_at``."""
    code = textwrap.dedent(
        """
        import json, os, signal, sys
        import explauto_bimanual.experiments as E
        kwargs = json.loads(sys.argv[1])
        xp = getattr(E, sys.argv[2])(checkpoint_dir=sys.argv[3], progress=False, **kwargs)
        xp.run(int(sys.argv[4]))
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code, json.dumps(kwargs), cls_name, str(directory), str(kill_at)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL, proc.stderr


def assert_same_run(a_xp, b_xp):
    assert_same_models(a_xp, b_xp)
    assert a_xp.log.eval_errors == b_xp.log.eval_errors
    assert a_xp.log.eval_at == b_xp.log.eval_at
    a_logs, b_logs = a_xp.log.logs, b_xp.log.logs
    assert a_logs.keys() == b_logs.keys()
    for topic in a_logs:
        np.testing.assert_array_equal(a_logs[topic], b_logs[topic], err_msg=topic)


@pytest.mark.parametrize("case", sorted(CASES))
def test_checkpointed_and_resumed_runs_equal_a_run_without_checkpoints(case, tmp_path):
    cls_name, kwargs, n_iter, kill_at = CASES[case]
    cls = {"ContextGoalBabbling": ContextGoalBabbling, "EventBasedLearning": EventBasedLearning,
           "BehaviorBasedBabbling": BehaviorBasedBabbling, "AbsoluteGoalBabbling": AbsoluteGoalBabbling}[cls_name]
    plain = cls(progress=False, **{k: v for k, v in kwargs.items() if k != "checkpoint_every"})
    plain.run(n_iter)
    checkpointed = cls(checkpoint_dir=tmp_path / "uninterrupted", progress=False, **kwargs)
    checkpointed.run(n_iter)
    assert_same_run(plain, checkpointed)
    killed_dir = tmp_path / "killed"
    run_and_kill(cls_name, kwargs, killed_dir, kill_at)
    resumed = BimanualExperiment.resume(killed_dir)
    every, canonical = kwargs["checkpoint_every"], plain.canonical_every
    written = [t for t in range(1, kill_at + 1) if t % canonical == 0 and t // every > (t - canonical) // every]
    assert resumed.current_step == written[-1]
    resumed.run(n_iter)
    assert_same_run(plain, resumed)


def test_checkpoints_go_to_the_first_canonical_step_after_each_period(tmp_path):
    xp = EventBasedLearning("box", random_state=0, eval_every=0, n_tests=5, reacher_samples=500,
                            checkpoint_dir=tmp_path / "run", checkpoint_every=7, progress=False)
    assert xp.canonical_every == 12  # the end of the pose (4 reaches) nearest after 10 reaches
    xp.canonical_every = 10
    assert [t for t in range(1, 60) if xp._checkpoint_due(t)] == [10, 20, 30, 40, 50]
    xp.checkpoint_every = 25
    assert [t for t in range(1, 110) if xp._checkpoint_due(t)] == [30, 50, 80, 100]
    assert BehaviorBasedBabbling("box", random_state=0, pretrain_iterations=20, reacher_samples=200,
                                 trials_per_episode=7).canonical_every == 7


def test_checkpoint_directory_of_another_configuration_is_refused(tmp_path):
    d = tmp_path / "run"
    xp = ContextGoalBabbling(random_state=0, eval_every=0, checkpoint_dir=d, checkpoint_every=5)
    xp.run(20)
    before = sorted(os.listdir(d))
    # every file but the lock file, whose holder record each run rewrites
    stamps = {f: os.path.getmtime(d / f) for f in before if f != LOCK_NAME}
    other = ContextGoalBabbling(random_state=1, eval_every=0, checkpoint_dir=d, checkpoint_every=5)
    with pytest.raises(CheckpointError, match="another configuration"):
        other.run(20)
    same = ContextGoalBabbling(random_state=0, eval_every=0, checkpoint_dir=d, checkpoint_every=5)
    with pytest.raises(CheckpointError, match="resume"):
        same.run(20)
    assert sorted(os.listdir(d)) == before
    assert {f: os.path.getmtime(d / f) for f in before if f != LOCK_NAME} == stamps
    with pytest.raises(CheckpointError, match="not a checkpoint directory"):
        BimanualExperiment.resume(tmp_path / "nothing")
    with pytest.raises(CheckpointError, match="not a EventBasedLearning"):
        EventBasedLearning.resume(d)


def test_checkpoints_are_safe_npz_and_pruned(tmp_path):
    d = tmp_path / "run"
    xp = ContextGoalBabbling(random_state=0, eval_every=5, checkpoint_dir=d, checkpoint_every=5)
    xp.run(60)
    ckpts = sorted(f for f in os.listdir(d) if f.startswith("ckpt-"))
    assert ckpts == ["ckpt-000000040.npz", "ckpt-000000060.npz"]  # the canonical steps: every 20
    with np.load(d / ckpts[-1], allow_pickle=False) as data:
        assert "__meta__" in data.files
    assert json.loads((d / "latest.json").read_text())["step"] == 60
    with pytest.raises(Exception, match="random_state"):
        ContextGoalBabbling(random_state=None, checkpoint_dir=tmp_path / "x", checkpoint_every=5)


def test_a_checkpoint_from_before_the_authors_contact_friction_is_refused(tmp_path):
    """Version-1 checkpoints were made in worlds whose contacts had friction 0.09: resuming one would continue in
    another world, so resume says so instead (and leaves the files as they were)."""
    from explauto_bimanual._io import load_npz, save_npz
    from explauto_bimanual.experiments.base import _FORMAT, _VERSION

    d = tmp_path / "run"
    ContextGoalBabbling(random_state=0, eval_every=0, checkpoint_dir=d, checkpoint_every=5).run(40)
    assert isinstance(BimanualExperiment.resume(d), ContextGoalBabbling)  # this version's checkpoints resume
    ckpts = sorted(f for f in os.listdir(d) if f.startswith("ckpt-"))
    for name in ckpts:  # the same files, declared version 1
        arrays, meta = load_npz(d / name, fmt=_FORMAT, version=_VERSION)
        save_npz(d / name, arrays, meta, fmt=_FORMAT, version=1)
    files = {f: (d / f).read_bytes() for f in ckpts}
    with pytest.raises(CheckpointError, match="version 1.*0.09.*ee59f04"):
        BimanualExperiment.resume(d)
    assert {f: (d / f).read_bytes() for f in ckpts} == files
    arrays, meta = load_npz(d / ckpts[0], fmt=_FORMAT, version=1)
    save_npz(d / ckpts[0], arrays, meta, fmt=_FORMAT, version=_VERSION)  # one usable checkpoint: it is used
    with pytest.warns(Warning, match="unusable"):
        assert BimanualExperiment.resume(d).current_step == int(ckpts[0][5:14])
