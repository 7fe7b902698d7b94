"""
The range FFT's kernels in C (``backproject.c``), split over threads.

:func:`range_fft` runs the whole range spectrum in one pass where it can; otherwise
:func:`range_prep` (mean, window, gain, padding) and :func:`rows_times` (the centring) run around a
library FFT (:func:`rpm_ros.radar.range_fft.range_spectrum`).
"""

from __future__ import annotations

import functools

import numpy as np
from rpm_ros.radar.capture import is_iq
from rpm_ros.sar.native import _loaded, _run_parts, _split


def _range_rows(chirps, window, out, row_gain, name: str):
    """
    Return ``chirps``, ``window`` and the row gains as the range kernels take them.

    With the samples per row in and out and the number of rows; raises ValueError naming
    ``name`` where ``out`` or the gains do not fit. ``chirps``: complex (..., N), or int16 I/Q
    pairs (..., N, 2) (:func:`is_iq`).
    """
    x = np.ascontiguousarray(chirps, np.int16 if is_iq(chirps) else np.complex64)
    w = np.ascontiguousarray(window, np.float32)
    g = (
        np.ones(1, np.float32)
        if row_gain is None
        else np.ascontiguousarray(row_gain, np.float32).ravel()
    )
    n, m = x.shape[-2 if is_iq(x) else -1], out.shape[-1]
    rows = x.size // (2 * n if is_iq(x) else n)
    if (
        out.dtype != np.complex64
        or not out.flags.c_contiguous
        or out.size != rows * m
        or m < n
        or w.size != n
    ):
        raise ValueError(
            f'{name}: out {out.shape} {out.dtype} does not hold {rows} rows of >= {n} '
            'complex64'
        )
    if g.size == 0 or rows % g.size:
        raise ValueError(f'{name}: {g.size} row gains do not divide {rows} rows')
    return x, w, g, n, m, rows


def range_prep(
    chirps: np.ndarray,
    window: np.ndarray,
    out: np.ndarray,
    threads: int = 1,
    row_gain: np.ndarray | None = None,
) -> None:
    """
    ``out[..., :N] = (chirps - mean) * window * gain``.

    ``out[..., N:] = 0`` (``backproject.c``, rpm_range_prep).

    ``chirps`` (..., N) and ``out`` (..., M >= N) complex64, ``out`` C-contiguous; ``window`` (N,)
    float32; ``row_gain`` (P,): row ``r`` (of the rows ``chirps`` flattens to) is scaled by
    ``row_gain[r % P]``.
    """
    dll = _loaded()
    x, w, g, n, m, rows = _range_rows(chirps, window, out, row_gain, 'range_prep')
    _run_parts(
        _split(rows, threads),
        lambda a, b: dll.rpm_range_prep(
            x.ctypes.data, a, b, n, m, w.ctypes.data, g.ctypes.data, g.size, out.ctypes.data
        ),
    )


def range_fft(
    chirps: np.ndarray,
    window: np.ndarray,
    ramp: np.ndarray,
    out: np.ndarray,
    threads: int = 1,
    row_gain: np.ndarray | None = None,
) -> bool:
    """
    :func:`range_prep`, the FFT of each row and :func:`rows_times` by ``ramp`` in one pass.

    (``backproject.c``, rpm_range_fft: eight rows at a time). ``chirps`` complex, or int16 I/Q
    pairs as recorded (converted row by row). Returns False, with ``out`` untouched, where this
    build or the row length cannot (``out``'s rows a power of two from 8 to 1024 samples,
    ``chirps``' a multiple of 4, AVX2): then take the three steps apart.
    """
    dll = _loaded()
    x, w, g, n, m, rows = _range_rows(chirps, window, out, row_gain, 'range_fft')
    tw, r = _twiddles(m), np.ascontiguousarray(ramp, np.complex64)
    if r.size != m:
        raise ValueError(f'range_fft: a ramp of {r.size} values for rows of {m} samples')
    codes = _run_parts(
        _split(rows, threads, 8),
        lambda a, b: dll.rpm_range_fft(
            x.ctypes.data, int(is_iq(x)), a, b, n, m, w.ctypes.data, g.ctypes.data, g.size,
            tw.ctypes.data, r.ctypes.data, out.ctypes.data,
        ),
    )
    return not any(codes)


@functools.lru_cache(maxsize=8)
def _twiddles(m: int) -> np.ndarray:
    """``exp(-j 2 pi k / m)`` for k < m / 2, complex64 (rpm_range_fft's butterflies)."""
    return np.exp(-2j * np.pi * np.arange(m // 2) / m).astype(np.complex64)


def rows_times(x: np.ndarray, ramp: np.ndarray, threads: int = 1) -> None:
    """
    ``x *= ramp`` in place over the last axis (``backproject.c``, rpm_rows_times).

    complex64, contiguous.
    """
    dll = _loaded()
    r = np.ascontiguousarray(ramp, np.complex64)
    m = x.shape[-1]
    if x.dtype != np.complex64 or not x.flags.c_contiguous or r.size != m:
        raise ValueError(f'rows_times: x {x.shape} {x.dtype} and ramp {r.shape} do not match')
    _run_parts(
        _split(x.size // m, threads),
        lambda a, b: dll.rpm_rows_times(x.ctypes.data, a, b, m, r.ctypes.data),
    )
