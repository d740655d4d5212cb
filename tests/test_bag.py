"""A bag as BagWriter writes it, read back by an independent reader (mcap with
mcap-ros2-support's decoder) and checked against its metadata.yaml."""

import yaml

from formation_tools.bag import PROVENANCE_TOPIC, SCENARIO_TOPIC
from trial_checks import read_ros2_messages


def test_bag_reads_back_with_an_independent_reader(simulated_bag):
    path, scenario_path, trace = simulated_bag
    periods = len(trace.t)
    counts = {}
    first = {}
    for topic, message in read_ros2_messages(path / 'bag.mcap'):
        counts[topic] = counts.get(topic, 0) + 1
        first.setdefault(topic, message)
    assert counts[SCENARIO_TOPIC] == counts[PROVENANCE_TOPIC] == 1
    assert first[SCENARIO_TOPIC].data == scenario_path.read_text()
    for topic in ['/reference'] + [f'/robot_{i}/{kind}' for i in (1, 2, 3, 4)
                                   for kind in ('odom', 'internals')]:
        assert counts[topic] == periods, topic
    odom = first['/robot_1/odom']
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == (trace.x[0, 0], trace.y[0, 0])
    assert odom.header.frame_id == 'map' and odom.child_frame_id == 'robot_1/base_link'
    assert first['/reference'].t_s == 0.0 and first['/reference'].header.frame_id == 'map'
    metadata = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['storage_identifier'] == 'mcap' and metadata['version'] == 9
    topics = {entry['topic_metadata']['name']: entry
              for entry in metadata['topics_with_message_count']}
    odom_meta = topics['/robot_1/odom']
    assert odom_meta['message_count'] == periods
    assert odom_meta['topic_metadata']['type'] == 'nav_msgs/msg/Odometry'
    assert odom_meta['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    qos = odom_meta['topic_metadata']['offered_qos_profiles'][0]
    assert (qos['reliability'], qos['durability'], qos['depth']) == \
        ('reliable', 'transient_local', 100)
