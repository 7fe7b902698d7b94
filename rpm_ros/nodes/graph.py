"""
Running nodes: one per process (``ros2 run``) or all four in one (``rpm-ros run``).

A SingleThreadedExecutor spins them: the back-projection and the occupancy
updates run in the nodes' worker threads (``nodes/worker.py``), so callbacks
are short. rclpy's MultiThreadedExecutor kept its main thread at 100 % of a
core here (its wait loop comes back at once while a dispatched callback has
not yet taken its message or timer), half of these 2 cores; with the
single-threaded one the graph's steady frame time fell from 0.26 to 0.16-0.21 s
(grouped, one radar). Ctrl-C and SIGTERM shut the context
down, after which the occupancy mapper flushes its queue and saves the map,
and the executor is shut down before ``rclpy.shutdown()`` (a thread still
spinning at interpreter exit aborts the process).
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rpm_ros.errors import RpmError


def spin(nodes: list, context_ok=None) -> None:
    """Spin ``nodes`` until shutdown; then run their ``shutdown()`` hooks and destroy them."""
    executor = SingleThreadedExecutor()
    for n in nodes:
        executor.add_node(n)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # the signal handler shut the context down while the executor built its wait set: rclpy
        # raises
        # RCLError ("the given context is not valid") instead of ExternalShutdownException; a
        # normal stop
    finally:
        for n in nodes:
            diag = getattr(n, 'diag', None)
            if diag is not None:
                print(f'[{n.get_fully_qualified_name()}] {diag.summary()}', file=sys.stderr)
            hook = getattr(n, 'shutdown', None)
            if hook is not None:
                try:
                    hook()
                except (
                    Exception
                ) as exc:  # a failed save must still be reported, and the others still run
                    print(f'{n.get_name()}: shutdown failed: {exc}', file=sys.stderr)
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def run_nodes(args, classes: list, kwargs_per_class: list[dict] | None = None) -> int:
    """``rclpy.init``, construct each class, spin; errors in construction become one log line."""
    rclpy.init(args=args if args is not None else sys.argv)
    nodes = []
    try:
        for k, cls in enumerate(classes):
            nodes.append(cls(**(kwargs_per_class[k] if kwargs_per_class else {})))
    except (RpmError, ParameterException, NameValidationException) as exc:
        print(f'rpm_ros: error: {exc}', file=sys.stderr)
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown()
        return 2
    spin(nodes)
    return 0


def build_graph(params_path, ingest: bool = True, namespace: str = ''):
    """
    Return the four nodes for a run parameter file (``rclpy.init`` already called with it).

    In ``namespace`` (each ingest node in ``<namespace>/<radar>``); None after an error.
    """
    from rclpy.parameter import Parameter
    from rpm_ros.io.launch_plan import ingest_parameters
    from rpm_ros.io.params import load_params
    from rpm_ros.nodes.ingest import MmwcasIngest
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.nodes.pose import PoseInterpolator
    from rpm_ros.nodes.sar import SarBackprojection

    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    nodes = []
    try:
        run = load_params(params_path)
        if ingest:
            for r in run.radars:
                if r.capture is not None:
                    nodes.append(
                        MmwcasIngest(
                            namespace=f'{ns}/{r.name}' if ns else r.name,
                            parameter_overrides=[
                                Parameter(k, value=v) for k, v in ingest_parameters(r).items()
                            ],
                        )
                    )
        nodes += [
            PoseInterpolator(namespace=ns or '/'),
            SarBackprojection(namespace=ns or '/'),
            OccupancyMapper(namespace=ns or '/'),
        ]
        link_in_process(nodes)
    except (RpmError, ParameterException, NameValidationException) as exc:
        print(f'rpm_ros: error: {exc}', file=sys.stderr)
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown()
        return None
    return nodes


def link_in_process(nodes: list) -> None:
    """
    Hand each ingest node's raw frames straight.

    To the SAR node where both name the same topic.

    Topics are compared by their resolved names, so remapping keeps working: a frame goes in
    process only where DDS would have delivered it. The ingest node still publishes when anything
    else subscribes.
    """
    from rpm_ros.nodes.ingest import MmwcasIngest
    from rpm_ros.nodes.sar import SarBackprojection

    sar = next((n for n in nodes if isinstance(n, SarBackprojection)), None)
    if sar is None:
        return
    for ingest in (n for n in nodes if isinstance(n, MmwcasIngest)):
        for radar, sub in list(sar.frame_subs.items()):
            topic = sub.topic_name
            if topic == ingest.pub.topic_name:
                ingest.in_process.append(sar.take_frames_in_process(radar))
                sar.get_logger().info(
                    f'{radar}: raw frames from {ingest.get_fully_qualified_name()} taken in '
                    f'process ({topic} is still published to any other subscriber)'
                )


def run_graph(
    params_path,
    ingest: bool = True,
    use_sim_time: bool = False,
    ros_args: list[str] | None = None,
    namespace: str = '',
) -> int:
    """
    ``rpm-ros run``: init rclpy with the parameter file, build the four nodes.

    Spin until shutdown.
    """
    args = ['rpm-ros', '--ros-args', '--params-file', str(params_path)]
    if use_sim_time:
        args += ['-p', 'use_sim_time:=true']
    rclpy.init(args=args + list(ros_args or []))
    nodes = build_graph(params_path, ingest=ingest, namespace=namespace)
    if nodes is None:
        return 2
    spin(nodes)
    return 0
