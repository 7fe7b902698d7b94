"""Helpers of the ROS tests; the graph helpers live in the package (rpm-ros demo uses them)."""

import pytest
import rclpy
from rclpy.parameter import Parameter
from rpm_ros.nodes.probe import BIN, GraphProbe, nav2_checks, start, stop  # noqa: F401
from rpm_ros.radar.profile import ChirpProfile

# one loop of 64 samples: a frame of 12 TX x 4 RX is small enough to build by hand
PROFILE = ChirpProfile(num_loops=1, num_samples=64, ramp_end_us=20.0)
# one radar at the robot's origin
EXTRINSIC = [
    Parameter('radars', value=['radar0']),
    Parameter('radar0.extrinsic_T', value=[0.0, 0.0, 0.0]),
    Parameter('radar0.extrinsic_R', value=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
]


@pytest.fixture(scope='module', autouse=True)
def ros():
    """Run the importing module's tests inside one rclpy context."""
    rclpy.init()
    yield
    rclpy.shutdown()


def published(pub) -> list:
    """Return the list that collects what ``pub`` publishes from now on (instead of sending)."""
    sent = []
    pub.publish = sent.append
    return sent
