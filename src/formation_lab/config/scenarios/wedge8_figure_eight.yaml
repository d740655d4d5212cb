# Eight robots in a wedge (a V opening towards -x, slots at least 3 m apart) on a
# 20 m figure-eight of period 240 s, whose heading turns through every direction and
# whose speed varies between 0.35 and 0.74 m/s. Robots 2, 5 and 7 have d11 = 5,
# d22 = 3: the controller's model assumes Dbar = D (d11 = d22), so for them the
# adaptive law faces a genuine model mismatch. Each starts 1.4-1.9 m from its slot.
# The trial shows tracking and collision avoidance surviving that mismatch (phi_II is
# then only indicative, not a Lyapunov function).
# u_od_max = sqrt(2) * 20 * 2 pi / 240 = 0.740 m/s, so (26) needs k0 < 0.675; k0 = 0.55.
name: wedge8_figure_eight
duration_s: 240.0
control_period_s: 0.01
reference: {type: figure_eight, center_m: [0.0, 0.0], size_m: 20.0, period_s: 240.0}
controller: {k0: 0.55, k_phi: 1.0, L_diag: [20.0, 20.0], gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
robot_defaults:
  safety_radius_m: 1.0
  comm_radius_m: 6.0
  physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625, Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
  theta_hat0: [0, 0, 0, 0, 0, 0]
robots:
  - {id: 1, offset_m: [4.5, 1.5], initial_pose: [3.5, 2.7, 0.5]}
  - {id: 2, offset_m: [4.5, -1.5], initial_pose: [5.7, -2.3, 1.1], physical: {d11: 5.0, d22: 3.0}}
  - {id: 3, offset_m: [1.5, 3.0], initial_pose: [0.6, 4.1, 0.3]}
  - {id: 4, offset_m: [1.5, -3.0], initial_pose: [0.2, -3.7, 1.2]}
  - {id: 5, offset_m: [-1.5, 4.5], initial_pose: [-2.9, 5.4, 0.9], physical: {d11: 5.0, d22: 3.0}}
  - {id: 6, offset_m: [-1.5, -4.5], initial_pose: [-2.5, -5.7, 0.6]}
  - {id: 7, offset_m: [-4.5, 6.0], initial_pose: [-6.0, 6.6, 1.0], physical: {d11: 5.0, d22: 3.0}}
  - {id: 8, offset_m: [-4.5, -6.0], initial_pose: [-5.7, -7.4, 0.4]}
