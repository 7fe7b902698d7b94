"""Helpers of the ROS tests; the graph helpers live in the package (rpm-ros demo uses them)."""

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.nodes.messages import image_from_frame, poses_to_msg, to_time
from rpm_ros.nodes.probe import BIN, GraphProbe, nav2_checks, start, stop  # noqa: F401
from rpm_ros.radar.profile import ChirpProfile
from std_msgs.msg import String

# one loop of 64 samples: a frame of 12 TX x 4 RX is small enough to build by hand
PROFILE = ChirpProfile(num_loops=1, num_samples=64, ramp_end_us=20.0)
# one radar at the robot's origin
EXTRINSIC = [
    Parameter('radars', value=['radar0']),
    Parameter('radar0.extrinsic_T', value=[0.0, 0.0, 0.0]),
    Parameter('radar0.extrinsic_R', value=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
]
# radar0's chirp configuration message: PROFILE on the four chips
CONFIG = String(data=chirp_config_json(PROFILE, (0, 1, 2, 3)))


@pytest.fixture(scope='module', autouse=True)
def ros():
    """Run the importing module's tests inside one rclpy context."""
    rclpy.init()
    yield
    rclpy.shutdown()


def published(pub) -> list:
    """
    Return the list that collects what ``pub`` publishes from now on (instead of sending).

    Of an :class:`~rpm_ros.nodes.in_process.Outlet`, the message a DDS reader gets.
    """
    from rpm_ros.nodes.in_process import Outlet

    sent = []
    if isinstance(pub, Outlet) and pub.to_message is not None:
        pub.publish = lambda handed: sent.append(pub.to_message(handed))
    else:
        pub.publish = sent.append
    return sent


def sar_and_occupancy(occupancy_params: dict, sar_params: dict | None = None):
    """Return a SAR and an occupancy node of one radar; the test hands their messages over."""
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.nodes.sar import SarBackprojection

    sar = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [
            Parameter(k, value=v)
            for k, v in {
                'sar.backend': 'eager', 'sar.range_max': 3.0, **(sar_params or {})
            }.items()
        ]
    )
    sar.stop_workers()
    sar._on_config('radar0', CONFIG)
    occ = OccupancyMapper(  # the SAR node's settings, as from one parameter file
        parameter_overrides=EXTRINSIC
        + [
            Parameter(k, value=v)
            for k, v in {
                'sar.backend': 'eager', 'sar.range_max': 3.0, **occupancy_params
            }.items()
        ]
    )
    occ.worker.stop()  # the test applies the updates itself
    occ._on_config('radar0', CONFIG)
    return sar, occ


def noise_frames(count: int, first: int = 0):
    """Frames ``first`` .. ``first + count - 1``: seeded noise, the radar moving 5 cm a frame."""
    for k in range(first, first + count):
        rng = np.random.default_rng(k)
        raw = rng.integers(-200, 200, (1, 12, 16, 64, 2)).astype(np.int16)
        pose = np.eye(4)
        pose[0, 3] = 0.05 * k
        yield 1.0 + 0.1 * k, raw, np.broadcast_to(pose, (12, 4, 4))


def map_frames(sar, occ, frames) -> None:
    """Back-project ``frames`` in ``sar`` and apply their updates in ``occ``, one by one."""
    sent = published(sar.pubs['radar0'])
    for t, raw, poses in frames:
        poses_msg = poses_to_msg(poses, to_time(t), 'camera_init')
        sar._on_frame('radar0', image_from_frame(raw, t, 'radar0'))
        sar._on_poses('radar0', poses_msg)
        sar._process()
        occ._on_poses('radar0', poses_msg)
        while sent:
            occ._on_update('radar0', sent.pop(0))
            occ._process()
