"""
OctoMap with the paper's settings, and its projection to a 2-D grid.

Both the LiDAR ground truth and the CFAR baseline insert point clouds into
OctoMap itself (``pyoctomap``: hit 0.7, miss 0.4, clamping 0.12-0.97, 0.1 m
voxels) and read a height band of it back as an occupancy grid: a column's
probability is the largest of the known voxels of the band above it (an
obstacle anywhere in the band blocks the column), unknown where none is
known.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.occupancy.grid_map import GridMap


HIT, MISS, CLAMP_MIN, CLAMP_MAX = 0.7, 0.4, 0.12, 0.97
RESOLUTION = 0.1  # [m]


def new_octree(resolution: float = RESOLUTION):
    """Return an empty ``pyoctomap.OcTree`` with the paper's sensor model and clamps."""
    import pyoctomap  # the real OctoMap library

    tree = pyoctomap.OcTree(resolution)
    tree.setProbHit(HIT)
    tree.setProbMiss(MISS)
    tree.setClampingThresMin(CLAMP_MIN)
    tree.setClampingThresMax(CLAMP_MAX)
    return tree


def insert_scan(tree, points: np.ndarray, sensor: np.ndarray, max_range: float) -> None:
    """
    Ray-cast ``points`` (n, 3) [m] from ``sensor`` (3,) [m] into ``tree``.

    Misses along each ray, a hit at its end.
    """
    if len(points):
        tree.insertPointCloud(
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(sensor, dtype=np.float64),
            float(max_range),
        )


def project(
    tree,
    z_lo: float,
    z_hi: float,
    resolution: float = RESOLUTION,
    margin: float = 1.0,
    frame: str = 'camera_init',
) -> GridMap:
    """
    Return the grid of the voxels meeting the height band [z_lo, z_hi] [m].

    With ``margin`` [m] of unknown cells around the known ones.
    """
    tree.updateInnerOccupancy()
    cells = []
    for leaf in tree.begin_leafs():
        x, y, z = leaf.getCoordinate()
        size = leaf.getSize()
        if z - size / 2 < z_hi and z + size / 2 > z_lo:
            cells.append((x, y, size, leaf.current_node.getOccupancy()))
    if not cells:
        return GridMap(np.full((1, 1), np.nan), (0.0, 0.0), resolution, frame)
    arr = np.array(cells)
    lo = (
        np.floor((arr[:, :2] - arr[:, 2:3] / 2).min(axis=0) / resolution - margin / resolution)
        * resolution
    )
    hi = (
        np.ceil((arr[:, :2] + arr[:, 2:3] / 2).max(axis=0) / resolution + margin / resolution)
        * resolution
    )
    w, h = np.rint((hi - lo) / resolution).astype(int)
    prob = np.full((h, w), np.nan)
    for x, y, size, p in cells:
        n = int(round(size / resolution))
        c0 = int(round((x - size / 2 - lo[0]) / resolution))
        r0 = int(round((y - size / 2 - lo[1]) / resolution))
        block = prob[r0: r0 + n, c0: c0 + n]
        prob[r0: r0 + n, c0: c0 + n] = np.fmax(block, p)
    return GridMap(prob, (float(lo[0]), float(lo[1])), resolution, frame)
