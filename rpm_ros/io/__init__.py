"""
Files and messages.

rosbags, nav2_map_server maps, npz, run folders, raw-frame message layout.
"""  # noqa: A005 (rpm_ros.io, a subpackage: absolute imports never shadow the standard io)
