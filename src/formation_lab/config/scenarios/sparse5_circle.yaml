# Five robots in a pentagon (circumradius 2.5 m) on the 15 m circle of swap4, with the
# shipped gains (L = 20), 50 Hz control, no torque limit and a communication radius
# of 4 m. They start on a ring of 6 m around q_od(0) = (15, 0), each turned 2.05 rad
# (about 117 degrees) from its slot, at least 7 m from one another: nobody hears
# anybody. The formation closes as they come into range (the first pairs at
# t = 3-5 s), four pairs passing within 0.65 m of contact at t = 6.5-7.5 s.
#
# The case of issue 11. Single-rate (torque_loop at the controller) it converges
# with fresh neighbours and with 40 ms-old ones, and diverges with 80 ms-old ones
# (./scripts/simulate ... --delay-s 0.08: robot 3, t = 6.42 s), the age the realtime
# relay delivers; with neighbour prediction or the torque loop beside the robot it
# converges (./scripts/bench margin).
name: sparse5_circle
duration_s: 120.0
control_period_s: 0.02
sample_period_s: 0.1
integration_step_s: 0.001
reference: {type: circle, center_m: [0.0, 0.0], radius_m: 15.0, speed_mps: 0.5}
controller: {k0: 0.9, k_phi: 1.0, L_diag: [20.0, 20.0], gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
divergence: {max_speed_mps: 20.0, max_yaw_rate_radps: 60.0}
robot_defaults:
  safety_radius_m: 1.0
  comm_radius_m: 4.0
  physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625, Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
  theta_hat0: [0, 0, 0, 0, 0, 0]
  torque_limit_nm: null
robots:
  - {id: 1, offset_m: [0.0, 2.5], initial_pose: [9.6758, -2.7664, 1.5708]}
  - {id: 2, offset_m: [-2.3776, 0.7725], initial_pose: [15.9858, -5.9185, 1.5708]}
  - {id: 3, offset_m: [-1.4695, -2.0225], initial_pose: [20.9334, -0.8914, 1.5708]}
  - {id: 4, offset_m: [1.4695, -2.0225], initial_pose: [17.6813, 5.3676, 1.5708]}
  - {id: 5, offset_m: [2.3776, 0.7725], initial_pose: [10.7237, 4.2087, 1.5708]}
