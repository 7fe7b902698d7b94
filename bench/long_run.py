"""
Memory over a long live run.

The four nodes in one process (`rpm-ros run`), both radars, for ``--minutes``.

Simulates a short run of a shipped scene (default: 10 s of the corridor at 8 chirp loops, both
radars), then plays it again and again for the wall-clock time asked, counted from the first
back-projected frame (start-up is not part of it): the ingest nodes replay their
captures with ``loop`` and ``rpm-ros play`` replays the odometry with ``/clock`` lap after lap
(each lap's clock jumps back to the run's start; the pose node resets its buffer as it does for a
looped bag), so the graph maps the same corridor over and over as a robot patrolling it would.
Samples the graph process's resident memory (VmRSS) every ``--sample`` seconds and prints the
samples, the growth over the run after the first ``--warm`` minutes (a least-squares slope, MB per
minute, and the last sample against the first after warm-up: the reference), the peak, and the
frames the SAR node processed and dropped. Last line: key=value figures.

    .venv/bin/python bench/long_run.py [--minutes 30] [--duration 10] [--loops 8] [--sample 15]
        [--warm 5] [--sar realtime] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time

import numpy as np


REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'bench'))

from graph_timing import status_mb  # noqa: E402, I100  (the bench folder's own modules)
from pipeline import sar_settings  # noqa: E402

FIRST_FRAME_TIMEOUT_S = 600.0  # start-up allowance: discovery and the kernels' compilation


def growth(minutes: np.ndarray, rss: np.ndarray, warm: float) -> tuple[float, float, float]:
    """
    Return the RSS slope [MB/min] and first and last RSS [MB] of the samples after ``warm`` min.

    The slope is a least-squares fit; with under two samples after warm-up, all samples count.
    """
    keep = minutes >= warm
    if keep.sum() < 2:
        keep = np.ones_like(minutes, dtype=bool)
    t, m = minutes[keep], rss[keep]
    slope = float(np.polyfit(t, m, 1)[0]) if len(t) >= 2 and np.ptp(t) > 0 else 0.0
    return slope, float(m[0]), float(m[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument(
        '--scene', default=str(REPO / 'rpm_ros' / 'data' / 'scenes' / 'simple' / 'corridor.yaml')
    )
    ap.add_argument(
        '--minutes', type=float, default=30.0, help='wall-clock length of the live run [min]'
    )
    ap.add_argument('--duration', type=float, default=10.0, help='recorded seconds of one lap')
    ap.add_argument('--loops', type=int, default=8, help='chirp loops per frame')
    ap.add_argument('--sample', type=float, default=15.0, help='memory sampling period [s]')
    ap.add_argument(
        '--warm', type=float, default=5.0, help='minutes before the growth is measured'
    )
    ap.add_argument(
        '--sar', default='realtime', help='sar settings, as bench/pipeline.py --backends'
    )
    ap.add_argument('--out', help='work folder (default: a temporary one, removed afterwards)')
    args = ap.parse_args()

    from rpm_ros.nodes.probe import BIN, GraphProbe, private_domain, start, stop
    from rpm_ros.sim.run import simulate
    from rpm_ros.sim.scene import load_scene
    from rpm_ros.topics import DEFAULT_ODOMETRY_TOPIC

    work = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix='rpm_long_'))
    sim = work / 'sim'
    scene = load_scene(args.scene)
    if not (sim / 'params.yaml').is_file():
        print(
            f'simulating {args.duration:g} s of {Path(args.scene).stem} at {args.loops} loops '
            f'into {sim} ...',
            file=sys.stderr,
            flush=True,
        )
        simulate(scene, sim, duration=args.duration, loops=args.loops)
    radars = [r.name for r in scene.radars]
    print(f'DDS domain {private_domain()} (this bench alone)', file=sys.stderr)
    params = ['-p', 'loop:=true', '-p', f'save_dir:={work / "map"}']
    for key, value in sar_settings(args.sar).items():
        params += ['-p', f'sar.{key}:={value}']
    graph = start(
        [
            str(BIN / 'rpm-ros'),
            'run',
            '--params',
            str(sim / 'params.yaml'),
            '--use-sim-time',
            '--ros-args',
            *params,
        ],
        work / 'graph.log',
        work,
    )
    probe = GraphProbe()
    samples, laps, player = [], 0, None
    try:
        if not probe.wait_for_graph(radars):
            raise RuntimeError(f'the nodes did not come up; see {work / "graph.log"}')

        def play_on() -> None:
            nonlocal player, laps
            if player is None or player.poll() is not None:
                if player is not None and player.returncode != 0:
                    raise RuntimeError(f'rpm-ros play failed; see {work / "play.log"}')
                player = start(
                    [
                        str(BIN / 'rpm-ros'),
                        'play',
                        str(sim / 'run'),
                        '--clock',
                        '--topics',
                        DEFAULT_ODOMETRY_TOPIC,
                    ],
                    work / 'play.log',
                    work,
                )
                laps += 1

        # The run's clock starts at the first back-projected frame: discovery and the
        # kernels' compilation are start-up, not the memory a long run grows by.
        first_by = time.monotonic() + FIRST_FRAME_TIMEOUT_S
        while probe.count('/sar_backprojection', 'processed') == 0:
            if time.monotonic() > first_by:
                raise RuntimeError(
                    f'no frame back-projected in {FIRST_FRAME_TIMEOUT_S:.0f} s; '
                    f'see {work / "graph.log"}'
                )
            play_on()
            probe.spin_until(lambda: False, 0.5)
        t0 = time.monotonic()
        end, next_sample = t0 + 60.0 * args.minutes, t0
        while True:
            now = time.monotonic()
            if now >= end:
                next_sample = now  # one last sample at the end
            else:
                play_on()
                probe.spin_until(lambda: False, 0.5)
            if time.monotonic() >= next_sample:
                minute = (time.monotonic() - t0) / 60.0
                samples.append(
                    (
                        minute,
                        status_mb(graph.pid, 'VmRSS'),
                        probe.count('/sar_backprojection', 'processed'),
                    )
                )
                print(
                    f'{minute:6.2f} min  lap {laps:4d}  RSS {samples[-1][1]:7.1f} MB  '
                    f'{samples[-1][2]:6d} frames back-projected',
                    flush=True,
                )
                next_sample += args.sample
            if now >= end:
                break
        dropped = {
            k: v
            for k, v in probe.counts.get('/sar_backprojection', {}).items()
            if k.startswith('dropped')
        }
        peak = status_mb(graph.pid)
    finally:
        if player is not None:
            stop(player, signal.SIGINT, 10)
        probe.close()
        stop(graph, signal.SIGINT)
    minutes, rss, frames = (np.array(c, dtype=float) for c in zip(*samples))
    slope, first, last = growth(minutes, rss, args.warm)
    print(
        f'{len(radars)} radars, {laps} laps of {args.duration:g} s in {minutes[-1]:.1f} min: '
        f'{int(frames[-1])} frames back-projected, dropped {dropped or "none"}'
    )
    print(
        f'RSS after {args.warm:g} min {first:.0f} MB, at the end {last:.0f} MB '
        f'({last / first:.3f}x the reference, '
        f'the first sample after warm-up), slope {slope:+.2f} MB/min, peak {peak:.0f} MB'
    )
    if not args.out:
        shutil.rmtree(work, ignore_errors=True)
    print(
        f'minutes={minutes[-1]:.2f} radars={len(radars)} laps={laps} frames={int(frames[-1])} '
        f'rss_warm_mb={first:.1f} rss_end_mb={last:.1f} end_vs_warm={last / first:.4f} '
        f'slope_mb_per_min={slope:.3f} peak_mb={peak:.1f} cpus={os.cpu_count()}'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
