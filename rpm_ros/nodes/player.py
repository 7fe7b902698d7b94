"""
``rpm-ros play BAG``: publish a rosbag2's topics at their recorded pace, with ``/clock``.

Pip-installed ROS 2 has no ``ros2 bag``. Messages are republished as the
stored CDR bytes (no per-field conversion), with each connection's recorded
QoS durability (latched topics stay latched) and a history of
:data:`HISTORY_SECONDS` of each topic's messages, so a reader held up that
long loses none. Playing starts once every topic has a subscriber (volatile
messages sent before a reader matched are lost), or after ``wait_subscribers``
seconds, naming the topics nobody reads.
"""

from __future__ import annotations

import importlib
import math
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosgraph_msgs.msg import Clock
from rpm_ros.errors import BagError, ConfigError
from rpm_ros.nodes import qos
from rpm_ros.nodes.messages import to_time


# of each topic's messages kept for a reader held up, or one whose acknowledgement is late: a
# message lost on the way (a fragment of a 12.6 MB raw frame) is sent again after the writer's
# next heartbeat, 3 s later in Fast DDS, and must still be in the history then [s]
HISTORY_SECONDS = 5.0
MAX_CLOCK_HZ = 1000.0  # /clock between messages at most this often [Hz of wall time]


def _msg_class(msgtype: str):
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _qos(conn, rate: float) -> QoSProfile:
    """Return the QoS to replay ``conn`` with; ``rate``: its messages per second in the bag."""
    latched = any(
        getattr(q, 'durability', None) == QosDurability.TRANSIENT_LOCAL
        for q in conn.ext.offered_qos_profiles
    )
    return QoSProfile(
        depth=1 if latched else max(100, math.ceil(HISTORY_SECONDS * rate)),
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _wait_until(
    due: float, clock_pub, clock_hz: float, t_wall0: float, t_bag0: float, rate: float
) -> None:
    """
    Sleep until ``due`` (monotonic [s]), publishing /clock on a ``1 / clock_hz`` s grid meanwhile.

    The ticks fall at ``t_wall0 + k / clock_hz``, whatever the messages between them; the clock
    each publishes is the bag's time at that instant (``t_bag0`` at ``t_wall0``, advancing
    ``rate`` bag seconds per second), so it never passes the time of the message that is due.
    """
    if clock_pub is None or clock_hz <= 0:
        time.sleep(max(due - time.monotonic(), 0.0))
        return
    period = 1.0 / clock_hz
    while (now := time.monotonic()) < due:
        tick = t_wall0 + math.ceil((now - t_wall0) / period) * period
        if tick >= due:
            time.sleep(due - now)
            return
        time.sleep(max(tick - now, 0.0))
        if (now := time.monotonic()) < due:
            clock_pub.publish(Clock(clock=to_time(t_bag0 + (now - t_wall0) * rate)))


def play(
    bag: str,
    rate: float = 1.0,
    clock: bool = True,
    topics: list[str] | None = None,
    start_delay: float = 2.0,
    node=None,
    wait_subscribers: float = 30.0,
    log=None,
    clock_hz: float = 40.0,
) -> int:
    """
    Publish the bag.

    Returns the number of messages sent. Creates its own node unless given one.

    ``wait_subscribers`` [s]: first wait up to this long until every topic has a subscriber
    (volatile messages sent before discovery completes are lost); 0: play at once. ``log``: where
    the topics still unread when playing starts are named (default: stderr). ``clock_hz`` [Hz of
    wall time]: with ``clock``, /clock goes out at this rate between messages as well as with
    each one, so that sim time runs on between them as ``ros2 bag play --clock`` has it.
    """
    import sys

    import contextlib
    from pathlib import Path

    from rosbags.highlevel import AnyReaderError

    if not Path(bag).exists():
        raise BagError(
            f'{bag}: no such bag (a rosbag2 folder with metadata.yaml, or an .mcap or .db3 file)'
        )
    if not 0.0 <= clock_hz <= MAX_CLOCK_HZ:  # also NaN
        raise ConfigError(
            f'clock_hz: expected 0 (only with each message) to {MAX_CLOCK_HZ:g} Hz, got {clock_hz}'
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
            seconds = max((reader.end_time - reader.start_time) * 1e-9, 1e-3)
            counts: dict[str, int] = {}
            for c in conns:
                counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
            for c in conns:
                if c.topic not in pubs:
                    pubs[c.topic] = qos.publisher(
                        node, _msg_class(c.msgtype), c.topic, _qos(c, counts[c.topic] / seconds)
                    )
            clock_pub = qos.publisher(node, Clock, '/clock', 10) if clock else None
            deadline = time.monotonic() + wait_subscribers
            while time.monotonic() < deadline and any(
                p.get_subscription_count() == 0 for p in pubs.values()
            ):
                time.sleep(0.1)
            unread = sorted(t for t, p in pubs.items() if p.get_subscription_count() == 0)
            if unread and wait_subscribers > 0:
                print(
                    f'rpm-ros play: no subscriber after {wait_subscribers:g} s on '
                    f'{", ".join(unread)}; playing anyway (their messages reach no one)',
                    file=log or sys.stderr,
                )
            time.sleep(
                start_delay
            )  # let the matched subscriptions settle before the first message
            t_wall0, t_bag0, sent = time.monotonic(), None, 0
            for conn, t_ns, raw in reader.messages(connections=conns):
                t = t_ns * 1e-9
                if t_bag0 is None:
                    t_bag0 = t
                _wait_until(
                    t_wall0 + (t - t_bag0) / rate, clock_pub, clock_hz, t_wall0, t_bag0, rate
                )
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
            _wait_acknowledged(pubs, log)
            return sent
    finally:
        if own:
            node.destroy_node()
            rclpy.shutdown()


def _wait_acknowledged(pubs: dict, log=None, seconds: float = 30.0) -> None:
    """
    Wait until every reliable subscriber has acknowledged every message (``seconds`` at most).

    A player that exits with a large message still in flight (a raw frame's last fragments)
    would lose it; a topic still unacknowledged then is named.
    """
    import sys

    from rclpy.duration import Duration

    deadline = time.monotonic() + seconds
    for topic, pub in pubs.items():
        left = max(deadline - time.monotonic(), 0.0)
        if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            print(
                f'rpm-ros play: {topic}: not every subscriber acknowledged the last messages '
                f'within {seconds:g} s',
                file=log or sys.stderr,
            )
