"""
``rpm-ros run --params FILE``: the four nodes in one process.

(SingleThreadedExecutor; the work runs in worker threads).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        'run',
        help='start mmwcas_ingest (per radar with a capture), pose_interpolator, '
        'sar_backprojection and occupancy_mapper in one process',
    )
    p.add_argument(
        '--params',
        required=True,
        help='ROS 2 parameter file (e.g. the params.yaml of a simulated run)',
    )
    p.add_argument(
        '--no-ingest',
        action='store_true',
        help='frames come from elsewhere (a bag); start no ingest node',
    )
    p.add_argument('--use-sim-time', action='store_true', help='follow /clock')
    p.add_argument(
        '--namespace',
        default='',
        help='namespace of the nodes (each ingest node in NAMESPACE/<radar>), as launched',
    )
    p.add_argument(
        '--ros-args',
        dest='ros_args',
        nargs=argparse.REMAINDER,
        default=[],
        help='everything after this goes to ROS (remaps, -p name:=value)',
    )
    p.set_defaults(run=run)


def run(args) -> int:
    from rpm_ros.io.params import load_params
    from rpm_ros.nodes.graph import run_graph

    params = Path(args.params).resolve()
    load_params(params)  # a missing or unreadable file is one line and exit 2, before ROS reads it
    return run_graph(
        params,
        ingest=not args.no_ingest,
        use_sim_time=args.use_sim_time,
        ros_args=list(args.ros_args),
        namespace=args.namespace,
    )
