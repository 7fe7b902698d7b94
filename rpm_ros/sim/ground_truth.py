"""
LiDAR ground truth built the way the paper built it.

A 2-D LiDAR at the body origin scans from the *true* trajectory, and each scan is placed at the
odometry's pose of its time, as FAST-LIO's own map and the paper's LiDAR ground truth place
theirs: where the odometry drifts, the ground truth drifts with it, as the radar map does. Every
scan is inserted into OctoMap itself (``pyoctomap``: hit 0.7, miss 0.4, clamping 0.12-0.97,
0.1 m voxels), and the voxel layer holding the scan plane becomes a 2-D grid with free, occupied
and unknown cells. Maps are in the odometry frame (``camera_init``: the body's start pose), the
frame the radar map is built in.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.occupancy.octomap_grid import insert_scan, new_octree, project, RESOLUTION
from rpm_ros.poses.se3 import apply, invert
from rpm_ros.sim.surfaces import first_hit, Segments


SCAN_Z = 0.05  # scan plane height in the odometry frame: the centre of voxel layer [0, 0.1) m


def lidar_scan(origin: np.ndarray, segments: Segments, beams: int, max_range: float) -> np.ndarray:
    """
    End points (beams, 2) [m] of one 360-degree scan.

    Beams with no hit end beyond ``max_range``.
    """
    ang = np.arange(beams) * (2 * np.pi / beams)
    far = origin + (max_range * 1.5) * np.stack([np.cos(ang), np.sin(ang)], 1)
    t = first_hit(np.broadcast_to(origin, far.shape), far, segments)
    t = np.minimum(t, 1.0)
    return origin + t[:, None] * (far - origin)


def build_ground_truth(
    world_poses: np.ndarray,
    segments: Segments,
    beams: int,
    max_range: float,
    margin: float = 1.0,
    odometry_poses: np.ndarray | None = None,
) -> GridMap:
    """
    Occupancy grid (odometry frame) from LiDAR scans at body poses ``world_poses`` (n, 4, 4).

    Each scan, made from its true pose, is placed at ``odometry_poses`` (n, 4, 4:
    camera_init_T_body at the same times, the odometry's estimate); without them, at the true
    poses relative to the first.
    """
    tree = new_octree(RESOLUTION)
    if odometry_poses is None:
        odometry_poses = invert(world_poses[0])[None] @ world_poses
    for pose, placed in zip(world_poses, odometry_poses):
        odom_T_world = placed @ invert(pose)  # the odometry's frame as the estimate puts it
        origin_w = pose[:2, 3]
        ends_w = lidar_scan(origin_w, segments, beams, max_range)
        ends = apply(odom_T_world, np.c_[ends_w, np.zeros(len(ends_w))])
        sensor = apply(odom_T_world, np.array([*origin_w, 0.0]))
        ends[:, 2], sensor[2] = SCAN_Z, SCAN_Z
        insert_scan(tree, ends, sensor, max_range)
    return project(tree, SCAN_Z, SCAN_Z, RESOLUTION, margin)
