"""The dynamics node in one process, driven by a deterministic harness: its callbacks
are handed the messages a lockstep trial sends, its publishers record what it sends.
Each wheel command steps its physics by one period under what its robot side gives
(the same bits as the physics stepped directly), and an e-stop makes the next
period's torque zero until it is released."""

import math

import pytest
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from formation_common import codecs
from formation_lab.scenario import load_scenario
from robot_sim_node.physics import RobotPhysics
from robot_sim_node.sim_node import RobotSimNode
from trial_checks import ROOT, harnessed_node

SIM = '/robot_1/robot_sim'
PERIOD = 0.01


@pytest.fixture
def swap4():
    return load_scenario(ROOT / 'scenarios' / 'swap4.yaml')


@pytest.fixture
def node(swap4):
    """Robot 1's dynamics node, lockstep, configured and active, its publishes recorded,
    its state of period 0 out (the first /clock tick)."""
    with harnessed_node(RobotSimNode, swap4, SIM) as sim:
        sim._on_clock(Clock())
        yield sim


def states(node):
    return [codecs.planar_state(msg) for topic, msg in node.sent if topic == '/robot_1/odom']


def efforts(node):
    return [tuple(msg.effort) for topic, msg in node.sent if topic == '/robot_1/joint_states']


def test_each_command_steps_the_physics_one_period_as_the_physics_alone(node, swap4):
    spec = swap4.robot(1)
    plant = RobotPhysics(spec.physical, *spec.initial_pose)
    for k, torques in enumerate([(5.0, 3.0), (4.0, -2.0), (0.0, 1.0)]):
        node._on_command(codecs.wheel_command(k * PERIOD, *torques))
        plant.step(*torques, PERIOD, swap4.substeps)
        _, x, y, _, v, w = states(node)[-1]
        assert (x, y, v, w) == (plant.state.x, plant.state.y, plant.v, plant.w)
    assert node.side.k == 3 and len(states(node)) == 4   # period 0's state, then three


def test_an_e_stop_zeroes_the_next_periods_torque_until_it_is_released(node):
    node._on_command(codecs.wheel_command(0.0, 5.0, 5.0))
    node._on_stop('/e_stop', Bool(data=True))
    node._on_command(codecs.wheel_command(PERIOD, 5.0, 5.0))
    node._on_stop('/e_stop', Bool(data=False))
    node._on_command(codecs.wheel_command(2 * PERIOD, 5.0, 5.0))
    assert efforts(node)[1:] == [(5.0, 5.0), (0.0, 0.0), (5.0, 5.0)]


def test_a_command_for_another_period_is_refused_and_does_not_step(node):
    node._on_command(codecs.wheel_command(5 * PERIOD, 5.0, 5.0))
    assert node.side.k == 0 and len(states(node)) == 1
    assert node.rejected


def test_its_frames_on_tf_follow_the_odometry_and_the_wheel_angles(node, swap4):
    """/tf with every odometry: map -> robot_1/base_link at the odometry's pose and
    stamp, each wheel turned by its joint angle about its axle at y = -+b; /tf_static:
    the caster, latched, at each activation."""
    node._on_command(codecs.wheel_command(0.0, 5.0, 3.0))
    odom = [msg for topic, msg in node.sent if topic == '/robot_1/odom'][-1]
    wheels = [msg for topic, msg in node.sent if topic == '/robot_1/joint_states'][-1]
    tf = [msg for topic, msg in node.sent if topic == '/tf']
    assert len(tf) == len(states(node))
    base, right, left = tf[-1].transforms
    assert (base.header.frame_id, base.child_frame_id) == ('map', 'robot_1/base_link')
    assert base.header.stamp == odom.header.stamp
    assert (base.transform.translation.x, base.transform.translation.y) == (
        odom.pose.pose.position.x, odom.pose.pose.position.y)
    assert base.transform.rotation == odom.pose.pose.orientation
    b = swap4.robot(1).physical.b
    for transform, link, y, angle in ((right, 'right_wheel', -b, wheels.position[0]),
                                      (left, 'left_wheel', b, wheels.position[1])):
        assert (transform.header.frame_id, transform.child_frame_id) == (
            'robot_1/base_link', f'robot_1/{link}')
        assert transform.transform.translation.y == y
        q = transform.transform.rotation
        assert (q.x, q.y, q.z, q.w) == (0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2))
    node.trigger_deactivate()
    node.trigger_activate()
    (static,) = [msg for topic, msg in node.sent if topic == '/tf_static']
    (caster,) = static.transforms
    assert caster.child_frame_id == 'robot_1/caster'
