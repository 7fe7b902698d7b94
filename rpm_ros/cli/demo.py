"""
``rpm-ros demo``: the main job, end to end on the simulated example corridor.

1. simulate the corridor (both radars) into ``OUT/sim``;
2. start the four nodes in one process (``rpm-ros run``, sim time) and play the run's odometry with
   ``/clock`` while the ingest nodes replay the captures;
3. receive ``/map`` as a late-joining Nav2 static layer would, check it, save it through
   ``~/save_map``;
4. map the same run offline (``OUT/offline``: sar.png, occupancy.png) and compare;
5. evaluate both against the LiDAR ground truth and print the metrics.
"""

from __future__ import annotations

from pathlib import Path
import signal
import sys
import time

import numpy as np
from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.io import json_report
from rpm_ros.io.map_files import read_map_server, read_npz
from rpm_ros.offline import map_run
from rpm_ros.progress import progress_for
from rpm_ros.radar.capture import Capture
from rpm_ros.sim.run import simulate
from rpm_ros.sim.scene import load_scene
from rpm_ros.topics import DEFAULT_ODOMETRY_TOPIC


SCENES = Path(__file__).resolve().parents[1] / 'data' / 'scenes'
OUTPUTS = (
    'sim',
    'ros_map',
    'offline',
    'report.json',
    'graph.log',
    'play.log',
)  # what a demo writes into --out


def register(sub) -> None:
    p = sub.add_parser(
        'demo', help='simulate the example corridor and map it through the ROS 2 graph, end to end'
    )
    p.add_argument('--out', default='out/demo', help='output folder (default: out/demo)')
    p.add_argument(
        '--duration', type=float, default=6.0, help='seconds of corridor to simulate [s]'
    )
    p.add_argument(
        '--loops', type=int, default=8, help='chirp loops per frame (the paper uses 64)'
    )
    p.add_argument('--quiet', action='store_true')
    p.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out).resolve()
    start = time.monotonic()
    scene = load_scene(SCENES / 'corridor.yaml')
    clear_previous(out)
    _step(
        f'1/5 simulating {args.duration:g} s of the corridor ({args.loops} loops, both radars) '
        f'into {out / "sim"}'
    )
    simulate(
        scene,
        out / 'sim',
        duration=args.duration,
        loops=args.loops,
        progress=progress_for('simulate', args.quiet),
    )
    frames = sum(len(Capture(out / 'sim' / r.name)) for r in scene.radars)
    _step(
        f'2/5 mapping {frames} frames through mmwcas_ingest x2, pose_interpolator, '
        'sar_backprojection, '
        'occupancy_mapper (one process, sim time)'
    )
    grid_msg, problems = _ros_graph(out, frames)
    _step('4/5 mapping the same run offline (pictures: sar.png, occupancy.png)')
    map_run(out / 'sim', out / 'offline', progress=progress_for('map', args.quiet))
    _step('5/5 evaluating against the LiDAR ground truth')
    gt = read_npz(out / 'sim' / 'gt' / 'map.npz')
    online = read_map_server(out / 'ros_map' / 'map.yaml')
    offline = read_npz(out / 'offline' / 'map.npz')
    report = {
        'ros_graph': fidelity(gt, online),
        'offline': fidelity(gt, read_map_server(out / 'offline' / 'map.yaml')),
        'ros_map_equals_offline': bool(np.array_equal(grid_msg, offline.trinary())),
        'nav2_checks': problems or 'passed',
        'pictures': [
            str(out / 'offline' / 'occupancy.png'),
            str(out / 'offline' / 'sar.png'),
            str(out / 'sim' / 'scene.png'),
        ],
    }
    text = json_report.dumps(report)
    (out / 'report.json').write_text(text)
    print(text)
    _step(f'done in {time.monotonic() - start:.0f} s; report: {out / "report.json"}')
    return 0 if not problems else 1


def clear_previous(out: Path) -> list[Path]:
    """
    Remove an earlier demo's results from ``out`` (only what a demo writes).

    So that nothing stale, a saved map above all, is read as this run's; returns what was removed.
    """
    import shutil

    old = [out / name for name in OUTPUTS if (out / name).exists()]
    if old:
        _step(f"replacing the previous demo's results in {out}: {', '.join(p.name for p in old)}")
    for path in old:
        shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
    return old


def _ros_graph(out: Path, frames: int):
    from rpm_ros.nodes.probe import BIN, GraphProbe, nav2_checks, start, stop

    saved = out / 'ros_map'
    graph = start(
        [
            str(BIN / 'rpm-ros'),
            'run',
            '--params',
            str(out / 'sim' / 'params.yaml'),
            '--use-sim-time',
            '--ros-args',
            '-p',
            'sar.backend:=exact',  # as offline: the two maps are compared cell by cell
            '-p',
            f'queue_seconds:={frames + 10}.0',
            '-p',
            f'save_dir:={saved}',
        ],
        out / 'graph.log',
        out,
    )
    probe = GraphProbe()
    try:
        if not probe.wait_for_graph(['radar0', 'radar1']):
            raise RuntimeError(f'the nodes did not come up; see {out / "graph.log"}')
        player = start(
            [
                str(BIN / 'rpm-ros'),
                'play',
                str(out / 'sim' / 'run'),
                '--clock',
                '--topics',
                DEFAULT_ODOMETRY_TOPIC,
                '--wait-subscribers',
                '60',
            ],
            out / 'play.log',
            out,
        )
        if player.wait(600) != 0:
            raise RuntimeError(f'rpm-ros play failed, see {out / "play.log"}')
        done = probe.spin_until(
            lambda: probe.count('/sar_backprojection', 'processed') >= frames, 900
        )
        if not done:
            raise RuntimeError(
                f'the graph processed {probe.count("/sar_backprojection", "processed")} of '
                f'{frames} '
                f'frames; see {out / "graph.log"}'
            )
        _step(
            '3/5 saving through ~/save_map and receiving /map as a late-joining Nav2 static layer'
        )
        result = probe.call_trigger('/occupancy_mapper/save_map')
        msg = probe.late_join_map()
        if msg is None:
            raise RuntimeError('no /map received by a late-joining transient-local subscriber')
        problems = nav2_checks(msg)
        data = np.frombuffer(bytes(msg.data), np.int8).reshape(msg.info.height, msg.info.width)
        _step(
            f"   /map {msg.info.width} x {msg.info.height} in '{msg.header.frame_id}'; "
            f'{result.message}'
        )
        return data, problems
    finally:
        probe.close()
        stop(graph, signal.SIGINT)


def _step(text: str) -> None:
    print(f'[rpm-ros demo] {text}', file=sys.stderr, flush=True)
