# The paper's law against two baselines on the four-robot crossing (swap4: each robot
# starts in the slot diagonally across the formation from its own), over the radio:
# 3 controllers x 3 communication radii x 2 loss rates x 30 seeds = 540 runs of 120 s
# at 50 Hz (swap4_50hz: the law needs about 106 s on the unperturbed crossing, and a
# 120 s run at 20 ms costs what a 60 s run at 10 ms does).
# A seed moves each robot's start within 0.5 m of swap4's and turns it by up to
# 0.3 rad, and draws each robot's true platform mass and inertia (which no controller
# knows; the adaptive law estimates them). The damping stays d11 = d22 = 5, where the
# paper's Lyapunov function phi_II applies: with d11 != d22 drawn in [4, 6] the law
# diverged at 50 Hz within 2.2 s on seed 0 (docs/studies.md). The same seed draws the same start and the
# same loss pattern for every controller and radio. docs/studies.md explains the file.
name: baseline_comparison
scenario: ../scenarios/swap4_50hz.yaml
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
