"""
``ra``: range-azimuth imaging per frame, then the same Rayleigh / transmittance / log-odds update.

Each frame's polar image (:func:`rpm_ros.baselines.range_azimuth.range_azimuth`) updates the map at
once from the radar's mid-frame pose: no SAR, so no focus delay. The occupancy update looks each
traversed cell up in the image (nearest range bin, nearest angle bin), with rpm_ros's rules.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.baselines.range_azimuth import local_polar, range_azimuth
from rpm_ros.methods.base import MappingMethod, RawFrame
from rpm_ros.occupancy.export import to_grid
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.occupancy.log_odds import LogOddsMap
from rpm_ros.poses.chirp_poses import mid_frame_pose
from rpm_ros.radar.antenna import AntennaLayout


class RangeAzimuthMethod(MappingMethod):
    """The RA baseline: each frame's polar image updates the log-odds at once."""

    name = 'ra'
    records_updates = True

    def __init__(self, config, radars, stages=None) -> None:
        super().__init__(config, radars, stages)
        self.logodds = LogOddsMap(config.occupancy, config.sar.resolution, config.sar.tile_cells)

    def commit(self, prepared: RawFrame) -> None:
        """Image the frame and update occupancy from the radar's mid-frame pose."""
        radar, frame, radar_poses = prepared.radar, prepared.frame, prepared.poses
        setup = self.radars[radar]
        image = range_azimuth(
            setup.calibrated(frame), setup.profile, AntennaLayout(chips=setup.chips).recorded_rx()
        )
        pose = mid_frame_pose(radar_poses)
        res = self.config.sar.resolution
        inv = np.linalg.inv(pose)

        def polar(ix, iy):
            return local_polar(inv, ix, iy, res, pose[2, 3])

        def amplitude_of(ix, iy):
            r, s, front = polar(ix, iy)
            return np.where(front, image.lookup(r, s), 0.0)

        def count_ok_of(ix, iy):
            r, _, front = polar(ix, iy)
            return front & (r < image.amplitude.shape[0] * image.range_bin)

        if self.recorder is not None:
            amplitude_of, count_ok_of, _ = self.recorder.wrap(pose, amplitude_of, count_ok_of)
        self.logodds.update(amplitude_of, count_ok_of, pose)
        self.stats.frames[radar] += 1
        self.stats.occupancy_updates += 1

    def grid(self) -> GridMap:
        """Return the occupancy map over the export window."""
        return to_grid(self.logodds.layer, self.config.sar.resolution, self.config.export)
