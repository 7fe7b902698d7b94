"""
/map is fresh: an update that changes the map publishes it at once, at most once a publish_period.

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


def test_updates_within_publish_period_of_the_last_map_wait_for_the_timer():
    sar, occ = sar_and_occupancy({'publish_period': 3600.0})
    maps = published(occ.map_pub)
    delay = occ.config.occupancy.delay_frames
    map_frames(sar, occ, noise_frames(delay + 3))
    assert len(maps) == 1  # the first frame in focus went out; the next two wait
    assert len(occ.occupancy.updated_stamps) == 2
    occ._publish()  # the timer's tick
    assert len(maps) == 2
    assert not occ.occupancy.updated_stamps
    occ._publish()  # nothing changed since: nothing sent
    assert len(maps) == 2
    sar.destroy_node()
    occ.destroy_node()
