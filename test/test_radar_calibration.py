from conftest import tone
import numpy as np
import pytest
from rpm_ros.errors import CalibrationError
from rpm_ros.radar.antenna import tx_id_of_slot
from rpm_ros.radar.calibration import calibration_for_errors, load_calibration, write_calibration
from rpm_ros.radar.capture import Capture
from rpm_ros.radar.capture_writer import CaptureWriter
from rpm_ros.radar.profile import SPEED_OF_LIGHT
from scipy.io import savemat


def _channel_errors(seed=4):
    rng = np.random.default_rng(seed)
    gain = rng.uniform(0.6, 1.4, (12, 16))
    phase = rng.uniform(-np.pi, np.pi, (12, 16))
    delay = rng.uniform(0, 0.4e-9, (12, 16))  # up to 6 cm of extra two-way path
    gain[0, 0], phase[0, 0], delay[0, 0] = 1.0, 0.0, 0.0  # the reference channel is ideal
    return gain, phase, delay


def _frame_with_errors(profile, distance, gain, phase, delay):
    frame = np.empty((profile.num_loops, 12, 16, profile.num_samples), np.complex128)
    for s in range(12):
        t = tx_id_of_slot(s)
        for r in range(16):
            extra = delay[t, r] * SPEED_OF_LIGHT / 2  # a delay lengthens the half two-way path
            frame[:, s, r] = (
                gain[t, r] * np.exp(1j * phase[t, r]) * tone(profile, distance + extra, 3000.0)
            )
    return frame


def test_calibration_file_removes_known_channel_errors(tmp_path, small_profile):
    gain, phase, delay = _channel_errors()
    with CaptureWriter(tmp_path / 'cap', small_profile) as w:
        w.write(_frame_with_errors(small_profile, 6.3, gain, phase, delay))
    path = write_calibration(
        tmp_path / 'calib.mat', calibration_for_errors(small_profile, gain, phase, delay, 5.0)
    )
    raw = Capture(tmp_path / 'cap').frame(0)
    fixed = load_calibration(path).apply(raw, small_profile)
    ideal = tone(small_profile, 6.3, 3000.0)
    err_before = np.abs(raw - ideal).max() / 3000
    err_after = np.abs(fixed - ideal).max() / 3000
    assert err_before > 0.5
    assert err_after < 2e-3


def test_calibration_applies_to_a_one_chip_capture(small_profile):
    gain, phase, delay = _channel_errors(seed=9)
    frame = _frame_with_errors(small_profile, 2.0, gain, phase, delay)[:, :, :4]
    fixed = calibration_for_errors(small_profile, gain, phase, delay).apply(
        frame, small_profile, rx=np.arange(4)
    )
    np.testing.assert_allclose(
        fixed, np.broadcast_to(tone(small_profile, 2.0, 3000.0), fixed.shape), atol=0.5
    )


def test_calibration_round_trips_through_the_mat_file(tmp_path, small_profile):
    calib = calibration_for_errors(small_profile, *_channel_errors())
    back = load_calibration(write_calibration(tmp_path / 'c.mat', calib))
    np.testing.assert_array_equal(back.range_bins, calib.range_bins)
    np.testing.assert_array_equal(back.peak_values, calib.peak_values)
    assert (back.slope_mhz_us, back.sample_rate_sps) == (79.0, 8e6)


def test_wrong_shape_is_named(tmp_path):
    path = tmp_path / 'bad.mat'
    savemat(
        path,
        {
            'calibResult': {
                'RangeMat': np.zeros((12, 8)),
                'PeakValMat': np.ones((12, 8), complex),
                'params': {'Slope_calib': 79.0, 'Sampling_Rate_sps': 8e6},
            }
        },
    )
    with pytest.raises(
        CalibrationError,
        match=r'bad.mat: calibResult.RangeMat has shape \(12, 8\), expected \(12, 16\)',
    ):
        load_calibration(path)


def test_missing_fields_are_named(tmp_path):
    path = tmp_path / 'nop.mat'
    savemat(path, {'calibResult': {'RangeMat': np.zeros((12, 16))}})
    with pytest.raises(
        CalibrationError, match=r"nop.mat: calibResult lacks \['PeakValMat', 'params'\]"
    ):
        load_calibration(path)
    savemat(path, {'other': 1})
    with pytest.raises(CalibrationError, match="no 'calibResult' variable"):
        load_calibration(path)


def test_not_a_mat_file_is_named(tmp_path):
    path = tmp_path / 'junk.mat'
    path.write_bytes(b'hello')
    with pytest.raises(CalibrationError, match='junk.mat: not a MATLAB .mat file'):
        load_calibration(path)
