"""
Files and messages: what rpm_ros reads and writes.

rosbag2 runs, nav2_map_server and npz maps, run parameter files, run folders and dataset
sequences, trajectories, figures, JSON reports, the launch plan and the raw-frame message layout.
"""  # noqa: A005 (rpm_ros.io, a subpackage: absolute imports never shadow the standard io)
