"""The study over seeds: the summary's shape, its confidence intervals, and per-seed resume."""

import json
import os

import numpy as np
import pytest
from scipy import stats

from explauto_bimanual import multiseed
from explauto_bimanual.multiseed import ci95, run_seeds, summarize


def test_ci95_is_students_t_over_the_seeds():
    values = [0.2, 0.35, 0.3, 0.5, 0.4]
    mean, (lo, hi) = ci95(values)
    half = stats.t.ppf(0.975, 4) * np.std(values, ddof=1) / np.sqrt(5)
    assert mean == pytest.approx(0.35) and lo == pytest.approx(0.35 - half) and hi == pytest.approx(0.35 + half)
    assert ci95([0.3]) == (0.3, None)
    assert ci95([0.1, float("nan"), 0.3])[0] == pytest.approx(0.2)  # a missing value does not count


def _seed_folder(root, seed, success, f61):
    d = os.path.join(root, "seed_%d" % seed)
    os.makedirs(d)
    metrics = {"scale": "tiny", "seed": seed,
               "peg_in_hole_authors": {"box": {"bimanual": {"success_rate": success}}},
               "events": {"box": {"sizes": {"f_6_1": f61}}},
               "absolute_map": {"authors": {"mean": [2.0, 1.0, 0.5]}}}
    with open(os.path.join(d, "metrics.json"), "w") as f:
        json.dump(metrics, f)


def test_summary_shape(tmp_path):
    for seed, success, f61 in ((0, 0.2, 100), (3, 0.4, 140)):
        _seed_folder(str(tmp_path), seed, success, f61)
    summary = summarize(tmp_path, [0, 3])
    assert summary == json.loads((tmp_path / "summary.json").read_text())
    assert summary["seeds"] == [0, 3] and summary["scale"] == "tiny"
    m = summary["metrics"]
    assert set(m) == {"peg_in_hole.box.paper.success", "object_map.box.tuples.f_6_1", "fig4d.error.first",
                      "fig4d.error.final"}  # only what the seeds' studies measured
    peg = m["peg_in_hole.box.paper.success"]
    assert set(peg) == {"mean", "ci95", "per_seed", "paper", "protocol"}
    assert peg["per_seed"] == [0.2, 0.4] and peg["mean"] == pytest.approx(0.3)
    half = stats.t.ppf(0.975, 1) * np.std([0.2, 0.4], ddof=1) / np.sqrt(2)
    assert peg["ci95"] == pytest.approx([0.3 - half, 0.3 + half])
    assert m["object_map.box.tuples.f_6_1"]["paper"] == 1146
    # the authors' curves are compared through their 20-evaluation means at each end; with fewer than 40
    # evaluations the ends are the two halves (here one value each), never sharing a value
    assert m["fig4d.error.first"]["per_seed"] == [2.0, 2.0] and m["fig4d.error.final"]["per_seed"] == [0.5, 0.5]
    assert all(v["protocol"] in ("ours", "authors") for v in m.values())
    table = (tmp_path / "summary.md").read_text()
    assert "| peg_in_hole.box.paper.success | 0.3 |" in table


def test_every_metric_name_is_dotted_and_documented():
    for name in multiseed.metric_names():
        assert name.count(".") >= 1 and " " not in name and name == name.lower()
        reader, paper, protocol = multiseed.METRICS[name]
        assert callable(reader) and protocol in ("ours", "authors")


def test_fig5_toward_body_metrics_read_the_affordances_stage(tmp_path):
    for seed, (paper, code) in enumerate(((0.25, 0.5), (None, 0.0))):
        d = tmp_path / ("seed_%d" % seed)
        d.mkdir()
        entry = {"paper_position": paper, "code_position": code, "confident": 4}
        (d / "metrics.json").write_text(json.dumps({"affordances": {"toward_body": {"box": {"s1": entry}}}}))
    m = summarize(tmp_path, [0, 1])["metrics"]
    assert set(m) == {"ag.box.s1.toward_body_fraction", "ag.box.s1.toward_body_fraction_code_position"}
    paper, code = m["ag.box.s1.toward_body_fraction"], m["ag.box.s1.toward_body_fraction_code_position"]
    assert paper["per_seed"] == [0.25, None] and paper["mean"] == 0.25  # no confident direction: not counted
    assert code["per_seed"] == [0.5, 0.0] and code["mean"] == pytest.approx(0.25)
    assert paper["protocol"] == code["protocol"] == "authors" and paper["paper"] is None
    for obj in ("box", "circle", "triangle"):
        for j in range(3):
            assert "ag.%s.s%d.toward_body_fraction" % (obj, j) in multiseed.METRICS
        for controller in ("guided", "paper", "single_arm", "scripted", "oracle"):  # the names of issue #17
            assert multiseed.METRICS["peg_in_hole.%s.%s.success" % (obj, controller)][2] == "authors"
            assert multiseed.METRICS["peg_in_hole_d02.%s.%s.success" % (obj, controller)][2] == "ours"


@pytest.mark.slow
def test_seeds_run_and_resume_independently(tmp_path):
    run_seeds(tmp_path, "tiny", seeds=[0, 1], n_jobs=1, objects=("box",))
    first = json.loads((tmp_path / "summary.json").read_text())
    assert first["seeds"] == [0, 1] and len(first["metrics"]) > 10
    assert all(len(v["per_seed"]) == 2 for v in first["metrics"].values())
    # seed 1 loses a stage (as if killed during it); seed 0 is finished and must not run again
    os.remove(tmp_path / "seed_1" / "stages" / "tasks" / "done.json")
    os.remove(tmp_path / "seed_1" / "stages" / "tasks" / "parts" / "box.json")
    done_0 = (tmp_path / "seed_0" / "stages" / "tasks" / "done.json").stat().st_mtime_ns
    part_0 = (tmp_path / "seed_0" / "stages" / "tasks" / "parts" / "box.json").stat().st_mtime_ns
    run_seeds(tmp_path, "tiny", seeds=[0, 1], n_jobs=1, objects=("box",), resume=True)
    assert (tmp_path / "seed_1" / "stages" / "tasks" / "parts" / "box.json").exists()
    assert (tmp_path / "seed_1" / "stages" / "tasks" / "done.json").exists()
    assert (tmp_path / "seed_0" / "stages" / "tasks" / "done.json").stat().st_mtime_ns == done_0
    assert (tmp_path / "seed_0" / "stages" / "tasks" / "parts" / "box.json").stat().st_mtime_ns == part_0
    again = json.loads((tmp_path / "summary.json").read_text())
    for name, value in first["metrics"].items():
        if not name.startswith("seconds"):
            assert again["metrics"][name]["per_seed"] == value["per_seed"], name
    with pytest.raises(ValueError, match="'seeds'"):
        run_seeds(tmp_path, "tiny", seeds=[1, 1])


def _entry(values, paper=None):
    mean, interval = ci95(values)
    return {"mean": mean, "ci95": interval, "per_seed": list(values), "paper": paper, "protocol": "authors"}


def test_claims_are_judged_by_their_rules():
    from explauto_bimanual.multiseed import claims, claims_table

    m = {"object_map.box.tuples.f_6_0": _entry([900, 800, 850]), "object_map.box.tuples.f_6_1": _entry([300, 350, 320]),
         "object_map.box.tuples.f_6_2": _entry([100, 400, 90]),  # one seed out of order: partly
         "fig4d.error.first": _entry([0.8, 0.7, 0.75], 0.7), "fig4d.error.final": _entry([0.2, 0.15, 0.18], 0.15),
         "fig4e.error.first": _entry([1.4, 1.3, 1.35], 1.37), "fig4e.error.final": _entry([1.3, 1.25, 1.28], 1.05),
         "fig7d.box.angle_error.first": _entry([1.5, 1.4, 1.45], 1.15),
         "fig7d.box.angle_error.final": _entry([1.0, 0.9, 0.95], [0.6, 0.7]),
         "ag.box.s1.away_from_body_fraction": _entry([0.9, 0.85, 0.95]),
         "ag.box.s2.away_from_body_fraction": _entry([0.4, 0.3, 0.2]),
         "ag.box.s0.toward_body_fraction": _entry([0.2, 0.3, 0.25]),
         "pull_toward.box.paper.position_error": _entry([0.1, 0.12, 0.11]),
         "pull_toward.box.single_arm.position_error": _entry([0.5, 0.45, 0.55]),
         "peg_in_hole.box.paper.success": _entry([0.2, 0.3, 0.1]),
         "peg_in_hole.box.single_arm.success": _entry([0.0, 0.1, 0.0])}
    verdicts = {c["claim"].split(":")[0].split(" (")[0]: c["verdict"] for c in claims({"metrics": m})}
    assert verdicts["object-map tuples decrease toward the torso"] == "partly"
    assert verdicts["Fig. 4d"] == "reproduced"  # falls beyond the CIs, final within 25 % of 0.15
    assert verdicts["Fig. 4e"] == "partly"  # does not fall beyond the CIs, but ends within 25 % of 1.05
    assert verdicts["Fig. 7d"] == "partly"  # falls beyond the CIs, but ends above 1.25 x 0.7
    assert [c["verdict"] for c in claims({"metrics": m}) if "s1, s2" in c["claim"]] == ["partly"]
    assert [c["verdict"] for c in claims({"metrics": m}) if "(s0)" in c["claim"]] == ["reproduced"]
    assert [c["verdict"] for c in claims({"metrics": m}) if "Fig. 7:" in c["claim"]] == ["reproduced"]
    assert [c["verdict"] for c in claims({"metrics": m}) if "Peg-in-hole" in c["claim"]] == ["reproduced"]
    assert verdicts["About 50 tuples suffice for consistent bimanual affordances"] == "not measured"
    # the 50-tuple map's AG: above a random tuple's beyond the CIs, and half way to the half map's or not
    m["bimanual.box.ag_agreement.chance"] = _entry([0.0, 0.02, -0.01])
    m["bimanual.box.ag_agreement.half"] = _entry([0.9, 0.92, 0.88])
    m["bimanual.box.ag_agreement.n50"] = _entry([0.5, 0.55, 0.6])
    m["fig6.box.torso.rotation"] = _entry([0.1, 0.15, 0.12])
    m["fig6.box.torso.relative"] = _entry([0.3, 0.4, 0.35])
    m["fig6.circle.torso.rotation"] = _entry([0.0, 0.0, 0.0])
    fifty = [c for c in claims({"metrics": m}) if c["claim"].startswith("About 50 tuples")]
    assert [c["verdict"] for c in fifty] == ["reproduced"]
    assert [c["verdict"] for c in claims({"metrics": m}) if c["claim"].startswith("Fig. 6")] == ["reproduced"]
    m["bimanual.box.ag_agreement.n50"] = _entry([0.3, 0.35, 0.4])  # above chance, not half way
    m["fig6.circle.torso.rotation"] = _entry([0.2, 0.0, 0.05])  # below the box's by the means only
    assert [c["verdict"] for c in claims({"metrics": m}) if c["claim"].startswith("About 50 tuples")] == ["partly"]
    assert [c["verdict"] for c in claims({"metrics": m}) if c["claim"].startswith("Fig. 6")] == ["partly"]
    m["bimanual.box.ag_agreement.n50"] = _entry([0.05, -0.05, 0.0])
    assert [c["verdict"] for c in claims({"metrics": m}) if c["claim"].startswith("About 50 tuples")] == ["not"]
    m["fig6.box.torso.relative"] = _entry([0.01, 0.02, 0.0])  # the box's marker barely turns: not shown
    assert [c["verdict"] for c in claims({"metrics": m}) if c["claim"].startswith("Fig. 6")] == ["not"]
    # only the seeds with every value count: a seed whose map holds 50 tuples or fewer has no n50
    m["bimanual.box.ag_agreement.n50"] = _entry([0.5, 0.55, None])
    m["bimanual.box.ag_agreement.chance"] = _entry([0.0, 0.02, 0.9])
    assert [c["verdict"] for c in claims({"metrics": m}) if c["claim"].startswith("About 50 tuples")] == \
        ["reproduced"]
    m["object_map.box.tuples.f_6_2"] = _entry([100, 90, 80])
    m["fig4e.error.final"] = _entry([2.0, 2.1, 2.2], 1.05)
    m["peg_in_hole.box.paper.success"] = _entry([0.0, 0.0, 0.0])
    again = {c["claim"].split(":")[0].split(" (")[0]: c["verdict"] for c in claims({"metrics": m})}
    assert again["object-map tuples decrease toward the torso"] == "reproduced"
    assert again["Fig. 4e"] == "not"
    assert [c["verdict"] for c in claims({"metrics": m}) if "Peg-in-hole" in c["claim"]] == ["not"]
    table = claims_table({"metrics": m})
    assert table.count("\n") == len(claims({"metrics": m})) + 2 and "**reproduced**" in table
    # with nothing measured, every claim is listed and says so
    nothing = claims({"metrics": {}})
    assert len(nothing) == len(claims({"metrics": m})) and {c["verdict"] for c in nothing} == {"not measured"}


@pytest.mark.slow
def test_an_unreachable_cluster_leaves_the_seed_folders_alone(tmp_path):
    pytest.importorskip("distributed")
    from explauto_bimanual.sweep import SchedulerUnavailableError

    (tmp_path / "seed_0").mkdir()
    (tmp_path / "seed_0" / "precious.txt").write_text("keep")
    with pytest.raises(SchedulerUnavailableError):
        run_seeds(tmp_path, "tiny", seeds=[0], force=True, objects=("box",), scheduler="tcp://127.0.0.1:9")
    assert (tmp_path / "seed_0" / "precious.txt").read_text() == "keep"


def test_the_summary_measures_the_saved_bimanual_maps(tmp_path):
    from explauto_bimanual.sensorimotor_models import SensoryMap

    rng = np.random.default_rng(0)
    for seed in (0, 1):
        d = tmp_path / ("seed_%d" % seed)
        (d / "stages" / "bimanual").mkdir(parents=True)
        (d / "metrics.json").write_text(json.dumps({"scale": "tiny", "seed": seed, "objects": ["box"]}))
        m = SensoryMap([0, 3], [6], actuator_positions=False, rotation=True,
                       position_bounds=((-2.0, 0.0), (2.0, 3.0)), alpha_limit=np.pi / 8, normalize=True)
        for _ in range(80):
            vel = rng.uniform(-0.15, 0.15, 2)
            m.update(actuator_vel=np.r_[vel, vel], target_pos=rng.uniform([-1, 0.3], [1, 1.8]), target_vel=vel,
                     alpha=0.0)
        m.save(d / "stages" / "bimanual" / "bimanual_box.npz")
    got = summarize(tmp_path, [0, 1])["metrics"]
    assert {"bimanual.box.ag_agreement.n50", "bimanual.box.ag_agreement.half",
            "bimanual.box.ag_agreement.chance"} <= set(got)
    assert "bimanual.box.ag_agreement.n100" not in got  # beyond the maps' 80 tuples
    assert all(len(v["per_seed"]) == 2 and v["protocol"] == "ours" for k, v in got.items() if "ag_agreement" in k)
    assert got["bimanual.box.ag_agreement.n50"]["mean"] > got["bimanual.box.ag_agreement.chance"]["mean"]


def test_what_limits_the_guided_controller_is_counted_target_by_target(tmp_path):
    def results(*successes):
        # targets alternately above (away from the body) and below their start
        # the final position errors of target k: the start-to-target distances are 0.5 (away) and 0.2 (toward)
        errors = (0.35, 0.1, 0.45, 0.3)
        return {"success_rate": sum(successes) / len(successes), "n": len(successes),
                "results": [{"success": s, "start": [0.0, 1.0, 0.0], "target": [0.0, 1.5 if k % 2 == 0 else 0.8, 0.0],
                             "position_error": 0.05 if s else errors[k]} for k, s in enumerate(successes)]}

    for seed, (guided, oracle) in enumerate((((True, False, False, True), (True, True, False)),
                                             ((False, False, True, False), (True, False, False)))):
        d = tmp_path / ("seed_%d" % seed)
        d.mkdir()
        peg = {"guided": results(*guided), "oracle": results(*oracle), "bimanual": {"success_rate": 0.1}}
        (d / "metrics.json").write_text(json.dumps({"peg_in_hole_authors": {"box": peg}}))
    summary = summarize(tmp_path, [0, 1])
    m = summary["metrics"]
    # seed 0, the oracle's 3 targets: (T, T) both, (F, T) oracle only, (F, F) neither; seed 1: (F, T), (F, F),
    # (T, F)
    assert m["peg_in_hole.box.guided_vs_oracle.only_oracle"]["per_seed"] == pytest.approx([1 / 3, 1 / 3])
    assert m["peg_in_hole.box.guided_vs_oracle.neither"]["per_seed"] == pytest.approx([1 / 3, 1 / 3])
    assert m["peg_in_hole.box.guided_vs_oracle.only_guided"]["per_seed"] == pytest.approx([0.0, 1 / 3])
    assert "peg_in_hole_d02.box.guided_vs_oracle.neither" not in m  # the seeds ran no d = 0.2 tasks
    # guided, seed 0: away (T, F), toward (F, T); seed 1: away (F, T), toward (F, F)
    assert m["peg_in_hole.box.guided.success_away"]["per_seed"] == [0.5, 0.5]
    assert m["peg_in_hole.box.guided.success_toward"]["per_seed"] == [0.5, 0.0]
    # guided's failures, seed 0: targets 1 (error 0.1 of 0.2: near) and 2 (0.45 of 0.5: stuck); seed 1: 0 (0.35 of
    # 0.5: neither), 1 (near) and 3 (0.3 of 0.2: stuck, it went the wrong way; within 0.3, but not near)
    assert m["peg_in_hole.box.guided.failed_near"]["per_seed"] == pytest.approx([0.5, 1 / 3])
    assert m["peg_in_hole.box.guided.failed_stuck"]["per_seed"] == pytest.approx([0.5, 1 / 3])
    table = multiseed.controllers_table(summary)
    assert table.count("\n") == 3
    row = table.splitlines()[2]
    assert row.startswith("| box | d = 0.4 (authors') | 0.1 [0.1, 0.1] | not measured | 0.375 [")
    assert "| 0.5 [0.5, 0.5] / 0.25 [" in row and "/ 0.167 [-1.95, 2.28] | 0.417 [" in row
    assert "## Peg-in-hole by controller" in (tmp_path / "summary.md").read_text()
    assert multiseed.controllers_table({"metrics": {}}) == ""
