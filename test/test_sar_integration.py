"""SarIntegration: a frame through the calibration, the range FFT and the back-projection."""

import numpy as np
import pytest
from rpm_ros.poses.se3 import apply, rot_z, transform
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.sim.fmcw import synthesize
from test_sar_backprojection import _cfg, PROFILE


def _one_frame_arc(window: str):
    """
    One frame of a still radar at the origin looking along +y, a target at (0, 3) m.

    The cells at 2.8-3.2 m: normalised amplitude, azimuth from boresight [deg], centres [m].
    """
    from rpm_ros.config import MapperConfig, OccupancyConfig
    from rpm_ros.radar.antenna import AntennaLayout
    from rpm_ros.radar.setup import RadarSetup
    from rpm_ros.sar.integration import SarIntegration

    cfg = MapperConfig(
        _cfg(resolution=0.05, range_min=2.8, range_max=3.2, aperture_window=window),
        OccupancyConfig(range_max=3.1),
    )
    mapper = SarIntegration(cfg, [RadarSetup('radar0', PROFILE, np.eye(4))])
    poses = np.broadcast_to(
        transform(rot_z(np.array(np.pi / 2)), np.zeros(3)), (PROFILE.num_loops, 12, 4, 4)
    ).copy()
    tx = apply(poses, tx_positions())
    rx = apply(poses[:, :, None], rx_positions()[AntennaLayout().recorded_rx()])
    target = np.array([[0.0, 3.0, 0.0]])
    mapper.add(mapper.project(
        'radar0', synthesize(PROFILE, tx, rx, target, target, np.array([50.0])), poses
    ))
    c = mapper.last_cells
    xy = (np.c_[c.ix, c.iy] + 0.5) * 0.05
    amp = np.abs(mapper.sar.sum.get(c.ix, c.iy)) / (mapper.sar.count.get(c.ix, c.iy) + 1)
    return amp, np.degrees(np.arctan2(xy[:, 0], xy[:, 1])), xy


def test_aperture_taper_keeps_the_target_and_lowers_one_frames_azimuth_sidelobes_below_30_db():
    """
    sar.aperture_window hann.

    The real array's sidelobes (the repeated positions make them -16 dB) drop to Hann's; the target
    keeps its cell and its amplitude (weights of mean 1).
    """
    results = {w: _one_frame_arc(w) for w in ('none', 'hann')}
    for amp, az, xy in results.values():
        assert np.all(np.abs(xy[np.argmax(amp)] - [0.0, 3.0]) <= 0.05)
    plain, tapered = results['none'][0], results['hann'][0]
    assert tapered.max() >= plain.max() * 10 ** (-1 / 20)
    away = np.abs(results['none'][1]) >= 10.0  # 10 deg and more from the target
    assert 20 * np.log10(plain[away].max() / plain.max()) > -20.0
    assert 20 * np.log10(tapered[away].max() / tapered.max()) < -30.0


@pytest.mark.parametrize('backend', ['exact', 'grouped'])
def test_a_frame_maps_the_same_from_only_the_range_bins_it_can_read(backend, monkeypatch):
    """
    The integration keeps the range bins out to the farthest cell in view; the map is unchanged.

    Bit for bit against the whole spectrum, for a moving radar with a target at the edge of the
    map's range (3.9 of 4 m), where the last bins kept are read; the bins kept are fewer than the
    padded FFT's.
    """
    from rpm_ros.config import MapperConfig, OccupancyConfig
    from rpm_ros.radar.antenna import AntennaLayout
    from rpm_ros.radar.setup import RadarSetup
    from rpm_ros.sar.integration import SarIntegration

    profile = ChirpProfile(num_loops=4)
    t = profile.chirp_start_times()
    poses = transform(
        rot_z(np.full(t.shape, np.pi / 2)), np.stack([t, np.zeros_like(t), np.zeros_like(t)], -1)
    )
    tx = apply(poses, tx_positions())
    rx = apply(poses[:, :, None], rx_positions()[AntennaLayout().recorded_rx()])
    target = np.array([[0.3, 3.9, 0.0], [-1.0, 2.0, 0.0]])
    frame = synthesize(profile, tx, rx, target, target, np.array([50.0, 20.0]))
    maps, kept = [], []
    for cut in (True, False):
        cfg = MapperConfig(
            _cfg(backend=backend, range_max=4.0, fov_deg=90.0, group_loops=4),
            OccupancyConfig(range_max=4.0),
        )
        mapper = SarIntegration(cfg, [RadarSetup('radar0', profile, np.eye(4))])
        if not cut:
            monkeypatch.setattr(mapper.sar, 'bins_needed', lambda p, *_: p.num_samples * 2)
        projected = mapper.project('radar0', frame, poses)
        maps.append(projected.cells.values)
        kept.append(next(iter(mapper._spectra.values())).shape[-1])
    assert kept[0] < kept[1] == 2 * profile.num_samples
    assert np.abs(maps[0]).max() > 0
    assert np.array_equal(maps[0], maps[1])
