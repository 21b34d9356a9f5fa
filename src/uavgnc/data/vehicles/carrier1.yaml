# CARRIER-1 (thesis Table 2.8): flat octocopter, the landing target of the air-to-air landings of §5.2.
# Table 2.8: TOW 2.57 kg, 580 x 580 x 140 mm, 8 x T-motor F40 PRO II 1600 KV, 8 x 6535 propellers,
#            6S LiPo 8000 mAh (1.1 kg), 16 min hover.  Sensors: Pixhawk Mini IMU, baro, mag.
# Assumed (not in the thesis), with reasons:
#   rotors: eight arms every 45 deg, the first 22.5 deg right of forward, on a 0.22 m radius
#     (x, y = 0.22 (cos a, sin a); neighbouring 165 mm discs clear by 3 mm; span 0.44 m + discs ~ 0.6 m),
#     alternating spins; ~1.25 kgf per rotor on 6S: 12 N; k_m ~ 0.011 m; disc 6.5" = 0.165 m.
#   motors: 0.05 kg = F40 PRO II ~31 g + 6.5" prop 6 g + arm share 13 g; tau = 0.025 s (6.5" props on 6S).
#   body: box 0.20 x 0.20 x 0.06 m.  top_plate: the landing disk r_t = 0.25 m of §5.2, 3 mm carbon ~ 0.10 kg.
#   gear: 30 g legs, feet 50 mm below the body.
#   drag: c = 0.10 s^-1 x TOW horizontally, 0.15 s^-1 x TOW vertically (see rog1.yaml).
# Copy this file (uavgnc vehicle show NAME > my.yaml), change it and fly it: uavgnc sim hover --vehicle my.yaml
# Units: SI (kg, m, s, N); positions in base_link (FLU, x forward, y left, z up) from the centre of mass.
name: carrier1
takeoff_mass_kg: 2.57
frame_size_m: [0.58, 0.58, 0.14]
hover_endurance_s: 960.0
sensor_suite: carrier1
body:
  size_m: [0.2, 0.2, 0.06]
motors: {mass_kg: 0.05, radius_m: 0.012, height_m: 0.022, time_constant_s: 0.025}
rotors:
  torque_to_thrust_m: 0.011
  max_thrust_n: 12.0
  propeller_diameter_m: 0.165
  positions:  # [x, y, z, spin]: m from the CoM, spin +1 = CCW seen from above
  - [0.2032534971524831, -0.08419035512031975, 0.0, 1]
  - [0.2032534971524831, 0.08419035512031975, 0.0, -1]
  - [0.08419035512031976, 0.2032534971524831, 0.0, 1]
  - [-0.08419035512031973, 0.2032534971524831, 0.0, -1]
  - [-0.2032534971524831, 0.08419035512031978, 0.0, 1]
  - [-0.2032534971524831, -0.08419035512031978, 0.0, -1]
  - [-0.08419035512031973, -0.2032534971524831, 0.0, 1]
  - [0.08419035512031976, -0.2032534971524831, 0.0, -1]
gear:
  top_xy_m: [0.07, 0.07]
  foot_xy_m: [0.12, 0.12]
  length_z_m: 0.05
  radius_m: 0.008
  mass_per_leg_kg: 0.03
  friction: 0.8
drag_n_s_m: [0.257, 0.257, 0.3855]
battery: {cells: 6, capacity_ah: 8.0, mass_kg: 1.1}
top_plate: {radius_m: 0.25, mass_kg: 0.1}
