"""
Stopping the nodes at any moment, leaving none behind.

Ctrl-C while they are built, and the escalation of ``rpm-ros run --one-process false``: SIGINT,
then SIGTERM, then SIGKILL.
"""

import signal
import subprocess
import sys
import time

import pytest


class _Hooked:
    """Stand-in for a built node: records its shutdown hook and destruction."""

    def __init__(self, name: str, said: list) -> None:
        self.name, self.said = name, said

    def get_name(self) -> str:
        return self.name

    def shutdown(self) -> None:
        self.said.append(f'{self.name} stopped')

    def destroy_node(self) -> None:
        self.said.append(f'{self.name} destroyed')


def test_ctrl_c_while_the_nodes_are_built_stops_those_built_and_exits_0(capfd):
    import rclpy
    from rpm_ros.nodes.executor import start

    said: list = []

    def build(nodes: list) -> None:
        nodes.append(_Hooked('pose_interpolator', said))
        raise KeyboardInterrupt  # Ctrl-C during the next node's construction

    rclpy.init()
    assert start(build) == 0
    assert said == ['pose_interpolator stopped', 'pose_interpolator destroyed']
    assert not rclpy.ok()  # the context is shut down: the process can exit
    err = capfd.readouterr().err
    assert 'stopped while starting (nodes built: pose_interpolator)' in err
    assert 'Traceback' not in err


def test_a_configuration_error_while_the_nodes_are_built_is_one_line_and_exit_2(capfd):
    import rclpy
    from rpm_ros.errors import ConfigError
    from rpm_ros.nodes.executor import start

    said: list = []

    def build(nodes: list) -> None:
        nodes.append(_Hooked('pose_interpolator', said))
        raise ConfigError('sar.fov_deg must lie in [1, 180], found 400')

    rclpy.init()
    assert start(build) == 2
    assert said == ['pose_interpolator destroyed']  # nothing ran, so nothing to save
    assert not rclpy.ok()
    assert 'rpm_ros: error: sar.fov_deg must lie in [1, 180], found 400' in capfd.readouterr().err


def test_any_other_error_while_the_nodes_are_built_is_raised():
    import rclpy
    from rpm_ros.nodes.executor import start

    def build(nodes: list) -> None:
        raise ValueError('a bug')

    rclpy.init()
    try:
        with pytest.raises(ValueError, match='a bug'):
            start(build)
    finally:
        if rclpy.ok():
            rclpy.shutdown()


def _child(ignore: tuple[str, ...]) -> subprocess.Popen:
    """Start a Python that ignores the signals named in ``ignore`` and sleeps; return it ready."""
    from rpm_ros.nodes.executor import default_stop_signals

    code = (
        'import signal, sys, time\n'
        + ''.join(f'signal.signal(signal.{s}, signal.SIG_IGN)\n' for s in ignore)
        + 'print("ready", flush=True)\ntime.sleep(60)\n'
    )
    proc = subprocess.Popen(
        [sys.executable, '-c', code],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_stop_signals,  # whatever this process inherited, as rpm-ros run does
    )
    assert proc.stdout.readline().strip() == 'ready'
    return proc


def test_nodes_that_outlast_their_grace_get_sigterm_then_sigkill(monkeypatch, capsys):
    from rpm_ros.cli import run

    # graces long enough for a Python on a loaded machine to exit on the signal it takes
    monkeypatch.setattr(run, 'STOP_GRACE_S', 3.0)
    monkeypatch.setattr(run, 'TERM_GRACE_S', 3.0)
    procs = {
        '/a': _child(()),  # stops on SIGINT
        '/b': _child(('SIGINT',)),  # stops on SIGTERM
        '/c': _child(('SIGINT', 'SIGTERM')),  # only SIGKILL stops it
    }
    t0 = time.monotonic()
    codes = run.stop_processes(procs, signal.SIGINT)
    assert codes == [-signal.SIGINT, -signal.SIGTERM, -signal.SIGKILL]
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert 'rpm-ros run: /b, /c still running; sending SIGTERM' in err
    assert 'rpm-ros run: /c still running; sending SIGKILL' in err
    assert all(p.poll() is not None for p in procs.values())


def test_sigterm_to_run_starts_the_escalation_at_sigterm(monkeypatch, capsys):
    from rpm_ros.cli import run

    monkeypatch.setattr(run, 'TERM_GRACE_S', 3.0)
    procs = {'/a': _child(('SIGINT',)), '/b': _child(('SIGINT', 'SIGTERM'))}
    codes = run.stop_processes(procs, signal.SIGTERM)
    assert codes == [-signal.SIGTERM, -signal.SIGKILL]
    assert 'SIGINT' not in capsys.readouterr().err


def test_a_node_process_whose_teardown_hangs_exits_1_with_its_threads_stacks():
    code = (
        'import time\n'
        'from rpm_ros.nodes.executor import exit_within\n'
        'exit_within(0.5)\n'
        'def stuck_in_teardown():\n'
        '    time.sleep(30)\n'
        'stuck_in_teardown()\n'
    )
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=20)
    assert done.returncode == 1 and time.monotonic() - t0 < 15
    assert 'the ROS teardown still runs 0.5 s after the nodes stopped' in done.stderr
    assert 'stuck_in_teardown' in done.stderr  # the stack says where it hung


def test_a_cancelled_exit_timer_leaves_the_process_running():
    code = (
        'import time\n'
        'from rpm_ros.nodes.executor import exit_within\n'
        'exit_within(0.3).cancel()\n'
        'time.sleep(1.0)\n'
        'print("still here")\n'
    )
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=20)
    assert done.returncode == 0 and done.stdout.strip() == 'still here'


def test_what_a_job_that_ignores_sigint_starts_still_stops_on_sigint(tmp_path):
    from rpm_ros.nodes.probe import start, stop

    log = tmp_path / 'child.log'
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a script's background job
    try:
        proc = start(
            [sys.executable, '-c', 'import time; print("up", flush=True); time.sleep(60)'],
            log,
            tmp_path,
        )
    finally:
        signal.signal(signal.SIGINT, before)
    deadline = time.monotonic() + 30
    while 'up' not in log.read_text() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert stop(proc, signal.SIGINT, timeout=10) == -signal.SIGINT  # not killed at the timeout
