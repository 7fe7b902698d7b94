"""A* and RoL / LoR on hand-built maps."""
import math

import numpy as np
import pytest

from rpm_ros.evaluation.planning import astar, planning_metrics, traversable
from rpm_ros.occupancy.grid_map import GridMap


def _corridor(gap: bool) -> GridMap:
    """A 3 m x 2 m room split by a wall at x = 1.5 m, with a 0.8 m gap when ``gap``."""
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
    assert len(path) == 5                                   # pure diagonal
    free[1:4, 2] = False
    path = astar(free, (2, 0), (2, 4))
    cost = sum(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(path, path[1:]))
    assert cost == pytest.approx(2 * math.sqrt(2) + 2 * math.sqrt(2))   # around the wall: (2,0)->(0,2)->(2,4)
    assert astar(np.eye(3, dtype=bool) == 0, (0, 1), (0, 1)) == [(0, 1)]


def test_inflation_is_a_true_disk():
    p = np.zeros((11, 11))
    p[5, 5] = 1.0
    t = traversable(p, 2.0)
    assert not t[5, 7] and not t[6, 6] and not t[7, 5]     # distance 2, sqrt 2, 2
    assert t[7, 7] and t[5, 8] and t[6, 7]                 # distances 2.83, 3 and 2.24: outside the disk


def test_a_map_identical_to_its_ground_truth_scores_one():
    gt = _corridor(gap=True)
    m = planning_metrics(gt, gt, pairs=50, seed=3)
    assert m["rol"] == 1.0 and m["lor"] == 1.0 and m["pairs"] == 50


def test_a_closed_gap_fails_exactly_the_pairs_that_must_cross_it():
    from rpm_ros.evaluation.planning import common_window, sample_pairs
    gt, radar = _corridor(gap=True), _corridor(gap=False)
    m = planning_metrics(gt, radar, pairs=100, seed=7)
    g, e = common_window(gt, radar)
    pairs = sample_pairs(traversable(g, 2.0) & traversable(e, 2.0), 100, 7)
    same_side = np.mean([(s[1] < 15) == (t[1] < 15) for s, t in pairs])
    assert 0.2 < same_side < 0.8
    assert m["rol"] == pytest.approx(same_side)     # radar map: no way through, those pairs have no path
    assert m["lor"] == pytest.approx(same_side)     # ground truth paths through the gap cross radar-occupied cells
    assert m["no_path_radar"] == round((1 - same_side) * 100)


def test_pairs_are_reproducible_from_the_seed():
    gt = _corridor(gap=True)
    assert planning_metrics(gt, gt, 20, seed=1)["_examples"] == planning_metrics(gt, gt, 20, seed=1)["_examples"]


def test_false_free_counts_the_free_cells_the_ground_truth_does_not_hold_free():
    gt = _corridor(gap=True)
    leaky = gt.probability.copy()
    outside = np.full((20, 10), 0.1)                  # 200 free cells beyond the room, unknown in the ground truth
    est = GridMap(np.concatenate([leaky, outside], axis=1), (0.0, 0.0), 0.1)
    gt_grid = GridMap(np.concatenate([gt.probability, np.full((20, 10), np.nan)], axis=1), (0.0, 0.0), 0.1)
    free_inside = int(np.sum(gt.probability < 0.4))
    m = planning_metrics(gt_grid, est, pairs=10, seed=1)
    assert m["false_free"] == pytest.approx(200 / (200 + free_inside))
    assert planning_metrics(gt, gt, pairs=10)["false_free"] == 0.0
