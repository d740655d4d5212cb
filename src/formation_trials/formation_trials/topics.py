"""``topics list | echo TOPIC | hz TOPIC``: the live graph, for the project venv,
which has no ``ros2`` command (on a full ROS install, ``ros2 topic`` does the same).

- ``list``: every topic with its type and its publisher and subscriber counts;
- ``echo TOPIC [--count N]``: each message as a YAML document (``---`` between);
- ``hz TOPIC [--window N]``: the rate of the messages, every second, as
  ``ros2 topic hz`` reports it (mean rate, min/max/std of the intervals).

The subscription asks for the QoS every publisher of the topic offers (reliable
and transient local only when all of them offer it). Exit status 0; 1 when the
topic never appeared or nothing came within ``--timeout-s``; 130 when interrupted.
"""

import argparse
import sys
import time

import numpy as np
import rclpy
import yaml
from rclpy.node import Node

from formation_trials.qos_matching import (UnknownType, endpoint_qos, matching_subscription_qos,
                                        message_class)
from formation_common.executor import init_with_stop_flag

EXIT_OK, EXIT_NOTHING, EXIT_INTERRUPTED = 0, 1, 130


def message_to_plain(msg):
    """A message as nested dicts and lists of plain Python values, in field order."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {name: message_to_plain(getattr(msg, name))
                for name in msg.get_fields_and_field_types()}
    if hasattr(msg, 'tolist'):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [message_to_plain(item) for item in msg]
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    return msg


def rate_figures(arrivals):
    """``(mean rate [Hz], min, max, std of the intervals [s], intervals)`` of arrival
    times [s]; None for fewer than two arrivals."""
    if len(arrivals) < 2:
        return None
    intervals = np.diff(np.asarray(arrivals, dtype=float))
    mean = float(intervals.mean())
    return (1.0 / mean if mean > 0 else float('inf'), float(intervals.min()),
            float(intervals.max()), float(intervals.std()), len(intervals))


def list_topics(node):
    """``[(topic, types, publishers, subscribers)]`` of the graph ``node`` sees, sorted."""
    return [(topic, types, node.count_publishers(topic), node.count_subscribers(topic))
            for topic, types in sorted(node.get_topic_names_and_types())]


def _wait_for_topic(node, topic, stop, timeout):
    deadline = time.monotonic() + timeout
    while not stop() and time.monotonic() < deadline:
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types and node.count_publishers(topic):
            return types[0]
        rclpy.spin_once(node, timeout_sec=0.1)
    return None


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
        return _follow(node, args, lambda: bool(stop))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _follow(node, args, stop):
    type_name = _wait_for_topic(node, args.topic, stop, args.timeout_s)
    if type_name is None:
        print(f'topics: {args.topic}: no publisher within {args.timeout_s:g} s', file=sys.stderr)
        return EXIT_INTERRUPTED if stop() else EXIT_NOTHING
    try:
        cls = message_class(type_name)
    except UnknownType as err:
        print(f'topics: {args.topic}: {err}', file=sys.stderr)
        return EXIT_NOTHING
    qos = matching_subscription_qos(endpoint_qos(node, args.topic))
    received = []
    if args.command == 'echo':
        def on_message(msg):
            if args.count is None or len(received) < args.count:
                received.append(True)
                sys.stdout.write(yaml.safe_dump(message_to_plain(msg), sort_keys=False) + '---\n')
                sys.stdout.flush()
        node.create_subscription(cls, args.topic, on_message, qos)
        while not stop() and (args.count is None or len(received) < args.count):
            rclpy.spin_once(node, timeout_sec=0.1)
    else:
        node.create_subscription(cls, args.topic, lambda _: received.append(time.monotonic()),
                                 qos, raw=True)
        start = time.monotonic()
        next_report = start + 1.0
        while not stop() and (args.duration_s is None
                              or time.monotonic() - start < args.duration_s):
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_report:
                next_report += 1.0
                figures = rate_figures(received[-args.window:])
                if figures is None:
                    print(f'{args.topic}: no rate yet', flush=True)
                else:
                    rate, low, high, std, n = figures
                    print(f'{args.topic}: average rate {rate:.3f} Hz  min {low:.4f} s  max '
                          f'{high:.4f} s  std dev {std:.5f} s  window {n + 1}', flush=True)
    if stop():
        return EXIT_INTERRUPTED
    return EXIT_OK if received else EXIT_NOTHING


if __name__ == '__main__':
    sys.exit(main())
