"""
Writing MMWCAS capture folders in the exact format :mod:`capture` reads.

Used by the simulator and the tests. Frames go in as complex arrays
``(loops, slots, rx, samples)`` (rounded and saturated to int16) or as int16
I/Q ``(..., 2)``; RX in raw order over the chips written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rpm_ros.errors import CaptureError
from rpm_ros.radar.antenna import CHIP_NAMES
from rpm_ros.radar.capture import START_TIME_FILE
from rpm_ros.radar.idx_file import write_idx
from rpm_ros.radar.profile import ChirpProfile


def to_iq_int16(frame: np.ndarray) -> np.ndarray:
    """Complex samples to int16 I/Q (..., 2), rounded and saturated like an ADC."""
    iq = np.stack([frame.real, frame.imag], axis=-1)
    return np.clip(np.rint(iq), -32768, 32767).astype('<i2')


class CaptureWriter:
    """
    Write a capture folder frame by frame.

    ``frames_per_file``: start a new ``_NNNN`` split after this many frames
    (``None``: one file per chip). ``board_t0_us``: board-clock timestamp of
    the first frame [us]; ``start_time`` [s] is written to ``start_time.txt``
    unless ``None``.
    """

    def __init__(
        self,
        folder: str | Path,
        profile: ChirpProfile | None = None,
        n_chips: int = 4,
        frames_per_file: int | None = None,
        start_time: float | None = None,
        board_t0_us: int = 1_000_000,
        json_name: str = 'capture.mmwave.json',
    ) -> None:
        if n_chips not in (1, 2, 3, 4):
            raise CaptureError(f'n_chips must be 1..4, found {n_chips}')
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.profile = profile or ChirpProfile()
        self.n_chips = n_chips
        self.frames_per_file = frames_per_file
        self.board_t0_us = int(board_t0_us)
        self.profile.write_mmwave_json(self.folder / json_name, n_devices=n_chips)
        if start_time is not None:
            (self.folder / START_TIME_FILE).write_text(f'{start_time:.9f}\n')
        self._seq, self._in_file, self._total, self._stamps = 0, 0, 0, []
        self._handles = None

    def write(self, frame: np.ndarray, board_time_us: int | None = None) -> np.ndarray:
        """
        Append one frame and return it as written (int16 I/Q).

        ``board_time_us`` defaults to one frame period after the last.
        """
        iq = frame if frame.dtype == np.int16 else to_iq_int16(frame)
        p = self.profile
        expected = (p.num_loops, p.n_tx_slots, 4 * self.n_chips, p.num_samples, 2)
        if iq.shape != expected:
            raise CaptureError(
                f'{self.folder}: frame shape {iq.shape}, expected {expected} '
                '(loops, slots, rx, samples, I/Q)'
            )
        if self.frames_per_file is not None and self._in_file == self.frames_per_file:
            self._close_file()
            self._seq += 1
        if self._handles is None:
            self._handles = [open(self._path(c, 'data'), 'wb') for c in range(self.n_chips)]
        if board_time_us is None:
            board_time_us = self.board_t0_us + int(round(self._total * p.frame_period * 1e6))
        per_chip = iq.reshape(p.num_loops, p.n_tx_slots, self.n_chips, 4, p.num_samples, 2)
        for c, handle in enumerate(self._handles):
            handle.write(
                np.ascontiguousarray(per_chip[:, :, c].transpose(0, 1, 3, 2, 4)).tobytes()
            )
            handle.flush()
        self._stamps.append(int(board_time_us))
        self._in_file += 1
        self._total += 1
        self._write_indices()
        return iq

    def close(self) -> None:
        """Finish the current split files."""
        self._close_file()

    def __enter__(self) -> 'CaptureWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _path(self, chip: int, kind: str) -> Path:
        return self.folder / f'{CHIP_NAMES[chip]}_{self._seq:04d}_{kind}.bin'

    def _write_indices(self) -> None:
        fb = self.profile.frame_bytes_per_chip
        stamps = np.array(self._stamps[-self._in_file:], dtype=np.uint64)
        for c in range(self.n_chips):
            write_idx(self._path(c, 'idx'), fb, stamps, data_size=self._in_file * fb)

    def _close_file(self) -> None:
        if self._handles is not None:
            for handle in self._handles:
                handle.close()
            self._handles = None
            self._in_file = 0
