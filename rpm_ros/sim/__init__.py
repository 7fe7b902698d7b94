"""
The simulator: a scene file becomes a recorded run (raw ADC, odometry, LiDAR ground truth).

- :mod:`.scene`: the scene file format (docs/simulator.md), validated key by key.
- :mod:`.materials`: reflectivity and specularity per material.
- :mod:`.trajectory`: smoothed waypoint path at constant speed.
- :mod:`.surfaces`: walls, boxes and circles as segments and scatterers; occlusion.
- :mod:`.effects`: multipath ghosts, floor clutter, noise, channel mismatch, timing.
- :mod:`.fmcw`: synthesis of every chirp of every (loop, TX, RX) (docs/method.md).
- :mod:`.ground_truth`: 2-D LiDAR swept along the path into OctoMap.
- :mod:`.run`: ``simulate()``, writing the run folder.
"""
