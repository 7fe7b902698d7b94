"""
Exact back-projection on the CPU, in C (``rpm_ros/native/backproject.c``), split over threads.

The grouped kind is in :mod:`rpm_ros.sar.grouped`, the torch kernels in :mod:`rpm_ros.sar.kernels`.
Cells are split between ``threads`` threads in whole tiles (:mod:`rpm_ros.native`);
:func:`rpm_ros.native.available` tells whether the kernels could be built.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.native import check_codes, loaded, run_parts, split

TILE = 256  # cells per tile in the kernels (native/simd.h): thread chunks are whole tiles


def over_cells(cells: np.ndarray, ranges: np.ndarray, threads: int, kernel) -> np.ndarray:
    """
    Run ``kernel(sorted_cells_ptr, begin, end, out_ptr)`` over tiles of cells, across threads.

    Cells go in order of ``ranges`` [m] (distance from the frame origin): a tile of cells then
    reads a narrow band of every spectrum row, which stays in cache. Returns the (Q,) complex128
    sums in the callers' cell order.
    """
    order = np.argsort(ranges, kind='stable')
    ordered = np.ascontiguousarray(cells[order])
    out = np.zeros((len(cells), 2), np.float64)
    check_codes('back-projection', run_parts(
        split(len(cells), threads, TILE),
        lambda a, b: kernel(ordered.ctypes.data, a, b, out.ctypes.data),
    ))
    result = np.empty(len(cells), np.complex128)
    result[order] = out[:, 0] + 1j * out[:, 1]
    return result


def reach(tx: np.ndarray, rx: np.ndarray) -> float:
    """Return a bound [m] on the antennas' distance from the frame origin (their reach)."""
    return float(max(np.abs(tx).max(), np.abs(rx).max()) * np.sqrt(3.0))


def cell_ranges(cells: np.ndarray) -> np.ndarray:
    """Distance of each frame-local cell from the frame origin [m]."""
    return np.sqrt(np.einsum('ij,ij->i', cells, cells))


SLOT_TOLERANCE_M = 1e-6  # largest RX leg error the slot interpolation may make [m]
MAX_SLOTS = 16  # MAX_SLOTS in native/geometry.h


def backproject(
    spectrum: np.ndarray,
    tx: np.ndarray,
    rx: np.ndarray,
    cells: np.ndarray,
    inv_bin: float,
    turns_per_m: float,
    threads: int = 1,
    layout: tuple[int, int] | None = None,
) -> np.ndarray:
    """
    Sum over chirp-channels of the back-projected spectrum at each cell (complex128, (Q,)).

    ``spectrum``: (C, K) complex64; ``tx``, ``rx``: (C, 3) and ``cells``: (Q, 3) float32
    frame-local positions [m]; ``inv_bin`` [1/m]: range bins per metre; ``turns_per_m``: phase
    turns per metre of bistatic range (2 f / c). ``layout``: (TX slots, RX) per loop when the
    channels are loop-major (loops, slots, RX) with one TX position per (loop, slot); the kernel
    then computes each leg once per loop (:func:`channel_layout`). Without it every channel is
    computed on its own.
    """
    dll = loaded()
    spec = np.ascontiguousarray(spectrum, np.complex64)
    tx, rx, cells = (np.ascontiguousarray(a, np.float32) for a in (tx, rx, cells))
    n_c, n_k = spec.shape
    r = cell_ranges(cells)
    loops, slots, n_rx = channel_layout(tx, rx, layout, float(r.min()) if len(r) else 1.0)
    return over_cells(
        cells,
        r,
        threads,
        lambda q, a, b, out: dll.rpm_backproject(
            spec.ctypes.data,
            loops,
            slots,
            n_rx,
            n_k,
            tx.ctypes.data,
            rx.ctypes.data,
            q,
            a,
            b,
            inv_bin,
            turns_per_m,
            out,
        ),
    )


def channel_layout(
    tx: np.ndarray, rx: np.ndarray, layout: tuple[int, int] | None, range_min: float
) -> tuple[int, int, int]:
    """
    Return (loops, slots, RX) as ``rpm_backproject`` takes them for these antenna positions.

    ``layout`` (slots, RX) is taken where every RX of a (loop, slot) shares its TX position and
    the linear interpolation of each RX leg between a loop's first and last slot is within
    :data:`SLOT_TOLERANCE_M`: the RX's deviation from the straight line between the two, plus the
    chord's error ``D^2 / (8 d)`` for its displacement ``D`` at the nearest distance ``d`` of a
    cell (``range_min`` [m], the nearest cell's distance from the frame origin, less the
    antennas' reach). Otherwise each slot is a loop of its own (every leg exact), or each channel
    where the TX is not shared.
    """
    n_c = len(tx)
    if layout is None:
        return n_c, 1, 1
    slots, n_rx = (int(v) for v in layout)
    if slots < 1 or n_rx < 1 or n_c % (slots * n_rx):
        raise ValueError(
            f'backproject: layout {layout} (slots, RX) does not divide {n_c} chirp-channels'
        )
    loops = n_c // (slots * n_rx)
    t = tx.reshape(loops, slots, n_rx, 3)
    if not np.array_equal(t, np.broadcast_to(t[:, :, :1], t.shape)):
        return n_c, 1, 1
    if slots == 1:
        return loops, 1, n_rx
    if slots > MAX_SLOTS:
        return loops * slots, 1, n_rx
    off, shift = off_line(rx.reshape(loops, slots, n_rx, 3).astype(np.float64))
    nearest = max(range_min - reach(tx, rx), 0.01)
    if off + shift**2 / (8.0 * nearest) > SLOT_TOLERANCE_M:
        return loops * slots, 1, n_rx
    return loops, slots, n_rx


def off_line(p: np.ndarray) -> tuple[float, float]:
    """
    Return how far antennas leave the straight line between the ends of each segment [m].

    ``p``: (segments, points, ..., 3) positions, the points taken evenly along the line. Returns
    the largest distance of a point from its place on the line and the largest end-to-end
    displacement.
    """
    return off_line_planes(np.ascontiguousarray(np.moveaxis(p, -1, 0), np.float64))


def off_line_planes(pc: np.ndarray) -> tuple[float, float]:
    """
    Return :func:`off_line` of positions given as their coordinates' planes.

    ``pc``: (3, segments, points, ...) [m]: x, y and z apart, each contiguous (the sums over the
    coordinates then run over whole planes).
    """
    n = pc.shape[2]
    if n < 2:
        return 0.0, 0.0
    frac = (np.arange(n) / (n - 1)).reshape((1, 1, n) + (1,) * (pc.ndim - 3))
    first, disp = pc[:, :, :1], pc[:, :, -1:] - pc[:, :, :1]
    dev = pc - first - frac * disp
    dev *= dev
    disp *= disp
    return (
        float(np.sqrt((dev[0] + dev[1] + dev[2]).max())),
        float(np.sqrt((disp[0] + disp[1] + disp[2]).max())),
    )
