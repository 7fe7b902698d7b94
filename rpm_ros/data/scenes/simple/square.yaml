name: square
seed: 2
walls:
  # outer walls of a loop corridor around a central block
  - points: [[-2, -2], [14, -2], [14, 12], [-2, 12], [-2, -2]]
    material: concrete
  - points: [[1, 1], [11, 1], [11, 9], [1, 9], [1, 1]]
    material: drywall
boxes:
  - center: [13.5, 5.0]
    size: [0.9, 0.5]
    yaw: 90
    material: wood
circles:
  - center: [5.0, -1.5]
    radius: 0.2
    material: concrete
  - center: [0.0, 11.5]
    radius: 0.2
    material: concrete
ceiling:                  # suspended: 600 mm tiles on a metal T-bar grid
  height: 2.7
  grid: 0.6
  lights:                 # recessed fittings along the loop
    - {center: [3.0, -0.6], size: [1.2, 0.6]}
    - {center: [9.0, -0.6], size: [1.2, 0.6]}
    - {center: [12.6, 3.0], size: [0.6, 1.2]}
    - {center: [12.6, 7.8], size: [0.6, 1.2]}
    - {center: [9.0, 10.8], size: [1.2, 0.6]}
    - {center: [3.0, 10.8], size: [1.2, 0.6]}
    - {center: [-0.6, 6.0], size: [0.6, 1.2]}
trajectory:
  waypoints: [[-0.5, -0.5], [12.5, -0.5], [12.5, 10.5], [-0.5, 10.5], [-0.5, 0.5]]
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
