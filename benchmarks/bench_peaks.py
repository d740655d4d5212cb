"""What the paper's law commands at most in the shipped scenarios (issue 13): the
figures the defaults of the bounds rest on (docs/faults.md). Prints a table, asserts
nothing.

For every scenario of ``scenarios/``, run by the centralized simulation as shipped and
with the torque loop at the robot (``torque_loop: {at: robot, period_s: 0.001}``,
unless the scenario has it already): the largest wheel torque |tau| of the trace (a
period's commanded torque; with the loop at the robot, its torque at the period's
start), when it came and the largest after the first second, the largest torque of
any substep of the loop at the robot, and the largest |value| of each field of the
kinematic command the loop was sent. The default sanity bound
(``formation_robot.command_guard.TORQUE_SANITY_BOUND_NM``) and the default bounds of a
command (``formation_loops.torque_loop.SET_POINT_BOUNDS``) are printed beside.

    ./scripts/bench peaks [--scenarios swap4 sparse5_circle]   (about 4 minutes for all)
"""

import argparse
import time
from pathlib import Path

import numpy as np

from formation_common.bounded_yaml import read_yaml_file
from formation_lab import simulation
from formation_loops.torque_loop import SET_POINT_BOUNDS, FormationTorqueLoop
from formation_lab.scenario import parse_scenario
from formation_robot.command_guard import TORQUE_SANITY_BOUND_NM

ROOT = Path(__file__).resolve().parents[1]
AT_ROBOT = {'at': 'robot', 'period_s': 0.001}


class RecordingLoop(FormationTorqueLoop):
    """The loop at the robot, noting the largest |value| of each command field it is
    sent and the largest torque of any of its substeps (class-wide, reset per run)."""

    command_peaks = None
    torque_peak = 0.0

    def set_command(self, t, values):
        RecordingLoop.command_peaks = np.maximum(RecordingLoop.command_peaks, np.abs(values))
        super().set_command(t, values)

    def torques(self, t, state):
        out = super().torques(t, state)
        RecordingLoop.torque_peak = max(RecordingLoop.torque_peak, *map(abs, out))
        return out


def peaks(name, at_robot):
    """The figures of one run: a dict, or None when the scenario has no such run."""
    data = read_yaml_file(ROOT / 'scenarios' / f'{name}.yaml')
    if at_robot:
        if data.get('torque_loop', {}).get('at') == 'robot':
            return None
        data['torque_loop'] = AT_ROBOT
    scenario = parse_scenario(data)
    RecordingLoop.command_peaks = np.zeros(len(FormationTorqueLoop.COMMAND_FIELDS))
    RecordingLoop.torque_peak = 0.0
    start = time.monotonic()
    trace = simulation.simulate(scenario)
    tau = np.abs(trace.torque)
    k = np.unravel_index(np.argmax(tau), tau.shape)
    out = {'scenario': name, 'loop': 'robot' if scenario.torque_loop.at_robot else 'controller',
           'peak': tau.max(), 'at': trace.t[k[0]], 'robot': trace.robot_ids[k[1]],
           'after_1s': tau[trace.t >= 1.0].max(), 'diverged': trace.diverged,
           'wall': time.monotonic() - start}
    if scenario.torque_loop.at_robot:
        out['substep_peak'] = RecordingLoop.torque_peak
        out['command'] = dict(zip(FormationTorqueLoop.COMMAND_FIELDS,
                                  RecordingLoop.command_peaks))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenarios', nargs='+',
                        default=sorted(p.stem for p in (ROOT / 'scenarios').glob('*.yaml')))
    args = parser.parse_args()
    # The simulation builds its loops by this name: the recording one takes their place.
    simulation.FormationTorqueLoop = RecordingLoop
    fields = FormationTorqueLoop.COMMAND_FIELDS
    print(f'sanity bound {TORQUE_SANITY_BOUND_NM:g} N m; command bounds '
          + ', '.join(f'{name} {default:g}' for name, (default, _, _) in SET_POINT_BOUNDS.items()))
    print('| scenario | torque loop | peak abs(tau) [N m] | at t [s] (robot) | after 1 s | '
          'substep peak | ' + ' | '.join(fields) + ' | diverged | wall [s] |')
    print('|---' * (8 + len(fields)) + '|')
    for name in args.scenarios:
        for at_robot in (False, True):
            row = peaks(name, at_robot)
            if row is None:
                continue
            command = row.get('command')
            print(f"| {row['scenario']} | {row['loop']} | {row['peak']:.1f} | "
                  f"{row['at']:.2f} ({row['robot']}) | {row['after_1s']:.1f} | "
                  + (f"{row['substep_peak']:.1f} | " if command else '- | ')
                  + ' | '.join(f'{command[f]:.3g}' if command else '-' for f in fields)
                  + f" | {row['diverged'] or 'no'} | {row['wall']:.0f} |", flush=True)


if __name__ == '__main__':
    main()
