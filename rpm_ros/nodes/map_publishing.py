"""
Publishing what the occupancy node has mapped: ``map``, ``map_metadata``, ``map_updates``.

:class:`MapPublishing` is the part of :class:`~rpm_ros.nodes.occupancy.OccupancyMapper` that
sends the map as soon as an update has changed it, at most once every ``publish_period``: what
waited goes out from the node's worker thread when the period ends (:meth:`publish_wait`, the
worker's ``wake_in``), so no timer wakes the executor. ``map`` is latched, so a late subscriber
gets the current one; ``map_updates`` carries the window of cells that changed, where map_msgs
is importable. Each frame's latency, from its stamp to the first ``map`` that holds its update,
is kept for ``map_latency_p95_s``.
"""

from __future__ import annotations

import time

import numpy as np
from rpm_ros.nodes.diagnostics import CLOCK_MISMATCH
from rpm_ros.nodes.messages import byte_array, occupancy_grid
from rpm_ros.occupancy.export import changed_window, occupancy_grid_data


try:  # map_msgs is not part of the pip-installed ROS 2; a full install has it
    from map_msgs.msg import OccupancyGridUpdate
except ImportError:
    OccupancyGridUpdate = None


MAP_LATENCY_FRAMES = 1000  # the map's latency: its 95th percentile over this many frames


class MapPublishing:
    """
    The occupancy node's map publishing.

    Reads the node's ``occupancy``, ``config``, ``params``, ``map_lock``, ``stages``, ``worker``,
    its publishers ``map_pub``, ``meta_pub``, ``update_pub``, and keeps ``changed``,
    ``published_once``, ``published_at`` and ``map_latencies``.
    """

    def _period_over(self) -> bool:
        return time.monotonic() - self.published_at >= self.params['publish_period']

    def publish_wait(self) -> float | None:
        """
        Return how long the map that changed waits to go out [s]; None where nothing waits.

        Nothing goes out while the node is not active.
        """
        if not self.changed or self.lifecycle_state != 'active':
            return None
        return max(0.0, self.published_at + self.params['publish_period'] - time.monotonic())

    def mark_changed(self) -> None:
        """Say the map changed outside an update (reset, resume): out at the period's end."""
        self.changed = True
        self.worker.notify()

    def grid_message(self, grid=None):
        grid = self.occupancy.grid() if grid is None else grid
        return grid, *occupancy_grid(
            grid, occupancy_grid_data(grid, self.config.export), self.get_clock().now().to_msg()
        )

    def _publish(self, force: bool = False, grid=None) -> None:
        """
        Publish the map when it changed, whether or not anyone subscribes.

        The latched message is what a late subscriber gets first. ``grid``: publish this one (the
        map just saved) instead of the live one.
        """
        with self.map_lock, self.stages.stage('map_message'):
            if not force and not self.changed and self.published_once:
                return
            _, msg, info = self.grid_message(grid)
            window = (info.width, info.height, info.origin.position.x, info.origin.position.y)
            data = np.frombuffer(msg.data, np.int8).reshape(info.height, info.width)
            if (
                self.update_pub is not None
                and self.published_once
                and window == getattr(self, '_window', None)
            ):
                changed = changed_window(self._published, data)  # only the cells that changed
                if changed is not None:
                    x, y, w, h = changed
                    self.update_pub.publish(
                        OccupancyGridUpdate(
                            header=msg.header,
                            x=x,
                            y=y,
                            width=w,
                            height=h,
                            data=byte_array('b', data[y: y + h, x: x + w]),
                        )
                    )
            self._window, self._published = window, data.copy()
            self.map_pub.publish(msg)  # latched: what a subscriber that joins later gets first
            self.meta_pub.publish(info)
            self.changed, self.published_once = False, True
            self.published_at = time.monotonic()
            self._map_latency(self.get_clock().now().nanoseconds * 1e-9)

    def _map_latency(self, now: float) -> None:
        """
        Keep the latency of each frame the map just published holds for the first time [s].

        ``now`` less the frame's stamp, on the node's clock; a stamp more than
        :data:`~rpm_ros.nodes.diagnostics.CLOCK_MISMATCH` away is another clock's and is not kept
        (the SAR node says so).
        """
        stamps = self.occupancy.updated_stamps
        while stamps:
            latency = now - stamps.popleft()
            if abs(latency) <= CLOCK_MISMATCH:
                self.map_latencies.append(latency)

    def map_latency_p95(self) -> float | None:
        """
        Return the 95th percentile of the map's latency over the last frames [s]; None before any.

        From a frame's stamp to the first ``/map`` message that holds its update.
        """
        with self.map_lock:
            if not self.map_latencies:
                return None
            return float(np.percentile(np.asarray(self.map_latencies), 95))
