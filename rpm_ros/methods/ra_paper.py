"""
``ra-paper``: the paper's own range-azimuth (RA) baseline, as its reference release maps it.

Per frame, the polar image of ``ra`` and the reference's log-odds
(:func:`rpm_ros.baselines.ra_paper.paper_log_odds`) added to every map cell of its wedge.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.baselines.ra_paper import paper_log_odds, WEDGE_DEG
from rpm_ros.baselines.range_azimuth import ANGLE_BINS, local_polar, range_azimuth
from rpm_ros.grid.tiles import TiledLayer
from rpm_ros.methods.base import MappingMethod, RawFrame
from rpm_ros.occupancy.export import to_grid
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.poses.chirp_poses import mid_frame_pose
from rpm_ros.radar.antenna import AntennaLayout
from scipy.ndimage import map_coordinates


class PaperRangeAzimuthMethod(MappingMethod):
    """The paper's RA baseline: each frame updates the map at once."""

    name = 'ra-paper'
    sigma_from = 'ra'  # the same images: ra's recorded updates estimate sigma_a

    def __init__(self, config, radars, stages=None) -> None:
        super().__init__(config, radars, stages)
        self.layer = TiledLayer(config.sar.tile_cells, np.float32, np.nan)

    def commit(self, prepared: RawFrame) -> None:
        """Image the frame and add its log-odds to every cell of the wedge."""
        radar, frame, radar_poses = prepared.radar, prepared.frame, prepared.poses
        setup = self.radars[radar]
        occ = self.config.occupancy
        image = range_azimuth(
            setup.calibrated(frame), setup.profile, AntennaLayout(chips=setup.chips).recorded_rx()
        )
        order = np.argsort(image.sin_theta)  # ascending sine: bins uniform from -1
        logit = paper_log_odds(image.amplitude[:, order], occ.sigma_a, occ.p_miss, occ.p_hit)
        pose = mid_frame_pose(radar_poses)
        ix, iy, r, sin_t, front = self._cells(pose, occ.range_max)
        wedge = front & (np.abs(sin_t) <= np.sin(np.radians(WEDGE_DEG))) & (r < occ.range_max)
        rows = r / image.range_bin
        cols = (sin_t + 1.0) * ANGLE_BINS / 2.0
        value = map_coordinates(logit, [rows, cols], order=1, mode='constant', cval=0.0)
        value = np.where(wedge, value, 0.0)
        value = np.where(r <= occ.range_min, occ.l_min, value)
        touched = wedge | (r <= occ.range_min)
        ix, iy, value = ix[touched], iy[touched], value[touched]
        old = self.layer.get(ix, iy).astype(np.float64)
        new = np.clip(np.nan_to_num(old) + value, occ.l_min, occ.l_max)
        self.layer.set(ix, iy, new)
        self.stats.frames[radar] += 1
        self.stats.occupancy_updates += 1

    def _cells(self, pose: np.ndarray, reach: float):
        """Return the cells around ``pose`` within ``reach`` [m], their local range and sine."""
        res = self.config.sar.resolution
        x0, y0 = pose[0, 3], pose[1, 3]
        n = int(np.ceil(reach / res)) + 1
        cx, cy = int(np.floor(x0 / res)), int(np.floor(y0 / res))
        ix, iy = np.meshgrid(np.arange(cx - n, cx + n + 1), np.arange(cy - n, cy + n + 1))
        ix, iy = ix.ravel(), iy.ravel()
        return ix, iy, *local_polar(np.linalg.inv(pose), ix, iy, res, pose[2, 3])

    def grid(self) -> GridMap:
        """Return the probability grid of the map."""
        return to_grid(self.layer, self.config.sar.resolution, self.config.export)
