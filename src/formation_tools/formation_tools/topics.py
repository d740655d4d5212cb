"""The live graph, for the project venv, which has no ``ros2`` command (on a full ROS
install, ``ros2 topic`` does the same): :func:`list_topics`, :func:`follow`,
:func:`topic_info`, :func:`node_names`.

- the topics, each with its type and its publisher and subscriber counts;
- ``echo``: each message of one topic as a YAML document (``---`` between);
- ``hz``: the rate of one topic's messages, every second, as ``ros2 topic hz``
  reports it (mean rate, min/max/std of the intervals).

The subscription asks for the QoS every publisher of the topic offers (reliable
and transient local only when all of them offer it). The command line is
:mod:`formation_tools.programs.topics`.
"""

import sys
import time

import numpy as np
import rclpy
import yaml

from formation_tools.qos_matching import (UnknownType, endpoint_qos, matching_subscription_qos,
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


def rate_line(topic, figures):
    """One report of ``hz`` (:func:`rate_figures`, or None before two arrivals)."""
    if figures is None:
        return f'{topic}: no rate yet'
    rate, low, high, std, n = figures
    return (f'{topic}: average rate {rate:.3f} Hz  min {low:.4f} s  max {high:.4f} s  '
            f'std dev {std:.5f} s  window {n + 1}')


def follow(node, command, topic, stop, timeout_s, count=None, window=1000, duration_s=None,
           type_name=None, report=rate_line):
    """``echo`` (``count`` messages, default all) or ``hz`` (over the last ``window``
    arrivals, for ``duration_s``, default ever) of ``topic`` once it has a
    publisher, within ``timeout_s``; until ``stop()``.

    ``type_name``: the message type to subscribe with (default: the graph's);
    ``report(topic, figures)``: the line ``hz`` prints every second.

    Returns the exit status: 0; 1 when the topic never appeared or nothing came;
    130 when stopped.
    """
    graph_type = _wait_for_topic(node, topic, stop, timeout_s)
    type_name = type_name or graph_type
    if graph_type is None:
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
                print(report(topic, rate_figures(received[-window:])), flush=True)
    if stop():
        return EXIT_INTERRUPTED
    return EXIT_OK if received else EXIT_NOTHING



def node_names(node):
    """The fully qualified names of the nodes ``node`` sees, sorted; hidden ones
    (a name starting with ``_``, as ``ros2`` names its own) left out."""
    return sorted({(ns.rstrip('/') + '/' + name) for name, ns in
                   node.get_node_names_and_namespaces() if not name.startswith('_')})


#: rmw's "infinite" duration; 0 (the default) means infinite too.
_INFINITE_NS = 0x7FFFFFFFFFFFFFFF


def _endpoint_lines(info):
    """The lines ``ros2 topic info -v`` prints of one endpoint (``TopicEndpointInfo``)."""
    qos = info.qos_profile

    def duration(value):
        infinite = value.nanoseconds in (0, _INFINITE_NS)
        return 'Infinite' if infinite else f'{value.nanoseconds} nanoseconds'
    return [f'Node name: {info.node_name}', f'Node namespace: {info.node_namespace}',
            f'Topic type: {info.topic_type}', f'Endpoint type: {info.endpoint_type.name}',
            'GID: ' + '.'.join(f'{byte:02x}' for byte in info.endpoint_gid),
            'QoS profile:', f'  Reliability: {qos.reliability.name}',
            f'  History (Depth): {qos.history.name} ({qos.depth})',
            f'  Durability: {qos.durability.name}', f'  Lifespan: {duration(qos.lifespan)}',
            f'  Deadline: {duration(qos.deadline)}', f'  Liveliness: {qos.liveliness.name}',
            f'  Liveliness lease duration: {duration(qos.liveliness_lease_duration)}', '']


def topic_info(node, topic, verbose=False):
    """The lines ``ros2 topic info [-v]`` prints of ``topic``, or None for a topic
    the graph does not have."""
    types = dict(node.get_topic_names_and_types()).get(topic)
    if not types:
        return None
    publishers = node.get_publishers_info_by_topic(topic)
    subscriptions = node.get_subscriptions_info_by_topic(topic)
    if not verbose:
        return [f'Type: {", ".join(types)}', f'Publisher count: {len(publishers)}',
                f'Subscription count: {len(subscriptions)}']
    lines = [f'Type: {", ".join(types)}', '', f'Publisher count: {len(publishers)}', '']
    for info in publishers:
        lines += _endpoint_lines(info)
    lines += [f'Subscription count: {len(subscriptions)}', '']
    for info in subscriptions:
        lines += _endpoint_lines(info)
    return lines
