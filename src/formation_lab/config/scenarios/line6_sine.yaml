# Six robots in a line formation (slots 3 m apart along y) tracking a sinusoid that
# advances along x at 0.5 m/s and swings 3 m either side. Each starts 0.5-2.0 m ahead
# of or behind its slot, 0.3 m off it sideways (so no two start within b_ij of each
# other), its heading up to 0.54 rad off the reference's. The trial shows
# formation tracking along a path whose heading keeps turning (+-31 degrees), with
# neighbours only 3 m apart: b_ij = 3 m, so neighbours repel whenever they come
# closer than their slot spacing, and the potential works in a band of only 1 m.
# u_od_max = hypot(0.5, 3 * 0.1) = 0.583 m/s, so (26) needs k0 < 0.857; k0 = 0.7.
name: line6_sine
duration_s: 120.0
control_period_s: 0.01
reference: {type: sine, start_m: [0.0, 0.0], vx_mps: 0.5, amplitude_m: 3.0, omega_radps: 0.1}
controller: {k0: 0.7, k_phi: 1.0, L_diag: [20.0, 20.0], gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
robot_defaults:
  safety_radius_m: 1.0
  comm_radius_m: 6.0
  physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625, Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
  theta_hat0: [0, 0, 0, 0, 0, 0]
robots:
  - {id: 1, offset_m: [0.0, 7.5], initial_pose: [-1.5, 7.8, 0.2]}
  - {id: 2, offset_m: [0.0, 4.5], initial_pose: [0.5, 4.8, 0.9]}
  - {id: 3, offset_m: [0.0, 1.5], initial_pose: [-1.0, 1.8, 0.0]}
  - {id: 4, offset_m: [0.0, -1.5], initial_pose: [1.0, -1.2, 0.7]}
  - {id: 5, offset_m: [0.0, -4.5], initial_pose: [-0.5, -4.2, 1.0]}
  - {id: 6, offset_m: [0.0, -7.5], initial_pose: [-2.0, -7.2, 0.3]}
