"""The report's task table: every controller where the metrics have it, older metrics without them still read."""

from types import SimpleNamespace

from explauto_bimanual.reporting import _cap_guided, _limits, _tasks_section


def _episode(success):
    return {"success": success, "actions": 3, "position_error": 0.05 if success else 0.5, "angle_error": 0.0}


def _peg(with_controllers):
    peg = {"bimanual": {"success_rate": 0.5, "n": 2}, "single_arm": {"success_rate": 0.0, "n": 2}, "d": 0.2}
    if with_controllers:
        peg["guided"] = {"success_rate": 0.5, "n": 4,
                         "results": [_episode(s) for s in (True, False, False, True)]}
        peg["scripted"] = {"success_rate": 0.25, "n": 4}
        peg["oracle"] = {"success_rate": 0.67, "n": 3, "results": [_episode(s) for s in (False, True, False)]}
    return peg


def test_guided_is_compared_with_the_oracle_target_by_target():
    # targets 1-3 (the oracle's): guided solved, failed, failed; the oracle failed, solved, failed
    assert _limits(_peg(True)) == ("of 3 targets: 1 solved by the look-ahead only (the learned prediction failed), "
                                   "1 by neither (the reflex, the hand moves or the one-step horizon), 1 by guided "
                                   "only")
    assert _limits(_peg(False)) == "-"


def test_the_table_reads_old_and_new_metrics():
    study = SimpleNamespace(objects=("box", "circle"))
    tasks = {"box": {"peg_in_hole": _peg(True), "pull_toward": {"bimanual": _episode(True), "single_arm": None,
                                                                  "guided": _episode(False)}},
             "circle": {"peg_in_hole": _peg(False), "pull_toward": {"bimanual": _episode(False),
                                                                     "single_arm": _episode(False)}}}
    authors = {"box": dict(_peg(True), d=0.4)}
    text = "\n".join(_tasks_section(study, tasks, authors))
    assert ("| box | d = 0.4 (authors') | 0.50 of 2 | 0.00 of 2 | 0.50 of 4 | 0.25 of 4 | 0.67 of 3 | of 3 targets"
            in text)
    assert "| circle | d = 0.2 (ours) | 0.50 of 2 | 0.00 of 2 | - | - | - | - |" in text
    assert "| box | success | - | error 0.50 |" in text and "| circle | error 0.50 | error 0.50 | - |" in text


def test_the_guided_animation_caption_says_which_episode_it_shows():
    def caption(obj, episode):
        tasks = {obj: {"peg_in_hole": _peg(True)}}
        if episode is not None:
            tasks[obj]["guided_animation_episode"] = episode
        return "".join(_cap_guided(SimpleNamespace(metrics={"tasks": tasks}), obj))

    frames = "a frame every 12 physics steps (every more of them for a long episode: at most 240 frames)"
    assert caption("box", _episode(True)) == (
        "*Paper:* no such figure (its controller is this package's). *Ours:* the guided controller's first "
        "successful peg-in-hole episode of the box (d = 0.2), %s: the object reached its "
        "target in 3 actions (position error 0.05). Guided success rate 0.50 of 4." % frames)
    assert ("none of the guided controller's peg-in-hole episodes of the circle succeeded: its first one (d = 0.2), "
            "%s: the object ended 0.50 from its target after 3 actions." % frames) in caption("circle", _episode(False))
    assert ("*Ours:* the guided controller's recorded peg-in-hole episode of the box (d = 0.2), %s: the object -. "
            "Guided success rate 0.50 of 4." % frames) in caption("box", None)


def test_an_animation_has_at_most_240_frames():
    # a frame every 12 steps up to 2 880 steps, then as many steps per frame as keep 240 frames
    from explauto_bimanual.episode_figures import animation_every

    for n in (1, 12, 100, 2880, 2881, 8000, 10**6):
        every = animation_every(n)
        assert every >= 12 and len(range(0, n, every)) <= 240
        assert every == 12 or len(range(0, n, every - 1)) > 240  # no coarser than it must be
    assert animation_every(2880) == 12 and animation_every(8000) == 34
