import numpy as np
import pytest

from rpm_ros.errors import PoseError
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.poses.se3 import matrix_to_quaternion, quaternion_to_matrix, rot_z, yaw_of


def _track():
    stamps = np.array([0.0, 0.1, 0.2, 0.5])
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [1, 2, 3]], float)
    q = matrix_to_quaternion(rot_z(np.radians([0, 90, 90, 90])))
    return PoseTrack(stamps, pos, q)


def test_linear_translation_and_slerp_rotation_between_brackets():
    T = _track().at(np.array([0.05, 0.15, 0.025]))
    np.testing.assert_allclose(T[0, :3, 3], [0.5, 0, 0])
    np.testing.assert_allclose(T[1, :3, 3], [1, 1, 0])
    assert np.degrees(yaw_of(T[0, :3, :3])) == pytest.approx(45.0)      # slerp halfway from 0 to 90 deg
    assert np.degrees(yaw_of(T[2, :3, :3])) == pytest.approx(22.5)


def test_samples_are_reproduced_exactly():
    tr = _track()
    T = tr.at(tr.stamps)
    np.testing.assert_allclose(T[:, :3, 3], tr.positions, atol=1e-12)


def test_no_extrapolation():
    with pytest.raises(PoseError, match="not inside the odometry"):
        _track().at(np.array([0.6]))
    with pytest.raises(PoseError, match="not inside the odometry"):
        _track().at(np.array([-0.01]))


def test_wide_bracket_is_refused():
    with pytest.raises(PoseError, match="bracket of 0.300 s.*exceeds max_gap 0.250"):
        _track().at(np.array([0.3]), max_gap=0.25)


def test_stamps_must_increase():
    with pytest.raises(PoseError, match="stamps must increase"):
        PoseTrack(np.array([0.0, 0.0]), np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1)))


def test_quaternion_round_trip():
    R = quaternion_to_matrix(np.array([0.1, -0.2, 0.3, 0.9]))
    np.testing.assert_allclose(quaternion_to_matrix(matrix_to_quaternion(R)), R, atol=1e-12)
