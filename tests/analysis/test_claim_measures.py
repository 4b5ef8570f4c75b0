"""The claims measured on saved maps: the bimanual AG of a map's first tuples against the whole map's, and
Fig. 6's predicted rotation."""

import numpy as np
import pytest

from explauto_bimanual import claim_measures as C
from explauto_bimanual.environments import make_object
from explauto_bimanual.sensorimotor_models import SensoryMap


def _bimanual_map(n, rng, consistent=True):
    """A bimanual map (the study's layout) of ``n`` tuples: the object at random positions moving in random
    directions; with ``consistent`` both hands moved along the object's motion, else at random."""
    m = SensoryMap([0, 3], [6], actuator_positions=False, rotation=True, position_bounds=((-2.0, 0.0), (2.0, 3.0)),
                   alpha_limit=np.pi / 8, normalize=True)
    for _ in range(n):
        pos = rng.uniform([-1.0, 0.3], [1.0, 1.8])
        a = rng.uniform(0, 2 * np.pi)
        vel = 0.15 * np.array([np.cos(a), np.sin(a)])
        hands = np.r_[vel, vel] if consistent else rng.uniform(-0.3, 0.3, 4)
        m.update(actuator_vel=hands, target_pos=pos, target_vel=vel, alpha=0.0)
    return m


def test_first_tuples_is_the_map_after_n_updates_and_leaves_the_map_alone():
    rng = np.random.default_rng(0)
    m = _bimanual_map(40, rng)
    before = m.get_state()[0]["rows"].copy()
    head = C.first_tuples(m, 15)
    assert head.size() == 15 and head.mode == "exploit" and m.size() == 40
    np.testing.assert_array_equal(head.get_state()[0]["rows"], before[:15])
    np.testing.assert_array_equal(m.get_state()[0]["rows"], before)
    for bad in (0, 41, 2.5):
        with pytest.raises((ValueError, TypeError), match="'n'"):
            C.first_tuples(m, bad)
    assert not C.first_tuples(m, 1).model.bootstrapped_s and C.first_tuples(m, 2).model.bootstrapped_s
    empty = SensoryMap([0, 3], [6], actuator_positions=False, rotation=True)
    with pytest.raises(ValueError, match="'sensory_map'.*empty"):
        C.first_tuples(empty, 1)


def test_a_consistent_map_agrees_early_and_a_random_one_does_not():
    rng = np.random.default_rng(1)
    consistent = C.tuple_consistency(_bimanual_map(600, rng), sizes=(50, 100, 1000))
    assert consistent["tuples"] == 600 and consistent["sizes"] == [50, 100]  # sizes at or above the map's: left out
    assert len(consistent["agreement"]) == 2
    # hands along the goal in every tuple: 50 tuples already point the hands along every goal
    assert min(consistent["agreement"]) > 0.9 and consistent["half"] > 0.9
    assert abs(consistent["chance"]) < 0.1  # a random tuple's hands point anywhere
    random = C.tuple_consistency(_bimanual_map(600, rng, consistent=False), sizes=(50,))
    assert random["agreement"][0] < 0.5
    assert all(-1.0 <= a <= 1.0 for a in consistent["agreement"] + random["agreement"])


def _two_point_map(spec, rng, n=300):
    """A two-point map f_6,7,0 whose pushes turn the object by 0.5 rad per unit of the push's lateral offset; a
    marker that does not turn with the object (the circle's) moves with the centre."""
    m = SensoryMap([0], [6, 7], actuator_positions=True, rotation=False)
    for _ in range(n):
        centre = np.array([0.0, 1.0]) + rng.normal(0, 0.05, 2)
        a = rng.uniform(0, 2 * np.pi)
        u = np.array([np.cos(a), np.sin(a)])
        at = centre + 0.5 * u
        push = -0.05 * u + rng.normal(0, 0.02, 2)
        v = 2.0 * push
        marker = np.asarray(spec.marker, dtype=float)
        w = 0.5 * (u[0] * push[1] - u[1] * push[0]) / 0.05
        v7 = v + (w * np.array([-marker[1], marker[0]]) if spec.marker_rotates else 0.0)
        m.update(actuator_vel=push, target_pos=np.r_[centre, centre + marker], target_vel=np.r_[v, v7],
                 actuator_pos=at)
    return m


def test_fig6_rotation_is_zero_for_a_marker_that_does_not_turn():
    rng = np.random.default_rng(2)
    box, circle = make_object("box"), make_object("circle")
    r_box = C.two_point_rotation(_two_point_map(box, rng), box)
    r_circle = C.two_point_rotation(_two_point_map(circle, rng), circle)
    assert r_circle["rotation"] == 0.0 and r_circle["relative"] == 0.0 and r_circle["directions"] == 20
    assert r_box["rotation"] > 0.05 and r_box["speed"] > 0
    assert r_box["relative"] == pytest.approx(r_box["rotation"] * np.linalg.norm(box.marker) / r_box["speed"])


def test_measure_study_reads_what_the_stages_saved(tmp_path):
    rng = np.random.default_rng(3)
    (tmp_path / "stages" / "bimanual").mkdir(parents=True)
    _bimanual_map(120, rng).save(tmp_path / "stages" / "bimanual" / "bimanual_box.npz")
    (tmp_path / "stages" / "bimanual" / "bimanual_circle.npz").write_bytes(b"not a map")
    out = C.measure_study(tmp_path, ["box", "circle"])
    # no event learners saved: no Fig. 6; the damaged circle map is left out
    assert set(out["consistency"]) == {"box"} and out["fig6"] == {}
    assert out["consistency"]["box"]["sizes"] == [10, 25, 50, 100]
    assert set(out["coverage"]) == {"box"}


def test_motion_coverage_counts_the_tuples_by_direction():
    m = SensoryMap([0, 3], [6], actuator_positions=False, rotation=True, position_bounds=((-2.0, 0.0), (2.0, 3.0)),
                   alpha_limit=np.pi / 8, normalize=True)
    for vel in ((0.0, 0.1), (0.0, -0.1), (0.1, 0.0), (0.1, 0.1), (0.01, 0.0)):
        m.update(actuator_vel=np.zeros(4), target_pos=(0.0, 1.0), target_vel=vel, alpha=0.0)
    assert C.motion_coverage(m) == {"away": 0.4, "toward": 0.2, "sideways": 0.4}
