# An office floor as a radar meets it: a corridor between a drywall partition with
# rooms behind it and a glass section and a zigzag wall (oblique to the path) on the
# other side; a suspended ceiling with lights and ducts above it; the robot turns
# through a doorway and drives on inside a room.
name: office
seed: 11
walls:
  - points: [[-1, 1.25], [7.0, 1.25]]          # the corridor's partition, rooms behind
    material: drywall
  - points: [[8.0, 1.25], [14, 1.25]]          # after the doorway (x 7-8)
    material: drywall
  - points: [[-1, 4.5], [14, 4.5], [14, -3], [-1, -3], [-1, 4.5]]
    material: concrete                         # the floor's outer walls
  - points: [[4.0, 1.25], [4.0, 4.5]]          # between two rooms
    material: drywall
  - points: [[11.0, 1.25], [11.0, 4.5]]
    material: drywall
  - points: [[-1, -1.25], [2.5, -1.25]]
    material: drywall
  - points: [[2.5, -1.25], [5.5, -1.25]]       # a glass section
    material: glass
  - points: [[5.5, -1.25], [6.5, -1.85], [7.5, -1.25], [8.5, -1.85], [9.5, -1.25], [10.5, -1.85], [11.5, -1.25]]
    material: drywall                          # zigzag, about 31 deg to the path
boxes:
  - {center: [2.0, 3.4], size: [1.4, 0.7], yaw: 0, material: wood}         # a desk, next room
  - {center: [9.5, 4.0], size: [1.2, 0.5], yaw: 0, material: chipboard}    # a cabinet, this room
  - {center: [12.5, 2.6], size: [0.6, 0.6], yaw: 20, material: metal}      # a locker, next room
circles:
  - {center: [6.0, 3.6], radius: 0.15, material: metal}                    # a coat stand
ceiling:                                       # suspended: 600 mm tiles on a metal T-bar grid
  height: 2.7
  material: ceiling_board
  grid: 0.6
  lights:                                      # recessed fittings, corridor and rooms
    - {center: [1.5, 0.0], size: [0.6, 1.2]}
    - {center: [4.5, 0.0], size: [0.6, 1.2]}
    - {center: [10.5, 0.0], size: [0.6, 1.2]}
    - {center: [2.1, 2.7], size: [0.6, 1.2]}
    - {center: [6.3, 3.3], size: [0.6, 1.2]}
    - {center: [9.3, 2.7], size: [0.6, 1.2]}
    - {center: [12.3, 3.3], size: [0.6, 1.2]}
    - {center: [3.9, -2.1], size: [1.2, 0.6]}
    - {center: [9.3, -2.1], size: [1.2, 0.6]}
  ducts:                                       # supply ducts above the tiles
    - {points: [[-1, 3.6], [14, 3.6]], radius: 0.2, height: 3.05}
    - {points: [[-1, -2.3], [14, -2.3]], radius: 0.15, height: 3.0}
trajectory:
  waypoints: [[0, 0], [7.5, 0], [7.5, 2.8], [10.0, 2.8]]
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
