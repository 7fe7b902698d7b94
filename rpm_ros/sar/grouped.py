"""
Grouped back-projection (``sar.backend: grouped``), the accelerated mode, on the C kernels.

The loops of each virtual channel in groups, each cell's group length from the chord bound
(:func:`group_sizes`); per group a slow-time table (``native/grouped.c``: ``rpm_group_dft`` by
direct sums, ``rpm_group_fft`` by an FFT) and one range-Doppler lookup per cell, channel and group
(``rpm_backproject_grouped``); the few cells that need groups shorter than the frame share one
table where that is less work (:func:`merge_short_groups`). Threads, scratch buffers and the exact
kernel's leg sharing come
from :mod:`rpm_ros.native` and :mod:`rpm_ros.sar.exact`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from rpm_ros.native import check_codes, loaded, run_parts, scratch, split
from rpm_ros.radar.range_fft import twiddles
from rpm_ros.sar.exact import cell_ranges, channel_layout, off_line_planes, over_cells, reach

MAX_NU = 1024  # Doppler points per group plane, MAX_NU in native/grouped.c
FFT_MIN_GROUP = 32  # loops per group from which the slow-time DFT is tabulated by an FFT
GROUP_TOLERANCE_TURNS = 1.0 / 16  # the grouped kernel's linear model of a leg, phase error [turns]
LOOKUP_CMACS = 2.5  # one lookup's work (native/grouped.c, about 20 flops) in complex multiply-adds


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
    Return the accelerated back-projection (``native/grouped.c``).

    As :func:`rpm_ros.sar.exact.backproject`, approximately.

    The chirp-channels must be ordered loop-major, ``(loops, V)`` with ``V`` virtual channels per
    loop. ``group``: loops per group (one range-Doppler lookup per cell, virtual channel and
    group); ``oversample``: slow-time DFT points per unit of ``1/group`` in Doppler [turns per
    loop]. ``stages``: a :class:`~rpm_ros.stage_times.StageTimes` that gets the slow-time DFT
    (``group_dft``) and the lookups (``kernel``) apart. ``layout``: (TX slots, RX) of a loop's
    virtual channels, as for :func:`~rpm_ros.sar.exact.backproject` (each leg computed once per
    slot and group end).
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
    n_c, n_k = spec.shape
    if n_c % loops:
        raise ValueError(f'{n_c} chirp-channels are not {loops} loops of equal size')
    n_v = n_c // loops
    txv, rxv = (np.asarray(a, np.float64).reshape(loops, n_v, 3) for a in (tx, rx))
    cells = np.ascontiguousarray(cells, np.float32)
    r = cell_ranges(cells)
    bound = reach(txv, rxv)
    sizes = group_sizes(txv, rxv, max(1, min(group, loops)), r - bound, turns_per_m)
    plans: dict[tuple, Plan] = {}  # each made once: merge_short_groups weighs those it keeps

    def plan(size: int, sel: np.ndarray) -> Plan:  # the groups of ``size`` loops for cells sel
        key = (size, r[sel].min(), r[sel].max())  # the band: the nearest and farthest cells
        if key not in plans:
            plans[key] = _plan(txv, rxv, *key[1:], bound, inv_bin, turns_per_m, size, oversample,
                               n_k)
        return plans[key]

    sizes = merge_short_groups(sizes, plan, n_v, dft)
    out = np.empty(len(cells), np.complex128)
    tiers = StageTimes()
    for size in np.unique(sizes)[::-1]:
        sel = np.flatnonzero(sizes == size)
        out[sel] = _grouped(
            spec, txv, rxv, cells[sel], r[sel], plan(int(size), sel), threads, tiers, layout, dft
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
    pc = np.ascontiguousarray(np.moveaxis(np.concatenate([txv, rxv], axis=1), -1, 0), np.float64)
    d = np.maximum(np.asarray(nearest, np.float64), 0.01)
    sizes = np.ones(len(d), np.int64)
    left = np.ones(len(d), bool)
    size = group
    while size > 1 and left.any():
        full = loops // size * size
        parts = [pc[:, :full].reshape(3, loops // size, size, *pc.shape[2:])] if full else []
        if full < loops:
            parts.append(pc[:, None, full:])
        off, shift = (max(v) for v in zip(*(off_line_planes(q) for q in parts)))
        ok = left & (turns_per_m * (off + shift**2 / (8.0 * d)) <= GROUP_TOLERANCE_TURNS)
        sizes[ok] = size
        left &= ~ok
        size //= 2
    return sizes


class Plan(NamedTuple):
    """One group length's groups, Doppler grid and range band (:func:`_plan`)."""

    group: int  # loops per group
    starts: np.ndarray  # (G,) int32 first loop of each group
    lens: np.ndarray  # (G,) int32 loops in each group
    inv_span: np.ndarray  # (G,) 1 / (len - 1), 0 for a group of one loop
    ends: np.ndarray  # (V, G, 4, 3) float32 tx, rx at each group's first and last loop [m]
    n_fft: int  # slow-time FFT points: oversample * group
    n0: int  # Doppler grid points below zero: nu_i = (i - n0) / n_fft [turns per loop]
    n_nu: int  # Doppler grid points
    k_lo: int  # first range bin of the band the cells read
    n_kb: int  # range bins in the band
    inv_bin: float  # range bins per metre
    turns_per_m: float  # phase turns per metre of bistatic range


def _plan(txv, rxv, r_min, r_max, bound, inv_bin, turns_per_m, group, oversample, n_k) -> Plan:
    """
    Return the groups of ``group`` loops for cells from ``r_min`` to ``r_max`` [m] away.

    The Doppler grid spans the antennas' largest displacement per loop; the range band, the bins
    the cells can read. Raises ValueError where the grid would pass :data:`MAX_NU` points.
    """
    loops = txv.shape[0]
    starts = np.arange(0, loops, group, dtype=np.int32)
    lens = np.minimum(group, loops - starts).astype(np.int32)
    last = starts + lens - 1
    inv_span = np.where(lens > 1, 1.0 / np.maximum(lens - 1, 1), 0.0)
    ends = np.stack([txv[starts], rxv[starts], txv[last], rxv[last]], axis=2)  # (G, V, 4, 3)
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
    n_nu = -(-(2 * n0 + 2) // 8) * 8  # a multiple of 8: the DFT's vector blocks
    if n_nu > MAX_NU:
        raise ValueError(
            f'grouped back-projection: {n_nu} Doppler points (at most {MAX_NU}); '
            'lower doppler_oversample or group_loops'
        )
    # range band of the bins any cell can read
    k_lo = int(max(0, np.floor((r_min - bound) * inv_bin) - 1))
    k_hi = int(min(n_k - 1, np.ceil((r_max + bound) * inv_bin) + 2))
    return Plan(
        group, starts, lens, inv_span,
        np.ascontiguousarray(ends.transpose(1, 0, 2, 3), np.float32),  # (V, G, 4, 3)
        n_fft, n0, n_nu, k_lo, max(2, k_hi - k_lo + 1), inv_bin, turns_per_m,
    )


def _fft_length_fits(n_fft: int) -> bool:
    """Return whether the slow-time FFT takes ``n_fft`` points: a power of two, 8 to 1024."""
    return 8 <= n_fft <= 1024 and not n_fft & (n_fft - 1)


def _uses_fft(plan: Plan, dft: str) -> bool:
    """Return whether ``plan``'s table is asked of the slow-time FFT (:func:`_group_fft`)."""
    fits = _fft_length_fits(plan.n_fft)
    return dft == 'fft' or (dft == 'auto' and plan.group >= FFT_MIN_GROUP and fits)


def work(plan: Plan, n_cells: int, n_v: int, dft: str) -> float:
    """
    Return the work of back-projecting ``n_cells`` through ``plan`` [complex multiply-adds].

    Its table, for ``n_v`` virtual channels, each group's band of bins (an FFT's
    ``1.5 n/2 log2 n`` a bin, or the direct sums' ``n_nu`` a loop), and :data:`LOOKUP_CMACS` per
    cell, channel and group.
    """
    n_g = len(plan.starts)
    if _uses_fft(plan, dft):
        per_bin = 0.75 * plan.n_fft * np.log2(plan.n_fft)
    else:
        per_bin = plan.n_nu * plan.group
    return n_v * n_g * plan.n_kb * per_bin + LOOKUP_CMACS * n_cells * n_v * n_g


def merge_short_groups(sizes: np.ndarray, plan, n_v: int, dft: str) -> np.ndarray:
    """
    Return ``sizes`` with every group length below the longest made the shortest, where cheaper.

    Each group length costs a table over its cells' band, whatever their number: the few hundred
    cells near the radar that need shorter groups than the frame (:func:`group_sizes`) cost more
    in their tables than in their lookups. One table at the shortest length any of them needs
    serves them all, every cell's group still within its bound, where :func:`work` says it is
    less work. ``plan(size, cells)``: the :class:`Plan` of those cells (indices) at that length.
    """
    lengths = np.unique(sizes)
    if len(lengths) < 3:  # one length, or the longest and one other: nothing to merge
        return sizes
    short = np.flatnonzero(sizes < lengths[-1])
    apart = sum(
        work(plan(int(s), sel), len(sel), n_v, dft)
        for s in lengths[:-1]
        for sel in [np.flatnonzero(sizes == s)]
    )
    if work(plan(int(lengths[0]), short), len(short), n_v, dft) >= apart:
        return sizes
    merged = sizes.copy()
    merged[short] = lengths[0]
    return merged


def _grouped(spec, txv, rxv, cells, r, plan: Plan, threads, stages, layout, dft) -> np.ndarray:
    """Back-project ``cells`` at ranges ``r`` [m] through ``plan`` (as backproject_grouped)."""
    dll = loaded()
    n_v = txv.shape[1]
    n_k = spec.shape[1]
    group, starts, lens, n_fft, n0, n_nu, k_lo, n_kb = (
        plan.group, plan.starts, plan.lens, plan.n_fft, plan.n0, plan.n_nu, plan.k_lo, plan.n_kb
    )
    n_g = len(starts)
    last = starts + lens - 1
    dnu = 1.0 / n_fft
    nu0 = -n0 * dnu
    nus = nu0 + dnu * np.arange(n_nu)
    x = scratch((n_v * n_g, n_kb, n_nu, 2))
    with stages.stage('group_dft'):
        args = (spec, n_v, n_k, starts, lens, n_g, group, n_fft, n0, nus, k_lo, n_kb, x)
        if not _uses_fft(plan, dft) or not _group_fft(*args, threads):
            if dft == 'fft':
                raise ValueError(
                    f'grouped back-projection: no slow-time FFT of {n_fft} points in this build '
                    '(a power of two, 8-1024, with AVX2)'
                )
            _group_dft(*args, threads)
    span = np.ascontiguousarray(plan.inv_span, np.float32)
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
        return over_cells(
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
                plan.ends.ctypes.data,
                span.ctypes.data,
                q,
                a,
                b,
                plan.inv_bin,
                plan.turns_per_m,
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
    check_codes('slow-time DFT', run_parts(
        split(n_v * n_g, threads),
        lambda a, b: loaded().rpm_group_dft(
            spec.ctypes.data, n_v, n_k, starts.ctypes.data, lens.ctypes.data, n_g, group,
            twiddle.ctypes.data, len(nus), k_lo, n_kb, a, b, x.ctypes.data,
        ),
    ))


def _group_fft(
    spec, n_v, n_k, starts, lens, n_g, group, n_fft, n0, nus, k_lo, n_kb, x, threads
) -> bool:
    """
    Tabulate the same table by an FFT of ``n_fft`` points over each group's loops (rpm_group_fft).

    The grid ``nus`` lies on whole FFT bins, ``n0`` of them below zero. Returns False where this
    build or the FFT's length cannot (the caller then sums directly).
    """
    if not _fft_length_fits(n_fft):
        return False
    # (G, n_nu) centring factors
    post = np.exp(1j * np.pi * (lens[:, None] - 1) * nus[None, :]).astype(np.complex64)
    tw = twiddles(n_fft)
    codes = run_parts(
        split(n_v * n_g, threads),
        lambda a, b: loaded().rpm_group_fft(
            spec.ctypes.data, n_v, n_k, starts.ctypes.data, lens.ctypes.data, n_g, n_fft,
            tw.ctypes.data, (-n0) % n_fft, post.ctypes.data, len(nus), k_lo, n_kb, a, b,
            x.ctypes.data,
        ),
    )
    return not any(codes)
