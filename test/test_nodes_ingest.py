"""
The ingest node follows a capture while it is written, calibrates it and loops a replay.

And names what its capture lacks.
"""

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_helpers import PROFILE, published, ros  # noqa: F401 (ros: the module's rclpy context)


def _following(folder, seed: int):
    """
    Return a capture of one frame being written into ``folder``, an ingest node following it.

    And what it sends.
    """
    from rpm_ros.nodes.ingest import MmwcasIngest
    from rpm_ros.radar.capture_writer import CaptureWriter

    rng = np.random.default_rng(seed)
    writer = CaptureWriter(folder, PROFILE, n_chips=1, start_time=50.0)
    writer.write(rng.integers(-9, 9, (1, 12, 4, 64, 2)).astype(np.int16))
    node = MmwcasIngest(
        parameter_overrides=[
            Parameter('capture_dir', value=str(folder)),
            Parameter('follow', value=True),
            Parameter('radar', value='radar0'),
        ]
    )
    return rng, writer, node, published(node.pub)


def test_ingest_follows_a_capture_that_is_still_being_written(tmp_path):
    rng, writer, node, sent = _following(tmp_path, 1)
    node._tick()
    assert len(sent) == 1
    for _ in range(2):
        writer.write(rng.integers(-9, 9, (1, 12, 4, 64, 2)).astype(np.int16))
    node._tick()
    assert [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in sent] == pytest.approx(
        [50.0, 50.1, 50.2]
    )
    assert (
        node.diag.watched['raw_readers']() == 0
    )  # nobody subscribed: each frame was sent to no one ...
    assert node.diag.counts['published_unread'] == 3  # ... and counted (and logged) as such
    writer.close()
    node.destroy_node()


def test_ingest_applies_the_calibration_the_parameter_file_names_for_its_radar(tmp_path):
    from rpm_ros.nodes.ingest import MmwcasIngest
    from rpm_ros.radar.calibration import calibration_for_errors, write_calibration
    from rpm_ros.radar.capture import Capture
    from rpm_ros.radar.capture_writer import CaptureWriter, to_iq_int16

    rng = np.random.default_rng(3)
    writer = CaptureWriter(tmp_path / 'cap', PROFILE, n_chips=1, start_time=50.0)
    writer.write(rng.integers(-900, 900, (1, 12, 4, 64, 2)).astype(np.int16))
    writer.close()
    calib = calibration_for_errors(
        PROFILE, rng.uniform(0.5, 2.0, (12, 16)), rng.uniform(-3, 3, (12, 16)), np.zeros((12, 16))
    )
    write_calibration(tmp_path / 'calib.mat', calib)
    node = MmwcasIngest(
        parameter_overrides=[
            Parameter('radar', value='radar0'),
            Parameter('radar0.capture', value=str(tmp_path / 'cap')),
            Parameter('radar0.calibration', value=str(tmp_path / 'calib.mat')),
        ]
    )
    sent = published(node.pub)
    node._publish(0, 50.0)
    raw = Capture(tmp_path / 'cap')
    expected = to_iq_int16(calib.apply(raw.frame(0), raw.profile, rx=np.arange(4)))
    got = np.frombuffer(bytes(sent[0].data), np.int16).reshape(expected.shape)
    assert np.array_equal(got, expected) and not np.array_equal(got, raw.frame_iq(0))
    node.destroy_node()


def test_a_looped_replay_in_sim_time_starts_again_when_the_clock_jumps_back_not_while_it_runs_on(
    tmp_path,
):
    from types import SimpleNamespace

    from rpm_ros.nodes.ingest import MmwcasIngest
    from rpm_ros.radar.capture_writer import CaptureWriter

    writer = CaptureWriter(tmp_path, PROFILE, n_chips=1, start_time=50.0)
    for _ in range(2):
        writer.write(np.zeros((1, 12, 4, 64, 2), np.int16))
    writer.close()
    node = MmwcasIngest(
        parameter_overrides=[
            Parameter('capture_dir', value=str(tmp_path)),
            Parameter('loop', value=True),
            Parameter('radar', value='radar0'),
            Parameter('use_sim_time', value=True),
        ]
    )
    sent, clock = published(node.pub), SimpleNamespace(t=0.0)
    node.get_clock = lambda: SimpleNamespace(
        now=lambda: SimpleNamespace(nanoseconds=int(clock.t * 1e9))
    )
    counts = []
    for clock.t in (
        50.05,
        50.2,
        50.3,
        50.4,
        50.0,
        50.0,
        50.15,
    ):  # the bag runs on past the end, then loops
        node._tick()
        counts.append(len(sent))
    assert counts == [1, 2, 2, 2, 2, 3, 4]
    node.destroy_node()


def test_a_replay_on_a_played_clock_is_woken_by_the_clock_update_that_makes_a_frame_due(
    tmp_path,
):
    import rclpy
    from rclpy.time import Time
    from rpm_ros.nodes import ingest
    from rpm_ros.radar.capture_writer import CaptureWriter

    writer = CaptureWriter(tmp_path, PROFILE, n_chips=1, start_time=50.0)
    for _ in range(3):  # frames at 50.0, 50.1, 50.2 s
        writer.write(np.zeros((1, 12, 4, 64, 2), np.int16))
    writer.close()
    node = ingest.MmwcasIngest(
        parameter_overrides=[
            Parameter('capture_dir', value=str(tmp_path)),
            Parameter('radar', value='radar0'),
            Parameter('use_sim_time', value=True),
        ]
    )
    sent, clock = published(node.pub), node.get_clock()
    node.timer.cancel()  # no polling: only the clock's updates can wake the replay
    counts = []
    for t in (50.0, 50.05, 50.1, 50.15, 50.2):  # as a played /clock sets it
        clock.set_ros_time_override(Time(nanoseconds=int(round(t * 1e9))))
        rclpy.spin_once(node, timeout_sec=0.5 if t in (50.0, 50.1, 50.2) else 0.0)
        counts.append(len(sent))
    assert counts == [1, 1, 2, 2, 3]  # each frame at the update that makes it due, not before
    assert node.timer.timer_period_ns == ingest.CLOCK_DRIVEN_SLEEP * 1e9  # a safety net only
    node.destroy_node()


def test_following_reopens_the_capture_only_when_its_files_grow(tmp_path):
    rng, writer, node, sent = _following(tmp_path, 2)
    for _ in range(5):
        node._tick()
    assert (
        len(sent) == 1 and node.diag.counts.get('reopened', 0) == 0
    )  # five polls, nothing new: no re-open
    writer.write(rng.integers(-9, 9, (1, 12, 4, 64, 2)).astype(np.int16))
    node._tick()
    node._tick()
    assert len(sent) == 2 and node.diag.counts['reopened'] == 1
    writer.close()
    node.destroy_node()


def test_a_capture_without_a_start_time_is_named_in_the_log_at_start(tmp_path):
    from rpm_ros.nodes.ingest import MmwcasIngest
    from rpm_ros.radar.capture_writer import CaptureWriter

    writer = CaptureWriter(tmp_path, PROFILE, n_chips=1, start_time=50.0)
    writer.write(np.zeros((1, 12, 4, 64, 2), np.int16))
    writer.close()
    (tmp_path / 'start_time.txt').unlink()
    node = MmwcasIngest(
        parameter_overrides=[
            Parameter('capture_dir', value=str(tmp_path)),
            Parameter('radar', value='radar0'),
        ]
    )
    logged = []
    node.get_logger().warning = logged.append  # what _open reports goes through the node's logger
    node._open(report=True)
    assert any(
        'no start_time.txt and no start time given; stamps start at 0 s' in m for m in logged
    ), logged
    node.destroy_node()


def test_a_raw_frame_reader_held_up_for_a_second_of_frames_loses_none():
    """Reliable is not enough: a KEEP_LAST history drops what its reader has not taken yet."""
    import time

    import rclpy
    from rpm_ros.nodes import qos
    from rpm_ros.nodes.messages import image_from_frame
    from sensor_msgs.msg import Image

    writer, reader = rclpy.create_node('raw_writer'), rclpy.create_node('raw_reader')
    got = []
    reader.create_subscription(
        Image, '/held_up/adc_raw', lambda m: got.append(m.header.stamp.nanosec), qos.RAW_FRAMES
    )
    pub = writer.create_publisher(Image, '/held_up/adc_raw', qos.RAW_FRAMES)
    deadline = time.monotonic() + 10
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert pub.get_subscription_count() == 1
    frame = np.zeros((1, 12, 4, 64, 2), np.int16)
    sent = [image_from_frame(frame, 1.0 + 0.1 * k, 'radar0') for k in range(10)]
    for msg in sent:  # a second of frames at 10 Hz while the reader takes none
        pub.publish(msg)
    time.sleep(0.5)
    deadline = time.monotonic() + 10
    while len(got) < len(sent) and time.monotonic() < deadline:
        rclpy.spin_once(reader, timeout_sec=0.05)
    assert got == [m.header.stamp.nanosec for m in sent]
    writer.destroy_node()
    reader.destroy_node()


def test_following_a_capture_whose_data_lags_its_idx_file_waits_for_the_frames(tmp_path):
    from rpm_ros.nodes.ingest import MmwcasIngest
    from rpm_ros.radar.capture_writer import CaptureWriter

    rng = np.random.default_rng(5)
    with CaptureWriter(tmp_path, PROFILE, n_chips=1, start_time=50.0) as writer:
        for _ in range(3):
            writer.write(rng.integers(-9, 9, (1, 12, 4, 64, 2)).astype(np.int16))
    data = tmp_path / 'master_0000_data.bin'
    whole = data.read_bytes()
    data.write_bytes(whole[: len(whole) // 2])  # a copy in progress: 1.5 of the 3 frames idx lists
    node = MmwcasIngest(
        parameter_overrides=[
            Parameter('capture_dir', value=str(tmp_path)),
            Parameter('follow', value=True),
            Parameter('radar', value='radar0'),
        ]
    )
    sent = published(node.pub)
    node._tick()
    assert len(sent) == 1 and not any(k.startswith('dropped') for k in node.diag.counts)
    data.write_bytes(whole)  # the copy completes
    node._tick()
    assert [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in sent] == pytest.approx(
        [50.0, 50.1, 50.2]
    )
    node.destroy_node()
