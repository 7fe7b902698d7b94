"""
The paper's own range-azimuth (RA) baseline, as its reference release maps it.

Per frame, on the polar image of :func:`rpm_ros.baselines.range_azimuth.range_azimuth` (range bin
x angle bin, the same imaging as ``ra``):

- ``p = 1 - exp(-A^2 / (2 sigma^2))`` (the Rayleigh CDF), and 1/2 (no evidence) in every angle
  column whose strongest amplitude is below 0.5 in the reference's units;
- a density ``max(log10 A, 0)``, opacity ``alpha = 1 - exp(-density)`` and the exclusive
  transmittance ``T`` along range, with no cut;
- ``l = logit(clip(p, p_miss, p_hit)) * T``; every map cell within ``range_max`` and the
  +-:data:`WEDGE_DEG` wedge adds ``l`` at its own range and azimuth (bilinear), update weight 1;
  cells within ``range_min`` of the radar add ``l_min``; the map clamps to [l_min, l_max].

None of ``ra``'s rules (ray peaks, wide occlusion, free space backed by a return, the
transmittance cut, the mean over rays). The reference fixes ``sigma`` = 2 in its own amplitude
units, which do not carry over: ``sigma`` is the run's (``occupancy.sigma_a``, estimated as for
``ra``), and amplitudes enter the density and the empty-column test in the reference's units,
``A_ref = 2 A / sigma``, so that both keep the relation to ``sigma`` the reference gives them.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.baselines.range_azimuth import ANGLE_BINS, local_polar, range_azimuth
from rpm_ros.poses.chirp_poses import mid_frame_pose
from scipy.ndimage import map_coordinates

# the reference's occupancy wedge (angle_3db 80 in its range-azimuth processing) [deg]
WEDGE_DEG = 63.0
REFERENCE_SIGMA = 2.0  # the reference's amp_sigma, in its amplitude units
EMPTY_COLUMN = 0.5  # an angle column below this (reference units) carries no evidence


def paper_log_odds(amplitude: np.ndarray, sigma: float, p_miss: float, p_hit: float) -> np.ndarray:
    """
    Return the reference's log-odds of a polar image (range bins, angle bins) [ADC counts].

    Range along axis 0; ``sigma`` [ADC counts].
    """
    a_ref = REFERENCE_SIGMA * amplitude / sigma
    prob = 1.0 - np.exp(-(amplitude**2) / (2.0 * sigma**2))
    empty = a_ref.max(axis=0) < EMPTY_COLUMN
    prob = np.where(empty[None, :], 0.5, prob)
    with np.errstate(divide='ignore'):
        density = np.clip(np.log10(a_ref), 0.0, np.inf)
    alpha = 1.0 - np.exp(-density)
    keep = np.cumprod(1.0 - alpha + 1e-7, axis=0)
    transmittance = np.concatenate([np.ones((1, amplitude.shape[1])), keep[:-1]], axis=0)
    prob = np.clip(prob, p_miss, p_hit)
    return np.log(prob / (1.0 - prob + 1e-7)) * transmittance


class PaperRangeAzimuthMapper:
    """The paper's RA baseline with the Mapper's interface: each frame updates the map at once."""

    def __init__(self, config, radars) -> None:
        from rpm_ros.pipeline import MapperStats
        from rpm_ros.sar.tiles import TiledLayer

        self.config = config
        self.radars = {r.name: r for r in radars}
        self.layer = TiledLayer(config.sar.tile_cells, np.float32, np.nan)
        self.stats = MapperStats(dict.fromkeys(self.radars, 0))

    def integrate(self, radar: str, frame: np.ndarray, radar_poses: np.ndarray) -> None:
        """Image the frame and add its log-odds to every cell of the wedge."""
        from rpm_ros.radar.antenna import AntennaLayout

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

    def flush(self) -> None:
        """Nothing is queued: RA has no focus delay."""

    def grid(self):
        """Return the probability grid of the map."""
        from rpm_ros.occupancy.export import to_grid

        return to_grid(self.layer, self.config.sar.resolution, self.config.export)
