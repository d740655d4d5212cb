"""The attack driver: a stranger in a trial's domain, a plain rclpy node that plays one
attack on a running trial (any process on a machine without DDS security can be one).
Each attack is a topic, a message and a schedule; the tests assert what the trial does
about it."""

import time

from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from formation_common.qos import EXCHANGE_QOS


def play(node, executor, msg_type, topic, messages, period_s, qos=EXCHANGE_QOS):
    """Publish each of ``messages`` on ``topic``, one every ``period_s`` of wall time,
    spinning ``executor`` in between; the publisher stays until the test ends."""
    publisher = node.create_publisher(msg_type, topic, qos)
    for msg in messages:
        publisher.publish(msg)
        end = time.monotonic() + period_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=period_s / 4)
    return publisher


def oversized_record(fields, values=999_990, fill=1.0):
    """A record message of ``values`` values (``fill`` each) whose layout is valid for
    ``fields``: as many records as they make, labelled as the receiver expects."""
    rows = values // len(fields)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='rows', size=rows, stride=rows * len(fields)),
                      MultiArrayDimension(label=','.join(fields), size=len(fields),
                                          stride=len(fields))]
    msg.data = [fill] * (rows * len(fields))
    return msg
