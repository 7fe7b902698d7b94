"""``pose_interpolator``: odometry -> the pose of each radar at every chirp of every frame.

Subscribes to odometry (``/Odometry``, FAST-LIO frames) and each radar's
``<radar>/frame_info`` and ``<radar>/chirp_config``; publishes
``<radar>/chirp_poses`` (geometry_msgs/PoseArray, loops x slots poses in
firing order, stamped with the frame). A frame waits for odometry newer
than its last chirp (no extrapolation); frames whose odometry bracket is too
wide or missing are dropped with a warning; a jump back in time (a bag
loop) resets the buffer.
"""
from __future__ import annotations

from collections import deque

import numpy as np
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Header, String

from rpm_ros.errors import PoseError, RpmError
from rpm_ros.io.radar_frames import CONFIG_TOPIC, parse_chirp_config
from rpm_ros import node_params as node_keys
from rpm_ros.nodes import qos
from rpm_ros.nodes.diagnostics import Diagnostics
from rpm_ros.nodes.ingest import FRAME_INFO_TOPIC
from rpm_ros.nodes.messages import from_time, poses_to_msg
from rpm_ros.nodes.parameters import declare_node, declare_radar
from rpm_ros.poses.chirp_poses import chirp_radar_poses
from rpm_ros.poses.interpolation import PoseTrack

POSES_TOPIC = "chirp_poses"
MAX_PENDING = 50


class PoseInterpolator(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("pose_interpolator", **kwargs)
        self.p, radars, odom_topic, config = declare_node(self, node_keys.POSE, ("pose",))
        self.config = config.pose
        self.extrinsics = {r: declare_radar(self, r).body_T_radar for r in radars}
        self.profiles: dict[str, object] = {}
        self.pending: deque[tuple[float, str, Header]] = deque()
        self.odom: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self.frame_id = "camera_init"
        self.diag = Diagnostics(self)
        self.pubs = {r: self.create_publisher(PoseArray, f"{r}/{POSES_TOPIC}", qos.UPDATES) for r in radars}
        self.create_subscription(Odometry, odom_topic, self._on_odom, qos.ODOMETRY)
        for r in radars:
            self.create_subscription(String, f"{r}/{CONFIG_TOPIC}", lambda m, r=r: self._on_config(r, m), qos.LATCHED)
            self.create_subscription(Header, f"{r}/{FRAME_INFO_TOPIC}", lambda m, r=r: self._on_frame(r, m), qos.UPDATES)
        self.get_logger().info(f"interpolating {odom_topic} for radars {radars}")

    def _on_config(self, radar: str, msg: String) -> None:
        try:
            self.profiles[radar] = parse_chirp_config(msg.data, f"{radar}/{CONFIG_TOPIC}")[0]
        except RpmError as exc:
            self.diag.drop("config", str(exc))

    def _on_odom(self, msg: Odometry) -> None:
        t = from_time(msg.header.stamp)
        if self.odom and t <= self.odom[-1][0]:
            if t < self.odom[-1][0] - 0.5:
                self.get_logger().warning(f"odometry jumped back {self.odom[-1][0] - t:.2f} s (bag loop?): reset")
                self.odom.clear()
                self.pending.clear()
            else:
                self.diag.drop("odometry", f"odometry stamp {t:.6f} not after {self.odom[-1][0]:.6f}")
                return
        self.frame_id = msg.header.frame_id or self.frame_id
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        self.odom.append((t, np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])))
        while self.odom and self.odom[0][0] < t - self.p["buffer_seconds"]:
            self.odom.popleft()
        self._release()

    def _on_frame(self, radar: str, header: Header) -> None:
        self.pending.append((from_time(header.stamp), radar, header))
        if len(self.pending) > MAX_PENDING:
            t, r, _ = self.pending.popleft()
            self.diag.drop("no_odometry", f"{r} frame {t:.6f}: no odometry newer than it arrived in time")
        self._release()

    def _release(self) -> None:
        if len(self.odom) < 2:
            return
        newest = self.odom[-1][0]
        ready = sorted(x for x in self.pending if self._last_chirp(x) is not None and self._last_chirp(x) <= newest)
        if not ready:
            return
        track = PoseTrack(np.array([o[0] for o in self.odom]), np.array([o[1] for o in self.odom]),
                          np.array([o[2] for o in self.odom]))
        for item in ready:
            self.pending.remove(item)
            t, radar, header = item
            try:
                poses = chirp_radar_poses(track, t, self.profiles[radar], self.extrinsics[radar],
                                          self.config.max_gap, self.config.time_offset)
            except PoseError as exc:
                self.diag.drop("pose", f"{radar} frame {t:.6f}: {exc}")
                continue
            self.pubs[radar].publish(poses_to_msg(poses.reshape(-1, 4, 4), header.stamp, self.frame_id))
            self.diag.count("published")

    def _last_chirp(self, item) -> float | None:
        profile = self.profiles.get(item[1])
        if profile is None:
            return None
        return item[0] + self.config.time_offset + float(profile.chirp_start_times()[-1, -1])


def main(args=None) -> None:
    from rpm_ros.nodes.graph import run_nodes
    run_nodes(args, [PoseInterpolator])
