"""
The paper's CFAR point cloud, as its reference release makes it (rpl-cmu/rpm ``RadarPCProcCU``).

The method that maps it is :mod:`rpm_ros.methods.cfar_paper`; docs/method.md lists what is kept
and what departs. Per frame:

1. Range FFT of every chirp (the mean removed, ``sym_hanning``, divided by the FFT length) and a
   Doppler FFT over the loops (no window, divided by its length, shifted): the reference's units.
2. The statistic ``sum over all 192 channels of |x|^2, + 1`` (linear power) on a (range, Doppler)
   map; CASO-CFAR along range on the bins left after dropping the 10 nearest and the 20 farthest
   (8 training + 8 guard cells a side, the band's edge blocks repeated beyond its ends, linear
   factor ``K0 = 5``) and along Doppler (4 training, 0 guard, wrapping, ``K0 = 3``); a detection
   passes both.
3. Each detection's 192 channels: the TDM-MIMO Doppler phase undone, placed on the 86 x 7
   azimuth-elevation grid (the last pair in (permuted RX, TX slot) order at a shared position),
   a 256-point FFT along azimuth and one along elevation; TI's peak search on the azimuth
   spectrum of elevation row 0 (hysteresis 0.2 dB, peaks within 1 dB of the strongest), and for
   each peak the strongest elevation bin; at most 10 points per range-Doppler cell, within
   +-80 deg of azimuth and +-20 deg of elevation, at the bin-centre range.
4. Static points: a robust (Cauchy) least-squares fit of the radar's velocity to the points'
   Doppler, ``doppler = -v . u``; the points within 0.1 m/s of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.baselines.point_cloud import PointCloud, tdm_corrected, wavelength
from rpm_ros.baselines.ra_paper import reference_channel_order, sym_hanning
from rpm_ros.errors import ConfigError
from rpm_ros.radar.antenna import channels_by_position, HALF_WAVELENGTH
from rpm_ros.radar.profile import ChirpProfile
import scipy.fft

ANGLE_BINS = 256  # the reference's AFFT_SIZE, for azimuth and elevation
AZIMUTH_CELLS, ELEVATION_CELLS = 86, 7  # its virtual-array grid


@dataclass(frozen=True)
class CfarPaperConfig:
    """The reference's CFAR settings (``RadarPCProcCU``, ``CFAR_CASO``, ``sensor_pose.py``)."""

    range_train: int = 8  # training cells per side along range
    range_guard: int = 8
    range_k0: float = 5.0  # linear factor on the training cells' mean power
    doppler_train: int = 4
    doppler_guard: int = 0
    doppler_k0: float = 3.0
    discard_near: int = 10  # range bins dropped at the near end
    discard_far: int = 20  # and at the far end
    peak_gamma_db: float = 0.2  # TI's peak search: hysteresis [dB]
    sidelobe_db: float = 1.0  # azimuth peaks within this of the strongest [dB]
    points_per_cell: int = 10  # at most, per range-Doppler detection
    azimuth_fov_deg: float = 80.0  # +-, kept
    elevation_fov_deg: float = 20.0
    doppler_inlier: float = 0.1  # [m/s] static points: within this of the fitted velocity
    max_range: float = 10.0  # [m] OctoMap's sensor_model/max_range
    z_min: float = -0.5  # [m] pointcloud_min_z, in the odometry frame
    z_max: float = 0.5


def range_doppler_cube(frame: np.ndarray) -> np.ndarray:
    """
    Return the reference's range-Doppler cube of a frame (loops, slots, rx, samples).

    As (Doppler, slots, rx, range bins), the Doppler axis shifted (zero velocity in the middle),
    in the reference's units: ``sym_hanning`` range FFT over the next power of two, divided by
    its length; an unwindowed Doppler FFT over the loops' next power of two, divided by it.
    """
    n = frame.shape[-1]
    x = frame - frame.mean(axis=-1, keepdims=True)
    n_range = 1 << int(np.ceil(np.log2(n)))
    spec = scipy.fft.fft(x * sym_hanning(n), n_range, axis=-1, norm='forward', workers=2)
    n_doppler = 1 << int(np.ceil(np.log2(frame.shape[0])))
    cube = scipy.fft.fft(spec, n_doppler, axis=0, norm='forward', workers=2)
    return np.fft.fftshift(cube, axes=0).astype(np.complex64)


def statistic(cube: np.ndarray) -> np.ndarray:
    """Return ``sum |x|^2 + 1`` over the channels of a cube: (range bins, Doppler) [1]."""
    return (np.abs(cube) ** 2).sum(axis=(1, 2)).T + 1.0


def caso_detect(
    signal: np.ndarray, train: int, guard: int, k0: float, wrap: bool
) -> tuple[np.ndarray, np.ndarray]:
    """
    Return CASO-CFAR along axis 0: (detections, noise level), as the reference computes them.

    The noise level of a cell is the smaller mean of the ``train`` cells on either side beyond
    ``guard``; a detection exceeds ``k0`` times it. ``wrap``: periodic (Doppler); otherwise the
    first and last ``train + guard`` cells are repeated beyond the ends (the reference's range
    padding, ``concat(s[:pad], s, s[-pad:])``).
    """
    pad = train + guard
    if wrap:  # periodic, however short the axis (a few loops)
        padded = np.pad(signal, [(pad, pad)] + [(0, 0)] * (signal.ndim - 1), mode='wrap')
    elif len(signal) < pad:
        raise ConfigError(
            f'CFAR along {len(signal)} range bins needs at least train + guard = {pad}'
        )
    else:
        padded = np.concatenate([signal[:pad], signal, signal[-pad:]])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * pad + 1, axis=0)
    noise = np.minimum(windows[..., :train].mean(-1), windows[..., -train:].mean(-1))
    return signal > k0 * noise, noise


def detect(signal: np.ndarray, config: CfarPaperConfig) -> tuple[np.ndarray, np.ndarray]:
    """
    Return both passes' detections on a (range, Doppler) statistic, and the SNR of each cell.

    The range pass runs on the bins left by the range gate; the SNR is the statistic over the
    range pass's noise level (the gated bins: over 1).
    """
    near, far = config.discard_near, signal.shape[0] - config.discard_far
    by_range = np.zeros(signal.shape, bool)
    noise = np.ones(signal.shape)
    by_range[near:far], noise[near:far] = caso_detect(
        signal[near:far], config.range_train, config.range_guard, config.range_k0, wrap=False
    )
    by_doppler = caso_detect(
        signal.T, config.doppler_train, config.doppler_guard, config.doppler_k0, wrap=True
    )[0].T
    return by_range & by_doppler, signal / noise


def grid_channels() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the channel at each occupied grid position: (slots, raw rx, azimuth, elevation).

    The reference writes the channels' flat indices into its 86 x 7 grid in (permuted RX, TX
    slot) order, so the last pair at a shared position is the one kept.
    """
    return channels_by_position(reference_channel_order(), keep='last')


def ti_peaks(spectrum: np.ndarray, gamma: float, sidelobe_db: float) -> np.ndarray:
    """
    Return the peaks of a circular magnitude spectrum by TI's hysteresis search: bool mask.

    A peak is the maximum before the spectrum falls ``gamma`` times below it after a rise of
    ``gamma`` over its minimum; the walk wraps around to close the peak it began in. Peaks below
    the strongest value by more than ``sidelobe_db`` are dropped (the reference's
    ``peak_detect``, step for step).
    """
    n = len(spectrum)
    mask = np.zeros(n, bool)
    min_val, max_val, abs_max = np.inf, 0.0, 0.0
    max_loc, extend, locate_max, init_stage = 0, 0, False, True
    i = 0
    while i < n + extend - 1:
        loc = i % n
        value = float(spectrum[loc])
        abs_max = max(abs_max, value)
        if value > max_val:
            max_val, max_loc = value, loc
        min_val = min(min_val, value)
        if locate_max:
            if value < max_val / gamma:
                mask[max_loc] = True
                min_val, locate_max = value, False
        elif value > min_val * gamma:
            locate_max, max_val = True, value
            if init_stage:
                extend, init_stage = i, False
        i += 1
    return mask & (spectrum >= abs_max * 10.0 ** (-sidelobe_db / 10.0))


def reference_angle(shifted_bin: np.ndarray, profile: ChirpProfile) -> np.ndarray:
    """
    Return the angle [rad] of a shifted 256-point angle-FFT bin: ``asin((b - 128) / (256 d))``.

    ``d`` the element spacing in wavelengths (half a wavelength at 76.8 GHz, at the carrier).
    """
    spacing = HALF_WAVELENGTH / wavelength(profile)
    return np.arcsin((np.asarray(shifted_bin) - ANGLE_BINS // 2) / (ANGLE_BINS * spacing))


def angles(
    channels: np.ndarray, rx_raw: np.ndarray, profile: ChirpProfile, config: CfarPaperConfig
) -> tuple[np.ndarray, np.ndarray]:
    """
    Return each detection's points: (detection index, unit vectors (m, 3)), as the reference.

    ``channels`` (n, slots, rx), TDM-corrected, placed on the 86 x 7 grid. A 256-point FFT
    along azimuth; TI's peak search on elevation row 0's spectrum; for each azimuth peak in
    ascending bin order, a 256-point FFT along elevation and its peaks within 0 dB of the
    strongest; points outside the field of view skipped, at most ``points_per_cell`` kept.
    """
    slots, rxs, az, el = grid_channels()
    pos = {int(r): i for i, r in enumerate(rx_raw)}
    keep = np.array([r in pos and s < channels.shape[1] for s, r in zip(slots, rxs)])
    grid = np.zeros((len(channels), ELEVATION_CELLS, AZIMUTH_CELLS), np.complex64)
    grid[:, el[keep], az[keep]] = channels[:, slots[keep], [pos[int(r)] for r in rxs[keep]]]
    azimuth = np.fft.fftshift(scipy.fft.fft(grid, ANGLE_BINS, axis=2, workers=2), axes=2)
    gamma = 10.0 ** (config.peak_gamma_db / 10.0)
    az_fov, el_fov = np.radians(config.azimuth_fov_deg), np.radians(config.elevation_fov_deg)
    rows, az_angles, el_angles = [], [], []
    for n in range(len(grid)):
        count = 0
        for a in np.flatnonzero(ti_peaks(np.abs(azimuth[n, 0]), gamma, config.sidelobe_db)):
            column = np.fft.fftshift(np.abs(scipy.fft.fft(azimuth[n, :, a], ANGLE_BINS)))
            for e in np.flatnonzero(ti_peaks(column, gamma, 0.0)):
                theta, phi = reference_angle(a, profile), reference_angle(e, profile)
                if abs(theta) > az_fov or abs(phi) > el_fov:
                    continue
                rows.append(n)
                az_angles.append(theta)
                el_angles.append(phi)
                count += 1
                if count >= config.points_per_cell:
                    break
            if count >= config.points_per_cell:
                break
    theta, phi = np.array(az_angles), np.array(el_angles)
    u = np.stack([np.cos(theta) * np.cos(phi), np.sin(theta) * np.cos(phi), np.sin(phi)], axis=1)
    return np.array(rows, int), u.reshape(-1, 3)


def ego_velocity_inliers(u: np.ndarray, doppler: np.ndarray, threshold: float) -> np.ndarray:
    """
    Return which points fit the robust ego-velocity of the radar: ``|doppler + v . u| < thr``.

    ``v`` [m/s] from a least-squares fit with a Cauchy loss (scale 1) started at (1, 0, 0), as the
    reference's ``sensor_pose.py``; ``u`` (n, 3) the points' directions, ``doppler`` [m/s].
    """
    from scipy.optimize import least_squares

    if len(u) == 0:
        return np.zeros(0, bool)
    toward = -u  # the reference's unit_r = -p / |p|

    def residual(v):
        return toward @ v - doppler

    fit = least_squares(residual, np.array([1.0, 0.0, 0.0]), loss='cauchy', f_scale=1.0)
    return np.abs(residual(fit.x)) < threshold


def frame_point_cloud(
    frame: np.ndarray, profile: ChirpProfile, rx_raw: np.ndarray, config: CfarPaperConfig
) -> PointCloud:
    """Return the static points of one frame (loops, slots, rx, samples), in the radar frame."""
    cube = range_doppler_cube(frame)  # (D, S, R, K), Doppler shifted
    hits, snr = detect(statistic(cube), config)
    kk, dd = np.nonzero(hits)
    if len(kk) == 0:
        return PointCloud(np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    n_doppler = cube.shape[0]
    doppler_bin = dd - n_doppler // 2
    loop_period = profile.n_tx_slots * profile.chirp_interval
    velocity_step = wavelength(profile) / (2.0 * n_doppler * loop_period)
    corrected = tdm_corrected(
        cube[dd, :, :, kk], doppler_bin, profile.with_loops(n_doppler)
    )
    det, u = angles(corrected, rx_raw, profile, config)
    ranges = kk[det] * profile.range_resolution * frame.shape[-1] / cube.shape[-1]
    doppler = doppler_bin[det] * velocity_step
    cloud = PointCloud(ranges[:, None] * u, 10.0 * np.log10(snr[kk[det], dd[det]]), doppler)
    return cloud.mask(ego_velocity_inliers(u, doppler, config.doppler_inlier))
