"""
The four nodes as Nav2's lifecycle manager drives them: through ``~/change_state`` of each.

Unconfigured with ``autostart: false``, subscribed only while active, finalized by shutdown; with
the default they are active at once.
"""

import signal

import pytest
from ros_helpers import BIN, GraphProbe, start, stop

NODES = ('/radar0/mmwcas_ingest', '/pose_interpolator', '/sar_backprojection', '/occupancy_mapper')


def _inputs(probe) -> dict:
    """Return the subscribers on what each node reads (ingest: its frame timer's output)."""
    n = probe.node
    return {
        '/pose_interpolator': n.count_subscribers('/radar0/frame_info') > 0
        and n.count_subscribers('/Odometry') > 0,
        '/sar_backprojection': n.count_subscribers('/radar0/adc_raw') > 0,
        '/occupancy_mapper': n.count_subscribers('/radar0/sar_update') > 0,
    }


@pytest.mark.slow
def test_a_lifecycle_manager_drives_every_node_from_another_process(corridor_run, tmp_path):
    params = corridor_run / 'sim' / 'params.yaml'
    graph = start(
        [str(BIN / 'rpm-ros'), 'run', '--params', str(params), '--ros-args',
         '-p', 'autostart:=false', '-p', f'save_dir:={tmp_path / "maps"}',
         '-p', 'sar.backend:=eager', '-p', 'sar.compile:=false'],
        tmp_path / 'graph.log',
        tmp_path,
    )
    probe = GraphProbe()
    try:
        for node in NODES:
            assert probe.lifecycle_state(node) == 'unconfigured', (tmp_path / 'graph.log')
        assert not any(_inputs(probe).values())  # nothing subscribed before activation
        for node in NODES:
            assert probe.change_state(node, 'configure') and probe.lifecycle_state(node) == (
                'inactive'
            )
        assert not any(_inputs(probe).values())
        for node in NODES:
            assert probe.change_state(node, 'activate')
            assert probe.lifecycle_state(node) == 'active'
        assert probe.spin_until(lambda: all(_inputs(probe).values()), 30), _inputs(probe)
        assert probe.change_state('/occupancy_mapper', 'deactivate')
        assert probe.spin_until(lambda: not _inputs(probe)['/occupancy_mapper'], 30)
        assert probe.change_state('/occupancy_mapper', 'cleanup')
        assert probe.lifecycle_state('/occupancy_mapper') == 'unconfigured'
        assert probe.change_state('/occupancy_mapper', 'unconfigured_shutdown')
        assert probe.lifecycle_state('/occupancy_mapper') == 'finalized'
        assert not probe.change_state('/occupancy_mapper', 'configure')  # finalized stays so
    finally:
        probe.close()
        stop(graph, signal.SIGINT)
    log = (tmp_path / 'graph.log').read_text()
    assert 'nothing mapped yet' in log and 'Traceback' not in log, log[-3000:]


def test_nodes_start_active_by_default_and_wait_unconfigured_without_autostart():
    import rclpy
    from rclpy.parameter import Parameter
    from ros_helpers import EXTRINSIC
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.nodes.pose import PoseInterpolator

    rclpy.init()
    try:
        for cls in (PoseInterpolator, OccupancyMapper):
            node = cls(parameter_overrides=EXTRINSIC)
            assert node.lifecycle_state == 'active' and list(node.subscriptions)
            node.destroy_node()
            waiting = cls(parameter_overrides=EXTRINSIC + [Parameter('autostart', value=False)])
            assert waiting.lifecycle_state == 'unconfigured' and not list(waiting.subscriptions)
            waiting.trigger_configure()
            waiting.trigger_activate()
            assert waiting.lifecycle_state == 'active' and list(waiting.subscriptions)
            waiting.trigger_deactivate()
            assert waiting.lifecycle_state == 'inactive' and not list(waiting.subscriptions)
            waiting.destroy_node()
    finally:
        rclpy.shutdown()


@pytest.mark.slow
def test_run_starts_a_process_per_node_as_the_launch_file_does_and_stops_them_all(
    corridor_run, tmp_path
):
    import subprocess

    graph = start(
        [str(BIN / 'rpm-ros'), 'run', '--params', str(corridor_run / 'sim' / 'params.yaml'),
         '--one-process', 'false', '--log-level', 'debug', '--namespace', 'robot1',
         '--ros-args', '-p', 'sar.backend:=eager', '-p', 'sar.compile:=false',
         '-p', f'save_dir:={tmp_path}'],
        tmp_path / 'graph.log',
        tmp_path,
    )
    probe = GraphProbe()
    try:
        wanted = {
            ('mmwcas_ingest', '/robot1/radar0'), ('mmwcas_ingest', '/robot1/radar1'),
            ('pose_interpolator', '/robot1'), ('sar_backprojection', '/robot1'),
            ('occupancy_mapper', '/robot1'),
        }
        assert probe.spin_until(
            lambda: wanted <= set(probe.node.get_node_names_and_namespaces()), 120
        ), (tmp_path / 'graph.log').read_text()[-3000:]
        children = subprocess.run(
            ['pgrep', '-P', str(graph.pid)], capture_output=True, text=True
        ).stdout.split()
        assert len(children) == 5  # one process per node
    finally:
        probe.close()
        assert stop(graph, signal.SIGINT) == 0
    assert 'DEBUG' in (tmp_path / 'graph.log').read_text()
