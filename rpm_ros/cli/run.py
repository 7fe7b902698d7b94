"""
``rpm-ros run --params FILE``: the four nodes, as ``launch/rpm_ros.launch.py`` starts them.

They run in one process by default (SingleThreadedExecutor; the work runs in worker threads), or
in one process per node (``--one-process false``) with the launch file's arguments, for
installs where ROS has no launch (pip).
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
        '--log-level',
        default='info',
        choices=('debug', 'info', 'warn', 'error', 'fatal'),
        help="the nodes' log level (launch: log_level)",
    )
    p.add_argument(
        '--one-process',
        default='true',
        choices=('true', 'false'),
        help='the nodes in one process, raw frames handed over without DDS (launch: '
        'one_process); false: a process per node',
    )
    p.add_argument(
        '--resume-from',
        default='',
        metavar='STATE',
        help='a state folder (the autosave writes <save_dir>/state; ~/save_state) or file the SAR '
        'and occupancy nodes go on from; frames already in it are skipped (launch: resume_from)',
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

    params = Path(args.params).resolve()
    load_params(params)  # a missing or unreadable file is one line and exit 2, before ROS reads it
    if args.one_process == 'false':
        return _processes(args, params)
    from rpm_ros.nodes.graph import run_graph

    return run_graph(
        params,
        ingest=not args.no_ingest,
        use_sim_time=args.use_sim_time,
        ros_args=['--log-level', args.log_level, *args.ros_args],
        namespace=args.namespace,
        resume_from=args.resume_from,
    )


def _processes(args, params: Path) -> int:
    """Start a process per node as the launch file would, wait for them; their worst exit code."""
    import signal
    import subprocess
    import sys

    from rpm_ros.io.launch_plan import command_line, node_specs

    specs = node_specs(
        params, args.namespace, args.log_level, ingest=not args.no_ingest,
        use_sim_time=args.use_sim_time, one_process=False, resume_from=args.resume_from,
    )
    procs = [  # each in a process group of its own: a signal reaches a node once, from here
        subprocess.Popen(
            command_line(spec, Path(sys.executable).parent, args.ros_args),
            start_new_session=True,
        )
        for spec in specs
    ]
    signal.signal(signal.SIGTERM, lambda *_: [p.send_signal(signal.SIGTERM) for p in procs])
    try:
        codes = [p.wait() for p in procs]
    except KeyboardInterrupt:  # Ctrl-C or kill -INT: each node stops and saves as it would alone
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = []
        for p in procs:
            try:
                codes.append(p.wait(60))
            except subprocess.TimeoutExpired:
                p.kill()
                codes.append(p.wait())
    return max((abs(c) for c in codes), default=0)
