"""The interfaces a real robot takes, in real processes: the velocity output driving
velocity-controlled robots through a lockstep swap, the effort and velocity
outputs' messages, the world-frame check on odometry, and the dynamics node's
odometry noise and clock offset, and the command paths the torque loop at the
robot excludes."""

import math
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from lifecycle_msgs.msg import Transition
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from formation_interfaces.msg import ControllerInternals, ReferenceSample
from std_msgs.msg import Float64MultiArray

from formation_common.qos import EXCHANGE_QOS
from formation_common.codecs import (
    internals_from_msg, odometry, planar_state, reference_to_msg, seconds)
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_lab.metrics import compute_metrics
from formation_tools.lifecycle_client import TransitionFailed, change_states
from test_distributed import start_robot_1
from trial_checks import (DIAGNOSTICS_LISTEN_QOS, ROOT, largest_difference, refusals,
                          spin_until, wait_for_subscribers)

PERIOD = 0.02   # swap4_realtime's control period, which start_robot_1 runs


def velocity_swap4(directory, duration_s, control_period_s):
    """swap4 with every robot velocity-controlled, written into ``directory``."""
    data = yaml.safe_load((ROOT / 'scenarios' / 'swap4.yaml').read_text())
    data.update(duration_s=duration_s, control_period_s=control_period_s)
    data['robot_defaults']['output'] = 'velocity'
    path = directory / 'swap4_velocity.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_velocity_controlled_robots_cross_swap4_without_collision_and_converge(tmp_path):
    """Centralized, 60 s: the limited alpha_v, alpha_w into each robot's wheel-speed
    loop carry the formation through the swap without collision to its slots."""
    trace = simulate(load_scenario(velocity_swap4(tmp_path, 60.0, 0.02)))
    metrics = compute_metrics(trace)
    assert metrics['diverged'] is False
    assert metrics['collisions'] == 0 and metrics['min_clearance_m'] > 1.4
    assert metrics['final_position_error_m'] < 0.1


@pytest.mark.slow
def test_velocity_output_drives_velocity_controlled_robots_as_the_centralized_run(
        ros_processes, tmp_path):
    """Lockstep, every node in one process, 10 s into the swap (past the crossing at
    6.5-7.5 s): the controllers' TwistStamped set points drive the dynamics nodes'
    wheel-speed loops to the same bits as the centralized simulation (whose odometry
    has no noise and no offset: the nodes' defaults change nothing); both run the same
    controller runtime and robot side, so what this shows is the velocity messages and
    their path (the process boundary is test_distributed's)."""
    path = velocity_swap4(tmp_path, 10.0, 0.02)
    out = tmp_path / 'trial'
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out', str(out),
                                      '--quiet', '--no-bag', '--processes', 'one', timeout=1200)
    assert result.returncode == 0, result.stderr[-3000:]
    worst = largest_difference(out, simulate(load_scenario(path)), tmp_path)
    print(f'\nvelocity swap4 lockstep vs centralized: {worst:.3g} m')
    assert worst == 0.0
    params = yaml.safe_load((out / 'params.yaml').read_text())
    assert params['/robot_3/robot_sim']['ros__parameters']['input'] == 'velocity'
    assert params['/robot_3/formation_controller']['ros__parameters']['output'] == 'velocity'


def drive_controller(executor, scenario, odom, reference, periods, frame_id='map'):
    """Publish the reference and robot 1's (resting) odometry for ``periods`` periods."""
    spec = scenario.robot(1)
    for k in range(1, periods + 1):
        reference.publish(reference_to_msg(scenario.reference.sample(PERIOD * k)))
        spin_until(executor, lambda: False, 0.01)
        msg = odometry(PERIOD * k, '/robot_1', *spec.initial_pose, 0.0, 0.0)
        msg.header.frame_id = frame_id
        odom.publish(msg)
        spin_until(executor, lambda: False, 0.01)


def realtime_controller(ros_processes, ros_node, tmp_path, command_topic, command_type,
                        *overrides):
    """Robot 1's realtime controller with ``overrides`` (``name:=value``), active; its
    commands on ``command_topic`` and its internals and diagnostics collected."""
    node, executor = ros_node
    args = [arg for override in overrides for arg in ('-p', override)]
    scenario = start_robot_1(ros_processes, tmp_path, *args)
    heard = {'commands': [], 'internals': [], 'diagnostics': [], 'torques': []}
    node.create_subscription(command_type, command_topic, heard['commands'].append, EXCHANGE_QOS)
    node.create_subscription(ControllerInternals, '/robot_1/internals',
                             lambda msg: heard['internals'].append(internals_from_msg(msg)),
                             EXCHANGE_QOS)
    node.create_subscription(DiagnosticArray, '/diagnostics', heard['diagnostics'].append,
                             DIAGNOSTICS_LISTEN_QOS)
    node.create_subscription(JointState, '/robot_1/cmd_wheel_torque', heard['torques'].append,
                             EXCHANGE_QOS)
    odom = node.create_publisher(Odometry, '/robot_1/odom', EXCHANGE_QOS)
    reference = node.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    fqn = ['/robot_1/formation_controller']
    change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, Transition.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, ['/robot_1/odom', '/reference'])
    time.sleep(0.5)
    return executor, scenario, odom, reference, heard


def test_effort_output_sends_the_torques_in_the_effort_controllers_joint_order(
        ros_processes, ros_node, tmp_path):
    executor, scenario, odom, reference, heard = realtime_controller(
        ros_processes, ros_node, tmp_path, '/robot_1/effort_controller/commands',
        Float64MultiArray, 'output:=effort', "joints:=['left_wheel_joint', 'right_wheel_joint']")
    drive_controller(executor, scenario, odom, reference, 10)
    assert spin_until(executor, lambda: len(heard['commands']) >= 5
                      and len(heard['internals']) == len(heard['commands']), 5.0)
    for command, internals in zip(heard['commands'], heard['internals']):
        assert list(command.data) == [internals['tau_left'], internals['tau_right']]
        assert not command.layout.dim
    assert any(value != 0.0 for command in heard['commands'] for value in command.data)
    assert heard['torques'] == []


def test_velocity_output_sends_alpha_v_and_alpha_w_in_the_base_frame(ros_processes, ros_node,
                                                                     tmp_path):
    """Limits off: each set point is the law's alpha_v, alpha_w of its instant."""
    executor, scenario, odom, reference, heard = realtime_controller(
        ros_processes, ros_node, tmp_path, '/robot_1/cmd_vel', TwistStamped, 'output:=velocity',
        *(f'{limit}:=0.0' for limit in ('linear.x.max_velocity', 'linear.x.max_acceleration',
                                         'angular.z.max_velocity', 'angular.z.max_acceleration')))
    drive_controller(executor, scenario, odom, reference, 10)
    assert spin_until(executor, lambda: len(heard['commands']) >= 5
                      and len(heard['internals']) == len(heard['commands']), 5.0)
    for command, internals in zip(heard['commands'], heard['internals']):
        assert command.header.frame_id == 'robot_1/base_link'
        # Stamped as the odometry it was computed from (drive_controller's k * PERIOD).
        assert seconds(command.header.stamp) / PERIOD == pytest.approx(
            round(seconds(command.header.stamp) / PERIOD), abs=1e-6)
        assert (command.twist.linear.x, command.twist.angular.z) == (
            internals['alpha_v'], internals['alpha_w'])
    assert any(command.twist.linear.x != 0.0 for command in heard['commands'])
    assert heard['torques'] == []


def test_odometry_in_another_frame_is_refused_counted_and_never_commanded_from(
        ros_processes, ros_node, tmp_path):
    executor, scenario, odom, reference, heard = realtime_controller(
        ros_processes, ros_node, tmp_path, '/robot_1/cmd_wheel_torque', JointState)
    drive_controller(executor, scenario, odom, reference, 6, frame_id='odom')

    def refused():
        return refusals(heard['diagnostics'], '/robot_1/formation_controller')
    # The odometry is taken with a queue of one (the newest state only): one that comes
    # while the process is busy replaces the one before it unread (seen: 5 of 6).
    spin_until(executor, lambda: refused() == {'rejected odom': 6}, 5.0)
    assert refused().keys() == {'rejected odom'} and 1 <= refused()['rejected odom'] <= 6, refused()
    spin_until(executor, lambda: False, 0.5)
    assert heard['commands'] == []
    # The world frame is a parameter: the same odometry is taken once it is the one.
    drive_controller(executor, scenario, odom, reference, 3)
    assert spin_until(executor, lambda: heard['commands'], 5.0)


def robot_sim_of_robot_1(ros_processes, ros_node, tmp_path, mode, *overrides):
    """Robot 1's dynamics node (swap4_realtime's params, ``mode``, ``overrides``);
    returns the node, executor, scenario and the fully qualified name."""
    node, executor = ros_node
    args = ['-p', f'mode:={mode}', '-p', f'use_sim_time:={mode == "lockstep"}']
    for override in overrides:
        args += ['-p', override]
    scenario = start_robot_1(ros_processes, tmp_path, *args,
                             executables=(('robot_sim_node', 'robot_sim'),))
    return node, executor, scenario, ['/robot_1/robot_sim']


def test_odometry_noise_and_clock_offset_are_what_the_dynamics_node_publishes(
        ros_processes, ros_node, tmp_path):
    """Realtime, no command: the robot rests at its initial pose, so what varies on
    odom is the noise; every stamp is the ROS time of its period shifted by the
    offset, joint_states' too."""
    node, executor, scenario, fqn = robot_sim_of_robot_1(
        ros_processes, ros_node, tmp_path, 'realtime', 'odometry_noise.position_std_m:=0.01',
        'odometry_noise.heading_std_rad:=0.02', 'clock_offset_s:=1.0')
    states, wheels = [], []
    node.create_subscription(Odometry, '/robot_1/odom',
                             lambda msg: states.append(planar_state(msg)), EXCHANGE_QOS)
    node.create_subscription(JointState, '/robot_1/joint_states', wheels.append, EXCHANGE_QOS)
    change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, Transition.TRANSITION_ACTIVATE)
    assert spin_until(executor, lambda: len(states) >= 150, 30.0)
    now = node.get_clock().now().nanoseconds * 1e-9
    x0, y0, yaw0 = scenario.robot(1).initial_pose
    stamps = np.array([state[0] for state in states])
    # One period apart, ahead of this node's clock by the offset (less the latency).
    np.testing.assert_allclose(np.diff(stamps), PERIOD, atol=1e-6)
    assert 0.5 < stamps[-1] - now < 1.0
    assert seconds(wheels[0].header.stamp) == pytest.approx(stamps[0], abs=1e-9)
    for index, centre, std in ((1, x0, 0.01), (2, y0, 0.01), (3, yaw0, 0.02)):
        values = np.array([state[index] for state in states]) - centre
        assert abs(values.mean()) < 4 * std / math.sqrt(len(values))
        assert values.std() == pytest.approx(std, rel=0.25)
    assert all(state[4] == 0.0 and state[5] == 0.0 for state in states)   # no speed noise asked


def test_a_clock_offset_is_refused_in_lockstep(ros_processes, ros_node, tmp_path):
    node, executor, _, fqn = robot_sim_of_robot_1(ros_processes, ros_node, tmp_path, 'lockstep',
                                                  'clock_offset_s:=0.1')
    with pytest.raises(TransitionFailed):
        change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)


@pytest.mark.parametrize('package, executable, node_name, override', [
    ('formation_controller', 'formation_controller', 'formation_controller', 'output:=velocity'),
    ('robot_sim_node', 'robot_sim', 'robot_sim', 'input:=velocity')])
def test_the_torque_loop_at_the_robot_takes_no_other_command_path(
        ros_processes, ros_node, tmp_path, package, executable, node_name, override):
    """With the torque loop at the robot the controller sends the kinematic command
    and the dynamics node runs the loop on it: a velocity output, or a velocity-
    controlled robot, beside that is refused at configure."""
    node, executor = ros_node
    start_robot_1(ros_processes, tmp_path, '-p', override, name='swap4_realtime',
                  executables=((package, executable),))
    with pytest.raises(TransitionFailed):
        change_states(node, executor, [f'/robot_1/{node_name}'], Transition.TRANSITION_CONFIGURE)
