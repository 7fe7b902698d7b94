"""
Range spectrum of each chirp (docs/method.md).

Remove the sample mean, apply a Hann window, FFT zero-padded by an
upsampling factor. With ``centred=True`` the spectrum is referred to the
middle of the ADC window (a fixed phase ramp over bins), so that neighbouring
bins of an off-bin tone are in phase and linear interpolation between bins
does not null a target that falls mid-bin; the back-projection phase must
then use :attr:`ChirpProfile.centre_sample_freq`.
"""

from __future__ import annotations

import functools

import numpy as np
from rpm_ros.radar.profile import ChirpProfile
import scipy.fft


def range_spectrum(
    chirps: np.ndarray,
    upsample: int = 1,
    centred: bool = True,
    workers: int = 2,
    out: np.ndarray | None = None,
    row_gain: np.ndarray | None = None,
) -> np.ndarray:
    """
    Range FFT over the last axis (samples); returns (..., N * upsample) complex64.

    Normalised by the window's sum, so a tone of amplitude ``a`` [ADC counts]
    peaks at ``a``: spectrum values are in ADC counts of an equivalent tone.
    ``out``: a complex64 array of the result's shape to compute into (and
    return), saving a fresh 50 MB per full frame; otherwise a new one. Where
    the C kernels are built the whole of it runs in C in one pass, eight
    chirps at a time (``sar/backproject.c``, rpm_range_fft: radix-2
    butterflies on vectors that hold a sample of eight chirps), for rows of a
    power of two from 8 to 1024 samples; other lengths take the mean, window,
    padding and centring in C around scipy's FFT; without the C kernels all
    of it runs in numpy (:func:`range_spectrum_numpy`, the same arithmetic).
    ``row_gain``: one gain per chirp-channel of a loop, shaped like the axes
    just before the samples (slots, rx for the aperture taper), the same for
    every loop. ``chirps`` may also be int16 I/Q pairs (..., N, 2) as
    recorded: the one C pass converts each row as it reads it (half the
    memory a complex64 copy takes).
    """
    from rpm_ros.radar.capture import complex_from_iq, is_iq
    from rpm_ros.sar import native, range_kernels

    iq = is_iq(chirps)
    n = chirps.shape[-2 if iq else -1]
    shape = chirps.shape[: -2 if iq else -1] + (n * upsample,)
    if (
        out is None
        or out.shape != shape
        or out.dtype != np.complex64
        or not out.flags.c_contiguous
    ):
        out = np.empty(shape, np.complex64)
    if not native.available():
        out[...] = range_spectrum_numpy(
            complex_from_iq(chirps) if iq else chirps, upsample, centred, workers, row_gain
        )
        return out
    ramp = centring_ramp(n, upsample) if centred else np.ones(n * upsample, np.complex64)
    window = scaled_window(n)
    if range_kernels.range_fft(chirps, window, ramp, out, threads=workers, row_gain=row_gain):
        return out
    if iq:
        chirps = complex_from_iq(chirps)
    range_kernels.range_prep(chirps, window, out, threads=workers, row_gain=row_gain)
    spec = scipy.fft.fft(out, axis=-1, workers=workers, overwrite_x=True)
    if not np.shares_memory(spec, out):
        out[...] = spec
    if centred:
        range_kernels.rows_times(out, ramp, threads=workers)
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
