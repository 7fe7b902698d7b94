"""
Frames in, map out: the one path the offline mapper and the ROS nodes share.

``Mapper.integrate`` reads like the method: calibrate, select antennas,
range FFT, back-project into the SAR map, queue the pose for the focus
delay, update occupancy for the frame ``delay`` frames back. ``flush`` runs
the queued updates at the end of a run.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import threading

import numpy as np
from rpm_ros.config import MapperConfig
from rpm_ros.errors import ConfigError, FrameError
from rpm_ros.occupancy.export import to_grid
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.occupancy.log_odds import LogOddsMap
from rpm_ros.poses.chirp_poses import mid_frame_pose
from rpm_ros.poses.se3 import apply
from rpm_ros.radar.antenna import (
    AntennaLayout,
    aperture_taper,
    rx_positions,
    tx_positions,
    virtual_azimuth_index,
)
from rpm_ros.radar.calibration import Calibration
from rpm_ros.radar.capture import complex_from_iq, is_iq
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.range_fft import range_spectrum
from rpm_ros.sar.recent_frames import RecentFrames
from rpm_ros.sar.sar_map import FrameCells, SarMap
from rpm_ros.stage_times import StageTimes
import torch


@dataclass(frozen=True)
class RadarSetup:
    """One radar: its chirp profile, extrinsic (body_T_radar), recorded chips and calibration."""

    name: str
    profile: ChirpProfile
    body_T_radar: np.ndarray
    chips: tuple[int, ...] = (0, 1, 2, 3)
    calibration: Calibration | None = None

    @property
    def n_rx(self) -> int:
        return 4 * len(self.chips)

    def calibrated(self, frame: np.ndarray) -> np.ndarray:
        """
        ``frame`` (loops, slots, rx, samples) with the board's calibration applied.

        Unchanged without one.
        """
        if self.calibration is None:
            return frame
        return self.calibration.apply(
            frame, self.profile, rx=AntennaLayout(chips=self.chips).recorded_rx()
        )


@dataclass
class Pending:
    """
    A frame's occupancy update waiting for the focus delay.

    Its radar, mid-frame pose and count threshold.
    """

    radar: str
    pose: np.ndarray
    min_count: float
    contributions: float = 0.0  # chirp-channels the frame added to each cell it touched
    cells: FrameCells | None = None  # the frame's own contribution, for the radar's recent image


@dataclass
class MapperStats:
    frames: dict = field(default_factory=dict)
    occupancy_updates: int = 0


class Mapper:
    """Incremental SAR + occupancy map for any number of radars."""

    def __init__(
        self, config: MapperConfig, radars: list[RadarSetup], stages: StageTimes | None = None
    ) -> None:
        self.config = config
        self.radars = {r.name: r for r in radars}
        self.stages = stages or StageTimes()  # where each frame's time goes
        self.sar = SarMap(config.sar, self.stages)
        self.logodds = LogOddsMap(config.occupancy, config.sar.resolution, config.sar.tile_cells)
        self.queues: dict[str, deque[Pending]] = {r.name: deque() for r in radars}
        self.stats = MapperStats({r.name: 0 for r in radars})
        self._amplitudes = self.sar
        self.last_cells = None
        self._selection = {r.name: self._select(r) for r in radars}
        self._taper = {
            name: self._aperture_taper(slots, raw)
            for name, (slots, _, raw) in self._selection.items()
        }
        self.recorder = None  # an occupancy.replay.UpdateRecorder keeps what every update reads
        # the frame the poses are in (the map's, unless export.frame_id)
        self.odometry_frame: str | None = None
        self.recent: dict[
            str, RecentFrames
        ] = {}  # each radar's frames waiting for their update (the focus delay)
        # each radar's range-spectrum buffer in each thread that projects, reused frame to frame
        self._spectra: dict[tuple[str, int], np.ndarray] = {}

    def _select(self, setup: RadarSetup) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return the TX slots, RX and raw RX ids the device subset uses.

        RX as indices into the frame's RX axis.
        """
        sar = self.config.sar
        chips = tuple(c for c in range(sar.devices) if c in setup.chips) or setup.chips[:1]
        try:
            layout = AntennaLayout(chips=chips, tx_slots=sar.tx_slot_subset(), rx=sar.rx_subset())
        except ConfigError as exc:
            raise ConfigError(
                f'{setup.name}: sar.tx_slots / sar.rx do not fit its chips {list(chips)}: {exc}'
            ) from exc
        slots = layout.selected_tx_slots()
        slots = slots[slots < setup.profile.n_tx_slots]
        recorded = AntennaLayout(chips=setup.chips).recorded_rx()
        raw = layout.selected_rx()
        return slots, np.searchsorted(recorded, raw), raw

    def _aperture_taper(self, slots: np.ndarray, rx_raw: np.ndarray) -> np.ndarray | None:
        """
        Per-channel weights (slots, rx) over the virtual array's azimuth, mean 1.

        None without a window.
        """
        if self.config.sar.aperture_window == 'none':
            return None
        return aperture_taper(virtual_azimuth_index()[np.ix_(slots, rx_raw)]).astype(np.float32)

    def check_frame(self, radar: str, frame: np.ndarray) -> None:
        """
        Raise :class:`FrameError` unless ``frame`` has the shape the radar's configuration.

        Gives.
        """
        if radar not in self.radars:
            raise FrameError(
                f'frame from unknown radar {radar!r}; configured: {sorted(self.radars)}'
            )
        p, setup = self.radars[radar].profile, self.radars[radar]
        expected = (p.num_loops, p.n_tx_slots, setup.n_rx, p.num_samples)
        if frame.shape != ((*expected, 2) if is_iq(frame) else expected):
            raise FrameError(
                f'{radar}: frame shape {frame.shape}, the chirp configuration gives {expected} '
                '(loops, tx slots, rx, samples; or int16 with I/Q last)'
            )

    def integrate(self, radar: str, frame: np.ndarray, radar_poses: np.ndarray) -> None:
        """Add one frame; ``radar_poses``: world_T_radar (loops, slots, 4, 4) at each chirp."""
        self.queue_update(self.back_project(radar, frame, radar_poses), self.sar)

    def back_project(self, radar: str, frame: np.ndarray, radar_poses: np.ndarray) -> Pending:
        """
        Return the SAR half of :meth:`integrate`: the frame added to the SAR map.

        Returns the pending occupancy update of this frame.
        """
        item = self.project(radar, frame, radar_poses)
        self.add(item)
        return item

    def commit(self, item: Pending) -> None:
        """
        Add a :meth:`project`-ed frame to the SAR map and queue its occupancy update.

        Frames committed in their order map exactly as :meth:`integrate` maps them; the next
        frame's :meth:`project` may run meanwhile (it reads nothing that this changes).
        """
        self.add(item)
        self.queue_update(item, self.sar)

    def add(self, item: Pending) -> None:
        """
        Add a :meth:`project`-ed frame's contribution to the SAR map, and count the frame.

        The occupancy is left as it is (:meth:`commit` queues its update too).
        """
        self.sar.add(item.cells)
        self.last_cells = item.cells
        self.stats.frames[item.radar] += 1

    def project(
        self, radar: str, frame: np.ndarray, radar_poses: np.ndarray, threads: int | None = None
    ) -> Pending:
        """
        Back-project one frame; the maps are left as they are (:meth:`commit` adds it).

        Returns the pending occupancy update of this frame, its SAR contribution in ``cells``.
        Frames may be projected in several threads at once (each keeps its own buffers);
        ``threads``: the C kernels' threads for this frame, range FFT included (None: torch's).
        """
        self.check_frame(radar, frame)
        threads = threads or torch.get_num_threads()
        setup = self.radars[radar]
        slots, rx_idx, rx_raw = self._selection[radar]
        with self.stages.stage('calibration'):
            if is_iq(frame) and setup.calibration is not None:
                frame = complex_from_iq(frame)  # otherwise the range FFT reads the int16 itself
            frame = setup.calibrated(frame)
            if not (
                np.array_equal(slots, np.arange(frame.shape[1]))
                and np.array_equal(rx_idx, np.arange(frame.shape[2]))
            ):
                frame = frame[:, slots][:, :, rx_idx]  # a subset (the device ablation)
        with self.stages.stage('range_fft'):
            buffer = (radar, threading.get_ident())
            spectrum = self._spectra[buffer] = range_spectrum(
                frame,
                upsample=self.config.sar.upsample,
                out=self._spectra.get(buffer),  # reused: 50 MB
                workers=threads,
                row_gain=self._taper[radar],
            )
        with self.stages.stage('antenna_positions'):
            poses = radar_poses[:, slots]
            rot, shift = poses[..., :3, :3], poses[..., :3, 3]
            tx = apply(poses, tx_positions()[slots])  # (L, S, 3)
            # (L, S, R, 3): one (3, 3) x (3, R) product per chirp
            rx = np.matmul(rot, rx_positions()[rx_raw].T).swapaxes(-1, -2) + shift[:, :, None]
            tx = np.broadcast_to(tx[:, :, None, :], rx.shape)
        n = spectrum.shape[0] * spectrum.shape[1] * spectrum.shape[2]
        mid = mid_frame_pose(radar_poses)
        cells = self.sar.project(
            spectrum.reshape(n, -1),
            tx.reshape(n, 3),
            rx.reshape(n, 3),
            mid,
            setup.profile,
            layout=spectrum.shape[1:3],
            threads=threads,
        )
        return Pending(radar, mid, self.config.occupancy.min_count_frames * n, float(n), cells)

    def queue_update(self, item: Pending, amplitudes) -> None:
        """
        Return the occupancy half.

        Queue ``item``, run the update of the frame ``delay`` frames back.

        ``amplitudes`` offers ``normalised_amplitude(ix, iy, min_count, frame_count,
        normalisation)`` and ``count.get(ix, iy)``: the SAR map itself, or a node's copy of it.
        """
        self._amplitudes = amplitudes
        queue = self.queues.setdefault(item.radar, deque())
        if item.cells is not None:
            self._recent(item.radar).add(item.cells)
        queue.append(item)
        while len(queue) > self.config.occupancy.delay_frames:
            self._update_occupancy(queue.popleft())

    def _recent(self, radar: str) -> RecentFrames:
        if radar not in self.recent:
            self.recent[radar] = RecentFrames(self.config.sar.tile_cells)
        return self.recent[radar]

    def _update_occupancy(self, item: Pending) -> None:
        """
        Return the update of ``item``'s frame: the map's amplitudes.

        Its radar's recent image says what it sees.
        """
        src, how = self._amplitudes, self.config.occupancy.amplitude_normalisation

        def amplitude_of(ix, iy):
            return src.normalised_amplitude(ix, iy, item.min_count, item.contributions, how)

        def count_ok_of(ix, iy):
            return src.count.get(ix, iy) > item.min_count

        seen_of = self._recent(item.radar).normalised_amplitude if item.cells is not None else None
        if self.recorder is not None:
            amplitude_of, count_ok_of, seen_of = self.recorder.wrap(
                item.pose, amplitude_of, count_ok_of, seen_of
            )
        with self.stages.stage('occupancy'):
            self.logodds.update(amplitude_of, count_ok_of, item.pose, seen_of)
            if item.cells is not None:
                self._recent(item.radar).remove(item.cells)
        self.stats.occupancy_updates += 1

    def flush(self) -> None:
        """Run every queued occupancy update (end of a run): no frame is lost."""
        for queue in self.queues.values():
            while queue:
                self._update_occupancy(queue.popleft())

    def set_occupancy(self, occupancy) -> None:
        """
        Map the updates from now on.

        With other occupancy settings of those that do not change which cells an update reads
        (``sigma_a`` and the like); the updates already made stay as they are.
        """
        from dataclasses import replace

        self.config = replace(self.config, occupancy=occupancy)
        self.logodds.config = occupancy

    def grid_flushed(self) -> GridMap:
        """
        Return the map as :meth:`flush` would leave it, without flushing.

        The queued updates run on a copy of the log-odds map, so a map saved mid-run holds every
        frame so far and the live map still gets each queued frame's update once its two later
        frames are in (no frame updated unfocused).
        """
        import copy

        kept = self.logodds.layer, self.recent, self.recorder, self.stats.occupancy_updates
        self.logodds.layer, self.recent, self.recorder = (
            copy.deepcopy(self.logodds.layer),
            copy.deepcopy(self.recent),
            None,
        )
        try:
            for queue in self.queues.values():
                for item in list(queue):
                    self._update_occupancy(item)
            return self.grid()
        finally:
            self.logodds.layer, self.recent, self.recorder, self.stats.occupancy_updates = kept

    def frame_contributions(self, radar: str) -> float:
        """
        Return ``n_f``, the chirp-channels one frame of ``radar`` adds to a cell.

        Loops x selected TX slots x RX.
        """
        slots, rx_idx, _ = self._selection[radar]
        return float(self.radars[radar].profile.num_loops * len(slots) * len(rx_idx))

    def amplitude_window(
        self, ix0: int, iy0: int, width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the SAR amplitude and ``Mn`` over a window of cells (rows = y).

        0 where nothing was counted: the pictures.

        ``noise`` reads the window with the largest ``n_f`` of the configured radars, so a picture
        of a map that radars of different chirp configurations fed keeps one scale whichever frame
        came last.
        """
        frame_count = max((self.frame_contributions(name) for name in self.radars), default=1.0)
        return self.sar.amplitude_window(
            ix0, iy0, width, height, frame_count, self.config.occupancy.amplitude_normalisation
        )

    def grid(self) -> GridMap:
        """Return the occupancy map over the export window."""
        return to_grid(
            self.logodds.layer, self.config.sar.resolution, self.config.export, self.odometry_frame
        )

    def reset(self) -> None:
        """Forget everything mapped so far."""
        self.sar.sum.clear()
        self.sar.count.clear()
        self.logodds.layer.clear()
        self.recent.clear()
        for q in self.queues.values():
            q.clear()
