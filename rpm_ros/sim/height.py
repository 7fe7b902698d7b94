"""
Surfaces in height: how much of a wall's column comes back to a radar in the scan plane.

The scene's surfaces are lines in the scan plane, but walls, studs and furniture stand from the
floor up. A scatterer stands for a patch of surface and, with ``vertical_extent`` on, for the
column of surface above and below it, whose return is the integral over that column:

- its coherent (specular) part adds in phase over the first Fresnel zone: by stationary phase,
  ``|integral exp(-j k z^2 / R) dz| = sqrt(lambda R / 2)`` for a column reaching well past that
  height above and below the radar (0.14 m at 10 m; the floor is 0.45 m below the board). With
  the patch's own spreading this makes a flat wall seen square on fall off as ``1 / R`` in
  field, as a mirror does (its image is ``2 R`` away), instead of a line's ``R^-1.5``;
- its diffuse part adds in power over the column between the floor and the ceiling, weighted
  by the board's two-way elevation pattern, the Lambertian ``cos`` and the spreading:
  ``R integral cos^(4 E + 4)(phi) dphi`` between the elevations of the floor and the ceiling
  (E: the one-way elevation exponent of :mod:`rpm_ros.radar.antenna`).

Each factor is 1 at :data:`REFERENCE_RANGE_M`, the range at which the simulator's noise is set
against the cascade's link budget (:mod:`rpm_ros.sim.link_budget`), so a patch 3 m away returns
what it returned as a line and the noise level keeps its meaning.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from rpm_ros.radar.antenna import ELEVATION_EXPONENT
from rpm_ros.radar.profile import SPEED_OF_LIGHT

REFERENCE_RANGE_M = 3.0  # where a column returns what its patch alone did [m]
_PHI = np.linspace(-np.pi / 2, np.pi / 2, 4097)  # elevation grid for the diffuse integral [rad]


def fresnel_height(range_m: np.ndarray, freq_hz: float) -> np.ndarray:
    """Return the coherent height of a column ``range_m`` [m] away, sqrt(lambda R / 2) [m]."""
    return np.sqrt(SPEED_OF_LIGHT / freq_hz * np.asarray(range_m, dtype=np.float64) / 2.0)


def coherent_column(range_m: np.ndarray) -> np.ndarray:
    """Return the coherent part's column factor against its value at 3 m [1]: sqrt(R / 3)."""
    return np.sqrt(np.asarray(range_m, dtype=np.float64) / REFERENCE_RANGE_M)


@lru_cache(maxsize=1)
def _cumulative_cos_power() -> np.ndarray:
    """Return the running integral of cos^(4 E + 4) over :data:`_PHI` [rad]."""
    f = np.cos(_PHI) ** (4 * ELEVATION_EXPONENT + 4)
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(_PHI))])


def diffuse_power(range_m: np.ndarray, z_low: float, z_high: float) -> np.ndarray:
    """
    Return the diffuse power of a column ``range_m`` [m] away, from ``z_low`` to ``z_high`` [m].

    ``R integral cos^(4 E + 4) phi dphi`` [m] from ``atan(z_low / R)`` to ``atan(z_high / R)``;
    heights relative to the radar (the floor negative).
    """
    r = np.maximum(np.asarray(range_m, dtype=np.float64), 1e-6)
    cum = _cumulative_cos_power()
    upper = np.interp(np.arctan2(z_high, r), _PHI, cum)
    lower = np.interp(np.arctan2(z_low, r), _PHI, cum)
    return r * (upper - lower)


def diffuse_column(range_m: np.ndarray, z_low: float, z_high: float) -> np.ndarray:
    """Return the diffuse part's column factor against its value at 3 m [1] (field)."""
    if z_high <= z_low:
        raise ValueError(f'a column must rise: z_low {z_low} m is not below z_high {z_high} m')
    ref = diffuse_power(REFERENCE_RANGE_M, z_low, z_high)
    return np.sqrt(diffuse_power(range_m, z_low, z_high) / ref)


def bistatic_range(r_tx: np.ndarray, r_rx: np.ndarray) -> np.ndarray:
    """
    Return the range [m] whose monostatic Fresnel zone a path of legs ``r_tx``, ``r_rx`` has.

    ``2 / (1 / r_tx + 1 / r_rx)``: the stationary-phase height of ``exp(-j k z^2 (1 / r_tx +
    1 / r_rx) / 2)`` is ``sqrt(lambda / (1 / r_tx + 1 / r_rx))``.
    """
    return 2.0 / (1.0 / np.asarray(r_tx, dtype=np.float64) + 1.0 / np.asarray(r_rx, np.float64))
