"""One radar of a run: its chirp profile, extrinsic, recorded chips and calibration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.radar.antenna import AntennaLayout
from rpm_ros.radar.calibration import Calibration
from rpm_ros.radar.profile import ChirpProfile


@dataclass(frozen=True)
class RadarSetup:
    """One radar: its chirp profile, extrinsic (body_T_radar), recorded chips and calibration."""

    name: str
    profile: ChirpProfile
    body_T_radar: np.ndarray
    chips: tuple[int, ...] = (0, 1, 2, 3)
    calibration: Calibration | None = None

    @property
    def n_rx(self) -> int:
        """Return the RX channels recorded: 4 per chip."""
        return 4 * len(self.chips)

    def calibrated(self, frame: np.ndarray) -> np.ndarray:
        """Return ``frame`` (loops, slots, rx, samples) with the board's calibration applied."""
        if self.calibration is None:
            return frame
        return self.calibration.apply(
            frame, self.profile, rx=AntennaLayout(chips=self.chips).recorded_rx()
        )
