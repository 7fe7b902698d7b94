"""
The four nodes over a real rclpy / Fast DDS graph.

A simulated run played with /clock becomes a Nav2-ready map.
"""

import json
from pathlib import Path
import signal

import numpy as np
import pytest
from ros_helpers import BIN, GraphProbe, nav2_checks, start, stop
from rpm_ros.cli import main as cli
from rpm_ros.io.map_files import read_map_server, read_npz
from rpm_ros.nodes.messages import sar_update_from_msg
from rpm_ros.nodes.probe import another_domain


pytestmark = pytest.mark.slow  # graphs, benches and Dask: pytest -m 'not slow' leaves them out


# the simple scenes (walls along the path, nothing behind them): quick runs of clean geometry
SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'
FRAMES = 30


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp('graph')
    assert (
        cli(
            [
                'simulate',
                str(SCENES / 'corridor.yaml'),
                '--out',
                str(out / 'sim'),
                '--duration',
                '3',
                '--loops',
                '4',
                '--radars',
                'radar0',
                '--quiet',
            ]
        )
        == 0
    )
    import yaml

    for params in (out / 'sim' / 'params.yaml', out / 'sim' / 'run' / 'params.yaml'):
        doc = yaml.safe_load(params.read_text())  # the nodes back-project exactly, as offline
        doc['/**']['ros__parameters']['sar'] = {'backend': 'exact'}
        params.write_text(yaml.safe_dump(doc))
    assert cli(['map', str(out / 'sim'), '--out', str(out / 'offline'), '--quiet']) == 0
    # sigma_a from the data, over the updates the node has made when it is asked: all but the last
    # delay_frames,
    # which a save runs on a copy of the map only (they wait for frames that would focus them)
    from rpm_ros.io.run_input import open_input
    from rpm_ros.occupancy.replay import UpdateRecorder
    from rpm_ros.occupancy.sigma_estimate import estimate_of_recording
    from rpm_ros.offline import map_run

    config = open_input(out / 'sim').params.config
    recorder = UpdateRecorder()
    map_run(out / 'sim', out / 'recorded', recorder=recorder)
    recorder.updates = recorder.updates[: -config.occupancy.delay_frames]
    (out / 'estimate.json').write_text(
        json.dumps(estimate_of_recording(recorder, config))
    )
    return out


def _play(run: Path, log: Path, topics: str = '/Odometry'):
    return start(
        [
            str(BIN / 'rpm-ros'),
            'play',
            str(run / 'sim' / 'run'),
            '--clock',
            '--rate',
            '0.5',
            '--topics',
            topics,
            '--wait-subscribers',
            '60',
        ],
        log,
        run,
    )


def _check_graph(
    run: Path,
    probe: GraphProbe,
    procs: list,
    saved: Path,
    sig=signal.SIGINT,
    topics='/Odometry',
    raw_over_dds=False,
):
    if topics == '/Odometry':
        assert probe.wait_for_graph(['radar0'], raw_over_dds=raw_over_dds), (
            f'the four nodes did not discover each other: {json.dumps(probe.counts)}'
        )
    player = _play(run, saved.parent / f'{saved.name}_play.log', topics)
    assert player.wait(120) == 0
    assert probe.spin_until(
        lambda: probe.count('/sar_backprojection', 'processed') >= FRAMES, 240
    ), json.dumps(probe.counts)  # in full: pytest shortens the repr of a dict
    assert probe.spin_until(lambda: probe.count('/occupancy_mapper', 'updates') >= FRAMES, 60), (
        json.dumps(probe.counts)
    )
    result = probe.call_trigger('/occupancy_mapper/save_map')
    assert result.success, result.message
    offline_estimate = json.loads((run / 'estimate.json').read_text())['sigma_a']

    def live_estimate():
        return float(probe.counts.get('/occupancy_mapper', {}).get('sigma_a_estimate', 'nan'))

    assert probe.spin_until(
        lambda: live_estimate() == pytest.approx(offline_estimate, rel=1e-9), 10
    ), f'/diagnostics sigma_a_estimate {live_estimate()}, offline {offline_estimate}'
    # from a frame's stamp to the first /map that holds it: at least the two-frame focus delay
    latency = float(probe.counts['/occupancy_mapper'].get('map_latency_p95_s', 'nan'))
    assert 0.2 <= latency < 30.0, latency
    msg = probe.late_join_map()
    assert msg is not None, "no map for a late-joining subscriber with Nav2's static-layer QoS"
    assert nav2_checks(msg) == []
    offline = read_npz(run / 'offline' / 'map.npz')
    assert (msg.info.width, msg.info.height) == (offline.shape[1], offline.shape[0])
    assert (msg.info.origin.position.x, msg.info.origin.position.y) == offline.origin
    data = np.frombuffer(bytes(msg.data), np.int8).reshape(msg.info.height, msg.info.width)
    np.testing.assert_array_equal(data, offline.trinary(0.65, 0.25))
    for p in procs:
        assert stop(p, sig) == 0  # a clean exit on Ctrl-C or SIGTERM, which saves the map
    back = read_map_server(
        saved / 'map.yaml'
    )  # written on shutdown, read back with map_server's rules
    np.testing.assert_array_equal(
        np.nan_to_num(back.probability, nan=-1),
        np.nan_to_num(np.where(data == 100, 1.0, np.where(data == 0, 0.0, np.nan)), nan=-1),
    )
    for name in ('pose_interpolator', 'sar_backprojection', 'occupancy_mapper'):
        assert probe.count(f'/{name}', 'dropped_pose') == 0
    # each node says where its time went: the SAR node ran the kernel once per frame it mapped
    sar = '/sar_backprojection'
    assert probe.count(sar, 'stage_kernel_calls') == probe.count(sar, 'processed') >= FRAMES
    assert probe.count('/pose_interpolator', 'stage_poses_message_calls') >= FRAMES
    assert probe.count('/occupancy_mapper', 'stage_sar_update_read_calls') >= FRAMES
    if raw_over_dds:  # every raw frame went out with the SAR node's reader matched
        assert probe.count('/radar0/mmwcas_ingest', 'raw_readers') >= 1
        assert probe.count('/radar0/mmwcas_ingest', 'published_unread') == 0


def test_four_nodes_in_one_process_build_the_offline_map(run):
    saved = run / 'saved_one'
    probe = GraphProbe()
    from rpm_ros.nodes import qos
    from sensor_msgs.msg import Image

    raw = []  # the SAR node takes the frames in process; a subscriber outside still gets them
    probe.node.create_subscription(
        Image, '/radar0/adc_raw', lambda m: raw.append(m.header.stamp), qos.RAW_FRAMES
    )
    pictures = []  # the SAR amplitude for RViz, published while someone listens
    probe.node.create_subscription(Image, '/sar_image', pictures.append, qos.LATCHED)
    from sensor_msgs.msg import PointCloud2

    clouds = {'/radar0/chirp_poses': [], '/radar0/sar_update': []}  # handed in process, too
    for topic, got in clouds.items():
        probe.node.create_subscription(PointCloud2, topic, got.append, qos.UPDATES)
    graph = None
    try:
        graph = start(
            [
                str(BIN / 'rpm-ros'),
                'run',
                '--params',
                str(run / 'sim' / 'params.yaml'),
                '--use-sim-time',
                '--ros-args',
                '-p',
                'queue_seconds:=100.0',
                '-p',
                f'save_dir:={saved}',
            ],
            run / 'one.log',
            run,
        )
        _check_graph(run, probe, [graph], saved)
        assert raw, "no raw frame reached a subscriber outside the graph's process"
        assert pictures, 'no /sar_image'
        pic = pictures[-1]
        img = np.frombuffer(bytes(pic.data), np.uint8).reshape(pic.height, pic.width)
        assert (
            pic.encoding == 'mono8' and img.max() == 255
        )  # 40 dB below the brightest cell, and up
        assert np.mean(img == 0) > 0.5, 'most of the SAR window should be 40 dB below the walls'
        log = (run / 'one.log').read_text()
        for topic in ('adc_raw', 'frame_info', 'chirp_poses', 'sar_update'):
            assert f'/radar0/{topic} from ' in log and 'taken in process' in log, topic
        for topic, got in clouds.items():  # a subscriber outside still gets them, as messages
            assert got and got[-1].width > 0, f'nothing on {topic} outside the process'
        update = sar_update_from_msg(clouds['/radar0/sar_update'][-1])
        assert (update['count'] > 0).all()
    finally:
        if (
            graph is not None
        ):  # after a failed check the graph still runs: it would feed the next test
            stop(graph, signal.SIGKILL, 5)
        probe.close()


def test_four_nodes_as_separate_processes_build_the_offline_map(run):
    saved = run / 'saved_many'
    params = str(run / 'sim' / 'params.yaml')
    common = ['--ros-args', '--params-file', params, '-p', 'use_sim_time:=true']
    probe = GraphProbe()
    procs = []
    try:
        procs.append(
            start(
                [str(BIN / 'mmwcas_ingest')]
                + common
                + ['-r', '__ns:=/radar0', '-p', f'capture_dir:={run / "sim" / "radar0"}'],
                run / 'ingest.log',
                run,
            )
        )
        procs.append(start([str(BIN / 'pose_interpolator')] + common, run / 'pose.log', run))
        procs.append(
            start(
                [str(BIN / 'sar_backprojection')] + common + ['-p', 'queue_seconds:=100.0'],
                run / 'sar.log',
                run,
            )
        )
        procs.append(
            start(
                [str(BIN / 'occupancy_mapper')] + common + ['-p', f'save_dir:={saved}'],
                run / 'occ.log',
                run,
            )
        )
        _check_graph(run, probe, procs, saved, sig=signal.SIGTERM, raw_over_dds=True)
    finally:
        for p in procs:
            stop(p, signal.SIGKILL, 5)
        probe.close()


def test_a_recorded_bag_replayed_through_the_nodes_builds_the_offline_map(run):
    """No ingest: the bag's raw frames, chirp configuration and frame headers drive the graph."""
    saved = run / 'saved_bag'
    probe = GraphProbe()
    graph = None
    try:
        graph = start(
            [
                str(BIN / 'rpm-ros'),
                'run',
                '--params',
                str(run / 'sim' / 'params.yaml'),
                '--use-sim-time',
                '--no-ingest',
                '--ros-args',
                '-p',
                'queue_seconds:=100.0',
                '-p',
                f'save_dir:={saved}',
            ],
            run / 'bag.log',
            run,
        )
        assert probe.spin_until(
            lambda: (
                probe.node.count_subscribers('/radar0/adc_raw') >= 1
                and probe.node.count_subscribers('/radar0/frame_info') >= 1
            ),
            120,
        )
        _check_graph(
            run,
            probe,
            [graph],
            saved,
            topics='/Odometry,/radar0/adc_raw,/radar0/chirp_config,/radar0/frame_info',
        )
    finally:
        if graph is not None:
            stop(graph, signal.SIGKILL, 5)
        probe.close()


def test_one_process_in_a_namespace_keeps_each_radars_ingest_in_its_own(run):
    from rpm_ros.io.launch_plan import command_line, node_specs

    spec = node_specs(run / 'sim' / 'params.yaml', 'robot1', use_sim_time=True, one_process=True)
    graph = start(command_line(spec[0], BIN), run / 'ns.log', run)
    probe = GraphProbe()
    try:
        n = probe.node
        wanted = {('mmwcas_ingest', '/robot1/radar0'), ('sar_backprojection', '/robot1')}

        def ready() -> bool:
            return (
                n.count_publishers('/robot1/radar0/adc_raw') == 1
                and n.count_publishers('/robot1/map') == 1
                and n.count_publishers('/robot1/radar0/chirp_poses') == 1
                and wanted <= set(n.get_node_names_and_namespaces())  # among any others
            )

        def seen() -> str:  # which of ready()'s conditions held, for the message
            topics = ('/robot1/radar0/adc_raw', '/robot1/map', '/robot1/radar0/chirp_poses')
            return (
                f'publishers {({t: n.count_publishers(t) for t in topics})}, '
                f'nodes {sorted(n.get_node_names_and_namespaces())}\n'
            )

        assert probe.spin_until(ready, 120), seen() + (run / 'ns.log').read_text()[-3000:]
        log = (run / 'ns.log').read_text()  # the namespaced topics are the ones linked
        assert '/robot1/radar0/chirp_poses from /robot1/pose_interpolator taken in process' in log
    finally:
        probe.close()
        stop(graph, signal.SIGINT)


def test_a_graph_killed_mid_replay_resumes_from_its_autosave_to_the_offline_map(
    run, monkeypatch
):
    """Check a kill -9 (a crash, a dead battery): the autosave is all that is left and needed."""
    first, second = run / 'crashed', run / 'resumed'
    monkeypatch.setenv('ROS_DOMAIN_ID', str(another_domain()))  # its ghosts stay its own
    probe = GraphProbe()
    graph = player = None

    def graph_with(*params: str, log: str, cli: tuple = ()):
        args = [str(BIN / 'rpm-ros'), 'run', '--params', str(run / 'sim' / 'params.yaml'),
                '--use-sim-time', *cli, '--ros-args', '-p', 'queue_seconds:=100.0']
        for p in params:
            args += ['-p', p]
        return start(args, run / log, run)

    try:
        graph = graph_with('autosave_period:=0.5', f'save_dir:={first}', log='crashed.log')
        assert probe.wait_for_graph(['radar0']), json.dumps(probe.counts)
        player = _play(run, run / 'crashed_play.log')
        assert probe.spin_until(
            lambda: probe.count('/occupancy_mapper', 'autosaved') >= 1
            and probe.count('/occupancy_mapper', 'updates') >= FRAMES // 3,
            240,
        ), json.dumps(probe.counts)
        stop(graph, signal.SIGKILL, 5)
        stop(player, signal.SIGKILL, 5)
        state = first / 'state'
        assert {p.name for p in state.iterdir()} >= {'sar_state.npz', 'occupancy_state.npz'}
        assert probe.count('/sar_backprojection', 'processed') < FRAMES  # killed mid-replay
        probe.counts.clear()
        graph = graph_with(  # as the README says: rpm-ros run --resume-from
            f'save_dir:={second}', log='resumed.log', cli=('--resume-from', str(state))
        )
        assert probe.wait_for_graph(['radar0']), json.dumps(probe.counts)
        player = _play(run, run / 'resumed_play.log')
        assert player.wait(120) == 0

        def done() -> bool:
            sar = probe.count('/sar_backprojection', 'processed')
            skipped = probe.count('/sar_backprojection', 'skipped_in_state')
            return skipped > 0 and sar + skipped >= FRAMES and (
                probe.count('/occupancy_mapper', 'updates') >= sar
            )

        assert probe.spin_until(done, 240), json.dumps(probe.counts)
        result = probe.call_trigger('/occupancy_mapper/save_map')
        assert result.success, result.message
    finally:
        for proc in (graph, player):
            if proc is not None:
                stop(proc, signal.SIGKILL, 5)
        probe.close()
    resumed = read_npz(second / 'map.npz')
    offline = read_npz(run / 'offline' / 'map.npz')
    assert resumed.shape == offline.shape and resumed.origin == offline.origin
    np.testing.assert_array_equal(resumed.trinary(0.65, 0.25), offline.trinary(0.65, 0.25))
    np.testing.assert_allclose(resumed.probability, offline.probability, atol=1e-9)
