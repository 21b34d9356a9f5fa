# Issue 7's 10-minute mapping flight over the LDC 2021 layout without the black wall (thesis §4.3.2): ROG-2 on
# EKF2 + drifting ZED VO (vision height: the altimeter kept out of EKF2, §4.3.7), the companion's marker-map KF
# on the ten known ArUco pads and the altimeter over the known boxes, the views that let the ZED see every
# known face and the pads, the OctoMap built at the localized pose. Perception in its geometric fast mode.
# Copy and edit: `uavgnc scenario show ldc-localization > my.yaml`, then `uavgnc scenario run my.yaml`.
name: ldc-localization
description: "LDC layout (no black wall): ROG-2, marker-map KF (thesis 4.3.2), mapping views, 10 min"
arena: ldc
vehicle: rog2
sensors: {perception: fast}
estimator: {name: ekf2, height_source: ev}
localization:
  method: marker_map        # nav.marker_localization.MarkerLocalizerParams fields may follow
  estimate_yaw: true        # the heading drift ψ_MO too (beyond the thesis' Assumption 1)
mission:
  program: localization
  duration_s: 600
  mapping: true
  tour: {altitude_m: 1.5, flight_time_s: 600}
  mapping_views: {net_clearance_m: 0.6, dwell_s: 1.5}
referee: localization
seeds: {base: 0}
