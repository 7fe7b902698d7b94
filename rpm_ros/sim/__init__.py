"""
The simulator: a scene file becomes a recorded run (raw ADC, odometry, LiDAR ground truth).

- :mod:`.scene_model`: what a scene describes, its effects and their presets.
- :mod:`.scene`: the scene file format (docs/simulator.md), validated key by key.
- :mod:`.materials`: permittivity, Fresnel reflection, roughness and transmission per material.
- :mod:`.trajectory`: smoothed waypoint path at constant speed.
- :mod:`.surfaces`: walls, boxes and circles as segments and scatterers; occlusion, transmission.
- :mod:`.ceiling`: what hangs above the scan plane: tiles, T-bar grid, lights, ducts.
- :mod:`.echo`: where a point lies in a radar's view and the amplitude it returns.
- :mod:`.returns`: what a radar sees from one pose: direct returns and multipath ghosts.
- :mod:`.effects`: floor clutter, noise, channel mismatch, calibration residue, timing.
- :mod:`.fmcw`: synthesis of every chirp of every (loop, TX, RX) (docs/method.md).
- :mod:`.ground_truth`: 2-D LiDAR swept along the path into OctoMap.
- :mod:`.run`: ``simulate()``, writing the run folder.
"""
