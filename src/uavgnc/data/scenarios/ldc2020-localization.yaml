# The LDC 2020 flight (thesis §4.2.2, ROG-1): EKF2 on IMU + ZED VO (vision height), the companion's EKF-SLAM
# (Algorithm 1) on the six known poles and the QR pads it meets, a tour over the pads (planned on the true
# obstacles: the run tests the SLAM, not the exploration), the OctoMap from the ZED clouds.
name: ldc2020-localization
description: "LDC 2020: ROG-1, EKF-SLAM on the known poles and the QR pads (thesis 4.2.2), 10 min"
arena: ldc2020
vehicle: rog1
sensors: {perception: fast}          # detectors: those of the EKF-SLAM (poles, qr)
estimator: {name: ekf2, height_source: ev}
localization:
  method: ekf_slam          # nav.ekf_slam.EkfSlamParams fields may follow
mission:
  program: localization
  duration_s: 600
  mapping: true
  tour: {altitude_m: 1.5, flight_time_s: 600}
referee: localization
seeds: {base: 0}
