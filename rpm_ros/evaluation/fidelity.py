"""
Obstacle fidelity (docs/evaluation.md): Chamfer, Hausdorff, F-score at 0.2 m.

Occupied cells (P > 0.6) of each map become points at their exact cell
centres [m]; G from the ground truth, E from the map under evaluation.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.occupancy.grid_map import GridMap
from scipy.spatial import cKDTree


OCCUPIED_P = 0.6
F_RADIUS = 0.2  # [m]


def nearest_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each point of ``a`` (n, 2), the distance to the nearest point of ``b`` (m, 2) [m]."""
    if len(a) == 0:
        return np.zeros(0)
    if len(b) == 0:
        return np.full(len(a), np.inf)
    return cKDTree(b).query(a)[0]


def point_metrics(gt: np.ndarray, est: np.ndarray, radius: float = F_RADIUS) -> dict:
    """
    Return Chamfer, Hausdorff [m], precision, recall and F-score [1] of two point sets.

    Chamfer is the sum of the two one-directional mean distances; ``n_gt`` and ``n_map`` count
    the points. Without points on either side the distances are infinite.
    """
    g_to_e = nearest_distances(gt, est)
    e_to_g = nearest_distances(est, gt)
    if len(gt) == 0 or len(est) == 0:
        return {
            'chamfer': float('inf'),
            'hausdorff': float('inf'),
            'precision': 0.0,
            'recall': 0.0,
            'fscore': 0.0,
            'n_gt': int(len(gt)),
            'n_map': int(len(est)),
        }
    precision = float(np.mean(e_to_g <= radius))
    recall = float(np.mean(g_to_e <= radius))
    f = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return {
        'chamfer': float(g_to_e.mean() + e_to_g.mean()),
        'hausdorff': float(max(g_to_e.max(), e_to_g.max())),
        'precision': precision,
        'recall': recall,
        'fscore': float(f),
        'n_gt': int(len(gt)),
        'n_map': int(len(est)),
    }


def fidelity(
    gt: GridMap, est: GridMap, threshold: float = OCCUPIED_P, radius: float = F_RADIUS
) -> dict:
    """:func:`point_metrics` of the occupied cells of two maps in the same frame."""
    return point_metrics(gt.occupied_points(threshold), est.occupied_points(threshold), radius)
