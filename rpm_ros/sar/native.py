"""
The CPU kernels in C (``backproject.c``), split over threads.

Back-projection, exact and grouped, int16 samples to complex, and the simulator's FMCW synthesis
(:func:`synthesize`); the range FFT's kernels are in :mod:`rpm_ros.sar.range_kernels`.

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
FFT_MIN_GROUP = 32  # loops per group from which the slow-time DFT is tabulated by an FFT
GROUP_TOLERANCE_TURNS = 1.0 / 16  # the grouped kernel's linear model of a leg, phase error [turns]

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
    reach = float(max(np.abs(tx).max(), np.abs(rx).max()) * np.sqrt(3.0))
    nearest = max(range_min - reach, 0.01)
    if off + shift**2 / (8.0 * nearest) > SLOT_TOLERANCE_M:
        return loops * slots, 1, n_rx
    return loops, slots, n_rx


def backproject_grouped(
    spectrum: np.ndarray,
    tx: np.ndarray,
    rx: np.ndarray,
    cells: np.ndarray,
    inv_bin: float,
    turns_per_m: float,
    loops: int,
    group: int,
    oversample: int = 4,
    threads: int = 1,
    stages=None,
    layout: tuple[int, int] | None = None,
    dft: str = 'auto',
) -> np.ndarray:
    """
    Return the accelerated back-projection (``backproject.c``, grouped).

    As :func:`backproject`, approximately.

    The chirp-channels must be ordered loop-major, ``(loops, V)`` with ``V`` virtual channels per
    loop. ``group``: loops per group (one range-Doppler lookup per cell, virtual channel and
    group); ``oversample``: slow-time DFT points per unit of ``1/group`` in Doppler [turns per
    loop]. ``stages``: a :class:`~rpm_ros.stage_times.StageTimes` that gets the slow-time DFT
    (``group_dft``) and the lookups (``kernel``) apart. ``layout``: (TX slots, RX) of a loop's
    virtual channels, as for :func:`backproject` (each leg computed once per slot and group end).
    Each cell takes the longest groups, ``group`` halved as often as needed, over which its legs
    grow linearly in the loop to within :data:`GROUP_TOLERANCE_TURNS` of a turn
    (:func:`group_sizes`): whole frames far out, shorter groups near the radar.
    ``dft``: how the groups' slow-time DFT is tabulated: ``direct`` (sums), ``fft`` (an FFT of
    ``oversample * group`` points, a power of two), ``auto`` (the FFT from ``FFT_MIN_GROUP``
    loops where it can, the same table to float32 rounding).
    """
    from rpm_ros.stage_times import StageTimes

    if dft not in ('auto', 'direct', 'fft'):
        raise ValueError(
            f"grouped back-projection: dft {dft!r}, expected 'auto', 'direct' or 'fft'"
        )
    stages = stages or StageTimes()
    spec = np.ascontiguousarray(spectrum, np.complex64)
    n_c = spec.shape[0]
    if n_c % loops:
        raise ValueError(f'{n_c} chirp-channels are not {loops} loops of equal size')
    n_v = n_c // loops
    txv, rxv = (np.asarray(a, np.float64).reshape(loops, n_v, 3) for a in (tx, rx))
    cells = np.ascontiguousarray(cells, np.float32)
    r = _ranges(cells)
    reach = float(max(np.abs(txv).max(), np.abs(rxv).max()) * np.sqrt(3.0))
    sizes = group_sizes(txv, rxv, max(1, min(group, loops)), r - reach, turns_per_m)
    out = np.empty(len(cells), np.complex128)
    tiers = StageTimes()
    for size in np.unique(sizes)[::-1]:
        sel = np.flatnonzero(sizes == size)
        out[sel] = _grouped(
            spec, txv, rxv, cells[sel], r[sel], reach, inv_bin, turns_per_m, int(size), oversample,
            threads, tiers, layout, dft,
        )
    for name, (seconds, _) in tiers.snapshot().items():  # one call per frame, all sizes together
        stages.add(name, seconds)
    return out


def group_sizes(
    txv: np.ndarray, rxv: np.ndarray, group: int, nearest: np.ndarray, turns_per_m: float
) -> np.ndarray:
    """
    Return the loops per group of each cell: ``group``, halved while the linear model fails.

    Within a group the grouped kernel takes each leg's length as linear in the loop index. It
    departs from that by at most the antennas' departure from a straight, even path plus the
    chord's error ``D^2 / (8 d)`` for their displacement ``D`` over the group at a cell's
    distance ``d`` (``nearest`` [m], the cell's distance from the frame origin less the antennas'
    reach). ``txv``, ``rxv``: (loops, V, 3) antenna positions [m]. The longest group whose
    departure, in turns of phase, is within :data:`GROUP_TOLERANCE_TURNS` (a 0.1 dB loss at
    most); 1 (every loop apart, no model) where none is.
    """
    loops = len(txv)
    p = np.concatenate([txv, rxv], axis=1)
    d = np.maximum(np.asarray(nearest, np.float64), 0.01)
    sizes = np.ones(len(d), np.int64)
    left = np.ones(len(d), bool)
    size = group
    while size > 1 and left.any():
        full = loops // size * size
        parts = [p[:full].reshape(loops // size, size, *p.shape[1:])] if full else []
        if full < loops:
            parts.append(p[None, full:])
        off, shift = (max(v) for v in zip(*(off_line(q) for q in parts)))
        ok = left & (turns_per_m * (off + shift**2 / (8.0 * d)) <= GROUP_TOLERANCE_TURNS)
        sizes[ok] = size
        left &= ~ok
        size //= 2
    return sizes


def off_line(p: np.ndarray) -> tuple[float, float]:
    """
    Return how far antennas leave the straight line between the ends of each segment [m].

    ``p``: (segments, points, ..., 3) positions, the points taken evenly along the line. Returns
    the largest distance of a point from its place on the line and the largest end-to-end
    displacement.
    """
    n = p.shape[1]
    if n < 2:
        return 0.0, 0.0
    frac = (np.arange(n) / (n - 1)).reshape((1, n) + (1,) * (p.ndim - 2))
    line = p[:, :1] + frac * (p[:, -1:] - p[:, :1])
    return (
        float(np.linalg.norm(p - line, axis=-1).max()),
        float(np.linalg.norm(p[:, -1] - p[:, 0], axis=-1).max()),
    )


def _grouped(
    spec, txv, rxv, cells, r, reach, inv_bin, turns_per_m, group, oversample, threads, stages,
    layout, dft,
) -> np.ndarray:
    """Back-project ``cells`` with groups of ``group`` loops (:func:`backproject_grouped`)."""
    dll = _loaded()
    loops, n_v = txv.shape[:2]
    n_k = spec.shape[1]
    starts = np.arange(0, loops, group, dtype=np.int32)
    lens = np.minimum(group, loops - starts).astype(np.int32)
    n_g = len(starts)
    last = starts + lens - 1
    inv_span = np.where(lens > 1, 1.0 / np.maximum(lens - 1, 1), 0.0)
    ends = np.stack([txv[starts], rxv[starts], txv[last], rxv[last]], axis=2)  # (G, V, 4, 3)
    ends = np.ascontiguousarray(ends.transpose(1, 0, 2, 3), np.float32)  # (V, G, 4, 3)
    # Doppler grid: |delta| per loop is at most the antennas' mean displacement per loop
    step = 0.5 * (
        np.linalg.norm(txv[last] - txv[starts], axis=-1)
        + np.linalg.norm(rxv[last] - rxv[starts], axis=-1)
    )
    nu_max = float((step * inv_span[:, None]).max()) * turns_per_m
    # (not reduced modulo one turn: the centred DFT changes sign over one turn when the group is
    # even)
    n_fft = oversample * group
    dnu = 1.0 / n_fft
    n0 = int(np.ceil(nu_max / dnu)) + 2  # the grid: nu_i = (i - n0) dnu, whole steps of dnu
    nu0 = -n0 * dnu
    n_nu = -(-(2 * n0 + 2) // 8) * 8  # a multiple of 8: the DFT's vector blocks
    if n_nu > MAX_NU:
        raise ValueError(
            f'grouped back-projection: {n_nu} Doppler points (at most {MAX_NU}); '
            'lower doppler_oversample or group_loops'
        )
    nus = nu0 + dnu * np.arange(n_nu)
    # range band of the bins any cell can read
    k_lo = int(max(0, np.floor((r.min() - reach) * inv_bin) - 1))
    k_hi = int(min(n_k - 1, np.ceil((r.max() + reach) * inv_bin) + 2))
    n_kb = max(2, k_hi - k_lo + 1)
    x = _scratch((n_v * n_g, n_kb, n_nu, 2))
    with stages.stage('group_dft'):
        args = (spec, n_v, n_k, starts, lens, n_g, group, n_fft, n0, nus, k_lo, n_kb, x)
        if dft == 'direct' or (dft == 'auto' and group < FFT_MIN_GROUP) or not _group_fft(
            *args, threads
        ):
            if dft == 'fft':
                raise ValueError(
                    f'grouped back-projection: no slow-time FFT of {n_fft} points in this build '
                    '(a power of two, 8-1024, with AVX2)'
                )
            _group_dft(*args, threads)
    span = np.ascontiguousarray(inv_span, np.float32)
    # the group ends as loops of their own: (2 G, V) positions, for the slot interpolation's bound
    _, slots, n_rx = channel_layout(
        np.concatenate([txv[starts], txv[last]]).reshape(-1, 3),
        np.concatenate([rxv[starts], rxv[last]]).reshape(-1, 3),
        layout,
        float(r.min()) if len(r) else 1.0,
    )
    if slots * n_rx > n_v or n_v % (slots * n_rx):
        slots, n_rx = 1, 1
    with stages.stage('kernel'):
        return _over_cells(
            cells,
            r,
            threads,
            lambda q, a, b, out: dll.rpm_backproject_grouped(
                x.ctypes.data,
                n_v * n_g,
                n_g,
                n_kb,
                n_nu,
                slots,
                n_rx,
                ends.ctypes.data,
                span.ctypes.data,
                q,
                a,
                b,
                inv_bin,
                turns_per_m,
                float(k_lo),
                nu0,
                1.0 / dnu,
                out,
            ),
        )


def _group_dft(
    spec, n_v, n_k, starts, lens, n_g, group, n_fft, n0, nus, k_lo, n_kb, x, threads
) -> None:
    """Tabulate the groups' centred slow-time DFT into ``x`` by direct sums (rpm_group_dft)."""
    centred = np.arange(group)[None, :] - 0.5 * (lens[:, None] - 1)  # (G groups, group)
    w = np.exp(-2j * np.pi * centred[:, :, None] * nus)  # (G groups, group, n_nu)
    twiddle = np.ascontiguousarray(np.stack([w.real, w.imag], axis=2), np.float32)  # re, im apart
    _check_codes('slow-time DFT', _run_parts(
        _split(n_v * n_g, threads),
        lambda a, b: _loaded().rpm_group_dft(
            spec.ctypes.data, n_v, n_k, starts.ctypes.data, lens.ctypes.data, n_g, group,
            twiddle.ctypes.data, len(nus), k_lo, n_kb, a, b, x.ctypes.data,
        ),
    ))


def _group_fft(
    spec, n_v, n_k, starts, lens, n_g, group, n_fft, n0, nus, k_lo, n_kb, x, threads
) -> bool:
    """
    Tabulate the same table by an FFT of ``n_fft`` points over each group's loops.

    (rpm_group_fft; the grid ``nus`` on whole FFT bins, ``n0`` of them below zero.) Returns
    False where this build or the FFT's length cannot (the caller then sums directly).
    """
    from rpm_ros.sar.range_kernels import _twiddles

    if n_fft < 8 or n_fft & (n_fft - 1) or n_fft > 1024:
        return False
    # (G, n_nu) centring factors
    post = np.exp(1j * np.pi * (lens[:, None] - 1) * nus[None, :]).astype(np.complex64)
    tw = _twiddles(n_fft)
    codes = _run_parts(
        _split(n_v * n_g, threads),
        lambda a, b: _loaded().rpm_group_fft(
            spec.ctypes.data, n_v, n_k, starts.ctypes.data, lens.ctypes.data, n_g, n_fft,
            tw.ctypes.data, (-n0) % n_fft, post.ctypes.data, len(nus), k_lo, n_kb, a, b,
            x.ctypes.data,
        ),
    )
    return not any(codes)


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
