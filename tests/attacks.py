"""The attack driver: a stranger in a trial's domain, a plain rclpy node that plays one
attack on a running trial (any process on a machine without DDS security can be one).
Each attack is a topic, a message and a schedule; the tests assert what the trial does
about it."""

import time

from rclpy.serialization import serialize_message

from formation_common.codecs import BROADCAST_FIELDS, broadcast_msg, neighbour_broadcasts_msg
from formation_common.qos import EXCHANGE_QOS
from formation_common.values import RobotState, SharedTerms


def play(node, executor, msg_type, topic, messages, period_s, qos=EXCHANGE_QOS):
    """Publish each of ``messages`` on ``topic``, one every ``period_s`` of wall time,
    spinning ``executor`` in between, once the publisher matched every subscription
    the graph shows (up to 10 s): a message sent before may never reach a late-matched
    one, latched or not (eProsima/Fast-DDS#3822). The publisher stays until the test
    ends."""
    publisher = node.create_publisher(msg_type, topic, qos)
    deadline = time.monotonic() + 10.0
    while (publisher.get_subscription_count() < node.count_subscribers(topic)
           and time.monotonic() < deadline):
        executor.spin_once(timeout_sec=0.05)
    for msg in messages:
        publisher.publish(msg)
        end = time.monotonic() + period_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=period_s / 4)
    return publisher


def oversized_bundle(values=999_990, fill=1.0):
    """A ``NeighbourBroadcasts`` of about ``values`` values (``fill`` each, 18 per
    broadcast): far more broadcasts than any trial has robots, each well-formed."""
    cast = broadcast_msg(fill, RobotState(fill, fill, fill, fill, fill), (fill, fill),
                         SharedTerms(1, (fill, fill), (fill, fill), fill, fill, fill, (fill, fill)))
    return neighbour_broadcasts_msg([cast] * (values // len(BROADCAST_FIELDS)))


def answer(node, executor, heard_type, heard_topic, msg_type, topic, reply, until,
           qos=EXCHANGE_QOS):
    """For every message heard on ``heard_topic`` (``heard_type``), publish
    ``reply(msg)`` on ``topic`` (``msg_type``) at once, spinning ``executor`` until
    ``until()``; return how many were published.

    ``reply`` returns None to stay quiet; the publisher is created at its first
    reply (a stranger that joins a running trial) and destroyed at the end (it
    leaves). Where ``topic`` is the topic heard, the stranger's own messages are not
    answered again.
    """
    state = {'publisher': None, 'sent': set(), 'count': 0}

    def heard(msg):
        if serialize_message(msg) in state['sent']:
            return
        out = reply(msg)
        if out is None:
            return
        if state['publisher'] is None:
            state['publisher'] = node.create_publisher(msg_type, topic, qos)
        state['sent'].add(serialize_message(out))
        state['publisher'].publish(out)
        state['count'] += 1

    subscription = node.create_subscription(heard_type, heard_topic, heard, qos)
    try:
        while not until():
            executor.spin_once(timeout_sec=0.05)
    finally:
        node.destroy_subscription(subscription)
        if state['publisher'] is not None:
            node.destroy_publisher(state['publisher'])
    return state['count']
