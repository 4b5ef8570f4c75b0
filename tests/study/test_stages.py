"""How the study's stages split into parts and what each part waits for."""

import pytest

from explauto_bimanual.stages import STAGES, StageContext, part_cost, part_deps, run_part, stage_parts
from explauto_bimanual.study import SCALES


def _ctx(tmp_path, objects=("box", "circle"), bbb_delta="grasp_region"):
    return StageContext(str(tmp_path), "paper", 0, dict(SCALES["paper"]), objects, bbb_delta)


def test_parts_and_dependencies(tmp_path):
    ctx = _ctx(tmp_path)
    assert stage_parts(ctx, "events") == ("box", "circle")
    assert stage_parts(ctx, "delta_maps") == ("both", "both_authors", "left", "right")
    assert stage_parts(ctx, "absolute_map") == ("reachable", "authors")
    # an object's tasks wait for the same object's maps only
    assert sorted(part_deps(ctx, "tasks", "circle")) == [("bimanual", "circle"), ("events", "circle")]
    assert sorted(part_deps(ctx, "peg_in_hole_authors", "box")) == [("bimanual", "box"), ("events", "box")]
    # a stage over all objects waits for every part of what it reads
    assert sorted(part_deps(ctx, "affordances", "all")) == [("events", "box"), ("events", "circle"),
                                                            ("pusher", "box"), ("pusher", "circle")]
    assert ("delta_maps", "both") in part_deps(ctx, "transfer", "all")
    assert part_deps(ctx, "bimanual", "box") == []
    assert ("delta_maps", "left") in part_deps(_ctx(tmp_path, bbb_delta="workspace"), "bimanual", "box")
    # every dependency is a part of an earlier stage (the stages' order is a valid order of the graph),
    # and nothing waits for the evaluation-only delta-map run
    for k, name in enumerate(STAGES):
        for part in stage_parts(ctx, name):
            for dep, dep_part in part_deps(ctx, name, part):
                assert STAGES.index(dep) < k and dep_part in stage_parts(ctx, dep), (name, part, dep, dep_part)
                assert (dep, dep_part) != ("delta_maps", "both_authors")
            assert part_cost(ctx, name, part) > 0
    # the box's Behaviour-Based Babbling is the longest part, so its chain is started first
    assert part_cost(ctx, "bimanual", "box") == max(part_cost(ctx, n, p) for n in STAGES for p in stage_parts(ctx, n))


def test_an_unknown_part_is_refused(tmp_path):
    with pytest.raises(ValueError, match="'sphere'"):
        run_part(_ctx(tmp_path), "events", "sphere")


def test_curve_ends_never_share_a_value():
    from explauto_bimanual.stages import curve_ends

    assert curve_ends(list(range(100)), 20) == (9.5, 89.5)
    assert curve_ends([1.0, 2.0, 3.0], 20) == (1.0, 3.0)  # halves, the middle left out
    assert curve_ends([4.0, 6.0], 100) == (4.0, 6.0)
    assert curve_ends([1.0], 20) is None and curve_ends([], 20) is None


def test_seeded_episode_refuses_an_index_outside_the_pairs():
    import numpy as np

    from explauto_bimanual.task_stages import seeded_episode

    pairs = [(np.zeros(3), np.zeros(3))] * 2
    with pytest.raises(ValueError, match=r"'i' parameter of seeded_episode must be an int in \[0, 1\]. Got 2"):
        seeded_episode(None, "guided", 8, [0, 5], pairs, 2)
    with pytest.raises(TypeError, match="'i' parameter of seeded_episode"):
        seeded_episode(None, "guided", 8, [0, 5], pairs, 1.0)


def test_the_shown_episode_is_the_first_success_that_needed_an_action():
    from explauto_bimanual.task_stages import _first_success

    def r(success, actions):
        return {"success": success, "actions": actions}

    assert _first_success([r(False, 40), r(True, 0), r(True, 7), r(True, 3)]) == 2
    assert _first_success([r(False, 40), r(True, 0)]) == 1  # only a success without action: that one
    assert _first_success([r(False, 40), r(False, 40)]) == 0


@pytest.mark.parametrize("sigma", [0.0, 0.1])
def test_the_tasks_load_a_bimanual_map_with_the_exploration_noise_it_learned_with(tmp_path, sigma):
    # a study folder saved before the exploration noise (sigma 0) is read as well as one saved with it
    import numpy as np

    from explauto_bimanual.experiments import BehaviorBasedBabbling
    from explauto_bimanual.task_stages import _trained_bbb

    xp = BehaviorBasedBabbling("box", pretrain_iterations=5, reacher_samples=300, eval_every=0, random_state=2,
                               sigma_explo_ratio=sigma, progress=False)
    xp.run(3)
    d = tmp_path / "stages" / "bimanual"
    d.mkdir(parents=True)
    xp.bimanual.save(d / "bimanual_box.npz")
    for arm, model in xp.delta_models.items():
        model.save(d / ("delta_box_%s.npz" % arm))
    ctx = _ctx(tmp_path, objects=("box",))
    ctx.cfg["reacher_samples"] = 300
    bbb = _trained_bbb(ctx, "box")
    assert bbb.sigma_explo_ratio == sigma and bbb.bimanual.size() == 3
    np.testing.assert_array_equal(bbb.bimanual.tuples()["actuator_vel"], xp.bimanual.tuples()["actuator_vel"])
