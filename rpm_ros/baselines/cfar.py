"""
CASO-CFAR detection on a range-Doppler map (the CFAR baseline, docs/evaluation.md).

Cell-averaging smallest-of CFAR: for each cell under test, the noise level is
the smaller of the means of ``train`` cells on either side, beyond ``guard``
cells; the cell is a detection where it exceeds that level plus a threshold.
The statistic is the non-coherent sum in decibels (10 log10 of the mean
power over virtual channels), so thresholds are additive in dB: a
threshold of 5.0 asks for a cell 5 dB above its surroundings.

Range is not periodic: near the ends, where one side's training cells would
fall off the map, the other side alone gives the noise level. Doppler is
periodic (an FFT axis), so its windows wrap around. A detection must pass
both: the range CFAR (8 training + 8 guard per side, 5.0) and the Doppler
CFAR (4 training, 0 guard, 3.0), the paper's settings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.errors import ConfigError


@dataclass(frozen=True)
class CfarConfig:
    """The CFAR baseline's settings (the paper's values)."""

    range_train: int = 8  # training cells per side along range
    range_guard: int = 8  # guard cells per side along range
    range_threshold_db: float = 5.0
    doppler_train: int = 4  # training cells per side along Doppler
    doppler_guard: int = 0
    doppler_threshold_db: float = 3.0
    min_range: float = 0.2  # [m] detections nearer than this are dropped
    max_range: float = 10.0  # [m] detections beyond are dropped; OctoMap max range
    doppler_tolerance: float = 0.1  # [m/s] static-world check against ego-motion
    z_min: float = -0.5  # [m] height band kept, relative to the radar
    z_max: float = 0.5
    max_angle_peaks: int = 2  # azimuth peaks kept per range-Doppler detection
    angle_peak_ratio: float = 0.5  # a second peak needs this share of the first's amplitude

    def __post_init__(self) -> None:
        for name in ('range_train', 'doppler_train'):
            if getattr(self, name) < 1:
                raise ConfigError(f'cfar.{name} must be >= 1 cell, found {getattr(self, name)}')
        for name in ('range_guard', 'doppler_guard'):
            if getattr(self, name) < 0:
                raise ConfigError(f'cfar.{name} must be >= 0 cells, found {getattr(self, name)}')
        if not 0.0 <= self.min_range < self.max_range:
            raise ConfigError(
                f'cfar range gate must satisfy 0 <= min_range < max_range, '
                f'found {self.min_range}..{self.max_range} m'
            )
        if self.z_min >= self.z_max:
            raise ConfigError(
                f'cfar height band must satisfy z_min < z_max, found {self.z_min}..{self.z_max} m'
            )


def caso_threshold(
    x: np.ndarray, guard: int, train: int, threshold: float, wrap: bool, axis: int = -1
) -> np.ndarray:
    """
    CASO-CFAR threshold of every cell of ``x`` along ``axis`` (same units as ``x``).

    Noise level = min(mean of the ``train`` cells left of the guard band,
    mean of those right of it); ``wrap`` treats the axis as periodic, else the
    first and last ``guard + train`` cells use the one complete side.
    """
    x = np.moveaxis(np.asarray(x, dtype=np.float64), axis, -1)
    n = x.shape[-1]
    reach = guard + train
    if not wrap and n <= 2 * reach:
        raise ConfigError(
            f'CFAR along an axis of {n} cells needs more than 2 x (guard {guard} + train {train}) '
            'cells'
        )
    pad = [(0, 0)] * (x.ndim - 1) + [(reach, reach)]
    xp = np.pad(x, pad, mode='wrap' if wrap else 'constant')
    cs = np.concatenate([np.zeros(x.shape[:-1] + (1,)), np.cumsum(xp, axis=-1)], axis=-1)
    i = np.arange(n)
    left = (cs[..., i + train] - cs[..., i]) / train  # padded cells i .. i+train-1
    right = (
        cs[..., i + 2 * reach + 1] - cs[..., i + reach + guard + 1]
    ) / train  # i+reach+guard+1 .. i+2reach
    noise = np.minimum(left, right)
    if not wrap:
        noise[..., :reach] = right[..., :reach]
        noise[..., n - reach:] = left[..., n - reach:]
    return np.moveaxis(noise + threshold, -1, axis)


def detect(power_db: np.ndarray, config: CfarConfig) -> np.ndarray:
    """Detect on a (Doppler, range) map in dB with both CFAR passes: bool, same shape."""
    by_range = power_db > caso_threshold(
        power_db,
        config.range_guard,
        config.range_train,
        config.range_threshold_db,
        wrap=False,
        axis=1,
    )
    by_doppler = power_db > caso_threshold(
        power_db,
        config.doppler_guard,
        config.doppler_train,
        config.doppler_threshold_db,
        wrap=True,
        axis=0,
    )
    return by_range & by_doppler
