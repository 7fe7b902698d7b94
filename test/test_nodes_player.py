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
