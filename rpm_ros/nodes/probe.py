"""
Driving an rpm_ros graph from outside.

Child processes, a probe node that reads /diagnostics, calls services and late-joins ``/map`` with
Nav2's static-layer QoS, and Nav2's checks of a received grid. Used by ``rpm-ros demo`` and the
end-to-end tests.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
from rpm_ros.topics import ADC_TOPIC, DEFAULT_ODOMETRY_TOPIC, POSES_TOPIC, UPDATE_TOPIC


# the environment's console scripts (rpm-ros, the node executables)
BIN = Path(sys.executable).parent


def private_domain() -> int:
    """
    Put this process and the graphs it starts on a DDS domain of their own; return its id.

    ``ROS_DOMAIN_ID`` becomes 100 + (pid mod 100), before ``rclpy.init``: a test run or a bench
    on a shared machine then never hears another's topics (a latched ``chirp_config`` of another
    run would reconfigure its nodes), nor disturbs a robot on the default domain.
    """
    domain = 100 + os.getpid() % 100
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    return domain


def another_domain(k: int = 0) -> int:
    """
    Return DDS domain ``k`` (0 or 1) of two others than :func:`private_domain` gave this process.

    For a graph that must not see the ghosts of an earlier one: the readers of a process killed
    with SIGKILL stay in discovery until their lease ends, and a player waiting for subscribers
    takes them for listeners.
    """
    return 200 + (os.getpid() + 15 * k) % 30


def nav2_checks(msg) -> list[str]:
    """
    Return what Nav2's map handling rejects.

    Empty frame, non-unit quaternion, size mismatch, too large.
    """
    problems = []
    if not msg.header.frame_id:
        problems.append('empty frame_id')
    q = msg.info.origin.orientation
    if (q.x, q.y, q.z, q.w) != (0.0, 0.0, 0.0, 1.0):
        problems.append(f'origin quaternion {(q.x, q.y, q.z, q.w)}')
    if len(msg.data) != msg.info.width * msg.info.height:
        problems.append(f'data size {len(msg.data)} != {msg.info.width} x {msg.info.height}')
    if msg.info.width > 32767 or msg.info.height > 32767:
        problems.append('width or height > 32767')
    values = set(np.frombuffer(bytes(msg.data), np.int8).tolist()) if len(msg.data) else set()
    if not values <= {-1, 0, 100}:
        problems.append(f'non-trinary values {sorted(values - {-1, 0, 100})[:5]}')
    return problems


class GraphProbe:
    """
    A node in the test process.

    Reads /diagnostics, calls services, late-joins /map with Nav2's QoS.
    """

    def __init__(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        import rclpy

        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('test_probe')
        self.counts: dict[str, dict[str, str]] = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)

    def _on_diag(self, msg) -> None:
        for s in msg.status:
            self.counts[s.name] = {kv.key: kv.value for kv in s.values}

    def spin_until(self, condition, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=0.1)
            if condition():
                return True
        return False

    def wait_for_graph(
        self, radars: list[str], timeout: float = 120.0, raw_over_dds: bool = False
    ) -> bool:
        """
        Wait until the topics between the four nodes have both their ends.

        Discovery is slow under load.

        In one process the nodes hand each other their messages without DDS
        (``graph.link_in_process``), linked before they spin: the graph is there when its
        publishers are (raw frames, chirp poses, SAR updates, the map). With ``raw_over_dds``
        (the nodes in separate processes) also until chirp poses have their two subscribers (SAR
        and occupancy), SAR updates theirs, and each ingest node reports a reader of its raw
        frames on /diagnostics (``raw_readers``): its writer has matched the SAR node's
        subscription, which this probe's own view of the graph cannot tell, and a volatile frame
        published before that is lost.
        """

        def ready() -> bool:
            n = self.node
            return (
                n.count_subscribers(DEFAULT_ODOMETRY_TOPIC) >= 1
                and n.count_publishers('/map') >= 1
                and all(
                    n.count_publishers(f'/{r}/{ADC_TOPIC}') >= 1
                    and n.count_publishers(f'/{r}/{POSES_TOPIC}') >= 1
                    and n.count_publishers(f'/{r}/{UPDATE_TOPIC}') >= 1
                    and (
                        not raw_over_dds
                        or n.count_subscribers(f'/{r}/{POSES_TOPIC}') >= 2
                        and n.count_subscribers(f'/{r}/{UPDATE_TOPIC}') >= 1
                        and self.count(f'/{r}/mmwcas_ingest', 'raw_readers') >= 1
                    )
                    for r in radars
                )
            )

        return self.spin_until(ready, timeout)

    def count(self, node: str, key: str) -> int:
        """
        Return a counter or gauge of ``node``'s last /diagnostics (gauges arrive as floats, "1.0").

        0 if none yet.
        """
        return int(float(self.counts.get(node, {}).get(key, 0)))

    def call_trigger(self, service: str, timeout: float = 60.0):
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=timeout), f'no service {service}'
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, timeout)
        return future.result()

    def change_state(self, node: str, transition: str, timeout: float = 60.0) -> bool:
        """Ask ``node``'s ``~/change_state`` for ``transition`` (configure, activate ...)."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        client = self.node.create_client(ChangeState, f'{node}/change_state')
        assert client.wait_for_service(timeout_sec=timeout), f'no service {node}/change_state'
        request = ChangeState.Request()
        request.transition.id = getattr(Transition, f'TRANSITION_{transition.upper()}')
        future = client.call_async(request)
        self.spin_until(future.done, timeout)
        self.node.destroy_client(client)
        return bool(future.result() and future.result().success)

    def lifecycle_state(self, node: str, timeout: float = 60.0) -> str:
        """Return ``node``'s lifecycle state by ``~/get_state``: unconfigured, active ...."""
        from lifecycle_msgs.srv import GetState

        client = self.node.create_client(GetState, f'{node}/get_state')
        assert client.wait_for_service(timeout_sec=timeout), f'no service {node}/get_state'
        future = client.call_async(GetState.Request())
        self.spin_until(future.done, timeout)
        self.node.destroy_client(client)
        return future.result().current_state.label

    def late_join_map(self, timeout: float = 30.0):
        from nav_msgs.msg import OccupancyGrid
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        got = []
        qos = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        sub = self.node.create_subscription(OccupancyGrid, '/map', got.append, qos)
        self.spin_until(lambda: bool(got), timeout)
        self.node.destroy_subscription(sub)
        return got[-1] if got else None

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.shutdown()


def start(cmd: list[str], log: Path, cwd: Path) -> subprocess.Popen:
    """
    Start ``cmd`` in ``cwd``, its output into ``log``, in a process group of its own.

    SIGINT and SIGTERM start at their defaults whatever this process inherited (a script's
    background job ignores SIGINT), so :func:`stop` reaches it.
    """
    from rpm_ros.nodes.executor import default_stop_signals

    env = dict(os.environ, PYTHONUNBUFFERED='1')
    return subprocess.Popen(
        cmd,
        cwd=cwd,
        stdout=open(log, 'w'),
        stderr=subprocess.STDOUT,
        env=env,
        start_new_session=True,
        preexec_fn=default_stop_signals,
    )


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout: float = 90.0) -> int:
    """
    Send ``sig`` to ``proc``'s process group, wait up to ``timeout`` [s]; its exit code.

    Past the timeout the group and every process ``proc`` started are killed (``rpm-ros run``
    starts each node in a process group of its own, out of reach of ``killpg``), so none lives
    on into the next test.
    """
    family = descendants(proc.pid)
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        for kill, pid in [(os.killpg, proc.pid)] + [(os.kill, p) for p in family]:
            try:
                kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        return proc.wait()


def descendants(pid: int) -> list[int]:
    """Return the process ids ``pid`` started, and theirs (Linux ``/proc``)."""
    children: dict[int, list[int]] = {}
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found
