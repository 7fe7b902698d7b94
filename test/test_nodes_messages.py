"""Per-frame messages carry what they were given, and refuse by topic what is not theirs."""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rpm_ros.errors import MessageError  # noqa: E402
from rpm_ros.nodes.messages import (  # noqa: E402
    poses_from_msg,
    poses_to_msg,
    sar_update_from_msg,
    sar_update_msg,
    to_time,
)
from rpm_ros.poses.se3 import quaternion_to_matrix  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402


def _random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = quaternion_to_matrix(q)
    poses[:, :3, 3] = rng.uniform(-500.0, 500.0, (n, 3))
    return poses


def test_chirp_poses_survive_serialisation_to_a_micrometre_and_a_nanoradian():
    poses = _random_poses(768)
    msg = poses_to_msg(poses, to_time(12.5), 'camera_init')
    back = deserialize_message(serialize_message(msg), PointCloud2)
    got = poses_from_msg(back)
    assert back.header.frame_id == 'camera_init' and back.width == 768
    assert np.abs(got[:, :3, 3] - poses[:, :3, 3]).max() < 1e-9
    # rotation error angle from the relative rotation's trace
    rel = np.einsum('nji,njk->nik', poses[:, :3, :3], got[:, :3, :3])
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    assert np.arccos(cos).max() < 1e-7
    assert np.allclose(got[:, 3], [0.0, 0.0, 0.0, 1.0])


def test_a_cloud_with_other_fields_or_too_few_bytes_is_refused_naming_its_topic():
    update = sar_update_msg(
        np.array([1, 2]),
        np.array([3, 4]),
        np.array([1.0, 2.0]),
        np.array([5.0, 6.0]),
        7.0,
        np.array([1 + 2j, 3 - 4j]),
        to_time(1.0),
        'map',
    )
    rec = sar_update_from_msg(update)
    assert rec['ix'].tolist() == [1, 2] and rec['frame_im'].tolist() == [2.0, -4.0]
    with pytest.raises(MessageError, match=r'radar0/chirp_poses: fields \[.ix., .iy.'):
        poses_from_msg(update, 'radar0/chirp_poses')
    poses = poses_to_msg(_random_poses(4), to_time(1.0), 'camera_init')
    poses.data = poses.data[:-8]
    with pytest.raises(MessageError, match=r'radar0/chirp_poses: 216 bytes of data, 4 points'):
        poses_from_msg(poses, 'radar0/chirp_poses')
