"""
Range spectrum of each chirp (docs/method.md).

Remove the sample mean, apply a Hann window, FFT zero-padded by an
upsampling factor. With ``centred=True`` the spectrum is referred to the
middle of the ADC window (a fixed phase ramp over bins), so that neighbouring
bins of an off-bin tone are in phase and linear interpolation between bins
does not null a target that falls mid-bin; the back-projection phase must
then use :attr:`ChirpProfile.centre_sample_freq`.

This module owns the range FFT: :func:`range_spectrum` runs it in C where the kernels are built
(``rpm_ros/native/range_fft.c``, wrapped by :func:`range_fft`, :func:`range_prep` and
:func:`rows_times` below), else in numpy (:func:`range_spectrum_numpy`, the same arithmetic).
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np
from rpm_ros import native
from rpm_ros.native import loaded, run_parts, split
from rpm_ros.radar.capture import complex_from_iq, is_iq
from rpm_ros.radar.chip_frame import ChipFrame
from rpm_ros.radar.profile import ChirpProfile
import scipy.fft


def range_spectrum(
    chirps: np.ndarray,
    upsample: int = 1,
    centred: bool = True,
    workers: int = 2,
    out: np.ndarray | None = None,
    row_gain: np.ndarray | None = None,
    bins: int | None = None,
) -> np.ndarray:
    """
    Range FFT over the last axis (samples); returns (..., bins) complex64.

    ``bins``: the first bins of the ``N * upsample`` kept (all by default); a back-projection
    reads none past the farthest cell in view (:meth:`rpm_ros.sar.sar_map.SarMap.bins_needed`),
    and the ones past it are neither centred nor written.

    Normalised by the window's sum, so a tone of amplitude ``a`` [ADC counts]
    peaks at ``a``: spectrum values are in ADC counts of an equivalent tone.
    ``out``: a complex64 array of the result's shape to compute into (and
    return), saving a fresh 50 MB per full frame; otherwise a new one. Where
    the C kernels are built the whole of it runs in C in one pass, sixteen
    chirps at a time (:func:`range_fft`: radix-2 butterflies on vectors that
    hold a sample of sixteen chirps, eight without AVX-512), for rows of a
    power of two from 8 to 1024 samples; other lengths take the mean, window,
    padding and centring in C around scipy's FFT; without the C kernels all
    of it runs in numpy (:func:`range_spectrum_numpy`, the same arithmetic).
    ``row_gain``: one gain per chirp-channel of a loop, shaped like the axes
    just before the samples (slots, rx for the aperture taper), the same for
    every loop. ``chirps`` may also be int16 I/Q pairs (..., N, 2) as
    recorded: the one C pass converts each row as it reads it (half the
    memory a complex64 copy takes), or a :class:`ChipFrame`, read where the
    chips recorded it (:func:`range_fft_chips`; elsewhere its copy).
    """
    iq = is_iq(chirps)
    n = chirps.shape[-2 if iq else -1]
    m = n * upsample
    bins = m if bins is None else int(bins)
    if not 1 <= bins <= m:
        raise ValueError(f'range_spectrum: {bins} bins kept of {m} (expected 1 to {m})')
    shape = chirps.shape[: -2 if iq else -1] + (bins,)
    if (
        out is None
        or out.shape != shape
        or out.dtype != np.complex64
        or not out.flags.c_contiguous
    ):
        out = np.empty(shape, np.complex64)
    ramp = centring_ramp(n, upsample) if centred else np.ones(m, np.complex64)
    window = scaled_window(n)
    if isinstance(chirps, ChipFrame):
        if native.available() and range_fft_chips(
            chirps, window, ramp, out, threads=workers, row_gain=row_gain
        ):
            return out
        chirps = chirps.iq()
    if not native.available():
        out[...] = range_spectrum_numpy(
            complex_from_iq(chirps) if iq else chirps, upsample, centred, workers, row_gain
        )[..., :bins]
        return out
    if range_fft(chirps, window, ramp, out, threads=workers, row_gain=row_gain):
        return out
    if iq:
        chirps = complex_from_iq(chirps)
    full = out if bins == m else np.empty(shape[:-1] + (m,), np.complex64)
    range_prep(chirps, window, full, threads=workers, row_gain=row_gain)
    spec = scipy.fft.fft(full, axis=-1, workers=workers, overwrite_x=True)
    if not np.shares_memory(spec, full):
        full[...] = spec
    if centred:
        rows_times(full, ramp, threads=workers)
    if full is not out:
        out[...] = full[..., :bins]
    return out


def range_spectrum_numpy(
    chirps: np.ndarray,
    upsample: int = 1,
    centred: bool = True,
    workers: int = 2,
    row_gain: np.ndarray | None = None,
) -> np.ndarray:
    """
    :func:`range_spectrum` in numpy.

    Remove the mean, window (and row gain), zero-pad, FFT, centre.
    """
    n = chirps.shape[-1]
    padded = np.zeros(chirps.shape[:-1] + (n * upsample,), np.complex64)
    x = padded[..., :n]  # in place: the mean removed, windowed, zero-padded
    x[...] = chirps
    x -= x.mean(axis=-1, keepdims=True)
    x *= scaled_window(n)
    if row_gain is not None:
        x *= np.asarray(row_gain, np.float32)[..., None]
    spec = scipy.fft.fft(padded, axis=-1, workers=workers, overwrite_x=True)
    if centred:
        spec *= centring_ramp(n, upsample)
    return spec.astype(np.complex64, copy=False)


@functools.lru_cache(maxsize=8)
def scaled_window(num_samples: int) -> np.ndarray:
    """Return the Hann window divided by its sum (float32, read-only)."""
    window = np.hanning(num_samples).astype(np.float32)
    window /= window.sum()
    window.setflags(write=False)
    return window


@functools.lru_cache(maxsize=8)
def centring_ramp(num_samples: int, upsample: int = 1) -> np.ndarray:
    """Phase ramp ``exp(+j 2 pi k (N-1) / (2 N up))`` moving the time origin to mid-window."""
    k = np.arange(num_samples * upsample)
    ramp = np.exp(2j * np.pi * k * (num_samples - 1) / (2.0 * num_samples * upsample)).astype(
        np.complex64
    )
    ramp.setflags(write=False)
    return ramp


def bin_ranges(profile: ChirpProfile, upsample: int = 1) -> np.ndarray:
    """Range of every FFT bin [m] (complex sampling: all bins are positive ranges)."""
    return np.arange(profile.num_samples * upsample) * profile.range_bin_spacing(upsample)


def range_to_bin(profile: ChirpProfile, distance: np.ndarray | float, upsample: int = 1):
    """Fractional bin of a half two-way path ``d`` [m]: ``2 B d / c`` times ``upsample``."""
    return np.asarray(distance) / profile.range_bin_spacing(upsample)


def _range_rows(chirps, window, out, row_gain, name: str):
    """
    Return ``chirps``, ``window`` and the row gains as the range kernels take them.

    With the samples per row in and out (``out``'s rows) and the number of rows; raises
    ValueError naming ``name`` where ``out`` or the gains do not fit. ``chirps``: complex
    (..., N), or int16 I/Q pairs (..., N, 2) (:func:`is_iq`).
    """
    x = np.ascontiguousarray(chirps, np.int16 if is_iq(chirps) else np.complex64)
    n = x.shape[-2 if is_iq(x) else -1]
    rows = x.size // (2 * n if is_iq(x) else n)
    return (x, *_window_and_gains(window, row_gain, n, rows, out, name), n, out.shape[-1], rows)


def _window_and_gains(window, row_gain, n: int, rows: int, out, name: str):
    """Return the window and the row gains as float32 arrays, checked against ``rows`` x ``n``."""
    w = np.ascontiguousarray(window, np.float32)
    g = (
        np.ones(1, np.float32)
        if row_gain is None
        else np.ascontiguousarray(row_gain, np.float32).ravel()
    )
    if (
        out.dtype != np.complex64
        or not out.flags.c_contiguous
        or out.size != rows * out.shape[-1]
        or w.size != n
    ):
        raise ValueError(
            f'{name}: out {out.shape} {out.dtype} does not hold {rows} rows of complex64 '
            f'(a window of {w.size} for {n} samples)'
        )
    if g.size == 0 or rows % g.size:
        raise ValueError(f'{name}: {g.size} row gains do not divide {rows} rows')
    return w, g


def range_prep(
    chirps: np.ndarray,
    window: np.ndarray,
    out: np.ndarray,
    threads: int = 1,
    row_gain: np.ndarray | None = None,
) -> None:
    """
    Set ``out[..., :N] = (chirps - mean) * window * gain`` and ``out[..., N:] = 0``.

    In C (``native/range_fft.c``, rpm_range_prep). ``chirps`` (..., N) and ``out`` (..., M >= N)
    complex64, ``out`` C-contiguous; ``window`` (N,) float32; ``row_gain`` (P,): row ``r`` (of
    the rows ``chirps`` flattens to) is scaled by ``row_gain[r % P]``.
    """
    dll = loaded()
    x, w, g, n, m, rows = _range_rows(chirps, window, out, row_gain, 'range_prep')
    if m < n:
        raise ValueError(f'range_prep: out rows of {m} do not hold {n} samples')
    run_parts(
        split(rows, threads),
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
    Run :func:`range_prep`, each row's FFT and :func:`rows_times` by ``ramp`` in one C pass.

    ``native/range_fft.c``, rpm_range_fft, sixteen rows at a time (AVX-512) or eight (AVX2).
    ``chirps`` complex, or int16 I/Q pairs as recorded (converted row by row). The FFT has
    ``ramp``'s length; ``out``'s rows keep its first bins (all of them, or a multiple of 4).
    Returns False, with ``out`` untouched, where this build or the row length cannot (the FFT a
    power of two from 8 to 1024 samples, ``chirps``' a multiple of 4, AVX2): then take the three
    steps apart.
    """
    x, w, g, n, _, rows = _range_rows(chirps, window, out, row_gain, 'range_fft')
    return _one_pass(
        loaded().rpm_range_fft, (x.ctypes.data, int(is_iq(x))), rows, n, w, g, ramp, out, threads,
        'range_fft',
    )


def range_fft_chips(
    frame: ChipFrame,
    window: np.ndarray,
    ramp: np.ndarray,
    out: np.ndarray,
    threads: int = 1,
    row_gain: np.ndarray | None = None,
) -> bool:
    """
    Run :func:`range_fft` on a frame where its chips recorded it, without copying it out.

    ``native/range_fft.c``, rpm_range_fft_chips: a block of sixteen rows (AVX-512; eight with
    AVX2) is one chirp's RX of four chips (two), whose samples each chip holds side by side, so
    each sample of the block is one 16-byte load per chip; the spectrum is :func:`range_fft`'s
    of :meth:`ChipFrame.iq`, bit for bit. Returns False, ``out`` untouched, where it cannot
    (AVX2, and a whole number of blocks per chirp: four chips, or two with AVX2): then take
    :func:`range_fft` of the copy.
    """
    chips = frame.chips
    if not all(c.flags.c_contiguous for c in chips):
        return False
    loops, slots, rx, n, _ = frame.shape
    rows = loops * slots * rx
    w, g = _window_and_gains(window, row_gain, n, rows, out, 'range_fft_chips')
    ptrs = (ctypes.c_void_p * len(chips))(*(c.ctypes.data for c in chips))
    return _one_pass(
        loaded().rpm_range_fft_chips, (ptrs, len(chips)), rows, n, w, g, ramp, out, threads,
        'range_fft_chips',
    )


def _one_pass(kernel, source: tuple, rows: int, n: int, w, g, ramp, out, threads: int, name: str):
    """
    Run a one-pass range FFT ``kernel`` over ``rows`` rows of ``n`` samples; False where it cannot.

    ``source``: the kernel's first two arguments (what it reads); the FFT has ``ramp``'s length,
    ``out``'s rows keep its first bins; the rows split over ``threads`` in whole blocks.
    """
    r = np.ascontiguousarray(ramp, np.complex64)
    keep, m = out.shape[-1], r.size
    if keep > m:
        raise ValueError(f'{name}: rows of {keep} bins out of an FFT of {m} (the ramp)')
    tw = twiddles(m)
    codes = run_parts(
        split(rows, threads, block_rows(loaded())),
        lambda a, b: kernel(
            *source, a, b, n, m, keep, w.ctypes.data, g.ctypes.data, g.size, tw.ctypes.data,
            r.ctypes.data, out.ctypes.data,
        ),
    )
    return not any(codes)


@functools.lru_cache(maxsize=4)
def block_rows(dll) -> int:
    """Return the rows a block of ``dll``'s rpm_range_fft takes: 16 (AVX-512), 8 (AVX2), or 1."""
    return max(int(dll.rpm_range_fft_block()), 1)


@functools.lru_cache(maxsize=8)
def twiddles(m: int) -> np.ndarray:
    """Return ``exp(-j 2 pi k / m)`` for k < m / 2, complex64 (the C FFTs' butterflies)."""
    return np.exp(-2j * np.pi * np.arange(m // 2) / m).astype(np.complex64)


def rows_times(x: np.ndarray, ramp: np.ndarray, threads: int = 1) -> None:
    """Multiply ``x`` (complex64, contiguous) by ``ramp`` in place over its last axis, in C."""
    dll = loaded()
    r = np.ascontiguousarray(ramp, np.complex64)
    m = x.shape[-1]
    if x.dtype != np.complex64 or not x.flags.c_contiguous or r.size != m:
        raise ValueError(f'rows_times: x {x.shape} {x.dtype} and ramp {r.shape} do not match')
    run_parts(
        split(x.size // m, threads),
        lambda a, b: dll.rpm_rows_times(x.ctypes.data, a, b, m, r.ctypes.data),
    )
