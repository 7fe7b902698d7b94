"""
rpm_ros: online occupancy mapping with millimetre-wave SAR.

A ROS-free core (everything outside :mod:`rpm_ros.nodes`) and thin rclpy nodes, in layers that
import only those below them (docs/method.md has the step-by-step table):

- ``native/``: the C kernels, their build and thread split; ``config``, ``node_config``,
  ``topics``: every parameter and topic name, once.
- ``radar/``: chirp profile, antenna layout, MMWCAS capture files, calibration, the range FFT.
- ``poses/``: SE(3) helpers and the radar's pose at every chirp; ``grid/``: the tiled grid.
- ``sar/``: incremental SAR back-projection (``integration``: frames into ``M`` and ``Mn``;
  field-of-view cells, kernels, the SAR map and its normalised amplitude).
- ``occupancy/``: Rayleigh model, ray casting with transmittance, log-odds map, the focus-delayed
  update (``focus``), export; ``baselines/``: range-azimuth and CFAR imaging.
- ``methods/``: the mapping methods (``sar``, ``ra``, ``ra-paper``, ``cfar``) behind one
  interface, found by name; ``mapper_state``: a mapper's state saved and resumed.
- ``evaluation/``: fidelity and planning metrics; ``io/``: files, bags, figures.
- ``offline``: a recorded run into a map folder; ``fanout``: tasks over cores or Dask;
  ``sim/``: the simulator (docs/simulator.md).
- ``nodes/``: the ROS 2 nodes; ``cli/``: the ``rpm-ros`` command.
"""

__version__ = '0.1.0'
