"""
Whether the SAR node keeps up, and is fed: the mixin that says so on ``/diagnostics`` and in logs.

``seconds_per_frame`` and ``load`` (busy time per frame times the radars' frame rate: above 1 it
falls behind, and whole frames are dropped once its queue is full), ``latency_s`` (the node's
clock less the last mapped frame's stamp) or ``clock_mismatch_s`` where the stamps are another
clock's, and a warning for each radar whose raw frames have no publisher.
"""

from __future__ import annotations

from rpm_ros.config import REAL_TIME_SAR
from rpm_ros.nodes.diagnostics import CLOCK_MISMATCH
from rpm_ros.topics import ADC_TOPIC


class KeepingUp:
    """
    For :class:`~rpm_ros.nodes.sar.SarBackprojection`.

    Reads its ``diag``, ``setups``, ``config``, ``frame_subs``, ``heard``, ``radar_names`` and
    ``queue_frames``.
    """

    load: float | None = None  # busy time per frame [s], smoothed

    def _check_topics(self) -> None:
        """
        Warn about each radar whose ``adc_raw`` has no publisher while another one has.

        Radar names that match nothing (``radars: [front]`` against a bag of ``/radar0/adc_raw``)
        would otherwise only show as nothing mapped.
        """
        silent = [
            sub.topic_name
            for r, sub in self.frame_subs.items()
            if r not in self.heard and self.count_publishers(sub.topic_name) == 0
        ]
        if not silent:
            return
        mine = {sub.topic_name for sub in self.frame_subs.values()}
        others = sorted(
            name
            for name, types in self.get_topic_names_and_types()
            if name.rsplit('/', 1)[-1] == ADC_TOPIC
            and name not in mine
            and self.count_publishers(name) > 0
        )
        elsewhere = (
            f' while {", ".join(others)} {"has" if len(others) == 1 else "have"} one: do the '
            f"parameter file's radars ({', '.join(self.radar_names)}) name the radars of the "
            'bag or the ingest nodes (and their namespace)?'
            if others
            else ' (nothing publishes raw frames yet: is the ingest or the bag running?)'
        )
        self.get_logger().warning(
            f'{", ".join(silent)} {"has" if len(silent) == 1 else "have"} no publisher'
            + elsewhere,
            throttle_duration_sec=15.0,
        )

    def _latency(self, stamp: float) -> None:
        """
        Publish ``latency_s``, the node's clock now less the frame's stamp [s], where it is one.

        A stamp more than :data:`~rpm_ros.nodes.diagnostics.CLOCK_MISMATCH` [s] away is another
        clock's (a bag replayed without sim time): no latency then, but ``clock_mismatch_s`` and
        a warning saying so.
        """
        use_sim_time = self.get_parameter('use_sim_time').value
        latency = self.get_clock().now().nanoseconds * 1e-9 - stamp
        if abs(latency) <= CLOCK_MISMATCH:
            self.diag.set('latency_s', latency)
            self.diag.values.pop('clock_mismatch_s', None)
            return
        self.diag.values.pop('latency_s', None)
        self.diag.set('clock_mismatch_s', latency)
        self.get_logger().warning(
            f"frame stamps are {latency:.0f} s from this node's "
            f'{"sim" if use_sim_time else "wall"} clock: '
            + (
                'a bag replayed without its clock? start the nodes with use_sim_time '
                '(rpm-ros run --use-sim-time) and play it with --clock'
                if not use_sim_time
                else 'is /clock the clock the frames were stamped with?'
            ),
            throttle_duration_sec=30.0,
        )

    def _check_rate(self, seconds: float) -> None:
        """
        Say so when back-projection is slower than the radars deliver frames.

        ``seconds``: the node's busy time for the frame just mapped [s] (with several
        projectors, the wall time in which any of them worked, shared among the frames).

        Frames will then be dropped once the queue is full.
        """
        self.diag.set('seconds_per_frame', seconds)
        self.load = (
            seconds if self.load is None else 0.9 * self.load + 0.1 * seconds
        )  # [s per frame], smoothed
        rate = sum(1.0 / s.profile.frame_period for s in self.setups.values())  # frames/s arriving
        self.diag.set('load', self.load * rate)
        if (
            self.load * rate > 1.0 and self.diag.counts.get('processed', 0) > 3
        ):  # past the first frames' set-up
            self.get_logger().warning(
                f'falling behind: {self.load:.2f} s per frame, the radars deliver {rate:.1f} '
                'frames/s; whole frames '
                f'are dropped when {self.queue_frames()} wait (sar.backend '
                f"'{self.config.sar.backend}'; the real-time setting on a CPU: "
                + ', '.join(f'sar.{k} {v}' for k, v in REAL_TIME_SAR.items())
                + ')',
                throttle_duration_sec=10.0,
            )
