"""Fig. 5's read-out: how many confident AG directions move the object toward (v_y < 0) or away from the body."""

import numpy as np
import pytest

from explauto_bimanual import affordances as A


def gradient(effect, certainty):
    """A hand-built AG with the given effects (K, 2) and certainties (K,) around an object at (0, 1.5)."""
    effect = np.asarray(effect, dtype=float)
    k = len(effect)
    a = 2 * np.pi * np.arange(k) / k
    u = np.stack([np.cos(a), np.sin(a)], axis=1)
    return A.AffordanceGradient(np.array([0.0, 1.5, 0.0]), a, np.array([0.0, 1.5]) + 0.5 * u, -0.05 * u, effect,
                                np.asarray(certainty, dtype=float))


def test_counts_only_confident_directions():
    ag = gradient([[0.0, -0.2], [0.1, -0.05], [0.0, 0.3], [0.2, 0.1], [0.0, -0.4], [0.0, 0.2]],
                  [0.2, 0.9, 1.0, 0.5, 1.5, 3.0])
    # directions 4 and 5 are beyond the cut-off d <= 1 (direction 2 is exactly at it, so confident)
    assert A.body_direction_counts(ag) == {"confident": 4, "toward": 2, "away": 2}
    assert A.toward_body_fraction(ag) == pytest.approx(0.5)
    assert A.away_from_body_fraction(ag) == pytest.approx(0.5)
    # a stricter cut-off keeps directions 0 and 3 only
    assert A.toward_body_fraction(ag, cutoff=0.5) == pytest.approx(0.5)
    assert A.body_direction_counts(ag, cutoff=0.5) == {"confident": 2, "toward": 1, "away": 1}


def test_all_away_is_zero_toward():
    """The paper's s1/s2 claim: every push moves the object up (away from the torso)."""
    ag = gradient([[0.1, 0.2], [-0.1, 0.05], [0.0, 0.3], [0.3, 0.01]], [0.1, 0.2, 0.3, 0.4])
    assert A.toward_body_fraction(ag) == 0.0
    assert A.away_from_body_fraction(ag) == 1.0


def test_negligible_effects_count_in_the_denominator_only():
    # direction 1 barely moves (norm 5e-4 < 1e-3): confident, but neither toward nor away
    ag = gradient([[0.0, -0.2], [0.0, -5e-4], [0.0, 0.2]], [0.1, 0.1, 0.1])
    assert A.body_direction_counts(ag) == {"confident": 3, "toward": 1, "away": 1}
    assert A.toward_body_fraction(ag) == pytest.approx(1 / 3)
    assert A.toward_body_fraction(ag, min_norm=0.0) == pytest.approx(2 / 3)
    assert A.toward_body_fraction(ag, min_norm=0.5) == 0.0


def test_sideways_motion_is_neither():
    ag = gradient([[0.3, 0.0], [-0.3, 0.0]], [0.1, 0.1])
    assert A.toward_body_fraction(ag) == 0.0 and A.away_from_body_fraction(ag) == 0.0


def test_unreachable_probe_directions_are_not_confident():
    ag = gradient([[np.nan, np.nan], [0.0, -0.2]], [0.0, 0.0])
    assert A.body_direction_counts(ag) == {"confident": 1, "toward": 1, "away": 0}


def test_nan_when_no_direction_is_confident():
    ag = gradient([[0.0, -0.2], [0.0, 0.2]], [1.5, 2.0])
    assert np.isnan(A.toward_body_fraction(ag)) and np.isnan(A.away_from_body_fraction(ag))
    assert A.body_direction_counts(ag)["confident"] == 0


def test_bad_parameters_are_named():
    ag = gradient([[0.0, -0.2]], [0.1])
    with pytest.raises(ValueError, match="'min_norm'.*-1"):
        A.toward_body_fraction(ag, min_norm=-1.0)
    with pytest.raises(ValueError, match="'cutoff'"):
        A.toward_body_fraction(ag, cutoff=float("nan"))
    bad = A.AffordanceGradient(ag.object_pose, ag.directions, ag.incidence, ag.actuator_velocity,
                               np.zeros((1, 3)), ag.certainty)
    with pytest.raises(ValueError, match="'ag'"):
        A.toward_body_fraction(bad)


def test_the_authors_query_reads_a_learned_map():
    """A map whose every stored push moved the object up predicts 'away' from all confident directions."""
    from explauto_bimanual.sensorimotor_models import TwoSIPMap

    rng = np.random.default_rng(0)
    f = TwoSIPMap(6, 0, n_neighbors=1)
    for _ in range(60):
        a = rng.uniform(0, 2 * np.pi)
        u = np.array([np.cos(a), np.sin(a)])
        f.update(actuator_pos=np.array([0.0, 1.5]) + 0.5 * u, actuator_vel=-0.05 * u, target_pos=(0.0, 1.5),
                 target_vel=(0.02 * u[0], 0.1 + rng.uniform(0, 0.05)))
    ag = A.affordance_gradient(f, A.FIG5_POSITIONS["paper_position"], **A.AUTHORS_AG_QUERY)
    assert ag.effect.shape == (20, 2)
    assert A.body_direction_counts(ag)["confident"] == 20
    assert A.toward_body_fraction(ag) == 0.0 and A.away_from_body_fraction(ag) == 1.0
    # far from every stored input, no direction is confident
    far = A.affordance_gradient(f, (3.0, 4.0, 0.0), **A.AUTHORS_AG_QUERY)
    assert np.isnan(A.toward_body_fraction(far))
