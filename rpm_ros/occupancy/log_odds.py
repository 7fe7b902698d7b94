"""The log-odds map and its update from one radar pose (method.md section 4).

For each ray of the wedge: ``R`` of every traversed cell, the exclusive
transmittance ``T_i = prod_{j<i} (1 - R_j)``, the inverse sensor model
``l = logit(clip(R, p_miss, p_hit)) * T`` where ``T >= cut``. A cell that
several rays cross gets the mean of their ``l``; the map adds
``update_weight`` times that and clamps to [l_min, l_max]. Cells whose SAR
count is too low are not updated. Cells within ``near_free`` of the radar
are set free. Untouched cells stay unknown (NaN).
"""
from __future__ import annotations

import numpy as np

from rpm_ros.config import OccupancyConfig
from rpm_ros.occupancy.raycast import traverse, wedge_angles
from rpm_ros.occupancy.rayleigh import inverse_sensor_model, rayleigh_cdf
from rpm_ros.sar.tiles import TiledLayer


def exclusive_transmittance(r: np.ndarray) -> np.ndarray:
    """``T_0 = 1, T_i = prod_{j<i} (1 - R_j)`` along the last axis."""
    keep = np.cumprod(1.0 - r, axis=-1)
    return np.concatenate([np.ones(r.shape[:-1] + (1,)), keep[..., :-1]], axis=-1)


class LogOddsMap:
    """Log-odds ``L`` on an unbounded tiled grid; NaN = never updated."""

    def __init__(self, config: OccupancyConfig, resolution: float, tile_cells: int) -> None:
        self.config, self.resolution = config, resolution
        self.layer = TiledLayer(tile_cells, np.float32, np.nan)

    def update(self, amplitude_of, count_ok_of, radar_pose: np.ndarray) -> int:
        """One update from ``radar_pose`` (world_T_radar, 4x4); returns the number of cells changed.

        ``amplitude_of(ix, iy)``: normalised SAR amplitude; ``count_ok_of(ix, iy)``:
        whether the SAR count is high enough for the amplitude to mean anything.
        """
        cfg, res = self.config, self.resolution
        origin = radar_pose[:2, 3]
        yaw = float(np.arctan2(radar_pose[1, 0], radar_pose[0, 0]))
        ix, iy, valid = traverse(origin, wedge_angles(yaw, cfg.fov_deg, cfg.ray_step_deg),
                                 cfg.range_min, cfg.range_max, res)
        counted = np.zeros(ix.shape, bool)
        counted[valid] = count_ok_of(ix[valid], iy[valid])
        r = np.zeros(ix.shape)
        r[counted] = rayleigh_cdf(amplitude_of(ix[counted], iy[counted]), cfg.sigma_a)
        t = exclusive_transmittance(r)
        l = inverse_sensor_model(r, cfg.p_miss, cfg.p_hit) * t
        use = counted & (t >= cfg.transmittance_cut)
        changed = self._add_mean(ix[use], iy[use], l[use])
        return changed + self._set_near_free(origin)

    def _add_mean(self, ix: np.ndarray, iy: np.ndarray, l: np.ndarray) -> int:
        if ix.size == 0:
            return 0
        key = np.stack([ix, iy], axis=1)
        cells, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        mean = np.bincount(inverse, weights=l) / np.bincount(inverse)
        old = np.nan_to_num(self.layer.get(cells[:, 0], cells[:, 1]), nan=0.0)
        new = np.clip(old + self.config.update_weight * mean, self.config.l_min, self.config.l_max)
        self.layer.set(cells[:, 0], cells[:, 1], new)
        return len(cells)

    def _set_near_free(self, origin: np.ndarray) -> int:
        radius, res = self.config.near_free, self.resolution
        if radius <= 0:
            return 0
        ix = np.arange(int(np.floor((origin[0] - radius) / res)), int(np.floor((origin[0] + radius) / res)) + 1)
        iy = np.arange(int(np.floor((origin[1] - radius) / res)), int(np.floor((origin[1] + radius) / res)) + 1)
        gx, gy = np.meshgrid(ix, iy)
        near = np.hypot((gx + 0.5) * res - origin[0], (gy + 0.5) * res - origin[1]) <= radius
        self.layer.set(gx[near], gy[near], self.config.l_min)
        return int(near.sum())
