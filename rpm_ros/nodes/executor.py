"""
Running nodes: spinning them in one executor, and each node's executable (``ros2 run``).

A SingleThreadedExecutor spins them: the back-projection and the occupancy
updates run in the nodes' worker threads (``nodes/worker.py``), so callbacks
are short (rclpy's MultiThreadedExecutor keeps its main thread busy in its
wait loop: docs/performance.md). Ctrl-C and SIGTERM shut the context down,
after which the occupancy mapper flushes its queue and saves the map, and the
executor is shut down before ``rclpy.shutdown()`` (a thread still spinning at
interpreter exit aborts the process).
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
