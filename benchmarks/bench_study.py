"""The fast study engine against the reference engine, side by side.

The shipped comparison study (studies/baseline_comparison.yaml: 3 controllers x 3
radii x 2 loss rates, 120 s runs at 100 Hz) cut to its first 2 seeds a cell, 36
runs, through the study runner on both engines (same workers, same tasks); then
the four-robot crossing cut to 60 s through the fast engine alone, the figure the
fast engine was asked for. Prints runs per minute of each, and as its last line
``ratio: <fast / reference>``. The fast engine is compiled (or loaded from numba's
cache) before the clock starts; what that took is printed too. Asserts nothing.

    ./scripts/bench study [--workers 2] [--runs-60s 120]
"""

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

from formation_lab.fast_engine import compiled_run
from formation_studies.runner import run_tasks
from formation_studies.study_spec import load_study
from formation_studies.tasks import build_tasks

STUDY = Path(__file__).resolve().parents[1] / 'studies' / 'baseline_comparison.yaml'


def timed_study(tasks, workers, folder, name):
    """Wall time [s] of ``tasks`` through the study runner, and their rows."""
    start = time.perf_counter()
    rows = run_tasks(tasks, os.path.join(folder, f'{name}.jsonl'), workers, progress=False)
    return time.perf_counter() - start, rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--workers', type=int, default=2, help='parallel runs (default 2)')
    parser.add_argument('--runs-60s', type=int, default=120,
                        help='four-robot 60 s runs through the fast engine (default 120)')
    args = parser.parse_args(argv)

    start = time.perf_counter()
    compiled_run()
    print(f'fast engine compiled or loaded in {time.perf_counter() - start:.1f} s '
          '(once per tree and machine: numba caches it)')

    study = dataclasses.replace(load_study(STUDY), runs_per_cell=2)
    per_minute = {}
    with tempfile.TemporaryDirectory() as folder:
        outcomes = {}
        for engine in ('reference', 'fast'):
            tasks = build_tasks(study, engine)
            wall, rows = timed_study(tasks, args.workers, folder, engine)
            per_minute[engine] = 60.0 * len(tasks) / wall
            outcomes[engine] = {row['run_id']: (row['success'], row['collided'], row['diverged'])
                                for row in rows}
            print(f'{engine:>9}: {len(tasks)} runs of {study.base["duration_s"]:g} s in '
                  f'{wall:.1f} s on {args.workers} workers: {per_minute[engine]:.1f} runs/min')
        same = sum(outcomes['fast'][key] == outcomes['reference'][key] for key in outcomes['fast'])
        print(f'same success, collision and divergence outcome: {same} of {len(outcomes["fast"])}')

        short = dataclasses.replace(
            study, runs_per_cell=max(1, -(-args.runs_60s // 18)),
            base={**study.base, 'duration_s': 60.0})
        tasks = build_tasks(short, 'fast')[:args.runs_60s]
        wall, _ = timed_study(tasks, args.workers, folder, 'fast60')
        print(f'     fast: {len(tasks)} four-robot runs of 60 s in {wall:.1f} s: '
              f'{60.0 * len(tasks) / wall:.0f} runs/min')
    print(f'ratio: {per_minute["fast"] / per_minute["reference"]:.1f}')


if __name__ == '__main__':
    main()
