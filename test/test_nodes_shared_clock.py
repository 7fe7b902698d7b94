"""The nodes of one process on sim time read a single /clock subscription (nodes/graph.py)."""

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import ros  # noqa: F401
from rosgraph_msgs.msg import Clock
from rpm_ros.nodes.graph import share_clock


def _spin_until(executor, done, seconds: float = 5.0) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end and not done():
        executor.spin_once(timeout_sec=0.05)
    return done()


def _clock_subscriptions(node: Node) -> int:
    return sum(1 for n, _ in node.get_subscriber_names_and_types_by_node(
        node.get_name(), node.get_namespace()) if n == '/clock')


@pytest.fixture
def nodes():
    sim = [Parameter('use_sim_time', value=True)]
    made = [Node(f'shared_clock_{k}', parameter_overrides=sim) for k in range(3)]
    made.append(Node('shared_clock_wall'))  # on wall time: left alone
    yield made
    for n in made:
        n.destroy_node()


def test_one_clock_subscription_sets_every_sim_time_nodes_clock(nodes):
    assert [_clock_subscriptions(n) for n in nodes] == [1, 1, 1, 0]
    assert share_clock(nodes) == 3
    assert [_clock_subscriptions(n) for n in nodes] == [1, 0, 0, 0]

    publisher = Node('shared_clock_player')
    clock = publisher.create_publisher(Clock, '/clock', 10)
    executor = SingleThreadedExecutor()
    for n in nodes + [publisher]:
        executor.add_node(n)
    try:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = 1234, 500_000_000
        at = 1234.5

        def all_there():
            clock.publish(msg)
            return all(
                abs(n.get_clock().now().nanoseconds * 1e-9 - at) < 1e-9 for n in nodes[:3]
            )

        assert _spin_until(executor, all_there), [n.get_clock().now() for n in nodes]
        wall = nodes[3].get_clock().now().nanoseconds * 1e-9
        assert abs(wall - time.time()) < 5.0  # the wall-time node still reads the wall clock
        # a sharing node switched to wall time leaves sim time, and comes back to it
        nodes[2].set_parameters([Parameter('use_sim_time', value=False)])
        assert abs(nodes[2].get_clock().now().nanoseconds * 1e-9 - time.time()) < 5.0
        nodes[2].set_parameters([Parameter('use_sim_time', value=True)])
        msg.clock.sec = 1240
        at = 1240.5
        assert _spin_until(executor, all_there)
    finally:
        executor.shutdown()
        publisher.destroy_node()
