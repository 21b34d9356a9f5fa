# The LDC 2022 flight (thesis §4.4.2, ROG-3): the companion compensates the VO height with the altimeter-bias KF
# and feeds it to EKF2 (with IMU and optical flow); the hybrid localization (Algorithm 4: the one ArUco pad and
# AMCL on geometric ZED2i clouds against the known 2-D map) estimates map -> odom; the mapping views at the
# tour altitude and the pad, kept off the nets and the boxes by the hybrid flight's clearances.
name: ldc2022-localization
description: "LDC 2022: ROG-3, hybrid ArUco + AMCL localization (thesis 4.4.2, Algorithm 4), 10 min"
arena: ldc2022
vehicle: rog3
sensors: {perception: fast}
estimator: {name: ekf2, height_source: ev}
localization:
  method: hybrid            # nav.hybrid_localization.HybridLocalizerParams fields (amcl, scan nested) may follow;
                            # left out: the drift PSDs come from the VO model (sensors.vo_model, default the
                            # thesis' 3.5.3 one), the scan band from mission.hybrid and the tour altitude
mission:
  program: localization
  duration_s: 600
  mapping: true
  tour: {altitude_m: 1.5, flight_time_s: 600}
  hybrid:
    net_clearance_m: 1.3     # the VO is lost within 1 m of the black wall (4.3.7)
    clearance_min_m: 0.65    # ~4 sigma of AMCL's error where the ZED2i sees one flat wall
    dwell_s: 1.5
    scan_half_band_m: 0.3    # the scan keeps map heights within ± this of the tour altitude
referee: localization
seeds: {base: 0}
