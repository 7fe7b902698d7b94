"""
/map is fresh: an update that changes the map publishes it at once, at most once a publish_period.

What waited goes out from the worker thread when the period ends, with no timer in the executor.

The latency the occupancy node reports (``map_latency_p95_s``) is the time from each frame's
stamp to the first published map that holds its update.
"""

from ros_helpers import map_frames, noise_frames, published, ros, sar_and_occupancy  # noqa: F401


def test_an_update_that_changes_the_map_publishes_it_without_waiting_for_the_timer():
    sar, occ = sar_and_occupancy({'publish_period': 0.001})
    maps = published(occ.map_pub)
    delay = occ.config.occupancy.delay_frames
    map_frames(sar, occ, noise_frames(delay))  # out of focus yet: nothing in the map
    assert maps == []
    for k in range(delay, delay + 3):  # each frame brings frame k - delay into the map
        map_frames(sar, occ, noise_frames(1, first=k))
        assert len(maps) == occ.occupancy.updates == k - delay + 1
        assert not occ.occupancy.updated_stamps  # the map took the frame's stamp
    sar.destroy_node()
    occ.destroy_node()


def test_updates_within_publish_period_of_the_last_map_go_out_when_the_period_ends():
    sar, occ = sar_and_occupancy({'publish_period': 3600.0})
    maps = published(occ.map_pub)
    delay = occ.config.occupancy.delay_frames
    map_frames(sar, occ, noise_frames(delay + 3))
    assert len(maps) == 1  # the first frame in focus went out; the next two wait
    assert len(occ.occupancy.updated_stamps) == 2
    assert 3590.0 < occ.publish_wait() <= 3600.0  # the worker sleeps until the period ends
    assert not occ._process() and len(maps) == 1  # woken early: still not due
    occ.published_at -= 3600.0  # the period is over
    assert occ.publish_wait() == 0.0
    assert not occ._process()  # the worker's step with no update waiting publishes
    assert len(maps) == 2
    assert not occ.occupancy.updated_stamps
    assert occ.publish_wait() is None  # nothing waits: the worker sleeps until notified
    occ._process()
    assert len(maps) == 2
    sar.destroy_node()
    occ.destroy_node()


def test_the_worker_runs_its_step_when_wake_in_says_without_a_notify():
    import threading
    import time

    from rpm_ros.nodes.worker import Worker

    ran = threading.Event()
    due = time.monotonic() + 0.2
    worker = Worker(
        'test_worker', lambda: ran.set() and False, print, period=30.0,
        wake_in=lambda: None if ran.is_set() else due - time.monotonic(),
    )
    try:
        assert not ran.wait(0.1)  # not before it is due
        assert ran.wait(5.0)  # then without a notify (the period alone: 30 s)
        assert time.monotonic() >= due
    finally:
        worker.stop()
