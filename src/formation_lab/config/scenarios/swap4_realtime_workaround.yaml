# The 4-robot swap of swap4.yaml for realtime trials with the single-rate law, kept
# as the comparison row of ./scripts/bench live: the workaround swap4_realtime.yaml
# needed before the torque loop moved beside the robot (issue 11).
#
# 50 Hz control and a slower velocity loop, L = 2 instead of 20. In realtime the
# odometry a controller uses and the torque it sends are each up to a period old;
# with L = 20 the velocity loop (time constant ~15 ms) is faster than that delay and
# goes unstable within a second, with L = 2 ((d + L) / Mbar ~ 19/s, period 20 ms) it
# is not. Wheel torques are limited to 40 N m, as on a real robot: the neighbour
# information a controller uses is 20-100 ms old, and during the close crossing that
# inconsistency makes torque spikes of hundreds of N m; unclipped, about one run in
# six diverged within two seconds. 40 s covers the crossing; the swap completes in
# about 75 s. This is no longer the paper's law (L and the limit are not its).
name: swap4_realtime_workaround
duration_s: 40.0
control_period_s: 0.02
sample_period_s: 0.1
integration_step_s: 0.001
reference: {type: circle, center_m: [0.0, 0.0], radius_m: 15.0, speed_mps: 0.5}
controller: {k0: 0.9, k_phi: 1.0, L_diag: [2.0, 2.0], gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
divergence: {max_speed_mps: 20.0, max_yaw_rate_radps: 60.0}
robot_defaults:
  safety_radius_m: 1.0
  comm_radius_m: 6.0
  physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625, Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
  theta_hat0: [0, 0, 0, 0, 0, 0]
  torque_limit_nm: 40.0
robots:
  - {id: 1, offset_m: [2.5, 2.5], initial_pose: [12.5, -2.5, 1.5708]}
  - {id: 2, offset_m: [-2.5, 2.5], initial_pose: [17.5, -2.5, 1.5708]}
  - {id: 3, offset_m: [-2.5, -2.5], initial_pose: [17.5, 2.5, 1.5708]}
  - {id: 4, offset_m: [2.5, -2.5], initial_pose: [12.5, 2.5, 1.5708]}
