"""
The pose node through late, missing, jumping and incompatible odometry.

It keeps running, and logs what it dropped and why.
"""

import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from ros_helpers import EXTRINSIC, PROFILE, published, ros  # noqa: F401 (ros: rclpy context)
from rpm_ros.errors import ConfigError
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.nodes.messages import poses_from_msg, to_time
from std_msgs.msg import Header, String


def _odom(t, x):
    from nav_msgs.msg import Odometry

    m = Odometry()
    m.header.stamp, m.header.frame_id = to_time(t), 'camera_init'
    m.pose.pose.position.x, m.pose.pose.orientation.w = float(x), 1.0
    return m


def _pose_node(**overrides):
    from rpm_ros.nodes.pose import PoseInterpolator

    node = PoseInterpolator(
        parameter_overrides=EXTRINSIC + [Parameter(k, value=v) for k, v in overrides.items()]
    )
    node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
    return node, published(node.pubs['radar0'])


def _frame_info(t):
    h = Header()
    h.stamp, h.frame_id = to_time(t), 'radar0'
    return h


def test_a_radar_with_no_extrinsic_is_refused_by_name():
    from rpm_ros.nodes.pose import PoseInterpolator

    with pytest.raises(ConfigError, match="radar 'radar0' has no extrinsic.*radar0.extrinsic_T"):
        PoseInterpolator(parameter_overrides=[Parameter('radars', value=['radar0'])])


def test_frames_wait_for_late_odometry_instead_of_extrapolating():
    node, sent = _pose_node()
    node._on_odom(_odom(0.0, 0.0))
    node._on_odom(_odom(0.1, 0.1))
    node._on_frame(
        'radar0', _frame_info(0.08)
    )  # its last chirp is at 0.08 + 0.5 ms < 0.1: posed now
    assert len(sent) == 1
    node._on_frame('radar0', _frame_info(0.15))  # no odometry after 0.15 yet
    assert len(sent) == 1
    node._on_odom(_odom(0.2, 0.2))  # late odometry arrives
    assert len(sent) == 2
    x = poses_from_msg(sent[1])[:, 0, 3]
    np.testing.assert_allclose(x[0], 0.15, atol=1e-9)
    node.destroy_node()


def test_an_odometry_gap_drops_the_frames_inside_it_and_the_node_goes_on():
    node, sent = _pose_node()
    for t in (0.0, 0.1, 0.6, 0.7):
        node._on_odom(_odom(t, t))
    node._on_frame(
        'radar0', _frame_info(0.3)
    )  # bracket 0.1 .. 0.6 is wider than pose.max_gap 0.25
    node._on_frame('radar0', _frame_info(0.62))
    assert [m.header.stamp.nanosec for m in sent] == [to_time(0.62).nanosec]
    assert node.diag.counts.get('dropped_pose') == 1
    node.destroy_node()


def test_a_jump_back_in_time_resets_the_buffer():
    node, sent = _pose_node()
    for t in (10.0, 10.1, 10.2):
        node._on_odom(_odom(t, t))
    node._on_odom(_odom(2.0, 2.0))  # the bag looped
    assert [o[0] for o in node.odom] == [2.0]
    node._on_odom(_odom(2.1, 2.1))
    node._on_frame('radar0', _frame_info(2.05))
    assert len(sent) == 1
    node.destroy_node()


def test_a_frame_whose_odometry_never_comes_is_dropped_after_the_timeout_and_logged():
    node, sent = _pose_node(odometry_timeout=0.05)
    node._on_odom(_odom(0.0, 0.0))
    node._on_odom(_odom(0.1, 0.1))
    node._on_frame('radar0', _frame_info(0.15))  # odometry stops at 0.1 s
    node._expire()
    assert len(node.pending) == 1  # not yet: it may still come
    time.sleep(0.06)
    node._expire()
    assert sent == [] and len(node.pending) == 0 and node.diag.counts['dropped_no_odometry'] == 1
    node.destroy_node()


def test_frames_a_radar_never_announced_are_counted_as_missing():
    node, sent = _pose_node()
    for t in (0.1, 0.2, 0.5, 0.6):  # frame period 0.1 s: 0.3 and 0.4 were lost
        node._on_frame('radar0', _frame_info(t))
    assert node.diag.counts['frames_missing'] == 2
    node.destroy_node()


@pytest.mark.parametrize('best_effort', [False, True])
def test_best_effort_odometry_is_named_as_incompatible_or_matched_when_asked(best_effort):
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rpm_ros.nodes import qos

    topic = f'/odom_qos_{int(best_effort)}'
    node, _ = _pose_node(odometry_topic=topic, odometry_best_effort=best_effort)
    logged = []
    node.get_logger().error = logged.append
    source = rclpy.create_node(f'best_effort_odometry_{int(best_effort)}')
    pub = source.create_publisher(Odometry, topic, qos.ODOMETRY_BEST_EFFORT)
    executor = SingleThreadedExecutor()
    for n in (node, source):
        executor.add_node(n)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not logged and node.diag.counts.get('odometry', 0) == 0:
        pub.publish(_odom(time.monotonic(), 0.0))
        executor.spin_once(timeout_sec=0.1)
    if best_effort:
        assert node.diag.counts.get('odometry', 0) >= 1 and not logged
    else:
        assert (
            node.diag.counts.get('odometry_incompatible') == 1
            and node.diag.counts.get('odometry', 0) == 0
        )
        assert (
            f"{topic}: a publisher's QoS is incompatible" in logged[0]
            and 'odometry_best_effort: true' in logged[0]
        )
    executor.shutdown()
    source.destroy_node()
    node.destroy_node()


def test_frames_wait_for_odometry_as_long_as_the_timeout_not_a_fixed_count():
    node, sent = _pose_node(odometry_timeout=10.0)
    for k in range(100):  # 10 s of frames at 10 Hz, odometry not yet started
        node._on_frame('radar0', _frame_info(0.1 * k))
    assert len(node.pending) == 100 and 'dropped_no_odometry' not in node.diag.counts
    for k in range(102):  # then it comes, 10 s late
        node._on_odom(_odom(0.1 * k, 0.01 * k))
    assert len(sent) == 100
    node.destroy_node()
    short, _ = _pose_node(odometry_timeout=2.0)  # 3 s of frames at most: the oldest go first
    for k in range(40):
        short._on_frame('radar0', _frame_info(0.1 * k))
    assert len(short.pending) == 30 and short.diag.counts['dropped_no_odometry'] == 10


def test_frames_of_a_radar_whose_chirp_configuration_never_came_are_dropped_naming_it():
    from rpm_ros.nodes.pose import PoseInterpolator

    node = PoseInterpolator(
        parameter_overrides=EXTRINSIC + [Parameter('odometry_timeout', value=0.05)]
    )
    said = []
    node.diag.drop = lambda reason, message: said.append((reason, message))
    node._on_odom(_odom(0.0, 0.0))
    node._on_odom(_odom(1.0, 0.1))
    node._on_frame('radar0', _frame_info(0.5))  # odometry brackets it; its chirps are unknown
    time.sleep(0.06)
    node._expire()
    assert [r for r, _ in said] == ['no_config']
    assert 'no chirp configuration arrived on /radar0/chirp_config' in said[0][1]
    node.destroy_node()
