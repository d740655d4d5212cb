"""``replay BAG [--rate R] [--topics T ...] [--loop]``: publishes a recorded bag again.

Every message at its recorded time, on its topic with the QoS its publishers
offered (:class:`formation_tools.replay.Replay`). ``--loop`` starts the bag again
after its last message until interrupted. Exit status 0 at the end of the bag, or
when a looping replay is interrupted; 130 when a single play is interrupted; 2 with
one line for a bag that cannot be read.
"""

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node

from formation_common.executor import init_with_stop_flag
from formation_tools.bag import BagError
from formation_tools.replay import Replay

EXIT_OK, EXIT_INPUT, EXIT_INTERRUPTED = 0, 2, 130


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='replay', description='Publish a recorded bag again '
                                     'with its recorded timing.')
    parser.add_argument('bag', type=Path, help='bag directory or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    parser.add_argument('--start-delay-s', type=float, default=1.0,
                        help='wait before the first message, for subscribers to match (default 1)')
    parser.add_argument('--linger-s', type=float, default=1.0,
                        help='keep the publishers after the last message (default 1)')
    parser.add_argument('--loop', action='store_true',
                        help='play the bag again and again until interrupted')
    args = parser.parse_args(argv)
    stop = init_with_stop_flag()
    node = Node('trial_replay')
    try:
        try:
            replay = Replay(node, args.bag, set(args.topics) if args.topics else None, args.rate)
        except BagError as err:
            print(f'replay: {err}', file=sys.stderr)
            return EXIT_INPUT
        for line in replay.skipped:
            print(f'replay: not replayed: {line}', file=sys.stderr)
        print(f'replay: {len(replay.publishers)} topics from {args.bag} at rate {args.rate:g}',
              file=sys.stderr)
        try:
            finished = replay.run(lambda: bool(stop), args.start_delay_s, args.loop)
        except BagError as err:
            print(f'replay: {err}', file=sys.stderr)
            return EXIT_INPUT
        if finished:
            # Reliable delivery of the last messages needs the publishers alive a moment.
            end = time.monotonic() + args.linger_s
            while not stop and time.monotonic() < end:
                time.sleep(0.05)
        print(f'replay: {replay.published} messages published', file=sys.stderr)
        return EXIT_OK if finished or args.loop else EXIT_INTERRUPTED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
