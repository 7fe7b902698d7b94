"""
Nodes of one process hand each other their messages: the same map as through DDS, no DDS hop.

``graph.link_in_process`` pairs each node's outlets with the subscriptions of the others by
resolved topic name; the subscriptions it takes over are destroyed, and the handlers run with
the arrays themselves (chirp poses as transforms, SAR updates as records).
"""

import numpy as np
from ros_helpers import (  # noqa: F401 (ros: rclpy context)
    image_from_frame,
    map_frames,
    noise_frames,
    ros,
    sar_and_occupancy,
)
from rpm_ros.nodes.graph import link_in_process
from rpm_ros.nodes.messages import handed_poses, to_time
from rpm_ros.topics import POSES_TOPIC, UPDATE_TOPIC


def _pose_node():
    from ros_helpers import EXTRINSIC
    from rpm_ros.nodes.pose import PoseInterpolator

    return PoseInterpolator(parameter_overrides=EXTRINSIC)


def test_link_in_process_hands_poses_and_updates_and_drops_those_subscriptions():
    pose = _pose_node()
    sar, occ = sar_and_occupancy({})
    try:
        assert set(sar.inlets.of_topic(POSES_TOPIC)) == {'radar0'}
        assert link_in_process([pose, sar, occ]) == 3  # poses to both, updates to occupancy
        assert sar.inlets.of_topic(POSES_TOPIC) == {}
        assert occ.inlets.of_topic(POSES_TOPIC) == occ.inlets.of_topic(UPDATE_TOPIC) == {}
        subscribed = {t for t, _ in sar.get_topic_names_and_types()}
        assert '/radar0/adc_raw' in subscribed  # nothing in process publishes the raw frames
        assert len(pose.pubs['radar0'].sinks) == 2 and len(sar.pubs['radar0'].sinks) == 1
        assert link_in_process([pose, sar, occ]) == 0  # taken once: nothing left to pair
    finally:
        for n in (pose, sar, occ):
            n.destroy_node()


def test_poses_and_updates_handed_in_process_map_as_their_messages_do():
    sar_a, occ_a = sar_and_occupancy({'publish_period': 0.001})
    map_frames(sar_a, occ_a, noise_frames(5))  # through messages, as DDS delivers them
    pose = _pose_node()
    sar_b, occ_b = sar_and_occupancy({'publish_period': 0.001})
    try:
        assert link_in_process([pose, sar_b, occ_b]) == 3
        for t, raw, poses in noise_frames(5):
            handed = handed_poses(poses, to_time(t), 'camera_init')
            for feed in pose.pubs['radar0'].sinks:  # as the pose node's outlet hands them
                feed(handed)
            sar_b._on_frame('radar0', image_from_frame(raw, t, 'radar0'))
            sar_b._process()  # hands the update to occ_b
            while occ_b._process():
                pass
        assert occ_b.occupancy.updates == occ_a.occupancy.updates == 3  # two frames in focus delay
        a, b = occ_a.occupancy.grid(), occ_b.occupancy.grid()
        assert a.shape == b.shape and a.origin == b.origin
        np.testing.assert_array_equal(np.isnan(a.probability), np.isnan(b.probability))
        known = ~np.isnan(a.probability)
        assert known.sum() >= 10  # a map at all
        # the same to the poses' quaternion round trip through a message
        np.testing.assert_allclose(b.probability[known], a.probability[known], atol=1e-9)
    finally:
        for n in (pose, sar_a, occ_a, sar_b, occ_b):
            n.destroy_node()


def test_a_node_that_is_not_active_is_not_fed_in_process():
    pose = _pose_node()
    sar, occ = sar_and_occupancy({})
    try:
        link_in_process([pose, sar, occ])
        occ.trigger_deactivate()
        for feed in pose.pubs['radar0'].sinks:
            feed(handed_poses(np.broadcast_to(np.eye(4), (12, 4, 4)), to_time(1.0), 'odom'))
        assert len(sar.pairs.poses['radar0']) == 1  # the active SAR node took them
        assert all(not table for table in occ.mid_poses.values())  # as DDS: no subscription
    finally:
        for n in (pose, sar, occ):
            n.destroy_node()
