"""The robot_side node in one process, driven by a deterministic harness: its callbacks
are handed odometry, set points and stops, its motor period is called by hand, and
what it writes to the robot's forward command controller is recorded. What it writes
is the loop's torque on the robot's own state, the loop's brake when the set point is
stale or a stop holds, and zero torque without odometry; deactivated, it brakes to
rest and writes zero last."""

import pytest
from builtin_interfaces.msg import Time
from std_msgs.msg import Bool

from formation_common import codecs
from formation_common.sources import SecondPublisher, Source
from formation_controller.realization import loop_config
from formation_lab.scenario import load_scenario
from formation_loops.robot_loop import LoopState
from formation_loops.torque_law import stopping_torques
from formation_loops.torque_loop import FormationTorqueLoop
from formation_robot.node import RobotSideNode
from trial_checks import ROOT, harnessed_node, state_after_configure

SIDE = '/robot_1/robot_side'
EFFORT = '/robot_1/effort_controller/commands'
SET_POINT = (0.4, 0.1, 0.2, -0.1, 0.3, -0.2, 0.05)


@pytest.fixture
def swap4():
    return load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')


@pytest.fixture
def node(swap4):
    with harnessed_node(RobotSideNode, swap4, SIDE, mode='realtime', plants='external',
                        thread_priority=0) as side:
        yield side


def written(node, topic=EFFORT):
    return [tuple(msg.data) for name, msg in node.sent if name == topic]


def odom(t=0.0, x=1.0, y=2.0, yaw=0.3, v=0.5, w=0.2, frame='map'):
    """The driver's odometry of (plant) time ``t``."""
    msg = codecs.odometry(t, '/robot_1', x, y, yaw, v, w)
    msg.header.frame_id = frame
    return msg


def start_trial_now(node):
    now = node.get_clock().now().nanoseconds
    node._on_trial_start(Time(sec=now // 10**9, nanosec=now % 10**9))
    return now


def send_set_point(node, t=0.0, values=SET_POINT):
    node._on_command(codecs.loop_command_msg(t, FormationTorqueLoop.COMMAND_FIELDS, values))


def reference_loop(swap4):
    spec = swap4.robot(1)
    return FormationTorqueLoop(loop_config(spec, swap4.controller, swap4.control_period_s),
                               spec.physical.r, spec.physical.b, 0.005)


def test_without_odometry_it_writes_zero_torque(node):
    node._tick()
    assert written(node) == [(0.0, 0.0)]


def test_the_loop_steps_on_the_first_odometry_due_each_motor_period(node):
    for n in range(8):
        node._on_odom(odom(t=n * 0.002))
    assert len(written(node)) == 4
    node._tick()  # odometry is fresh: the watchdog writes nothing
    assert len(written(node)) == 4


def test_before_a_set_point_the_loop_brakes_on_the_robots_own_state(node, swap4):
    node._on_odom(odom())
    phys = swap4.robot(1).physical
    assert written(node) == [pytest.approx(stopping_torques(0.5, 0.2, (20.0, 20.0), phys.r, phys.b))]


def test_a_set_point_gives_the_loops_torque_until_a_stop_brakes_it(node, swap4):
    start_trial_now(node)
    send_set_point(node)
    node._on_odom(odom())
    assert not node.rejected
    ref = reference_loop(swap4)
    ref.set_command(0.0, SET_POINT)
    r, b = ref.r, ref.b
    state = LoopState(1.0, 2.0, 0.3, 0.5, 0.2, (0.5 + b * 0.2) / r, (0.5 - b * 0.2) / r)
    t = node.trial_start.trial_time(node.get_clock().now().nanoseconds)
    # The torque of the loop at the tick's instant (t moved on by microseconds since).
    assert written(node)[-1] == pytest.approx(ref.torques(t, state), rel=1e-2)
    node._on_stop('/e_stop', Bool(data=True))
    node._on_odom(odom(t=0.005))
    assert written(node)[-1] == pytest.approx(ref.brake(t, state))
    assert node.side.stopped_by == {'/e_stop'}


def test_a_stranger_on_its_motor_topic_brakes_it_for_good(node, swap4):
    start_trial_now(node)
    send_set_point(node)
    found = SecondPublisher(EFFORT, Source('/robot_1/robot_side', motor=True), ('/stranger',))
    node._second_publisher(found)
    node._on_odom(odom())
    phys = swap4.robot(1).physical
    assert node.side.braking
    assert written(node) == [pytest.approx(stopping_torques(0.5, 0.2, (20.0, 20.0), phys.r, phys.b))]


def test_stale_odometry_gives_zero_torque_and_bad_odometry_is_refused(node):
    node._on_odom(odom(frame='odom'))
    node._on_odom(odom(v=float('nan')))
    assert node.rejected['odom'] == 2 and node._state is None and written(node) == []
    node._on_odom(odom())
    node._state_received -= 1.0
    node._tick()
    assert written(node)[-1] == (0.0, 0.0)


def test_a_set_point_before_the_trial_start_is_refused(node):
    send_set_point(node)
    assert node.rejected['robot_loop/command'] == 1


def test_deactivated_it_brakes_to_rest_then_writes_zero_and_stops(node):
    node._on_odom(odom(v=0.5, w=0.0))
    node.trigger_deactivate()
    node._tick()
    assert written(node)[-1][0] < 0.0 and node._timer is not None
    node._on_odom(odom(t=0.005, v=0.0, w=0.0))
    node._tick()
    assert written(node)[-1] == (0.0, 0.0) and node._timer is None


def test_in_lockstep_it_refuses_to_configure():
    assert state_after_configure(RobotSideNode, mode='lockstep',
                                 thread_priority=0) == 'unconfigured'


def test_the_velocity_output_writes_the_held_alphas_as_wheel_speeds(swap4):
    with harnessed_node(RobotSideNode, swap4, SIDE, mode='realtime', plants='external',
                        output='velocity', thread_priority=0) as node:
        start_trial_now(node)
        send_set_point(node, values=(0.4, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0))
        node._on_odom(odom())
        r, b = swap4.robot(1).physical.r, swap4.robot(1).physical.b
        assert written(node, '/robot_1/velocity_controller/commands') == [
            pytest.approx(((0.4 + b * 0.1) / r, (0.4 - b * 0.1) / r))]


def test_joints_in_the_controllers_order(swap4):
    with harnessed_node(RobotSideNode, swap4, SIDE, mode='realtime', plants='external',
                        joints=['left_wheel_joint', 'right_wheel_joint'], thread_priority=0) as node:
        node._on_odom(odom(v=0.5, w=0.2))
        right, left = stopping_torques(0.5, 0.2, (20.0, 20.0), 0.15, 0.75)
        assert written(node) == [pytest.approx((left, right))]


def test_it_republishes_one_odometry_each_control_period(node):
    """The driver's 200 Hz reach the formation's nodes at the control rate (50 Hz), as
    the driver sent them."""
    sent = [odom(t=n * 0.005, x=float(n)) for n in range(40)]
    for msg in sent:
        node._on_odom(msg)
    republished = [msg for topic, msg in node.sent if topic == '/robot_1/formation/odom']
    # 0.2 s: 10 periods, and one more as each is due from half a period early.
    assert len(republished) == 11 and all(msg in sent for msg in republished)


def test_its_own_proximity_stop_brakes_it_while_a_neighbour_is_too_close(node, swap4):
    """Robot 2 heard 2.05 m away (a_ij 2 m): the stop holds (said, on the status),
    the loop brakes whatever the set point; once robot 2 is far, it releases."""
    start_trial_now(node)
    send_set_point(node)
    t = node.trial_start.trial_time(node.get_clock().now().nanoseconds)
    node._on_neighbours(codecs.neighbour_states_msg([(t, 2, 3.05, 2.0, 0.0, 0.0, 0.0)]))
    node._on_odom(odom(v=0.0, w=0.0))
    assert node.side.stopped_by == {'proximity stop'}
    status = dict(node.status_values())
    assert 'robot 2 at 2.050 m' in status['proximity stop']
    node._on_neighbours(codecs.neighbour_states_msg([(t + 0.02, 2, 9.0, 2.0, 0.0, 0.0, 0.0)]))
    node._on_odom(odom(t=0.02, v=0.0, w=0.0))
    assert node.side.stopped_by == set()
    assert 'robot 2 at 2.050 m' in dict(node.status_values())['proximity stop']


def test_after_a_pause_the_set_points_on_the_new_time_are_taken(node):
    """A pause moves the trial's start 2 s later: set points on the new time are in
    order with the last one from before it (held at its old stamp, they would be
    refused for as long as the pause lasted, the loop braking), and one still stamped
    on the old time is refused."""
    now = node.get_clock().now().nanoseconds
    node._on_trial_start(codecs.time_of_ns(now - 4 * 10**9))
    send_set_point(node, t=3.99)
    node._on_trial_start(codecs.time_of_ns(now - 2 * 10**9))
    send_set_point(node, t=2.0)
    assert not node.rejected
    send_set_point(node, t=4.01)
    assert node.rejected == {'robot_loop/command': 1}
