"""``study SPEC --out DIR [--workers N] [--backend NAME] [--resume] [--distributed K]
[--live K]``: a seeded study.

Loads and validates the study file (:mod:`formation_studies.study_spec`), draws every
seed's start, runs every cell's seeds in the centralized simulation in parallel
(:mod:`formation_studies.runner`), then, with ``--distributed K`` and ``--live K``,
the first K seeds of every cell as lockstep and realtime trials, one at a time
(:mod:`formation_studies.trials`), and writes the tables, figures, failed runs and
``report.md`` (:mod:`formation_studies.report`). Exit status: 0 when every run
finished (whatever their outcomes), 2 for a study that cannot be run or a directory
that may not be written, 130 when interrupted (the finished runs are kept:
``--resume`` goes on).
"""

import argparse
import os
import platform
import sys

from formation_studies.draws import DrawError
from formation_studies.report import write_outputs
from formation_lab.fast_engine import ENGINES
from formation_studies.runner import JOURNAL, read_journal, run_tasks
from formation_studies.study_dir import StudyDirError, prepare_study_dir
from formation_studies.study_spec import StudyError, load_study
from formation_studies.tasks import build_tasks, factor_columns
from formation_studies.trials import TRIALS_JOURNAL, run_trials, trial_tasks


def _workers(text):
    value = int(text)
    if value == 0 or value < -1:
        raise argparse.ArgumentTypeError('a positive number of workers, or -1 for every core')
    return value


def _count(text):
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError('a number of seeds per cell, at least 0')
    return value


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='study', description='A seeded study of formation '
                                     'controllers on the centralized simulation.')
    parser.add_argument('spec', help='study YAML file')
    parser.add_argument('--out', required=True, help='output directory (new or empty)')
    parser.add_argument('--workers', type=_workers, default=-1,
                        help='parallel runs (default -1: every core)')
    parser.add_argument('--backend', default='loky',
                        help='joblib backend: loky (default), multiprocessing, threading, '
                             'dask, ray')
    parser.add_argument('--engine', choices=ENGINES, default='fast',
                        help='fast (default): the compiled centralized simulation; reference: '
                             'the one that drives the per-robot runtimes (same results, '
                             'about 10x slower)')
    parser.add_argument('--resume', action='store_true',
                        help='go on with the study in --out (same study file and scenario)')
    parser.add_argument('--distributed', type=_count, default=0, metavar='K',
                        help='also the first K seeds of every cell as lockstep trials')
    parser.add_argument('--live', type=_count, default=0, metavar='K',
                        help='also the first K seeds of every cell as realtime trials')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')
    args = parser.parse_args(argv)

    try:
        study = load_study(args.spec)
        tasks = build_tasks(study, args.engine)
        out = prepare_study_dir(args.out, study, args.resume)
    except (StudyError, StudyDirError, DrawError) as err:
        print(f'study: {err}', file=sys.stderr)
        return 2
    journal = out / JOURNAL
    wanted = {task['run_id'] for task in tasks}
    done = {row['run_id']: row for row in read_journal(journal) if row['run_id'] in wanted}
    todo = [task for task in tasks if task['run_id'] not in done]
    print(f'study: {study.name}: {len(tasks)} runs in {len(tasks) // study.runs_per_cell} '
          f'cells; {len(done)} already done, {len(todo)} to run', file=sys.stderr)
    try:
        rows = run_tasks(todo, journal, args.workers, args.backend, progress=not args.quiet)
    except KeyboardInterrupt:
        print(f'study: interrupted; the finished runs are in {journal}; run again with '
              '--resume to go on', file=sys.stderr)
        return 130
    modes = [(mode, trial_tasks(tasks, k)) for mode, k in
             (('lockstep', args.distributed), ('realtime', args.live)) if k]
    try:
        trials = run_trials(modes, out, out / TRIALS_JOURNAL,
                            progress=lambda line: print(line, file=sys.stderr)) if modes else []
    except KeyboardInterrupt:
        print(f'study: interrupted; the finished trials are in {out / TRIALS_JOURNAL}; run '
              'again with --resume to go on', file=sys.stderr)
        return 130
    machine = f'{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)'
    runs, summary = write_outputs(study, tasks, [*done.values(), *rows], factor_columns(study),
                                  out, machine, trials)
    print(f'study: {int(runs["success"].sum())} of {len(runs)} runs succeeded; report in '
          f'{out / "report.md"}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
