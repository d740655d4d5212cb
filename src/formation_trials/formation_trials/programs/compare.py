"""``compare DIR DIR [...] --out OUT``: two or more runs side by side.

Each DIR is the output directory of ``run``, ``simulate`` or ``analyze``. OUT
receives ``comparison.png``, ``comparison.csv`` and ``comparison.md``
(:func:`formation_trials.compare.write_comparison`); the table is also printed.
Exit status 0, or 2 with one line naming a directory that is not a run's output.
"""

import argparse
import sys
from pathlib import Path

from formation_trials.compare import Run, RunError, write_comparison


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='compare', description='Two or more runs side by '
                                     'side: one figure and one table of their metrics.')
    parser.add_argument('runs', type=Path, nargs='+', help='output directories of runs')
    parser.add_argument('--out', type=Path, required=True, help='output directory')
    parser.add_argument('--labels', nargs='+', help='one label per run (default: directory names)')
    args = parser.parse_args(argv)
    if len(args.runs) < 2:
        print('compare: give two or more run directories', file=sys.stderr)
        return 2
    if args.labels and len(args.labels) != len(args.runs):
        print(f'compare: {len(args.labels)} labels for {len(args.runs)} runs', file=sys.stderr)
        return 2
    labels = args.labels or [None] * len(args.runs)
    try:
        runs = [Run(directory, label) for directory, label in zip(args.runs, labels)]
    except RunError as err:
        print(f'compare: {err}', file=sys.stderr)
        return 2
    print(write_comparison(runs, args.out), end='')
    print(f'compare: comparison.png, comparison.csv and comparison.md in {args.out}',
          file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
