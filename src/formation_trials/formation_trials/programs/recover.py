"""``recover BAG [--out NEW]``: completes a bag whose recorder was killed.

An MCAP writer puts the index, the summary and ``metadata.yaml`` only at close;
a recorder killed mid-trial leaves chunks without them, which neither rosbags nor
``ros2 bag`` opens. This rewrites every complete chunk into a new, complete bag
(default ``BAG.recovered`` beside it; :func:`formation_tools.bag.recover`). Exit
status 0, or 2 with one line naming the problem.
"""

import argparse
import sys
from pathlib import Path

from formation_tools.bag import BagError, recover


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='recover', description='Rewrite an unfinished '
                                     'rosbag2 MCAP bag into a complete one.')
    parser.add_argument('bag', type=Path, help='bag directory (or its .mcap file)')
    parser.add_argument('--out', type=Path, help='new bag directory (default: BAG.recovered)')
    args = parser.parse_args(argv)
    source = args.bag.parent if args.bag.is_file() else args.bag
    out = args.out or source.with_name(source.name + '.recovered')
    try:
        found = recover(args.bag, out)
    except BagError as err:
        print(f'recover: {err}', file=sys.stderr)
        return 2
    total = sum(found.counts.values())
    how = 'the file ended cleanly' if found.complete else f'the file stops there ({found.error})'
    print(f'recover: {total} messages on {len(found.counts)} topics into {out}; {how}',
          file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
