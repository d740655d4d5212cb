"""The interface package (formation_interfaces), built by scripts/setup on the wheels:
every message and service imports and survives serialization with its nested
arrays, one travels through the middleware, its package.xml names every package its
definitions use, and ``ros2 interface show`` prints them as the real verb does."""

import importlib
import math
import re
import time
import xml.etree.ElementTree as ElementTree

import pytest
import rclpy
from rclpy.context import Context
from rclpy.serialization import deserialize_message, serialize_message

from formation_tools.interfaces import InterfaceError, show
from trial_checks import ROOT

PACKAGE = ROOT / 'src' / 'formation_interfaces'
MESSAGES = sorted(path.stem for path in (PACKAGE / 'msg').glob('*.msg'))
SERVICES = sorted(path.stem for path in (PACKAGE / 'srv').glob('*.srv'))


def filled(msg, depth=0):
    """``msg`` with every scalar and nested field set to a value other than its
    default, so that a round trip checks each (the bundles' arrays: below)."""
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if isinstance(value, bool):
            setattr(msg, name, True)
        elif isinstance(value, int):
            setattr(msg, name, 7)
        elif isinstance(value, float):
            setattr(msg, name, 0.25 + depth)
        elif isinstance(value, str):
            setattr(msg, name, f'{name} set')
        elif hasattr(value, 'get_fields_and_field_types'):
            filled(value, depth + 1)
    return msg


def test_every_message_and_service_survives_serialization():
    msgs = importlib.import_module('formation_interfaces.msg')
    srvs = importlib.import_module('formation_interfaces.srv')
    assert MESSAGES and SERVICES
    for name in MESSAGES:
        msg = filled(getattr(msgs, name)())
        assert deserialize_message(serialize_message(msg), type(msg)) == msg, name
    for name in SERVICES:
        service = getattr(srvs, name)
        for part in (service.Request, service.Response):
            msg = filled(part())
            assert deserialize_message(serialize_message(msg), part) == msg, name


def test_relayed_bundles_carry_their_senders_by_id():
    from formation_interfaces.msg import Broadcast, NeighbourBroadcasts, NeighbourStates, RobotState
    states = NeighbourStates(states=[RobotState(id=2, t_s=0.5, x_m=1.0), RobotState(id=4)])
    broadcasts = NeighbourBroadcasts(broadcasts=[Broadcast(state=RobotState(id=3), omega_x=0.1)])
    got = deserialize_message(serialize_message(states), NeighbourStates)
    assert [s.id for s in got.states] == [2, 4] and got.states[0].x_m == 1.0
    got = deserialize_message(serialize_message(broadcasts), NeighbourBroadcasts)
    assert got.broadcasts[0].state.id == 3 and got.broadcasts[0].omega_x == 0.1


def test_a_message_travels_through_the_middleware():
    from formation_interfaces.msg import LoopInternals
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('interfaces_test', context=context,
                             start_parameter_services=False)
    received = []
    try:
        node.create_subscription(LoopInternals, 'loop_internals_test', received.append, 10)
        publisher = node.create_publisher(LoopInternals, 'loop_internals_test', 10)
        sent = LoopInternals(t_s=1.5, tau_right_nm=0.5, theta_hat=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 10.0
        while not received and time.monotonic() < deadline:
            publisher.publish(sent)
            executor.spin_once(timeout_sec=0.1)
        assert received and received[0] == sent
        assert math.isclose(received[0].theta_hat[5], 6.0)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_the_package_declares_every_package_its_definitions_use():
    root = ElementTree.parse(PACKAGE / 'package.xml').getroot()
    declared = {element.text for element in root if element.tag in (
        'depend', 'build_depend', 'exec_depend')}
    used = set()
    for path in [*(PACKAGE / 'msg').glob('*.msg'), *(PACKAGE / 'srv').glob('*.srv')]:
        used |= set(re.findall(r'^\s*([a-z_]+)/\w+', path.read_text(), re.MULTILINE))
    assert used and used <= declared
    cmake = (PACKAGE / 'CMakeLists.txt').read_text()
    assert all(f'"{kind}/{name}.{kind}"' in cmake for kind, names in (
        ('msg', MESSAGES), ('srv', SERVICES)) for name in names)


def test_interface_show_expands_nested_types_as_the_real_verb():
    text = show('geometry_msgs/msg/PoseStamped')
    assert text.splitlines()[:8] == [
        '# A Pose with reference coordinate frame and timestamp', '',
        'std_msgs/Header header', '\tbuiltin_interfaces/Time stamp', '\t\tint32 sec',
        '\t\tuint32 nanosec', '\tstring frame_id', 'Pose pose']
    states = show('formation_interfaces/msg/NeighbourStates').splitlines()
    assert 'RobotState[] states' in states and '\tuint32 id' in states
    manage = show('formation_interfaces/srv/ManageTrial').splitlines()
    assert 'uint8 STARTUP = 0' in manage and '---' in manage
    for wrong in ('formation_interfaces/msg/Nope', 'nope_msgs/msg/X', 'Header'):
        with pytest.raises(InterfaceError):
            show(wrong)
