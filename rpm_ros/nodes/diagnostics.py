"""
A small diagnostics publisher: counters and latest latency per node on /diagnostics.

The level is WARN while inputs are being dropped and OK again once none has been for
:data:`QUIET_PERIOD`; the counters keep every drop since start.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rpm_ros.nodes.qos import publisher, steady_clock


QUIET_PERIOD = 10.0  # seconds without a drop after which the level is OK again [s]

CLOCK_MISMATCH = 60.0  # a frame stamped further than this from the node's clock: another clock [s]


class Diagnostics:
    """
    Counts (received, processed, dropped by reason), latency [s] and queue depth.

    Published every period.
    """

    def __init__(self, node, period: float = 2.0) -> None:
        self.node = node
        self.counts: dict[str, int] = {}
        self.values: dict[str, float] = {}
        # key -> callable returning the value at publish time, or None for none yet
        self.watched: dict = {}
        self.watched_many: list = []  # callables returning {key: value} at publish time
        self.last_drop: float | None = None  # when the last input was dropped [s, steady]
        self.pub = publisher(node, DiagnosticArray, '/diagnostics', 10)
        self.timer = node.create_timer(period, self.publish, clock=steady_clock())

    def count(self, key: str, n: int = 1) -> None:
        self.counts[key] = self.counts.get(key, 0) + n

    def set(self, key: str, value: float) -> None:  # noqa: A003 (a gauge is set)
        self.values[key] = float(value)

    def watch(self, key: str, read) -> None:
        """Publish ``read()`` under ``key`` each period (skipped while it returns None)."""
        self.watched[key] = read

    def watch_many(self, read) -> None:
        """Publish every ``{key: value}`` that ``read()`` returns, each period."""
        self.watched_many.append(read)

    def drop(self, reason: str, message: str) -> None:
        """Count a dropped input and log why (throttled by rclpy's logger)."""
        self.count(f'dropped_{reason}')
        self.last_drop = time.monotonic()
        self.node.get_logger().warning(f'dropped: {message}', throttle_duration_sec=2.0)

    def level(self) -> tuple[bytes, str]:
        """Return the status level and message: WARN while drops happen, OK after a quiet time."""
        dropped = sum(v for k, v in self.counts.items() if k.startswith('dropped'))
        if not dropped:
            return DiagnosticStatus.OK, 'ok'
        ago = time.monotonic() - self.last_drop
        if ago < QUIET_PERIOD:
            return DiagnosticStatus.WARN, f'{dropped} dropped, the last {ago:.0f} s ago'
        return DiagnosticStatus.OK, f'ok ({dropped} dropped since start, none for {ago:.0f} s)'

    def in_resumed_state(self, what: str, stamp: float, resumed: float | None) -> bool:
        """
        Return whether ``what`` stamped ``stamp`` [s] is in the state resumed up to ``resumed``.

        Such input is skipped, counted (``skipped_in_state``) and named in the log, throttled.
        """
        if resumed is None or stamp > resumed:
            return False
        self.count('skipped_in_state')
        self.node.get_logger().warning(
            f'{what} {stamp:.3f} s: not after the last frame of the resumed state '
            f'({resumed:.3f} s), skipped (another recording? start without resume_from)',
            throttle_duration_sec=10.0,
        )
        return True

    def summary(self) -> str:
        """One line of counters, for the log at shutdown."""
        return ', '.join(f'{k}={v}' for k, v in sorted(self.counts.items())) or 'nothing counted'

    def publish(self) -> None:
        status = DiagnosticStatus(name=self.node.get_fully_qualified_name(), hardware_id='rpm_ros')
        status.level, status.message = self.level()
        for key, read in self.watched.items():
            value = read()
            if value is not None:
                self.values[key] = float(value)
        for read in self.watched_many:
            self.values.update((k, float(v)) for k, v in read().items())
        status.values = [
            KeyValue(key=k, value=str(v))
            for k, v in sorted({**self.counts, **self.values}.items())
        ]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
