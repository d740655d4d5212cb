"""The ROS graph as the recorder, the replay and the topic inspector see it: message
classes by type name, and QoS profiles between rclpy, rosbag2 metadata and what a
subscriber must ask for to match every publisher of a topic."""

import importlib

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosHistory, QosReliability

from formation_tools.bag import QosSettings

#: History kept by a recording or inspecting subscription: deep enough that a
#: transient-local publisher's whole history (depth 100 on the project's topics) and
#: a burst while the recorder is busy both fit.
SUBSCRIBER_DEPTH = 1000


class UnknownType(LookupError):
    """A message type name that no installed Python package provides."""


def message_class(type_name):
    """The Python class of ``type_name`` (``'nav_msgs/msg/Odometry'``).

    Raises
    ------
    UnknownType
        For a malformed name or a type that is not installed.
    """
    parts = type_name.split('/')
    if len(parts) != 3:
        raise UnknownType(f'{type_name!r} is not of the form package/msg/Type')
    package, kind, name = parts
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError):
        raise UnknownType(f'message type {type_name} is not installed') from None


def qos_settings(profile):
    """:class:`~formation_tools.bag.QosSettings` of an rclpy ``QoSProfile``."""
    return QosSettings(
        reliability='best_effort' if profile.reliability == ReliabilityPolicy.BEST_EFFORT
        else 'reliable',
        durability='transient_local' if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        else 'volatile',
        depth=profile.depth if profile.history != HistoryPolicy.KEEP_ALL else 0)


def matching_subscription_qos(offered):
    """The subscription QoS that matches every one of the ``offered`` profiles.

    Reliable and transient-local only when every publisher offers it (a
    subscriber asking for more than one publisher offers does not match it),
    as ``ros2 bag record`` adapts its QoS.

    Parameters
    ----------
    offered : sequence of QosSettings
    """
    reliable = bool(offered) and all(q.reliability == 'reliable' for q in offered)
    durable = bool(offered) and all(q.durability == 'transient_local' for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=SUBSCRIBER_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE)


def publisher_qos(recorded):
    """The rclpy profile to republish a topic with, from its recorded rosbags ``Qos`` list
    (the first profile; reliable, volatile, depth 100 when none was recorded)."""
    if not recorded:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    qos = recorded[0]
    keep_all = qos.history == QosHistory.KEEP_ALL
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=max(1, qos.depth),
        reliability=ReliabilityPolicy.BEST_EFFORT if qos.reliability == QosReliability.BEST_EFFORT
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if qos.durability == QosDurability.TRANSIENT_LOCAL else DurabilityPolicy.VOLATILE)


def endpoint_qos(node, topic):
    """:class:`QosSettings` of every publisher of ``topic`` that ``node`` sees."""
    return [qos_settings(info.qos_profile) for info in node.get_publishers_info_by_topic(topic)]
