"""
Usefulness for planning (docs/evaluation.md): A* on both maps, RoL and LoR.

Start/goal pairs come from a seeded generator among cells free in both maps
after inflation (start != goal). A* runs on the 8-connected grid (steps 1
and sqrt 2, Euclidean heuristic) after inflating occupied cells by a true
disk of the robot radius; unknown cells are not traversable. RoL: the share
of paths planned on the radar map that stay on free cells of the ground
truth. LoR: the share of paths planned on the ground truth that stay on free
cells of the radar map. A pair with no path counts as a failure.

Each share comes with its 95 % Wilson score interval
(:mod:`rpm_ros.evaluation.shares`). :func:`paired_planning` asks two maps
the same pairs, so that they can be compared pair by pair.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from rpm_ros.errors import ConfigError
from rpm_ros.evaluation.shares import mcnemar_p, wilson_interval
from rpm_ros.occupancy.grid_map import GridMap
from scipy.ndimage import binary_dilation


_STEPS = [
    (-1, -1, math.sqrt(2)),
    (-1, 0, 1.0),
    (-1, 1, math.sqrt(2)),
    (0, -1, 1.0),
    (0, 1, 1.0),
    (1, -1, math.sqrt(2)),
    (1, 0, 1.0),
    (1, 1, math.sqrt(2)),
]


def common_window(*grids: GridMap) -> list[np.ndarray]:
    """
    Return the maps' probabilities on the union of their extents (NaN outside a map).

    Cells must align.
    """
    r = grids[0].resolution
    offs = []
    for g in grids:
        if abs(g.resolution - r) > 1e-9:
            raise ConfigError(
                f'maps have resolutions {r} and {g.resolution}; planning needs one grid'
            )
        o = np.array(g.origin) / r
        if np.any(np.abs(o - np.round(o)) > 1e-6):
            raise ConfigError(
                f'map origin {g.origin} is not on the {r} m lattice; cells of the two maps do not '
                'align'
            )
        offs.append(np.round(o).astype(int))
    lo = np.min(offs, axis=0)
    hi = np.max([o + np.array(g.shape[::-1]) for g, o in zip(grids, offs)], axis=0)
    out = []
    for g, o in zip(grids, offs):
        full = np.full((hi[1] - lo[1], hi[0] - lo[0]), np.nan)
        c0, r0 = o - lo
        full[r0: r0 + g.shape[0], c0: c0 + g.shape[1]] = g.probability
        out.append(full)
    return out


FREE_P = 0.4  # a cell with P below this is free (unknown, NaN, is not)


def free_cells(prob: np.ndarray, free: float = FREE_P) -> np.ndarray:
    """Cells whose probability is below ``free``; unknown (NaN) cells are not free."""
    return np.nan_to_num(prob, nan=1.0) < free


def stays_on(path: list[tuple[int, int]] | None, free: np.ndarray) -> bool:
    """Whether a planned path exists and every cell of it is ``free``."""
    return path is not None and all(free[c] for c in path)


def traversable(
    prob: np.ndarray, radius_cells: float, occupied: float = 0.6, free: float = FREE_P
) -> np.ndarray:
    """
    Free cells not within ``radius_cells`` of an occupied cell (true disk).

    Unknown is not traversable.
    """
    occ = np.nan_to_num(prob, nan=0.0) > occupied
    k = int(math.floor(radius_cells))
    yy, xx = np.mgrid[-k: k + 1, -k: k + 1]
    disk = (xx * xx + yy * yy) <= radius_cells * radius_cells
    blocked = binary_dilation(occ, structure=disk) if k > 0 else occ
    return free_cells(prob, free) & ~blocked


def astar(
    free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]] | None:
    """Shortest 8-connected path of cells (row, col) from start to goal over ``free``, or None."""
    h, w = free.shape
    gr, gc = goal
    best = {start: 0.0}
    parent = {start: None}
    heap = [(math.hypot(start[0] - gr, start[1] - gc), 0.0, start)]
    while heap:
        _, g, cell = heapq.heappop(heap)
        if cell == goal:
            path = []
            while cell is not None:
                path.append(cell)
                cell = parent[cell]
            return path[::-1]
        if g > best.get(cell, math.inf):
            continue
        r, c = cell
        for dr, dc, cost in _STEPS:
            nr, nc = r + dr, c + dc
            if 0 <= nr < h and 0 <= nc < w and free[nr, nc]:
                ng = g + cost
                if ng < best.get((nr, nc), math.inf):
                    best[(nr, nc)] = ng
                    parent[(nr, nc)] = cell
                    heapq.heappush(heap, (ng + math.hypot(nr - gr, nc - gc), ng, (nr, nc)))
    return None


def sample_pairs(
    candidates: np.ndarray, n: int, seed: int
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``n`` start/goal pairs of distinct cells among ``candidates`` (bool grid), reproducibly."""
    cells = np.argwhere(candidates)
    if len(cells) < 2:
        return []
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(n):
        i, j = rng.choice(len(cells), size=2, replace=False)
        pairs.append((tuple(int(v) for v in cells[i]), tuple(int(v) for v in cells[j])))
    return pairs


def planning_metrics(
    gt: GridMap, est: GridMap, pairs: int = 200, seed: int = 0, robot_radius: float = 0.2
) -> dict:
    """RoL, LoR and the counts behind them."""
    g, e = common_window(gt, est)
    radius = robot_radius / gt.resolution
    g_trav, e_trav = traversable(g, radius), traversable(e, radius)
    g_free, e_free = free_cells(g), free_cells(e)
    chosen = sample_pairs(g_trav & e_trav, pairs, seed)
    rol_ok = lor_ok = no_path_radar = no_path_gt = 0
    examples = []
    for s, t in chosen:
        on_radar = astar(e_trav, s, t)
        on_gt = astar(g_trav, s, t)
        no_path_radar += on_radar is None
        no_path_gt += on_gt is None
        rol_ok += stays_on(on_radar, g_free)
        lor_ok += stays_on(on_gt, e_free)
        if len(examples) < 5:
            examples.append((on_radar, on_gt))
    n = max(len(chosen), 1)
    return {
        'rol': rol_ok / n,
        'lor': lor_ok / n,
        'rol_interval': list(wilson_interval(rol_ok, len(chosen))),
        'lor_interval': list(wilson_interval(lor_ok, len(chosen))),
        'pairs': len(chosen),
        'rol_ok': rol_ok,
        'lor_ok': lor_ok,
        'no_path_radar': no_path_radar,
        'no_path_gt': no_path_gt,
        'seed': seed,
        'robot_radius': robot_radius,
        'false_free': false_free_share(g, e),
        '_examples': examples,
    }


def paired_planning(
    gt: GridMap, a: GridMap, b: GridMap, pairs: int = 200, seed: int = 0, robot_radius: float = 0.2
) -> dict:
    """
    Return RoL and LoR of two radar maps on the same pairs.

    The pairs are cells free in the ground truth and in both maps.

    :func:`planning_metrics` draws each map's pairs where that map is free, so a map that knows
    more free space is asked harder questions (pairs behind an obstacle it cannot see). Here both
    answer the same ones, pair by pair: ``*_a_only`` counts the pairs only ``a`` gets right,
    ``*_b_only`` those only ``b`` does, and ``*_p`` is the exact McNemar test on them
    (:func:`mcnemar_p`).
    """
    g, ea, eb = common_window(gt, a, b)
    radius = robot_radius / gt.resolution
    g_trav, a_trav, b_trav = (traversable(w, radius) for w in (g, ea, eb))
    free = [free_cells(w) for w in (g, ea, eb)]
    chosen = sample_pairs(g_trav & a_trav & b_trav, pairs, seed)
    on_gt = [astar(g_trav, s, t) for s, t in chosen]
    hits = {
        'rol': [
            [stays_on(astar(trav, s, t), free[0]) for s, t in chosen] for trav in (a_trav, b_trav)
        ],
        'lor': [[stays_on(p, free[k]) for p in on_gt] for k in (1, 2)],
    }
    out = {'pairs': len(chosen), 'seed': seed}
    n = max(len(chosen), 1)
    for key, (ha, hb) in hits.items():
        a_only = sum(x and not y for x, y in zip(ha, hb))
        b_only = sum(y and not x for x, y in zip(ha, hb))
        out.update(
            {
                f'{key}_a': sum(ha) / n,
                f'{key}_b': sum(hb) / n,
                f'{key}_a_only': a_only,
                f'{key}_b_only': b_only,
                f'{key}_p': mcnemar_p(a_only, b_only),
            }
        )
    return out


def false_free_share(gt_prob: np.ndarray, est_prob: np.ndarray) -> float:
    """
    Return the share of the map's free cells (P < 0.4) that the ground truth does not hold free.

    Such cells are leaks through walls. Both arrays on one window (see :func:`common_window`);
    NaN is unknown.
    """
    est_free, gt_free = free_cells(est_prob), free_cells(gt_prob)
    return float(np.sum(est_free & ~gt_free) / max(np.sum(est_free), 1))
