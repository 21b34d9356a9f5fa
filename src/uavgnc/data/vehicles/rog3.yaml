# ROG-3 (thesis Table 2.5): the third LDC edition's drone (2022): ROG-2's propulsion and boards.
# Table 2.5: TOW 3.16 kg, 430 x 300 x 200 mm, 8 x T-Motor F90 KV1300, 8 x 7042 propellers,
#            4S LiPo 16 000 mAh (1.35 kg), 20 min hover.  Sensors (§2.2.3): ZED2i level, two OpenMVs,
#            Lidar-Lite v3, PMW3901 optical flow.
# Assumed (not in the thesis): every part as on ROG-2 (rog2.yaml: same propulsion and frame); only the TOW
#   (and so the body mass and the drag, c = 0.10 / 0.15 s^-1 x TOW) differ.
# Copy this file (uavgnc vehicle show NAME > my.yaml), change it and fly it: uavgnc sim hover --vehicle my.yaml
# Units: SI (kg, m, s, N); positions in base_link (FLU, x forward, y left, z up) from the centre of mass.
name: rog3
takeoff_mass_kg: 3.16
frame_size_m: [0.43, 0.3, 0.2]
hover_endurance_s: 1200.0
sensor_suite: rog3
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
drag_n_s_m: [0.316, 0.316, 0.474]
battery: {cells: 4, capacity_ah: 16.0, mass_kg: 1.35}
