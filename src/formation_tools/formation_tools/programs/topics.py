"""``topics list | echo TOPIC | hz TOPIC``: the live graph, for the project venv,
which has no ``ros2`` command (on a full ROS install, ``ros2 topic`` does the same).

- ``list``: every topic with its type and its publisher and subscriber counts;
- ``echo TOPIC [--count N]``: each message as a YAML document (``---`` between);
- ``hz TOPIC [--window N]``: the rate of the messages, every second, as
  ``ros2 topic hz`` reports it (mean rate, min/max/std of the intervals).

See :mod:`formation_tools.topics`. Exit status 0; 1 when the topic never appeared
or nothing came within ``--timeout-s``; 130 when interrupted.
"""

import argparse
import sys
import time

import rclpy
from rclpy.node import Node

from formation_common.executor import init_with_stop_flag
from formation_tools.topics import EXIT_OK, follow, list_topics


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='topics', description='List, echo and measure live '
                                     'topics (ros2 topic list/echo/hz for the project venv).')
    sub = parser.add_subparsers(dest='command', required=True)
    listing = sub.add_parser('list', help='topics with types and publisher/subscriber counts')
    listing.add_argument('--wait-s', type=float, default=1.0,
                         help='discovery time before listing (default 1; a peer that '
                         'missed the first announcements hears the next in 3 s)')
    echo = sub.add_parser('echo', help='print the messages of one topic as YAML')
    echo.add_argument('topic')
    echo.add_argument('--count', type=int, help='stop after this many messages')
    hz = sub.add_parser('hz', help='report the rate of one topic every second')
    hz.add_argument('topic')
    hz.add_argument('--window', type=int, default=1000, help='arrivals the rate is computed over')
    hz.add_argument('--duration-s', type=float, help='stop after this many seconds')
    for each in (echo, hz):
        each.add_argument('--timeout-s', type=float, default=10.0,
                          help='give up if the topic has no publisher by then (default 10)')
    args = parser.parse_args(argv)

    stop = init_with_stop_flag()
    node = Node('topics', start_parameter_services=False)
    try:
        if args.command == 'list':
            end = time.monotonic() + args.wait_s
            while time.monotonic() < end and not stop:
                rclpy.spin_once(node, timeout_sec=0.1)
            for topic, types, pubs, subs in list_topics(node):
                print(f'{topic} [{", ".join(types)}] {pubs} publishers, {subs} subscribers')
            return EXIT_OK
        options = ({'count': args.count} if args.command == 'echo'
                   else {'window': args.window, 'duration_s': args.duration_s})
        return follow(node, args.command, args.topic, lambda: bool(stop), args.timeout_s,
                      **options)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
