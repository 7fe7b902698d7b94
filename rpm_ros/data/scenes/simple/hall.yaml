name: hall
seed: 3
walls:
  - points: [[-1, -4], [16, -4], [16, 5], [-1, 5], [-1, -4]]
    material: concrete
  - points: [[5, 5], [5, 3.2]]
    material: glass
boxes:
  - {center: [4.0, -2.5], size: [1.6, 0.8], yaw: 0, material: wood}
  - {center: [8.5, 2.8], size: [1.6, 0.8], yaw: 15, material: wood}
  - {center: [12.0, -2.0], size: [0.5, 0.5], yaw: 0, material: metal}
circles:
  - {center: [3.5, -1.6], radius: 0.25, material: wood}
  - {center: [7.0, -1.3], radius: 0.3, material: concrete}
  - {center: [11.0, 0.95], radius: 0.25, material: wood}
ceiling:                  # an exposed concrete slab with ducts and strip lights hung below
  height: 4.5
  material: concrete
  grid: 0
  lights:
    - {center: [3.0, -2.0], size: [1.5, 0.2]}
    - {center: [9.0, -2.0], size: [1.5, 0.2]}
    - {center: [3.0, 3.0], size: [1.5, 0.2]}
    - {center: [9.0, 3.0], size: [1.5, 0.2]}
  ducts:
    - {points: [[-1, -2.6], [16, -2.6]], radius: 0.3, height: 3.9}
    - {points: [[-1, 3.6], [16, 3.6]], radius: 0.25, height: 4.0}
trajectory:
  waypoints: [[0, 0], [14, 0], [14, 1.9], [2, 1.9]]
  speed: 0.8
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
