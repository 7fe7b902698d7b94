"""
The CFAR baseline: CASO-CFAR agrees with openradar's.

Its points land where simulated targets are.
"""

import numpy as np
from rpm_ros.baselines.cfar import caso_threshold, CfarConfig, detect
from rpm_ros.baselines.point_cloud import doppler_bin_velocity, frame_point_cloud, range_doppler
from rpm_ros.methods.cfar import CfarMethod, radar_velocity
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.range_fft import range_spectrum
from rpm_ros.sim.fmcw import synthesize


LOOPS = 16
SPEED = 0.8  # [m/s] along the radar's +y axis (a side-looking radar driven forward)


def _moving_frame(
    targets: np.ndarray, noise: float = 2.0, seed: int = 0
) -> tuple[ChirpProfile, np.ndarray]:
    """
    Return a frame of point ``targets`` (n, 3) [m] seen by a radar moving at SPEED along +y.

    Plus complex noise.
    """
    p = ChirpProfile(num_loops=LOOPS)
    shift = np.zeros(p.chirp_start_times().shape + (3,))
    shift[..., 1] = SPEED * p.chirp_start_times()
    tx = tx_positions()[None] + shift
    rx = rx_positions()[None, None] + shift[:, :, None, :]
    frame = synthesize(p, tx, rx, targets, targets, np.full(len(targets), 300.0))
    rng = np.random.default_rng(seed)
    frame = frame + noise * (
        rng.standard_normal(frame.shape) + 1j * rng.standard_normal(frame.shape)
    )
    return p, frame.astype(np.complex64)


def _openradar_cfar():
    """
    Return openradar's CFAR module.

    A test dependency: the independent implementation to agree with.
    """
    from mmwave.dsp import cfar

    return cfar


def test_caso_threshold_equals_openradars_along_range_and_doppler():
    cfar = _openradar_cfar()
    x = np.random.default_rng(1).rayleigh(size=(8, 200)) * 10.0
    for row in x:
        ref, _ = cfar.caso_(row, guard_len=8, noise_len=8, mode='constant', l_bound=5.0)
        np.testing.assert_allclose(
            caso_threshold(row, 8, 8, 5.0, wrap=False), ref, rtol=1e-12, atol=1e-9
        )
        ref, _ = cfar.caso_(row, guard_len=0, noise_len=4, mode='wrap', l_bound=3.0)
        np.testing.assert_allclose(
            caso_threshold(row, 0, 4, 3.0, wrap=True), ref, rtol=1e-12, atol=1e-9
        )


def test_detections_equal_openradars_on_a_simulated_range_doppler_map():
    cfar = _openradar_cfar()
    _, frame = _moving_frame(np.array([[3.0, 1.0, 0.0], [6.0, -2.0, 0.0], [2.0, 4.0, 0.0]]))
    power_db = 10 * np.log10(
        np.mean(np.abs(range_doppler(range_spectrum(frame))) ** 2, axis=(1, 2))
    )
    by_range = np.array(
        [
            cfar.caso(row, guard_len=8, noise_len=8, mode='constant', l_bound=5.0)
            for row in power_db
        ]
    )
    by_doppler = np.array(
        [cfar.caso(col, guard_len=0, noise_len=4, mode='wrap', l_bound=3.0) for col in power_db.T]
    ).T
    ours = detect(power_db, CfarConfig())
    assert ours.sum() >= 3
    np.testing.assert_array_equal(ours, by_range & by_doppler)


def test_point_target_gives_a_point_at_its_position_and_ego_doppler():
    truth = np.array([4.0 * np.cos(np.radians(30)), 4.0 * np.sin(np.radians(30)), 0.0])
    p, frame = _moving_frame(truth[None])
    velocity = np.array([0.0, SPEED, 0.0])
    cloud = frame_point_cloud(frame, p, np.arange(16), velocity, CfarConfig())
    assert len(cloud) >= 1
    best = np.argmax(cloud.snr)
    assert np.linalg.norm(cloud.xyz[best] - truth) < 0.15
    expected = -velocity @ (truth / np.linalg.norm(truth))  # -0.4 m/s: approaching
    assert abs(cloud.doppler[best] - expected) <= doppler_bin_velocity(p)
    # the other points are the target's range sidelobes (no peak grouping): on its line of sight
    cos = cloud.xyz @ truth / (np.linalg.norm(cloud.xyz, axis=1) * np.linalg.norm(truth))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 2.0


def test_ego_motion_filter_drops_a_target_whose_doppler_disagrees():
    truth = np.array([[3.0, 3.0, 0.0]])
    p, frame = _moving_frame(truth)
    kept = frame_point_cloud(frame, p, np.arange(16), np.array([0.0, SPEED, 0.0]), CfarConfig())
    moving = frame_point_cloud(frame, p, np.arange(16), np.array([0.0, -SPEED, 0.0]), CfarConfig())
    assert np.linalg.norm(kept.xyz[np.argmax(kept.snr)] - truth[0]) < 0.15
    # with the wrong ego-motion the target's main lobe goes; at most Doppler sidelobes 20 dB down
    # remain
    assert len(moving) == 0 or moving.snr.max() < kept.snr.max() - 20.0


def test_height_filter_drops_a_target_above_the_band():
    low = np.array([4.0, 1.0, 0.3])
    high = np.array([4.0, -1.0, 1.2])
    p, frame = _moving_frame(np.stack([low, high]))
    cloud = frame_point_cloud(frame, p, np.arange(16), np.array([0.0, SPEED, 0.0]), CfarConfig())
    assert np.linalg.norm(cloud.xyz[np.argmax(cloud.snr)] - low) < 0.15
    assert np.min(np.linalg.norm(cloud.xyz - high, axis=1)) > 1.0
    wide = frame_point_cloud(
        frame, p, np.arange(16), np.array([0.0, SPEED, 0.0]), CfarConfig(z_max=1.5)
    )
    assert np.min(np.linalg.norm(wide.xyz - high, axis=1)) < 0.3


def test_radar_velocity_is_read_from_the_chirp_poses_in_radar_axes():
    p = ChirpProfile(num_loops=4)
    t = p.chirp_start_times()
    poses = np.tile(np.eye(4), t.shape + (1, 1))
    yaw = np.radians(90)  # radar looks along world +y
    poses[..., :3, :3] = [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
    poses[..., 0, 3] = 1.5 * t  # moving along world +x
    np.testing.assert_allclose(radar_velocity(poses, p), [0.0, -1.5, 0.0], atol=1e-9)


def test_cfar_mapper_marks_the_target_occupied_and_the_ray_to_it_free():
    from rpm_ros.config import MapperConfig
    from rpm_ros.radar.setup import RadarSetup

    truth = np.array([[4.0, 0.5, 0.0]])
    p, frame = _moving_frame(truth)
    poses = np.tile(np.eye(4), p.chirp_start_times().shape + (1, 1))
    poses[..., 1, 3] = SPEED * p.chirp_start_times()
    mapper = CfarMethod(MapperConfig(), [RadarSetup('r', p, np.eye(4))])
    for _ in range(3):
        mapper.integrate('r', frame, poses)
    grid = mapper.grid()

    def prob_at(xy):
        row, col = grid.cell_of(np.array(xy))
        inside = 0 <= row < grid.shape[0] and 0 <= col < grid.shape[1]
        return grid.probability[row, col] if inside else np.nan

    assert prob_at(truth[0, :2]) > 0.6
    assert prob_at([2.0, 0.25]) < 0.4
    assert np.isnan(prob_at([6.0, 0.75]))  # behind the target: never seen
    assert mapper.points().shape[1] == 6 and len(mapper.points()) >= 3


def test_a_doppler_fft_over_few_loops_is_finite_and_unwindowed():
    """
    2 loops: the symmetric Hann window is [0, 0].

    The range-Doppler map must not turn NaN (CFAR found nothing).
    """
    x = np.array([[1.0 + 2.0j, 3.0], [4.0, -1.0j]], np.complex64)  # (loops 2, cells 2)
    rd = range_doppler(x)
    np.testing.assert_allclose(
        rd, np.fft.fft(x, axis=0) / 2, rtol=1e-6
    )  # [sum, difference] / 2 by hand
    np.testing.assert_allclose(rd[:, 0], [(5 + 2j) / 2, (-3 + 2j) / 2], rtol=1e-6)
    w = np.hanning(8)
    y = np.arange(16, dtype=np.complex64).reshape(8, 2)
    np.testing.assert_allclose(
        range_doppler(y), np.fft.fft(y * (w / w.sum())[:, None], axis=0), rtol=1e-5, atol=1e-5
    )  # 4 loops and up: Hann, as before
