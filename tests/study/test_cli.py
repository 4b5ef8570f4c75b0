"""The command line: every user error is one line on stderr with status 2; Ctrl-C is one line, status 130.

``BAD`` is the bad-input table, every subcommand's arguments (its length is the count of bad CLI
inputs tried); a few of its rows and the Ctrl-C run go through a real process too.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from explauto_bimanual import __version__
from explauto_bimanual.cli import main

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
for _name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
    ENV.pop(_name, None)  # no display, as on a server
TIMEOUT = 900  # seconds: a hung subprocess fails the test instead of hanging the suite
PREFIX = "explauto-bimanual: error: "


def _setup(kind, tmp_path):
    """Create what a row needs in ``tmp_path``; returns the folder ``{D}`` names."""
    d = tmp_path / "D"
    if kind == "file":
        d.write_text("not a folder")
    elif kind == "nonempty":
        d.mkdir()
        (d / "thesis.tex").write_text("keep")
    elif kind == "damaged_study":
        d.mkdir()
        (d / "study.json").write_text('{"study": "explauto-bimanual", "sca')
    elif kind == "other_study":
        d.mkdir()
        (d / "study.json").write_text(json.dumps({"study": "explauto-bimanual", "scale": "quick", "seed": 5}))
    elif kind == "same_study":
        d.mkdir()
        (d / "study.json").write_text(json.dumps({"study": "explauto-bimanual", "scale": "tiny", "seed": 0,
                                                  "objects": ["box", "circle", "triangle"],
                                                  "bbb_delta": "grasp_region", "n_neighbors": 3}))
    elif kind == "other_sweep":
        d.mkdir()
        (d / "sweep-config.json").write_text(json.dumps({"sweep": "explauto-bimanual", "algorithm": "agb"}))
    elif kind == "damaged_sweep":
        d.mkdir()
        (d / "sweep-config.json").write_text("{")
    elif kind == "png_dir":
        (tmp_path / "shot.png").mkdir()
    return d


# (argv with {D} for the row's folder and {T} for tmp_path, setup kind, expected text of the message)
BAD = [
    # top level
    ([], None, "required: command"),
    (["dance"], None, "invalid choice"),
    (["--bogus"], None, "required: command"),
    (["study", "--out", "{D}", "--bogus"], None, "unrecognized arguments"),
    # study
    (["study"], None, "required: --out"),
    (["study", "--out", ""], None, "empty string"),
    (["study", "--out", "   "], None, "empty string"),
    (["study", "--out", "{D}"], "file", "is a file"),
    (["study", "--out", "{D}/sub"], "file", "Not a directory"),
    (["study", "--out", "/proc/explauto-bimanual-test"], None, "/proc/explauto-bimanual-test"),
    (["study", "--out", "{D}", "--scale", "huge"], None, "invalid choice: 'huge'"),
    (["study", "--out", "{D}", "--seed", "-1"], None, "--seed: expected an integer in [0, 2147483647]"),
    (["study", "--out", "{D}", "--seed", "2147483648"], None, "--seed"),
    (["study", "--out", "{D}", "--seed", "abc"], None, "--seed"),
    (["study", "--out", "{D}", "--seed", "1.5"], None, "--seed"),
    (["study", "--out", "{D}", "--seed"], None, "expected one argument"),
    (["study", "--out", "{D}", "--objects", "sphere"], None, "invalid choice: 'sphere'"),
    (["study", "--out", "{D}", "--objects"], None, "expected at least one argument"),
    (["study", "--out", "{D}", "--objects", "box", "box"], None, "distinct"),
    (["study", "--out", "{D}", "--resume", "--force"], None, "not allowed with"),
    (["study", "--out", "{D}"], "nonempty", "holds no study"),
    (["study", "--out", "{D}", "--resume"], "nonempty", "holds no study"),
    (["study", "--out", "{D}", "--resume"], "damaged_study", ""),
    (["study", "--out", "{D}", "--scale", "tiny", "--resume"], "other_study", "another run"),
    (["study", "--out", "{D}", "--scale", "tiny"], "same_study", "--resume"),
    # demo
    (["demo", "--out", ""], None, "empty string"),
    (["demo", "--out", "{D}"], "file", "is a file"),
    (["demo", "--out", "{D}", "--seed", "-3"], None, "--seed"),
    (["demo", "--out", "{D}", "--scale", "huge"], None, "invalid choice"),
    (["demo", "--out", "{D}", "--resume"], None, "unrecognized arguments: --resume"),
    (["demo", "--out", "{D}"], "nonempty", "holds no study"),
    (["demo", "--out", "{D}"], "damaged_study", ""),
    # sweep
    (["sweep"], None, "required: --out"),
    (["sweep", "--out", ""], None, "empty string"),
    (["sweep", "--out", "{D}"], "file", "is a file"),
    (["sweep", "--out", "{D}/sub", "--configs", "delta_left", "--seeds", "0"], "file", "Not a directory"),
    (["sweep", "--out", "{D}", "--algorithm", "nope"], None, "invalid choice: 'nope'"),
    (["sweep", "--out", "{D}", "--configs"], None, "expected at least one argument"),
    (["sweep", "--out", "{D}", "--configs", ""], None, "--configs: expected a non-empty value"),
    (["sweep", "--out", "{D}", "--configs", "sphere"], None, "configs"),
    (["sweep", "--out", "{D}", "--algorithm", "ebl", "--configs", "delta"], None, "configs"),
    (["sweep", "--out", "{D}", "--configs", "delta", "delta"], None, "distinct"),
    (["sweep", "--out", "{D}", "--seeds", "0-20000000"], None, "more than 10000 seeds"),
    (["sweep", "--out", "{D}", "--seeds", "0-5000,6000-12000"], None, "more than 10000 seeds"),
    (["sweep", "--out", "{D}", "--seeds", "a"], None, "not understood"),
    (["sweep", "--out", "{D}", "--seeds", ""], None, "not understood"),
    (["sweep", "--out", "{D}", "--seeds", "3-1"], None, "not understood"),
    (["sweep", "--out", "{D}", "--seeds", "1,1"], None, "distinct"),
    (["sweep", "--out", "{D}", "--seeds", "-2"], None, "not understood"),
    (["sweep", "--out", "{D}", "--seeds", "2147483648"], None, "[0, 2**31 - 1]"),
    (["sweep", "--out", "{D}", "--n-iter", "0"], None, "--n-iter: expected an integer in [1, "),
    (["sweep", "--out", "{D}", "--n-iter", "-5"], None, "--n-iter"),
    (["sweep", "--out", "{D}", "--n-iter", "x"], None, "--n-iter"),
    (["sweep", "--out", "{D}", "--n-jobs", "0"], None, "--n-jobs"),
    (["sweep", "--out", "{D}", "--n-jobs", "-5"], None, "--n-jobs"),
    (["sweep", "--out", "{D}", "--param", "novalue"], None, "KEY=VALUE"),
    (["sweep", "--out", "{D}", "--param", "=3"], None, "KEY must be a parameter name"),
    (["sweep", "--out", "{D}", "--param", "bogus=1"], None, "bogus"),
    (["sweep", "--out", "{D}", "--param", "checkpoint_dir=\"/tmp\""], None, "checkpoint_dir"),
    (["sweep", "--out", "{D}", "--param", "eval_every=1", "--param", "eval_every=2"], None, "given twice"),
    (["sweep", "--out", "{D}", "--configs", "delta_left", "--seeds", "0", "--n-iter", "2", "--n-jobs", "1",
      "--param", "n_tests=-3"], "writes", "n_tests"),
    (["sweep", "--out", "{D}", "--scheduler", ""], None, "--scheduler: expected a non-empty value"),
    (["sweep", "--out", "{D}", "--connect-timeout", "0"], None, "--connect-timeout"),
    (["sweep", "--out", "{D}", "--connect-timeout", "-1"], None, "--connect-timeout"),
    (["sweep", "--out", "{D}", "--connect-timeout", "nan"], None, "--connect-timeout"),
    (["sweep", "--out", "{D}", "--resume", "--force"], None, "not allowed with"),
    (["sweep", "--out", "{D}", "--configs", "delta_left", "--seeds", "0"], "nonempty", "holds no sweep"),
    (["sweep", "--out", "{D}", "--configs", "delta_left", "--seeds", "0", "--resume"], "other_sweep",
     "another sweep"),
    (["sweep", "--out", "{D}", "--configs", "delta_left", "--seeds", "0", "--resume"], "damaged_sweep", ""),
    # view
    (["view", "--headless", "--commands", "-5"], None, "--commands: expected an integer in [1, "),
    (["view", "--headless", "--commands", "0"], None, "--commands"),
    (["view", "--headless", "--commands", "x"], None, "--commands"),
    (["view", "--headless", "--speed", "-1"], None, "--speed"),
    (["view", "--headless", "--speed", "nan"], None, "--speed"),
    (["view", "--headless", "--speed", "inf"], None, "--speed"),
    (["view", "--headless", "--seed", "-1"], None, "--seed"),
    (["view", "--headless", "--robot", "arm"], None, "invalid choice: 'arm'"),
    (["view", "--headless", "--object", "sphere"], None, "invalid choice: 'sphere'"),
    (["view", "--headless", "--save", "{T}/shot.jpg"], None, "ending in .png"),
    (["view", "--headless", "--save", ""], None, "ending in .png"),
    (["view", "--headless", "--save", "{T}/shot.png"], "png_dir", "is a folder"),
    (["view", "--headless", "--save", "{D}/shot.png"], "file", "cannot be written"),
    (["view", "--commands", "2"], None, "pass --headless"),
]


def _fill(argv, d, tmp_path):
    return [a.replace("{D}", str(d)).replace("{T}", str(tmp_path)) for a in argv]


def _tree(path):
    return sorted((str(p.relative_to(path)), p.is_dir() or p.read_bytes()) for p in path.rglob("*"))


def _status(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own exit
        return exc.code


@pytest.mark.parametrize("argv, kind, expected", BAD, ids=[" ".join(r[0])[:60] or "(nothing)" for r in BAD])
def test_bad_input_is_one_line_and_status_2(argv, kind, expected, tmp_path, capsys, monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    d = _setup(kind, tmp_path)
    before = _tree(tmp_path)
    status = _status(_fill(argv, d, tmp_path))
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 2, captured.err
    assert len(lines) == 1 and lines[0].startswith(PREFIX), captured.err
    assert expected in lines[0]
    if kind != "writes":
        assert _tree(tmp_path) == before  # a refusal writes nothing (no lock file left behind either)


def test_view_without_a_display_even_when_sdl_is_told_to_draw_nowhere(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert main(["view", "--commands", "1"]) == 2
    assert "pass --headless" in capsys.readouterr().err


def test_a_folder_in_use_is_refused_with_its_holder(tmp_path, capsys):
    from tests.study.test_lock import _hold

    d = tmp_path / "D"
    holder = _hold(d)
    try:
        for argv in (["study", "--out", str(d), "--scale", "tiny"], ["demo", "--out", str(d)],
                     ["sweep", "--out", str(d), "--configs", "delta_left", "--seeds", "0"]):
            assert main(argv) == 2
            lines = capsys.readouterr().err.strip().splitlines()
            assert len(lines) == 1 and ("in use by pid %d" % holder.pid) in lines[0], lines
    finally:
        holder.kill()
        holder.wait(timeout=TIMEOUT)
    assert os.listdir(d) == [".lock"]


def test_a_bug_still_shows_its_traceback(tmp_path, monkeypatch):
    """Only the user's errors are one-liners: a ValueError while the study runs is a bug (traceback, status 1)."""
    import explauto_bimanual.study as study

    def broken(self, stages=()):
        raise ValueError("internal: something the code got wrong")

    monkeypatch.setattr(study.Study, "run", broken)
    with pytest.raises(ValueError, match="internal"):
        main(["study", "--out", str(tmp_path / "D"), "--scale", "tiny"])


def _run(*args, env=ENV):
    return subprocess.run([sys.executable, "-m", "explauto_bimanual", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=TIMEOUT)


def _one_error_line(proc):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith(PREFIX), proc.stderr
    return lines[0]


def test_version():
    proc = _run("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == "explauto-bimanual %s" % __version__


@pytest.mark.slow
def test_user_errors_through_a_real_process(tmp_path):
    """The issue's cases, as a user meets them: exit status 2 and one line, no traceback."""
    (tmp_path / "file").write_text("x")
    (tmp_path / "damaged").mkdir()
    (tmp_path / "damaged" / "study.json").write_text("{")
    assert "is a file" in _one_error_line(_run("study", "--scale", "tiny", "--out", tmp_path / "file"))
    assert "empty string" in _one_error_line(_run("study", "--scale", "tiny", "--out", ""))
    _one_error_line(_run("study", "--scale", "tiny", "--out", tmp_path / "damaged", "--resume"))
    assert "--commands" in _one_error_line(_run("view", "--headless", "--commands", "-5"))
    assert "10000 seeds" in _one_error_line(_run("sweep", "--seeds", "0-20000000", "--out", tmp_path / "s"))
    assert "pass --headless" in _one_error_line(_run("view", "--commands", "2"))
    assert "cannot" in _one_error_line(_run("view", "--headless", "--speed", "0", "--commands", "2", "--save",
                                            tmp_path / "file" / "last.png"))
    assert not (tmp_path / "s").exists()


def test_unwritable_save_path_at_write_time(tmp_path, monkeypatch, capsys):
    """A --save folder that looks writable but is not (root ignores permissions: checked at write time too)."""
    from explauto_bimanual.environments.viewer import LiveViewer

    pytest.importorskip("pygame")

    def refuse(self, path):
        raise OSError("LiveViewer.save could not write %r (Couldn't open it)" % os.fspath(path))

    monkeypatch.setattr(LiveViewer, "save", refuse)
    assert main(["view", "--headless", "--speed", "0", "--commands", "2", "--save", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--save" in err[0] and "cannot write it" in err[0]


def _wait_for(path, proc):
    deadline = time.monotonic() + TIMEOUT
    while not Path(path).exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "%s never appeared" % path
        time.sleep(0.05)


@pytest.mark.slow
def test_ctrl_c_is_one_line_and_130_and_the_folder_resumes_also_after_kill_9(tmp_path):
    out = tmp_path / "run"
    args = ["study", "--scale", "tiny", "--out", str(out), "--objects", "box", "--no-progress"]
    cmd = [sys.executable, "-m", "explauto_bimanual", *args]
    # SIGINT as a terminal sends it, even when this test runs where SIGINT is ignored (a background job)
    first = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _wait_for(out / "stages" / "delta_maps" / "both" / "ckpt-000000020.npz", first)  # learning, mid-stage
        first.send_signal(signal.SIGINT)
        _, stderr = first.communicate(timeout=TIMEOUT)
    finally:
        first.kill()
    assert first.returncode == 130, stderr
    lines = stderr.strip().splitlines()
    assert lines == ["explauto-bimanual: interrupted; resume with: explauto-bimanual " + " ".join(args) + " --resume"]
    # resumed, then killed with SIGKILL while it holds the folder: no stale lock, resumable again
    second = subprocess.Popen(cmd + ["--resume"], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(out / "stages" / "delta_maps" / "done.json", second)
        second.kill()
        second.communicate(timeout=TIMEOUT)
    finally:
        second.kill()
    assert second.returncode == -signal.SIGKILL
    third = subprocess.run(cmd + ["--resume"], env=ENV, capture_output=True, text=True, timeout=TIMEOUT)
    assert third.returncode == 0, third.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["delta_maps"]["tuples"] == 40 and metrics["bimanual"]["box"]["tuples"] == 24


def test_an_interrupt_lost_in_a_callback_from_c_is_raised_again_in_the_main_thread():
    """A KeyboardInterrupt that C code can only report as unraisable (here a ``__del__``) still stops the run."""
    import time

    from explauto_bimanual import cli

    class RaisesOnCollection:
        def __del__(self):
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # also where SIGINT is ignored (background)
    try:
        with pytest.raises(KeyboardInterrupt):
            with cli._interrupts_not_swallowed():
                obj = RaisesOnCollection()
                del obj  # Python reports the exception to sys.unraisablehook and goes on
                deadline = time.monotonic() + 10
                while time.monotonic() < deadline:
                    time.sleep(0.01)
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.slow
def test_study_over_seeds(tmp_path, capsys):
    out = tmp_path / "seeds"
    assert main(["study", "--scale", "tiny", "--seeds", "2-3", "--objects", "box", "--n-jobs", "1", "--out",
                 str(out), "--no-progress"]) == 0
    assert "seeds 2,3" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seeds"] == [2, 3] and (out / "seed_2" / "report.md").exists()
    assert main(["study", "--scale", "tiny", "--seeds", "2-3", "--objects", "box", "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err  # the folders hold these studies already
    with pytest.raises(SystemExit):
        main(["study", "--seed", "1", "--seeds", "0-1", "--out", str(out)])
