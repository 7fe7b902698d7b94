"""
The incremental SAR map: a complex sum ``M`` and a contribution count ``Mn`` per cell.

Each frame's chirp-channels are back-projected onto the cells inside the
SAR gates of the radar's mid-frame pose; the frame's sum is formed on its
own (float32, frame-local coordinates about the radar's position, so a
run 1 km from the origin focuses like one at the origin) and then added to
the float64 map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros import native
from rpm_ros.config import SarConfig
from rpm_ros.grid.tiles import TiledLayer, TileGroups
from rpm_ros.radar.antenna import antenna_pattern
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
from rpm_ros.sar import exact, grouped
from rpm_ros.sar.amplitude import AmplitudeSource, normalised_amplitude
from rpm_ros.sar.cells import cell_centres, cells_in_fov
from rpm_ros.sar.kernels import backproject
from rpm_ros.stage_times import StageTimes
import torch


CELL_BLOCK = 2048  # cells per kernel call (fixed shapes: compiled once)
CHANNEL_BLOCK = 768  # chirp-channels per kernel call


@dataclass(frozen=True)
class FrameCells:
    """
    The cells one frame updated: global indices, and the frame's own contribution to each.

    ``values``: what the frame added to ``M`` (complex128, per cell); ``n``:
    what it added to ``Mn`` (chirp-channels, the same for every cell).
    """

    ix: np.ndarray
    iy: np.ndarray
    values: np.ndarray | None = None
    n: float = 0.0
    groups: TileGroups | None = None  # the cells sorted into the maps' tiles, once per frame


class SarMap(AmplitudeSource):
    """``M`` (complex128) and ``Mn`` (float64) on an unbounded tiled grid."""

    STATE = {'sar_sum': 'sum', 'sar_count': 'count'}

    def __init__(self, config: SarConfig, stages: StageTimes | None = None) -> None:
        self.config = config
        self.stages = stages or StageTimes()
        self.sum = TiledLayer(config.tile_cells, np.complex128, 0)
        self.count = TiledLayer(config.tile_cells, np.float64, 0.0)
        self.device = torch.device(config.device)
        if self.device.type == 'cuda' and not torch.cuda.is_available():
            from rpm_ros.errors import ConfigError

            raise ConfigError(
                "sar.device is 'cuda' but torch sees no CUDA device; use sar.device: cpu"
            )
        self.kernel = self._choose_kernel()

    def _choose_kernel(self) -> str:
        """
        Return the kernel for backend and device: ``native``, ``grouped``, ``compiled``, ``eager``.

        ``native`` and ``grouped`` are the C kernels, ``compiled`` is torch.compile. Raises
        ConfigError where ``grouped`` cannot run (on CUDA, or without the C kernels).
        """
        cfg = self.config
        if cfg.backend == 'eager':
            return 'eager'
        if cfg.backend == 'grouped':
            from rpm_ros.errors import ConfigError

            if self.device.type != 'cpu':
                raise ConfigError(
                    "sar.backend 'grouped' runs on the CPU; on CUDA use sar.backend: exact"
                )
            if not native.available():
                raise ConfigError(
                    f"sar.backend 'grouped' needs the C kernel, which could not be built: "
                    f'{native.build_error()}'
                )
            return 'grouped'
        if cfg.backend in ('exact', 'auto') and self.device.type == 'cpu':  # auto offline: exact
            if native.available():
                return 'native'
            if compile_unavailable(self.device) is None and cfg.compile:
                _warn(
                    f'sar.backend exact: the C kernel is unavailable ({native.build_error()}); '
                    'using '
                    'torch.compile, about 3x slower'
                )
                return 'compiled'
        if not cfg.compile:
            return 'eager'
        why = compile_unavailable(self.device)
        if why is not None:
            _warn(
                f'sar.backend {cfg.backend}: {why}; back-projecting with eager torch, much slower'
            )
            return 'eager'
        return 'compiled'

    def warm_up(self) -> float:
        """
        Run the chosen kernel once on a tiny frame; return the seconds it took.

        That builds the C kernel or compiles torch.compile's graph. A node
        calls it before it accepts frames: a first torch.compile call takes tens of seconds on a
        CPU.
        """
        import time

        start = time.monotonic()
        profile = ChirpProfile(
            num_loops=self.config.group_loops if self.kernel == 'grouped' else 1
        )
        n = profile.num_loops * profile.n_tx_slots
        spectrum = np.zeros((n, profile.num_samples * self.config.upsample), np.complex64)
        tx = np.zeros((n, 3), np.float32)
        cells = np.array([[1.0, 0.0, 0.0], [2.0, 0.5, 0.0]], np.float32)
        self._backproject(spectrum, tx, tx.copy(), cells, profile)
        return time.monotonic() - start

    def integrate(self, *frame, **options) -> FrameCells:
        """Back-project one frame and add it to the map: :meth:`project`, then :meth:`add`."""
        cells = self.project(*frame, **options)
        self.add(cells)
        return cells

    def add(self, cells: FrameCells) -> None:
        """Add a frame's back-projection to ``M`` and ``Mn``."""
        if cells.ix.size:
            with self.stages.stage('sar_map_add'):
                self.sum.add(cells.ix, cells.iy, cells.values, cells.groups)
                self.count.add(cells.ix, cells.iy, cells.n, cells.groups)

    def project(
        self,
        spectrum: np.ndarray,
        tx: np.ndarray,
        rx: np.ndarray,
        radar_pose: np.ndarray,
        profile: ChirpProfile,
        layout: tuple[int, int] | None = None,
        threads: int | None = None,
        upsample: int | None = None,
    ) -> FrameCells:
        """
        Back-project one frame onto the cells in view, leaving the map as it is.

        The chirp-channels are loop-major (loops, then slots, then RX).

        ``spectrum``: (C, K) complex64 centred range spectra of the selected
        chirp-channels; ``tx``/``rx``: (C, 3) world antenna positions [m] at
        each chirp's time; ``radar_pose``: world_T_radar (4, 4) at mid-frame; ``layout``: (TX
        slots, RX) per loop, which lets the exact kernel share each antenna's distances
        (:func:`rpm_ros.sar.exact.channel_layout`); ``threads``: the C kernels' threads for
        this frame (None: torch's); ``upsample``: the range FFT's zero-padding factor, where
        ``spectrum`` keeps only its first bins (:meth:`bins_needed`); None: K / samples.
        """
        cfg = self.config
        origin = radar_pose[:3, 3].astype(np.float64)
        yaw = float(np.arctan2(radar_pose[1, 0], radar_pose[0, 0]))
        with self.stages.stage('cells_in_view'):
            ix, iy = cells_in_fov(
                origin[:2], yaw, cfg.range_min, cfg.range_max, cfg.fov_deg, cfg.resolution
            )
            if ix.size == 0:
                return FrameCells(ix, iy, np.zeros(0, np.complex128), 0.0)
            local = cell_centres(ix, iy, cfg.resolution) - origin[:2]
            cells = np.c_[local, np.full(len(local), -origin[2])].astype(np.float32)
            groups = self.sum.groups(ix, iy)  # for each map the frame goes into
        values = self._backproject(
            spectrum,
            (tx - origin).astype(np.float32),
            (rx - origin).astype(np.float32),
            cells,
            profile,
            layout,
            threads,
            upsample,
        )
        if cfg.antenna_pattern:
            r = np.linalg.norm(local, axis=1)
            cos_az = (local @ np.array([np.cos(yaw), np.sin(yaw)])) / np.maximum(r, 1e-12)
            values = values * antenna_pattern(cos_az) ** 2
        return FrameCells(ix, iy, values.astype(np.complex128), float(spectrum.shape[0]), groups)

    def bins_needed(self, profile: ChirpProfile, tx, rx, radar_pose, upsample: int) -> int:
        """
        Return how many leading range bins a frame's back-projection can read.

        The farthest cell in view (``range_max`` [m] and the radar's height over the map's
        plane) plus the antennas' reach from the frame origin (:func:`~rpm_ros.sar.exact.reach`),
        in bins of the range FFT padded ``upsample`` times, with the interpolation's next bin and
        a bin to spare, rounded up to a multiple of 4 (the range FFT's blocks); at most all
        ``num_samples * upsample``. ``tx``, ``rx``: (..., 3) world antenna positions [m];
        ``radar_pose``: world_T_radar (4, 4) at mid-frame.
        """
        origin = radar_pose[:3, 3]
        far = np.hypot(self.config.range_max + self.config.resolution, origin[2])
        far += exact.reach(np.asarray(tx) - origin, np.asarray(rx) - origin)
        bins = int(np.ceil(far / profile.range_bin_spacing(upsample))) + 3
        return min(-(-bins // 4) * 4, profile.num_samples * upsample)

    def _backproject(
        self, spectrum, tx, rx, cells, profile: ChirpProfile, layout=None, threads=None,
        upsample=None,
    ) -> np.ndarray:
        threads = threads or torch.get_num_threads()
        upsample = upsample or spectrum.shape[1] // profile.num_samples
        if spectrum.shape[1] > profile.num_samples * upsample:
            raise ValueError(
                f'back-projection: {spectrum.shape[1]} range bins, more than the '
                f'{profile.num_samples} samples padded {upsample} times'
            )
        inv_bin = float(1.0 / profile.range_bin_spacing(upsample))
        turns = float(2.0 * profile.centre_sample_freq / SPEED_OF_LIGHT)
        if self.kernel == 'native':
            with self.stages.stage('kernel'):
                return exact.backproject(
                    spectrum, tx, rx, cells, inv_bin, turns,
                    threads=threads, layout=layout,
                )
        if self.kernel == 'grouped':
            return grouped.backproject_grouped(
                spectrum,
                tx,
                rx,
                cells,
                inv_bin,
                turns,
                profile.num_loops,
                self.config.group_loops,
                self.config.doppler_oversample,
                threads=threads,
                stages=self.stages,
                layout=layout,
            )
        if self.kernel == 'compiled':
            try:
                with self.stages.stage('kernel'):
                    return self._backproject_torch(
                        spectrum, tx, rx, cells, inv_bin, turns, compile=True
                    )
            except Exception as exc:  # a compiler or Triton failing at the first real call
                _compile_failures.append(
                    f'torch.compile failed here before ({type(exc).__name__})'
                )
                _warn(
                    f'torch.compile failed ({type(exc).__name__}: {str(exc)[:300]}); '
                    'back-projecting with '
                    'eager torch from now on'
                )
                self.kernel = 'eager'
        with self.stages.stage('kernel'):
            return self._backproject_torch(
                spectrum, tx, rx, cells, inv_bin, turns, compile=False
            )

    def _backproject_torch(
        self, spectrum, tx, rx, cells, inv_bin: float, turns: float, compile: bool  # noqa: A002
    ) -> np.ndarray:
        dev = self.device
        n_q = len(cells)
        spec = torch.from_numpy(np.ascontiguousarray(spectrum))
        sr_all = _pad_rows(spec.real.contiguous(), CHANNEL_BLOCK).to(dev)
        si_all = _pad_rows(spec.imag.contiguous(), CHANNEL_BLOCK).to(dev)
        tx_all = _pad_rows(torch.from_numpy(tx), CHANNEL_BLOCK).to(dev)
        rx_all = _pad_rows(torch.from_numpy(rx), CHANNEL_BLOCK).to(dev)
        q_all = _pad_rows(torch.from_numpy(cells), CELL_BLOCK).to(dev)
        re = torch.zeros(q_all.shape[0], dtype=torch.float64, device=dev)
        im = torch.zeros_like(re)
        for q0 in range(0, q_all.shape[0], CELL_BLOCK):
            q = q_all[q0: q0 + CELL_BLOCK]
            for c0 in range(0, sr_all.shape[0], CHANNEL_BLOCK):
                sl = slice(c0, c0 + CHANNEL_BLOCK)
                a, b = backproject(
                    sr_all[sl],
                    si_all[sl],
                    tx_all[sl],
                    rx_all[sl],
                    q,
                    inv_bin,
                    turns,
                    compile=compile,
                )
                re[q0: q0 + CELL_BLOCK] += a.double()
                im[q0: q0 + CELL_BLOCK] += b.double()
        return (re[:n_q] + 1j * im[:n_q]).cpu().numpy()

    def magnitude_of(self, ix: np.ndarray, iy: np.ndarray, groups=None) -> np.ndarray:
        """Return ``|M|`` of the cells; ``groups``: their tiles (:meth:`TiledLayer.groups`)."""
        return np.abs(self.sum.get(ix, iy, groups))

    def clear(self) -> None:
        """Forget every frame: ``M`` and ``Mn`` empty."""
        self.sum.clear()
        self.count.clear()

    def amplitude_window(
        self, ix0: int, iy0: int, width: int, height: int, frame_count: float, normalisation: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """
        Return ``A`` [ADC counts] and ``Mn`` over a window of cells (rows = y), for the pictures.

        0 where nothing was counted.
        """
        n = self.count.dense(ix0, iy0, width, height)
        return normalised_amplitude(
            np.abs(self.sum.dense(ix0, iy0, width, height)), n, 0.0, frame_count, normalisation
        ), n


_compile_failures: list[
    str
] = []  # once torch.compile has failed in this process, later maps start eager


def compile_unavailable(device: torch.device) -> str | None:
    """
    Why torch.compile cannot run on ``device``, or None.

    On the CPU it needs a C compiler, on CUDA Triton.
    """
    import importlib.util
    import os
    import shutil

    if _compile_failures:
        return _compile_failures[0]
    if device.type == 'cuda':
        return (
            None
            if importlib.util.find_spec('triton') is not None
            else 'torch.compile on CUDA needs Triton'
        )
    compiler = (
        os.environ.get('CXX')
        or os.environ.get('CC')
        or shutil.which('c++')
        or shutil.which('g++')
        or shutil.which('cc')
        or shutil.which('gcc')
    )
    if compiler is None or not shutil.which(compiler):
        return (
            'torch.compile on the CPU needs a C/C++ compiler, and none was found '
            '(set CC, or install gcc)'
        )
    return None


def _warn(message: str) -> None:
    import warnings

    warnings.warn(message, RuntimeWarning, stacklevel=4)


def _pad_rows(t: torch.Tensor, block: int) -> torch.Tensor:
    """
    Pad the first axis to a multiple of ``block``.

    Padded spectrum rows are zero and add nothing.
    """
    extra = (-t.shape[0]) % block
    if extra == 0:
        return t
    return torch.cat([t, torch.zeros((extra,) + tuple(t.shape[1:]), dtype=t.dtype)], dim=0)


class AmplitudeCopy(AmplitudeSource):
    """
    What the occupancy step reads of a SAR map (``|M|`` and ``Mn`` per cell), from updates.

    Each update carries a cell's totals after a frame; totals only replace
    older ones (``Mn`` grows with every contribution), so updates may arrive
    in any order.
    """

    STATE = {'copy_magnitude': 'magnitude', 'copy_count': 'count'}

    def __init__(self, tile_cells: int) -> None:
        self.magnitude = TiledLayer(tile_cells, np.float64, 0.0)
        self.count = TiledLayer(tile_cells, np.float64, 0.0)

    def apply(
        self,
        ix: np.ndarray,
        iy: np.ndarray,
        magnitude: np.ndarray,
        count: np.ndarray,
        groups: TileGroups | None = None,
    ) -> None:
        """Take the cells' totals where newer (``Mn`` larger); ``groups``: the cells' tiles."""
        newer = count > self.count.get(ix, iy, groups)
        if newer.all():  # as each frame's own update is: every cell gained contributions
            self.magnitude.set(ix, iy, magnitude, groups)
            self.count.set(ix, iy, count, groups)
            return
        self.magnitude.set(ix[newer], iy[newer], magnitude[newer])
        self.count.set(ix[newer], iy[newer], count[newer])

    def magnitude_of(self, ix: np.ndarray, iy: np.ndarray, groups=None) -> np.ndarray:
        """Return the copy's ``|M|`` of the cells; ``groups``: their tiles."""
        return self.magnitude.get(ix, iy, groups)

    def clear(self) -> None:
        """Forget every cell's totals."""
        self.magnitude.clear()
        self.count.clear()
