# The LDC 2021 contest (thesis §4.3, Fig. 4.17; rules: ARENAS.md "LDC 2021"): four rounds on seeds base .. base+3
# (each draws the take-off pad, the robot ids, the two collaborative ids, the reward string and the robots'
# regions), ROG-2 on EKF2 + drifting VO with the marker-map KF, the mission state machine of mission.ldc2021,
# scored by the referee: the best three rounds count.
name: ldc2021
description: "LDC 2021 contest: exploration, tracking, reward reading, landing sequence (thesis 4.3), 4 rounds"
arena: ldc2021
vehicle: rog2
sensors: {perception: fast}   # fast | rendered (frames through OpenCV); rendered_cameras: [down, ...]
estimator: {name: ekf2, height_source: ev}
localization: {method: marker_map}
mission:
  program: ldc2021
  duration_s: 1800           # rules: 30 minutes a round
  rounds: 4
  takeoff_pad: null          # null: drawn from the round's seed
  reward: null
  collaborative_ids: null
referee: ldc2021
seeds: {base: 0}
