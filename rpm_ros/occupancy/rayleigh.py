"""From SAR amplitude to the probability of a reflector (docs/method.md)."""

from __future__ import annotations

import numpy as np


def rayleigh_cdf(amplitude: np.ndarray, sigma_a: float) -> np.ndarray:
    """Return ``R = 1 - exp(-A^2 / (2 sigma_a^2))`` [1]: how unlikely ``A`` is as noise."""
    a = np.asarray(amplitude, dtype=np.float64)
    return 1.0 - np.exp(-(a * a) / (2.0 * sigma_a * sigma_a))


def inverse_sensor_model(r: np.ndarray, p_miss: float, p_hit: float) -> np.ndarray:
    """Log-odds ``log(R / (1 - R))`` of ``R`` clipped to [p_miss, p_hit] (docs/method.md)."""
    p = np.clip(r, p_miss, p_hit)
    return np.log(p / (1.0 - p))
