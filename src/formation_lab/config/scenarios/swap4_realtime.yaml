# The 4-robot swap of swap4.yaml for realtime trials (./scripts/run --realtime), with
# the paper's gains (L = 20, no torque limit) at 50 Hz, realized the way a live system
# needs (issue 11; design note, section 7):
#
# - the torque loop beside the robot: each controller sends its kinematic command
#   (alpha_v, alpha_w, their rates, kappa, phi_e) every 20 ms, and the dynamics node
#   runs the torque law (38) and the update of Theta_hat every 1 ms on the robot's
#   own fresh state, the alphas held to first order. The velocity loop (time
#   constant ~15 ms) is then never closed over a stale state or a held torque;
# - neighbour prediction: each neighbour's broadcast, 20-100 ms old when used, is
#   advanced along its own v, w to the instant of use.
#
# swap4_realtime_workaround.yaml is the single-rate law with L = 2 and 40 N m limits
# that realtime needed before. 40 s covers the crossing; the swap completes in about
# 75 s (duration_s: 150 for a converged run).
name: swap4_realtime
duration_s: 40.0
control_period_s: 0.02
sample_period_s: 0.1
integration_step_s: 0.001
torque_loop: {at: robot, period_s: 0.001}
neighbour_prediction: true
reference: {type: circle, center_m: [0.0, 0.0], radius_m: 15.0, speed_mps: 0.5}
controller: {k0: 0.9, k_phi: 1.0, L_diag: [20.0, 20.0], gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
divergence: {max_speed_mps: 20.0, max_yaw_rate_radps: 60.0}
robot_defaults:
  safety_radius_m: 1.0
  comm_radius_m: 6.0
  physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625, Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
  theta_hat0: [0, 0, 0, 0, 0, 0]
  torque_limit_nm: null
robots:
  - {id: 1, offset_m: [2.5, 2.5], initial_pose: [12.5, -2.5, 1.5708]}
  - {id: 2, offset_m: [-2.5, 2.5], initial_pose: [17.5, -2.5, 1.5708]}
  - {id: 3, offset_m: [-2.5, -2.5], initial_pose: [17.5, 2.5, 1.5708]}
  - {id: 4, offset_m: [2.5, -2.5], initial_pose: [12.5, 2.5, 1.5708]}
