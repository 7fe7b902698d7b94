"""
The CFAR baseline's point cloud of one frame (docs/method.md).

Range FFT, Doppler FFT over chirp loops, CASO-CFAR on the non-coherent sum,
then for each detection: TDM-MIMO Doppler phase correction, azimuth from the
86-element elevation-0 array (256-point FFT, peak search), elevation from
all 192 channels, a point (x, y, z, snr, doppler) in the radar frame; points
whose Doppler disagrees with the ego-motion are moving (or ghosts) and are
dropped, and so are points outside the height band.

Conventions (the same as the simulator's and the back-projection's): the
phase of a channel grows with its path, so a virtual element at azimuth
index ``n`` and elevation index ``e`` (half-wavelength units, see
``radar.antenna``) sees a far target in direction ``(ux, uy, uz)`` with phase
``pi (n uy + e uz) * (2 h / lambda)``; a target receding at ``v`` advances the
phase by ``4 pi v T_loop / lambda`` per loop and lands in a positive Doppler
bin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.baselines.cfar import caso_threshold, CfarConfig, detect
from rpm_ros.radar.antenna import (
    HALF_WAVELENGTH,
    unique_azimuth_channels,
    virtual_azimuth_index,
    virtual_elevation_index,
)
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
from rpm_ros.radar.range_fft import range_spectrum
import scipy.fft


ANGLE_BINS = 256
ELEVATION_STEPS = 121  # grid over the elevation direction cosine uz in [-0.6, 0.6]


@dataclass(frozen=True)
class PointCloud:
    """
    Points in the radar frame.

    ``xyz`` (n, 3) [m], ``snr`` (n,) [dB], ``doppler`` (n,) [m/s, + receding].
    """

    xyz: np.ndarray
    snr: np.ndarray
    doppler: np.ndarray

    def __len__(self) -> int:
        return len(self.snr)

    def mask(self, keep: np.ndarray) -> 'PointCloud':
        """Return the points where ``keep`` is true."""
        return PointCloud(self.xyz[keep], self.snr[keep], self.doppler[keep])


def wavelength(profile: ChirpProfile) -> float:
    """Carrier wavelength [m] at the middle of the ADC window."""
    return SPEED_OF_LIGHT / profile.centre_sample_freq


def doppler_bin_velocity(profile: ChirpProfile) -> float:
    """Radial velocity of one Doppler bin [m/s]: ``lambda / (2 L T_loop)``."""
    loop_period = profile.n_tx_slots * profile.chirp_interval
    return wavelength(profile) / (2.0 * profile.num_loops * loop_period)


def range_doppler(spectrum: np.ndarray) -> np.ndarray:
    """
    Return the Doppler FFT over the loop axis of a range spectrum (loops, ...), in FFT bin order.

    The window is a Hann window divided by its sum. Under 4 loops it is rectangular: the
    symmetric Hann of 2 loops is all zeros, and that of 3 keeps only the middle loop.
    """
    n = spectrum.shape[0]
    window = np.hanning(n).astype(np.float32) if n >= 4 else np.ones(n, np.float32)
    shape = (-1,) + (1,) * (spectrum.ndim - 1)
    return scipy.fft.fft(spectrum * (window / window.sum()).reshape(shape), axis=0, workers=2)


def signed_bins(n: int) -> np.ndarray:
    """FFT bin numbers as signed frequencies: 0, 1, .., n/2 - 1, -n/2, .., -1."""
    k = np.arange(n)
    return np.where(k >= n // 2, k - n, k)


def frame_point_cloud(
    frame: np.ndarray,
    profile: ChirpProfile,
    rx_raw: np.ndarray,
    radar_velocity: np.ndarray,
    config: CfarConfig,
) -> PointCloud:
    """
    Static-world points of one frame (loops, slots, rx, samples).

    ``radar_velocity`` (3,) [m/s], radar frame.
    """
    cube = range_doppler(range_spectrum(frame))  # (D, S, R, K)
    power_db = 10.0 * np.log10(np.mean(np.abs(cube) ** 2, axis=(1, 2)) + 1e-12)  # (D, K)
    hits = detect(power_db, config)
    ranges = np.arange(power_db.shape[1]) * profile.range_bin_spacing()
    hits &= ((ranges >= config.min_range) & (ranges <= config.max_range))[None, :]
    dd, kk = np.nonzero(hits)
    if len(dd) == 0:
        return PointCloud(np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    noise = caso_threshold(
        power_db, config.range_guard, config.range_train, 0.0, wrap=False, axis=1
    )
    doppler_bin = signed_bins(cube.shape[0])[dd]
    channels = tdm_corrected(cube[dd, :, :, kk], doppler_bin, profile)  # (n, S, R)
    det, u = angles(channels, rx_raw, profile, config)
    cloud = PointCloud(
        ranges[kk[det], None] * u,
        (power_db - noise)[dd[det], kk[det]],
        doppler_bin[det] * doppler_bin_velocity(profile),
    )
    return cloud.mask(static(cloud, u, radar_velocity, profile, config) & in_band(cloud, config))


def tdm_corrected(
    channels: np.ndarray, doppler_bin: np.ndarray, profile: ChirpProfile
) -> np.ndarray:
    """
    Undo the phase a moving target adds between TDM slots.

    Slot ``s`` fires ``s`` chirp intervals late.

    ``channels`` (n, slots, rx) at Doppler bins ``doppler_bin`` (n,) of a
    ``num_loops``-point Doppler FFT.
    """
    per_slot = (
        2.0 * np.pi * doppler_bin / (profile.num_loops * profile.n_tx_slots)
    )  # [rad] per chirp interval
    slots = np.arange(channels.shape[1])
    return channels * np.exp(-1j * per_slot[:, None, None] * slots[None, :, None])


def angles(
    channels: np.ndarray, rx_raw: np.ndarray, profile: ChirpProfile, config: CfarConfig
) -> tuple[np.ndarray, np.ndarray]:
    """
    Direction unit vectors of each detection's azimuth peaks.

    Returns (index of the detection each direction belongs to, directions
    (m, 3) in the radar frame). Azimuth: peaks of a 256-point FFT over the
    86-element array (Hann); elevation: the direction cosine ``uz`` that best
    matches all channels once the azimuth phase is removed.
    """
    scale = wavelength(profile) / (2.0 * HALF_WAVELENGTH)  # uy per unit of (2 k / bins)
    slots, rxs, _ = unique_azimuth_channels()
    pos = {int(r): i for i, r in enumerate(rx_raw)}
    keep = np.array([r in pos and s < channels.shape[1] for s, r in zip(slots, rxs)])
    ula = channels[:, slots[keep], [pos[int(r)] for r in rxs[keep]]]  # (n, V)
    window = np.hanning(ula.shape[1])
    beams = np.abs(scipy.fft.fft(ula * window, n=ANGLE_BINS, axis=1))
    det, bins = _peaks(beams, config.max_angle_peaks, config.angle_peak_ratio)
    uy = 2.0 * signed_bins(ANGLE_BINS)[bins] / ANGLE_BINS * scale
    az = virtual_azimuth_index()[: channels.shape[1]][:, rx_raw].astype(float)  # (S, R)
    el = virtual_elevation_index()[: channels.shape[1]][:, rx_raw].astype(float)
    phase_unit = np.pi / scale  # [rad] per index per unit cosine
    flat = (channels[det] * np.exp(-1j * phase_unit * uy[:, None, None] * az[None])).reshape(
        len(det), -1
    )
    uz_grid = np.linspace(-0.6, 0.6, ELEVATION_STEPS)
    steer = np.exp(-1j * phase_unit * el.reshape(-1)[:, None] * uz_grid[None, :])  # (S R, grid)
    uz = uz_grid[np.argmax(np.abs(flat @ steer), axis=1)]
    ux = np.sqrt(np.maximum(1.0 - uy**2 - uz**2, 0.0))
    ok = uy**2 + uz**2 < 1.0
    return det[ok], np.stack([ux, uy, uz], axis=1)[ok]


def _peaks(beams: np.ndarray, most: int, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (row, bin) of each row's circular local maxima, strongest first.

    At most ``most`` per row, each at least ``ratio`` times the row's strongest.
    """
    local = (beams >= np.roll(beams, 1, axis=1)) & (beams > np.roll(beams, -1, axis=1))
    ranked = np.argsort(-np.where(local, beams, -np.inf), axis=1)[:, :most]
    value = np.take_along_axis(beams, ranked, axis=1)
    keep = np.take_along_axis(local, ranked, axis=1) & (value >= ratio * value[:, :1])
    rows = np.repeat(np.arange(len(beams))[:, None], ranked.shape[1], axis=1)
    return rows[keep], ranked[keep]


def static(
    cloud: PointCloud,
    u: np.ndarray,
    radar_velocity: np.ndarray,
    profile: ChirpProfile,
    config: CfarConfig,
) -> np.ndarray:
    """
    Return which points have the Doppler of a static world seen from the moving radar.

    The radar moves at ``radar_velocity`` [m/s]; a point in direction ``u`` should read the
    radial velocity ``-v . u``. The difference is taken modulo the unambiguous span, and the
    tolerance is never below half a Doppler bin.
    """
    step = doppler_bin_velocity(profile)
    span = step * profile.num_loops
    diff = cloud.doppler - (-(u @ np.asarray(radar_velocity, dtype=float)))
    diff = (diff + span / 2.0) % span - span / 2.0
    return np.abs(diff) <= max(config.doppler_tolerance, step / 2.0)


def in_band(cloud: PointCloud, config: CfarConfig) -> np.ndarray:
    """Points whose height relative to the radar lies in [z_min, z_max]."""
    return (cloud.xyz[:, 2] >= config.z_min) & (cloud.xyz[:, 2] <= config.z_max)
