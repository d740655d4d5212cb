"""QoS between rclpy, rosbag2 metadata and the subscriptions that record and inspect
(qos_matching), and message classes by type name."""

import pytest
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from formation_tools.bag import QosSettings
from formation_tools.qos_matching import (SUBSCRIBER_DEPTH, UnknownType,
                                           matching_subscription_qos, message_class,
                                           publisher_qos, qos_settings)

RELIABLE_DURABLE = QosSettings('reliable', 'transient_local', 100)
RELIABLE_VOLATILE = QosSettings('reliable', 'volatile', 10)
BEST_EFFORT_DURABLE = QosSettings('best_effort', 'transient_local', 5)


@pytest.mark.parametrize(('offered', 'reliability', 'durability'), [
    ([RELIABLE_DURABLE], ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    ([RELIABLE_DURABLE, RELIABLE_VOLATILE], ReliabilityPolicy.RELIABLE,
     DurabilityPolicy.VOLATILE),
    ([RELIABLE_DURABLE, BEST_EFFORT_DURABLE], ReliabilityPolicy.BEST_EFFORT,
     DurabilityPolicy.TRANSIENT_LOCAL),
    ([], ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
])
def test_subscription_asks_only_for_what_every_publisher_offers(offered, reliability,
                                                                durability):
    profile = matching_subscription_qos(offered)
    assert (profile.reliability, profile.durability) == (reliability, durability)
    assert profile.depth == SUBSCRIBER_DEPTH


@pytest.mark.parametrize('recorded', [RELIABLE_DURABLE, RELIABLE_VOLATILE, BEST_EFFORT_DURABLE,
                                      QosSettings('reliable', 'volatile', 0)])
def test_a_recorded_profile_is_republished_as_recorded(recorded):
    assert qos_settings(publisher_qos([recorded.to_rosbags()])) == recorded


def test_a_topic_recorded_without_a_profile_is_republished_reliable_and_volatile():
    assert qos_settings(publisher_qos([])) == QosSettings('reliable', 'volatile', 100)


def test_message_class_finds_installed_types_and_names_the_rest():
    assert message_class('nav_msgs/msg/Odometry') is Odometry
    with pytest.raises(UnknownType, match='not installed'):
        message_class('nav_msgs/msg/Nothing')
    with pytest.raises(UnknownType, match='package/msg/Type'):
        message_class('Odometry')
