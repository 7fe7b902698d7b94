"""
Record the SAR amplitudes each occupancy update reads, and replay the updates with other settings.

The SAR map does not depend on the occupancy settings, and an update reads
the amplitudes of the same cells (those its rays traverse, whatever the
transmittance cut later keeps) whatever ``sigma_a`` is. So one run that
records what every update read lets a sweep over ``sigma_a``, the clamps,
the cut, the update weight or the near range be replayed in seconds, with
exactly the map a full run with those settings would give. Settings that
change which cells are read or what they read (field of view, ray step,
range gate, count threshold, delay, amplitude normalisation) need full runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rpm_ros.config import OccupancyConfig
from rpm_ros.errors import ConfigError
from rpm_ros.occupancy.log_odds import LogOddsMap


REPLAYABLE = (
    'sigma_a',
    'p_hit',
    'p_miss',
    'l_max',
    'l_min',
    'transmittance_cut',
    'wide_occlusion',
    'ray_peaks_only',
    'free_needs_return',
    'occlusion_cells',
    'seen_sigma_a',
    'update_weight',
    'near_free',
)
READ_SETTINGS = (
    'fov_deg',
    'ray_step_deg',
    'range_min',
    'range_max',
    'min_count_frames',
    'delay_frames',
    'amplitude_normalisation',
)


@dataclass
class RecordedUpdate:
    """
    What one occupancy update read.

    The pose, which traversed cells had enough count, their amplitudes.
    """

    pose: np.ndarray
    counted: np.ndarray | None = None
    amplitudes: np.ndarray | None = None
    # amplitudes of the radar's recent image (None: the update had none)
    seen: np.ndarray | None = None


@dataclass
class UpdateRecorder:
    """Wraps an update's amplitude and count lookups and keeps what they returned."""

    updates: list[RecordedUpdate] = field(default_factory=list)

    def wrap(self, pose: np.ndarray, amplitude_of, count_ok_of, seen_of=None):
        """
        Return ``amplitude_of``, ``count_ok_of``, ``seen_of`` wrapped to record what they return.

        Each call of :meth:`LogOddsMap.update` gets a new :class:`RecordedUpdate`.
        """
        rec = RecordedUpdate(np.array(pose))
        self.updates.append(rec)

        def seen(ix, iy):
            rec.seen = np.asarray(seen_of(ix, iy), dtype=np.float64)
            return rec.seen

        def amplitudes(ix, iy):
            rec.amplitudes = np.asarray(amplitude_of(ix, iy), dtype=np.float64)
            return rec.amplitudes

        def counted(ix, iy):
            rec.counted = np.asarray(count_ok_of(ix, iy), dtype=bool)
            return rec.counted

        return amplitudes, counted, (seen if seen_of is not None else None)


def replay(
    recorder: UpdateRecorder,
    recorded_with: OccupancyConfig,
    config: OccupancyConfig,
    resolution: float,
    tile_cells: int,
) -> LogOddsMap:
    """Return the log-odds map the recorded run would have made with occupancy ``config``."""
    changed = [k for k in READ_SETTINGS if getattr(config, k) != getattr(recorded_with, k)]
    if changed:
        raise ConfigError(
            f'occupancy settings {changed} change which cells an update reads; '
            f'only {", ".join(REPLAYABLE)} can be replayed: map the run again instead'
        )
    logodds = LogOddsMap(config, resolution, tile_cells)
    for rec in recorder.updates:

        def counted(ix, iy, rec=rec):
            if rec.counted is None or rec.counted.shape != np.shape(ix):
                raise ConfigError(
                    'replayed update reads other cells than the recorded one: settings differ'
                )
            return rec.counted

        seen = (lambda ix, iy, rec=rec: rec.seen) if rec.seen is not None else None
        logodds.update(lambda ix, iy, rec=rec: rec.amplitudes, counted, rec.pose, seen)
    return logodds
