"""
``ra-paper``: the paper's own range-azimuth (RA) baseline, as its reference release maps it.

Per frame, the polar image of ``ra`` from the reference's channels, in the reference's amplitude
units, and the reference's log-odds (:mod:`rpm_ros.baselines.ra_paper`) added to every map cell
of its wedge. As the reference: the frame's pose is that of loop 0, TX slot 4; a radar's frames
are skipped until it has moved 0.1 m from its first, and its last frame is dropped; the
occupancy settings are the reference's (:data:`~rpm_ros.baselines.ra_paper.REFERENCE_OCCUPANCY`)
and ``sigma_a`` defaults to its ``sigma = 2`` (24 ADC counts at 256 samples).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from rpm_ros.baselines.ra_paper import (
    KEPT_ANGLE_MAX,
    KEPT_ANGLE_MIN,
    kept_rows,
    lookup_coordinates,
    paper_log_odds,
    POSE_CHIRP,
    reference_azimuth_channels,
    REFERENCE_OCCUPANCY,
    reference_scale,
    reference_sigma,
    START_DISTANCE,
    WEDGE_SIN,
)
from rpm_ros.baselines.range_azimuth import local_polar, range_azimuth
from rpm_ros.config import MapperConfig
from rpm_ros.grid.tiles import TiledLayer
from rpm_ros.methods.base import MappingMethod, RawFrame
from rpm_ros.occupancy.export import to_grid
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.radar.antenna import AntennaLayout
from scipy.ndimage import map_coordinates


class PaperRangeAzimuthMethod(MappingMethod):
    """The paper's RA baseline: each frame updates the map at once."""

    name = 'ra-paper'

    def __init__(self, config, radars, stages=None) -> None:
        super().__init__(config, radars, stages)
        self.layer = TiledLayer(config.sar.tile_cells, np.float32, np.nan)
        self._channels = reference_azimuth_channels()
        self._start: dict[str, np.ndarray] = {}  # each radar's first position [m]
        self._moved: set[str] = set()  # radars that have moved START_DISTANCE from it
        self._held: dict[str, RawFrame] = {}  # each radar's newest frame, until the next one
        self.skipped = dict.fromkeys(self.radars, 0)  # frames before the radar moved
        self.dropped_last = 0  # radars' last frames, not mapped

    @classmethod
    def configured(cls, config: MapperConfig) -> MapperConfig:
        """Return ``config`` with the reference's occupancy settings (range gate, clamps)."""
        return replace(config, occupancy=replace(config.occupancy, **REFERENCE_OCCUPANCY))

    @classmethod
    def own_sigma(cls, setups) -> float:
        """Return the reference's ``sigma = 2`` in ADC counts, for the first radar's samples."""
        return reference_sigma(setups[0].profile.num_samples)

    def commit(self, prepared: RawFrame) -> None:
        """Map the radar's frame before this one (the reference drops each radar's last)."""
        radar = prepared.radar
        start = self._start.setdefault(radar, prepared.poses[0, 0, :3, 3].copy())
        if radar not in self._moved:
            if np.linalg.norm(prepared.poses[0, 0, :3, 3] - start) <= START_DISTANCE:
                self.skipped[radar] += 1
                return
            self._moved.add(radar)
        held = self._held.get(radar)
        self._held[radar] = prepared
        if held is not None:
            self._map(held)

    def flush(self) -> None:
        """Drop each radar's last frame, as the reference does."""
        self.dropped_last += len(self._held)
        self._held.clear()

    def run_stats(self) -> dict:
        """Return the frames the reference's selection leaves out (the held last ones counted)."""
        return {
            'skipped_before_moving': dict(self.skipped),
            'dropped_last': self.dropped_last + len(self._held),
        }

    def _map(self, prepared: RawFrame) -> None:
        """Image one frame and add its log-odds to every cell of the wedge."""
        radar, frame = prepared.radar, prepared.frame
        setup = self.radars[radar]
        occ = self.config.occupancy
        image = range_azimuth(
            setup.calibrated(frame),
            setup.profile,
            AntennaLayout(chips=setup.chips).recorded_rx(),
            self._channels,
        )
        scale = reference_scale(setup.profile.num_samples)
        first, end = kept_rows(image.range_bin, occ.range_min, occ.range_max)
        order = np.argsort(image.sin_theta)  # ascending sine: fftshifted order
        kept = image.amplitude[first:end][:, order[KEPT_ANGLE_MIN:KEPT_ANGLE_MAX]] * scale
        logit = paper_log_odds(kept, occ.p_miss, occ.p_hit, occ.sigma_a * scale)
        pose = prepared.poses[POSE_CHIRP]
        ix, iy, r, sin_t, front = self._cells(pose, occ.range_max)
        wedge = front & (np.abs(sin_t) < WEDGE_SIN) & (r < occ.range_max)
        rows, cols = lookup_coordinates(r, sin_t, image.range_bin, first)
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
