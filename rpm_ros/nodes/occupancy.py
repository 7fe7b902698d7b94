"""
``occupancy_mapper``: SAR updates -> focus delay -> occupancy -> ``map`` (nav_msgs/OccupancyGrid).

Keeps a copy of ``|M|`` and ``Mn`` from ``<radar>/sar_update``, takes each
frame's mid pose from ``<radar>/chirp_poses``, queues it for the two-frame
focus delay and runs the core's occupancy update
(:class:`~rpm_ros.occupancy.focus.FocusDelayedOccupancy`). Publishes ``map``
(reliable, transient local, depth 1; trinary by default) and
``map_metadata`` as soon as an update has changed the map, at most once every
``publish_period`` (the worker publishes what waited when the period ends:
no timer wakes the executor; :mod:`~rpm_ros.nodes.map_publishing`), whether
or not anyone listens, so the latched map a late subscriber gets is the
current one.
Services ``~/save_map`` and ``~/reset`` (std_srvs/Trigger): a saved map has
the focus queue's pending updates applied to a copy, and so has the map
saved on shutdown. Every save is atomic and keeps the map it replaces
(:func:`rpm_ros.io.map_files.save_map_folder`); a save with nothing mapped
leaves ``save_dir`` as it is and says so. Every ``autosave_period`` the map
and the whole mapper state (the SAR part too: the node keeps ``M`` and ``Mn``
from the updates' frame contributions) are saved, so a crash loses at most
that; ``resume_from`` the state folder goes on from there, and frames already
in the state are skipped. ``map_updates`` is published only where map_msgs is
importable.

Each subscription has its own callback group (in order, never starved by the work) and only queues;
the occupancy updates and publishing run in the node's worker thread, the services in one
mutually exclusive group. When more
than ``update_queue_seconds`` of the radars' frames wait, the oldest update is dropped and
counted.
"""

from __future__ import annotations

from collections import deque, OrderedDict
from dataclasses import replace
from pathlib import Path
import threading
import time

from nav_msgs.msg import MapMetaData, OccupancyGrid
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup as Serial
from rpm_ros.errors import ConfigError, MessageError, RpmError
from rpm_ros.io.radar_frames import parse_chirp_config
from rpm_ros.node_config import OccupancyNodeParams
from rpm_ros.nodes import qos
from rpm_ros.nodes.diagnostics import Diagnostics
from rpm_ros.nodes.in_process import Inlets
from rpm_ros.nodes.lifecycle import ManagedNode
from rpm_ros.nodes.map_publishing import MAP_LATENCY_FRAMES, MapPublishing, OccupancyGridUpdate
from rpm_ros.nodes.map_saving import MapSaving, NothingMapped
from rpm_ros.nodes.messages import (
    from_time,
    poses_from_msg,
    sar_update_from_msg,
    stamp_key,
)
from rpm_ros.nodes.parameters import declare_node, on_runtime_change
from rpm_ros.nodes.qos import steady_clock
from rpm_ros.nodes.worker import Worker
from rpm_ros.occupancy.focus import FocusDelayedOccupancy
from rpm_ros.occupancy.sigma_estimate import RayEchoTracker
from rpm_ros.poses.chirp_poses import mid_frame_pose
from rpm_ros.sar.integration import ProjectedFrame
from rpm_ros.sar.sar_map import AmplitudeCopy, FrameCells, SarMap
from rpm_ros.stage_times import StageTimes
from rpm_ros.topics import (
    CONFIG_TOPIC,
    MAP_METADATA_TOPIC,
    MAP_TOPIC,
    MAP_UPDATES_TOPIC,
    POSES_TOPIC,
    UPDATE_TOPIC,
)
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger


# what this node applies while it runs (ros2 param set); every other parameter is read-only
RUNTIME = frozenset({'occupancy.sigma_a', 'publish_period', 'save_dir', 'save_on_shutdown'})


class OccupancyMapper(MapPublishing, MapSaving, ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('occupancy_mapper', **kwargs)
        self.params, radars, _, self.config = declare_node(
            self, OccupancyNodeParams, ('sar', 'occupancy', 'export'), RUNTIME
        )
        self.stages = StageTimes()
        # |M| and Mn, what the updates read, from the SAR node's messages
        self.amplitudes = AmplitudeCopy(self.config.sar.tile_cells)
        self.occupancy = FocusDelayedOccupancy(self.config, self.amplitudes, self.stages)
        self.occupancy.recorder = RayEchoTracker(
            self.config.occupancy, self.config.sar.resolution
        )
        # M and Mn as the SAR node has them, from the updates' frame contributions: the state
        self.replica = SarMap(self.config.sar, self.stages)
        self.frames: dict[str, int] = {}  # frames in the replica, per radar
        self.mid_poses: dict[str, OrderedDict] = {r: OrderedDict() for r in radars}
        self.changed, self.published_once, self.saved = False, False, False
        self.published_at = -np.inf  # when /map last went out [s, monotonic]
        self.diag = Diagnostics(self)
        self.stages.watch_on(self.diag)
        self.diag.watch('sigma_a_estimate', self.sigma_a_estimate)
        self.map_latencies: deque[float] = deque(maxlen=MAP_LATENCY_FRAMES)
        self.diag.watch('map_latency_p95_s', self.map_latency_p95)
        self.lock = threading.Lock()
        self.work: deque = deque()
        group = Serial()
        self.map_pub = qos.publisher(self, OccupancyGrid, MAP_TOPIC, qos.LATCHED)
        self.meta_pub = qos.publisher(self, MapMetaData, MAP_METADATA_TOPIC, qos.LATCHED)
        self.update_pub = (
            qos.publisher(self, OccupancyGridUpdate, MAP_UPDATES_TOPIC, 10)
            if OccupancyGridUpdate
            else None
        )
        self.slots: dict[str, int] = {}
        self.profiles: dict = {}
        self.radar_names = radars
        self.inlets = Inlets(self)  # chirp poses and SAR updates by DDS, or handed in process
        self.map_lock = (
            threading.RLock()
        )  # the worker applies updates; publishing, saving and resetting read them
        self.worker = Worker(
            'occupancy_mapper',
            self._process,
            lambda exc: self.get_logger().error(f'occupancy update failed: {exc!r}'),
            wake_in=self.publish_wait,
        )
        self.create_service(Trigger, '~/save_map', self._save_srv, callback_group=group)
        self.create_service(Trigger, '~/reset', self._reset_srv, callback_group=group)
        self.create_service(Trigger, '~/save_state', self._save_state_srv, callback_group=group)
        self.last_stamps: dict[str, float] = {}
        self.resumed_stamps: dict[str, float] = {}  # frames up to these are in the resumed state
        self.sar_part = True  # the replica holds M and Mn (False: resumed without them)
        self.revision = self.autosaved_revision = 0  # updates taken in; at the last autosave
        self.autosaving: threading.Thread | None = None
        self.autosaved_into: Path | None = None  # the folder of this run's last autosave
        if self.params['resume_from']:
            self._resume(self.params['resume_from'])
        self.while_active(lambda: self._subscribe(group))
        on_runtime_change(self, self._set_runtime)
        self.get_logger().info(
            f'occupancy for radars {radars}; map in frame '
            f"'{self.config.export.frame_id or 'of the odometry (chirp poses)'}', "
            f'saving to {self.save_folder()}'
            + (
                f', autosaving every {self.params["autosave_period"]:g} s (state in '
                f'{self.autosave_state_folder()})'
                if self.params['autosave_period'] > 0
                else ', no autosave'
            )
        )
        self.autostart()

    def _subscribe(self, group) -> list:
        """Return an active node's subscriptions and its autosave timer."""
        made = []
        for r in self.radar_names:
            made.append(
                qos.radar_subscription(self, r, String, CONFIG_TOPIC, self._on_config, qos.LATCHED)
            )
            made += self.inlets.subscribe(
                r, PointCloud2, POSES_TOPIC, self._on_poses, qos.UPDATES
            )
            made += self.inlets.subscribe(
                r, PointCloud2, UPDATE_TOPIC, self._on_update, qos.UPDATES
            )
        self.worker.notify()  # what changed while inactive goes out
        if self.params['autosave_period'] > 0:
            made.append(
                self.create_timer(
                    self.params['autosave_period'], self.autosave, callback_group=group,
                    clock=steady_clock(),
                )
            )
        return made

    def cleanup(self) -> None:
        """Forget the map (what was saved stays on disk) and the updates waiting."""
        with self.lock:
            self.work.clear()
        with self.map_lock:
            self.replica.clear()
            self.occupancy.clear()
            self.frames.clear()
            self.amplitudes.clear()
            self.last_stamps.clear()
            self.resumed_stamps.clear()
            self.sar_part = True
            self.revision += 1
        self.mark_changed()

    def _set_runtime(self, name: str, value) -> None:
        """Apply a runtime parameter (:data:`RUNTIME`) that ``ros2 param set`` changed."""
        if name == 'occupancy.sigma_a':
            with self.map_lock:
                self.config = replace(
                    self.config, occupancy=replace(self.config.occupancy, sigma_a=float(value))
                )
                self.occupancy.set_occupancy(self.config.occupancy)
        elif name == 'publish_period':
            if value <= 0:
                raise ConfigError(f'publish_period must be positive [s], found {value}')
        elif name in ('save_dir', 'save_on_shutdown'):
            pass
        else:
            return
        self.params[name] = value
        self.worker.notify()  # a shorter period may have ended already
        self.get_logger().info(f'{name} set to {value!r}')

    def _on_config(self, radar: str, msg: String) -> None:
        try:
            profile = parse_chirp_config(msg.data, f'{radar}/{CONFIG_TOPIC}')[0]
        except RpmError as exc:
            self.diag.drop('config', str(exc))
            return
        with self.lock:
            self.slots[radar] = profile.n_tx_slots
            self.profiles[radar] = profile

    def _on_poses(self, radar: str, msg: PointCloud2) -> None:
        with self.lock:
            table = self.mid_poses[radar]
            table[stamp_key(msg.header.stamp)] = msg
            while len(table) > 100 + self.queue_updates():
                table.popitem(last=False)

    def _on_update(self, radar: str, msg: PointCloud2) -> None:
        dropped = []
        with self.lock:
            self.work.append((radar, msg))
            depth = self.queue_updates()
            while len(self.work) > depth:
                dropped.append(self.work.popleft())
        for r, old in dropped:
            self.diag.drop(
                'overload',
                f'{r} update {old.header.stamp.sec}.{old.header.stamp.nanosec:09d}: '
                f'occupancy queue full ({depth} updates, update_queue_seconds '
                f'{self.params["update_queue_seconds"]:g}); its SAR totals kept',
            )
            with self.map_lock:  # M and Mn go on as the SAR node's: only the occupancy is lost
                self._sar_half(r, old)
        self.worker.notify()

    def queue_updates(self) -> int:
        """Return how many updates may wait: ``update_queue_seconds`` of the radars' frames."""
        return qos.frames_in(
            self.params['update_queue_seconds'], self.profiles.values(), len(self.radar_names)
        )

    def _take(self):
        """Return the oldest waiting update with its chirp poses and slot count, or None."""
        with self.lock:
            if not self.work:
                return None
            radar, msg = self.work.popleft()
            return (
                radar,
                msg,
                self.mid_poses[radar].pop(stamp_key(msg.header.stamp), None),
                self.slots.get(radar),
            )

    def _process(self) -> bool:
        """
        Apply the oldest waiting update (in the worker thread); False when none waits.

        The map goes out as soon as it holds a new frame, at most once a ``publish_period``;
        what waited goes out when the period ends (:meth:`publish_wait`).
        """
        item = self._take()
        if item is None:
            if self.publish_wait() == 0.0:
                self.published_at = time.monotonic()  # where it fails: again a period later
                self._publish()
            return False
        with self.map_lock, self.stages.stage('update'):  # one update, all of it
            self._apply(*item)
            due = bool(self.occupancy.updated_stamps) and self._period_over()
        if due:  # the map holds a new frame: out now
            self._publish()
        return True

    def destroy_node(self) -> None:
        """Stop the worker (its step may publish), then destroy the node."""
        self.worker.stop()
        super().destroy_node()

    def _sar_half(self, radar: str, msg: PointCloud2):
        """
        Take an update's SAR totals into the copy and its frame into ``M``; return the frame.

        None where the update is no update, or of a frame already in the resumed state.
        """
        stamp = from_time(msg.header.stamp)
        if self.diag.in_resumed_state(f'{radar} update', stamp, self.resumed_stamps.get(radar)):
            return None
        try:
            rec = sar_update_from_msg(msg, f'{radar}/{UPDATE_TOPIC}')
        except ValueError as exc:
            self.diag.drop('bad_update', str(exc))
            return None
        with self.stages.stage('sar_update_read'):  # the SAR totals, with or without an update
            ix, iy = rec['ix'].astype(np.int64), rec['iy'].astype(np.int64)
            groups = self.replica.sum.groups(ix, iy)  # the cells' tiles, for every layer
            self.amplitudes.apply(ix, iy, rec['magnitude'], rec['count'], groups)
        contributions = float(rec['frame_count'][0]) if len(rec) else 0.0
        frame = FrameCells(
            ix, iy, rec['frame_re'] + 1j * rec['frame_im'], contributions, groups
        )
        with self.stages.stage('sar_replica'):  # M and Mn as the SAR node has them: the state
            self.replica.add(frame)
        self.frames[radar] = self.frames.get(radar, 0) + 1
        self.last_stamps[radar] = max(stamp, self.last_stamps.get(radar, -np.inf))
        self.revision += 1
        return frame

    def _apply(self, radar: str, msg: PointCloud2, pose_msg, slots) -> None:
        frame = self._sar_half(radar, msg)
        if frame is None:
            return
        contributions = frame.n
        if pose_msg is None:
            self.diag.drop(
                'no_pose',
                f'{radar} update {msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d} '
                'has no chirp poses: its occupancy update is lost, its SAR totals kept',
            )
            return
        if slots is None:
            self.diag.drop('no_config', f'{radar}: update before its chirp_config')
            return
        self.occupancy.odometry_frame = pose_msg.header.frame_id or self.occupancy.odometry_frame
        try:
            mid = mid_pose(poses_from_msg(pose_msg, f'{radar}/{POSES_TOPIC}'), slots)
        except MessageError as exc:
            self.diag.drop('bad_poses', str(exc))
            return
        self.occupancy.queue(
            ProjectedFrame(
                radar,
                mid,
                self.config.occupancy.min_count_frames * contributions,
                contributions,
                frame,
                from_time(msg.header.stamp),
            )
        )
        self.changed = True
        self.diag.count('updates')

    def sigma_a_estimate(self) -> float | None:
        """
        Return ``sigma_a`` [ADC counts] from this run's ray echoes, or None.

        The estimate of :mod:`rpm_ros.occupancy.sigma_estimate`.
        """
        with self.map_lock:
            est = self.occupancy.recorder.estimate()
        return None if est is None else est['sigma_a']

    def _reset_srv(self, request, response):
        with self.map_lock:  # the occupancy only: M stays the SAR node's
            self.occupancy.clear()
            self.amplitudes.clear()
            self.revision += 1
        self.mark_changed()
        response.success, response.message = True, 'map cleared'
        return response

    def stop(self) -> None:
        """
        Apply the queued updates, flush and save if configured.

        Called once: on Ctrl-C, SIGTERM or the shutdown transition.
        """
        self.worker.stop()
        if self.autosaving is not None:
            self.autosaving.join(60.0)  # an autosave under way ends whole
        while (item := self._take()) is not None:
            self._apply(*item)
        said = []
        if self.params['save_on_shutdown']:
            try:
                said.append(f'map saved to {self.save()}')
            except NothingMapped as exc:
                said.append(str(exc))
        if self.params['state_dir']:
            said.append(f'state saved to {self.save_state()}')
        est = self.sigma_a_estimate()
        if est is not None:
            said.append(
                f"sigma_a from this run's echoes: {est:.3g} ADC counts (configured "
                f"{self.config.occupancy.sigma_a:g}; docs/evaluation.md, 'sigma_a from the data')"
            )
        for line in said:
            self.say(line)


def mid_pose(poses: np.ndarray, slots: int) -> np.ndarray:
    """Return the mid-frame pose the core uses, from (L*S, 4, 4) chirp poses in firing order."""
    return mid_frame_pose(poses.reshape(-1, slots, 4, 4))


def main(args=None) -> int:
    """Run the node until shutdown; return 0, or 2 on a configuration error, for launch."""
    from rpm_ros.nodes.executor import run_nodes

    return run_nodes(args, [OccupancyMapper])
