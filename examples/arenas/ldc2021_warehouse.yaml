# An LDC 2021 arena that uavgnc does not ship: six other obstacles (a 3 m shelf, boxes of 0.8 to 2.5 m),
# pads 4 and 9 on the 1.0 m and 1.5 m boxes, other robot regions, the PTZ pole at the middle of the south
# net. The mission is told only what this file says (and what the round announces).
base: ldc
name: ldc2021-warehouse
description: "LDC 2021 rules on another layout: six obstacles, pads on the 1.0 m and 1.5 m boxes, PTZ south"
start_position: [-8.5, -3.5, 0.0]
start_yaw_rad: 0.0
boxes:
  - {name: shelf, center_xy: [-6.0, 0.0], footprint: [1.0, 4.0], height: 3.0}
  - {name: w2, center_xy: [-2.0, 2.5], footprint: [2.0, 2.0], height: 1.0}
  - {name: w3, center_xy: [-2.0, -2.5], footprint: [2.0, 1.0], height: 2.0}
  - {name: w4, center_xy: [2.5, 0.0], footprint: [1.5, 1.5], height: 1.5}
  - {name: w5, center_xy: [6.0, 2.5], footprint: [3.0, 1.0], height: 2.5}
  - {name: w6, center_xy: [6.0, -2.5], footprint: [1.0, 2.0], height: 0.8}
pads:
  - {name: "1", center_xy: [-8.5, -3.5], marker: "aruco:1"}
  - {name: "2", center_xy: [-8.5, 3.5], marker: "aruco:2"}
  - {name: "3", center_xy: [-4.0, -4.0], marker: "aruco:3"}
  - {name: "4", on_box: w2, marker: "aruco:4"}
  - {name: "5", center_xy: [0.0, 0.0], marker: "aruco:5"}
  - {name: "6", center_xy: [0.0, -4.0], marker: "aruco:6"}
  - {name: "7", center_xy: [4.5, -1.0], marker: "aruco:7"}
  - {name: "8", center_xy: [8.5, 0.0], marker: "aruco:8"}
  - {name: "9", on_box: w4, marker: "aruco:9"}
  - {name: "10", center_xy: [3.5, 4.0], marker: "aruco:10"}
robots:
  - {name: a, marker: "aruco:21", region_min_xy: [-5.0, -1.0], region_max_xy: [-3.5, 1.5]}
  - {name: b, marker: "aruco:22", region_min_xy: [0.5, 1.5], region_max_xy: [3.0, 3.5]}
  - {name: c, marker: "aruco:23", region_min_xy: [3.8, -4.2], region_max_xy: [5.2, -2.0], label: "0123456789"}
ptz: {position_m: [0.0, -4.8, 2.8]}
