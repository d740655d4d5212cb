"""``simulate SCENARIO --out DIR``: the centralized simulation of one scenario.

Writes ``metrics.json``, ``samples.csv``, the PNG plots, a copy of the scenario and
``provenance.json`` to DIR (the rules of :mod:`formation_trials.run_dirs`: a new or
empty DIR, ``--force`` to replace a previous run, a fresh timestamped directory
without ``--out``). Exit status: 0 for a trial without collision or
divergence, 1 when it collided or diverged (the outputs are still written, up to
where it stopped; :func:`formation_trials.exit_status.exit_status` decides, and
``provenance.json`` holds it as ``exit_status``), 2 for a scenario that cannot be run or an output directory that
may not be written.
"""

import argparse
import sys
import time
from pathlib import Path

from formation_trials.exit_status import TrialOutcome, exit_status
from formation_trials.outputs import trial_metrics, write_provenance, write_trial_outputs
from formation_trials.run_dirs import (MARKER, RunDirError, add_run_dir_arguments,
                                       prepare_run_dir)
from formation_lab.scenario import ScenarioError, load_scenario
from formation_lab.simulation import make_radio, simulate
from formation_network.radio import RadioError


def _seconds(value):
    return 'never' if value is None else f'{value:.2f} s'


def _clearance(value):
    # A robot alone has no pair, so no clearance.
    return 'none (one robot)' if value is None else f'{value:.3f} m'


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(
        prog='simulate', description='Centralized simulation of a formation scenario.')
    parser.add_argument('scenario', type=Path, help='scenario YAML file')
    add_run_dir_arguments(parser)
    parser.add_argument('--delay-s', type=float, default=0.0,
                        help='radio delay of every link [s], rounded to whole periods')
    parser.add_argument('--loss', type=float, default=0.0, help='radio loss probability per link')
    parser.add_argument('--seed', type=int, default=0, help='seed of the radio loss draws')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')
    args = parser.parse_args(argv)

    try:
        scenario = load_scenario(args.scenario)
        radio = make_radio(scenario, args.delay_s, args.loss, args.seed)
        out = prepare_run_dir(args.out, scenario_name=scenario.name, root=Path('out'),
                              force=args.force)
    except (ScenarioError, RadioError, RunDirError) as err:
        print(f'simulate: {err}', file=sys.stderr)
        return 2
    command_line = [parser.prog, *(sys.argv[1:] if argv is None else argv)]
    relay = {'delay_s': args.delay_s, 'loss_probability': args.loss, 'seed': args.seed}
    write_provenance(out / MARKER, command_line=command_line, mode='centralized',
                     extra={'relay': relay, 'finished': False})

    def progress(t, clearance, error):
        print(f'  t = {t:7.1f} s   min clearance {clearance:7.3f} m   '
              f'max tracking error {error:7.3f} m', file=sys.stderr, flush=True)

    print(f'simulate: {scenario.name}: {len(scenario.robots)} robots, {scenario.duration_s:g} s '
          f'at {scenario.control_period_s * 1e3:g} ms', file=sys.stderr)
    start = time.perf_counter()
    trace = simulate(scenario, progress=None if args.quiet else progress, radio=radio)
    wall = time.perf_counter() - start
    metrics = trial_metrics(trace)
    status = exit_status(TrialOutcome(diverged=metrics['diverged'] or None,
                                      collisions=metrics['collisions']))
    write_trial_outputs(trace, metrics, args.scenario, out, command_line=command_line,
                        mode='centralized', extra={'wall_time_s': wall, 'relay': relay,
                                                   'finished': True, 'exit_status': status})
    print(f'simulate: {trace.t[-1]:.1f} s simulated in {wall:.1f} s wall; '
          f'min clearance {_clearance(metrics["min_clearance_m"])}, '
          f'final position error {metrics["final_position_error_m"]:.3g} m, '
          f'convergence time {_seconds(metrics["convergence_time_s"])}', file=sys.stderr)
    print(f'simulate: metrics, samples and plots in {out}', file=sys.stderr)
    if metrics['diverged']:
        print(f'simulate: DIVERGED: {metrics["diverged"]}', file=sys.stderr)
    if metrics['collisions']:
        print(f'simulate: {metrics["collisions"]} COLLISION samples', file=sys.stderr)
    return status


if __name__ == '__main__':
    sys.exit(main())
