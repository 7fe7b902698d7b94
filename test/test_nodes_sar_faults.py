"""
The SAR node through bad frames, missing poses, overload and a failing picture.

It keeps running, logs what it dropped and why, and its frames enter the map in order.
"""

import time

import numpy as np
from rclpy.parameter import Parameter
from ros_helpers import EXTRINSIC, PROFILE, published, ros  # noqa: F401 (ros: rclpy context)
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.nodes.messages import image_from_frame, InProcessFrame, poses_to_msg, to_time
from std_msgs.msg import Header, String


def _sar_node(params: dict):
    """Return a SAR node of one radar, its chirps announced, whose frames the test processes."""
    from rpm_ros.nodes.sar import SarBackprojection

    node = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter(k, value=v) for k, v in {'sar.compile': False, **params}.items()]
    )
    node.stop_workers()  # the test drives node._process itself
    node._on_config('radar0', String(data=chirp_config_json(PROFILE, (0, 1, 2, 3))))
    return node


def test_mislabelled_or_truncated_frames_are_dropped_and_good_ones_still_mapped():
    node = _sar_node({'sar.range_max': 2.0})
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
    node = _sar_node({'sar.range_max': 2.0})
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
    window = node.integration.amplitude_window
    node.integration.amplitude_window = lambda *a: (_ for _ in ()).throw(
        MemoryError('no room for the picture')
    )
    node._publish_image()  # the timer's callback: must not raise
    assert pictures == [] and node.diag.counts['image_failed'] == 1
    feed(frames[1], 1.1)
    assert len(sent) == 2 and node.diag.counts['processed'] == 2
    node.integration.amplitude_window = window
    node._publish_image()
    assert len(pictures) == 1 and pictures[0].width > 0 and max(pictures[0].data) == 255
    node.destroy_node()


def test_frames_projected_side_by_side_enter_the_map_in_their_order_whichever_ends_first():
    import threading

    frames = np.random.default_rng(2).integers(-100, 100, (3, 1, 12, 16, 64, 2)).astype(np.int16)
    sent = {}
    for projectors in (1, 2):
        node = _sar_node({'sar.range_max': 2.0, 'projectors': projectors})
        sent[projectors] = published(node.pubs['radar0'])
        project = node.integration.project

        def slow_first(radar, frame, poses, threads=None, project=project):
            if np.array_equal(frame, frames[0]):
                time.sleep(0.3)  # the first frame's projection ends after the second's
            return project(radar, frame, poses, threads)

        node.integration.project = slow_first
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
    node = _sar_node({'queue_seconds': 0.2})  # two frames of one radar at 10 Hz
    good = np.zeros((1, 12, 16, 64, 2), np.int16)
    for k in range(5):  # five frames arrive before any is processed
        t = 1.0 + 0.1 * k
        node._on_frame('radar0', image_from_frame(good, t, 'radar0'))
        node._on_poses(
            'radar0',
            poses_to_msg(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(t), 'camera_init'),
        )
    assert len(node.pairs) == 2 and node.diag.counts['dropped_overload'] == 3
    assert [w[0] for w in node.pairs.work] == [
        (1, to_time(1.3).nanosec),
        (1, to_time(1.4).nanosec),
    ]  # the newest stay
    node.destroy_node()


def test_chirp_poses_that_arrive_before_their_frame_pair_with_it_by_stamp():
    node = _sar_node({})
    eye = np.broadcast_to(np.eye(4), (12, 4, 4))
    for t in (1.0, 1.1):
        node._on_poses('radar0', poses_to_msg(eye, to_time(t), 'camera_init'))
    assert not node.pairs and len(node.pairs.poses['radar0']) == 2
    frame = np.zeros((1, 12, 16, 64, 2), np.int16)
    node._on_frame('radar0', image_from_frame(frame, 1.1, 'radar0'))
    assert [w[0] for w in node.pairs.work] == [(1, to_time(1.1).nanosec)]
    assert list(node.pairs.poses['radar0']) == [(1, to_time(1.0).nanosec)]
    assert node.diag.values['queued_frames'] == 1
    node.destroy_node()


def test_a_raw_frame_whose_poses_never_come_is_dropped_after_the_timeout():
    node = _sar_node({'match_timeout': 0.05})
    node._on_frame(
        'radar0', image_from_frame(np.zeros((1, 12, 16, 64, 2), np.int16), 1.0, 'radar0')
    )
    node._on_poses(
        'radar0', poses_to_msg(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(2.0), 'camera_init')
    )
    node._expire()
    assert len(node.pairs.frames['radar0']) == 1 and len(node.pairs.poses['radar0']) == 1
    time.sleep(0.06)
    node._expire()
    assert (
        not node.pairs.frames['radar0']
        and not node.pairs.poses['radar0']
        and node.diag.counts['dropped_unmatched'] == 2
    )
    assert not node.pairs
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


def test_radar_names_that_match_no_publisher_are_named_beside_the_topic_that_has_one():
    import rclpy
    from rpm_ros.nodes.sar import SarBackprojection
    from sensor_msgs.msg import Image

    node = SarBackprojection(
        parameter_overrides=[
            Parameter('radars', value=['front']),
            Parameter('front.extrinsic_T', value=[0.0, 0.0, 0.0]),
            Parameter('front.extrinsic_R', value=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
            Parameter('sar.backend', value='eager'),
        ]
    )
    bag = rclpy.create_node('bag_player')
    bag.create_publisher(Image, '/radar0/adc_raw', 10)  # what the bag holds
    said = []
    logger = node.get_logger()
    node.get_logger = lambda: type(
        'L', (), {'warning': lambda self, m, **k: said.append(m), 'info': logger.info}
    )()
    deadline = time.monotonic() + 10
    while not said and time.monotonic() < deadline:
        time.sleep(0.1)
        node._check_topics()
    assert said and said[0].startswith('/front/adc_raw has no publisher while /radar0/adc_raw '
                                       'has one'), said
    bag.destroy_node()
    node.destroy_node()


def test_frames_stamped_in_another_clock_give_no_latency_but_say_why():
    node = _sar_node({})
    node._latency(time.time() - 0.3)  # stamped 0.3 s ago on this wall clock
    assert 0.2 < node.diag.values['latency_s'] < 5.0
    node._latency(1_600_000_000.0)  # a bag of 2020 replayed without its clock
    assert 'latency_s' not in node.diag.values and node.diag.values['clock_mismatch_s'] > 1e8
    node.destroy_node()


def test_the_diagnostics_level_warns_while_drops_happen_and_is_ok_after_a_quiet_period(
    monkeypatch,
):
    from diagnostic_msgs.msg import DiagnosticStatus
    from rpm_ros.nodes import diagnostics

    node = _sar_node({})
    clock = [1000.0]
    monkeypatch.setattr(diagnostics.time, 'monotonic', lambda: clock[0])
    assert node.diag.level() == (DiagnosticStatus.OK, 'ok')
    node.diag.drop('overload', 'a frame')
    assert node.diag.level()[0] == DiagnosticStatus.WARN
    clock[0] += diagnostics.QUIET_PERIOD + 1
    level, message = node.diag.level()
    assert level == DiagnosticStatus.OK and '1 dropped since start' in message
    node.diag.drop('overload', 'another')
    assert node.diag.level()[0] == DiagnosticStatus.WARN
    node.destroy_node()
