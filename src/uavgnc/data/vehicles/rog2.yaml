# ROG-2 (thesis Table 2.4): coaxial octocopter of the second LDC edition (2021), ROG-1's evolution.
# Table 2.4: TOW 3.03 kg, 430 x 300 x 200 mm, 8 x T-Motor F90 KV1300, 8 x 7042 propellers,
#            4S LiPo 16 000 mAh (1.35 kg), 20 min hover.  Sensors (§2.2.3): ZED 15 deg down, downward and
#            forward OpenMVs, Garmin Lidar-Lite v3 altimeter.
# Assumed (not in the thesis), with reasons:
#   rotors: arms at x = +-0.125 m (430 mm span with a 7" = 178 mm disc) and y = +-0.095 m (props overhang the
#     300 mm frame width so that neighbouring discs just clear, 190 mm > 178 mm); coaxial pair 70 mm apart;
#     PX4 "Octo Coax Wide" order. ~1.2 kgf per motor on 4S with 10 % coaxial loss: 10.6 N per rotor;
#     k_m ~ 0.012 m.
#   motors: 0.065 kg = F90 ~45 g + 7" prop 8 g + arm/ESC share 12 g; tau = 0.030 s (7" props on 1300 KV spin
#     up faster than ROG-1's 9.4").
#   body: box 0.22 x 0.14 x 0.10 m.
#   gear: 30 g legs, feet 0.09 m below the body for the 200 mm height of the table.
#   drag: c = 0.10 s^-1 x TOW horizontally, 0.15 s^-1 x TOW vertically (see rog1.yaml).
# Copy this file (uavgnc vehicle show NAME > my.yaml), change it and fly it: uavgnc sim hover --vehicle my.yaml
# Units: SI (kg, m, s, N); positions in base_link (FLU, x forward, y left, z up) from the centre of mass.
name: rog2
takeoff_mass_kg: 3.03
frame_size_m: [0.43, 0.3, 0.2]
hover_endurance_s: 1200.0
sensor_suite: rog2
body:
  size_m: [0.22, 0.14, 0.1]
motors: {mass_kg: 0.065, radius_m: 0.0125, height_m: 0.025, time_constant_s: 0.03}
rotors:
  torque_to_thrust_m: 0.012
  max_thrust_n: 10.6
  propeller_diameter_m: 0.178
  positions:  # [x, y, z, spin]: m from the CoM, spin +1 = CCW seen from above
  - [0.125, -0.095, 0.035, 1]
  - [-0.125, 0.095, 0.035, 1]
  - [0.125, 0.095, 0.035, -1]
  - [-0.125, -0.095, 0.035, -1]
  - [0.125, -0.095, -0.035, -1]
  - [-0.125, 0.095, -0.035, -1]
  - [0.125, 0.095, -0.035, 1]
  - [-0.125, -0.095, -0.035, 1]
gear:
  top_xy_m: [0.07, 0.05]
  foot_xy_m: [0.1, 0.12]
  length_z_m: 0.09
  radius_m: 0.007
  mass_per_leg_kg: 0.03
  friction: 0.8
drag_n_s_m: [0.303, 0.303, 0.4545]
battery: {cells: 4, capacity_ah: 16.0, mass_kg: 1.35}
