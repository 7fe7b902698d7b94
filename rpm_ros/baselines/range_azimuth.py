"""
Range-azimuth (RA) imaging per frame.

The imaging the ``ra`` and ``ra-paper`` methods share (:mod:`rpm_ros.methods.ra`,
:mod:`rpm_ros.methods.ra_paper`).

Per frame: range FFT of every chirp, the 86 unique elevation-0 virtual
channels in azimuth order, a Hann window across them, a 256-point angle
FFT, and the mean amplitude over chirp loops: a polar image (range bin x
angle bin). The occupancy update looks each traversed cell up in that image
(nearest range bin, nearest angle bin); no SAR, so no focus delay.

Angle convention: virtual element ``n`` sits at ``y = (c - n) lambda/2``; a
target at azimuth ``theta`` (positive to the left) is nearer to low-``n``
elements, and since the phase grows with the path, it advances by
``+pi sin(theta)`` per element and lands in angle bin ``k = N sin(theta)/2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.radar.antenna import unique_azimuth_channels
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.range_fft import range_spectrum
import scipy.fft


ANGLE_BINS = 256


@dataclass(frozen=True)
class PolarImage:
    """Mean amplitude (range bins, angle bins) [ADC counts]; ``sin_theta`` of each angle bin."""

    amplitude: np.ndarray
    range_bin: float  # [m]
    sin_theta: np.ndarray

    def lookup(self, r: np.ndarray, sin_theta: np.ndarray) -> np.ndarray:
        """Amplitude at ranges ``r`` [m] and azimuth sines (nearest bins); 0 outside the image."""
        k = np.rint(np.asarray(r) / self.range_bin).astype(int)
        a = np.rint(np.asarray(sin_theta) * ANGLE_BINS / 2).astype(int) % ANGLE_BINS
        ok = (k >= 0) & (k < self.amplitude.shape[0]) & (np.abs(sin_theta) <= 1.0)
        out = np.zeros(np.shape(r))
        out[ok] = self.amplitude[k[ok], a[ok]]
        return out


def range_azimuth(
    frame: np.ndarray,
    profile: ChirpProfile,
    rx_raw: np.ndarray | None = None,
    channels: tuple[np.ndarray, np.ndarray] | None = None,
) -> PolarImage:
    """
    Return the polar image of one frame (loops, slots, rx, samples).

    ``rx_raw``: raw RX ids of the frame's RX axis. ``channels``: (TX slots, raw RX) of the
    azimuth positions in order; where None, :func:`~rpm_ros.radar.antenna.unique_azimuth_channels`.
    """
    slots, rxs = unique_azimuth_channels()[:2] if channels is None else channels
    rx_raw = np.arange(frame.shape[2]) if rx_raw is None else np.asarray(rx_raw)
    pos = {int(r): i for i, r in enumerate(rx_raw)}
    keep = np.array([r in pos and s < frame.shape[1] for s, r in zip(slots, rxs)])
    spec = range_spectrum(frame)  # (L, S, R, K)
    channels = spec[:, slots[keep], [pos[int(r)] for r in rxs[keep]]]  # (L, V, K)
    window = np.hanning(len(channels[0])).astype(np.float32)
    beams = scipy.fft.fft(channels * window[None, :, None], n=ANGLE_BINS, axis=1, workers=2)
    amp = np.abs(beams).mean(axis=0).T / window.sum()  # (K, angle)
    k = np.arange(ANGLE_BINS)
    k = np.where(k >= ANGLE_BINS // 2, k - ANGLE_BINS, k)
    return PolarImage(amp, profile.range_resolution, 2.0 * k / ANGLE_BINS)


def local_polar(radar_T_world: np.ndarray, ix, iy, resolution: float, height: float):
    """
    Return where the centres of cells (ix, iy) lie for a radar: range [m], azimuth sine, in front.

    ``radar_T_world`` (4x4), the inverse of the radar's pose; the cells at ``height`` [m].
    """
    world = np.stack(
        [(ix + 0.5) * resolution, (iy + 0.5) * resolution, np.full(np.shape(ix), height)], -1
    )
    local = world @ radar_T_world[:3, :3].T + radar_T_world[:3, 3]
    r = np.hypot(local[..., 0], local[..., 1])
    return r, local[..., 1] / np.maximum(r, 1e-9), local[..., 0] > 0
