"""
``cfar-paper``: the paper's CFAR baseline, as its reference release runs it, into OctoMap.

Per frame: the reference's point cloud (:mod:`rpm_ros.baselines.cfar_paper`: CASO-CFAR on
linear power, TI's peak search, the static points of a robust ego-velocity fit, no odometry),
moved into the odometry frame with the pose at the frame's start (its stamp), kept within the
height band -0.5..0.5 m of the odometry frame, and ray-cast into OctoMap from the body's origin
(the reference casts from the IMU frame) with a 10 m maximum range. The grid is octomap_server's
projected map: a column is occupied (1) where any voxel is, free (0) where voxels are known and
none is occupied, unknown elsewhere. No SAR, so no focus delay.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.baselines.cfar_paper import CfarPaperConfig, frame_point_cloud
from rpm_ros.methods.base import RawFrame
from rpm_ros.methods.cfar import PointCloudMethod
from rpm_ros.occupancy.export import map_frame
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.occupancy.octomap_grid import project
from rpm_ros.poses.se3 import apply
from rpm_ros.radar.antenna import AntennaLayout


class PaperCfarMethod(PointCloudMethod):
    """The reference's CFAR point clouds of any number of radars, fused in one OctoMap."""

    name = 'cfar-paper'

    def __init__(self, config, radars, stages=None, cfar: CfarPaperConfig | None = None) -> None:
        super().__init__(config, radars, stages)
        self.cfar = cfar or CfarPaperConfig()

    def commit(self, prepared: RawFrame) -> None:
        """Detect, keep the static points and insert one frame."""
        radar, frame, radar_poses = prepared.radar, prepared.frame, prepared.poses
        setup = self.radars[radar]
        rx = AntennaLayout(chips=setup.chips).recorded_rx()
        start = radar_poses[0, 0]  # the frame's stamp: its first chirp
        cloud = frame_point_cloud(setup.calibrated(frame), setup.profile, rx, self.cfar)
        world = apply(start, cloud.xyz)
        band = (world[:, 2] >= self.cfar.z_min) & (world[:, 2] <= self.cfar.z_max)
        origin = (start @ np.linalg.inv(setup.body_T_radar))[:3, 3]
        self.insert(
            radar, world[band], origin, self.cfar.max_range, cloud.snr[band], cloud.doppler[band]
        )

    def grid(self) -> GridMap:
        """Return octomap_server's projected map: occupied, free or unknown, over every height."""
        grid = project(
            self.tree, -np.inf, np.inf, self.config.sar.resolution,
            frame=map_frame(self.config.export),
        )
        prob = grid.probability
        ternary = np.where(np.isfinite(prob), np.where(prob > 0.5, 1.0, 0.0), np.nan)
        return GridMap(ternary, grid.origin, grid.resolution, grid.frame_id)
