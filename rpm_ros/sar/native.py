"""
The CPU kernels in C (``backproject.c``), split over threads.

Back-projection, exact (the grouped kind in :mod:`rpm_ros.sar.grouped`), int16 samples to complex,
and the simulator's FMCW synthesis (:func:`synthesize`); the range FFT's kernels are in
:mod:`rpm_ros.sar.range_kernels`.

The library is built once with the system C compiler (rpm_ros.sar.kernel_build: cached per source,
flags, compiler and CPU). Cells are split between ``torch.get_num_threads()`` threads; ctypes
releases the GIL while a kernel runs.

:func:`available` tells whether the kernels could be built; :func:`build_error` says why not.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import threading

import numpy as np
from rpm_ros.sar.kernel_build import available, build_error, loaded as _loaded  # noqa: F401

TILE = 256  # cells per tile in backproject.c: thread chunks are whole tiles
MAX_NU = 1024  # Doppler points per group plane, MAX_NU in backproject.c

_lock = threading.Lock()
_pools: dict = {}


def _pool(threads: int) -> ThreadPoolExecutor:
    with _lock:
        pool = _pools.get('pool')
        if pool is None or _pools.get('threads') != threads:
            pool = _pools['pool'] = ThreadPoolExecutor(
                max_workers=threads, thread_name_prefix='rpm_bp'
            )
            _pools['threads'] = threads
        return pool


def _split(n: int, parts: int, unit: int = 1) -> list[int]:
    """Bounds cutting ``range(n)`` into ``parts`` pieces of whole ``unit``s."""
    units = -(-n // unit)
    parts = max(1, min(parts, units))
    return [min(n, (units * k // parts) * unit) for k in range(parts + 1)]


def _run_parts(bounds: list[int], fn) -> list:
    """Return ``fn(lo, hi)`` of each piece of ``bounds``, the pieces run on the thread pool."""
    if len(bounds) == 2:
        return [fn(bounds[0], bounds[1])]
    return list(
        _pool(len(bounds) - 1).map(lambda k: fn(bounds[k], bounds[k + 1]), range(len(bounds) - 1))
    )


_local = threading.local()


def _scratch(shape: tuple[int, ...]) -> np.ndarray:
    """
    Return a float32 work array of ``shape``.

    Reused by this thread's next call (fresh pages cost ~20 ms per 85 MB).
    """
    size = int(np.prod(shape))
    buf = getattr(_local, 'buf', None)
    if buf is None or buf.size < size:
        buf = _local.buf = np.empty(size, np.float32)
    return buf[:size].reshape(shape)


def _over_cells(cells: np.ndarray, ranges: np.ndarray, threads: int, kernel) -> np.ndarray:
    """
    Run ``kernel(sorted_cells_ptr, begin, end, out_ptr)`` over tiles.

    Of cells split between threads.

    Cells go in order of ``ranges`` [m] (distance from the frame origin): a tile of cells then
    reads a narrow band of every spectrum row, which stays in cache. Returns the (Q,) complex128
    sums in the callers' cell order.
    """
    order = np.argsort(ranges, kind='stable')
    ordered = np.ascontiguousarray(cells[order])
    out = np.zeros((len(cells), 2), np.float64)
    _check_codes('back-projection', _run_parts(
        _split(len(cells), threads, TILE),
        lambda a, b: kernel(ordered.ctypes.data, a, b, out.ctypes.data),
    ))
    result = np.empty(len(cells), np.complex128)
    result[order] = out[:, 0] + 1j * out[:, 1]
    return result


def reach(tx: np.ndarray, rx: np.ndarray) -> float:
    """Return a bound [m] on the antennas' distance from the frame origin (their reach)."""
    return float(max(np.abs(tx).max(), np.abs(rx).max()) * np.sqrt(3.0))


def _ranges(cells: np.ndarray) -> np.ndarray:
    """Distance of each frame-local cell from the frame origin [m]."""
    return np.sqrt(np.einsum('ij,ij->i', cells, cells))


def iq_to_complex(iq: np.ndarray, out: np.ndarray, threads: int = 1) -> None:
    """
    ``out[...] = iq[..., 0] + 1j iq[..., 1]`` (``backproject.c``, rpm_iq_to_complex).

    ``iq``: int16 (A, B, C, N, 2), any strides with I and Q adjacent; ``out``: complex64 (A, B, C,
    N), any strides with the samples contiguous (a slice of a larger frame, for instance).
    """
    dll = _loaded()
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
    _run_parts(
        _split(a, threads),
        lambda lo, hi: dll.rpm_iq_to_complex(
            iq.ctypes.data, b, c, n, ss.ctypes.data, out.ctypes.data, ds.ctypes.data, lo, hi
        ),
    )


SLOT_TOLERANCE_M = 1e-6  # largest RX leg error the slot interpolation may make [m]
MAX_SLOTS = 16  # MAX_SLOTS in backproject.c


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
    dll = _loaded()
    spec = np.ascontiguousarray(spectrum, np.complex64)
    tx, rx, cells = (np.ascontiguousarray(a, np.float32) for a in (tx, rx, cells))
    n_c, n_k = spec.shape
    r = _ranges(cells)
    loops, slots, n_rx = channel_layout(tx, rx, layout, float(r.min()) if len(r) else 1.0)
    return _over_cells(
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


def _check_codes(what: str, codes: list) -> None:
    """Raise RuntimeError where a kernel's part returned non-zero (arguments it refuses)."""
    if any(codes):
        raise RuntimeError(f'{what} kernel refused its arguments (returned {codes})')


MAX_SAMPLES = 4096  # SYN_MAX_SAMPLES in backproject.c


def synthesize(
    tx: np.ndarray,
    rx: np.ndarray,
    extra: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    mag: np.ndarray,
    psi: np.ndarray,
    n: int,
    carrier: float,
    beat: float,
    threads: int = 1,
) -> np.ndarray:
    """
    FMCW samples of C chirp-channels, complex64 (C, n) (``backproject.c``, rpm_synthesize).

    ``tx``, ``rx`` (C, 3) and ``a``, ``b`` (P, 3) [m]; ``extra`` (C,) path added per channel [m];
    ``mag`` (P,) [counts]; ``psi`` (P,) path phase [turns]; ``carrier`` [turns/m] and ``beat``
    [turns per sample per m]. Chirp-channels are split between ``threads``.
    """
    dll = _loaded()
    if not 1 <= n <= MAX_SAMPLES:
        raise ValueError(f'synthesize: expected 1 to {MAX_SAMPLES} samples per chirp, found {n}')
    tx, rx, extra, a, b, psi = (
        np.ascontiguousarray(x, np.float64) for x in (tx, rx, extra, a, b, psi)
    )
    mag = np.ascontiguousarray(mag, np.float32)
    out = np.empty((len(tx), n), np.complex64)
    _run_parts(
        _split(len(tx), threads),
        lambda lo, hi: dll.rpm_synthesize(
            out.ctypes.data, lo, hi, n, tx.ctypes.data, rx.ctypes.data, extra.ctypes.data,
            a.ctypes.data, b.ctypes.data, mag.ctypes.data, psi.ctypes.data, len(a), carrier, beat,
        ),
    )
    return out
