# ANT-X (thesis Table 2.7): small quadcopter, the follower drone of §5.2.
# Table 2.7: TOW 0.3 kg, 200 x 200 x 40 mm, 4 motors, 4 x three-bladed 3" propellers, 3S LiPo 950 mAh,
#            6.5 min hover.  The table's battery weight "1.1 kg" cannot be (it exceeds the TOW; it repeats
#            CARRIER-1's row): battery.mass_kg is 0.08 kg, the usual weight of a 3S 950 mAh LiPo.
#            Sensors: Pixhawk Mini IMU, baro, mag; a downward camera (taken with the OpenMV optics).
# Assumed (not in the thesis), with reasons:
#   rotors: PX4 quad X order (FR, RL CCW; FL, RR CW), arm radius 0.07 m at +-45 / +-135 deg
#     (x, y = 0.07 (cos a, sin a); span 0.1 m + 76 mm discs ~ 0.2 m); 2.5 N per rotor (small 3" tri-blade on
#     3S, thrust/weight 3.4); k_m ~ 0.008 m.
#   motors: 0.018 kg = 1105-class motor ~12 g + 3" prop 3 g + arm share 3 g; tau = 0.020 s (tiny props).
#   body: box 0.09 x 0.06 x 0.025 m (Pixhawk Mini, NanoPi NEO Air, camera, battery).
#   gear: 4 g legs, feet 12 mm below the body (40 mm height).
#   drag: c = 0.10 s^-1 x TOW horizontally, 0.15 s^-1 x TOW vertically (see rog1.yaml).
# Copy this file (uavgnc vehicle show NAME > my.yaml), change it and fly it: uavgnc sim hover --vehicle my.yaml
# Units: SI (kg, m, s, N); positions in base_link (FLU, x forward, y left, z up) from the centre of mass.
name: antx
takeoff_mass_kg: 0.3
frame_size_m: [0.2, 0.2, 0.04]
hover_endurance_s: 390.0
sensor_suite: antx
body:
  size_m: [0.09, 0.06, 0.025]
motors: {mass_kg: 0.018, radius_m: 0.007, height_m: 0.012, time_constant_s: 0.02}
rotors:
  torque_to_thrust_m: 0.008
  max_thrust_n: 2.5
  propeller_diameter_m: 0.076
  positions:  # [x, y, z, spin]: m from the CoM, spin +1 = CCW seen from above
  - [0.04949747468305833, -0.049497474683058325, 0.0, 1]
  - [-0.049497474683058325, 0.04949747468305833, 0.0, 1]
  - [0.04949747468305833, 0.049497474683058325, 0.0, -1]
  - [-0.049497474683058325, -0.04949747468305833, 0.0, -1]
gear:
  top_xy_m: [0.03, 0.02]
  foot_xy_m: [0.05, 0.05]
  length_z_m: 0.012
  radius_m: 0.003
  mass_per_leg_kg: 0.004
  friction: 0.8
drag_n_s_m: [0.03, 0.03, 0.045]
battery: {cells: 3, capacity_ah: 0.95, mass_kg: 0.08}
