"""
The focus-delayed occupancy update (docs/method.md, steps 3-5), for any number of radars.

A frame's cells are not in focus until the frames after it have added their views, so each
radar's update waits ``occupancy.delay_frames`` frames: frame t is updated, from its own mid-frame
pose, once frame t + delay is in ``M``. The update reads the SAR amplitudes (the SAR map itself,
or the occupancy node's copy of ``|M|`` and ``Mn``), asks the radar's recent image which returns
back a ray's free space, and adds the Rayleigh / transmittance log-odds
(:class:`~rpm_ros.occupancy.log_odds.LogOddsMap`).
"""

from __future__ import annotations

from collections import deque
import copy
from dataclasses import replace

import numpy as np
from rpm_ros.config import MapperConfig, OccupancyConfig
from rpm_ros.occupancy.export import to_grid
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.occupancy.log_odds import LogOddsMap
from rpm_ros.sar.amplitude import AmplitudeSource
from rpm_ros.sar.integration import ProjectedFrame
from rpm_ros.sar.recent_frames import RecentFrames
from rpm_ros.sar.sar_map import FrameCells
from rpm_ros.stage_times import StageTimes


class FocusDelayedOccupancy:
    """Log-odds occupancy from SAR amplitudes, each frame's update ``delay_frames`` frames late."""

    def __init__(
        self,
        config: MapperConfig,
        amplitudes: AmplitudeSource,
        stages: StageTimes | None = None,
    ) -> None:
        self.config = config
        self.amplitudes = amplitudes  # what the updates read: the SAR map, or a copy of it
        self.stages = stages or StageTimes()
        self.logodds = LogOddsMap(config.occupancy, config.sar.resolution, config.sar.tile_cells)
        self.waiting: dict[str, deque[ProjectedFrame]] = {}  # per radar, the frames out of focus
        self.recent: dict[str, RecentFrames] = {}  # each radar's frames waiting for their update
        self.recorder = None  # an occupancy.replay.UpdateRecorder keeps what every update reads
        self.updates = 0  # occupancy updates made
        # the stamps [s] of the frames updated since a map last took them (the map's latency)
        self.updated_stamps: deque[float] = deque(maxlen=4096)
        self.odometry_frame: str | None = None  # the frame the poses are in

    def queue(self, frame: ProjectedFrame) -> None:
        """Queue ``frame``'s update, and run the update of its radar's frame ``delay`` back."""
        waiting = self.waiting.setdefault(frame.radar, deque())
        if frame.cells is not None:
            self._recent(frame.radar).add(frame.cells)
        waiting.append(frame)
        while len(waiting) > self.config.occupancy.delay_frames:
            self._update(waiting.popleft())

    def flush(self) -> None:
        """Run every queued update (the end of a run): no frame is lost."""
        for waiting in self.waiting.values():
            while waiting:
                self._update(waiting.popleft())

    def _recent(self, radar: str) -> RecentFrames:
        if radar not in self.recent:
            self.recent[radar] = RecentFrames(self.config.sar.tile_cells)
        return self.recent[radar]

    def _update(self, frame: ProjectedFrame) -> None:
        """Update the map from ``frame``'s pose; its radar's recent image says what it sees."""
        src, how = self.amplitudes, self.config.occupancy.amplitude_normalisation

        def amplitude_of(ix, iy):
            return src.normalised_amplitude(ix, iy, frame.min_count, frame.contributions, how)

        def count_ok_of(ix, iy):
            return src.count.get(ix, iy) > frame.min_count

        seen_of = (
            self._recent(frame.radar).normalised_amplitude if frame.cells is not None else None
        )
        if self.recorder is not None:
            amplitude_of, count_ok_of, seen_of = self.recorder.wrap(
                frame.pose, amplitude_of, count_ok_of, seen_of
            )
        with self.stages.stage('occupancy'):
            self.logodds.update(amplitude_of, count_ok_of, frame.pose, seen_of)
            if frame.cells is not None:
                self._recent(frame.radar).remove(frame.cells)
        self.updates += 1
        if np.isfinite(frame.stamp):
            self.updated_stamps.append(frame.stamp)

    def set_occupancy(self, occupancy: OccupancyConfig) -> None:
        """
        Map the updates from now on with other occupancy settings that read the same cells.

        Those are ``sigma_a`` and the like; the updates already made stay as they are.
        """
        self.config = replace(self.config, occupancy=occupancy)
        self.logodds.config = occupancy

    def grid(self) -> GridMap:
        """Return the occupancy map over the export window."""
        return to_grid(
            self.logodds.layer, self.config.sar.resolution, self.config.export, self.odometry_frame
        )

    def grid_flushed(self) -> GridMap:
        """
        Return the map as :meth:`flush` would leave it, without flushing.

        The queued updates run on a copy of the log-odds map, so a map saved mid-run holds every
        frame so far and the live map still gets each queued frame's update once its later frames
        are in (no frame updated unfocused).
        """
        kept = self.logodds.layer, self.recent, self.recorder, self.updates
        self.logodds.layer, self.recent, self.recorder = (
            copy.deepcopy(self.logodds.layer),
            copy.deepcopy(self.recent),
            None,
        )
        try:
            for waiting in self.waiting.values():
                for frame in list(waiting):
                    self._update(frame)
            return self.grid()
        finally:
            self.logodds.layer, self.recent, self.recorder, self.updates = kept

    def clear(self) -> None:
        """Forget the map, the recent images and the frames waiting (the SAR amplitudes stay)."""
        self.logodds.layer.clear()
        self.recent.clear()
        for waiting in self.waiting.values():
            waiting.clear()
        self.updates = 0

    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict]:
        """
        Return the state as a state file's arrays and the header entries that go with them.

        The log-odds layer, each radar's recent image and the frames waiting (with their own
        contributions); the header gets the waiting frames' scalars (``queues``), the update count
        and the odometry frame.
        """
        arrays = self.logodds.layer.to_arrays('logodds')
        for radar, recent in self.recent.items():
            arrays.update(recent.to_arrays(f'recent/{radar}'))
        queues = {}
        for radar, waiting in self.waiting.items():
            queues[radar] = []
            for k, frame in enumerate(waiting):
                key = f'queue/{radar}/{k}'
                arrays[f'{key}/pose'] = frame.pose
                entry = {
                    'min_count': frame.min_count,
                    'contributions': frame.contributions,
                    'cells': frame.cells is not None,
                }
                if frame.cells is not None:
                    arrays[f'{key}/ix'], arrays[f'{key}/iy'] = frame.cells.ix, frame.cells.iy
                    arrays[f'{key}/values'] = frame.cells.values
                    entry['n'] = frame.cells.n
                queues[radar].append(entry)
        header = {
            'queues': queues,
            'occupancy_updates': self.updates,
            'odometry_frame': self.odometry_frame,
        }
        return arrays, header

    def load_arrays(self, arrays, header: dict, layers: list[str]) -> None:
        """Restore the state from a state file's arrays and header (:meth:`to_arrays`)."""
        if 'logodds' in layers:
            self.logodds.layer.load_arrays(arrays, 'logodds')
        self.recent = {}
        for name in layers:
            if name.startswith('recent/') and name.endswith('/sum'):
                radar = name.split('/')[1]
                self._recent(radar).load_arrays(arrays, f'recent/{radar}')
        for radar, entries in header['queues'].items():
            waiting = self.waiting.setdefault(radar, deque())
            for k, e in enumerate(entries):
                key = f'queue/{radar}/{k}'
                cells = (
                    FrameCells(
                        arrays[f'{key}/ix'], arrays[f'{key}/iy'], arrays[f'{key}/values'], e['n']
                    )
                    if e['cells']
                    else None
                )
                waiting.append(
                    ProjectedFrame(
                        radar, arrays[f'{key}/pose'], e['min_count'], e['contributions'], cells
                    )
                )
        self.updates = header['occupancy_updates']
        self.odometry_frame = header['odometry_frame']
