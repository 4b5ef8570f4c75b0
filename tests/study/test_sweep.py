"""Sweeps: seeds x configurations through joblib and through a Dask cluster on loopback, same results."""

import json
import os
import socket

import numpy as np
import pytest

from explauto_bimanual.cli import main
from explauto_bimanual.sweep import (
    SweepDirectoryError,
    aggregate,
    parse_seeds,
    run_one,
    run_sweep,
)

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

PARAMS = {"eval_every": 10, "n_tests": 3}


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_parse_seeds():
    assert parse_seeds("0-2,7") == [0, 1, 2, 7]
    assert parse_seeds(3) == [0, 1, 2]
    for bad in ("a", "3-1", "1,1", "-2"):
        with pytest.raises(ValueError, match="seeds"):
            parse_seeds(bad)


def test_run_one_is_deterministic():
    a = run_one("cgb", "delta_left", 3, 20, PARAMS)
    b = run_one("cgb", "delta_left", 3, 20, PARAMS)
    assert a["curve"] == b["curve"] and a["eval_at"] == [1, 11, 21] and a["tuples"] == 20
    c = run_one("cgb", "delta_left", 4, 20, PARAMS)
    assert c["curve"] != a["curve"]


def test_local_sweep_writes_runs_summary_and_figure(tmp_path, monkeypatch):
    out = tmp_path / "sweep"
    summary = run_sweep(out, "cgb", ["delta_left", "delta_right"], [0, 1], 20, params=PARAMS, n_jobs=2,
                        progress=False)
    assert set(summary) == {"delta_left", "delta_right"}
    s = summary["delta_left"]
    assert s["seeds"] == [0, 1] and len(s["mean_curve"]) == len(s["eval_at"]) == 3
    assert np.allclose(s["mean_curve"], np.mean(s["curves"], axis=0))
    assert s["final_error_ci95"] >= 0
    assert len(os.listdir(out / "runs")) == 4
    assert (out / "sweep.png").stat().st_size > 1000
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["sweep"]["algorithm"] == "cgb" and set(doc["configs"]) == set(summary)
    # the per-run results equal a direct run with the same seed (processes draw only from their own seed)
    direct = run_one("cgb", "delta_right", 1, 20, PARAMS)
    saved = json.loads((out / "runs" / "cgb-delta_right-seed1.json").read_text())
    assert saved["curve"] == direct["curve"]

    # an occupied directory is refused unless resumed (then nothing is rerun) or forced
    with pytest.raises(SweepDirectoryError, match="--resume"):
        run_sweep(out, "cgb", ["delta_left", "delta_right"], [0, 1], 20, params=PARAMS, progress=False)
    import explauto_bimanual.sweep as sweep_module

    def no_rerun(*args, **kwargs):
        raise AssertionError("a finished run was run again")

    monkeypatch.setattr(sweep_module, "run_one", no_rerun)
    again = run_sweep(out, "cgb", ["delta_left", "delta_right"], [0, 1], 20, params=PARAMS, resume=True,
                      n_jobs=1, progress=False)
    assert again["delta_left"]["curves"] == s["curves"]
    with pytest.raises(SweepDirectoryError, match="another sweep"):
        run_sweep(out, "cgb", ["delta_left"], [0], 30, params=PARAMS, resume=True, progress=False)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(SweepDirectoryError, match="holds no sweep"):
        run_sweep(other, "cgb", ["delta_left"], [0], 20, params=PARAMS, progress=False)


def _in_a_fresh_interpreter(tmp_path, code):
    """Run ``code`` in its own Python: dask.distributed leaves event-loop threads behind for the whole process,
    and the tests that fork explauto's process pool need a process without other threads."""
    import subprocess
    import sys
    import textwrap

    script = tmp_path / "dask_script.py"
    script.write_text(textwrap.dedent(code))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_dask_cluster_on_loopback_gives_the_same_results(tmp_path):
    pytest.importorskip("distributed")
    curves = _in_a_fresh_interpreter(tmp_path, """
        import json
        import distributed
        from explauto_bimanual.sweep import run_sweep

        if __name__ == "__main__":
            with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, protocol="tcp",
                                          host="127.0.0.1", dashboard_address=None) as cluster:
                assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
                summary = run_sweep("dask", "cgb", ["delta_left"], [0, 1], 20, params=%r,
                                    scheduler=cluster.scheduler_address, progress=False)
            print(json.dumps(summary["delta_left"]["curves"]))
        """ % (PARAMS,))
    local = [run_one("cgb", "delta_left", s, 20, PARAMS)["curve"] for s in (0, 1)]
    assert curves == local


def test_unreachable_scheduler_fails_fast_with_a_clear_error(tmp_path):
    pytest.importorskip("distributed")
    message = _in_a_fresh_interpreter(tmp_path, """
        import json
        from explauto_bimanual.sweep import SchedulerUnavailableError, run_sweep

        try:
            run_sweep("x", "cgb", ["delta_left"], [0], 5, params=%r, scheduler="tcp://127.0.0.1:%d",
                      connect_timeout=2.0, progress=False)
        except SchedulerUnavailableError as exc:
            print(json.dumps(str(exc)))
        """ % (PARAMS, _free_port()))
    assert "did not answer within 2 s" in message


@pytest.mark.parametrize("kwargs, match", [
    (dict(algorithm="nope"), "algorithm"),
    (dict(configs=["sphere"], algorithm="ebl"), "configs"),
    (dict(configs=["no_such_config"]), "configs"),
    (dict(configs=[]), "configs"),
    (dict(seeds=[1, 1]), "seeds"),
    (dict(params={"checkpoint_dir": "/tmp"}), "checkpoint_dir"),
    (dict(params={"bogus": 1}), "bogus"),
    (dict(n_iter=0), "n_iter"),
])
def test_bad_sweep_input(tmp_path, kwargs, match):
    args = dict(algorithm="cgb", configs=["delta_left"], seeds=[0], n_iter=5)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        run_sweep(tmp_path / "s", args.pop("algorithm"), args.pop("configs"), args.pop("seeds"), args.pop("n_iter"),
                  progress=False, **args)
    assert not (tmp_path / "s").exists()


def test_aggregate_confidence_band():
    runs = [{"config": "a", "seed": s, "eval_at": [1, 2], "curve": [1.0 + s, 0.5 + s], "final_error": 0.5 + s,
             "tuples": 2, "seconds": 1.0} for s in range(4)]
    s = aggregate(runs)["a"]
    assert s["mean_curve"] == [2.5, 2.0]
    half = 1.96 * np.std([0.5, 1.5, 2.5, 3.5], ddof=1) / 2
    assert s["final_error_ci95"] == pytest.approx(half)
    assert s["ci95_curve"] == pytest.approx([half, half])


def test_cli_sweep(tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["sweep", "--algorithm", "agb", "--configs", "left_arm", "--seeds", "0-1", "--n-iter", "10",
                 "--param", "eval_every=5", "--param", "n_tests=3", "--out", str(out), "--n-jobs", "1",
                 "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "left_arm" in printed and "95% CI, 2 seeds" in printed
    assert main(["sweep", "--configs", "delta", "--out", str(out), "--no-progress"]) == 2
    assert "another sweep" in capsys.readouterr().err
