"""
A point's echo: where it lies in a radar's view, and the amplitude it returns.

Both the scene's own scatterers (rpm_ros.sim.returns) and what hangs above the scan plane
(rpm_ros.sim.ceiling) come back as
``scale * strength * gain * pattern(azimuth, elevation)^2 * T^2 / (R_tx R_rx)`` [ADC counts],
with ``gain`` the scatterer's own reflection towards the radar and ``T`` the one-way
transmittance of what stands between.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.radar.antenna import board_pattern


@dataclass(frozen=True)
class Sight:
    """
    Where points lie from a radar.

    ``rel`` (N, 3) [m] from it, ``r`` slant range [m], ``r_xy`` range in the scan plane [m] and
    ``cos_az``, the cosine to the boresight in that plane [1].
    """

    rel: np.ndarray
    r: np.ndarray
    r_xy: np.ndarray
    cos_az: np.ndarray

    def in_front(self, max_range: float) -> np.ndarray:
        """Return which points lie ahead of the board, 0.1 m to ``max_range`` [m] away (N,)."""
        return (self.r > 0.1) & (self.r < max_range) & (self.cos_az > 0.0)

    def __getitem__(self, idx) -> 'Sight':
        return Sight(self.rel[idx], self.r[idx], self.r_xy[idx], self.cos_az[idx])


def sight(xyz: np.ndarray, origin: np.ndarray, boresight: np.ndarray) -> Sight:
    """Return where ``xyz`` (N, 3) [m] lie from a radar at ``origin`` facing ``boresight`` (2,)."""
    rel = xyz - origin
    r = np.linalg.norm(rel, axis=1)
    r_xy = np.maximum(np.linalg.norm(rel[:, :2], axis=1), 1e-9)
    return Sight(rel, r, r_xy, rel[:, :2] @ boresight / r_xy)


def echo_amplitude(
    signal_scale: float,
    strength: np.ndarray,
    gain: np.ndarray,
    view: Sight,
    through: np.ndarray,
) -> np.ndarray:
    """
    Return each point's echo amplitude [ADC counts] (its phase is the caller's).

    ``signal_scale``: a unit-reflectivity 1 m x 1 m patch at 1 m [ADC counts]; ``strength``,
    ``gain`` [1]: the scatterer's weight and its reflection towards the radar; ``through`` [1]:
    one-way transmittance; ``view``: where the points lie; the board's pattern applies on both
    legs.
    """
    beam = board_pattern(view.cos_az, view.r_xy / view.r)  # one-way, azimuth and elevation
    return signal_scale * strength * gain * beam**2 * through**2 / view.r**2
