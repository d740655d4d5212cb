"""Speed of the distributed system (issue 3): prints figures, asserts nothing.

- lockstep: simulated seconds per wall second, 4 and 8 robots;
- realtime: achieved control rate and p50/p99 age of the neighbour information
  used, 4 and 8 robots.
Each trial is a real run of the trial runner (every node its own process).
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def trial(scenario, changes, mode, out):
    data = yaml.safe_load((ROOT / 'scenarios' / scenario).read_text())
    data.update(changes)
    path = out / 'scenario.yaml'
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data))
    # Realtime without the collision monitor: the system as its tables measured it.
    command = [sys.executable, '-m', 'formation_trials.programs.run', str(path), '--out',
               str(out / 'trial'), '--quiet'] + (
                   ['--realtime', '--no-collision-monitor'] if mode == 'realtime' else [])
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    metrics_file = out / 'trial' / 'metrics.json'
    if not metrics_file.exists():
        return None, done.stderr.strip().splitlines()[-1:] or ['no output']
    return json.loads(metrics_file.read_text()), done.returncode


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='trial time of each run')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print(f'lockstep, {args.seconds:g} s of trial at 10 ms:')
        for name, scenario, extra in (('4 robots', 'swap4.yaml', {}),
                                      ('8 robots', 'wedge8_figure_eight.yaml', {})):
            metrics, code = trial(scenario, {'duration_s': args.seconds, **extra}, 'lockstep',
                                  tmp / f'lock-{name[0]}')
            if metrics is None:
                print(f'  {name}: failed: {code}')
                continue
            wall = metrics['timing']['wall_time_s']
            print(f'  {name}: {metrics["duration_s"] / wall:.2f} simulated s per wall s '
                  f'({wall:.1f} s wall)')
        print(f'realtime, {args.seconds:g} s at 50 Hz (paper gains, torque loop at the robot, '
              'neighbour prediction):')
        realtime = {'duration_s': args.seconds, 'control_period_s': 0.02,
                    'torque_loop': {'at': 'robot', 'period_s': 0.001},
                    'neighbour_prediction': True}
        for name, scenario in (('4 robots', 'swap4_realtime.yaml'),
                               ('8 robots', 'wedge8_figure_eight.yaml')):
            metrics, code = trial(scenario, realtime, 'realtime', tmp / f'rt-{name[0]}')
            if metrics is None:
                print(f'  {name}: failed: {code}')
                continue
            timing = metrics['timing']
            rates = list(timing['control_rate_hz'].values())
            age = timing['neighbour_age_s']
            fmt = lambda v: 'n/a' if v is None else f'{v * 1e3:.1f} ms'
            print(f'  {name}: control rate {min(rates):.1f}-{max(rates):.1f} Hz (50 configured), '
                  f'neighbour age p50 {fmt(age["p50"])}, p99 {fmt(age["p99"])}; '
                  f'{"DIVERGED " + str(metrics["diverged"]) if metrics["diverged"] else "no divergence"}, '
                  f'collisions {metrics["collisions"]}')


if __name__ == '__main__':
    main()
