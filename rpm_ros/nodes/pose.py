"""
``pose_interpolator``: odometry -> the pose of each radar at every chirp of every frame.

Subscribes to odometry (``/Odometry``, FAST-LIO frames) and each radar's
``<radar>/frame_info`` and ``<radar>/chirp_config``; publishes
``<radar>/chirp_poses`` (sensor_msgs/PointCloud2 of poses: x, y, z [m] and
qx, qy, qz, qw, float64; loops x slots poses in firing order, stamped with
the frame). A frame waits for odometry newer
than its last chirp (no extrapolation); frames whose odometry bracket is too
wide, or still without newer odometry after ``odometry_timeout`` (wall
time), are dropped with a warning; frames a radar never announced (a stamp
gap of more than one frame period) are counted and logged; a jump back in
time (a bag loop) resets the buffer.

Each subscription has its own mutually exclusive callback group (its
messages stay in order) and the callbacks share a lock, so a busy stream cannot
starve another.
"""

from __future__ import annotations

from collections import deque
import itertools
import threading
import time

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup as Serial
from rclpy.event_handler import SubscriptionEventCallbacks
from rpm_ros.errors import PoseError, RpmError
from rpm_ros.io.radar_frames import parse_chirp_config
from rpm_ros.node_config import PoseNodeParams
from rpm_ros.nodes import qos
from rpm_ros.nodes.diagnostics import Diagnostics
from rpm_ros.nodes.in_process import Inlets, Outlet
from rpm_ros.nodes.lifecycle import ManagedNode
from rpm_ros.nodes.messages import from_time, handed_poses, poses_message
from rpm_ros.nodes.parameters import declare_node, declare_radar
from rpm_ros.poses.chirp_poses import chirp_radar_poses
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.stage_times import StageTimes
from rpm_ros.topics import CONFIG_TOPIC, INFO_TOPIC, POSES_TOPIC
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header, String


class PoseInterpolator(ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('pose_interpolator', **kwargs)
        self.params, radars, odom_topic, config = declare_node(self, PoseNodeParams, ('pose',))
        self.config = config.pose
        self.extrinsics = {r: declare_radar(self, r).body_T_radar for r in radars}
        self.profiles: dict[str, object] = {}
        self.pending: deque[tuple[float, str, Header, float]] = (
            deque()
        )  # stamp, radar, header, arrival (wall)
        self.last_frame: dict[str, float] = {}
        self.lock = threading.Lock()
        self.odom: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self.frame_id = 'camera_init'
        self.diag = Diagnostics(self)
        self.stages = StageTimes()
        self.stages.watch_on(self.diag)
        self.pubs = {
            r: Outlet(
                qos.publisher(self, PointCloud2, f'{r}/{POSES_TOPIC}', qos.UPDATES),
                poses_message,
            )
            for r in radars
        }
        self.inlets = Inlets(self)  # frame_info from an ingest node of this process, handed
        self.odom_topic = odom_topic
        self.radar_names = radars
        self.config_topics = {}  # each radar's resolved chirp_config topic, for the log
        self.while_active(self._subscribe)
        self.get_logger().info(f'interpolating {odom_topic} for radars {radars}')
        self.autostart()

    def outlets(self) -> list[Outlet]:
        """Return the topics this node hands to the nodes of its process (its chirp poses)."""
        return list(self.pubs.values())

    def _subscribe(self) -> list:
        """Return the subscriptions and timer of an active node (odometry, frames, timeouts)."""
        made = [
            self.create_subscription(
                Odometry,
                self.odom_topic,
                self._on_odom,
                qos.ODOMETRY_BEST_EFFORT if self.params['odometry_best_effort'] else qos.ODOMETRY,
                callback_group=Serial(),
                event_callbacks=SubscriptionEventCallbacks(
                    incompatible_qos=self._odom_incompatible
                ),
            )
        ]
        for r in self.radar_names:
            made.append(
                qos.radar_subscription(self, r, String, CONFIG_TOPIC, self._on_config, qos.LATCHED)
            )
            self.config_topics[r] = made[-1].topic_name
            made += self.inlets.subscribe(r, Header, INFO_TOPIC, self._on_frame, qos.UPDATES)
        made.append(
            self.create_timer(1.0, self._expire, callback_group=Serial(), clock=qos.steady_clock())
        )
        return made

    def cleanup(self) -> None:
        """Forget the odometry and the frames waiting for it."""
        with self.lock:
            self.odom.clear()
            self.pending.clear()
            self.last_frame.clear()

    def _on_config(self, radar: str, msg: String) -> None:
        try:
            profile = parse_chirp_config(msg.data, f'{radar}/{CONFIG_TOPIC}')[0]
        except RpmError as exc:
            self.diag.drop('config', str(exc))
            return
        with self.lock:
            self.profiles[radar] = profile

    def _odom_incompatible(self, info) -> None:
        """
        Report a publisher on the odometry topic whose QoS this subscription cannot match.

        Counted (``odometry_incompatible``) and logged as an error, with a hint where the
        publisher is best effort.
        """
        self.diag.count('odometry_incompatible')
        policy = getattr(info.last_policy_kind, 'name', str(info.last_policy_kind))
        hint = (
            ' (it publishes best effort: set odometry_best_effort: true)'
            if 'RELIABILITY' in policy.upper() and not self.params['odometry_best_effort']
            else ''
        )
        self.get_logger().error(
            f"{self.odom_topic}: a publisher's QoS is incompatible with this subscription's "
            f'({policy}){hint}; its odometry never arrives'
        )

    def _on_odom(self, msg: Odometry) -> None:
        with self.lock:
            self._add_odom(msg)

    def _add_odom(self, msg: Odometry) -> None:
        t = from_time(msg.header.stamp)
        self.diag.count('odometry')
        if self.odom and t <= self.odom[-1][0]:
            if t < self.odom[-1][0] - 0.5:
                self.get_logger().warning(
                    f'odometry jumped back {self.odom[-1][0] - t:.2f} s (bag loop?): reset'
                )
                self.odom.clear()
                self.pending.clear()
                self.last_frame.clear()
            else:
                self.diag.drop(
                    'odometry', f'odometry stamp {t:.6f} not after {self.odom[-1][0]:.6f}'
                )
                return
        self.frame_id = msg.header.frame_id or self.frame_id
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        self.odom.append((t, np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])))
        while self.odom and self.odom[0][0] < t - self.params['buffer_seconds']:
            self.odom.popleft()
        self._release()

    def _on_frame(self, radar: str, header: Header) -> None:
        with self.lock:
            t = from_time(header.stamp)
            self.diag.count(f'frames_{radar}')
            self._check_gap(radar, t)
            self.pending.append((t, radar, header, time.monotonic()))
            most = self.max_pending()
            if len(self.pending) > most:
                t, r, _, _ = self.pending.popleft()
                self.diag.drop(
                    'no_odometry',
                    f'{r} frame {t:.6f}: {most} newer frames wait for odometry '
                    f'(odometry_timeout {self.params["odometry_timeout"]:g} s of frames)',
                )
            self._release()

    def max_pending(self) -> int:
        """
        Return how many frames may wait for odometry: ``odometry_timeout`` of frames, and a second.

        So that a frame is dropped by its timeout, not crowded out by the frames behind it.
        """
        return qos.frames_in(
            self.params['odometry_timeout'] + 1.0, self.profiles.values(), len(self.pubs)
        )

    def _check_gap(self, radar: str, t: float) -> None:
        """
        Count frames missing between this radar's previous announced stamp and ``t``.

        Frames lost in transport, or never captured.
        """
        last, profile = self.last_frame.get(radar), self.profiles.get(radar)
        self.last_frame[radar] = t if last is None else max(last, t)
        if last is None or profile is None or t <= last:
            return
        missing = int(round((t - last) / profile.frame_period)) - 1
        if missing > 0:
            self.diag.count('frames_missing', missing)
            self.get_logger().warning(
                f'{radar}/{INFO_TOPIC}: {missing} frame(s) between {last:.3f} and '
                f'{t:.3f} s never announced (frame period {profile.frame_period:.3f} s)',
                throttle_duration_sec=2.0,
            )

    def _expire(self) -> None:
        """
        Drop frames that waited ``odometry_timeout`` [s, wall] for odometry.

        Odometry newer than their last chirp, which they need.
        """
        with self.lock:
            now, newest = time.monotonic(), (self.odom[-1][0] if self.odom else None)
            for item in [x for x in self.pending if now - x[3] > self.params['odometry_timeout']]:
                self.pending.remove(item)
                if item[1] not in self.profiles:  # its chirp times are unknown, not its odometry
                    self.diag.drop(
                        'no_config',
                        f'{item[1]} frame {item[0]:.3f} s: no chirp configuration arrived on '
                        f'{self.config_topics.get(item[1], item[1] + "/" + CONFIG_TOPIC)} within '
                        f'{self.params["odometry_timeout"]:g} s '
                        '(the ingest publishes it, latched; a bag must hold it)',
                    )
                    continue
                have = (
                    f'newest odometry {newest:.3f} s' if newest is not None else 'no odometry yet'
                )
                self.diag.drop(
                    'no_odometry',
                    f'{item[1]} frame {item[0]:.3f} s: no odometry after its last chirp '
                    f'within {self.params["odometry_timeout"]:g} s ({have})',
                )
            self.diag.set('waiting_for_odometry', len(self.pending))

    def _release(self) -> None:
        if len(self.odom) < 2:
            return
        newest = self.odom[-1][0]
        ready = sorted(
            (
                x
                for x in self.pending
                if self._last_chirp(x) is not None and self._last_chirp(x) <= newest
            ),
            key=lambda x: (x[0], x[1]),
        )
        if not ready:
            return
        stamps = np.fromiter((o[0] for o in self.odom), np.float64, len(self.odom))
        for item in ready:
            self.pending.remove(item)
            t, radar, header, _ = item
            try:
                with self.stages.stage('pose_interpolation'):
                    poses = chirp_radar_poses(
                        self._track_around(
                            stamps, t + self.config.time_offset, self._last_chirp(item)
                        ),
                        t,
                        self.profiles[radar],
                        self.extrinsics[radar],
                        self.config.max_gap,
                        self.config.time_offset,
                        self.config.interpolation,
                    )
            except PoseError as exc:
                self.diag.drop('pose', f'{radar} frame {t:.6f}: {exc}')
                continue
            with self.stages.stage('poses_message'):  # handed in process, built for DDS readers
                self.pubs[radar].publish(
                    handed_poses(poses.reshape(-1, 4, 4), header.stamp, self.frame_id)
                )
            self.diag.count('published')

    def _track_around(self, stamps: np.ndarray, first: float, last: float) -> PoseTrack:
        """
        Return the odometry samples that bracket ``first`` .. ``last`` [s], and two more each side.

        The cubic's velocities read a sample's neighbours: the same poses as the whole buffer
        gives, without rebuilding it.
        """
        a = max(int(np.searchsorted(stamps, first, side='right')) - 3, 0)
        b = min(int(np.searchsorted(stamps, last, side='left')) + 3, len(stamps))
        window = list(itertools.islice(self.odom, a, b))
        return PoseTrack(
            stamps[a:b],
            np.array([o[1] for o in window]).reshape(-1, 3),
            np.array([o[2] for o in window]).reshape(-1, 4),
        )

    def _last_chirp(self, item) -> float | None:
        profile = self.profiles.get(item[1])
        if profile is None:
            return None
        return item[0] + self.config.time_offset + float(profile.chirp_start_times()[-1, -1])


def main(args=None) -> int:
    """Return the executable: exits 2 on a configuration error, so launch reports it."""
    from rpm_ros.nodes.executor import run_nodes

    return run_nodes(args, [PoseInterpolator])
