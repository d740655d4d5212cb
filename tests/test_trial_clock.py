"""Time in a realtime trial, in real processes (formation_common.trial_time): headers
carry each node's ROS clock, records the trial time from the start instant that the
reference generator shares on /trial/start_time, a controller started late joins the
running trial on it and drives its robot towards its slot, and the relayed states stay
fresh when a pause moves the start."""

import math

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from formation_interfaces.msg import ControllerInternals, LoopInternals, ReferenceSample

from formation_common import names
from formation_common.qos import LATCHED_QOS
from formation_common.trial_time import nanoseconds
from formation_common.codecs import (
    internals_from_msg, loop_internals_from_msg, planar_state, reference_from_msg)
from formation_lab.scenario import load_scenario
from formation_tools.lifecycle_client import change_states
from formation_trials.params import write_params_file
from trial_checks import DIAGNOSTICS_LISTEN_QOS, ROOT, latest_status, spin_until

#: How far [s] a stamp may lag its arrival, beside a busy core (a period is 0.02 s; a
#: stamp on another clock, trial time for ROS time, would be off by years). The test
#: process's own callbacks once ran an odometry 0.654 s after its stamp beside the
#: suite's other worker (2026-12-24).
LATENCY_S = 1.0
CONTROLLER = names.robot_node(1, names.CONTROLLER_NODE)


def listen(node, heard, topic, msg_type, read, qos=QoSProfile(depth=100)):
    """Keep ``(arrival, read(msg))`` of every message: arrival [ns] when the middleware
    received it (the system clock, the ROS clock here), not when the test spun."""
    heard[topic] = []
    node.create_subscription(msg_type, topic, lambda msg, info: heard[topic].append(
        (info['received_timestamp'], read(msg))), qos)


@pytest.mark.live
def test_a_controller_started_late_joins_the_running_trial_on_its_time(
        ros_processes, ros_node, tmp_path):
    """The reference generator and robot 1's dynamics (the torque loop beside the
    motors) run 3 s of a realtime trial before robot 1's controller is even started."""
    node, executor = ros_node
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    params = tmp_path / 'params.yaml'
    write_params_file(scenario, params, mode='realtime')
    robot = ('-r', '__ns:=/robot_1', '--params-file', str(params))
    ros_processes.start('reference_generator', 'reference_generator', '--params-file',
                        str(params))
    ros_processes.start('robot_sim_node', 'robot_sim', *robot)
    heard = {}
    listen(node, heard, names.TRIAL_START.name, Time, nanoseconds, LATCHED_QOS)
    listen(node, heard, names.REFERENCE.name, ReferenceSample, reference_from_msg)
    listen(node, heard, '/robot_1/odom', Odometry,
           lambda msg: (nanoseconds(msg.header.stamp), planar_state(msg)))
    listen(node, heard, '/robot_1/joint_states', JointState,
           lambda msg: nanoseconds(msg.header.stamp))
    listen(node, heard, '/robot_1/internals', ControllerInternals, internals_from_msg)
    listen(node, heard, '/robot_1/robot_loop/internals', LoopInternals,
           loop_internals_from_msg)
    arrays = []
    node.create_subscription(DiagnosticArray, names.DIAGNOSTICS.name, arrays.append,
                             DIAGNOSTICS_LISTEN_QOS)
    running = ['/' + names.REFERENCE_GENERATOR_NODE, '/robot_1/robot_sim']
    change_states(node, executor, running, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, running, Transition.TRANSITION_ACTIVATE)
    assert spin_until(executor, lambda: heard[names.TRIAL_START.name], 10.0)
    start_ns = heard[names.TRIAL_START.name][0][1]
    spin_until(executor, lambda: False, 3.0)

    ros_processes.start('formation_controller', 'formation_controller', *robot)
    change_states(node, executor, [CONTROLLER], Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, [CONTROLLER], Transition.TRANSITION_ACTIVATE)
    joined = (node.get_clock().now().nanoseconds - start_ns) * 1e-9
    spin_until(executor, lambda: False, 10.0)

    # One start instant, said again every second: a volatile subscription hears it.
    starts = {value for _, value in heard[names.TRIAL_START.name]}
    assert starts == {start_ns} and len(heard[names.TRIAL_START.name]) >= 10
    # Headers carry the publisher's ROS clock: each stamp a little before its arrival.
    for topic in ('/robot_1/odom', '/robot_1/joint_states'):
        lags = [(arrival - (value[0] if topic.endswith('odom') else value)) * 1e-9
                for arrival, value in heard[topic]]
        assert len(lags) > 500 and 0.0 <= min(lags) and max(lags) < LATENCY_S, topic
    # Records carry the trial time from that instant.
    for topic, t_of in ((names.REFERENCE.name, lambda ref: ref.t),
                        ('/robot_1/internals', lambda rec: rec['t']),
                        ('/robot_1/robot_loop/internals', lambda rec: rec['t'])):
        lags = [(arrival - start_ns) * 1e-9 - t_of(value) for arrival, value in heard[topic]]
        assert lags and -0.001 <= min(lags) and max(lags) < LATENCY_S, topic
    internals = heard['/robot_1/internals']
    assert internals[0][1]['t'] > joined - LATENCY_S
    status = {kv.key: kv.value for kv in latest_status(arrays, CONTROLLER).values}
    assert status['trial start [s, ROS time]'] == f'{start_ns * 1e-9:.3f}'
    assert not [key for key in status if key.startswith('rejected')], status

    # The late controller drives its robot towards its place in the formation.
    lx, ly = scenario.robot(1).offset

    def error(k):
        stamp, (_, x, y, *_) = heard['/robot_1/odom'][k][1]
        ref = scenario.reference.sample((stamp - start_ns) * 1e-9)
        return math.hypot(x - ref.x - lx, y - ref.y - ly)
    first = next(k for k, (arrival, _) in enumerate(heard['/robot_1/odom'])
                 if (arrival - start_ns) * 1e-9 >= joined)
    print(f'\nlate controller: tracking error {error(first):.3f} m when it joined at '
          f't = {joined:.2f} s, {error(-1):.3f} m 10 s later')
    assert error(-1) < 0.75 * error(first)


@pytest.mark.live
def test_relayed_states_stay_fresh_through_a_pause_of_the_trials_time(
        ros_processes, ros_node, tmp_path):
    """Robot 1's controller alone among four robots' dynamics: what it knows of the
    others comes from their relayed states only (their controllers are not running).
    The reference generator is paused 2 s, which moves the trial's start instant by
    as much: the relayed states are as fresh after it as before."""
    node, executor = ros_node
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    params = tmp_path / 'params.yaml'
    write_params_file(scenario, params, mode='realtime')
    ros_processes.start('reference_generator', 'reference_generator', '--params-file',
                        str(params))
    ros_processes.start('formation_network', 'range_relay', '--params-file', str(params))
    fqns = ['/' + names.RELAY_NODE]
    for spec in scenario.robots:
        ros_processes.start('robot_sim_node', 'robot_sim', '-r', f'__ns:=/robot_{spec.id}',
                            '--params-file', str(params))
        fqns.append(names.robot_node(spec.id, names.SIM_NODE))
    ros_processes.start('formation_controller', 'formation_controller', '-r', '__ns:=/robot_1',
                        '--params-file', str(params))
    fqns.append(CONTROLLER)
    heard = {}
    listen(node, heard, '/robot_1/internals', ControllerInternals, internals_from_msg)
    generator = ['/' + names.REFERENCE_GENERATOR_NODE]
    change_states(node, executor, fqns + generator, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqns, Transition.TRANSITION_ACTIVATE)
    change_states(node, executor, generator, Transition.TRANSITION_ACTIVATE)
    spin_until(executor, lambda: False, 3.0)
    change_states(node, executor, generator, Transition.TRANSITION_DEACTIVATE)
    spin_until(executor, lambda: False, 2.0)
    paused = len(heard['/robot_1/internals'])
    change_states(node, executor, generator, Transition.TRANSITION_ACTIVATE)
    spin_until(executor, lambda: False, 3.0)

    def ages(records):
        return [rec['neighbour_age_s'] for _, rec in records if rec['neighbours_heard']]
    before, after = ages(heard['/robot_1/internals'][:paused]), ages(
        heard['/robot_1/internals'][paused:])
    print(f'\nrelayed states: oldest {max(before):.3f} s before the pause, '
          f'{max(after):.3f} s after it')
    assert len(before) > 50 and len(after) > 50
    assert max(before) < LATENCY_S and max(after) < LATENCY_S
