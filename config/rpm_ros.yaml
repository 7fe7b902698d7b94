# rpm_ros parameters for all four nodes (generated from rpm_ros/config.py and
# rpm_ros/node_config.py: python -m rpm_ros.node_params config/rpm_ros.yaml).
# Units: m, s, deg, ADC counts.
# Extrinsics follow FAST-LIO: the radar's pose in the body (IMU) frame, extrinsic_R row-major.
# The example mounts are the paper's: two boards facing left (+y) and right (-y).
/**:
  ros__parameters:
    radars:
    - radar0
    - radar1
    odometry_topic: /Odometry
    autostart: true
    radar0:
      extrinsic_T:
      - 0.0
      - 0.12
      - 0.0
      extrinsic_R:
      - 0.0
      - -1.0
      - 0.0
      - 1.0
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      - 1.0
      frame_id: radar0
      capture: ''
      calibration: ''
    radar1:
      extrinsic_T:
      - 0.0
      - -0.12
      - 0.0
      extrinsic_R:
      - 0.0
      - 1.0
      - 0.0
      - -1.0
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      - 1.0
      frame_id: radar1
      capture: ''
      calibration: ''
    capture_dir: ''
    rate: 1.0
    start_offset: 0.0
    loop: false
    follow: false
    poll_period: 0.02
    calibration: ''
    time_offset: 0.0
    allow_missing_chips: false
    start_time: -1.0
    buffer_seconds: 30.0
    odometry_timeout: 10.0
    odometry_best_effort: false
    state_dir: ''
    resume_from: ''
    queue_seconds: 4.0
    projectors: 2
    image_period: 1.0
    match_timeout: 30.0
    publish_period: 0.05
    save_dir: ~/.ros/rpm_ros/maps
    save_on_shutdown: true
    autosave_period: 60.0
    keep_maps: 3
    update_queue_seconds: 5.0
    sar:
      resolution: 0.1
      range_min: 0.2
      range_max: 10.0
      fov_deg: 90.0
      upsample: 2
      antenna_pattern: true
      aperture_window: none
      devices: 4
      tx_slots: ''
      rx: ''
      backend: auto
      group_loops: 16
      doppler_oversample: 4
      device: cpu
      compile: true
      tile_cells: 64
    occupancy:
      amplitude_normalisation: noise
      sigma_a: 18.0
      sigma_a_rule: own
      min_count_frames: 1.0
      fov_deg: 15.0
      ray_step_deg: 0.5
      range_min: 0.2
      range_max: 9.9
      p_hit: 0.7
      p_miss: 0.2
      l_max: 3.5
      l_min: -2.0
      transmittance_cut: 0.2
      free_needs_return: true
      seen_sigma_a: 60.0
      ray_peaks_only: true
      wide_occlusion: true
      occlusion_cells: 1
      near_free: 0.2
      update_weight: 3.0
      delay_frames: 2
    pose:
      max_gap: 0.25
      time_offset: 0.0
      interpolation: cubic
    export:
      frame_id: ''
      occupied: 0.65
      free: 0.25
      trinary: true
      grow_step: 8.0
