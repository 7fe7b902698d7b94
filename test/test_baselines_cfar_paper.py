"""The reference's CFAR (``cfar-paper``) against its kernels written out and simulated targets."""

import numpy as np
import pytest
from rpm_ros.baselines import cfar_paper
from rpm_ros.baselines.cfar_paper import CfarPaperConfig
from rpm_ros.config import MapperConfig
from rpm_ros.methods.cfar_paper import PaperCfarMethod
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.setup import RadarSetup
from rpm_ros.sim.fmcw import synthesize
from test_baselines_cfar import _moving_frame, LOOPS, SPEED


def _reference_caso(signal, train, guard, k0, wrap):
    """Return the reference's CASO detections along axis 0: its two kernels, correlated."""
    pad = train + guard
    taps = 2 * pad + 1
    ker_a, ker_b = np.zeros(taps), np.zeros(taps)
    ker_a[:train], ker_b[-train:] = 1.0 / train, 1.0 / train
    out = np.zeros(signal.shape, bool)
    for j in range(signal.shape[1]):
        s = signal[:, j]
        padded = np.pad(s, pad, mode='wrap') if wrap else np.concatenate([s[:pad], s, s[-pad:]])
        cor_a = np.correlate(padded, ker_a, mode='valid')
        cor_b = np.correlate(padded, ker_b, mode='valid')
        out[:, j] = s > k0 * np.minimum(cor_a, cor_b)
    return out


def test_caso_equals_the_references_kernels_along_range_and_doppler():
    rng = np.random.default_rng(4)
    x = rng.exponential(size=(200, 16)) + 1.0
    x[[30, 120, 190], [2, 7, 15]] = 40.0  # strong cells, one near the far end
    got, _ = cfar_paper.caso_detect(x, 8, 8, 5.0, wrap=False)
    np.testing.assert_array_equal(got, _reference_caso(x, 8, 8, 5.0, wrap=False))
    got, _ = cfar_paper.caso_detect(x.T, 4, 0, 3.0, wrap=True)
    np.testing.assert_array_equal(got, _reference_caso(x.T, 4, 0, 3.0, wrap=True))
    assert got.T[30, 2] and got.T[120, 7]


def test_the_range_gate_drops_the_10_nearest_and_20_farthest_bins():
    x = np.ones((256, 8))
    x[[5, 100, 240], 3] = 1e3
    hits, snr = cfar_paper.detect(x, CfarPaperConfig())
    assert set(zip(*np.nonzero(hits))) == {(100, 3)}
    assert snr[5, 3] == 1e3 and snr[100, 3] == pytest.approx(1e3)  # gated: over 1


def test_a_tone_in_every_channel_reads_its_power_in_the_references_units():
    n, k0, amp = 256, 37, 50.0
    frame = amp * np.exp(2j * np.pi * k0 * np.arange(n) / n)
    frame = np.broadcast_to(frame, (8, 12, 16, n)).astype(np.complex64)  # still: Doppler 0
    stat = cfar_paper.statistic(cfar_paper.range_doppler_cube(frame))
    assert stat.shape == (256, 8)
    expected = 192 * (amp * 128.5 / 256) ** 2 + 1.0  # sym_hanning's sum over the FFT length
    assert stat[k0, 4] == pytest.approx(expected, rel=1e-5)
    assert stat[k0, 0] < 1.0 + 1e-3 * expected  # no Doppler window: nothing leaks at Doppler 0


def _lobes(peaks: dict[int, float], width: int = 3) -> np.ndarray:
    spectrum = np.full(256, 0.01)
    for centre, height in peaks.items():
        for d in range(-width, width + 1):
            spectrum[(centre + d) % 256] = max(
                spectrum[(centre + d) % 256], height * (1 - abs(d) / (width + 1))
            )
    return spectrum


def test_ti_peak_search_keeps_lobes_within_1_db_and_closes_one_across_the_wrap():
    gamma = 10 ** (0.2 / 10)
    spectrum = _lobes({40: 1.0, 100: 0.85, 200: 0.7, 255: 0.95})
    spectrum[60] = 0.0101  # a ripple below the hysteresis: no peak
    got = cfar_paper.ti_peaks(spectrum, gamma, 1.0)
    assert sorted(np.flatnonzero(got)) == [40, 100, 255]  # 0.7 is 1.5 dB below 1.0
    only_max = cfar_paper.ti_peaks(spectrum, gamma, 0.0)
    assert sorted(np.flatnonzero(only_max)) == [40]


def test_static_targets_seen_from_a_moving_radar_become_points_where_they_are():
    truth = np.array([[4.0, 1.0, 0.0], [3.0, -2.0, 0.0], [5.0, 3.0, 0.0], [2.5, 0.5, 0.0]])
    p, frame = _moving_frame(truth)
    cloud = cfar_paper.frame_point_cloud(frame, p, np.arange(16), CfarPaperConfig())
    for target in truth:
        assert np.min(np.linalg.norm(cloud.xyz - target, axis=1)) < 0.2


def test_the_robust_ego_velocity_fit_keeps_the_static_points_and_drops_the_outliers():
    rng = np.random.default_rng(5)
    az = rng.uniform(-1.2, 1.2, 40)
    u = np.stack([np.cos(az), np.sin(az), rng.uniform(-0.1, 0.1, 40)], axis=1)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.array([0.3, 0.7, 0.0])
    doppler = -(u @ v) + rng.normal(0.0, 0.01, 40)
    doppler[:6] += rng.choice([-1.0, 1.0], 6) * rng.uniform(0.5, 2.0, 6)  # movers and ghosts
    kept = cfar_paper.ego_velocity_inliers(u, doppler, 0.1)
    np.testing.assert_array_equal(kept, np.arange(40) >= 6)


def _frame(targets: np.ndarray, velocity, noise: float = 2.0, seed: int = 0) -> np.ndarray:
    """Return a frame of point ``targets`` seen by a radar moving at ``velocity`` [m/s]."""
    p = ChirpProfile(num_loops=LOOPS)
    shift = np.asarray(velocity, float) * p.chirp_start_times()[..., None]
    tx = tx_positions()[None] + shift
    rx = rx_positions()[None, None] + shift[:, :, None, :]
    frame = synthesize(p, tx, rx, targets, targets, np.full(len(targets), 300.0))
    rng = np.random.default_rng(seed)
    noise = noise * (rng.standard_normal(frame.shape) + 1j * rng.standard_normal(frame.shape))
    return frame + noise


def test_the_ego_velocity_fit_drops_a_target_moving_against_the_static_world():
    static = np.array([[4.0, 1.0, 0.0], [3.0, -2.0, 0.0], [5.0, 3.0, 0.0], [2.5, 2.0, 0.0]])
    mover = np.array([[3.5, -0.5, 0.0]])
    ego = np.array([0.0, SPEED, 0.0])
    world = _frame(static, ego)
    p = ChirpProfile(num_loops=LOOPS)
    config = CfarPaperConfig()
    # the mover walks away from the radar at 1 m/s: seen from a radar moving at ego - its velocity
    away = 1.0 * mover[0] / np.linalg.norm(mover[0])
    with_mover = world + _frame(mover, ego - away, noise=0.0)
    with_still = world + _frame(mover, ego, noise=0.0)
    rx = np.arange(16)
    moving = cfar_paper.frame_point_cloud(with_mover.astype(np.complex64), p, rx, config)
    still = cfar_paper.frame_point_cloud(with_still.astype(np.complex64), p, rx, config)
    assert np.min(np.linalg.norm(still.xyz - mover[0], axis=1)) < 0.2  # static: kept
    assert np.min(np.linalg.norm(moving.xyz - mover[0], axis=1)) > 0.3  # moving: dropped
    for target in static:  # the fit follows the static majority: they stay
        assert np.min(np.linalg.norm(moving.xyz - target, axis=1)) < 0.2


def test_cfar_paper_marks_the_target_occupied_and_the_ray_to_it_free():
    truth = np.array([[4.0, 1.0, 0.0], [3.0, -2.0, 0.0], [5.0, 3.0, 0.0]])
    p, frame = _moving_frame(truth)
    setup = RadarSetup('radar0', p, np.eye(4))
    mapper = PaperCfarMethod(MapperConfig(), [setup])
    poses = np.broadcast_to(np.eye(4), (p.num_loops, 12, 4, 4))
    mapper.integrate('radar0', frame, poses)
    grid = mapper.grid()
    assert set(np.unique(grid.probability[np.isfinite(grid.probability)])) <= {0.0, 1.0}

    def near(x, y):
        """Return the cells within one cell of (x, y)."""
        c = int((x - grid.origin[0]) // grid.resolution)
        r = int((y - grid.origin[1]) // grid.resolution)
        return grid.probability[r - 1: r + 2, c - 1: c + 2]

    for target in truth:  # a point's voxel at the bin-centre range, next to the target's
        assert np.nanmax(near(*target[:2])) == 1.0
        assert near(*(target[:2] / 2))[1, 1] == 0.0  # the ray to it: free
    assert mapper.run_stats()['points'] == len(mapper.points()) > 0
