"""
The ROS 2 nodes: the only part of rpm_ros that imports rclpy and message packages.

- :mod:`.ingest`: ``mmwcas_ingest``, MMWCAS capture folders -> raw frames.
- :mod:`.pose`: ``pose_interpolator``, odometry -> radar pose at every chirp.
- :mod:`.sar`: ``sar_backprojection``, frames + poses -> SAR map updates.
- :mod:`.occupancy`: ``occupancy_mapper``, focus delay + occupancy -> ``map``; its saving,
  autosave and resume in :mod:`.map_saving`.
- :mod:`.graph`: all four in one process (``rpm-ros run``); :mod:`.player`: ``rpm-ros play``.
"""
