"""
The four nodes in one process (``rpm-ros run``), built from one parameter file.

The nodes hand their messages to each other in process (:func:`link_in_process`), and the nodes
on sim time read one ``/clock`` subscription (:func:`share_clock`). The nodes never
import this module; each node's own executable is in :mod:`rpm_ros.nodes.executor`.
"""

from __future__ import annotations

from rclpy.parameter import Parameter
from rpm_ros.io.launch_plan import ingest_parameters
from rpm_ros.io.params import load_params
from rpm_ros.nodes.executor import run_process
from rpm_ros.nodes.ingest import MmwcasIngest
from rpm_ros.nodes.occupancy import OccupancyMapper
from rpm_ros.nodes.pose import PoseInterpolator
from rpm_ros.nodes.sar import SarBackprojection


def build_graph(
    nodes: list, params_path, ingest: bool = True, namespace: str = '', resume_from: str = ''
) -> None:
    """
    Append the four nodes for a run parameter file to ``nodes`` (``rclpy.init`` called with it).

    In ``namespace`` (each ingest node in ``<namespace>/<radar>``); the SAR and occupancy nodes
    go on from the state ``resume_from`` where given. Raises what a node's construction raises
    (``executor.start`` reports it).
    """
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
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
    resume = [Parameter('resume_from', value=resume_from)] if resume_from else []
    nodes.append(PoseInterpolator(namespace=ns or '/'))
    nodes.append(SarBackprojection(namespace=ns or '/', parameter_overrides=resume))
    nodes.append(OccupancyMapper(namespace=ns or '/', parameter_overrides=resume))
    link_in_process(nodes)
    share_clock(nodes)


def link_in_process(nodes: list) -> int:
    """
    Hand each topic a node publishes straight to the nodes that subscribe to it; return how many.

    Raw frames, frame_info, chirp poses and SAR updates (each node's ``outlets()`` and
    ``inlets``, :mod:`~rpm_ros.nodes.in_process`). Topics are compared by their resolved names,
    so remapping keeps working: a message goes in process only where DDS would have delivered
    it, and is still published by DDS for any other subscriber.
    """
    linked = 0
    for source in nodes:
        for outlet in source.outlets() if hasattr(source, 'outlets') else []:
            for sink in nodes:
                inlets = getattr(sink, 'inlets', None)
                feed = inlets.take(outlet.topic_name) if sink is not source and inlets else None
                if feed is None:
                    continue
                outlet.sinks.append(feed)
                linked += 1
                sink.get_logger().info(
                    f'{outlet.topic_name} from {source.get_fully_qualified_name()} taken in '
                    'process (still published to any other subscriber)'
                )
    return linked


def share_clock(nodes: list) -> int:
    """
    Let one ``/clock`` subscription set every sim-time node's clock; return how many share it.

    Each rclpy node on ``use_sim_time`` subscribes to ``/clock`` itself, and in one process each
    tick then wakes the executor once per node (at ``rpm-ros play``'s 40 Hz, 160 callbacks a
    second for four nodes). The first such node's time source sets the others' clocks; theirs
    keep only their ``use_sim_time`` parameter, which still switches their clock to wall time
    and back. Nodes on wall time are left as they are.
    """
    sources = [
        (n, getattr(n, '_time_source', None)) for n in nodes
    ]  # rclpy keeps a node's TimeSource there; no public accessor
    on_sim = [(n, s) for n, s in sources if s is not None and s.ros_time_is_active]
    if len(on_sim) < 2:
        return len(on_sim)
    lead = on_sim[0][1]
    for node, source in on_sim[1:]:
        source.detach_node()  # its /clock subscription destroyed
        lead.attach_clock(node.get_clock())
    return len(on_sim)


def run_graph(
    params_path,
    ingest: bool = True,
    use_sim_time: bool = False,
    ros_args: list[str] | None = None,
    namespace: str = '',
    resume_from: str = '',
) -> int:
    """Run ``rpm-ros run``: init rclpy with the parameter file, build the four nodes, spin them."""
    args = ['rpm-ros', '--ros-args', '--params-file', str(params_path)]
    if use_sim_time:
        args += ['-p', 'use_sim_time:=true']
    return run_process(
        args + list(ros_args or []),
        lambda nodes: build_graph(
            nodes, params_path, ingest=ingest, namespace=namespace, resume_from=resume_from
        ),
    )
