# A lab wing as a radar meets it: a corridor between a partition (drywall and glass,
# rooms behind it) and a drywall wall that runs off at 30 deg to the path, opening
# into a lab with a glass screen and benches standing oblique to the path, pillars,
# and a suspended ceiling with lights and ducts above it; the robot turns twice
# inside the lab.
name: lab
seed: 21
walls:
  - points: [[-1, 4.5], [14, 4.5], [14, -3.5], [-1, -3.5], [-1, 4.5]]
    material: concrete                         # the wing's outer walls
  - points: [[-1, 1.3], [2.0, 1.3]]            # the corridor's partition, rooms behind
    material: drywall
  - points: [[2.0, 1.3], [4.0, 1.3]]           # a glass section
    material: glass
  - points: [[4.0, 1.3], [5.0, 1.3], [5.0, 4.5]]
    material: drywall                          # the partition's end and the lab's wall
  - points: [[2.0, 1.3], [2.0, 4.5]]           # between two rooms
    material: drywall
  - points: [[-1, -1.2], [3.0, -1.2], [7.0, -3.5]]
    material: drywall                          # runs off at 30 deg, a room behind it
  - points: [[9.5, -0.5], [12.5, -2.2]]        # a glass screen in the lab, 30 deg to the path
    material: glass
boxes:
  - {center: [0.5, 3.2], size: [1.4, 0.7], yaw: 0, material: wood}         # a desk, next room
  - {center: [3.5, 3.9], size: [0.9, 0.5], yaw: 0, material: metal}        # a filing cabinet
  - {center: [0.5, -2.6], size: [1.2, 0.5], yaw: 0, material: chipboard}   # a cupboard, room behind
  - {center: [8.0, 3.3], size: [2.0, 0.7], yaw: -30, material: wood}       # a lab bench
  - {center: [11.5, 3.6], size: [2.0, 0.7], yaw: 25, material: wood}       # another
  - {center: [13.4, 0.8], size: [1.8, 0.5], yaw: 90, material: metal}      # a cabinet row
circles:
  - {center: [10.0, 0.0], radius: 0.25, material: concrete}                # a pillar
  - {center: [7.2, -1.4], radius: 0.15, material: metal}                   # a gas bottle
ceiling:                                       # suspended: 600 mm tiles on a metal T-bar grid
  height: 2.7
  material: ceiling_board
  grid: 0.6
  lights:                                      # recessed fittings, corridor, rooms and lab
    - {center: [0.9, 0.0], size: [1.2, 0.6]}
    - {center: [3.9, 0.0], size: [1.2, 0.6]}
    - {center: [0.9, 3.0], size: [0.6, 1.2]}
    - {center: [3.3, 3.0], size: [0.6, 1.2]}
    - {center: [7.5, 1.2], size: [0.6, 1.2]}
    - {center: [10.5, 1.2], size: [0.6, 1.2]}
    - {center: [7.5, -1.8], size: [0.6, 1.2]}
    - {center: [10.5, -1.8], size: [0.6, 1.2]}
    - {center: [12.9, 3.0], size: [0.6, 1.2]}
  ducts:                                       # supply ducts above the tiles
    - {points: [[-1, 0.3], [14, 0.3]], radius: 0.2, height: 3.05}
    - {points: [[9.0, -3.5], [9.0, 4.5]], radius: 0.15, height: 3.0}
trajectory:
  waypoints: [[0, 0], [5.5, 0], [8.5, 1.7], [11.8, 1.7]]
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
lidar:
  range: 10.0
