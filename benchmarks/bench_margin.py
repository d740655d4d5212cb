"""The delay margin of each realization of the law (issue 11): prints a table, asserts
nothing.

For swap4 and sparse5_circle at 20 ms and 50 ms control periods, and for each
realization (the torque loop at the controller, the single-rate law, or beside the
robot at 1 ms; neighbour prediction off or on), the largest delay of every radio link
(the centralized simulation's ``--delay-s``, which equals a lockstep trial through the
relay bit for bit) that the run survives: no divergence and no collision over
``--duration-s`` of trial time. Delays are whole control periods; the largest is found
by bisection between 0 and ``--max-delay-s``, which assumes that a run surviving some
delay survives every shorter one (the table gives, beside it, the clearance at that
delay, and ``fails at 0`` or ``>= max`` at the ends).

    ./scripts/bench margin [--duration-s 60] [--max-delay-s 0.5] [--jobs 2]
"""

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

from formation_lab.metrics import compute_metrics
from formation_lab.scenario import parse_scenario
from formation_lab.simulation import make_radio, simulate

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ('swap4', 'sparse5_circle')
PERIODS = (0.02, 0.05)
#: (label, torque_loop.at, neighbour_prediction)
REALIZATIONS = (('single-rate', 'controller', False),
                ('single-rate + prediction', 'controller', True),
                ('robot loop', 'robot', False), ('robot loop + prediction', 'robot', True))


def scenario_for(name, period, at, prediction, duration):
    """``name`` at control ``period`` [s], run for ``duration`` [s], in one realization."""
    data = yaml.safe_load((ROOT / 'scenarios' / f'{name}.yaml').read_text())
    data.update(control_period_s=period, duration_s=duration, sample_period_s=0.1,
                torque_loop={'at': at, 'period_s': 0.001}, neighbour_prediction=prediction)
    return parse_scenario(data)


def survives(scenario, periods):
    """``(survived, min clearance [m])`` with every link ``periods`` control periods late."""
    radio = make_radio(scenario, delay_s=periods * scenario.control_period_s)
    metrics = compute_metrics(simulate(scenario, radio=radio))
    return (not metrics['diverged'] and metrics['collisions'] == 0,
            metrics['min_clearance_m'])


def margin(cell):
    """The largest delay (whole periods) one ``cell`` survives, by bisection."""
    name, period, (label, at, prediction), duration, max_delay = cell
    start = time.perf_counter()
    scenario = scenario_for(name, period, at, prediction, duration)
    top = int(max_delay / period + 1e-9)
    ok, clearance = survives(scenario, 0)
    if not ok:
        return cell, None, None, 'fails at 0', time.perf_counter() - start
    ok_top, clear_top = survives(scenario, top)
    if ok_top:
        return cell, top, clear_top, '>= max', time.perf_counter() - start
    good, bad = 0, top
    while bad - good > 1:
        middle = (good + bad) // 2
        ok, clear_middle = survives(scenario, middle)
        if ok:
            good, clearance = middle, clear_middle
        else:
            bad = middle
    return cell, good, clearance, f'fails at {bad * period * 1e3:.0f} ms', \
        time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration-s', type=float, default=60.0,
                        help='trial time of each run [s] (default 60)')
    parser.add_argument('--max-delay-s', type=float, default=0.5,
                        help='largest delay tried [s] (default 0.5)')
    parser.add_argument('--jobs', type=int, default=1, help='runs in parallel (default 1)')
    parser.add_argument('--scenario', choices=SCENARIOS, action='append',
                        help='only these scenarios (repeatable; default both)')
    args = parser.parse_args()
    cells = [(name, period, realization, args.duration_s, args.max_delay_s)
             for name in (args.scenario or SCENARIOS) for period in PERIODS
             for realization in REALIZATIONS]
    print(f'largest neighbour delay survived (centralized simulation, every link; '
          f'{args.duration_s:g} s per run, bisection over whole periods up to '
          f'{args.max_delay_s:g} s):')
    print(f'  {"scenario":<15} {"period":>6}  {"realization":<25} {"margin":>8}  '
          f'{"clearance":>9}  {"note":<14} {"wall":>6}')
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for cell, good, clearance, note, wall in pool.map(margin, cells):
            name, period, (label, _, _), _, _ = cell
            shown = '-' if good is None else f'{good * period * 1e3:.0f} ms'
            clear = '-' if clearance is None else f'{clearance:.3f} m'
            print(f'  {name:<15} {period * 1e3:4.0f} ms  {label:<25} {shown:>8}  {clear:>9}  '
                  f'{note:<14} {wall:5.0f} s', flush=True)


if __name__ == '__main__':
    main()
