"""The tf2_msgs stand-in (standins/tf2_msgs), which scripts/setup builds where no
tf2_msgs is installed (the PyPI wheels have none): TFMessage imports, has the
upstream Jazzy type hash, travels on /tf through the middleware, and its definition
is the upstream text byte for byte. colcon never discovers the stand-in by crawling.

On a full ROS 2 install the imported tf2_msgs is the real one; the hash and the
middleware tests hold for it just the same."""

import json
import subprocess
import sys
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import deserialize_message, serialize_message

ROOT = Path(__file__).resolve().parents[1]
STANDIN = ROOT / 'standins' / 'tf2_msgs'

#: tf2_msgs/msg/TFMessage.msg of ros2/geometry2, branch jazzy (tf2_msgs 0.36.4,
#: commit 646342c6164e837d69460e3d28e7a025396544f6), byte for byte.
UPSTREAM_TFMESSAGE_MSG = b'geometry_msgs/TransformStamped[] transforms\n'

#: The type hash of tf2_msgs/msg/TFMessage in ROS 2 Jazzy.
UPSTREAM_TYPE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def one_transform():
    transform = TransformStamped()
    transform.header.frame_id = 'map'
    transform.header.stamp.sec = 12
    transform.header.stamp.nanosec = 500_000_000
    transform.child_frame_id = 'robot_1/base_link'
    transform.transform.translation.x = 1.5
    transform.transform.translation.y = -2.0
    transform.transform.rotation.z = 0.6
    transform.transform.rotation.w = 0.8
    return transform


def test_tfmessage_imports_with_the_upstream_type_hash():
    from tf2_msgs.msg import TFMessage
    TFMessage.__class__.__import_type_support__()
    assert TFMessage._TYPE_SUPPORT is not None
    assert TFMessage.get_fields_and_field_types() == {
        'transforms': 'sequence<geometry_msgs/TransformStamped>'}
    # The type description rosidl generated beside the type support, with its hash.
    description = Path(get_package_share_directory('tf2_msgs')) / 'msg' / 'TFMessage.json'
    hashes = {entry['type_name']: entry['hash_string']
              for entry in json.loads(description.read_text())['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == UPSTREAM_TYPE_HASH
    msg = TFMessage(transforms=[one_transform()])
    assert deserialize_message(serialize_message(msg), TFMessage) == msg


def test_a_tfmessage_travels_on_tf_with_the_upstream_hash(ros_node):
    from tf2_msgs.msg import TFMessage
    node, executor = ros_node
    received = []
    node.create_subscription(TFMessage, '/tf', received.append, 10)
    publisher = node.create_publisher(TFMessage, '/tf', 10)
    sent = TFMessage(transforms=[one_transform()])
    deadline = time.monotonic() + 10.0
    while not received and time.monotonic() < deadline:
        publisher.publish(sent)
        executor.spin_once(timeout_sec=0.1)
    assert received, 'no TFMessage came back on /tf within 10 s'
    got = received[0]
    assert len(got.transforms) == 1
    assert got.transforms[0] == sent.transforms[0]
    assert got.transforms[0].child_frame_id == 'robot_1/base_link'
    # The hash the middleware announces for the publisher, from the type support.
    infos = node.get_publishers_info_by_topic('/tf')
    assert [str(info.topic_type_hash) for info in infos] == [UPSTREAM_TYPE_HASH]
    assert infos[0].topic_type == 'tf2_msgs/msg/TFMessage'


def test_the_definition_is_the_upstream_text():
    assert (STANDIN / 'msg' / 'TFMessage.msg').read_bytes() == UPSTREAM_TFMESSAGE_MSG
    # TFMessage alone: none of the upstream package's other interfaces.
    assert sorted(p.relative_to(STANDIN).as_posix() for p in STANDIN.rglob('*.*')
                  if p.suffix in ('.msg', '.srv', '.action')) == ['msg/TFMessage.msg']
    manifest = ElementTree.parse(STANDIN / 'package.xml').getroot()
    assert manifest.findtext('name') == 'tf2_msgs'
    assert 'only msg/TFMessage.msg' in manifest.findtext('description')


def test_colcon_never_discovers_the_standin_by_crawling(tmp_path):
    assert (ROOT / 'standins' / 'COLCON_IGNORE').is_file()
    colcon = Path(sys.executable).with_name('colcon')

    def listed(*base_paths):
        result = subprocess.run(
            [str(colcon), '--log-base', '/dev/null', 'list', '--names-only',
             '--base-paths', *map(str, base_paths)],
            cwd=tmp_path, capture_output=True, text=True, timeout=60, check=True)
        return result.stdout.split()

    assert listed(ROOT / 'standins') == []
    # What a plain `colcon build` from the repository root or from ros2_ws/ crawls.
    assert 'tf2_msgs' not in listed(ROOT)
    assert 'tf2_msgs' not in listed(ROOT / 'ros2_ws')
    assert listed(STANDIN) == ['tf2_msgs']
