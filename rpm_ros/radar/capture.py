"""
Reading MMWCAS capture folders (docs/dataset.md).

A capture folder holds, per chip, ``<chip>_NNNN_data.bin`` and
``<chip>_NNNN_idx.bin`` (chip = master, slave1, slave2, slave3; NNNN counts
the split files of a long recording). Data files are memory-mapped, so a
capture of any size opens at once and frames are read on demand.

Frames come out as complex64 arrays of shape ``(loops, tx slots, rx, samples)``:
chirps in firing order (loop-major, then TX slot), RX in raw order
``4 * chip + local RX`` over the chips present, samples fastest. The int16
I/Q form :meth:`Capture.frame_iq` has shape ``(loops, slots, rx, samples, 2)``;
:meth:`Capture.frame_chips` stands for it without a copy (:mod:`rpm_ros.radar.chip_frame`).
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import mmap
import os
from pathlib import Path
import re
import warnings
import weakref

import numpy as np
from rpm_ros import native
from rpm_ros.errors import CaptureError
from rpm_ros.native import loaded, run_parts, split
from rpm_ros.radar.antenna import CHIP_NAMES
from rpm_ros.radar.chip_frame import ChipFrame
from rpm_ros.radar.idx_file import FrameIndex, read_idx
from rpm_ros.radar.profile import ChirpProfile


FILE_PATTERN = re.compile(r'^(master|slave1|slave2|slave3)_(\d{4})_(data|idx)\.bin$')
START_TIME_FILE = 'start_time.txt'
_TICK_UNITS = {'us': 1e-6, 'ns': 1e-9}


@dataclass
class _Segment:
    """One split file of one chip, with the frames it holds completely."""

    data_path: Path
    index: FrameIndex
    frames: int
    truncated: bool = False


def _close_all(fds: dict) -> None:
    for fd in fds.values():
        os.close(fd)


def find_profile(folder: Path, problems: list[str] | None = None) -> ChirpProfile | None:
    """
    Return the chirp profile of the single ``*.mmwave.json`` in ``folder``, or None without one.

    What the file leaves to assumption (no chirp table) is appended to ``problems``.
    """
    found = sorted(folder.glob('*.mmwave.json'))
    if len(found) > 1:
        raise CaptureError(
            f'{folder}: found {len(found)} *.mmwave.json files '
            f'({", ".join(p.name for p in found)}); '
            'pass the chirp configuration explicitly'
        )
    return ChirpProfile.from_mmwave_json(found[0], problems) if found else None


def read_start_time(path: Path) -> float:
    """Capture start time [s] from a file whose last whitespace-separated token is a number."""
    try:
        token = path.read_text().split()[-1]
        return float(token)
    except (IndexError, ValueError):
        raise CaptureError(
            f'{path}: expected the capture start time in seconds (a number), '
            f'found {path.read_text()[:60]!r}'
        ) from None


class Capture:
    """
    An MMWCAS capture folder, memory-mapped.

    ``profile``: the chirp profile; by default the folder's ``*.mmwave.json``,
    else the paper's default (noted in :attr:`problems`). ``start_time`` [s]:
    the ROS time of the first frame; by default read from ``start_time.txt``
    in the folder, else 0 (noted in :attr:`problems`). A folder with fewer
    chips' files than its ``*.mmwave.json`` lists devices is refused, unless
    ``allow_missing_chips`` (then the chips present are read, and the missing
    ones named in :attr:`problems`). ``growing``: the capture is still being
    written or copied, so a data file behind its idx file (or an idx file behind
    its data) is read up to the frames both hold, the rest to come.
    """

    def __init__(
        self,
        folder: str | Path,
        profile: ChirpProfile | None = None,
        start_time: float | None = None,
        allow_missing_chips: bool = False,
        growing: bool = False,
    ) -> None:
        self.folder = Path(folder)
        self._growing = growing
        self._fds: dict[Path, int] = {}  # each data file opened once, closed with the capture
        weakref.finalize(self, _close_all, self._fds)
        if not self.folder.is_dir():
            raise CaptureError(f'{self.folder}: capture folder not found')
        self.problems: list[str] = []
        self.profile = (
            profile or find_profile(self.folder, self.problems) or self._default_profile()
        )
        files = self._discover()
        self.chips = tuple(sorted(files))
        self._check_all_chips(allow_missing_chips)
        self._segments = {
            chip: [
                self._open_segment(chip, seq, paths) for seq, paths in sorted(files[chip].items())
            ]
            for chip in self.chips
        }
        self._check_chips_agree()
        self._locations = [
            (k, j)
            for k, seg in enumerate(self._segments[self.chips[0]])
            for j in range(seg.frames)
        ]
        self.board_timestamps = np.concatenate(
            [seg.index.timestamps[: seg.frames] for seg in self._segments[self.chips[0]]]
        )
        self.tick = self._detect_tick_unit()
        self.start_time = self._resolve_start_time(start_time)
        rel = (self.board_timestamps - (self.board_timestamps[0] if len(self) else 0)) * self.tick
        self.timestamps = self.start_time + rel

    # --- public ---------------------------------------------------------
    def __len__(self) -> int:
        return len(self._locations)

    @property
    def files(self) -> list[Path]:
        """Every data and index file used, in chip then split order."""
        return [
            p
            for chip in self.chips
            for seg in self._segments[chip]
            for p in (seg.data_path, seg.index.path)
        ]

    @property
    def num_rx(self) -> int:
        """Return number of RX channels in a frame (4 per chip present)."""
        return 4 * len(self.chips)

    @property
    def frame_shape(self) -> tuple[int, int, int, int]:
        """(loops, tx slots, rx, samples) of :meth:`frame`."""
        p = self.profile
        return (p.num_loops, p.n_tx_slots, self.num_rx, p.num_samples)

    def frame_iq(self, i: int) -> np.ndarray:
        """Return frame ``i`` as C-contiguous int16 I/Q, shape (loops, slots, rx, samples, 2)."""
        return self.frame_chips(i).iq()

    def frame_chips(self, i: int) -> ChipFrame:
        """
        Return frame ``i`` where the chips recorded it: memory-mapped, no copy.

        The range FFT reads it in place; it stands for :meth:`frame_iq` elsewhere.
        """
        return ChipFrame(tuple(self._chip_words(i)))

    def _chip_words(self, i: int) -> list[np.ndarray]:
        """
        Return frame ``i`` of each recorded chip, memory-mapped.

        Each is (loops, slots, samples, 4 rx, 2) int16, a mapping of that frame's bytes alone:
        once the frame is dropped nothing of the file stays mapped, so a process that reads a
        long capture does not hold its pages (its resident memory does not grow with the run).
        """
        if not -len(self) <= i < len(self):
            raise IndexError(
                f'{self.folder}: frame {i} out of range, the capture has {len(self)} frames'
            )
        k, j = self._locations[i]
        p = self.profile
        per_chip = []
        for chip in self.chips:
            seg = self._segments[chip][k]
            words = self._map(seg.data_path, int(seg.index.offsets[j]), p.frame_bytes_per_chip)
            per_chip.append(words.reshape(p.num_loops, p.n_tx_slots, p.num_samples, 4, 2))
        return per_chip

    def _map(self, path: Path, offset: int, size: int) -> np.ndarray:
        """Return ``size`` bytes of ``path`` from ``offset`` as read-only int16, mapped alone."""
        fd = self._fds.get(path)
        if fd is None:
            fd = self._fds[path] = os.open(path, os.O_RDONLY)
        start = offset - offset % mmap.ALLOCATIONGRANULARITY
        view = mmap.mmap(fd, offset - start + size, access=mmap.ACCESS_READ, offset=start)
        return np.frombuffer(view, '<i2', size // 2, offset - start)

    def frame(self, i: int) -> np.ndarray:
        """
        Frame ``i`` as C-contiguous complex64, shape (loops, slots, rx, samples).

        Each chip's samples go straight from the memory map into their place (C,
        ``native/iq.c``) where the kernels are built; otherwise through :meth:`frame_iq`.
        """
        if not native.available():
            return complex_from_iq(self.frame_iq(i))
        chips = self._chip_words(i)
        out = np.empty(self.frame_shape, np.complex64)
        for k, words in enumerate(chips):
            iq_to_complex(
                words.transpose(0, 1, 3, 2, 4), out[:, :, 4 * k: 4 * k + 4], threads=2
            )
        return out

    def summary(self) -> dict:
        """Return a JSON-ready description (what ``rpm-ros capture-info`` prints)."""
        period = float(np.median(np.diff(self.timestamps))) if len(self) > 1 else None
        return {
            'folder': str(self.folder),
            'chips': [CHIP_NAMES[c] for c in self.chips],
            'files': [p.name for p in self.files],
            'frames': len(self),
            'chirp_config': self.profile.summary(),
            'first_stamp': float(self.timestamps[0]) if len(self) else None,
            'last_stamp': float(self.timestamps[-1]) if len(self) else None,
            'frame_period': period,
            'timestamp_unit': next(k for k, v in _TICK_UNITS.items() if v == self.tick),
            'problems': list(self.problems),
        }

    # --- opening --------------------------------------------------------
    def _default_profile(self) -> ChirpProfile:
        self.problems.append(
            f"{self.folder}: no *.mmwave.json; assumed the paper's default chirp profile"
        )
        return ChirpProfile()

    def _discover(self) -> dict[int, dict[int, dict[str, Path]]]:
        files: dict[int, dict[int, dict[str, Path]]] = {}
        for path in self.folder.iterdir():
            m = FILE_PATTERN.match(path.name)
            if m:
                chip = CHIP_NAMES.index(m.group(1))
                files.setdefault(chip, {}).setdefault(int(m.group(2)), {})[m.group(3)] = path
        if not files:
            raise CaptureError(
                f'{self.folder}: no MMWCAS files (expected master_0000_data.bin and '
                'master_0000_idx.bin, and slave1..3 files for a cascade)'
            )
        chips = sorted(files)
        if chips != list(range(len(chips))):
            missing = [CHIP_NAMES[c] for c in range(max(chips) + 1) if c not in files]
            raise CaptureError(
                f'{self.folder}: missing chip files for {", ".join(missing)}; found '
                f'{", ".join(CHIP_NAMES[c] for c in chips)} (a capture of n chips holds the first '
                'n '
                f'of {", ".join(CHIP_NAMES)})'
            )
        expected = sorted(files[0])
        for chip, seqs in files.items():
            if sorted(seqs) != expected:
                raise CaptureError(
                    f'{self.folder}: {CHIP_NAMES[chip]} has split files {sorted(seqs)}, '
                    f'master has {expected}'
                )
            for seq, kinds in seqs.items():
                for kind in ('data', 'idx'):
                    if kind not in kinds:
                        raise CaptureError(
                            f'{self.folder}: {CHIP_NAMES[chip]}_{seq:04d}_{kind}.bin is missing '
                            f'(its {"idx" if kind == "data" else "data"} file is present)'
                        )
        if expected != list(range(len(expected))):
            raise CaptureError(
                f'{self.folder}: split files must be numbered 0000, 0001, ... without gaps, '
                f'found {[f"{s:04d}" for s in expected]}'
            )
        return files

    def _check_all_chips(self, allow_missing: bool) -> None:
        """Refuse (or, allowed, note) chips the folder's ``*.mmwave.json`` lists without files."""
        found = sorted(self.folder.glob('*.mmwave.json'))
        if len(found) != 1:
            return
        try:
            devices = json.loads(found[0].read_text()).get('mmWaveDevices')
        except (OSError, ValueError, AttributeError):
            return  # find_profile has read it already; nothing more to learn here
        listed = len(devices) if isinstance(devices, list) else 0
        if listed <= len(self.chips):
            return
        missing = [CHIP_NAMES[c] for c in range(len(self.chips), min(listed, len(CHIP_NAMES)))]
        files = ', '.join(f'{m}_*_data.bin / _idx.bin' for m in missing)
        text = (
            f'{self.folder}: {found[0].name} lists {listed} devices but the folder holds files of '
            f'{len(self.chips)} chip(s): no {files}'
        )
        if not allow_missing:
            raise CaptureError(
                text + '; copy the missing files, or map with the chips present only (the '
                "ingest's allow_missing_chips: true), which narrows the virtual array"
            )
        self.problems.append(text + f'; mapping with the {len(self.chips)} chip(s) present only')

    def _open_segment(self, chip: int, seq: int, paths: dict[str, Path]) -> _Segment:
        data_path, index = paths['data'], read_idx(paths['idx'])
        fb = self.profile.frame_bytes_per_chip
        size = data_path.stat().st_size
        n_idx = len(index.sizes)
        bad = np.flatnonzero(index.sizes != fb)
        if bad.size:
            p = self.profile
            raise CaptureError(
                f'{index.path}: frame {int(bad[0])} has {int(index.sizes[bad[0]])} bytes, the '
                'chirp '
                f'profile expects {fb} ({p.num_samples} samples x {p.n_tx_slots} TX slots x '
                f'{p.num_loops} loops x 4 RX x I/Q x 2 bytes); check the *.mmwave.json'
            )
        off = np.flatnonzero(index.offsets != np.arange(n_idx) * fb)
        if off.size:
            raise CaptureError(
                f'{index.path}: frame {int(off[0])} starts at byte {int(index.offsets[off[0]])} '
                'of '
                f'{data_path.name}, expected {int(off[0]) * fb} (frames stored back to back)'
            )
        complete, rest = divmod(size, fb)
        if self._growing:  # frames still on their way: those both files hold, the rest to come
            frames = min(complete, n_idx)
            return _Segment(data_path, index, frames, truncated=frames < n_idx)
        if rest == 0 and complete == n_idx:
            if index.data_size != size:
                raise CaptureError(
                    f'{index.path}: header gives data size {index.data_size} bytes, '
                    f'{data_path.name} has {size}'
                )
            return _Segment(data_path, index, complete)
        if rest and complete in (n_idx, n_idx - 1):
            msg = (
                f'{data_path}: last frame truncated ({rest} of {fb} bytes); dropped it, '
                f'{complete} complete frames remain'
            )
            warnings.warn(msg, stacklevel=3)
            self.problems.append(msg)
            return _Segment(data_path, index, complete, truncated=True)
        raise CaptureError(
            f'{index.path}: lists {n_idx} frames of {fb} bytes, but {data_path.name} holds '
            f'{size / fb:.3f} frames ({size} bytes)'
        )

    def _check_chips_agree(self) -> None:
        master = self._segments[0]
        for chip in self.chips[1:]:
            for k, (a, b) in enumerate(zip(master, self._segments[chip])):
                if a.frames == b.frames:
                    continue
                if self._growing:  # the chips' copies arrive at their own pace
                    for segs in self._segments.values():
                        segs[k].frames = min(a.frames, b.frames)
                    continue
                if not (a.truncated or b.truncated):
                    raise CaptureError(
                        f'{self.folder}: chips disagree on the frame count of split {k:04d}: '
                        f'{a.data_path.name} has {a.frames}, {b.data_path.name} has {b.frames}'
                    )
                n = min(a.frames, b.frames)
                self.problems.append(
                    f'{self.folder}: split {k:04d} truncated differently per chip; using the '
                    f'first {n} frames of every chip'
                )
                for segs in self._segments.values():
                    segs[k].frames = n

    def _detect_tick_unit(self) -> float:
        if len(self) < 2:
            return _TICK_UNITS['us']
        step = float(np.median(np.diff(self.board_timestamps)))
        period = self.profile.frame_period
        for name, tick in _TICK_UNITS.items():
            if abs(step * tick / period - 1.0) < 0.25:
                return tick
        self.problems.append(
            f'{self.folder}: idx timestamps step by {step:g} ticks, which matches the frame '
            'period '
            f'{period} s neither in us nor in ns; assumed us'
        )
        return _TICK_UNITS['us']

    def _resolve_start_time(self, start_time: float | None) -> float:
        if start_time is not None:
            return float(start_time)
        path = self.folder / START_TIME_FILE
        if path.exists():
            return read_start_time(path)
        self.problems.append(
            f'{self.folder}: no {START_TIME_FILE} and no start time given; stamps start at 0 s'
        )
        return 0.0


def complex_from_iq(iq: np.ndarray) -> np.ndarray:
    """
    int16 I/Q pairs (..., 2) as C-contiguous complex64 (...).

    One float32 copy read as complex, no complex128 temporary.
    """
    return iq.astype(np.float32, order='C').view(np.complex64)[..., 0]


def is_iq(frame: np.ndarray) -> bool:
    """Whether ``frame`` is int16 I/Q pairs (..., samples, 2), as recorded, not complex."""
    return frame.dtype == np.int16 and frame.ndim >= 2 and frame.shape[-1] == 2


def iq_to_complex(iq: np.ndarray, out: np.ndarray, threads: int = 1) -> None:
    """
    ``out[...] = iq[..., 0] + 1j iq[..., 1]`` (``native/iq.c``, rpm_iq_to_complex).

    ``iq``: int16 (A, B, C, N, 2), any strides with I and Q adjacent; ``out``: complex64 (A, B, C,
    N), any strides with the samples contiguous (a slice of a larger frame, for instance).
    """
    dll = loaded()
    if iq.dtype != np.int16 or iq.ndim != 5 or iq.shape[-1] != 2 or iq.strides[-1] != 2:
        raise ValueError(
            f'iq_to_complex: expected int16 (A, B, C, N, 2) with I, Q adjacent, found {iq.dtype} '
            f'{iq.shape}'
        )
    if out.dtype != np.complex64 or out.shape != iq.shape[:-1] or out.strides[-1] != 8:
        raise ValueError(
            f'iq_to_complex: out {out.dtype} {out.shape} does not match {iq.shape[:-1]} complex64'
        )
    ss = np.array([st // 2 for st in iq.strides[:4]], np.int64)
    ds = np.array([st // 4 for st in out.strides[:3]], np.int64)
    a, b, c, n = out.shape
    run_parts(
        split(a, threads),
        lambda lo, hi: dll.rpm_iq_to_complex(
            iq.ctypes.data, b, c, n, ss.ctypes.data, out.ctypes.data, ds.ctypes.data, lo, hi
        ),
    )
