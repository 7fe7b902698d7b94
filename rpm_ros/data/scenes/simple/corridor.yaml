name: corridor
seed: 1
walls:
  - points: [[-1, -1.2], [6, -1.2], [6, -1.6], [7.2, -1.6], [7.2, -1.2], [20, -1.2]]
    material: drywall
  - points: [[-1, 1.2], [11, 1.2], [11, 1.5], [12.2, 1.5], [12.2, 1.2], [20, 1.2]]
    material: drywall
  - points: [[-1, -1.2], [-1, 1.2]]
    material: concrete
boxes:
  - center: [3.0, 1.0]
    size: [0.8, 0.35]
    yaw: 0
    material: metal
  - center: [15.0, -0.95]
    size: [1.2, 0.45]
    yaw: 0
    material: wood
circles:
  - center: [9.0, -0.95]
    radius: 0.12
    material: metal
ceiling:                  # suspended: 600 mm tiles on a metal T-bar grid
  height: 2.6
  grid: 0.6
  lights:                 # recessed fittings along the corridor
    - {center: [1.5, 0.0], size: [1.2, 0.6]}
    - {center: [5.1, 0.0], size: [1.2, 0.6]}
    - {center: [8.7, 0.0], size: [1.2, 0.6]}
    - {center: [12.3, 0.0], size: [1.2, 0.6]}
    - {center: [15.9, 0.0], size: [1.2, 0.6]}
  ducts:                  # a supply duct above the tiles
    - {points: [[-1, 0.6], [20, 0.6]], radius: 0.15, height: 2.9}
trajectory:
  waypoints: [[0, 0], [18, 0]]
  speed: 1.0
  start_time: 1700000000.0
radars:
  - name: radar0
    extrinsic: {xyz: [0.0, 0.12, 0.0], rpy: [0, 0, 90]}
  - name: radar1
    extrinsic: {xyz: [0.0, -0.12, 0.0], rpy: [0, 0, -90]}
radar_config: default
odometry:
  rate: 10.0
  drift: {xy_per_m: 0.0, yaw_deg_per_m: 0.0}
lidar:
  range: 10.0
