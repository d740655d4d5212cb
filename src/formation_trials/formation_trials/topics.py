"""The live graph, for the project venv, which has no ``ros2`` command (on a full ROS
install, ``ros2 topic`` does the same): :func:`list_topics`, :func:`follow`.

- the topics, each with its type and its publisher and subscriber counts;
- ``echo``: each message of one topic as a YAML document (``---`` between);
- ``hz``: the rate of one topic's messages, every second, as ``ros2 topic hz``
  reports it (mean rate, min/max/std of the intervals).

The subscription asks for the QoS every publisher of the topic offers (reliable
and transient local only when all of them offer it). The command line is
:mod:`formation_trials.programs.topics`.
"""

import sys
import time

import numpy as np
import rclpy
import yaml

from formation_trials.qos_matching import (UnknownType, endpoint_qos, matching_subscription_qos,
                                        message_class)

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


def follow(node, command, topic, stop, timeout_s, count=None, window=1000, duration_s=None):
    """``echo`` (``count`` messages, default all) or ``hz`` (over the last ``window``
    arrivals, for ``duration_s``, default ever) of ``topic`` once it has a
    publisher, within ``timeout_s``; until ``stop()``.

    Returns the exit status: 0; 1 when the topic never appeared or nothing came;
    130 when stopped.
    """
    type_name = _wait_for_topic(node, topic, stop, timeout_s)
    if type_name is None:
        print(f'topics: {topic}: no publisher within {timeout_s:g} s', file=sys.stderr)
        return EXIT_INTERRUPTED if stop() else EXIT_NOTHING
    try:
        cls = message_class(type_name)
    except UnknownType as err:
        print(f'topics: {topic}: {err}', file=sys.stderr)
        return EXIT_NOTHING
    qos = matching_subscription_qos(endpoint_qos(node, topic))
    received = []
    if command == 'echo':
        def on_message(msg):
            if count is None or len(received) < count:
                received.append(True)
                sys.stdout.write(yaml.safe_dump(message_to_plain(msg), sort_keys=False) + '---\n')
                sys.stdout.flush()
        node.create_subscription(cls, topic, on_message, qos)
        while not stop() and (count is None or len(received) < count):
            rclpy.spin_once(node, timeout_sec=0.1)
    else:
        node.create_subscription(cls, topic, lambda _: received.append(time.monotonic()),
                                 qos, raw=True)
        start = time.monotonic()
        next_report = start + 1.0
        while not stop() and (duration_s is None or time.monotonic() - start < duration_s):
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_report:
                next_report += 1.0
                figures = rate_figures(received[-window:])
                if figures is None:
                    print(f'{topic}: no rate yet', flush=True)
                else:
                    rate, low, high, std, n = figures
                    print(f'{topic}: average rate {rate:.3f} Hz  min {low:.4f} s  max '
                          f'{high:.4f} s  std dev {std:.5f} s  window {n + 1}', flush=True)
    if stop():
        return EXIT_INTERRUPTED
    return EXIT_OK if received else EXIT_NOTHING

