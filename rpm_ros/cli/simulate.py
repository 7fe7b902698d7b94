"""``rpm-ros simulate SCENE.yaml --out DIR``: a scene becomes a recorded run."""

from __future__ import annotations

import sys
import time

from rpm_ros.progress import progress_for
from rpm_ros.sim.run import simulate
from rpm_ros.sim.scene import load_scene, with_effects


def register(sub) -> None:
    p = sub.add_parser(
        'simulate', help='simulate a scene: raw MMWCAS captures, odometry bag, LiDAR ground truth'
    )
    p.add_argument(
        'scene',
        help='scene YAML (format: docs/simulator.md); rpm-ros ships examples under '
        'rpm_ros/data/scenes',
    )
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--duration', type=float, help='simulate only the first S seconds [s]')
    p.add_argument(
        '--loops', type=int, help="chirp loops per frame (default: the radar config's, 64)"
    )
    p.add_argument('--radars', help='comma-separated radar names (default: all in the scene)')
    p.add_argument(
        '--no-bag', action='store_true', help='skip the rosbag2 (captures and ground truth only)'
    )
    p.add_argument(
        '--effect',
        action='append',
        default=[],
        metavar='KEY=VALUE',
        help='override a simulator effect of the scene, e.g. preset=clean or transmission=false '
        'or odometry.jitter.xy=0.001 (repeatable; docs/simulator.md)',
    )
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.set_defaults(run=run)


def run(args) -> int:
    scene = with_effects(load_scene(args.scene), args.effect)
    start = time.monotonic()
    out = simulate(
        scene,
        args.out,
        duration=args.duration,
        loops=args.loops,
        radars=args.radars.split(',') if args.radars else None,
        write_bag=not args.no_bag,
        progress=progress_for('simulate', args.quiet),
    )
    print(
        f'simulated {scene.name} into {out} in {time.monotonic() - start:.1f} s (captures, '
        f'{"run/ bag, " if not args.no_bag else ""}params.yaml, gt/, scene.png, simulated.json)',
        file=sys.stderr,
    )
    return 0
