"""The formation under a degraded radio (issue 5): prints figures, asserts nothing.

For loss 0/5/10/20 % per link and period and delay 0/20/50 ms, both modes:

- lockstep: the 4-robot swap (10 ms, 150 s) through the range relay's link model,
  run by the centralized simulation, which equals a lockstep trial through the real
  relay bit for bit (tests/test_distributed.py checks this for 10 % and 50 ms);
- realtime: real trials of ``swap4_realtime`` (50 Hz, 40 s, every node its own
  process), whose error is still about a metre at the end, so their column is the
  final error rather than a convergence time.

Each row gives the minimum clearance (closest approach of two safety circles) and
the convergence time (or final error).
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from formation_lab.metrics import compute_metrics
from formation_lab.scenario import load_scenario
from formation_lab.simulation import make_radio, simulate

ROOT = Path(__file__).resolve().parents[1]
LOSSES = (0.0, 0.05, 0.1, 0.2)
DELAYS = (0.0, 0.02, 0.05)


def _fmt(value, unit):
    return 'none' if value is None else f'{value:.2f} {unit}'


def lockstep(seed):
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4.yaml')
    print('lockstep (swap4, 10 ms, 150 s; link model of the relay):')
    print('  loss  delay    min clearance  convergence   wall')
    for loss in LOSSES:
        for delay in DELAYS:
            start = time.perf_counter()
            trace = simulate(scenario, radio=make_radio(scenario, delay, loss, seed))
            m = compute_metrics(trace)
            state = ' DIVERGED' if m['diverged'] else (' COLLIDED' if m['collisions'] else '')
            print(f'  {loss:4.0%}  {delay * 1e3:3.0f} ms  {_fmt(m["min_clearance_m"], "m"):>13}  '
                  f'{_fmt(m["convergence_time_s"], "s"):>11}  {time.perf_counter() - start:5.1f} s'
                  f'{state}', flush=True)


def realtime(seed, tmp):
    print('realtime (swap4_realtime, 50 Hz, 40 s; real processes):')
    print('  loss  delay    min clearance  final error  achieved rate')
    for loss in LOSSES:
        for delay in DELAYS:
            out = tmp / f'rt-{loss}-{delay}'
            command = [sys.executable, '-m', 'formation_trials.programs.run',
                       str(ROOT / 'scenarios' / 'swap4_realtime.yaml'), '--out', str(out),
                       '--realtime', '--quiet', '--loss', str(loss), '--delay-s', str(delay),
                       '--seed', str(seed),
                       # What the law does with the radio, unstopped, as in the tables.
                       '--no-collision-monitor']
            done = subprocess.run(command, capture_output=True, text=True, check=False)
            if not (out / 'metrics.json').exists():
                print(f'  {loss:4.0%}  {delay * 1e3:3.0f} ms  failed: '
                      f'{(done.stderr.strip().splitlines() or ["no output"])[-1]}', flush=True)
                continue
            m = json.loads((out / 'metrics.json').read_text())
            rates = m['timing']['control_rate_hz'].values()
            state = ' DIVERGED' if m['diverged'] else (' COLLIDED' if m['collisions'] else '')
            print(f'  {loss:4.0%}  {delay * 1e3:3.0f} ms  {_fmt(m["min_clearance_m"], "m"):>13}  '
                  f'{_fmt(m["final_position_error_m"], "m"):>11}  '
                  f'{min(rates):.1f}-{max(rates):.1f} Hz{state}', flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=1, help='seed of the loss draws')
    parser.add_argument('--mode', choices=('both', 'lockstep', 'realtime'), default='both')
    args = parser.parse_args()
    if args.mode in ('both', 'lockstep'):
        lockstep(args.seed)
    if args.mode in ('both', 'realtime'):
        with tempfile.TemporaryDirectory() as tmp:
            realtime(args.seed, Path(tmp))


if __name__ == '__main__':
    main()
