"""
``mmwcas_ingest``: an MMWCAS capture folder -> ``adc_raw``, ``frame_info`` and ``chirp_config``.

Replays a finished capture at its recorded pace (``rate``, ``start_offset``,
``loop``) or follows a capture that is still being written (``follow``),
publishing each frame once complete. A replay on the wall clock sleeps until its
next frame is due, then polls every ``poll_period``; on a played clock
(``use_sim_time``) each of the clock's updates that makes a frame due wakes it
(a jump callback), with no timer polling in between; following polls
throughout. Stamps are the
capture's ROS times plus ``time_offset``. Pacing follows the node's clock, so
with ``use_sim_time`` it keeps step with a played bag's ``/clock`` (and a
``loop`` starts again when that clock jumps back, as a looped bag's does).
"""

from __future__ import annotations

import os
from pathlib import Path
import warnings

import numpy as np
from rclpy.clock import ClockChange, JumpThreshold
from rclpy.duration import Duration
from rpm_ros.errors import RpmError
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.node_config import IngestParams, RADAR, radar_defaults
from rpm_ros.nodes import qos
from rpm_ros.nodes.diagnostics import Diagnostics
from rpm_ros.nodes.in_process import Outlet
from rpm_ros.nodes.lifecycle import ManagedNode
from rpm_ros.nodes.messages import image_from_frame, InProcessFrame, to_time
from rpm_ros.nodes.parameters import _descriptor, check_unknown, declare_own, declare_shared
from rpm_ros.nodes.qos import steady_clock
from rpm_ros.radar.calibration import load_calibration
from rpm_ros.radar.capture import Capture
from rpm_ros.radar.capture_writer import to_iq_int16
from rpm_ros.stage_times import StageTimes
from rpm_ros.topics import ADC_TOPIC, CONFIG_TOPIC, INFO_TOPIC
from sensor_msgs.msg import Image
from std_msgs.msg import Header, String


MAX_SLEEP = 0.1  # a replay's longest sleep between looks at the wall clock [s]
CLOCK_DRIVEN_SLEEP = 1.0  # on a played clock, whose updates wake the replay: a safety net [s]


class MmwcasIngest(ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('mmwcas_ingest', **kwargs)
        self.params = declare_own(self, IngestParams)
        radars, _ = declare_shared(self)
        self.radar = self.params['radar'] or self.get_namespace().strip('/') or 'radar0'
        defaults = radar_defaults(self.radar)
        for key in ('capture', 'frame_id', 'calibration'):
            text = RADAR[key][1]
            self.declare_parameter(f'{self.radar}.{key}', defaults[key], _descriptor(text))
        check_unknown(self, sorted({*radars, self.radar}))
        folder = self.params['capture_dir'] or self.get_parameter(f'{self.radar}.capture').value
        if not folder:
            raise RpmError(
                f'{self.get_fully_qualified_name()}: set capture_dir (or {self.radar}.capture)'
            )
        self.folder = Path(folder)
        self.frame_id = self.get_parameter(f'{self.radar}.frame_id').value
        calibration = (
            self.params['calibration'] or self.get_parameter(f'{self.radar}.calibration').value
        )
        self.calibration = load_calibration(calibration) if calibration else None
        self.pub = qos.publisher(self, Image, ADC_TOPIC, qos.RAW_FRAMES)
        # the nodes of this process that take the frames without DDS (graph.link_in_process):
        # an InProcessFrame each, the Image built only for DDS readers (_publish)
        self.frames = Outlet(self.pub)
        self.info = Outlet(qos.publisher(self, Header, INFO_TOPIC, qos.UPDATES))
        self.config_pub = qos.publisher(self, String, CONFIG_TOPIC, qos.LATCHED)
        self.diag = Diagnostics(self)
        self.stages = StageTimes()
        self.stages.watch_on(self.diag)
        # who reads the raw frames: DDS subscriptions matched to adc_raw, and consumers in this
        # process
        self.diag.watch('raw_readers', self.frames.readers)
        self.capture = self._open(report=True)
        self.files_seen = self._file_sizes()
        self.next = self._first_index()
        self.t_clock0 = None
        self.timer = None
        # a played clock's update that makes a frame due, or jumps back (a loop), ticks at once
        self.clock_moved = self.create_guard_condition(self._tick_if_active)
        self.clock_jumps = self.get_clock().create_jump_callback(
            JumpThreshold(
                min_forward=Duration(nanoseconds=1), min_backward=Duration(nanoseconds=-1)
            ),
            post_callback=self._on_clock_jump,
        )
        self.while_active(self._start_publishing)
        self.get_logger().info(
            f'{self.radar}: {len(self.capture)} frames in {self.folder} '
            f'({"following" if self.params["follow"] else "replay x" + str(self.params["rate"])})'
        )
        self.autostart()

    def outlets(self) -> list[Outlet]:
        """Return the topics this node hands to the nodes of its process: frames, frame_info."""
        return [self.frames, self.info]

    def _start_publishing(self):
        """Publish the chirp configuration (latched) and start the frames' timer; return it."""
        self.config_pub.publish(
            String(data=chirp_config_json(self.capture.profile, self.capture.chips))
        )
        self.t_clock0 = None  # a replay's pace starts again
        self.timer = self.create_timer(
            self.params['poll_period'], self._tick, clock=steady_clock()
        )
        return self.timer

    def destroy_node(self) -> None:
        """Stop following the clock's updates, then destroy the node."""
        self.clock_jumps.unregister()
        super().destroy_node()

    def cleanup(self) -> None:
        """Start the replay again from its first frame at the next activation."""
        self.next = self._first_index()

    def _open(self, report: bool = False) -> Capture:
        """
        Open the capture and return it; with ``report``, log its problems once.

        Problems such as no start time, a default chirp profile or a truncated last frame are
        warnings; chips missing from the capture are an error.
        """
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            start = self.params['start_time'] if self.params['start_time'] >= 0 else None
            capture = Capture(
                self.folder,
                start_time=start,
                allow_missing_chips=self.params['allow_missing_chips'],
                growing=self.params['follow'],  # a frame whose bytes are not all there yet waits
            )
        if report:
            for problem in [*capture.problems, *(str(w.message) for w in caught)]:
                loud = 'chip(s) present only' in problem
                log = self.get_logger().error if loud else self.get_logger().warning
                log(f'{self.radar}: {problem}')
        return capture

    def _file_sizes(self) -> dict[str, int]:
        """Size of every file in the capture folder [bytes]: what following watches for growth."""
        try:
            return {e.name: e.stat().st_size for e in os.scandir(self.folder) if e.is_file()}
        except OSError:
            return {}

    def _first_index(self) -> int:
        ts = self.capture.timestamps
        if len(ts) == 0:
            return 0
        return int(np.searchsorted(ts, ts[0] + self.params['start_offset'] - 1e-9))

    def _tick(self) -> None:
        if self.params['follow']:
            self._refresh()
        now = self.get_clock().now().nanoseconds * 1e-9
        while self.next < len(self.capture):
            stamp = self._stamp(self.next)
            if not self.params['follow'] and not self._due(stamp, now):
                self._sleep(self._until_due(stamp, now))
                return
            self._publish(self.next, stamp)
            self.next += 1
        # following: look for the next frame; a finished replay: for a loop's new lap
        self._sleep(self.params['poll_period'] if self.params['follow'] else MAX_SLEEP)
        if (
            self.next >= len(self.capture)
            and self.params['loop']
            and not self.params['follow']
            and self._lap_over(now)
        ):
            self.next, self.t_clock0 = self._first_index(), None

    def _stamp(self, i: int) -> float:
        """Return frame ``i``'s stamp [s]: its capture time plus ``time_offset``."""
        return float(self.capture.timestamps[i]) + self.params['time_offset']

    def _clock_driven(self) -> bool:
        """Return whether the played clock's updates wake the replay (sim time, not following)."""
        return not self.params['follow'] and self.get_parameter('use_sim_time').value

    def _on_clock_jump(self, jump) -> None:
        """
        Wake the replay where a played clock's update made its next frame due, or jumped back.

        Called inside the clock's update (rclpy's jump callback): it only looks and signals, and
        an error is logged, never raised into the clock.
        """
        try:
            if not self._clock_driven() or self.lifecycle_state != 'active':
                return
            if jump.delta.nanoseconds < 0 or jump.clock_change != ClockChange.ROS_TIME_NO_CHANGE:
                self.clock_moved.trigger()  # back (a looped bag's lap may start), or switched
                return
            if self.next >= len(self.capture):  # finished: only a jump back starts again
                return
            if self._due(self._stamp(self.next), self.get_clock().now().nanoseconds * 1e-9):
                self.clock_moved.trigger()
        except Exception as exc:
            self.get_logger().error(f'clock update not followed: {exc!r}', throttle_duration_sec=5)

    def _tick_if_active(self) -> None:
        if self.lifecycle_state == 'active' and self.timer is not None:
            self._tick()

    def _sleep(self, seconds: float) -> None:
        """
        Next tick in ``seconds`` [s] of steady time: ``poll_period`` to :data:`MAX_SLEEP`.

        On a played clock, whose updates wake the replay, :data:`CLOCK_DRIVEN_SLEEP` whatever
        ``seconds`` says.
        """
        if self._clock_driven():
            seconds = CLOCK_DRIVEN_SLEEP
        else:
            seconds = min(max(seconds, self.params['poll_period']), MAX_SLEEP)
        period = int(1e9 * seconds)
        if period != self.timer.timer_period_ns:
            self.timer.timer_period_ns = period
            self.timer.reset()

    def _until_due(self, stamp: float, now: float) -> float:
        """
        Seconds until a frame replayed on the wall clock, stamped ``stamp``, is due.

        From the replay rate; the clock reads ``now``.
        """
        first = self._stamp(self._first_index())
        elapsed = now - (self.t_clock0 if self.t_clock0 is not None else now)
        return (stamp - first) / max(self.params['rate'], 1e-6) - elapsed

    def _lap_over(self, now: float) -> bool:
        """
        Return whether a looped replay starts again.

        On the wall clock at once; in sim time once the clock has jumped back before the last
        frame (the bag looped), not while it runs on past the capture's end.
        """
        if not self.get_parameter('use_sim_time').value:
            return True
        last = self._stamp(len(self.capture) - 1) if len(self.capture) else 0.0
        return now < last

    def _due(self, stamp: float, now: float) -> bool:
        if self.get_parameter('use_sim_time').value:
            return now >= stamp
        first = self._stamp(self._first_index())
        if self.t_clock0 is None:
            self.t_clock0 = now
        return now - self.t_clock0 >= (stamp - first) / max(self.params['rate'], 1e-6)

    def _refresh(self) -> None:
        sizes = self._file_sizes()
        if (
            sizes == self.files_seen
        ):  # nothing grew: no re-open (captures often sit on a network mount)
            return
        try:
            fresh = self._open()
        except RpmError as exc:
            self.diag.drop('capture', f'{self.folder}: {exc}')
            return
        self.files_seen = sizes  # read as it is now: open again when a file changes
        self.diag.count('reopened')
        if len(fresh) > len(self.capture):
            self.capture = fresh

    def _publish(self, i: int, stamp: float) -> None:
        try:
            with self.stages.stage('capture_read'):
                if self.calibration is not None:
                    z = self.capture.frame(i)
                    frame = to_iq_int16(
                        self.calibration.apply(
                            z, self.capture.profile, rx=np.arange(self.capture.num_rx)
                        )
                    )
                elif self.frames.sinks:  # the frame where the chips recorded it, read there
                    frame = self.capture.frame_chips(i)
                else:
                    frame = self.capture.frame_iq(i)
        except (RpmError, OSError, ValueError) as exc:
            self.diag.drop('read', f'{self.folder} frame {i}: {exc}')
            return
        header = Header(stamp=to_time(stamp), frame_id=self.frame_id)
        in_process = bool(self.frames.sinks)
        if in_process:
            if isinstance(frame, np.ndarray):
                frame.setflags(write=False)  # shared by every sink (a ChipFrame is read-only)
            handed = InProcessFrame(header, frame)
            for sink in self.frames.sinks:
                sink(handed)
        readers = self.frames.dds_readers()
        if not in_process and readers == 0:
            self.diag.count(
                'published_unread'
            )  # volatile: a reader that matches later never gets it
            self.get_logger().warning(
                f'{self.folder} frame {i} published with no subscriber on '
                f'{self.pub.topic_name}: is sar_backprojection running?',
                throttle_duration_sec=5.0,
            )
        if not in_process or readers > 0:  # in process: DDS only for others (a recorder)
            with self.stages.stage('frame_message'):
                self.pub.publish(image_from_frame(frame, stamp, self.frame_id))
        self.info.publish(header)
        self.diag.count('published')


def main(args=None) -> int:
    """Run the node until shutdown; return 0, or 2 on a configuration error, for launch."""
    from rpm_ros.nodes.executor import run_nodes

    return run_nodes(args, [MmwcasIngest])
