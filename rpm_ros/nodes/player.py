"""
``rpm-ros play BAG``: publish a rosbag2's topics at their recorded pace, with ``/clock``.

Pip-installed ROS 2 has no ``ros2 bag``. Messages are republished as the
stored CDR bytes (no per-field conversion), with each connection's recorded
QoS durability (latched topics stay latched).
"""

from __future__ import annotations

import importlib
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosgraph_msgs.msg import Clock
from rpm_ros.errors import BagError
from rpm_ros.nodes.messages import to_time


def _msg_class(msgtype: str):
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _qos(conn) -> QoSProfile:
    latched = any(
        getattr(q, 'durability', None) == QosDurability.TRANSIENT_LOCAL
        for q in conn.ext.offered_qos_profiles
    )
    return QoSProfile(
        depth=1 if latched else 20,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def play(
    bag: str,
    rate: float = 1.0,
    clock: bool = True,
    topics: list[str] | None = None,
    start_delay: float = 1.0,
    node=None,
    wait_subscribers: float = 0.0,
) -> int:
    """
    Publish the bag.

    Returns the number of messages sent. Creates its own node unless given one.

    ``wait_subscribers`` [s]: first wait up to this long until every topic has a subscriber
    (volatile messages sent before discovery completes are lost).
    """
    import contextlib
    from pathlib import Path

    from rosbags.highlevel import AnyReaderError

    if not Path(bag).exists():
        raise BagError(
            f'{bag}: no such bag (a rosbag2 folder with metadata.yaml, or an .mcap or .db3 file)'
        )
    own = node is None
    if own:
        rclpy.init()
        node = rclpy.create_node('rpm_ros_player')
    try:
        try:
            reader = AnyReader([Path(bag)])
            reader.open()
        except (AnyReaderError, FileNotFoundError) as exc:
            raise BagError(f'{bag}: not a readable rosbag2 ({exc})') from None
        with contextlib.closing(reader):
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            if not conns:
                raise BagError(
                    f'{bag}: none of the topics {topics} (has '
                    f'{sorted({c.topic for c in reader.connections})})'
                )
            pubs = {}
            for c in conns:
                if c.topic not in pubs:
                    pubs[c.topic] = node.create_publisher(_msg_class(c.msgtype), c.topic, _qos(c))
            clock_pub = node.create_publisher(Clock, '/clock', 10) if clock else None
            deadline = time.monotonic() + wait_subscribers
            while time.monotonic() < deadline and any(
                p.get_subscription_count() == 0 for p in pubs.values()
            ):
                time.sleep(0.1)
            time.sleep(
                start_delay
            )  # let the matched subscriptions settle before the first message
            t_wall0, t_bag0, sent = time.monotonic(), None, 0
            for conn, t_ns, raw in reader.messages(connections=conns):
                t = t_ns * 1e-9
                if t_bag0 is None:
                    t_bag0 = t
                wait = (t - t_bag0) / rate - (time.monotonic() - t_wall0)
                if wait > 0:
                    time.sleep(wait)
                if clock_pub is not None:
                    clock_pub.publish(Clock(clock=to_time(t)))
                pubs[conn.topic].publish(bytes(raw))
                sent += 1
            if (
                clock_pub is not None and t_bag0 is not None
            ):  # let timers run past the last message
                for k in range(1, 21):
                    time.sleep(0.1 / rate)
                    clock_pub.publish(Clock(clock=to_time(t + 0.1 * k)))
            return sent
    finally:
        if own:
            node.destroy_node()
            rclpy.shutdown()
