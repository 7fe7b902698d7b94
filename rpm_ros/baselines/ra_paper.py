"""
The log-odds of the paper's own range-azimuth (RA) baseline, as its reference release maps it.

The method that uses it is :mod:`rpm_ros.methods.ra_paper`.

Per frame, on the polar image of :func:`rpm_ros.baselines.range_azimuth.range_azimuth` (range bin
x angle bin, the same imaging as ``ra``):

- ``p = 1 - exp(-A^2 / (2 sigma^2))`` (the Rayleigh CDF), and 1/2 (no evidence) in every angle
  column whose strongest amplitude is below 0.5 in the reference's units;
- a density ``max(log10 A, 0)``, opacity ``alpha = 1 - exp(-density)`` and the exclusive
  transmittance ``T`` along range, with no cut;
- ``l = logit(clip(p, p_miss, p_hit)) * T``; every map cell within ``range_max`` and the
  +-:data:`WEDGE_DEG` wedge adds ``l`` at its own range and azimuth (bilinear), update weight 1;
  cells within ``range_min`` of the radar add ``l_min``; the map clamps to [l_min, l_max].

None of ``ra``'s rules (ray peaks, wide occlusion, free space backed by a return, the
transmittance cut, the mean over rays). The reference fixes ``sigma`` = 2 in its own amplitude
units, which do not carry over: ``sigma`` is the run's (``occupancy.sigma_a``, estimated as for
``ra``), and amplitudes enter the density and the empty-column test in the reference's units,
``A_ref = 2 A / sigma``, so that both keep the relation to ``sigma`` the reference gives them.
"""

from __future__ import annotations

import numpy as np

# the reference's occupancy wedge (angle_3db 80 in its range-azimuth processing) [deg]
WEDGE_DEG = 63.0
REFERENCE_SIGMA = 2.0  # the reference's amp_sigma, in its amplitude units
EMPTY_COLUMN = 0.5  # an angle column below this (reference units) carries no evidence


def paper_log_odds(amplitude: np.ndarray, sigma: float, p_miss: float, p_hit: float) -> np.ndarray:
    """
    Return the reference's log-odds of a polar image (range bins, angle bins) [ADC counts].

    Range along axis 0; ``sigma`` [ADC counts].
    """
    a_ref = REFERENCE_SIGMA * amplitude / sigma
    prob = 1.0 - np.exp(-(amplitude**2) / (2.0 * sigma**2))
    empty = a_ref.max(axis=0) < EMPTY_COLUMN
    prob = np.where(empty[None, :], 0.5, prob)
    with np.errstate(divide='ignore'):
        density = np.clip(np.log10(a_ref), 0.0, np.inf)
    alpha = 1.0 - np.exp(-density)
    keep = np.cumprod(1.0 - alpha + 1e-7, axis=0)
    transmittance = np.concatenate([np.ones((1, amplitude.shape[1])), keep[:-1]], axis=0)
    prob = np.clip(prob, p_miss, p_hit)
    return np.log(prob / (1.0 - prob + 1e-7)) * transmittance
