"""
The MMWCAS ``*_idx.bin`` frame index (docs/dataset.md).

A 24-byte header (uint32 tag, version, flags, number of frames; uint64 data
file size), then one 48-byte record per frame (uint16 tag, version; uint32
flags; uint16 width, height; uint32 x4 pitch/meta; uint32 size; uint64
timestamp; uint64 data offset). Timestamps are board-clock microseconds as
the TDA2 writes them (the unit is checked against the frame period on read).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rpm_ros.errors import CaptureError


HEADER = np.dtype(
    [
        ('tag', '<u4'),
        ('version', '<u4'),
        ('flags', '<u4'),
        ('num_frames', '<u4'),
        ('data_size', '<u8'),
    ]
)
RECORD = np.dtype(
    [
        ('tag', '<u2'),
        ('version', '<u2'),
        ('flags', '<u4'),
        ('width', '<u2'),
        ('height', '<u2'),
        ('meta', '<u4', (4,)),
        ('size', '<u4'),
        ('timestamp', '<u8'),
        ('offset', '<u8'),
    ]
)
assert HEADER.itemsize == 24 and RECORD.itemsize == 48
IDX_TAG = 0x0CA5CADE  # any value; TI's files carry their own, which rpm_ros does not check
IDX_VERSION = 1


@dataclass(frozen=True)
class FrameIndex:
    """Parsed index of one data file: per-frame byte size, timestamp and offset."""

    path: Path
    data_size: int
    sizes: np.ndarray  # [bytes]
    timestamps: np.ndarray  # board clock, raw integer ticks
    offsets: np.ndarray  # [bytes] into the data file


def read_idx(path: Path) -> FrameIndex:
    """Parse an ``*_idx.bin`` file; raise :class:`CaptureError` naming it when malformed."""
    raw = path.read_bytes()
    if len(raw) < HEADER.itemsize:
        raise CaptureError(
            f'{path}: index file has {len(raw)} bytes, expected at least the '
            f'{HEADER.itemsize}-byte header'
        )
    header = np.frombuffer(raw, HEADER, count=1)[0]
    body = len(raw) - HEADER.itemsize
    n_records = body // RECORD.itemsize
    if body % RECORD.itemsize or n_records != int(header['num_frames']):
        raise CaptureError(
            f'{path}: header says {int(header["num_frames"])} frames, the file holds '
            f'{body / RECORD.itemsize:g} records of {RECORD.itemsize} bytes'
        )
    records = np.frombuffer(raw, RECORD, count=n_records, offset=HEADER.itemsize)
    return FrameIndex(
        path,
        int(header['data_size']),
        records['size'].astype(np.int64),
        records['timestamp'].astype(np.int64),
        records['offset'].astype(np.int64),
    )


def write_idx(path: Path, frame_bytes: int, timestamps_us: np.ndarray, data_size: int) -> None:
    """Write an index for frames of ``frame_bytes`` each, stored back to back."""
    n = len(timestamps_us)
    header = np.zeros(1, HEADER)
    header[0] = (IDX_TAG, IDX_VERSION, 0, n, data_size)
    records = np.zeros(n, RECORD)
    records['tag'], records['version'] = 0xC0DE, IDX_VERSION
    records['size'] = frame_bytes
    records['timestamp'] = np.asarray(timestamps_us, dtype=np.uint64)
    records['offset'] = np.arange(n, dtype=np.uint64) * np.uint64(frame_bytes)
    path.write_bytes(header.tobytes() + records.tobytes())
