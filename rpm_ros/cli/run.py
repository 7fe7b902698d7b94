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
    from rpm_ros.nodes.executor import default_stop_signals

    specs = node_specs(
        params, args.namespace, args.log_level, ingest=not args.no_ingest,
        use_sim_time=args.use_sim_time, one_process=False, resume_from=args.resume_from,
    )
    procs = {  # each in a process group of its own: a signal reaches a node once, from here
        f"{spec['namespace'].rstrip('/')}/{spec['name'] or spec['executable']}": subprocess.Popen(
            command_line(spec, Path(sys.executable).parent, args.ros_args),
            start_new_session=True,
            preexec_fn=default_stop_signals,
        )
        for spec in specs
    }

    def on_sigterm(*_) -> None:
        raise _Stop(signal.SIGTERM)

    signal.signal(signal.SIGTERM, on_sigterm)
    try:
        codes = [p.wait() for p in procs.values()]
    except KeyboardInterrupt:  # Ctrl-C or kill -INT: each node stops and saves as it would alone
        codes = stop_processes(procs, signal.SIGINT)
    except _Stop as stop:
        codes = stop_processes(procs, stop.signal)
    return max((abs(c) for c in codes), default=0)


class _Stop(Exception):
    """A signal that stops the nodes (SIGTERM), raised in the main thread."""

    def __init__(self, sig) -> None:
        super().__init__(sig)
        self.signal = sig


STOP_GRACE_S = 60.0  # s the nodes have after SIGINT to save their maps, then SIGTERM
TERM_GRACE_S = 5.0  # s after SIGTERM, then SIGKILL (launch's sigkill_timeout)


def stop_processes(procs: dict, first) -> list[int]:
    """
    Stop the node processes ``procs`` (name: Popen) as launch does; return their exit codes.

    ``first`` (SIGINT or SIGTERM) to each, then SIGTERM to those still running after
    :data:`STOP_GRACE_S` s, then SIGKILL after :data:`TERM_GRACE_S` s more. Another Ctrl-C or
    SIGTERM meanwhile moves to the next signal at once, so no node outlives ``rpm-ros run``.
    """
    import signal
    import subprocess
    import sys
    import time

    steps = [(signal.SIGINT, STOP_GRACE_S), (signal.SIGTERM, TERM_GRACE_S), (signal.SIGKILL, None)]
    steps = steps[[s for s, _ in steps].index(first):]
    for sig, grace in steps:
        live = {name: p for name, p in procs.items() if p.poll() is None}
        if not live:
            break
        if sig != first:
            print(
                f'rpm-ros run: {", ".join(live)} still running; sending {sig.name}',
                file=sys.stderr,
            )
        for p in live.values():
            p.send_signal(sig)
        deadline = None if grace is None else time.monotonic() + grace
        try:
            for p in live.values():
                p.wait(None if deadline is None else max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            continue
        except (KeyboardInterrupt, _Stop):
            continue  # asked again: the next signal now
    return [p.wait() for p in procs.values()]
