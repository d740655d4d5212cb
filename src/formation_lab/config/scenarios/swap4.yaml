# Four robots in a 5 m square formation on a 15 m circle, each starting in the slot of
# the robot diagonally opposite it (relative to q_od(0) = (15, 0)), so all four must
# pass through one another's paths. The trial shows the collision potential keeping
# every pair apart while they swap (with a dwell near the unstable symmetric
# equilibrium of the appendix before they escape), then convergence to formation and
# heading. d11 = d22 on every robot, so the Lyapunov function phi_II applies.
# k0 = 0.9 against the bound (26) of 1 / (2 * 0.5 m/s) = 1.0.
name: swap4
duration_s: 150.0
control_period_s: 0.01
sample_period_s: 0.1
integration_step_s: 0.001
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
