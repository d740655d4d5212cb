"""/tf in bags (formation_tools.tf_bag): the transform of each robot's odometry, as
the recorder writes it, read back with rosbags and with mcap's own ROS 2 decoder;
a bag holding it survives recover; the recorder in a real process writes one /tf
per odometry message."""

import math
import signal
import subprocess
import sys
import time

import pytest
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from formation_common.qos import EXCHANGE_QOS
from formation_tools.bag import BagWriter, recover
from formation_tools.tf_bag import OdometryTf
from formation_common.codecs import odometry
from trial_checks import read_ros2_messages, spin_until

JAZZY = get_typestore(Stores.ROS2_JAZZY)


def tf_messages(bag):
    """``[(receive time, TFMessage)]`` of ``/tf`` in ``bag``, by rosbags."""
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == '/tf']
        return [(stamp, JAZZY.deserialize_cdr(data, c.msgtype))
                for c, stamp, data in reader.messages(connections=connections)]


def check_transform(transform, t, robot_id, x, y, yaw):
    assert transform.header.frame_id == 'map'
    assert transform.child_frame_id == f'robot_{robot_id}/base_link'
    assert transform.header.stamp.sec + transform.header.stamp.nanosec * 1e-9 == \
        pytest.approx(t, abs=1e-9)
    moved = transform.transform.translation
    assert (moved.x, moved.y, moved.z) == (x, y, 0.0)
    turned = transform.transform.rotation
    assert (turned.z, turned.w) == pytest.approx((math.sin(yaw / 2), math.cos(yaw / 2)))


def test_tf_of_odometry_is_read_back_by_rosbags_mcap_and_survives_recover(tmp_path):
    tf = OdometryTf()
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    tf.add_topic(writer)
    tf.add_topic(writer)
    poses = [(0.5 * k, robot_id, 1.0 + k, -2.0 * robot_id, 0.3 * k - 1.0)
             for k in range(3) for robot_id in (1, 2)]
    for k, (t, robot_id, x, y, yaw) in enumerate(poses):
        cdr = serialize_message(odometry(t, f'/robot_{robot_id}', x, y, yaw, 0.4, 0.1))
        writer.write('/tf', 1_000 + k, tf.tf_message(cdr))
    writer.close()
    read = tf_messages(bag)
    assert [stamp for stamp, _ in read] == [1_000 + k for k in range(len(poses))]
    for (_, msg), pose in zip(read, poses):
        assert len(msg.transforms) == 1
        check_transform(msg.transforms[0], *pose)
    decoded = [msg for topic, msg in read_ros2_messages(bag / 'bag.mcap') if topic == '/tf']
    assert [m.transforms[0].child_frame_id for m in decoded] == [
        f'robot_{robot_id}/base_link' for _, robot_id, *_ in poses]
    assert recover(bag, tmp_path / 'again').counts == {'/tf': len(poses)}
    assert len(tf_messages(tmp_path / 'again')) == len(poses)
    with pytest.raises(ValueError, match='nav_msgs/msg/Odometry'):
        tf.tf_message(b'\x00\x01\x00\x00 not odometry')


def test_the_recorder_writes_a_tf_for_every_odometry_it_records(ros_node, tmp_path):
    from nav_msgs.msg import Odometry
    node, executor = ros_node
    bag = tmp_path / 'bag'
    log = open(tmp_path / 'recorder.log', 'w')
    recorder = subprocess.Popen([sys.executable, '-m', 'formation_trials.recorder', str(bag),
                                 '--topics', '/robot_3/odom'],
                                stdout=log, stderr=subprocess.STDOUT)
    try:
        publisher = node.create_publisher(Odometry, '/robot_3/odom', EXCHANGE_QOS)
        assert spin_until(executor, lambda: publisher.get_subscription_count() >= 1, 30.0)
        poses = [(0.02 * k, 3, 0.1 * k, 2.0, 0.05 * k) for k in range(20)]
        for t, robot_id, x, y, yaw in poses:
            publisher.publish(odometry(t, f'/robot_{robot_id}', x, y, yaw, 0.5, 0.0))
            time.sleep(0.01)
        time.sleep(1.0)
    finally:
        recorder.send_signal(signal.SIGINT)
        code = recorder.wait(30)
        log.close()
    assert code == 0, (tmp_path / 'recorder.log').read_text()
    read = tf_messages(bag)
    assert len(read) == len(poses)
    for (_, msg), pose in zip(read, poses):
        check_transform(msg.transforms[0], *pose)
    odom_times = [stamp for topic, _, stamp in _stamps(bag) if topic == '/robot_3/odom']
    assert [stamp for stamp, _ in read] == odom_times


def _stamps(bag):
    with Reader(bag) as reader:
        for connection, stamp, _ in reader.messages():
            yield connection.topic, connection.msgtype, stamp
