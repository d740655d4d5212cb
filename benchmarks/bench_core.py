"""Speed of the math core (issue 2): prints figures, asserts nothing.

- one robot's full control update (both phases, exact derivatives) vs the number
  of neighbours in range;
- the centralized simulation of the 4-robot swap, 80 s of trial time.
"""

import argparse
import math
import statistics
import time
from pathlib import Path

import yaml

from formation_controller.bump import Bump
from formation_controller.law import (
    ControllerGains, NeighbourState, RobotController, RobotState, local_terms)
from formation_lab.scenario import parse_scenario
from formation_lab.simulation import simulate
from reference_generator.trajectories import Circle

ROOT = Path(__file__).resolve().parents[1]


def neighbourhood(n):
    """Robot 0 at the origin and ``n`` neighbours on a ring inside the bump band."""
    gains = ControllerGains(k0=0.9, k_phi=1.0, L_diag=(20.0, 20.0), gamma_diag=(2.0,) * 6, p=3)
    bump = Bump(gains.p)
    ref = Circle(center=(0.0, 0.0), radius=15.0, speed=0.5).sample(3.0)
    states = [RobotState(3.0 * math.cos(2 * math.pi * k / n), 3.0 * math.sin(2 * math.pi * k / n),
                         0.1 * k, 0.4, 0.05) for k in range(n)]
    me = RobotState(0.0, 0.0, 0.3, 0.5, 0.1)
    nbrs = [NeighbourState(k + 2, s.x, s.y, s.phi, s.v, s.w, 2.0, 5.0) for k, s in enumerate(states)]
    # The neighbours' phase-1 terms, as they would arrive over the radio.
    terms = [local_terms(k + 2, (0.0, 0.0), gains, bump, s, ref, [], None).shared
             for k, s in enumerate(states)]
    return RobotController(1, (0.0, 0.0), gains, 0.15, 0.75, (0.0,) * 6), me, ref, nbrs, terms


def bench_update(n, repeats):
    ctrl, me, ref, nbrs, terms = neighbourhood(n)
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        local = ctrl.phase1(me, ref, nbrs)
        ctrl.phase2(local, terms, 0.01)
        samples.append(time.perf_counter() - start)
    samples.sort()
    return statistics.median(samples), samples[int(0.95 * len(samples))]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=2000)
    parser.add_argument('--sim-seconds', type=float, default=80.0)
    args = parser.parse_args()

    print('one robot, full control update (phase 1 + phase 2):')
    print(f'  {"neighbours":>10}  {"median [ms]":>11}  {"p95 [ms]":>8}')
    for n in (0, 1, 2, 4, 8, 16, 30):
        median, p95 = bench_update(n, args.repeats)
        print(f'  {n:>10}  {median * 1e3:>11.3f}  {p95 * 1e3:>8.3f}')

    data = yaml.safe_load((ROOT / 'scenarios' / 'swap4.yaml').read_text())
    data['duration_s'] = args.sim_seconds
    scenario = parse_scenario(data)
    start = time.perf_counter()
    simulate(scenario)
    wall = time.perf_counter() - start
    print(f'centralized swap4, {args.sim_seconds:g} s of trial at {scenario.control_period_s * 1e3:g} ms: '
          f'{wall:.1f} s wall ({args.sim_seconds / wall:.1f} simulated s per wall s)')


if __name__ == '__main__':
    main()
