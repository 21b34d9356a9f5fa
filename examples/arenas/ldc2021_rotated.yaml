# An LDC 2021 arena that uavgnc does not ship: the built-in layout turned by 180 degrees about the field
# centre ((x, y) -> (-x, -y)), pad 10 moved from the 2 m box onto the 1.2 m box (b7), the robots' regions
# turned with it and the PTZ pole in the opposite corner. The mission is told only what this file says.
# Copy it and edit it to fly your own layout: `uavgnc mission ldc2021 --arena my_arena.yaml`.
base: ldc
name: ldc2021-rotated
description: "LDC 2021 layout turned by 180 degrees, pad 10 on the 1.2 m box, PTZ in the north-west corner"
start_position: [8.8, 0.8, 0.0]
start_yaw_rad: 3.14159
boxes:
  - {name: b1, center_xy: [7.0, -2.0], footprint: [2.0, 2.0], height: 1.5}
  - {name: b2, center_xy: [6.5, 3.0], footprint: [3.0, 1.0], height: 2.5}
  - {name: b3, center_xy: [3.0, 0.0], footprint: [1.5, 3.0], height: 3.0}
  - {name: b4, center_xy: [-0.5, -3.0], footprint: [3.0, 1.5], height: 0.7}
  - {name: b5, center_xy: [-1.0, 1.0], footprint: [1.0, 1.0], height: 2.0}
  - {name: b6, center_xy: [-4.5, -1.0], footprint: [1.5, 2.5], height: 2.5}
  - {name: b7, center_xy: [-4.5, 3.5], footprint: [2.0, 1.0], height: 1.2}
  - {name: b8, center_xy: [-8.0, 0.5], footprint: [1.0, 3.0], height: 3.0}
pads:
  - {name: "1", center_xy: [8.8, 0.8], marker: "aruco:1"}
  - {name: "2", center_xy: [5.0, -3.8], marker: "aruco:2"}
  - {name: "3", center_xy: [-2.5, 4.5], marker: "aruco:3"}
  - {name: "4", center_xy: [1.0, 3.5], marker: "aruco:4"}
  - {name: "5", center_xy: [1.2, -1.0], marker: "aruco:5"}
  - {name: "6", center_xy: [-2.7, -0.8], marker: "aruco:6"}
  - {name: "7", on_box: b4, marker: "aruco:7"}
  - {name: "8", center_xy: [-6.5, -3.8], marker: "aruco:8"}
  - {name: "9", center_xy: [-6.3, 1.5], marker: "aruco:9"}
  - {name: "10", on_box: b7, marker: "aruco:10"}
robots:
  - {name: a, marker: "aruco:21", region_min_xy: [4.2, -2.0], region_max_xy: [5.8, 2.0]}
  - {name: b, marker: "aruco:22", region_min_xy: [-7.2, -2.8], region_max_xy: [-5.8, -0.2]}
  - {name: c, marker: "aruco:23", region_min_xy: [-2.0, 1.8], region_max_xy: [1.5, 2.8], label: "5273918406"}
ptz: {position_m: [-9.8, 4.8, 2.8]}
