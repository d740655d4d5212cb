"""``baginfo BAG``: what a bag holds, as ``ros2 bag info`` prints it (for the venv).

Topics with their types and message counts, the receive-time span, and the
scenario and mode the bag carries (:func:`formation_tools.baginfo.describe`).
Exit status 0, or 2 with one line for a path that is not a readable bag.
"""

import argparse
import sys
from pathlib import Path

from formation_tools.bag import BagError, bag_contents
from formation_tools.baginfo import describe


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='baginfo', description='Topics, counts, span and '
                                     'scenario of a rosbag2 bag.')
    parser.add_argument('bag', type=Path, help='bag directory or .mcap file')
    args = parser.parse_args(argv)
    try:
        contents = bag_contents(args.bag)
    except BagError as err:
        print(f'baginfo: {err}', file=sys.stderr)
        return 2
    print('\n'.join(describe(contents)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
