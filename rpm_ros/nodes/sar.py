"""
``sar_backprojection``: raw frames + chirp poses -> incremental SAR map, for any number of radars.

Matches ``<radar>/adc_raw`` with ``<radar>/chirp_poses`` by stamp, back-projects
with the core's :class:`~rpm_ros.sar.integration.SarIntegration` (CPU or CUDA by
``sar.device``), and publishes
``<radar>/sar_update`` (sensor_msgs/PointCloud2: ix, iy int32; ``|M|``, ``Mn``,
the frame's contribution count and its own complex contribution, float64): every cell
the frame touched with its new totals, lossless (in one process the records themselves are
handed to the occupancy node, :mod:`~rpm_ros.nodes.in_process`). ``sar_image`` is a picture
of the amplitude for RViz. Frames wait in a bounded queue; when it is full
the oldest whole frame is dropped and counted, so the node never falls
behind without bound. A raw frame or chirp poses still without its partner
after ``match_timeout`` (wall time) is dropped and logged
(:mod:`~rpm_ros.nodes.frame_pairs`). ``projectors``
frames are back-projected at once, each in a worker thread with its share of
the cores, and go into the SAR map in the order they were taken: the map and
the updates are those of one frame after another.
"""

from __future__ import annotations

from pathlib import Path
import threading
import time
import warnings

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup as Serial
from rpm_ros.config import REAL_TIME_SAR
from rpm_ros.errors import ConfigError, RpmError
from rpm_ros.in_order import InOrder
from rpm_ros.io.radar_frames import (
    frame_from_image,
    frame_from_iq,
    parse_chirp_config,
)
from rpm_ros.node_config import SarNodeParams, STATE_HOME
from rpm_ros.nodes import qos
from rpm_ros.nodes.diagnostics import Diagnostics
from rpm_ros.nodes.frame_pairs import FramePairs
from rpm_ros.nodes.in_process import Inlets, Outlet
from rpm_ros.nodes.keeping_up import KeepingUp
from rpm_ros.nodes.lifecycle import ManagedNode
from rpm_ros.nodes.map_saving import answer_save_state, skipped_up_to
from rpm_ros.nodes.messages import (
    byte_array,
    cloud_message,
    from_time,
    handed_records,
    InProcessFrame,
    InProcessPoses,
    poses_from_msg,
    sar_update_records,
    stamp_key,
)
from rpm_ros.nodes.parameters import declare_node, declare_radar, on_runtime_change
from rpm_ros.nodes.qos import steady_clock
from rpm_ros.nodes.worker import Worker
from rpm_ros.occupancy.export import map_frame
from rpm_ros.radar.setup import RadarSetup
from rpm_ros.sar.integration import SarIntegration
from rpm_ros.sar.sar_map import SarMap
from rpm_ros.stage_times import BusyTime, StageTimes
from rpm_ros.topics import ADC_TOPIC, CONFIG_TOPIC, POSES_TOPIC, SAR_IMAGE_TOPIC, UPDATE_TOPIC
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
import torch


TOPIC_CHECK_PERIOD = 5.0  # how often radars without raw frames are looked for [s]


class SarBackprojection(KeepingUp, ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('sar_backprojection', **kwargs)
        self.params, radars, _, self.config = declare_node(
            self, SarNodeParams, ('sar', 'occupancy', 'export'), frozenset({'image_period'})
        )
        self.extrinsics = {r: declare_radar(self, r).body_T_radar for r in radars}
        self.radar_names = radars
        self.integration: SarIntegration | None = None  # built once every chirp_config is in
        self.odometry_frame: str | None = None  # the frame the chirp poses are in
        self.setups: dict[str, RadarSetup] = {}
        self.lock = threading.Lock()  # the setups, the integration, the pairs, the busy time
        self.diag = Diagnostics(self)
        self.pairs = FramePairs(radars, self.diag, self.params['queue_seconds'])
        self.stages = StageTimes()
        self.stages.watch_on(self.diag)
        self._warm_up()  # before any subscription exists: no frame waits on a compiler
        self.pubs = {
            r: Outlet(
                qos.publisher(self, PointCloud2, f'{r}/{UPDATE_TOPIC}', qos.UPDATES),
                cloud_message,
            )
            for r in radars
        }
        # raw frames and chirp poses by DDS, or handed by nodes of this process
        self.inlets = Inlets(self)
        self.heard: set[str] = set()  # radars whose raw frames have arrived
        self.while_active(self._subscribe)
        self.work_group = Serial()
        self.map_lock = threading.Lock()  # the workers write the SAR map, the image timer reads it
        self.order = InOrder()  # frames enter the SAR map in the order they were taken
        self.busy = BusyTime()
        self.workers = [
            Worker(
                'sar_backprojection' + (f'_{k}' if k else ''),
                self._process,
                lambda exc: self.get_logger().error(f'back-projection failed: {exc!r}'),
            )
            for k in range(self.params['projectors'])
        ]
        self.last_stamps: dict[str, float] = {}
        self.resumed_stamps: dict[str, float] = {}  # frames up to these are in the resumed state
        self.resumed = False
        self.create_service(
            Trigger, '~/save_state', self._save_state_srv, callback_group=self.work_group
        )
        self.image_pub = qos.publisher(self, Image, SAR_IMAGE_TOPIC, qos.LATCHED)
        self.image_timer = None
        self.while_active(lambda: self._image_every(self.params['image_period']))
        on_runtime_change(self, self._set_runtime)
        sar = self.config.sar
        chosen = (
            ' (sar.backend auto: '
            + (
                'exact on CUDA'
                if sar.backend == 'exact'
                else 'the real-time setting on the CPU: '
                + ', '.join(f'sar.{k} {getattr(sar, k)}' for k in REAL_TIME_SAR)
            )
            + ')'
            if self.get_parameter('sar.backend').value == 'auto'
            else ''
        )
        self.get_logger().info(
            f'back-projecting radars {radars} on {sar.device} with sar.backend {sar.backend}'
            + chosen
        )
        self.autostart()

    def _subscribe(self) -> list:
        """Return an active node's subscriptions and timers (its chirp configuration, frames)."""
        made = []
        for r in self.radar_names:
            made.append(
                qos.radar_subscription(self, r, String, CONFIG_TOPIC, self._on_config, qos.LATCHED)
            )
            made += self.inlets.subscribe(r, Image, ADC_TOPIC, self._on_frame, qos.RAW_FRAMES)
            made += self.inlets.subscribe(
                r, PointCloud2, POSES_TOPIC, self._on_poses, qos.UPDATES
            )
        made.append(
            self.create_timer(1.0, self._expire, callback_group=Serial(), clock=steady_clock())
        )
        made.append(
            self.create_timer(
                TOPIC_CHECK_PERIOD, self._check_topics, callback_group=Serial(),
                clock=steady_clock(),
            )
        )
        return made

    def cleanup(self) -> None:
        """Forget the SAR map and every frame waiting (the map is rebuilt on configuration)."""
        with self.lock, self.map_lock:
            self.integration = None
            self.setups.clear()
            self.pairs.clear()
            self.last_stamps.clear()
            self.resumed_stamps.clear()

    def _image_every(self, period: float) -> list:
        """
        Publish ``sar_image`` every ``period`` [s] (0: never) while active; return the timer.

        As a list: none where the period is 0 or the node is not active.
        """
        if period < 0:
            raise ConfigError(f'image_period must be 0 (never) or positive [s], found {period}')
        if self.image_timer is not None:
            self.destroy_timer(self.image_timer)
            self.image_timer = None
        if period > 0 and self.lifecycle_state in ('activating', 'active'):
            self.image_timer = self.create_timer(
                period, self._publish_image, callback_group=self.work_group, clock=steady_clock()
            )
            if self.lifecycle_state == 'active':  # changed while active: deactivation ends it
                self._active.append(self.image_timer)
        return [self.image_timer] if self.image_timer is not None else []

    def _set_runtime(self, name: str, value) -> None:
        """
        Apply ``image_period`` when ``ros2 param set`` changes it.

        Every other parameter is read-only while the node runs.
        """
        if name == 'image_period':
            self._image_every(float(value))
            self.params[name] = value

    def _warm_up(self) -> None:
        """
        Build or compile the back-projection kernel now, and say so in the log.

        torch.compile's first call takes tens of seconds on a CPU, the C kernel's build about
        one: better before the first frame than on it.
        """
        self.get_logger().info(
            f'warming up the {self.config.sar.backend} back-projection kernel on '
            f'{self.config.sar.device} before accepting frames ...'
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            kernel = SarMap(self.config.sar)
            seconds = kernel.warm_up()
        for w in caught:
            self.get_logger().warning(str(w.message))
        self.get_logger().info(
            f"back-projection kernel '{kernel.kernel}' ready in {seconds:.1f} s"
        )

    def _on_config(self, radar: str, msg: String) -> None:
        try:
            profile, chips = parse_chirp_config(msg.data, f'{radar}/{CONFIG_TOPIC}')
        except RpmError as exc:
            self.diag.drop('config', str(exc))
            return
        with self.lock:
            self.setups[radar] = RadarSetup(radar, profile, self.extrinsics[radar], chips)
            if set(self.setups) == set(self.radar_names) and self.integration is None:
                self.integration = SarIntegration(
                    self.config, list(self.setups.values()), self.stages
                )
                if self.params['resume_from'] and not self.resumed:  # once: not after a cleanup
                    self._resume(self.params['resume_from'])
                    self.resumed = True
        self._notify()

    def _notify(self) -> None:
        for w in self.workers:
            w.notify()

    def _on_frame(self, radar: str, msg: Image | InProcessFrame) -> None:
        self.heard.add(radar)
        with self.lock:
            self.pairs.add_frame(radar, stamp_key(msg.header.stamp), msg, self.queue_frames())
        self._notify()

    @property
    def frame_subs(self) -> dict:
        """Return ``{radar: subscription}`` of the raw frames that come by DDS."""
        return self.inlets.of_topic(ADC_TOPIC)

    def outlets(self) -> list[Outlet]:
        """Return the topics this node hands to the nodes of its process (its SAR updates)."""
        return list(self.pubs.values())

    def _on_poses(self, radar: str, msg: PointCloud2 | InProcessPoses) -> None:
        with self.lock:
            self.pairs.add_poses(radar, stamp_key(msg.header.stamp), msg, self.queue_frames())
        self._notify()

    def queue_frames(self) -> int:
        """Return how many frames may wait for back-projection: ``queue_seconds`` of frames."""
        return qos.frames_in(
            self.params['queue_seconds'],
            (s.profile for s in self.setups.values()),
            len(self.radar_names),
        )

    def _expire(self) -> None:
        """Drop raw frames and chirp poses that waited ``match_timeout`` [s, wall] for partners."""
        with self.lock:
            self.pairs.expire(self.params['match_timeout'])

    def _process(self) -> bool:
        """
        Back-project the oldest waiting frame (in a worker thread); False when none waits.

        Frames are projected side by side and added to the SAR map in the order they were taken.
        """
        with self.lock:
            if not self.pairs or self.integration is None:
                return False
            key, radar, (frame_msg, pose_msg) = self.pairs.take()
            if self.diag.in_resumed_state(  # back-projected before the state was saved
                f'{radar} frame', from_time(frame_msg.header.stamp), self.resumed_stamps.get(radar)
            ):
                return True
            setup, ticket = self.setups[radar], self.order.take()
            # the cores shared among the frames in progress: all of them for a frame alone
            threads = max(1, torch.get_num_threads() // (self.busy.active + 1))
            self.busy.begin()
        start, projected = time.monotonic(), None
        try:
            projected = self._project(radar, setup, frame_msg, pose_msg, threads)
        finally:
            with self.order.turn(ticket):
                if projected is not None:
                    with self.map_lock:
                        self._commit(radar, projected, frame_msg, pose_msg, start)
            with self.lock:
                self.busy.end()
        return True

    def stop(self) -> None:
        """
        Let the frame in progress finish (Ctrl-C, SIGTERM, the shutdown transition).

        Save the state where ``state_dir`` is set.
        """
        self.stop_workers()
        if self.params['state_dir'] and self.integration is not None:
            self.say(f'state saved to {self.save_state()}')

    def stop_workers(self) -> None:
        """Let the frames in progress finish, then end the projectors' threads."""
        for w in self.workers:
            w.stop()

    def save_state(self, folder: str | None = None) -> Path:
        """
        Write ``M`` and ``Mn``, the SAR node's part of the state, into ``folder``.

        ``folder`` defaults to ``state_dir``.
        """
        from rpm_ros.mapper_state import SAR_FILE, save_state

        if self.integration is None:
            raise RpmError("no state yet: the radars' chirp_config has not arrived")
        with self.map_lock:
            return save_state(
                Path(folder or self.params['state_dir'] or STATE_HOME).expanduser() / SAR_FILE,
                self.config,
                self.last_stamps,
                sar=self.integration.sar,
                frames=self.integration.frames,
                odometry_frame=self.odometry_frame,
                part='sar',
            )

    def _resume(self, source: str) -> None:
        from rpm_ros.mapper_state import load_state, part_file, SAR_FILE

        path = part_file(Path(source).expanduser(), SAR_FILE)
        meta = load_state(path, self.config, sar=self.integration.sar)
        self.integration.frames.update(meta['stats']['frames'])
        self.last_stamps.update(meta['last_stamps'])
        self.resumed_stamps = dict(meta['last_stamps'])
        self.get_logger().info(
            f'resumed from {path}: {sum(meta["stats"]["frames"].values())} frames back-projected '
            'before; ' + skipped_up_to(self.resumed_stamps)
        )

    def _save_state_srv(self, request, response):
        return answer_save_state(response, self.save_state, self.get_logger())

    def _project(
        self,
        radar: str,
        setup: RadarSetup,
        frame_msg: Image | InProcessFrame,
        pose_msg: PointCloud2 | InProcessPoses,
        threads: int | None = None,
    ):
        """
        Return the frame back-projected (the maps untouched), None when it is dropped.

        ``threads``: the C kernels' threads for it.
        """
        try:
            with self.stages.stage('frame_read'):
                if isinstance(frame_msg, InProcessFrame):
                    frame = frame_from_iq(  # int16 as it came: the range FFT reads it
                        frame_msg.iq,
                        setup.profile,
                        setup.n_rx,
                        f'{radar}/{ADC_TOPIC} (in process)',
                        as_iq=True,
                    )
                else:
                    frame = frame_from_image(
                        frame_msg.height,
                        frame_msg.width,
                        frame_msg.encoding,
                        frame_msg.step,
                        frame_msg.data,
                        setup.profile,
                        setup.n_rx,
                        f'{radar}/{ADC_TOPIC}',
                        as_iq=True,
                    )
            with self.stages.stage('poses_read'):
                poses = poses_from_msg(pose_msg, f'{radar}/{POSES_TOPIC}')
            p = setup.profile
            if len(poses) != p.num_loops * p.n_tx_slots:
                raise RpmError(
                    f'{radar}/{POSES_TOPIC}: {len(poses)} poses, expected '
                    f'{p.num_loops * p.n_tx_slots}'
                )
            return self.integration.project(
                radar, frame, poses.reshape(p.num_loops, p.n_tx_slots, 4, 4), threads
            )
        except RpmError as exc:
            self.diag.drop('bad_frame', str(exc))
            return None

    def _commit(self, radar: str, projected, frame_msg, pose_msg, start: float) -> None:
        """Add a projected frame to the SAR map and publish its cells' new totals."""
        self.integration.add(projected)
        self.odometry_frame = pose_msg.header.frame_id or self.odometry_frame
        self.last_stamps[radar] = max(
            from_time(frame_msg.header.stamp), self.last_stamps.get(radar, -np.inf)
        )
        with self.stages.stage('sar_update_message'):  # handed in process, built for DDS readers
            cells = projected.cells
            mag = self.integration.sar.magnitude_of(cells.ix, cells.iy, cells.groups)
            cnt = self.integration.sar.count.get(cells.ix, cells.iy, cells.groups)
            rec = sar_update_records(
                cells.ix, cells.iy, mag, cnt, projected.contributions, cells.values
            )
            self.pubs[radar].publish(
                handed_records(rec, frame_msg.header.stamp, pose_msg.header.frame_id)
            )
        self.diag.count('processed')
        self.stages.add('frame', time.monotonic() - start)  # one mapped frame, all of it
        with self.lock:
            busy = self.busy.since_last()
        self.stages.add('busy', busy)  # the node's busy time for this frame
        self.get_logger().debug(
            f'{radar} frame {frame_msg.header.stamp.sec}.{frame_msg.header.stamp.nanosec:09d}: '
            f'{time.monotonic() - start:.3f} s, busy {busy:.3f} s, {len(self.pairs)} waiting'
        )
        self._check_rate(busy)
        self._latency(from_time(frame_msg.header.stamp))

    def _publish_image(self) -> None:
        """
        Publish :meth:`_sar_image`.

        A failure is logged and counted, and the node keeps back-projecting.
        """
        try:
            self._sar_image()
        except Exception as exc:  # a picture for RViz must never stop the mapping
            self.diag.count('image_failed')
            self.get_logger().error(
                f'sar_image not published: {exc!r}', throttle_duration_sec=10.0
            )

    def _sar_image(self) -> None:
        """Publish the SAR amplitude in dB (40 dB span, mono8, top row = max y) for RViz."""
        if self.integration is None or self.image_pub.get_subscription_count() == 0:
            return
        with self.map_lock:
            b = self.integration.sar.count.bounds()
            if b is None:
                return
            w, h = b[2] - b[0], b[3] - b[1]
            amp, _ = self.integration.amplitude_window(b[0], b[1], w, h)
        db = 20 * np.log10(np.maximum(amp, 1e-6))
        top = db.max() if amp.any() else 0.0
        img = np.flipud(np.clip((db - top + 40.0) / 40.0 * 255, 0, 255).astype(np.uint8))
        msg = Image(height=h, width=w, encoding='mono8', is_bigendian=0, step=w)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = map_frame(self.config.export, self.odometry_frame)
        msg.data = byte_array('B', img)
        self.image_pub.publish(msg)


def main(args=None) -> int:
    """Return the executable: exits 2 on a configuration error, so launch reports it."""
    from rpm_ros.nodes.executor import run_nodes

    return run_nodes(args, [SarBackprojection])
