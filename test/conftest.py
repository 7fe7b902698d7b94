"""Shared fixtures: small chirp profiles and synthetic tones written by hand."""
from __future__ import annotations

import numpy as np
import pytest

from rpm_ros.radar.profile import SPEED_OF_LIGHT, ChirpProfile


@pytest.fixture
def small_profile() -> ChirpProfile:
    """The paper's chirp with 2 loops per frame, to keep test files small."""
    return ChirpProfile(num_loops=2)


def tone(profile: ChirpProfile, distance: float, amplitude: complex = 1000.0) -> np.ndarray:
    """ADC samples of one scatterer at half two-way path ``distance`` [m] (method.md section 1)."""
    m = np.arange(profile.num_samples)
    phase = 4 * np.pi * distance * (profile.first_sample_freq + profile.slope * m / profile.sample_rate) / SPEED_OF_LIGHT
    return amplitude * np.exp(1j * phase)
