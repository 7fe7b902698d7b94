"""
The sigma_a estimate from ray peaks.

The Rayleigh CDF is 1/2 a fixed dynamic range below the typical echo.
"""

import numpy as np
import pytest
from rpm_ros.config import OccupancyConfig
from rpm_ros.errors import ConfigError
from rpm_ros.occupancy.log_odds import LogOddsMap
from rpm_ros.occupancy.rayleigh import rayleigh_cdf
from rpm_ros.occupancy.replay import UpdateRecorder
from rpm_ros.occupancy.sigma_estimate import estimate_sigma_a, RayPeakTracker, sigma_a_from_peaks


def test_cdf_is_one_half_twelve_db_below_the_median_peak():
    peaks = np.r_[np.full(60, 10.0), np.full(41, 40.0)]  # median 10 counts
    sigma = sigma_a_from_peaks(peaks)
    assert rayleigh_cdf(np.array(10.0 * 10 ** (-12 / 20)), sigma) == pytest.approx(0.5, abs=1e-12)
    assert sigma_a_from_peaks(peaks, dynamic_range_db=20.0) == pytest.approx(
        sigma_a_from_peaks(peaks, 10.0) / np.sqrt(10.0)
    )
    assert sigma_a_from_peaks(2.0 * peaks) == pytest.approx(
        2.0 * sigma
    )  # scales with the echoes, not the noise


def test_rays_that_read_nothing_do_not_count_and_too_few_are_refused():
    est = estimate_sigma_a(np.r_[np.zeros(1000), np.full(60, 7.0)])
    assert est['rays'] == 60 and est['median_ray_peak'] == 7.0
    with pytest.raises(ConfigError, match='at least 50 rays'):
        sigma_a_from_peaks(np.r_[np.zeros(500), np.ones(10)])


def test_recorder_gives_each_rays_strongest_echo():
    cfg = OccupancyConfig(
        fov_deg=2.0, ray_step_deg=1.0, near_free=0.0, range_min=0.2, range_max=5.0
    )
    recorder = UpdateRecorder()
    lom = LogOddsMap(cfg, 0.1, 64)

    def amplitude(ix, iy):
        return np.where(ix == 30, 25.0, np.where(ix == 40, 60.0, 1.0))

    def counted(ix, iy):
        return np.ones(ix.shape, bool)

    amplitude_of, count_ok_of, _ = recorder.wrap(np.eye(4), amplitude, counted)
    lom.update(amplitude_of, count_ok_of, np.eye(4))
    np.testing.assert_array_equal(
        recorder.ray_peaks(cfg, 0.1), [60.0] * 5
    )  # every ray reads all cells to 5 m


def _updates(lookups_of, n=6):
    """
    ``n`` updates of a small map from poses turning by 40 deg.

    Amplitudes varying from cell to cell.
    """
    cfg = OccupancyConfig(
        fov_deg=5.0, ray_step_deg=1.0, near_free=0.0, range_min=0.2, range_max=3.0
    )
    lom = LogOddsMap(cfg, 0.1, 64)
    amplitude = lambda ix, iy: 1.0 + ((7 * ix + 3 * iy) % 50).astype(float)  # noqa: E731
    counted = lambda ix, iy: (ix + iy) % 5 != 0  # noqa: E731
    for k in range(n):
        yaw = np.radians(40.0 * k)
        pose = np.eye(4)
        pose[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
        a, c, _ = lookups_of(pose, amplitude, counted)
        lom.update(a, c, pose)
    return cfg


def test_the_live_tracker_keeps_the_same_ray_peaks_as_the_offline_recorder():
    recorder = UpdateRecorder()
    cfg = _updates(recorder.wrap)
    batch = recorder.ray_peaks(cfg, 0.1)
    batch = batch[batch > 0]
    tracker = RayPeakTracker(cfg, 0.1)
    _updates(tracker.wrap)
    np.testing.assert_array_equal(np.sort(tracker.peaks()), np.sort(batch))
    assert len(batch) == 6 * 11 and tracker.estimate() == estimate_sigma_a(batch)
    small = RayPeakTracker(cfg, 0.1, keep=20)  # a window of the last 20 peaks
    _updates(small.wrap)
    np.testing.assert_array_equal(np.sort(small.peaks()), np.sort(batch[-20:]))
    assert RayPeakTracker(cfg, 0.1).estimate() is None  # nothing seen yet
