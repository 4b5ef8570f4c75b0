"""The study end to end at tiny scale through the CLI: figures, metrics, report, resume, refusals."""

import json
import os
import subprocess
import sys
import warnings

import pytest

from explauto_bimanual.artefacts import load_episode, load_reaching
from explauto_bimanual.cli import main
from explauto_bimanual.stages import REACHING_EXAMPLES
from explauto_bimanual.study import STAGES, Study, StudyDirectoryError

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

FIGURES = ["fig3_reachability.png", "fig4abc_reaching.png", "fig4_learning_curves.png",
           "fig5_affordance_gradients.png", "fig6_objects_vs_pusher.png", "fig7_bimanual.png", "fig8_peg_in_hole.png",
           "fig8_pull_toward.png", "fig_event_learning.png", "fig_task_success.png", "fig_transfer.png",
           "peg_in_hole.gif", "guided_box.gif"]


def process_state():
    """What no library function may change: matplotlib's backend, the warnings filters, numpy's print options."""
    import matplotlib
    import numpy as np

    return {"backend": matplotlib.get_backend(), "warnings": list(warnings.filters),
            "printoptions": np.get_printoptions(), "errstate": np.geterr()}


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    """The tiny study through the CLI, run under a backend other than the Agg the tests use."""
    import matplotlib

    out = tmp_path_factory.mktemp("study") / "run"
    previous = matplotlib.get_backend()
    matplotlib.use("pdf")
    try:
        before = process_state()
        assert main(["study", "--scale", "tiny", "--out", str(out), "--objects", "box", "--no-progress",
                     "--n-jobs", "2"]) == 0
        after = process_state()
    finally:
        matplotlib.use(previous)
    return out, before, after


def test_study_writes_everything(tiny_study):
    out, _, _ = tiny_study
    for name in FIGURES:
        assert (out / "figures" / name).stat().st_size > 1000, name
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(STAGES) <= set(metrics)
    assert metrics["scale"] == "tiny" and metrics["objects"] == ["box"]
    assert metrics["delta_maps"]["tuples"] == 40 and metrics["bimanual"]["box"]["tuples"] == 24
    assert metrics["tasks"]["box"]["peg_in_hole"]["bimanual"]["n"] == 2
    # the authors' protocols beside ours: test goals of Figs. 4d/4e, Fig. 7d in episodes, the d = 0.4 placement
    assert len(metrics["delta_maps"]["authors"]["absolute"]) == len(metrics["delta_maps"]["absolute"])
    assert len(metrics["absolute_map"]["authors"]["mean"]) == len(metrics["absolute_map"]["mean"])
    assert metrics["bimanual"]["box"]["authors_eval"]["attempted"] == 24 // 2
    assert metrics["peg_in_hole_authors"]["box"]["bimanual"]["n"] == 2
    assert metrics["peg_in_hole_authors"]["box"]["d"] == 0.4 and metrics["tasks"]["box"]["peg_in_hole"]["d"] == 0.2
    # every controller on both placements; the oracle on the first oracle_targets (1 at tiny scale) only
    for peg in (metrics["peg_in_hole_authors"]["box"], metrics["tasks"]["box"]["peg_in_hole"]):
        assert {k: peg[k]["n"] for k in ("bimanual", "single_arm", "guided", "scripted", "oracle")} == {
            "bimanual": 2, "single_arm": 2, "guided": 2, "scripted": 2, "oracle": 1}
        assert len(peg["guided"]["results"]) == 2 and "results" not in peg["bimanual"]
    assert set(metrics["tasks"]["box"]["pull_toward"]) == {"bimanual", "single_arm", "guided"}
    assert set(metrics["stage_seconds"]) == set(STAGES)
    toward = metrics["affordances"]["toward_body"]["box"]
    assert set(toward) == {"s0", "s1", "s2"}
    for entry in toward.values():
        for where in ("paper_position", "code_position"):
            n = entry["confident_" + where]
            assert 0 <= n <= 20 and (entry[where] is None) == (n == 0)
            if n:
                assert 0 <= entry[where] <= 1 and entry[where] + entry["away_" + where] <= 1
    report = (out / "report.md").read_text()
    assert "| quantity | ours | paper |" in report and "8553" in report  # the paper's f_6,0 tuple count
    assert "*Fig. 5 (box): fraction of confident directions" in report and "| box | (0, 1.5) |" in report
    for name in FIGURES:
        assert "figures/" + name in report
        # every figure is followed by its caption: what the paper's figure shows, what ours shows
        assert report.split("figures/%s)" % name)[1].lstrip("\n").startswith("*Paper:*"), name
    assert "Fig. 4d on the authors' test goals %.3f -> %.3f" % (
        metrics["absolute_map"]["authors"]["mean"][0], metrics["absolute_map"]["authors"]["mean"][-1]) in report
    # the study's figure files: Fig. 4a-c's reaching examples, Fig. 8's recorded pull toward the body
    reaching, _ = load_reaching(str(out / "stages" / "absolute_map" / "reaching.npz"))
    assert reaching["goals"].shape == (REACHING_EXAMPLES, 4) and len(reaching["body_poses"]) == REACHING_EXAMPLES
    pull, meta = load_episode(str(out / "stages" / "tasks" / "pull_episode.npz"))
    recorded = metrics["tasks"]["box"]["pull_toward"]["bimanual"]
    assert meta["trajectory"] and meta["actions"] == recorded["actions"] and meta["success"] == recorded["success"]
    assert pull["target"].tolist() == recorded["target"] and len(pull["path"]) == recorded["actions"] + 1


def test_the_guided_animation_is_the_summarys_episode(tiny_study):
    """The recorded guided episode of each object is its first successful one of the summary (else the first),
    the same episode again: recording changes nothing and it drew from the summary's generator."""
    out, _, _ = tiny_study
    metrics = json.loads((out / "metrics.json").read_text())
    for obj in metrics["objects"]:
        tasks = metrics["tasks"][obj]
        results = tasks["peg_in_hole"]["guided"]["results"]
        i = next((k for k, r in enumerate(results) if r["success"] and r["actions"] > 0),
                 next((k for k, r in enumerate(results) if r["success"]), 0))
        arrays, meta = load_episode(str(out / "stages" / "tasks" / ("guided_episode_%s.npz" % obj)))
        assert tasks["guided_animation_episode"] == results[i]
        assert meta["trajectory"] and meta["obj"] == obj
        assert {k: meta[k] for k in ("success", "actions", "position_error", "angle_error")} == {
            k: results[i][k] for k in ("success", "actions", "position_error", "angle_error")}
        assert arrays["target"].tolist() == results[i]["target"] and len(arrays["path"]) == results[i]["actions"] + 1
        assert (out / "figures" / ("guided_%s.gif" % obj)).stat().st_size > 1000


def test_every_object_with_a_recorded_guided_episode_has_its_animation_and_caption(tiny_study, tmp_path):
    """A folder of three objects, two with a recorded guided episode (the box's, copied as the circle's)."""
    import shutil

    from explauto_bimanual._study_folder import StudyFolder
    from explauto_bimanual.episode_figures import animation_guided
    from explauto_bimanual.reporting import make_report

    out = tmp_path / "three"
    shutil.copytree(tiny_study[0], out)
    os.remove(out / "figures" / "guided_box.gif")
    metrics = json.loads((out / "metrics.json").read_text())
    metrics["objects"] = ["box", "circle", "triangle"]
    circle = json.loads(json.dumps(metrics["tasks"]["box"]))
    circle["guided_animation_episode"] = dict(circle["guided_animation_episode"], success=True, actions=5,
                                              position_error=0.04)
    metrics["tasks"]["circle"] = circle
    (out / "metrics.json").write_text(json.dumps(metrics))
    tasks = out / "stages" / "tasks"
    shutil.copy(tasks / "guided_episode_box.npz", tasks / "guided_episode_circle.npz")
    assert animation_guided(StudyFolder(out)) == str(out / "figures" / "guided_box.gif")
    assert sorted(f for f in os.listdir(out / "figures") if f.startswith("guided")) == [
        "guided_box.gif", "guided_circle.gif"]
    report = make_report(out)
    assert "guided_triangle" not in report
    box, circle_caption = (report.split("figures/guided_%s.gif)" % o)[1].lstrip("\n").split("\n")[0]
                           for o in ("box", "circle"))
    assert circle_caption.startswith("*Paper:* no such figure") and (
        "the guided controller's first successful peg-in-hole episode of the circle (d = 0.2)" in circle_caption)
    assert "reached its target in 5 actions (position error 0.04)" in circle_caption
    success = metrics["tasks"]["box"]["guided_animation_episode"]["success"]
    assert box.startswith("*Paper:*") and ("first successful" in box) == success
    assert ("none of the guided controller's peg-in-hole episodes of the box succeeded" in box) == (not success)
    assert report.index("figures/peg_in_hole.gif") < report.index("figures/guided_box.gif") < \
        report.index("figures/guided_circle.gif") < report.index("figures/fig_task_success.png")


def test_figures_whose_files_are_absent_are_skipped(tiny_study, tmp_path):
    """A study folder made before Fig. 4a-c's and Fig. 8's pull files existed redraws without them."""
    import shutil

    from explauto_bimanual.reporting import make_figures, write_report

    out = tmp_path / "old"
    shutil.copytree(tiny_study[0], out)
    os.remove(out / "stages" / "absolute_map" / "reaching.npz")
    os.remove(out / "stages" / "tasks" / "pull_episode.npz")
    shutil.rmtree(out / "figures")
    drawn = make_figures(out)
    assert "fig4abc" not in drawn and "fig8_pull" not in drawn and {"fig4", "fig7", "fig8"} <= set(drawn)
    report = open(write_report(out)).read()
    assert "fig4abc_reaching.png" not in report and "fig8_pull_toward.png" not in report
    assert "figures/fig7_bimanual.png" in report


def test_the_results_do_not_depend_on_the_number_of_processes(tiny_study, tmp_path):
    """The CLI ran the parts on 2 processes; here they run one after the other in this process."""
    out, _, _ = tiny_study
    parallel = json.loads((out / "metrics.json").read_text())
    stages = ("delta_maps", "absolute_map", "events", "bimanual", "tasks", "peg_in_hole_authors")
    Study(tmp_path / "serial", scale="tiny", objects=("box",), progress=False, n_jobs=1).run(stages=stages)
    serial = json.loads((tmp_path / "serial" / "metrics.json").read_text())
    strip = lambda m: {k: v for k, v in m.items() if k != "seconds"}  # noqa: E731
    for name in stages:
        assert strip(serial[name]) == strip(parallel[name]), name
    assert serial["n_jobs"] == 1 and parallel["n_jobs"] == 2


def test_the_study_leaves_the_process_state_alone(tiny_study):
    _, before, after = tiny_study
    assert after == before


def test_study_refuses_to_overwrite_and_resumes(tiny_study, capsys):
    tiny_study = tiny_study[0]
    out = str(tiny_study)
    assert main(["study", "--scale", "tiny", "--out", out, "--objects", "box", "--no-progress"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["study", "--scale", "tiny", "--out", out, "--objects", "box", "--seed", "1", "--no-progress"]) == 2
    assert "another run" in capsys.readouterr().err
    # an interrupted stage is redone on resume and gives the same numbers (everything is seeded)
    before = json.loads((tiny_study / "metrics.json").read_text())
    os.remove(tiny_study / "stages" / "tasks" / "done.json")
    os.remove(tiny_study / "stages" / "tasks" / "parts" / "box.json")
    report_before = (tiny_study / "report.md").read_text()
    assert main(["study", "--scale", "tiny", "--out", out, "--objects", "box", "--resume", "--no-progress"]) == 0
    after = json.loads((tiny_study / "metrics.json").read_text())
    strip = lambda m: {k: v for k, v in m.items() if k != "seconds"}  # noqa: E731
    assert strip(after["tasks"]) == strip(before["tasks"])
    assert after["events"] == before["events"]
    assert report_before.split("## Tasks")[1].split("## Affordance")[0] == \
        (tiny_study / "report.md").read_text().split("## Tasks")[1].split("## Affordance")[0]


def test_bad_input(tmp_path, capsys):
    with pytest.raises(ValueError, match="scale"):
        Study(tmp_path / "a", scale="huge")
    with pytest.raises(ValueError, match="objects"):
        Study(tmp_path / "b", objects=("sphere",))
    with pytest.raises(ValueError, match="seed"):
        Study(tmp_path / "c", seed=-1)
    with pytest.raises(ValueError, match="stages"):
        Study(tmp_path / "e", scale="tiny").run(stages=("delta_maps", "dance"))
    with pytest.raises(SystemExit):
        main(["study", "--scale", "huge", "--out", str(tmp_path / "d")])
    assert "invalid choice" in capsys.readouterr().err
    other = tmp_path / "mine"
    other.mkdir()
    (other / "thesis.tex").write_text("do not delete")
    with pytest.raises(StudyDirectoryError, match="holds no study"):
        Study(other, scale="tiny")
    assert (other / "thesis.tex").read_text() == "do not delete"
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_resuming_a_run_of_other_code_is_refused_or_restarted(tmp_path, monkeypatch):
    """A study directory records a fingerprint of the code; resuming never mixes two codes' results."""
    import explauto_bimanual.study as study

    out = tmp_path / "run"
    Study(out, scale="tiny", objects=("box",), progress=False).run(stages=("delta_maps",))
    doc = json.loads((out / "study.json").read_text())
    assert doc["code"] == study.code_fingerprint() and len(doc["code"]) == 16
    Study(out, scale="tiny", objects=("box",), resume=True, progress=False)  # same code: resumes
    assert (out / "stages" / "delta_maps" / "done.json").exists()
    monkeypatch.setattr(study, "_FINGERPRINT", "0123456789abcdef")  # as if the code had changed
    with pytest.raises(StudyDirectoryError, match="other code"):
        Study(out, scale="tiny", objects=("box",), resume=True, progress=False)
    assert (out / "stages" / "delta_maps" / "done.json").exists()  # refused: nothing touched
    Study(out, scale="tiny", objects=("box",), resume=True, progress=False, restart_stale=True)
    assert not (out / "stages" / "delta_maps").exists()  # started again
    assert json.loads((out / "study.json").read_text())["code"] == "0123456789abcdef"


def test_importing_the_package_leaves_the_process_state_alone():
    """In a fresh interpreter (the third-party libraries imported first: they may set their own filters)."""
    code = """
import warnings, numpy as np, matplotlib
import scipy.ndimage, scipy.optimize, scipy.spatial, scipy.special, sklearn, pymunk, tqdm, joblib
def state():
    return (dict.__getitem__(matplotlib.rcParams, "backend"), list(warnings.filters), np.get_printoptions(),
            np.geterr())
before = state()
import explauto_bimanual, explauto_bimanual.cli, explauto_bimanual.study, explauto_bimanual.sweep
import explauto_bimanual.reporting, explauto_bimanual.experiments, explauto_bimanual.affordances

assert state() == before, (before, state())
"""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr


def test_rerun_guided_reproduces_the_studys_guided_entries(tiny_study, tmp_path):
    """``benchmarks.rerun_guided`` with the study's own controller: the same episodes, so the same metrics."""
    from benchmarks import rerun_guided

    out, _, _ = tiny_study
    copy = tmp_path / "copy"
    assert rerun_guided.main(["--study", str(out), "--out", str(copy), "--check", "1"]) == 0
    before = json.loads((out / "metrics.json").read_text())
    after = json.loads((copy / "metrics.json").read_text())
    rerun = after.pop("guided_rerun")
    assert rerun["checked_targets"] == 1 and rerun["checked_with"] == {}
    assert rerun["guided_params"]["execution_model"] is True
    assert after == before
    assert (copy / "stages").resolve() == (out / "stages").resolve()
