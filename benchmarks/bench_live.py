"""Live safety of each realization of the law (issue 11): prints a table, asserts nothing.

Realtime trials, every node its own process, 50 Hz, the paper's gains (L = 20, no
torque limit), 40 s each: swap4 (``swap4_realtime``) and the sparse five-robot
circle (``sparse5_circle``, robots starting out of each other's range), each
realized

- with the torque loop beside the robot and neighbour prediction (the shipped
  realtime realization),
- with the single-rate law (the torque computed every 20 ms in the controller and
  held, neighbours used as they are),

and, for swap4, the old workaround (single-rate, L = 2, 40 N m limits) as a
comparison row. Each row is ``--runs`` trials (default 10), every second one with a
busy process beside it (``python3 -c 'while True: pass'``, killed after the
trial). Per run: collision, divergence, minimum clearance, final position error;
per row, how many runs were safe.

    ./scripts/bench live [--runs 10] [--seconds 40] [--only swap4|sparse5]

``--starved`` measures instead what a machine short of CPU does to the shipped
realization (issue 24): swap4 and sparse5, torque loop at the robot with
prediction, the collision monitor and the robots' own stops on, each ``--runs``
times quiet, beside 1 and 3 busy processes, and with the whole trial pinned to
core 0 beside 2 (``taskset -c 0``). Per run: exit status, achieved control rates,
worst lateness, collision samples, stops, and the runner's "could not keep real
time" line; per condition, a line of the table.

    ./scripts/bench live --starved [--runs 3] [--seconds 12]
"""

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
ROBOT_LOOP = {'torque_loop': {'at': 'robot', 'period_s': 0.001}, 'neighbour_prediction': True}
SINGLE_RATE = {'torque_loop': {'at': 'controller'}, 'neighbour_prediction': False}
#: (case, label, scenario file, changes)
ROWS = (
    ('swap4', 'robot loop + prediction', 'swap4_realtime', ROBOT_LOOP),
    ('swap4', 'single-rate', 'swap4_realtime', SINGLE_RATE),
    ('swap4', 'single-rate L=2, 40 N m', 'swap4_realtime_workaround', {}),
    ('sparse5', 'robot loop + prediction', 'sparse5_circle', ROBOT_LOOP),
    ('sparse5', 'single-rate', 'sparse5_circle', SINGLE_RATE),
)
BUSY = [sys.executable, '-c', 'while True: pass']


def scenario_file(directory, name, seconds, changes):
    """``scenarios/<name>.yaml`` at 50 Hz for ``seconds``, with ``changes``, in ``directory``."""
    data = yaml.safe_load((ROOT / 'scenarios' / f'{name}.yaml').read_text())
    data.update(duration_s=seconds, control_period_s=0.02, **changes)
    path = Path(directory) / f'{name}.yaml'
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data))
    return path


def live_run(scenario, out, busy):
    """One realtime trial; ``(metrics or None, last stderr line)``."""
    neighbour = subprocess.Popen(BUSY) if busy else None
    try:
        # The law's own live safety: without the collision monitor, which would stop
        # the robots before the collision this measures.
        done = subprocess.run([sys.executable, '-m', 'formation_trials.programs.run', str(scenario),
                               '--out', str(out), '--realtime', '--quiet', '--no-bag',
                               '--no-collision-monitor'],
                              capture_output=True, text=True, check=False)
    finally:
        if neighbour is not None:
            neighbour.send_signal(signal.SIGKILL)
            neighbour.wait()
    metrics_file = out / 'metrics.json'
    last = (done.stderr.strip().splitlines() or ['no output'])[-1]
    if not metrics_file.exists():
        return None, last
    return json.loads(metrics_file.read_text()), last


#: (label, busy processes, pinned to core 0)
STARVED_CONDITIONS = (('quiet', 0, False), ('1 busy', 1, False), ('3 busy', 3, False),
                      ('core 0, 2 busy', 2, True))


def starved_run(scenario, out, busy, pinned):
    """One realtime trial with ``busy`` busy processes beside it (all on core 0 when
    ``pinned``); ``(exit status, metrics or None, provenance or None, starved line)``."""
    pin = ['taskset', '-c', '0'] if pinned else []
    neighbours = [subprocess.Popen([*pin, *BUSY]) for _ in range(busy)]
    try:
        done = subprocess.run([*pin, sys.executable, '-m', 'formation_trials.programs.run',
                               str(scenario), '--out', str(out), '--realtime', '--quiet',
                               '--no-bag'], capture_output=True, text=True, check=False)
    finally:
        for neighbour in neighbours:
            neighbour.send_signal(signal.SIGKILL)
            neighbour.wait()
    said = next((line for line in done.stderr.splitlines() if 'could not keep real time' in line),
                None)
    read = [json.loads(path.read_text()) if path.exists() else None
            for path in (out / 'metrics.json', out / 'provenance.json')]
    return done.returncode, *read, said


def starved_table(args, tmp):
    """The --starved measurement; prints a line per run and the table."""
    table = []
    for case, name in (('swap4', 'swap4_realtime'), ('sparse5', 'sparse5_circle')):
        if args.only not in (None, case):
            continue
        scenario = scenario_file(tmp / case, name, args.seconds, ROBOT_LOOP)
        for label, busy, pinned in STARVED_CONDITIONS:
            print(f'{case}, {label} ({args.runs} runs of {args.seconds:g} s):', flush=True)
            runs = []
            for run in range(args.runs):
                status, metrics, provenance, said = starved_run(
                    scenario, tmp / f'{case}-{label}-{run}'.replace(' ', '_'), busy, pinned)
                timing = (metrics or {}).get('timing', {})
                rates = list(timing.get('control_rate_hz', {}).values()) or [0.0]
                worst = timing.get('worst_lateness') or {}
                stops = [f'{key} ({why})' for key, why in
                         sorted((provenance or {}).get('safety_stops', {}).items())]
                collisions = (metrics or {}).get('collisions', 0)
                runs.append((status, collisions, min(rates)))
                final = (metrics or {}).get('final_position_error_m')
                print(f'  run {run + 1}: exit {status}, collisions {collisions}, final error '
                      f'{_fmt(final)}, rate '
                      f'{min(rates):.1f}-{max(rates):.1f} Hz, worst lateness '
                      f'{worst.get("seconds", 0.0):.3f} s ({worst.get("node", "-")}), stops '
                      f'{", ".join(stops) or "none"}' + (f'\n    {said}' if said else ''),
                      flush=True)
            table.append((case, label, runs))
    print(f'\nstarved live, 50 Hz, torque loop at the robot + prediction, {args.seconds:g} s per run:')
    print(f'  {"case":<8} {"condition":<16} {"exit 0":>6} {"exit 4":>6} {"exit 1":>6} '
          f'{"other":>5} {"collided":>8} {"lowest rate":>11}')
    for case, label, runs in table:
        count = {code: sum(status == code for status, _, _ in runs) for code in (0, 4, 1)}
        other = len(runs) - sum(count.values())
        collided = sum(collisions > 0 for _, collisions, _ in runs)
        lowest = min(rate for _, _, rate in runs)
        print(f'  {case:<8} {label:<16} {count[0]:>6} {count[4]:>6} {count[1]:>6} {other:>5} '
              f'{collided:>8} {lowest:>8.1f} Hz')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=None,
                        help='trials per row (default 10; --starved: 3)')
    parser.add_argument('--seconds', type=float, default=None,
                        help='trial time of each run [s] (default 40; --starved: 12)')
    parser.add_argument('--only', choices=('swap4', 'sparse5'), help='one case only')
    parser.add_argument('--starved', action='store_true',
                        help='the starved-machine table instead (see the module docstring)')
    args = parser.parse_args()
    if args.starved:
        args.runs = args.runs or 3
        args.seconds = args.seconds or 12.0
        with tempfile.TemporaryDirectory() as tmp:
            starved_table(args, Path(tmp))
        return
    args.runs = args.runs or 10
    args.seconds = args.seconds or 40.0
    rows = [row for row in ROWS if args.only in (None, row[0])]
    summary = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n_row, (case, label, name, changes) in enumerate(rows):
            scenario = scenario_file(tmp / f'row{n_row}', name, args.seconds, changes)
            print(f'{case}, {label} ({args.runs} runs of {args.seconds:g} s, busy process '
                  f'beside every second one):', flush=True)
            results = []
            for run in range(args.runs):
                busy = run % 2 == 1
                start = time.monotonic()
                metrics, last = live_run(scenario, tmp / f'row{n_row}-run{run}', busy)
                wall = time.monotonic() - start
                tag = 'busy ' if busy else 'quiet'
                if metrics is None:
                    print(f'  run {run + 1:2d} {tag}: FAILED to produce metrics: {last}',
                          flush=True)
                    results.append(None)
                    continue
                results.append(metrics)
                diverged = metrics['diverged']
                state = (f'DIVERGED at {diverged["t_s"]:.2f} s (robot {diverged["robot"]})'
                         if diverged else 'no divergence')
                rates = metrics['timing']['control_rate_hz'].values()
                print(f'  run {run + 1:2d} {tag}: collisions {metrics["collisions"]:3d}  '
                      f'{state:<30}  min clearance {_fmt(metrics["min_clearance_m"])}  '
                      f'final error {_fmt(metrics["final_position_error_m"])}  rate '
                      f'{min(rates):.1f}-{max(rates):.1f} Hz  ({wall:.0f} s wall)', flush=True)
            summary.append((case, label, results))
    print(f'\nlive, 50 Hz, paper gains unless said, {args.seconds:g} s per run:')
    print(f'  {"case":<8} {"realization":<25} {"safe":>6} {"collided":>8} {"diverged":>8} '
          f'{"min clearance":>13} {"final error (median, max)":>26}')
    for case, label, results in summary:
        done = [m for m in results if m is not None]
        safe = sum(m['collisions'] == 0 and not m['diverged'] for m in done)
        collided = sum(m['collisions'] > 0 for m in done)
        diverged = sum(bool(m['diverged']) for m in done)
        clearances = [m['min_clearance_m'] for m in done if m['min_clearance_m'] is not None]
        finals = sorted(m['final_position_error_m'] for m in done
                        if not m['diverged'] and m['final_position_error_m'] is not None)
        final = (f'{finals[len(finals) // 2]:.3f} m, {finals[-1]:.3f} m' if finals else '-')
        print(f'  {case:<8} {label:<25} {safe:>3}/{len(results):<2} {collided:>8} {diverged:>8} '
              f'{_fmt(min(clearances) if clearances else None):>13} {final:>26}')


def _fmt(value):
    return '-' if value is None else f'{value:.3f} m'


if __name__ == '__main__':
    main()
