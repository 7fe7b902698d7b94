"""
The paper's own range-azimuth (RA) baseline, to the units and thresholds of its reference release.

The method that uses it is :mod:`rpm_ros.methods.ra_paper`; docs/method.md lists what is kept
and what departs.

The reference (rpl-cmu/rpm ``map_ra.py`` with ``RAmapping``) images each frame as ``ra`` does,
with its own normalisation: a symmetric Hann window without zero ends (``sym_hanning``, sum
``(N + 1) / 2``), a range FFT divided by its length, the 86-element Hann window, a 256-point
angle FFT divided by 256, and the mean of ``|.|`` over loops. A tone of ``A`` ADC counts in
every channel reads :func:`reference_scale` ``* A`` in its units (0.0833 A at 256 samples);
``sigma = 2`` there is 24 ADC counts (:func:`reference_sigma`). Where several TX/RX pairs share
an azimuth position it keeps the first in (permuted RX, TX slot) order
(:func:`reference_azimuth_channels`).

Per frame, on the rows from :func:`kept_rows` (about 0.12 to 10 m):

- ``p = 1 - exp(-A^2 / (2 sigma^2))`` (the Rayleigh CDF), and 1/2 (no evidence) in every angle
  column whose strongest amplitude over the kept rows is below 0.5 in the reference's units;
- a density ``max(log10 A, 0)``, opacity ``alpha = 1 - exp(-density)`` and the exclusive
  transmittance ``T`` along range from the first kept row, with no cut;
- ``l = logit(clip(p, p_miss, p_hit)) * T``; every map cell within ``range_max`` and the wedge
  ``|sin| <`` :data:`WEDGE_SIN` adds ``l`` at its own range and azimuth (bilinear, the
  reference's column scale), update weight 1; cells within ``range_min`` add ``l_min``; the map
  clamps to [l_min, l_max].
"""

from __future__ import annotations

import numpy as np
from rpm_ros.radar.antenna import channels_by_position, RX_PERMUTATION, TX_AZIMUTH_BY_ID

ANGLE_BINS = 256  # the reference's angle FFT
REFERENCE_CHANNELS = 86  # its unique elevation-0 azimuth positions
REFERENCE_SIGMA = 2.0  # its amp_sigma, in its amplitude units
EMPTY_COLUMN = 0.5  # an angle column below this (reference units) carries no evidence
ANGLE_3DB_DEG = 80.0  # its angle_fov: the angle bins it keeps
KEPT_ANGLE_MIN = int((90.0 - ANGLE_3DB_DEG) / 90.0 * (ANGLE_BINS // 2))  # 14 (fftshifted index)
KEPT_ANGLE_MAX = ANGLE_BINS - KEPT_ANGLE_MIN  # 242, exclusive
SINE_STEP = 2.0 / (ANGLE_BINS - 1)  # the sine per kept column in its lookup
# the wedge: the sine of the outermost kept column on its axis, sin = -2 linspace(-1/2, 1/2, 256)
WEDGE_SIN = 1.0 - 2.0 * KEPT_ANGLE_MIN / (ANGLE_BINS - 1)  # 0.8902 (62.9 deg)
# the reference's occupancy settings (map_ra.py): protect_range, map_extent, clamps
REFERENCE_OCCUPANCY = {
    'range_min': 0.2,
    'range_max': 10.0,
    'p_hit': 0.7,
    'p_miss': 0.2,
    'l_max': 3.5,
    'l_min': -2.0,
}
START_DISTANCE = 0.1  # [m] frames are skipped until the radar has moved farther than this
POSE_CHIRP = (0, 4)  # the frame's pose: loop 0, TX slot 4 ("center: chirp 0 tx 4")


def sym_hanning(n: int) -> np.ndarray:
    """Return the reference's symmetric Hann window of ``n`` samples, without zero ends."""
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * np.arange(1, n + 1) / (n + 1)))


def reference_scale(num_samples: int) -> float:
    """
    Return what a tone of 1 ADC count in every channel reads in the reference's RA image [1].

    Its range FFT (``sym_hanning``, sum ``(N + 1) / 2``, divided by the FFT length, the next
    power of two) times its angle FFT (Hann(86), sum 42.5, divided by 256): 0.0833 at N = 256.
    """
    fft_size = 1 << int(np.ceil(np.log2(num_samples)))
    range_gain = sym_hanning(num_samples).sum() / fft_size
    return float(range_gain * np.hanning(REFERENCE_CHANNELS).sum() / ANGLE_BINS)


def reference_sigma(num_samples: int) -> float:
    """Return the reference's ``sigma = 2`` (its units) in ADC counts: 24.0 at 256 samples."""
    return REFERENCE_SIGMA / reference_scale(num_samples)


def reference_azimuth_channels() -> tuple[np.ndarray, np.ndarray]:
    """
    Return the reference's 86 azimuth channels: (TX slots, raw RX), by azimuth position.

    Its ``np.unique(..., return_index=True)`` over the elevation-0 channels flattened with the
    permuted RX outer and the TX slot inner keeps the first pair at each position.
    """
    slots, rxs, _, _ = channels_by_position(
        reference_channel_order(), keep='first', elevation_zero=True
    )
    return slots, rxs


def reference_channel_order() -> list[tuple[int, int]]:
    """Return the (TX slot, raw RX) pairs in the reference's flat order: permuted RX outer."""
    return [(slot, raw) for raw in RX_PERMUTATION for slot in range(len(TX_AZIMUTH_BY_ID))]


def kept_rows(range_bin: float, range_min: float, range_max: float) -> tuple[int, int]:
    """
    Return the range rows the reference keeps, [first, end).

    From ``int(range_min / range_bin) - 1`` to ``int(range_max / range_bin) + 1``; ``range_bin``,
    ``range_min`` (its protect_range) and ``range_max`` (its map_extent) [m].
    """
    return max(int(range_min / range_bin) - 1, 0), int(range_max / range_bin) + 1


def paper_log_odds(
    a_ref: np.ndarray, p_miss: float, p_hit: float, sigma_ref: float = REFERENCE_SIGMA
) -> np.ndarray:
    """
    Return the reference's log-odds of its kept polar image (range rows, angle columns).

    ``a_ref``: the amplitude in the reference's units, range along axis 0 from the first kept
    row; ``sigma_ref`` in the same units (the reference's 2 unless swept).
    """
    prob = 1.0 - np.exp(-(a_ref**2) / (2.0 * sigma_ref**2))
    empty = a_ref.max(axis=0) < EMPTY_COLUMN
    prob = np.where(empty[None, :], 0.5, prob)
    with np.errstate(divide='ignore'):
        density = np.clip(np.log10(a_ref), 0.0, np.inf)
    alpha = 1.0 - np.exp(-density)
    keep = np.cumprod(1.0 - alpha + 1e-7, axis=0)
    transmittance = np.concatenate([np.ones((1, a_ref.shape[1])), keep[:-1]], axis=0)
    prob = np.clip(prob, p_miss, p_hit)
    return np.log(prob / (1.0 - prob + 1e-7)) * transmittance


def lookup_coordinates(r: np.ndarray, sin_theta: np.ndarray, range_bin: float, first_row: int):
    """
    Return the (row, column) at which the reference reads a cell of the kept image.

    ``r`` [m] and ``sin_theta`` of the cell; rows from ``first_row``, columns from
    :data:`KEPT_ANGLE_MIN` with the sine growing with the column, at :data:`SINE_STEP` a column
    (the reference's scale: 2/255, where the FFT's bins are 2/256 apart).
    """
    rows = r / range_bin - first_row
    cols = sin_theta / SINE_STEP + (KEPT_ANGLE_MAX - KEPT_ANGLE_MIN) // 2
    return rows, cols
