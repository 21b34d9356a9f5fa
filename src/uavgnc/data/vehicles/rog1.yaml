# ROG-1 (thesis Table 2.1): coaxial octocopter of the first LDC edition (2020).
# Table 2.1: TOW 3.75 kg, 500 x 500 x 300 mm, 8 x KDE2315XF-965, 8 x 9443 propellers,
#            4S LiPo 16 000 mAh (1.35 kg), 17 min hover.  Sensors (§2.2.3): ZED 15 deg down, downward OpenMV,
#            TeraRanger Tower Evo.
# Assumed (not in the thesis), with reasons:
#   rotors: the 500 mm size is the motor-to-motor span, so the arms sit at +-0.177 m on both axes (arm radius
#     0.25 m); coaxial pair 80 mm apart (z = +-0.04 m); PX4 "Octo Coax Wide" order (FR, RL, FL, RR; upper then
#     lower, each lower rotor spinning opposite to its upper one). KDE's data give ~1.15 kgf per motor with a
#     9.5" propeller on 4S; with ~10 % coaxial loss: 10 N per rotor (thrust/weight 2.2). k_m = C_Q D / C_T
#     ~ 0.016 m for a 9.4" two-blade propeller; disc 9.4" = 0.239 m.
#   motors: 0.085 kg = KDE2315XF-965 ~62 g + 9.4" prop 12 g + arm/ESC share 11 g; tau = 0.035 s (9.4"
#     propellers on 965 KV: typical 30-40 ms thrust rise time).
#   body: box 0.24 x 0.18 x 0.13 m (battery, Pixhawk 4, TX2 on Orbitty, ZED, TeraRanger Tower).
#   gear: 4 legs, 40 g each, feet 0.15 m below the body: total height 0.30 m as in Table 2.1.
#   drag: c = 0.10 s^-1 x TOW horizontally, 0.15 s^-1 x TOW vertically (rotor induced drag dominates at indoor
#     speeds; order of the blade-flapping drag identified on similar multirotors): 0.3 N at 1 m/s for 3 kg.
# Copy this file (uavgnc vehicle show NAME > my.yaml), change it and fly it: uavgnc sim hover --vehicle my.yaml
# Units: SI (kg, m, s, N); positions in base_link (FLU, x forward, y left, z up) from the centre of mass.
name: rog1
takeoff_mass_kg: 3.75
frame_size_m: [0.5, 0.5, 0.3]
hover_endurance_s: 1020.0
sensor_suite: rog1
body:
  size_m: [0.24, 0.18, 0.13]
motors: {mass_kg: 0.085, radius_m: 0.014, height_m: 0.03, time_constant_s: 0.035}
rotors:
  torque_to_thrust_m: 0.016
  max_thrust_n: 10.0
  propeller_diameter_m: 0.239
  positions:  # [x, y, z, spin]: m from the CoM, spin +1 = CCW seen from above
  - [0.177, -0.177, 0.04, 1]
  - [-0.177, 0.177, 0.04, 1]
  - [0.177, 0.177, 0.04, -1]
  - [-0.177, -0.177, 0.04, -1]
  - [0.177, -0.177, -0.04, -1]
  - [-0.177, 0.177, -0.04, -1]
  - [0.177, 0.177, -0.04, 1]
  - [-0.177, -0.177, -0.04, 1]
gear:
  top_xy_m: [0.08, 0.06]
  foot_xy_m: [0.16, 0.15]
  length_z_m: 0.15
  radius_m: 0.008
  mass_per_leg_kg: 0.04
  friction: 0.8
drag_n_s_m: [0.375, 0.375, 0.5625]
battery: {cells: 4, capacity_ah: 16.0, mass_kg: 1.35}
