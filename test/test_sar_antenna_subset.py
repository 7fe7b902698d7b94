"""
The chip / TX / RX subset of the back-projection are parameters.

(sar.devices, sar.tx_slots, sar.rx).
"""

import numpy as np
import pytest
from rpm_ros.config import MapperConfig, OccupancyConfig, SarConfig
from rpm_ros.errors import ConfigError
from rpm_ros.radar.antenna import AntennaLayout
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.setup import RadarSetup
from rpm_ros.sar.integration import SarIntegration


PROFILE = ChirpProfile(num_loops=2, num_samples=64, ramp_end_us=20.0)


def _mapper(**sar) -> SarIntegration:
    cfg = MapperConfig(
        SarConfig(backend='eager', compile=False, range_max=3.0, **sar),
        OccupancyConfig(range_max=2.9),
    )
    return SarIntegration(cfg, [RadarSetup('radar0', PROFILE, np.eye(4))])


def _added(integration: SarIntegration, *frame):
    """Return the frame back-projected, after adding it to the SAR map."""
    projected = integration.project(*frame)
    integration.add(projected)
    return projected


def _frame_and_poses():
    rng = np.random.default_rng(3)
    frame = (rng.normal(size=(2, 12, 16, 64)) + 1j * rng.normal(size=(2, 12, 16, 64))).astype(
        np.complex64
    )
    return frame, np.broadcast_to(np.eye(4), (2, 12, 4, 4)).copy()


def test_each_frame_contributes_loops_times_chosen_tx_times_chosen_rx_chirp_channels():
    frame, poses = _frame_and_poses()
    chip0_tx = AntennaLayout(chips=(0,)).chip_tx_slots()
    cases = [
        ({}, 2 * 12 * 16),
        ({'devices': 1}, 2 * 3 * 4),
        ({'tx_slots': ','.join(map(str, chip0_tx[:2])), 'rx': '0, 1, 5'}, 2 * 2 * 3),
    ]
    for sar, expected in cases:
        pending = _added(_mapper(**sar), 'radar0', frame, poses)
        assert pending.contributions == expected, sar


def test_a_subset_selects_the_same_channels_as_cutting_the_frame_by_hand():
    """
    Mapping with rx "0,1" equals mapping the frame whose other RX are zero.

    (they add nothing but count).
    """
    frame, poses = _frame_and_poses()
    sub = _mapper(rx='0,1')
    _added(sub, 'radar0', frame, poses)
    zeroed = frame.copy()
    zeroed[:, :, 2:] = 0
    full = _mapper()
    _added(full, 'radar0', zeroed, poses)
    ix, iy = sub.last_cells.ix, sub.last_cells.iy
    np.testing.assert_allclose(
        sub.sar.sum.get(ix, iy),
        full.sar.sum.get(ix, iy),
        rtol=1e-4,
        atol=1e-4 * np.abs(full.sar.sum.get(ix, iy)).max(),
    )


def test_malformed_or_foreign_subsets_are_refused_by_name():
    with pytest.raises(
        ConfigError, match=r"sar.rx: expected distinct integers in \[0, 15\], found '3,16'"
    ):
        SarConfig(rx='3,16')
    with pytest.raises(
        ConfigError, match="sar.tx_slots: expected comma-separated integers, found 'a'"
    ):
        SarConfig(tx_slots='a')
    with pytest.raises(
        ConfigError, match=r'radar0: sar.tx_slots / sar.rx do not fit its chips \[0\]'
    ):
        _mapper(devices=1, rx='4')


def test_the_picture_of_a_two_radar_map_keeps_one_scale_whichever_radar_came_last():
    """
    ``noise`` pictures read ``|M| / sqrt((Mn + 1) n_f)`` with the largest ``n_f`` configured.

    (2 x 12 x 16).
    """
    frame, poses = _frame_and_poses()
    short = ChirpProfile(num_loops=1, num_samples=64, ramp_end_us=20.0)
    cfg = MapperConfig(
        SarConfig(backend='eager', compile=False, range_max=3.0), OccupancyConfig(range_max=2.9)
    )
    windows = []
    for order in (('radar0', 'radar1'), ('radar1', 'radar0')):
        mapper = SarIntegration(
            cfg, [RadarSetup('radar0', PROFILE, np.eye(4)), RadarSetup('radar1', short, np.eye(4))]
        )
        for name in order:
            n = mapper.radars[name].profile.num_loops
            _added(mapper, name, frame[:n], poses[:n])
        windows.append(mapper.amplitude_window(-30, -30, 60, 60))
    (a0, n0), (a1, n1) = windows
    np.testing.assert_allclose(n0, n1)
    np.testing.assert_allclose(a0, a1, rtol=1e-5)
    mapper_sum = np.abs(mapper.sar.sum.dense(-30, -30, 60, 60))
    by_hand = np.where(n1 > 0, mapper_sum / np.sqrt((n1 + 1.0) * 2 * 12 * 16), 0.0)
    assert n1.max() == 2 * 12 * 16 + 12 * 16
    np.testing.assert_allclose(a1, by_hand, rtol=1e-12)
