"""The delay margin of the robot-side torque loop in a turn: prints a table, asserts
nothing.

One robot of swap4_realtime (RobotPhysics, 1 ms substeps) under the loop
(FormationTorqueLoop) at period ``h``, holding the set point ``(v, w)``, each torque
computed on the state of ``d`` earlier (whole loop periods) and held over the period,
4 s; ``diverged`` is |w| > 60 rad/s or an integration that overflows, otherwise the
largest |v - alpha_v| + |w - alpha_w| over the last second. Gamma is the diagonal of
the update law's gain; the paper's is 2 (docs/real_robot.md, the delay margin).

    ./scripts/bench loop-margin
"""

import collections
from pathlib import Path
from types import SimpleNamespace

from formation_lab.scenario import load_scenario
from formation_loops.torque_loop import SET_POINT_BOUNDS, FormationTorqueLoop
from robot_sim_node.physics import PhysicsError, RobotPhysics

ROOT = Path(__file__).resolve().parents[1]
DURATION_S = 4.0
DIVERGED_W = 60.0


def tracking(spec, h, delay_steps, set_point, gamma):
    """What the loop does at period ``h`` [s] with its state ``delay_steps`` periods old."""
    v_ref, w_ref = set_point
    config = {'L_diag': [20.0, 20.0], 'gamma_diag': [gamma] * 6, 'theta_hat0': [0.0] * 6,
              'hold_s': 2 * DURATION_S,
              **{name: default for name, (default, _, _) in SET_POINT_BOUNDS.items()}}
    loop = FormationTorqueLoop(config, spec.physical.r, spec.physical.b, h)
    loop.set_command(0.0, (v_ref, w_ref, 0.0, 0.0, 0.0, 0.0, 0.0))
    plant = RobotPhysics(spec.physical, 0.0, 0.0, 0.0)
    history = collections.deque([(plant.v, plant.w, plant.state.phi)] * (delay_steps + 1),
                                maxlen=delay_steps + 1)
    substeps = max(1, round(h / 0.001))
    worst = 0.0
    for k in range(round(DURATION_S / h)):
        v, w, phi = history[0]
        torques = loop.torques(k * h, SimpleNamespace(v=v, w=w, phi=phi))
        try:
            plant.step(*torques, h, substeps)
        except PhysicsError:
            return 'diverged'
        if abs(plant.w) > DIVERGED_W:
            return 'diverged'
        history.append((plant.v, plant.w, plant.state.phi))
        if k * h > DURATION_S - 1.0:
            worst = max(worst, abs(plant.v - v_ref) + abs(plant.w - w_ref))
    return f'{worst:.2g}'


def main():
    spec = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml').robots[0]
    delays_ms = (0, 1, 2, 3, 4, 5, 6, 8, 10, 20)
    print('| loop period | set point (v, w) | Gamma | ' +
          ' | '.join(f'{d} ms' for d in delays_ms) + ' |')
    print('|---' * (3 + len(delays_ms)) + '|')
    for set_point in ((0.4, 4.0), (1.0, 6.0)):
        for h_ms in (5, 2, 1):
            for gamma in (2.0, 0.5, 1e-9):
                cells = [tracking(spec, h_ms / 1000, d // h_ms, set_point, gamma)
                         if d % h_ms == 0 else '' for d in delays_ms]
                print(f'| {h_ms} ms | {set_point} | {gamma:g} | ' + ' | '.join(cells) + ' |',
                      flush=True)


if __name__ == '__main__':
    main()
