"""LiDAR ground truth built the way the paper built it.

A 2-D LiDAR at the body origin is swept along the *true* trajectory; every
scan is inserted into OctoMap itself (``pyoctomap``: hit 0.7, miss 0.4,
clamping 0.12-0.97, 0.1 m voxels), and the voxel layer holding the scan
plane becomes a 2-D grid with free, occupied and unknown cells. Maps are in
the odometry frame (``camera_init``: the body's start pose), the frame the
radar map is built in.
"""
from __future__ import annotations

import numpy as np

from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.poses.se3 import apply, invert
from rpm_ros.sim.surfaces import Segments, first_hit

HIT, MISS, CLAMP_MIN, CLAMP_MAX = 0.7, 0.4, 0.12, 0.97
RESOLUTION = 0.1
SCAN_Z = 0.05  # scan plane height in the odometry frame: the centre of voxel layer [0, 0.1) m


def lidar_scan(origin: np.ndarray, segments: Segments, beams: int, max_range: float) -> np.ndarray:
    """End points (beams, 2) [m] of one 360-degree scan; beams with no hit end beyond ``max_range``."""
    ang = np.arange(beams) * (2 * np.pi / beams)
    far = origin + (max_range * 1.5) * np.stack([np.cos(ang), np.sin(ang)], 1)
    t = first_hit(np.broadcast_to(origin, far.shape), far, segments)
    t = np.minimum(t, 1.0)
    return origin + t[:, None] * (far - origin)


def build_ground_truth(world_poses: np.ndarray, segments: Segments, beams: int, max_range: float,
                       margin: float = 1.0) -> GridMap:
    """Occupancy grid (odometry frame) from LiDAR scans at body poses ``world_poses`` (n, 4, 4)."""
    import pyoctomap  # the real OctoMap library

    tree = pyoctomap.OcTree(RESOLUTION)
    tree.setProbHit(HIT)
    tree.setProbMiss(MISS)
    tree.setClampingThresMin(CLAMP_MIN)
    tree.setClampingThresMax(CLAMP_MAX)
    odom_T_world = invert(world_poses[0])
    for pose in world_poses:
        origin_w = pose[:2, 3]
        ends_w = lidar_scan(origin_w, segments, beams, max_range)
        ends = apply(odom_T_world, np.c_[ends_w, np.zeros(len(ends_w))])
        sensor = apply(odom_T_world, np.array([*origin_w, 0.0]))
        ends[:, 2], sensor[2] = SCAN_Z, SCAN_Z
        tree.insertPointCloud(np.ascontiguousarray(ends), np.ascontiguousarray(sensor), float(max_range))
    tree.updateInnerOccupancy()
    return _slice(tree, margin)


def _slice(tree, margin: float) -> GridMap:
    cells = []
    for leaf in tree.begin_leafs():
        x, y, z = leaf.getCoordinate()
        size = leaf.getSize()
        if abs(z - SCAN_Z) < size / 2:
            cells.append((x, y, size, leaf.current_node.getOccupancy()))
    if not cells:
        return GridMap(np.full((1, 1), np.nan), (0.0, 0.0), RESOLUTION, "camera_init")
    arr = np.array(cells)
    lo = np.floor((arr[:, :2] - arr[:, 2:3] / 2).min(axis=0) / RESOLUTION - margin / RESOLUTION) * RESOLUTION
    hi = np.ceil((arr[:, :2] + arr[:, 2:3] / 2).max(axis=0) / RESOLUTION + margin / RESOLUTION) * RESOLUTION
    w, h = np.rint((hi - lo) / RESOLUTION).astype(int)
    prob = np.full((h, w), np.nan)
    for x, y, size, p in cells:
        n = int(round(size / RESOLUTION))
        c0 = int(round((x - size / 2 - lo[0]) / RESOLUTION))
        r0 = int(round((y - size / 2 - lo[1]) / RESOLUTION))
        prob[r0:r0 + n, c0:c0 + n] = p
    return GridMap(prob, (float(lo[0]), float(lo[1])), RESOLUTION, "camera_init")
