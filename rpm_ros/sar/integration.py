"""
SAR integration (docs/method.md, steps 1-2): raw frames of any number of radars summed into ``M``.

Per frame: calibrate, select the antennas, range FFT, antenna positions at every chirp, then
back-project into the cells of the frame's SAR gates (:class:`~rpm_ros.sar.sar_map.SarMap`).
:meth:`SarIntegration.project` does the work without touching the map, so frames can be projected
side by side; :meth:`SarIntegration.add` puts them into ``M`` and ``Mn`` one after another.
"""

from __future__ import annotations

from dataclasses import dataclass
import threading

import numpy as np
from rpm_ros.config import MapperConfig
from rpm_ros.errors import ConfigError, FrameError
from rpm_ros.poses.chirp_poses import mid_frame_pose
from rpm_ros.poses.se3 import apply
from rpm_ros.radar.antenna import (
    AntennaLayout,
    aperture_taper,
    rx_positions,
    tx_positions,
    virtual_azimuth_index,
)
from rpm_ros.radar.capture import complex_from_iq, is_iq
from rpm_ros.radar.chip_frame import ChipFrame
from rpm_ros.radar.range_fft import range_spectrum
from rpm_ros.radar.setup import RadarSetup
from rpm_ros.sar.sar_map import FrameCells, SarMap
from rpm_ros.stage_times import StageTimes
import torch


@dataclass
class ProjectedFrame:
    """
    One frame back-projected: its contribution to ``M`` and what its occupancy update needs.

    ``pose``: the radar's mid-frame pose (4x4, world_T_radar); ``min_count``: the count a cell
    needs before the update reads it [chirp-channels]; ``contributions``: the chirp-channels the
    frame added to each cell it touched; ``cells``: its own contribution, for the radar's recent
    image (None where only the totals are known); ``stamp``: the frame's stamp [s] (NaN where
    none is known), for the map's latency.
    """

    radar: str
    pose: np.ndarray
    min_count: float
    contributions: float = 0.0
    cells: FrameCells | None = None
    stamp: float = float('nan')


class SarIntegration:
    """The incremental SAR map ``M``, ``Mn`` of any number of radars, fed frame by frame."""

    def __init__(
        self, config: MapperConfig, radars: list[RadarSetup], stages: StageTimes | None = None
    ) -> None:
        self.config = config
        self.radars = {r.name: r for r in radars}
        self.stages = stages or StageTimes()  # where each frame's time goes
        self.sar = SarMap(config.sar, self.stages)
        self.frames: dict[str, int] = {r.name: 0 for r in radars}  # frames added, per radar
        self.last_cells: FrameCells | None = None  # the last frame's contribution
        self._selection = {r.name: self._select(r) for r in radars}
        self._taper = {
            name: self._aperture_taper(slots, raw)
            for name, (slots, _, raw) in self._selection.items()
        }
        # each radar's range-spectrum buffer in each thread that projects, reused frame to frame
        self._spectra: dict[tuple[str, int], np.ndarray] = {}

    def _select(self, setup: RadarSetup) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return the TX slots, RX and raw RX ids of the configured device subset.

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
        """Return the channels' weights (slots, rx) over the azimuth, mean 1; None without one."""
        if self.config.sar.aperture_window == 'none':
            return None
        return aperture_taper(virtual_azimuth_index()[np.ix_(slots, rx_raw)]).astype(np.float32)

    def check_frame(self, radar: str, frame: np.ndarray) -> None:
        """Raise :class:`FrameError` unless ``frame`` has the shape the radar's profile gives."""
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

    def project(
        self, radar: str, frame: np.ndarray, radar_poses: np.ndarray, threads: int | None = None
    ) -> ProjectedFrame:
        """
        Back-project one frame; ``M`` and ``Mn`` are left as they are (:meth:`add` adds it).

        ``radar_poses``: world_T_radar (loops, slots, 4, 4) at each chirp. Frames may be projected
        in several threads at once (each keeps its own buffers); ``threads``: the C kernels'
        threads for this frame, range FFT included (None: torch's).
        """
        self.check_frame(radar, frame)
        threads = threads or torch.get_num_threads()
        setup = self.radars[radar]
        slots, rx_idx, rx_raw = self._selection[radar]
        with self.stages.stage('calibration'):
            subset = not (
                np.array_equal(slots, np.arange(frame.shape[1]))
                and np.array_equal(rx_idx, np.arange(frame.shape[2]))
            )
            if isinstance(frame, ChipFrame) and (subset or setup.calibration is not None):
                frame = frame.iq()  # otherwise the range FFT reads it where the chips put it
            if is_iq(frame) and setup.calibration is not None:
                frame = complex_from_iq(frame)  # otherwise the range FFT reads the int16 itself
            frame = setup.calibrated(frame)
            if subset:
                frame = frame[:, slots][:, :, rx_idx]  # a subset (the device ablation)
        with self.stages.stage('antenna_positions'):
            poses = radar_poses[:, slots]
            rot, shift = poses[..., :3, :3], poses[..., :3, 3]
            tx = apply(poses, tx_positions()[slots])  # (L, S, 3)
            # (L, S, R, 3): one (3, 3) x (3, R) product per chirp
            rx = np.matmul(rot, rx_positions()[rx_raw].T).swapaxes(-1, -2) + shift[:, :, None]
            tx = np.broadcast_to(tx[:, :, None, :], rx.shape)
        mid = mid_frame_pose(radar_poses)
        upsample = self.config.sar.upsample
        with self.stages.stage('range_fft'):
            buffer = (radar, threading.get_ident())
            last = self._spectra.get(buffer)  # reused (up to 50 MB): its bins, where they reach
            bins = self.sar.bins_needed(setup.profile, tx, rx, mid, upsample)
            if last is not None and bins <= last.shape[-1]:
                bins = last.shape[-1]
            spectrum = self._spectra[buffer] = range_spectrum(
                frame,
                upsample=upsample,
                out=last,
                workers=threads,
                row_gain=self._taper[radar],
                bins=bins,
            )
        n = spectrum.shape[0] * spectrum.shape[1] * spectrum.shape[2]
        cells = self.sar.project(
            spectrum.reshape(n, -1),
            tx.reshape(n, 3),
            rx.reshape(n, 3),
            mid,
            setup.profile,
            layout=spectrum.shape[1:3],
            threads=threads,
            upsample=upsample,
        )
        return ProjectedFrame(
            radar, mid, self.config.occupancy.min_count_frames * n, float(n), cells
        )

    def add(self, frame: ProjectedFrame) -> None:
        """Add a :meth:`project`-ed frame's contribution to ``M`` and ``Mn``, and count it."""
        self.sar.add(frame.cells)
        self.last_cells = frame.cells
        self.frames[frame.radar] = self.frames.get(frame.radar, 0) + 1

    def frame_contributions(self, radar: str) -> float:
        """Return ``n_f``, the chirp-channels one frame of ``radar`` adds to a cell."""
        slots, rx_idx, _ = self._selection[radar]
        return float(self.radars[radar].profile.num_loops * len(slots) * len(rx_idx))

    def amplitude_window(
        self, ix0: int, iy0: int, width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the SAR amplitude [ADC counts] and ``Mn`` over a window of cells (rows = y).

        0 where nothing was counted: the pictures. ``noise`` reads the window with the largest
        ``n_f`` of the configured radars, so a picture of a map that radars of different chirp
        configurations fed keeps one scale whichever frame came last.
        """
        frame_count = max((self.frame_contributions(name) for name in self.radars), default=1.0)
        return self.sar.amplitude_window(
            ix0, iy0, width, height, frame_count, self.config.occupancy.amplitude_normalisation
        )

    def clear(self) -> None:
        """Forget every frame."""
        self.sar.clear()
        self.frames = dict.fromkeys(self.frames, 0)
