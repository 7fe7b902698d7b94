"""
``cfar``: the CFAR baseline: each frame's point cloud goes into OctoMap.

Per frame: calibrate, build the static-world point cloud
(:mod:`rpm_ros.baselines.point_cloud`), move it into the odometry frame with
the mid-frame radar pose, and insert it into OctoMap (ray casting from the
radar, max range 10 m). The grid is the OctoMap projected over the height
band around the radars. No SAR, so no focus delay.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.baselines.cfar import CfarConfig
from rpm_ros.baselines.point_cloud import frame_point_cloud
from rpm_ros.methods.base import MappingMethod, RawFrame
from rpm_ros.occupancy.export import map_frame
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.occupancy.octomap_grid import insert_scan, new_octree, project
from rpm_ros.poses.chirp_poses import mid_frame_pose
from rpm_ros.poses.se3 import apply
from rpm_ros.radar.antenna import AntennaLayout


POINT_FIELDS = ('x', 'y', 'z', 'snr', 'doppler', 'stamp_index')


class PointCloudMethod(MappingMethod):
    """Point clouds of any number of radars, fused in one OctoMap; kept for ``points.npz``."""

    uses_sigma = False

    def __init__(self, config, radars, stages=None) -> None:
        super().__init__(config, radars, stages)
        self.tree = new_octree(config.sar.resolution)
        self._points: list[np.ndarray] = []

    def insert(self, radar: str, world, origin, max_range: float, snr, doppler) -> None:
        """Ray-cast one frame's points ``world`` (n, 3) [m] from ``origin`` (3,) and keep them."""
        insert_scan(self.tree, world, origin, max_range)
        index = np.full(len(world), self.stats.frames[radar], dtype=float)
        self._points.append(np.column_stack([world, snr, doppler, index]))
        self.stats.frames[radar] += 1
        self.stats.occupancy_updates += 1

    def points(self) -> np.ndarray:
        """Return every point inserted so far, (n, 6): :data:`POINT_FIELDS` [m, dB, m/s, -]."""
        return np.concatenate(self._points) if self._points else np.zeros((0, len(POINT_FIELDS)))

    def run_stats(self) -> dict:
        """Return how many points went into the OctoMap."""
        return {'points': sum(len(p) for p in self._points)}

    def outputs(self) -> dict:
        """Return ``points.npz``: every inserted point, in the odometry frame, by field."""
        points = self.points()
        return {'points.npz': {f: points[:, i] for i, f in enumerate(POINT_FIELDS)}}


class CfarMethod(PointCloudMethod):
    """rpm_ros's CFAR point clouds (dB thresholds, the odometry's ego-motion) in one OctoMap."""

    name = 'cfar'

    def __init__(self, config, radars, stages=None, cfar: CfarConfig | None = None) -> None:
        super().__init__(config, radars, stages)
        self.cfar = cfar or CfarConfig()
        self._heights: list[float] = []

    def commit(self, prepared: RawFrame) -> None:
        """Detect, filter and insert one frame."""
        radar, frame, radar_poses = prepared.radar, prepared.frame, prepared.poses
        setup = self.radars[radar]
        rx = AntennaLayout(chips=setup.chips).recorded_rx()
        mid = mid_frame_pose(radar_poses)
        cloud = frame_point_cloud(
            setup.calibrated(frame),
            setup.profile,
            rx,
            radar_velocity(radar_poses, setup.profile),
            self.cfar,
        )
        self._heights.append(float(mid[2, 3]))
        world = apply(mid, cloud.xyz)
        self.insert(radar, world, mid[:3, 3], self.cfar.max_range, cloud.snr, cloud.doppler)

    def grid(self) -> GridMap:
        """Return the OctoMap projected over the height band of the radars."""
        lo = min(self._heights, default=0.0) + self.cfar.z_min
        hi = max(self._heights, default=0.0) + self.cfar.z_max
        return project(
            self.tree, lo, hi, self.config.sar.resolution, frame=map_frame(self.config.export)
        )


def radar_velocity(radar_poses: np.ndarray, profile) -> np.ndarray:
    """
    Return the radar's mean velocity [m/s] over the frame, in its own mid-frame axes.

    From the per-chirp poses: the first chirp's displacement from the first loop to the last,
    over the time between them; zero under two loops.
    """
    loops = radar_poses.shape[0]
    if loops < 2:
        return np.zeros(3)
    elapsed = (loops - 1) * profile.n_tx_slots * profile.chirp_interval
    v_world = (radar_poses[-1, 0, :3, 3] - radar_poses[0, 0, :3, 3]) / elapsed
    return mid_frame_pose(radar_poses)[:3, :3].T @ v_world
