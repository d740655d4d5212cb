# The paper's law against two baselines on the four-robot crossing (swap4: each robot
# starts in the slot diagonally across the formation from its own), over the radio:
# 3 controllers x 3 communication radii x 2 loss rates x 30 seeds = 540 runs of 120 s
# at 100 Hz (the law needs about 100 s on the crossing; at 50 Hz the single-rate law
# diverged within 3 s on seed 0 with the drawn masses, so the study keeps swap4's
# 10 ms: the physics' 1 ms substeps, not the control period, set the cost of a run).
# A seed moves each robot's start within 0.5 m of swap4's and turns it by up to
# 0.3 rad, and draws each robot's true platform mass and inertia (which no controller
# knows; the adaptive law estimates them). The damping stays d11 = d22 = 5, where the
# paper's Lyapunov function phi_II applies. The same seed draws the same start and the
# same loss pattern for every controller and radio. docs/studies.md explains the file.
name: baseline_comparison
scenario: ../scenarios/swap4.yaml
scenario_overrides: {duration_s: 120.0}
seeds:
  first: 0
  runs_per_cell: 30
draw:
  positions: {around_initial_m: 0.5}
  heading: {around_initial_rad: 0.3}
  physical: {mc: [25.0, 35.0], Ic: [12.5, 18.75]}
grid:
  controller: [do_backstepping, barrier_qp, potential_field]
  comm_radius_m: [4.0, 6.0, 8.0]
  radio_loss: [0.0, 0.1]
figures: {phase: [comm_radius_m, radio_loss]}
