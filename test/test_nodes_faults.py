"""
Each node keeps running through bad input, logs what it dropped and why.

And never loses the map.
"""

import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from ros_helpers import PROFILE, published, ros  # noqa: F401 (ros: the module's rclpy context)
from rpm_ros.errors import ConfigError
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.nodes.messages import (
    image_from_frame,
    InProcessFrame,
    poses_from_msg,
    poses_to_msg,
    to_time,
)
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger


EXTRINSIC = [
    Parameter('radars', value=['radar0']),
    Parameter('radar0.extrinsic_T', value=[0.0, 0.0, 0.0]),
    Parameter('radar0.extrinsic_R', value=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
]


def _odom(t, x):
    from nav_msgs.msg import Odometry

    m = Odometry()
    m.header.stamp, m.header.frame_id = to_time(t), 'camera_init'
    m.pose.pose.position.x, m.pose.pose.orientation.w = float(x), 1.0
    return m


def _pose_node(**overrides):
    from rpm_ros.nodes.pose import PoseInterpolator

    node = PoseInterpolator(
        parameter_overrides=EXTRINSIC + [Parameter(k, value=v) for k, v in overrides.items()]
    )
    node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
    return node, published(node.pubs['radar0'])


def _frame_info(t):
    h = Header()
    h.stamp, h.frame_id = to_time(t), 'radar0'
    return h


def test_a_radar_with_no_extrinsic_is_refused_by_name():
    from rpm_ros.nodes.pose import PoseInterpolator

    with pytest.raises(ConfigError, match="radar 'radar0' has no extrinsic.*radar0.extrinsic_T"):
        PoseInterpolator(parameter_overrides=[Parameter('radars', value=['radar0'])])


def test_an_unknown_parameter_is_refused_by_name():
    from rpm_ros.nodes.sar import SarBackprojection

    with pytest.raises(ConfigError, match='unknown parameter.*sar.fov_degs'):
        SarBackprojection(parameter_overrides=EXTRINSIC + [Parameter('sar.fov_degs', value=45.0)])


def test_frames_wait_for_late_odometry_instead_of_extrapolating():
    node, sent = _pose_node()
    node._on_odom(_odom(0.0, 0.0))
    node._on_odom(_odom(0.1, 0.1))
    node._on_frame(
        'radar0', _frame_info(0.08)
    )  # its last chirp is at 0.08 + 0.5 ms < 0.1: posed now
    assert len(sent) == 1
    node._on_frame('radar0', _frame_info(0.15))  # no odometry after 0.15 yet
    assert len(sent) == 1
    node._on_odom(_odom(0.2, 0.2))  # late odometry arrives
    assert len(sent) == 2
    x = poses_from_msg(sent[1])[:, 0, 3]
    np.testing.assert_allclose(x[0], 0.15, atol=1e-9)
    node.destroy_node()


def test_an_odometry_gap_drops_the_frames_inside_it_and_the_node_goes_on():
    node, sent = _pose_node()
    for t in (0.0, 0.1, 0.6, 0.7):
        node._on_odom(_odom(t, t))
    node._on_frame(
        'radar0', _frame_info(0.3)
    )  # bracket 0.1 .. 0.6 is wider than pose.max_gap 0.25
    node._on_frame('radar0', _frame_info(0.62))
    assert [m.header.stamp.nanosec for m in sent] == [to_time(0.62).nanosec]
    assert node.diag.counts.get('dropped_pose') == 1
    node.destroy_node()


def test_a_jump_back_in_time_resets_the_buffer():
    node, sent = _pose_node()
    for t in (10.0, 10.1, 10.2):
        node._on_odom(_odom(t, t))
    node._on_odom(_odom(2.0, 2.0))  # the bag looped
    assert [o[0] for o in node.odom] == [2.0]
    node._on_odom(_odom(2.1, 2.1))
    node._on_frame('radar0', _frame_info(2.05))
    assert len(sent) == 1
    node.destroy_node()


def test_mislabelled_or_truncated_frames_are_dropped_and_good_ones_still_mapped():
    from rpm_ros.nodes.sar import SarBackprojection

    node = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.compile', value=False), Parameter('sar.range_max', value=2.0)]
    )
    node.stop_workers()  # the test drives node._process itself
    node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
    sent = published(node.pubs['radar0'])
    rng = np.random.default_rng(0)
    good = rng.integers(-100, 100, (1, 12, 16, 64, 2)).astype(np.int16)
    poses = poses_to_msg(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(1.0), 'camera_init')

    def feed(img, t):
        img.header.stamp = to_time(t)
        poses.header.stamp = to_time(t)
        node._on_frame('radar0', img)
        node._on_poses('radar0', poses)
        node._process()

    wrong_rows = image_from_frame(good[:, :, :8], 1.0, 'radar0')  # 8 RX instead of 16
    feed(wrong_rows, 1.0)
    bad_encoding = image_from_frame(good, 1.1, 'radar0')
    bad_encoding.encoding = 'mono16'
    feed(bad_encoding, 1.1)
    truncated = image_from_frame(good, 1.2, 'radar0')
    truncated.data = truncated.data[:-100]
    feed(truncated, 1.2)
    assert sent == [] and node.diag.counts['dropped_bad_frame'] == 3
    feed(image_from_frame(good, 1.3, 'radar0'), 1.3)
    assert len(sent) == 1 and sent[0].width > 0
    # the same from the ingest in the same process (no Image built): a wrong shape is dropped by
    # name
    said, drop = [], node.diag.drop
    node.diag.drop = lambda reason, message: (said.append(message), drop(reason, message))
    feed(InProcessFrame(Header(frame_id='radar0'), good[:, :, :8]), 1.4)
    assert len(sent) == 1 and node.diag.counts['dropped_bad_frame'] == 4
    assert 'radar0/adc_raw (in process): a frame of shape (1, 12, 8, 64, 2)' in said[-1], said
    feed(InProcessFrame(Header(frame_id='radar0'), good), 1.5)
    assert len(sent) == 2 and sent[1].width > 0
    # poses that are not a pose cloud: the frame is dropped, naming the topic
    good_poses, poses = poses, sent[0]  # an update cloud where poses belong
    feed(image_from_frame(good, 1.6, 'radar0'), 1.6)
    assert len(sent) == 2 and node.diag.counts['dropped_bad_frame'] == 5
    assert said[-1].startswith('radar0/chirp_poses: fields'), said[-1]
    poses = good_poses
    feed(image_from_frame(good, 1.7, 'radar0'), 1.7)
    assert len(sent) == 3
    node.destroy_node()


def test_a_failing_sar_image_is_counted_and_back_projection_goes_on():
    from rpm_ros.nodes.sar import SarBackprojection

    node = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.compile', value=False), Parameter('sar.range_max', value=2.0)]
    )
    node.stop_workers()  # the test drives node._process itself
    node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
    sent, pictures = published(node.pubs['radar0']), published(node.image_pub)
    node.image_pub.get_subscription_count = lambda: 1
    frames = np.random.default_rng(1).integers(-100, 100, (2, 1, 12, 16, 64, 2)).astype(np.int16)
    poses = poses_to_msg(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(1.0), 'camera_init')

    def feed(frame, t):
        poses.header.stamp = to_time(t)
        node._on_frame('radar0', image_from_frame(frame, t, 'radar0'))
        node._on_poses('radar0', poses)
        node._process()

    feed(frames[0], 1.0)
    window = node.mapper.amplitude_window
    node.mapper.amplitude_window = lambda *a: (_ for _ in ()).throw(
        MemoryError('no room for the picture')
    )
    node._publish_image()  # the timer's callback: must not raise
    assert pictures == [] and node.diag.counts['image_failed'] == 1
    feed(frames[1], 1.1)
    assert len(sent) == 2 and node.diag.counts['processed'] == 2
    node.mapper.amplitude_window = window
    node._publish_image()
    assert len(pictures) == 1 and pictures[0].width > 0 and max(pictures[0].data) == 255
    node.destroy_node()


def test_frames_projected_side_by_side_enter_the_map_in_their_order_whichever_ends_first():
    import threading

    from rpm_ros.nodes.sar import SarBackprojection

    frames = np.random.default_rng(2).integers(-100, 100, (3, 1, 12, 16, 64, 2)).astype(np.int16)
    sent = {}
    for projectors in (1, 2):
        node = SarBackprojection(
            parameter_overrides=EXTRINSIC
            + [
                Parameter('sar.compile', value=False),
                Parameter('sar.range_max', value=2.0),
                Parameter('projectors', value=projectors),
            ]
        )
        node.stop_workers()  # the test drives node._process itself
        node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
        sent[projectors] = published(node.pubs['radar0'])
        project = node.mapper.project

        def slow_first(radar, frame, poses, threads=None, project=project):
            if np.array_equal(frame, frames[0]):
                time.sleep(0.3)  # the first frame's projection ends after the second's
            return project(radar, frame, poses, threads)

        node.mapper.project = slow_first
        for k, frame in enumerate(frames):
            t = 1.0 + 0.1 * k
            node._on_frame('radar0', image_from_frame(frame, t, 'radar0'))
            node._on_poses(
                'radar0', poses_to_msg(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(t), 'x')
            )
        if projectors == 1:
            while node._process():
                pass
        else:
            threads = [threading.Thread(target=node._process) for _ in range(2)]
            for th in threads:
                th.start()
            for th in threads:
                th.join()
            node._process()
            stages = node.stages.snapshot()
            # the node was busy for less than its frames' times added: they overlapped
            assert stages['busy'][1] == 3 and stages['busy'][0] < stages['frame'][0] - 0.2
        node.destroy_node()
    stamps = [[m.header.stamp.nanosec for m in sent[n]] for n in (1, 2)]
    assert stamps[0] == stamps[1] == [to_time(1.0 + 0.1 * k).nanosec for k in range(3)]
    # each update carries the map's totals after its frame: equal only if added in order
    assert all(bytes(a.data) == bytes(b.data) for a, b in zip(sent[1], sent[2]))


def test_an_overloaded_back_projection_drops_whole_frames_and_counts_them():
    from rpm_ros.nodes.sar import SarBackprojection

    node = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('queue_depth', value=2), Parameter('sar.compile', value=False)]
    )
    node.stop_workers()  # the test drives node._process itself
    node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
    good = np.zeros((1, 12, 16, 64, 2), np.int16)
    for k in range(5):  # five frames arrive before any is processed
        t = 1.0 + 0.1 * k
        node._on_frame('radar0', image_from_frame(good, t, 'radar0'))
        node._on_poses(
            'radar0',
            poses_to_msg(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(t), 'camera_init'),
        )
    assert len(node.work) == 2 and node.diag.counts['dropped_overload'] == 3
    assert [w[0] for w in node.work] == [
        (1, to_time(1.3).nanosec),
        (1, to_time(1.4).nanosec),
    ]  # the newest stay
    node.destroy_node()


def test_a_frame_whose_odometry_never_comes_is_dropped_after_the_timeout_and_logged():
    node, sent = _pose_node(odometry_timeout=0.05)
    node._on_odom(_odom(0.0, 0.0))
    node._on_odom(_odom(0.1, 0.1))
    node._on_frame('radar0', _frame_info(0.15))  # odometry stops at 0.1 s
    node._expire()
    assert len(node.pending) == 1  # not yet: it may still come
    time.sleep(0.06)
    node._expire()
    assert sent == [] and len(node.pending) == 0 and node.diag.counts['dropped_no_odometry'] == 1
    node.destroy_node()


def test_frames_a_radar_never_announced_are_counted_as_missing():
    node, sent = _pose_node()
    for t in (0.1, 0.2, 0.5, 0.6):  # frame period 0.1 s: 0.3 and 0.4 were lost
        node._on_frame('radar0', _frame_info(t))
    assert node.diag.counts['frames_missing'] == 2
    node.destroy_node()


def test_a_raw_frame_whose_poses_never_come_is_dropped_after_the_timeout():
    from rpm_ros.nodes.sar import SarBackprojection

    node = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('match_timeout', value=0.05), Parameter('sar.compile', value=False)]
    )
    node.stop_workers()  # the test drives node._process itself
    node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
    node._on_frame(
        'radar0', image_from_frame(np.zeros((1, 12, 16, 64, 2), np.int16), 1.0, 'radar0')
    )
    node._on_poses(
        'radar0', poses_to_msg(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(2.0), 'camera_init')
    )
    node._expire()
    assert len(node.frames['radar0']) == 1 and len(node.poses['radar0']) == 1
    time.sleep(0.06)
    node._expire()
    assert (
        not node.frames['radar0']
        and not node.poses['radar0']
        and node.diag.counts['dropped_unmatched'] == 2
    )
    assert node.work == []
    node.destroy_node()


@pytest.mark.parametrize('best_effort', [False, True])
def test_best_effort_odometry_is_named_as_incompatible_or_matched_when_asked(best_effort):
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rpm_ros.nodes import qos

    topic = f'/odom_qos_{int(best_effort)}'
    node, _ = _pose_node(odometry_topic=topic, odometry_best_effort=best_effort)
    logged = []
    node.get_logger().error = logged.append
    source = rclpy.create_node(f'best_effort_odometry_{int(best_effort)}')
    pub = source.create_publisher(Odometry, topic, qos.ODOMETRY_BEST_EFFORT)
    executor = SingleThreadedExecutor()
    for n in (node, source):
        executor.add_node(n)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not logged and node.diag.counts.get('odometry', 0) == 0:
        pub.publish(_odom(time.monotonic(), 0.0))
        executor.spin_once(timeout_sec=0.1)
    if best_effort:
        assert node.diag.counts.get('odometry', 0) >= 1 and not logged
    else:
        assert (
            node.diag.counts.get('odometry_incompatible') == 1
            and node.diag.counts.get('odometry', 0) == 0
        )
        assert (
            f"{topic}: a publisher's QoS is incompatible" in logged[0]
            and 'odometry_best_effort: true' in logged[0]
        )
    executor.shutdown()
    source.destroy_node()
    node.destroy_node()


def test_the_map_is_in_the_odometry_frame_unless_a_frame_is_named():
    from rpm_ros.config import ExportConfig
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.occupancy.export import map_frame

    assert map_frame(ExportConfig()) == 'camera_init'  # before any pose: FAST-LIO's frame
    assert map_frame(ExportConfig(), 'odom') == 'odom'
    assert (
        map_frame(ExportConfig(frame_id='map'), 'odom') == 'map'
    )  # a user who publishes map -> odom
    node = OccupancyMapper(parameter_overrides=EXTRINSIC)
    node.mapper.odometry_frame = 'odom'  # what the chirp poses said
    grid, msg, _ = node.grid_message()
    assert grid.frame_id == msg.header.frame_id == 'odom'
    node.destroy_node()


def test_the_sar_node_warms_its_kernel_up_before_it_subscribes_to_any_frame(monkeypatch):
    from rpm_ros.nodes import sar

    order = []
    real_warm, real_sub = sar.SarMap.warm_up, sar.SarBackprojection.create_subscription
    monkeypatch.setattr(
        sar.SarMap, 'warm_up', lambda self: order.append(f'warm {self.kernel}') or real_warm(self)
    )
    monkeypatch.setattr(
        sar.SarBackprojection,
        'create_subscription',
        lambda self, *a, **k: order.append(f'subscribe {a[1]}') or real_sub(self, *a, **k),
    )
    node = sar.SarBackprojection(
        parameter_overrides=EXTRINSIC + [Parameter('sar.backend', value='exact')]
    )
    assert order[0] == 'warm native' and any(
        o.startswith('subscribe radar0/adc_raw') for o in order[1:]
    )
    node.destroy_node()


def test_ros2_param_set_is_refused_with_its_reason_or_applied_while_the_node_runs(tmp_path):
    from rclpy.parameter import Parameter as P
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.nodes.sar import SarBackprojection

    node = OccupancyMapper(parameter_overrides=EXTRINSIC)
    refused = node.set_parameters([P('occupancy.fov_deg', value=30.0)])[0]
    assert not refused.successful and 'read-only' in refused.reason
    assert node.describe_parameter('occupancy.fov_deg').additional_constraints.startswith(
        'fixed once the node runs'
    )
    assert node.config.occupancy.fov_deg == 15.0
    assert node.set_parameters([P('occupancy.sigma_a', value=70.0)])[0].successful
    assert (
        node.config.occupancy.sigma_a == node.mapper.logodds.config.sigma_a == 70.0
    )  # the updates use it
    assert not node.set_parameters([P('occupancy.sigma_a', value=-1.0)])[
        0
    ].successful  # its range still holds
    assert node.set_parameters([P('publish_period', value=0.25)])[0].successful
    assert node.publish_timer.timer_period_ns == 250_000_000
    assert not node.set_parameters([P('publish_period', value=0.0)])[0].successful
    assert node.set_parameters([P('save_dir', value=str(tmp_path / 'maps'))])[0].successful
    assert (
        node.save() == tmp_path / 'maps' / 'map.yaml' and (tmp_path / 'maps' / 'map.pgm').is_file()
    )
    node.destroy_node()
    sar = SarBackprojection(
        parameter_overrides=EXTRINSIC + [Parameter('sar.backend', value='eager')]
    )
    assert not sar.set_parameters([P('sar.backend', value='exact')])[0].successful
    assert (
        sar.set_parameters([P('image_period', value=0.0)])[0].successful
        and sar.image_timer is None
    )
    assert sar.set_parameters([P('image_period', value=2.0)])[0].successful
    assert sar.image_timer.timer_period_ns == 2_000_000_000
    sar.destroy_node()


def test_the_nodes_save_their_state_on_request_and_a_restarted_graph_starts_from_it(tmp_path):
    from rpm_ros.mapper_state import load_state
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.nodes.sar import SarBackprojection
    from rpm_ros.pipeline import Mapper
    from rpm_ros.sar.sar_map import AmplitudeCopy

    config = String(data=chirp_config_json(PROFILE, (0, 1, 2, 3)))
    sar = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.backend', value='eager'), Parameter('state_dir', value=str(tmp_path))]
    )
    sar._on_config('radar0', config)
    rng = np.random.default_rng(3)
    frame = (rng.normal(size=(1, 12, 16, 64)) + 1j * rng.normal(size=(1, 12, 16, 64))).astype(
        np.complex64
    )
    poses = np.broadcast_to(np.eye(4), (1, 12, 4, 4)).copy()
    pending = sar.mapper.back_project('radar0', frame, poses)
    sar.last_stamps['radar0'] = 12.5
    occ = OccupancyMapper(
        parameter_overrides=EXTRINSIC + [Parameter('state_dir', value=str(tmp_path))]
    )
    cells = sar.mapper.last_cells
    occ.copy.apply(
        cells.ix,
        cells.iy,
        np.abs(sar.mapper.sar.sum.get(cells.ix, cells.iy)),
        sar.mapper.sar.count.get(cells.ix, cells.iy),
    )
    occ.mapper.queue_update(pending, occ.copy)  # waits for its focus: in the state's queue
    assert sar._save_state_srv(None, Trigger.Response()).success
    assert occ._save_state_srv(None, Trigger.Response()).success
    sar2 = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.backend', value='eager'), Parameter('resume_from', value=str(tmp_path))]
    )
    sar2._on_config('radar0', config)
    occ2 = OccupancyMapper(
        parameter_overrides=EXTRINSIC + [Parameter('resume_from', value=str(tmp_path))]
    )
    np.testing.assert_array_equal(
        sar2.mapper.sar.sum.get(cells.ix, cells.iy), sar.mapper.sar.sum.get(cells.ix, cells.iy)
    )
    assert sar2.last_stamps == {'radar0': 12.5}
    assert [len(q) for q in occ2.mapper.queues.values()] == [1]
    np.testing.assert_array_equal(
        occ2.copy.count.get(cells.ix, cells.iy), occ.copy.count.get(cells.ix, cells.iy)
    )
    np.testing.assert_array_equal(
        occ2.mapper.queues['radar0'][0].cells.values, pending.cells.values
    )
    offline = Mapper(occ.config, [])  # rpm-ros map --resume reads the folder of both parts
    copy = AmplitudeCopy(occ.config.sar.tile_cells)
    load_state(offline, tmp_path, copy)
    np.testing.assert_array_equal(
        offline.sar.sum.get(cells.ix, cells.iy), sar.mapper.sar.sum.get(cells.ix, cells.iy)
    )
    assert len(offline.queues['radar0']) == 1
    for n in (sar, occ, sar2, occ2):
        n.destroy_node()
