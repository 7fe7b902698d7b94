"""``rpm-ros play``: a reader that joins late still gets every message."""

import threading
import time

import rclpy
from ros_helpers import ros  # noqa: F401 (ros: rclpy context)


def test_play_waits_for_a_late_subscriber_and_it_gets_every_message(corridor_run):
    from nav_msgs.msg import Odometry
    from rosbags.highlevel import AnyReader
    from rpm_ros.nodes import qos
    from rpm_ros.nodes.player import play

    bag = corridor_run / 'sim' / 'run'
    with AnyReader([bag]) as reader:
        recorded = sum(c.msgcount for c in reader.connections if c.topic == '/Odometry')
    player, reader_node = rclpy.create_node('player'), rclpy.create_node('late_reader')
    sent = []
    thread = threading.Thread(
        target=lambda: sent.append(
            play(str(bag), rate=4.0, clock=False, topics=['/Odometry'], node=player,
                 start_delay=0.5)
        )
    )
    thread.start()
    time.sleep(2.0)  # the player is up and has nobody to send to
    got = []
    reader_node.create_subscription(Odometry, '/Odometry', got.append, qos.ODOMETRY)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (thread.is_alive() or len(got) < recorded):
        rclpy.spin_once(reader_node, timeout_sec=0.05)
    thread.join()
    assert sent == [recorded] and len(got) == recorded
    player.destroy_node()
    reader_node.destroy_node()


def test_play_runs_the_clock_on_between_messages_and_never_past_the_next(corridor_run):
    from rosgraph_msgs.msg import Clock
    from rosbags.highlevel import AnyReader
    from rpm_ros.nodes.player import play

    bag = corridor_run / 'sim' / 'run'
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/Odometry']
        times = [t * 1e-9 for _, t, _ in reader.messages(connections=conns)]
    player, clock_node = rclpy.create_node('player'), rclpy.create_node('clock_reader')
    ticks = []
    clock_node.create_subscription(
        Clock, '/clock', lambda m: ticks.append(m.clock.sec + m.clock.nanosec * 1e-9), 100
    )
    thread = threading.Thread(
        target=lambda: play(str(bag), rate=1.0, clock=True, topics=['/Odometry'], node=player,
                            start_delay=0.5, wait_subscribers=0.0, clock_hz=50.0)
    )
    thread.start()
    while thread.is_alive():
        rclpy.spin_once(clock_node, timeout_sec=0.02)
    for _ in range(50):
        rclpy.spin_once(clock_node, timeout_sec=0.02)
    thread.join()
    during = [c for c in ticks if c <= times[-1] + 1e-6]
    # 10 Hz odometry: a message every 100 ms, a clock tick every 20 ms between them
    between = [c for c in during if min(abs(c - t) for t in times) > 1e-6]
    assert len(between) >= len(times)
    assert all(b >= a for a, b in zip(during, during[1:]))
    assert all(min(abs(c - t) for c in during) < 1e-6 for t in times)  # and with each message
    player.destroy_node()
    clock_node.destroy_node()


def test_play_refuses_a_clock_rate_out_of_range_and_names_it(corridor_run):
    import pytest
    from rpm_ros.errors import ConfigError
    from rpm_ros.nodes.player import play

    player = rclpy.create_node('player')
    for hz in (-1.0, float('nan'), float('inf')):
        with pytest.raises(ConfigError, match='clock_hz: expected 0'):
            play(str(corridor_run / 'sim' / 'run'), clock=True, node=player, clock_hz=hz)
    player.destroy_node()
