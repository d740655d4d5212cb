# How the law and the two baselines scale with the number of robots (issue 27): N robots
# on a ring, slots 3 m apart (a ring of radius 3 / (2 sin(pi / N)): 2.1 m for 4 robots,
# 15.3 m for 32), each starting within 0.3 m of the slot diametrically across the ring
# from its own, facing the reference's direction within 0.3 rad: every robot crosses
# the formation's centre, so all of them meet there. The crossing grows with the ring,
# 4.2 m for 4 robots to 30.6 m for 32. The paper's law runs in its two-rate realization
# (the torque law beside the motors every 1 ms; the only realization the baselines have
# is their own single-rate one: the controller block below), control at 100 Hz as in swap4,
# 60 s, the masses and inertias drawn as in baseline_comparison.
# 3 controllers x 4 sizes x 30 seeds = 360 runs. docs/scaling.md has its report.
name: scaling_ring
scenario: ../scenarios/swap4.yaml
scenario_overrides: {duration_s: 60.0}
seeds:
  first: 0
  runs_per_cell: 30
draw:
  positions: {around_opposite_slots_m: 0.3}
  heading: {around_initial_rad: 0.3}
  physical: {mc: [25.0, 35.0], Ic: [12.5, 18.75]}
formation: {shape: ring, spacing_m: 3.0}
grid:
  controller:
    - {type: do_backstepping, torque_loop: {at: robot, period_s: 0.001}}
    - barrier_qp
    - potential_field
  robots: [4, 8, 16, 32]
