"""
The log-odds map and its update from one radar pose (docs/method.md).

For each ray of the wedge: ``R`` of every traversed cell (with
``ray_peaks_only``, 0 off the ray's amplitude peaks), the exclusive
transmittance ``T_i = prod_{j<i} (1 - R_j)`` (with ``wide_occlusion``, ``R_j``
widened to the cell's neighbours across the ray), the inverse sensor model
``l = logit(clip(R, p_miss, p_hit)) * T`` where ``T >= cut``; with
``free_needs_return``, free evidence (``R <= 1/2``) only where a return the
radar sees from this pose stands behind it (:func:`backed_by_a_return`). A cell that
several rays cross gets the mean of their ``l``; the map adds
``update_weight`` times that and clamps to [l_min, l_max]. Cells whose SAR
count is too low are not updated. Cells within ``near_free`` of the radar
are set free. Untouched cells stay unknown (NaN).
"""

from __future__ import annotations

import numpy as np
from rpm_ros.config import OccupancyConfig
from rpm_ros.grid.tiles import TiledLayer
from rpm_ros.occupancy.raycast import traverse, wedge_angles
from rpm_ros.occupancy.rayleigh import inverse_sensor_model, rayleigh_cdf


def exclusive_transmittance(r: np.ndarray) -> np.ndarray:
    """``T_0 = 1, T_i = prod_{j<i} (1 - R_j)`` along the last axis."""
    keep = np.cumprod(1.0 - r, axis=-1)
    return np.concatenate([np.ones(r.shape[:-1] + (1,)), keep[..., :-1]], axis=-1)


def wedge_cells(radar_pose: np.ndarray, cfg: OccupancyConfig, resolution: float):
    """
    Return the rays of one update from world_T_radar (4x4).

    ``angles`` (rays,) [rad], ``ix``, ``iy``, ``valid`` (rays, M).
    """
    yaw = float(np.arctan2(radar_pose[1, 0], radar_pose[0, 0]))
    angles = wedge_angles(yaw, cfg.fov_deg, cfg.ray_step_deg)
    ix, iy, valid = traverse(radar_pose[:2, 3], angles, cfg.range_min, cfg.range_max, resolution)
    return angles, ix, iy, valid


def widened(
    r: np.ndarray,
    ix: np.ndarray,
    iy: np.ndarray,
    read: np.ndarray,
    angles: np.ndarray,
    cells_across: int = 1,
) -> np.ndarray:
    """
    Opacity along each ray: the largest ``R`` of the cell and its neighbours across the ray.

    ``r``, ``ix``, ``iy``, ``read`` (rays, M); ``angles`` (rays,) [rad]. The
    neighbours are the cells 1 to ``cells_across`` steps either side,
    perpendicular to the ray (rounded to the grid), with the ``R`` this update
    gave them; a neighbour this update did not read adds nothing. Along the
    ray nothing is widened, so the cell in front of a wall stays as
    transparent as it was.
    """
    window = CellWindow(ix[read], iy[read], margin=cells_across)
    known = window.first_of(ix[read], iy[read], r[read])  # R of each cell read, 0 elsewhere

    def r_at(jx: np.ndarray, jy: np.ndarray) -> np.ndarray:
        return window.read(known, jx, jy)

    out = r.copy()
    for step in range(1, cells_across + 1):
        px = np.rint(-step * np.sin(angles)).astype(np.int64)[:, None]
        py = np.rint(step * np.cos(angles)).astype(np.int64)[:, None]
        across = np.maximum(r_at(ix + px, iy + py), r_at(ix - px, iy - py))
        out = np.where(read, np.maximum(out, across), out)
    return out


def peaks_along_rays(a: np.ndarray) -> np.ndarray:
    """
    Return the cells (rays, M) whose amplitude ``a`` is not below a neighbour on their ray.

    Both neighbours; at a ray's ends, the one.

    Along a ray the SAR amplitude of a reflector rises to a peak at the
    reflector and falls off over its range response; the cells on the
    flanks are not reflectors. A wall on a cell boundary, read equally by
    the two cells, keeps both (a tie is a peak).
    """
    before = np.concatenate([np.zeros(a.shape[:-1] + (1,)), a[..., :-1]], axis=-1)
    after = np.concatenate([a[..., 1:], np.zeros(a.shape[:-1] + (1,))], axis=-1)
    return (a >= before) & (a >= after)


def reflector_probability(
    amplitudes: np.ndarray, read: np.ndarray, sigma_a: float, peaks_only: bool
) -> np.ndarray:
    """
    Return ``R`` (rays, M) of the cells ``read`` (their ``amplitudes`` [ADC counts]), 0 elsewhere.

    With ``peaks_only`` also 0 off the rays' amplitude peaks (:func:`peaks_along_rays`).
    """
    a = np.zeros(read.shape)
    a[read] = amplitudes
    r = rayleigh_cdf(a, sigma_a)
    return np.where(peaks_along_rays(a), r, 0.0) if peaks_only else r


def backed_by_a_return(r: np.ndarray, t: np.ndarray, read: np.ndarray, cut: float) -> np.ndarray:
    """
    Cells (rays, M) whose free evidence a return stands behind.

    ``r``, ``t``: the ``R`` and transmittance of what the radar sees from this
    pose. A ray that this absorbs (``t`` below ``cut``) keeps its cells in
    front of the absorption. A ray that nothing absorbs keeps its cells up to
    its last return, the last cell the sensor model calls occupied
    (``R > 0.5``), and none without one: such a ray may have crossed an
    obstacle the radar does not see (a smooth wall at grazing incidence
    returns almost nothing), so its far part says nothing about free space.
    """
    hidden = read & (t < cut)
    hits = read & (r > 0.5)
    m = r.shape[1]
    last_hit = np.where(hits.any(axis=1), m - 1 - np.argmax(hits[:, ::-1], axis=1), -1)
    limit = np.where(hidden.any(axis=1), np.argmax(hidden, axis=1) - 1, last_hit)
    return np.arange(m)[None, :] <= limit[:, None]


class CellWindow:
    """
    The cells' bounding box (and ``margin`` more cells about it) as one flat array.

    Cells (ix, iy) as offsets into it, in (ix, iy) order: lookups and sums over an update's
    cells without sorting them.
    """

    def __init__(self, ix: np.ndarray, iy: np.ndarray, margin: int = 0) -> None:
        empty = len(ix) == 0
        self.x0 = (0 if empty else int(ix.min())) - margin
        self.y0 = (0 if empty else int(iy.min())) - margin
        self.width = (1 if empty else int(ix.max()) - self.x0 + 1) + margin
        self.height = (1 if empty else int(iy.max()) - self.y0 + 1) + margin

    def index(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """Return each cell's offset in the window; -1 for a cell outside it."""
        x, y = np.asarray(ix, np.int64) - self.x0, np.asarray(iy, np.int64) - self.y0
        inside = (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
        return np.where(inside, x * self.height + y, -1)

    def first_of(self, ix: np.ndarray, iy: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Return the window holding each cell's first value in ``values``' order, 0 elsewhere."""
        out = np.zeros(self.width * self.height)
        out[self.index(ix, iy)[::-1]] = values[::-1]  # the first one written last
        return out

    def read(self, window: np.ndarray, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """Return ``window`` at the cells; 0 for a cell outside it."""
        k = self.index(ix, iy)
        return np.where(k >= 0, window[np.maximum(k, 0)], 0.0)

    def means(self, ix: np.ndarray, iy: np.ndarray, values: np.ndarray):
        """Return the distinct cells (ix, iy order) and the mean of each one's ``values``."""
        k = self.index(ix, iy)
        size = self.width * self.height
        count = np.bincount(k, minlength=size)
        total = np.bincount(k, weights=values, minlength=size)
        cells = np.flatnonzero(count)
        return (
            cells // self.height + self.x0,
            cells % self.height + self.y0,
            total[cells] / count[cells],
        )


class LogOddsMap:
    """Log-odds ``L`` on an unbounded tiled grid; NaN = never updated."""

    def __init__(self, config: OccupancyConfig, resolution: float, tile_cells: int) -> None:
        self.config, self.resolution = config, resolution
        self.layer = TiledLayer(tile_cells, np.float32, np.nan)

    def update(self, amplitude_of, count_ok_of, radar_pose: np.ndarray, seen_of=None) -> int:
        """
        One update from ``radar_pose`` (world_T_radar, 4x4).

        Returns the number of cells changed.

        ``amplitude_of(ix, iy)``: normalised SAR amplitude; ``count_ok_of(ix, iy)``:
        whether the SAR count is high enough for the amplitude to mean anything;
        ``seen_of(ix, iy)``: the amplitude of what this radar sees from this pose
        (its recent frames, :mod:`rpm_ros.sar.recent_frames`), whose returns back
        the rays' free evidence; None: the map's own amplitudes do.
        """
        cfg, res = self.config, self.resolution
        origin = radar_pose[:2, 3]
        angles, ix, iy, valid = wedge_cells(radar_pose, cfg, res)
        counted = np.zeros(ix.shape, bool)
        counted[valid] = count_ok_of(ix[valid], iy[valid])
        r = reflector_probability(
            amplitude_of(ix[counted], iy[counted]), counted, cfg.sigma_a, cfg.ray_peaks_only
        )
        t = self._transmittance(r, ix, iy, counted, angles)
        logit = inverse_sensor_model(r, cfg.p_miss, cfg.p_hit) * t
        use = counted & (t >= cfg.transmittance_cut)
        seen_r = None
        if seen_of is not None:  # read even when unused: a recorded run replays either way
            # no peak rule here: free evidence stops at a return's near flank
            seen_r = reflector_probability(
                seen_of(ix[counted], iy[counted]), counted, cfg.seen_sigma_a, False
            )
        if cfg.free_needs_return:  # free evidence (R <= 1/2) only where a return backs it
            seen_r, seen_t = (
                (r, t)
                if seen_r is None
                else (seen_r, self._transmittance(seen_r, ix, iy, counted, angles))
            )
            use &= (r > 0.5) | backed_by_a_return(seen_r, seen_t, counted, cfg.transmittance_cut)
        changed = self._add_mean(ix[use], iy[use], logit[use])
        return changed + self._set_near_free(origin)

    def _transmittance(
        self, r: np.ndarray, ix: np.ndarray, iy: np.ndarray, read: np.ndarray, angles: np.ndarray
    ) -> np.ndarray:
        """
        Exclusive transmittance along each ray of ``R`` (rays, M).

        Widened across the rays if configured.
        """
        cfg = self.config
        return exclusive_transmittance(
            widened(r, ix, iy, read, angles, cfg.occlusion_cells) if cfg.wide_occlusion else r
        )

    def _add_mean(self, ix: np.ndarray, iy: np.ndarray, logit: np.ndarray) -> int:
        if ix.size == 0:
            return 0
        cx, cy, mean = CellWindow(ix, iy).means(ix, iy, logit)
        old = np.nan_to_num(self.layer.get(cx, cy), nan=0.0)
        new = np.clip(old + self.config.update_weight * mean, self.config.l_min, self.config.l_max)
        self.layer.set(cx, cy, new)
        return len(cx)

    def _set_near_free(self, origin: np.ndarray) -> int:
        radius, res = self.config.near_free, self.resolution
        if radius <= 0:
            return 0
        ix = np.arange(
            int(np.floor((origin[0] - radius) / res)),
            int(np.floor((origin[0] + radius) / res)) + 1,
        )
        iy = np.arange(
            int(np.floor((origin[1] - radius) / res)),
            int(np.floor((origin[1] + radius) / res)) + 1,
        )
        gx, gy = np.meshgrid(ix, iy)
        near = np.hypot((gx + 0.5) * res - origin[0], (gy + 0.5) * res - origin[1]) <= radius
        self.layer.set(gx[near], gy[near], self.config.l_min)
        return int(near.sum())
