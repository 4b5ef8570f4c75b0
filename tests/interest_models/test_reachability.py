"""Reachability maps: kernel, caps, exact sampling, bounds, persistence, Fig. 3 plot."""

import numpy as np
import pytest

from explauto_bimanual.interest_models import ReachabilityMap, ReachabilityMaps, gaussian_kernel


def test_defaults_and_kernel():
    m = ReachabilityMap(random_state=0)
    assert m.shape == (640, 480)
    k = gaussian_kernel()
    assert k.shape == (32, 32) and k[16, 16] == 1.0
    # FWHM 5 cells: half maximum 2.5 cells from the peak
    r = np.arange(32) - 16
    profile = np.exp(-(r**2) / (2 * (5 / 2.3548200450309493) ** 2))
    np.testing.assert_allclose(k[16], profile)
    assert np.interp(2.5, [2, 3], [profile[18], profile[19]]) == pytest.approx(0.5, abs=0.02)


def test_add_and_cap():
    m = ReachabilityMap(random_state=0)
    m.add((0.0, 1.0))
    assert m.occupancy((0.0, 1.0)) == pytest.approx(1.0)
    assert m.occupancy((0.0 + 3 / 64, 1.0)) == pytest.approx(np.exp(-9 / (2 * (5 / 2.3548) ** 2)), rel=1e-3)
    for _ in range(300):
        m.add((0.0, 1.0))
    assert m.grid.max() == 100.0
    m.add((-5.0, -1.5))  # a corner: the kernel is cut at the border
    assert m.occupancy((-5.0, -1.5)) == pytest.approx(1.0)


def test_samples_never_fall_on_empty_cells_and_follow_occupancy():
    m = ReachabilityMap(random_state=1)
    m.add((1.0, 2.0), weight=3.0)
    m.add((-2.0, 0.0), weight=1.0)
    s = m.sample(20000)
    assert s.shape == (20000, 2)
    occ = np.array([m.occupancy(p) for p in s[:2000]])
    assert np.all(occ > 0)
    near_a = np.linalg.norm(s - [1.0, 2.0], axis=1) < 0.3
    near_b = np.linalg.norm(s - [-2.0, 0.0], axis=1) < 0.3
    assert near_a.mean() + near_b.mean() > 0.99
    assert near_a.mean() / near_b.mean() == pytest.approx(3.0, rel=0.1)


def test_outside_extent():
    m = ReachabilityMap(random_state=0)
    with pytest.raises(ValueError, match="'point' parameter"):
        m.add((9.0, 0.0))
    with pytest.raises(ValueError, match="'point' parameter"):
        m.add((np.nan, 0.0))
    assert m.empty
    c = ReachabilityMap(outside="clip", random_state=0)
    c.add((9.0, 0.0))
    assert c.occupancy((5.0, 0.0)) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="empty"):
        ReachabilityMap().sample()
    with pytest.raises(ValueError, match="'outside' parameter"):
        ReachabilityMap(outside="wrap")


def test_maps_joint_sampling_save_load_and_plot(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    maps = ReachabilityMaps(sips=range(8), random_state=3)
    rng = np.random.default_rng(0)
    for s in range(8):
        for p in rng.uniform([-2, 0], [2, 2], (20, 2)):
            maps.add(s, p)
    goals = maps.sample([0, 3], n=5)
    assert goals.shape == (5, 4)
    path = tmp_path / "maps.npz"
    maps.save(path)
    again = ReachabilityMaps.load(path, random_state=3)
    for s in range(8):
        np.testing.assert_array_equal(again[s].grid, maps[s].grid)
    np.testing.assert_array_equal(ReachabilityMaps.load(path, random_state=5).sample([0, 3], 3),
                                  ReachabilityMaps.load(path, random_state=5).sample([0, 3], 3))
    axes = maps.plot()
    assert len(axes) == 5
    plt.close("all")
    with pytest.raises(KeyError):
        maps[9]


def test_incremental_row_sums_and_two_level_sampling_stay_exact():
    rng = np.random.default_rng(5)
    m = ReachabilityMap(random_state=2)
    for k in range(300):
        m.add(rng.uniform([-3.2, -1.2], [3.2, 5.2]), weight=float(rng.choice([1e-9, 1.0, 1e6])))
        if k % 50 == 0:
            s = m.sample(50)
            assert all(m.occupancy(p) > 0 for p in s)  # never an empty cell, whatever the weights
    np.testing.assert_allclose(m._rows(), m.grid.sum(axis=1), rtol=0, atol=0)  # kept up to date exactly
    one = ReachabilityMap(random_state=0)
    one.add((0.5, 0.5))
    s = one.sample(500)
    assert np.all(np.abs(s - [0.5, 0.5]).max(axis=1) < one.cell * (one.kernel_size // 2 + 1))
    a, b = ReachabilityMap(random_state=7), ReachabilityMap(random_state=7)
    for mm in (a, b):
        mm.add((1.0, 1.0))
        mm.add((-1.0, 3.0), weight=2.0)
    np.testing.assert_array_equal(a.sample(100), b.sample(100))  # same seed, same goals
