"""The range-azimuth image puts a simulated point target at its range and azimuth."""

import numpy as np
import pytest
from rpm_ros.baselines.range_azimuth import range_azimuth
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.sim.fmcw import synthesize


@pytest.mark.parametrize('azimuth_deg', [-40.0, 0.0, 25.0])
def test_point_target_lands_at_its_range_and_azimuth(azimuth_deg):
    p = ChirpProfile(num_loops=2)
    r, th = 5.0, np.radians(azimuth_deg)
    q = np.array([[r * np.cos(th), r * np.sin(th), 0.0]])
    tx = np.broadcast_to(tx_positions()[None], (2, 12, 3))
    rx = np.broadcast_to(rx_positions()[None, None], (2, 12, 16, 3))
    img = range_azimuth(synthesize(p, tx, rx, q, q, np.array([100.0])), p)
    k, a = np.unravel_index(np.argmax(img.amplitude), img.amplitude.shape)
    assert abs(k * img.range_bin - r) <= img.range_bin
    assert abs(np.degrees(np.arcsin(img.sin_theta[a])) - azimuth_deg) < 1.5
    assert img.lookup(np.array([r]), np.array([np.sin(th)]))[0] > 0.5 * img.amplitude.max()
