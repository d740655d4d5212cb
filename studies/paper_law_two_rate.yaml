# The paper's law of studies/baseline_comparison.yaml in its two-rate realization (design
# note section 7): the torque law (38) and the adaptation run beside the motors every
# 1 ms physics substep (torque_loop at the robot), the kinematic part over the radio at
# 10 ms. baseline_comparison runs every controller single-rate at 10 ms, the only
# realization the baselines have; there the paper's law diverges at comm radius 4 m on
# most seeds. Same starts (the same seeds draw the same starts and masses), same radio.
# 1 controller x 3 comm radii x 2 loss rates x 30 seeds = 180 runs of 120 s.
name: paper_law_two_rate
scenario: ../scenarios/swap4.yaml
scenario_overrides: {duration_s: 120.0, torque_loop: {at: robot, period_s: 0.001}}
seeds:
  first: 0
  runs_per_cell: 30
draw:
  positions: {around_initial_m: 0.5}
  heading: {around_initial_rad: 0.3}
  physical: {mc: [25.0, 35.0], Ic: [12.5, 18.75]}
grid:
  controller: [do_backstepping]
  comm_radius_m: [4.0, 6.0, 8.0]
  radio_loss: [0.0, 0.1]
figures: {phase: [comm_radius_m, radio_loss]}
