# Issue 7's 10-minute mapping flight over the LDC 2021 arena with the black wall on the south net (thesis
# §4.3.2, §4.3.7): ROG-2 on EKF2 + drifting ZED VO, the marker-map KF on the ten ArUco pads; the views keep off
# the strips by the wall where the VO degrades (mapping_views.black_wall_keep_out_xy, x/y min then max [m]).
name: ldc2021-localization
description: "LDC 2021 (black wall): ROG-2, marker-map KF (thesis 4.3.2), mapping views off the wall, 10 min"
arena: ldc2021
vehicle: rog2
sensors: {perception: fast, black_wall: null}   # null: the arena's (ldc2021 has the wall)
estimator: {name: ekf2, height_source: ev}
localization:
  method: marker_map
  estimate_yaw: true
mission:
  program: localization
  duration_s: 600
  mapping: true
  tour: {altitude_m: 1.5, flight_time_s: 600}
  mapping_views:
    net_clearance_m: 0.6
    dwell_s: 1.5
    black_wall_keep_out_xy: [[-10.0, -5.0, -2.0, -3.0], [-2.0, -5.0, -0.5, -3.7]]
referee: localization
seeds: {base: 0}
