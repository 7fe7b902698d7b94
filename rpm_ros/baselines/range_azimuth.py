"""
Range-azimuth (RA) imaging per frame.

Then the same Rayleigh / transmittance / log-odds update.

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
from rpm_ros.poses.chirp_poses import mid_frame_pose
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
    frame: np.ndarray, profile: ChirpProfile, rx_raw: np.ndarray | None = None
) -> PolarImage:
    """
    Return the polar image of one frame (loops, slots, rx, samples).

    ``rx_raw``: raw RX ids of the frame's RX axis.
    """
    slots, rxs, _ = unique_azimuth_channels()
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


class RangeAzimuthMapper:
    """
    The RA baseline with the Mapper's interface.

    Each frame's polar image updates the log-odds at once.
    """

    def __init__(self, config, radars) -> None:
        from rpm_ros.occupancy.log_odds import LogOddsMap
        from rpm_ros.pipeline import MapperStats

        self.config = config
        self.radars = {r.name: r for r in radars}
        self.logodds = LogOddsMap(config.occupancy, config.sar.resolution, config.sar.tile_cells)
        self.stats = MapperStats({r.name: 0 for r in radars})
        self.recorder = None  # an occupancy.replay.UpdateRecorder keeps what every update reads

    def integrate(self, radar: str, frame: np.ndarray, radar_poses: np.ndarray) -> None:
        """Image the frame and update occupancy from the radar's mid-frame pose."""
        from rpm_ros.radar.antenna import AntennaLayout

        setup = self.radars[radar]
        image = range_azimuth(
            setup.calibrated(frame), setup.profile, AntennaLayout(chips=setup.chips).recorded_rx()
        )
        pose = mid_frame_pose(radar_poses)
        res = self.config.sar.resolution
        inv = np.linalg.inv(pose)

        def polar(ix, iy):
            return local_polar(inv, ix, iy, res, pose[2, 3])

        def amplitude_of(ix, iy):
            r, s, front = polar(ix, iy)
            return np.where(front, image.lookup(r, s), 0.0)

        def count_ok_of(ix, iy):
            r, _, front = polar(ix, iy)
            return front & (r < image.amplitude.shape[0] * image.range_bin)

        if self.recorder is not None:
            amplitude_of, count_ok_of, _ = self.recorder.wrap(pose, amplitude_of, count_ok_of)
        self.logodds.update(amplitude_of, count_ok_of, pose)
        self.stats.frames[radar] += 1
        self.stats.occupancy_updates += 1

    def flush(self) -> None:
        """Nothing is queued: RA has no focus delay."""

    def grid(self):
        from rpm_ros.occupancy.export import to_grid

        return to_grid(self.logodds.layer, self.config.sar.resolution, self.config.export)
