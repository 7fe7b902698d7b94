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


def spin(nodes: list) -> None:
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
        # raises RCLError ("the given context is not valid") instead of
        # ExternalShutdownException; a normal stop
    finally:
        close(nodes, executor)


def close(nodes: list, executor=None) -> None:
    """
    Stop ``nodes`` as at shutdown: print each one's summary, run its ``shutdown()`` hook.

    Then destroy them and shut rclpy down. A teardown that still runs
    :data:`TEARDOWN_LIMIT` seconds after the hooks (the map is saved by then)
    ends the process with its threads' stacks on stderr (:func:`exit_within`).
    """
    for n in nodes:
        diag = getattr(n, 'diag', None)
        if diag is not None:
            print(f'[{n.get_fully_qualified_name()}] {diag.summary()}', file=sys.stderr)
        hook = getattr(n, 'shutdown', None)
        if hook is not None:
            try:
                hook()
            except Exception as exc:  # a failed save must still be reported, the others still run
                print(f'{n.get_name()}: shutdown failed: {exc}', file=sys.stderr)
    guard = exit_within(TEARDOWN_LIMIT)
    if executor is not None:
        executor.shutdown()
    for n in nodes:
        n.destroy_node()
    if rclpy.ok():
        rclpy.shutdown()
    guard.cancel()


def default_stop_signals() -> None:
    """
    Give a node process SIGINT and SIGTERM at their defaults (run in the child before exec).

    A process started with SIGINT ignored (a script's background job) passes that on; a node
    that inherited it would not stop on Ctrl-C.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


TEARDOWN_LIMIT = 20.0  # s for rclpy's teardown, and for the interpreter's exit after it


def exit_within(limit: float):
    """
    End the process ``limit`` [s] from now unless it has exited or the timer is cancelled.

    Return the timer (``cancel()`` it). What runs after the nodes' shutdown
    hooks is rclpy's and the middleware's teardown and the interpreter's
    exit; where either hangs the node would never exit and a launcher would
    have to kill it. The process then says so, writes every thread's stack to
    stderr and exits 1. Only for a node's process: it ends the whole process.
    """
    import faulthandler
    import os
    import threading

    def end() -> None:
        print(
            f'rpm_ros: the ROS teardown still runs {limit:g} s after the nodes stopped (their '
            'maps and state are saved); exiting. Its threads:',
            file=sys.stderr,
        )
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stderr.flush()
        os._exit(1)

    timer = threading.Timer(limit, end)
    timer.daemon = True
    timer.start()
    return timer


def start(build) -> int:
    """
    Build the nodes with ``build()``, spin them until shutdown; return the exit code.

    ``build(nodes)`` appends each node to ``nodes`` as it is made. A
    configuration error is one line and exit 2. Ctrl-C or SIGTERM while the
    nodes are built (the SAR node's warm-up takes seconds) stops them as at
    shutdown, with one line, and exits 0.
    """
    nodes: list = []
    try:
        build(nodes)
    except (RpmError, ParameterException, NameValidationException) as exc:
        print(f'rpm_ros: error: {exc}', file=sys.stderr)
        for n in nodes:
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        return 2
    except BaseException as exc:
        interrupted = isinstance(exc, (KeyboardInterrupt, ExternalShutdownException))
        if not interrupted and rclpy.ok():
            raise  # the signal handler had not shut the context down: a real error
        names = ', '.join(n.get_name() for n in nodes) or 'none'
        print(f'rpm_ros: stopped while starting (nodes built: {names})', file=sys.stderr)
        close(nodes)
        return 0
    spin(nodes)
    return 0


def run_process(args: list[str], build) -> int:
    """
    Run a node process: ``rclpy.init(args)``, then :func:`start` with ``build``; the exit code.

    The interpreter's exit after it is bounded too (:func:`exit_within`). The C allocator keeps
    the frames' freed memory for the next frames
    (:func:`~rpm_ros.native.allocator.keep_freed_memory`).
    """
    from rpm_ros.native.allocator import keep_freed_memory

    keep_freed_memory()
    rclpy.init(args=args)
    code = start(build)
    exit_within(TEARDOWN_LIMIT)
    return code


def run_nodes(args, classes: list) -> int:
    """Run one node process that constructs each class (a node's executable, ``ros2 run``)."""

    def build(nodes: list) -> None:
        for cls in classes:
            nodes.append(cls())

    return run_process(args if args is not None else sys.argv, build)
