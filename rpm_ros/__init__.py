"""
rpm_ros: online occupancy mapping with millimetre-wave SAR.

The package is a ROS-free core (everything outside :mod:`rpm_ros.nodes`) and
thin rclpy nodes. Where each step of the method lives:

- ``radar/``: chirp profile, antenna layout, MMWCAS capture files,
  calibration, range FFT (docs/method.md).
"""

__version__ = '0.1.0'
