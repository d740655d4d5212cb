# Thirty-two robots in a 4 x 8 grid (slots 4 m apart, a 12 m x 28 m block) on a
# slow 30 m circle: the scaling scenario. Every robot starts 1.0-2.0 m behind and
# to the side of its slot (the whole block shifted by (-0.8, -1.2) m plus up to
# 0.4 m per axis drawn with seed 32), heading within 0.4 rad of the reference's;
# starting far from the slots makes the sampled law diverge (see the design note
# and "What the shipped gains are good for" in docs/performance.md). Each robot hears the
# robots of its own and the adjacent rows and columns (4 m and 5.7 m < Rc = 6 m),
# so a robot has 3 to 8 neighbours in range. The 20 ms period keeps a lockstep
# trial of all 32 robots affordable on a small machine.
# u_od = 0.5 m/s, so (26) needs k0 < 1; k0 = 0.9.
name: grid32_circle
duration_s: 60.0
control_period_s: 0.02
reference: {type: circle, center_m: [0.0, 0.0], radius_m: 30.0, speed_mps: 0.5}
controller: {k0: 0.9, k_phi: 1.0, L_diag: [20.0, 20.0], gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
robot_defaults:
  safety_radius_m: 1.0
  comm_radius_m: 6.0
  physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625, Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
  theta_hat0: [0, 0, 0, 0, 0, 0]
robots:
  - {id: 1, offset_m: [-6.0, -14.0], initial_pose: [22.86, -15.43, 1.41]}
  - {id: 2, offset_m: [-2.0, -14.0], initial_pose: [27.52, -15.20, 1.75]}
  - {id: 3, offset_m: [2.0, -14.0], initial_pose: [30.88, -15.19, 1.85]}
  - {id: 4, offset_m: [6.0, -14.0], initial_pose: [35.22, -14.84, 1.88]}
  - {id: 5, offset_m: [-6.0, -10.0], initial_pose: [23.10, -11.60, 1.78]}
  - {id: 6, offset_m: [-2.0, -10.0], initial_pose: [26.90, -11.59, 1.76]}
  - {id: 7, offset_m: [2.0, -10.0], initial_pose: [31.47, -10.93, 1.93]}
  - {id: 8, offset_m: [6.0, -10.0], initial_pose: [34.96, -11.53, 1.27]}
  - {id: 9, offset_m: [-6.0, -6.0], initial_pose: [23.58, -7.51, 1.30]}
  - {id: 10, offset_m: [-2.0, -6.0], initial_pose: [26.82, -7.56, 1.20]}
  - {id: 11, offset_m: [2.0, -6.0], initial_pose: [31.08, -7.47, 1.42]}
  - {id: 12, offset_m: [6.0, -6.0], initial_pose: [35.54, -7.47, 1.82]}
  - {id: 13, offset_m: [-6.0, -2.0], initial_pose: [23.39, -3.15, 1.63]}
  - {id: 14, offset_m: [-2.0, -2.0], initial_pose: [27.42, -3.13, 1.35]}
  - {id: 15, offset_m: [2.0, -2.0], initial_pose: [31.06, -3.40, 1.49]}
  - {id: 16, offset_m: [6.0, -2.0], initial_pose: [35.59, -3.26, 1.23]}
  - {id: 17, offset_m: [-6.0, 2.0], initial_pose: [23.18, 1.05, 1.53]}
  - {id: 18, offset_m: [-2.0, 2.0], initial_pose: [27.36, 0.47, 1.22]}
  - {id: 19, offset_m: [2.0, 2.0], initial_pose: [31.33, 0.44, 1.41]}
  - {id: 20, offset_m: [6.0, 2.0], initial_pose: [35.11, 0.55, 1.20]}
  - {id: 21, offset_m: [-6.0, 6.0], initial_pose: [22.81, 5.16, 1.72]}
  - {id: 22, offset_m: [-2.0, 6.0], initial_pose: [27.56, 4.79, 1.93]}
  - {id: 23, offset_m: [2.0, 6.0], initial_pose: [31.49, 4.89, 1.59]}
  - {id: 24, offset_m: [6.0, 6.0], initial_pose: [35.21, 4.58, 1.47]}
  - {id: 25, offset_m: [-6.0, 10.0], initial_pose: [23.38, 8.56, 1.85]}
  - {id: 26, offset_m: [-2.0, 10.0], initial_pose: [27.21, 8.88, 1.83]}
  - {id: 27, offset_m: [2.0, 10.0], initial_pose: [31.32, 8.51, 1.37]}
  - {id: 28, offset_m: [6.0, 10.0], initial_pose: [34.80, 8.42, 1.93]}
  - {id: 29, offset_m: [-6.0, 14.0], initial_pose: [23.27, 13.18, 1.80]}
  - {id: 30, offset_m: [-2.0, 14.0], initial_pose: [27.05, 13.17, 1.91]}
  - {id: 31, offset_m: [2.0, 14.0], initial_pose: [31.17, 12.47, 1.43]}
  - {id: 32, offset_m: [6.0, 14.0], initial_pose: [34.93, 12.69, 1.24]}
