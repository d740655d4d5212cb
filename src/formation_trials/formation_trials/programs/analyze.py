"""``analyze SOURCE --out DIR``: the outputs of a trial, from its recording.

SOURCE is a bag (its directory or its ``.mcap`` file), the output directory of a
distributed trial, or that of ``simulate`` (see :mod:`formation_trials.analyze`);
``--scenario`` gives the scenario of a bag that does not carry its own. DIR
receives what a trial writes and the pictures of the trial. Exit status: 0, 1 for
a trial that collided or diverged, 2 with one line naming the problem for a SOURCE
that cannot be analysed. What a bag lacked is said, one line each.
"""

import argparse
import sys
from pathlib import Path

from formation_lab.scenario import ScenarioError
from formation_trials.analyze import AnalysisError, analyse_source, write_analysis
from formation_tools.bag import BagError

EXIT_OK, EXIT_UNSAFE, EXIT_INPUT = 0, 1, 2


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(
        prog='analyze', description='metrics.json and figures of a recorded trial (a bag) or '
        'of a simulate output directory.')
    parser.add_argument('source', type=Path, help='bag directory, .mcap file, or output directory')
    parser.add_argument('--out', type=Path, required=True, help='output directory')
    parser.add_argument('--scenario', type=Path,
                        help='scenario file, for a bag that does not carry its own')
    parser.add_argument('--no-animation', action='store_true', help='skip animation.gif')
    args = parser.parse_args(argv)
    try:
        analysis = analyse_source(args.source, args.scenario)
    except (BagError, AnalysisError, ScenarioError, OSError) as err:
        print(f'analyze: {err}', file=sys.stderr)
        return EXIT_INPUT
    for note in analysis.notes:
        print(f'analyze: {note}', file=sys.stderr)
    metrics = write_analysis(analysis, args.source, args.out,
                             ['analyze', *(argv if argv is not None else sys.argv[1:])],
                             animation=not args.no_animation)
    clearance = metrics['min_clearance_m']
    print(f'analyze: {analysis.scenario.name} ({analysis.mode}): {metrics["periods"]} periods, '
          f'min clearance {"none" if clearance is None else f"{clearance:.3f} m"}; '
          f'outputs in {args.out}', file=sys.stderr)
    return EXIT_UNSAFE if metrics['diverged'] or metrics['collisions'] else EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
