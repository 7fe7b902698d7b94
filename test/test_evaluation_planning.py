"""A* and RoL / LoR on hand-built maps."""

import math

import numpy as np
import pytest
from rpm_ros.evaluation.planning import astar, paired_planning, planning_metrics, traversable
from rpm_ros.evaluation.shares import difference_interval, mcnemar_p, wilson_interval, Z_95
from rpm_ros.occupancy.grid_map import GridMap


def _corridor(gap: bool) -> GridMap:
    """Return a 3 m x 2 m room split by a wall at x = 1.5 m, with a 0.8 m gap when ``gap``."""
    p = np.zeros((20, 30))
    p[[0, -1], :] = 1.0
    p[:, [0, -1]] = 1.0
    p[:, 15] = 1.0
    if gap:
        p[6:14, 15] = 0.0
    return GridMap(p, (0.0, 0.0), 0.1)


def test_astar_finds_the_shortest_8_connected_path():
    free = np.ones((5, 5), bool)
    path = astar(free, (0, 0), (4, 4))
    assert len(path) == 5  # pure diagonal
    free[1:4, 2] = False
    path = astar(free, (2, 0), (2, 4))
    cost = sum(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(path, path[1:]))
    assert cost == pytest.approx(
        2 * math.sqrt(2) + 2 * math.sqrt(2)
    )  # around the wall: (2,0)->(0,2)->(2,4)
    assert astar(np.eye(3, dtype=bool) == 0, (0, 1), (0, 1)) == [(0, 1)]


def test_inflation_is_a_true_disk():
    p = np.zeros((11, 11))
    p[5, 5] = 1.0
    t = traversable(p, 2.0)
    assert not t[5, 7] and not t[6, 6] and not t[7, 5]  # distance 2, sqrt 2, 2
    assert t[7, 7] and t[5, 8] and t[6, 7]  # distances 2.83, 3 and 2.24: outside the disk


def test_a_map_identical_to_its_ground_truth_scores_one():
    gt = _corridor(gap=True)
    m = planning_metrics(gt, gt, pairs=50, seed=3)
    assert m['rol'] == 1.0 and m['lor'] == 1.0 and m['pairs'] == 50


def test_a_closed_gap_fails_exactly_the_pairs_that_must_cross_it():
    from rpm_ros.evaluation.planning import common_window, sample_pairs

    gt, radar = _corridor(gap=True), _corridor(gap=False)
    m = planning_metrics(gt, radar, pairs=100, seed=7)
    g, e = common_window(gt, radar)
    pairs = sample_pairs(traversable(g, 2.0) & traversable(e, 2.0), 100, 7)
    same_side = np.mean([(s[1] < 15) == (t[1] < 15) for s, t in pairs])
    assert 0.2 < same_side < 0.8
    assert m['rol'] == pytest.approx(
        same_side
    )  # radar map: no way through, those pairs have no path
    assert m['lor'] == pytest.approx(
        same_side
    )  # ground truth paths through the gap cross radar-occupied cells
    assert m['no_path_radar'] == round((1 - same_side) * 100)


def test_pairs_are_reproducible_from_the_seed():
    gt = _corridor(gap=True)
    assert (
        planning_metrics(gt, gt, 20, seed=1)['_examples']
        == planning_metrics(gt, gt, 20, seed=1)['_examples']
    )


def test_false_free_counts_the_free_cells_the_ground_truth_does_not_hold_free():
    gt = _corridor(gap=True)
    leaky = gt.probability.copy()
    outside = np.full((20, 10), 0.1)  # 200 free cells beyond the room, unknown in the ground truth
    est = GridMap(np.concatenate([leaky, outside], axis=1), (0.0, 0.0), 0.1)
    gt_grid = GridMap(
        np.concatenate([gt.probability, np.full((20, 10), np.nan)], axis=1), (0.0, 0.0), 0.1
    )
    free_inside = int(np.sum(gt.probability < 0.4))
    m = planning_metrics(gt_grid, est, pairs=10, seed=1)
    assert m['false_free'] == pytest.approx(200 / (200 + free_inside))
    assert planning_metrics(gt, gt, pairs=10)['false_free'] == 0.0


@pytest.mark.parametrize('k,n', [(0, 10), (3, 10), (185, 200), (200, 200), (1, 1)])
def test_wilson_bounds_are_where_the_score_test_just_accepts(k, n):
    """
    Both bounds p0 solve (k/n - p0)^2 = z^2 p0 (1 - p0) / n.

    (the definition; at k = 0 or n one is 0 or 1).
    """
    lo, hi = wilson_interval(k, n)
    p = k / n
    assert lo <= p <= hi
    for p0 in (lo, hi):
        assert (p - p0) ** 2 == pytest.approx(Z_95**2 * p0 * (1 - p0) / n, rel=1e-9, abs=1e-15)
    assert (lo == 0.0) == (k == 0) and (hi == 1.0) == (k == n)


def test_wilson_interval_matches_hand_values():
    assert wilson_interval(0, 10)[1] == pytest.approx(Z_95**2 / (10 + Z_95**2))  # 0.2775
    assert wilson_interval(200, 200)[0] == pytest.approx(200 / (200 + Z_95**2))  # 0.9812
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_difference_interval_reproduces_newcombes_worked_example():
    """Newcombe (1998), Stat. Med. 17:873, method 10 on 56/70 against 48/80: 0.0524 to 0.3339."""
    d, lo, hi = difference_interval((56, 70), (48, 80))
    assert (round(d, 4), round(lo, 4), round(hi, 4)) == (0.2, 0.0524, 0.3339)
    d, lo, hi = difference_interval(
        (185, 200), (186, 200)
    )  # the hall's RoL, SAR against RA: one pair
    assert lo < 0 < hi


def test_planning_metrics_carry_the_counts_and_intervals_of_their_shares():
    gt, radar = _corridor(gap=True), _corridor(gap=False)
    m = planning_metrics(gt, radar, pairs=100, seed=7)
    assert m['rol'] == m['rol_ok'] / m['pairs'] and m['lor'] == m['lor_ok'] / m['pairs']
    assert m['rol_interval'] == list(wilson_interval(m['rol_ok'], 100))
    assert m['lor_interval'] == list(wilson_interval(m['lor_ok'], 100))


def test_mcnemar_p_is_the_exact_binomial_test_of_the_discordant_pairs():
    from scipy.stats import binomtest

    assert mcnemar_p(0, 0) == 1.0
    assert (
        mcnemar_p(3, 0) == 0.25 and mcnemar_p(0, 5) == 2 / 32
    )  # 2 * 0.5^n: all discordant pairs one way
    for a, b in [(9, 5), (1, 1), (20, 7), (0, 12), (44, 10)]:
        assert mcnemar_p(a, b) == pytest.approx(binomtest(min(a, b), a + b, 0.5).pvalue, rel=1e-12)


def test_paired_planning_asks_both_maps_the_same_pairs():
    """
    A perfect map against one whose gap is closed.

    The perfect one alone gets every crossing pair right.
    """
    from rpm_ros.evaluation.planning import common_window, sample_pairs

    gt, closed = _corridor(gap=True), _corridor(gap=False)
    m = paired_planning(gt, gt, closed, pairs=100, seed=7)
    g, e = common_window(gt, closed)
    pairs = sample_pairs(
        traversable(g, 2.0) & traversable(e, 2.0), 100, 7
    )  # free in gt and closed: the common set
    crossing = sum((s[1] < 15) != (t[1] < 15) for s, t in pairs)
    assert 20 < crossing < 80 and m['pairs'] == 100
    assert m['rol_a'] == 1.0 and m['rol_b'] == pytest.approx(1 - crossing / 100)
    assert (m['rol_a_only'], m['rol_b_only']) == (crossing, 0) and m['rol_p'] == mcnemar_p(
        crossing, 0
    )
    assert m['lor_a'] == 1.0 and m['lor_b'] == pytest.approx(1 - crossing / 100)
    assert (m['lor_a_only'], m['lor_b_only']) == (crossing, 0)
    swapped = paired_planning(gt, closed, gt, pairs=100, seed=7)
    assert (swapped['rol_a_only'], swapped['rol_b_only']) == (0, crossing)
