"""The whole lifecycle of the project's nodes (formation_common.lifecycle.ProjectNode), in
real processes: every node of a lockstep trial through configure, activate, deactivate,
activate, deactivate, cleanup, configure, activate and shutdown, the second trial equal
to the first; parameters declared before configure; an inactive node ignores its
inputs; default-QoS nodes drive a realtime controller and hear it; every realtime
subscription is volatile; a 1 Hz status with rates, ages and the node's own values;
a paused clock and a paused realtime reference generator resume where they paused.
And the one place that reaches into rclpy's LifecycleNode."""

import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import State, Transition
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import ListParameters
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from formation_interfaces.msg import Broadcast, ControllerInternals, ReferenceSample
from std_msgs.msg import String

from formation_common import names
from formation_common.lifecycle import ProjectNode, guard_change_state, offered_transitions
from formation_common.qos import EXCHANGE_QOS, LATCHED_QOS
from formation_common.codecs import (
    internals_from_msg, odometry, reference_from_msg, reference_to_msg, seconds)
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_tools.lifecycle_client import change_states, get_states
from formation_trials.manager_plan import activation_groups
from formation_trials.trial_plan import MatchingReports, wait_for_matching
from test_distributed import start_robot_1
from test_lifecycle_manager import TrialWatch, lockstep_trial, start_container
from trial_checks import (DIAGNOSTICS_LISTEN_QOS, SUITE_RATE_BOUND, largest_difference,
                          latest_status, refusals, scenario_file, short_scenario, spin_until,
                          wait_for_subscribers)

T = Transition
ROBOTS = [1, 2, 3, 4]


def trial_nodes_of(scenario):
    """The fully qualified names of a lockstep trial's nodes, in activation groups."""
    fqns = ['/' + names.REFERENCE_GENERATOR_NODE, '/' + names.RELAY_NODE,
            '/' + names.CLOCK_NODE]
    for rid in ROBOTS:
        fqns += [names.robot_node(rid, names.SIM_NODE),
                 names.robot_node(rid, names.CONTROLLER_NODE)]
    return activation_groups(fqns)


def transition(node, executor, groups, which):
    """``which`` of every node, group by group (reversed for deactivate)."""
    for group in (reversed(groups) if which == T.TRANSITION_DEACTIVATE else groups):
        change_states(node, executor, group, which)


def statuses(node):
    arrays = []
    node.create_subscription(DiagnosticArray, names.DIAGNOSTICS.name, arrays.append,
                             DIAGNOSTICS_LISTEN_QOS)
    return arrays


def states_are(node, executor, fqns, state):
    return set(get_states(node, executor, fqns).values()) == {state}


def test_every_node_runs_the_whole_cycle_and_a_second_trial_equals_the_first(
        ros_processes, ros_node, tmp_path):
    node, executor = ros_node
    scenario, params = lockstep_trial(tmp_path)
    start_container(ros_processes, params, ROBOTS)
    watch = TrialWatch(node, scenario)
    arrays = statuses(node)
    groups = trial_nodes_of(scenario)
    every = [fqn for group in groups for fqn in group]

    transition(node, executor, groups, T.TRANSITION_CONFIGURE)
    transition(node, executor, groups, T.TRANSITION_ACTIVATE)
    assert spin_until(executor, watch.finished, 60.0)
    first = dict(watch.odom)
    # The trial is over: deactivated and activated again, nothing starts anew.
    transition(node, executor, groups, T.TRANSITION_DEACTIVATE)
    spin_until(executor, lambda: False, 1.5)
    for fqn in every:
        status = latest_status(arrays, fqn)
        assert dict((kv.key, kv.value) for kv in status.values)[
            names.LIFECYCLE_STATE_KEY] == 'inactive', fqn
    transition(node, executor, groups, T.TRANSITION_ACTIVATE)
    assert states_are(node, executor, every, State.PRIMARY_STATE_ACTIVE)
    transition(node, executor, groups, T.TRANSITION_DEACTIVATE)
    transition(node, executor, groups, T.TRANSITION_CLEANUP)
    assert states_are(node, executor, every, State.PRIMARY_STATE_UNCONFIGURED)

    watch.odom.clear()
    transition(node, executor, groups, T.TRANSITION_CONFIGURE)
    transition(node, executor, groups, T.TRANSITION_ACTIVATE)
    assert spin_until(executor, watch.finished, 60.0)
    assert watch.odom == first
    trace = simulate(scenario)
    for column, spec in enumerate(scenario.robots):
        assert watch.odom[spec.id, scenario.n_periods] == (trace.x[-1, column],
                                                           trace.y[-1, column])
    change_states(node, executor, every, T.TRANSITION_ACTIVE_SHUTDOWN)
    assert states_are(node, executor, every, State.PRIMARY_STATE_FINALIZED)


def test_parameters_are_declared_before_configure(ros_processes, ros_node, tmp_path):
    node, executor = ros_node
    start_robot_1(ros_processes, tmp_path, executables=(
        ('robot_sim_node', 'robot_sim'), ('formation_controller', 'formation_controller')))
    for fqn, expected in (('/robot_1/robot_sim', {'mode', 'physical.mc', 'torque_sanity_bound_nm'}),
                          ('/robot_1/formation_controller', {'mode', 'gains.k0', 'pairs.ids'})):
        client = node.create_client(ListParameters, f'{fqn}/list_parameters')
        assert client.wait_for_service(timeout_sec=20.0)
        future = client.call_async(ListParameters.Request())
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert expected <= set(future.result().result.names), fqn
        assert get_states(node, executor, [fqn])[fqn] == State.PRIMARY_STATE_UNCONFIGURED


def test_an_inactive_dynamics_node_publishes_nothing_but_its_status(ros_processes, ros_node,
                                                                     tmp_path):
    """Realtime: configured, robot 1's dynamics node says 'inactive' once a second and
    publishes no state; active, it does, with its URDF on robot_description and wheel
    angles in joint_states; deactivated, it stops again, and activated once more its
    time goes on from the period it stopped at."""
    node, executor = ros_node
    scenario = start_robot_1(ros_processes, tmp_path,
                             executables=(('robot_sim_node', 'robot_sim'),))
    fqn = ['/robot_1/robot_sim']
    states = []
    node.create_subscription(Odometry, '/robot_1/odom', states.append, QoSProfile(depth=10))
    arrays = statuses(node)
    change_states(node, executor, fqn, T.TRANSITION_CONFIGURE)
    spin_until(executor, lambda: False, 2.5)
    assert states == []
    assert [kv.value for kv in latest_status(arrays, fqn[0]).values
            if kv.key == names.LIFECYCLE_STATE_KEY] == ['inactive']
    change_states(node, executor, fqn, T.TRANSITION_ACTIVATE)
    assert spin_until(executor, lambda: len(states) >= 10, 10.0)
    # Latched: a subscriber that comes later (robot_state_publisher) still gets the URDF.
    urdf, wheels = [], []
    node.create_subscription(String, '/robot_1/robot_description', urdf.append, LATCHED_QOS)
    node.create_subscription(JointState, '/robot_1/joint_states', wheels.append,
                             QoSProfile(depth=10))
    assert spin_until(executor, lambda: urdf and wheels, 10.0)
    assert '<robot name=' in urdf[0].data and 'right_wheel_joint' in urdf[0].data
    assert len(wheels[-1].position) == 2
    change_states(node, executor, fqn, T.TRANSITION_DEACTIVATE)
    spin_until(executor, lambda: False, 0.3)
    count, last = len(states), states[-1].header.stamp
    spin_until(executor, lambda: False, 1.0)
    assert len(states) == count
    paused_at = len(arrays)
    assert spin_until(executor, lambda: len(arrays) > paused_at, 5.0)

    def period():
        return int(next(kv.value for kv in latest_status(arrays, fqn[0]).values
                        if kv.key == 'period'))
    stopped_at = period()
    change_states(node, executor, fqn, T.TRANSITION_ACTIVATE)
    resumed = time.monotonic()
    assert spin_until(executor, lambda: len(states) > count, 10.0)
    # Stamps are the node's ROS clock, which went on during the pause ...
    gap = seconds(states[count].header.stamp) - seconds(last)
    assert gap > 1.0, gap
    # ... and the robot's physics did not: it goes on from the period it stopped at.
    seen = len(arrays)
    assert spin_until(executor, lambda: len(arrays) > seen + 1, 5.0)
    assert period() - stopped_at <= (time.monotonic() - resumed + 0.5) / scenario.control_period_s


def test_default_qos_nodes_drive_a_realtime_controller_and_hear_it(ros_processes, ros_node,
                                                                    tmp_path):
    """rclpy's default QoS (reliable, volatile, depth 10) on both sides, as a robot
    driver and any user's node have it."""
    node, executor = ros_node
    scenario = start_robot_1(ros_processes, tmp_path)
    default = 10
    odom = node.create_publisher(Odometry, '/robot_1/odom', default)
    reference = node.create_publisher(ReferenceSample, '/reference', default)
    commands, broadcasts = [], []
    node.create_subscription(JointState, '/robot_1/cmd_wheel_torque', commands.append, default)
    node.create_subscription(Broadcast, '/robot_1/radio/broadcast', broadcasts.append,
                             default)
    fqn = ['/robot_1/formation_controller']
    change_states(node, executor, fqn, T.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, T.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, ['/robot_1/odom', '/reference'])
    spec, period = scenario.robot(1), scenario.control_period_s
    for k in range(1, 11):
        reference.publish(reference_to_msg(scenario.reference.sample(period * k)))
        spin_until(executor, lambda: False, 0.01)
        odom.publish(odometry(period * k, '/robot_1', *spec.initial_pose, 0.0, 0.0))
        spin_until(executor, lambda: False, 0.01)
    assert spin_until(executor, lambda: len(commands) >= 5 and len(broadcasts) >= 5, 5.0)
    assert any(tau != 0.0 for msg in commands for tau in msg.effort)


def test_a_publisher_of_incompatible_qos_is_named_once_in_the_log(ros_processes, ros_node,
                                                                  tmp_path):
    """A best-effort /reference cannot reach the controller's reliable subscription:
    the controller says so once, naming the publisher and the policy."""
    node, executor = ros_node
    start_robot_1(ros_processes, tmp_path)
    change_states(node, executor, ['/robot_1/formation_controller'], T.TRANSITION_CONFIGURE)
    node.create_publisher(ReferenceSample, '/reference', qos_profile_sensor_data)
    log = tmp_path / 'formation_controller-0.log'

    def said():
        return log.read_text().count('offers a QoS this subscription cannot match')
    assert spin_until(executor, lambda: said() >= 1, 10.0), log.read_text()[-2000:]
    spin_until(executor, lambda: False, 2.5)
    assert said() == 1
    assert f'/reference: the publisher of /{node.get_name()}' in log.read_text()
    assert 'Best effort publisher and reliable subscription' in log.read_text()


def test_a_node_says_which_publishers_its_inputs_matched(ros_processes, ros_node, tmp_path):
    """The runner starts a trial only once every node says its inputs matched the
    publishers the runner sees: the controller's /reference matched a publisher of the
    test's, and one whose QoS cannot match (best effort) is not waited for."""
    node, executor = ros_node
    reports = MatchingReports()
    node.create_subscription(DiagnosticArray, '/diagnostics', reports.take,
                             DIAGNOSTICS_LISTEN_QOS)
    start_robot_1(ros_processes, tmp_path)
    fqn = '/robot_1/formation_controller'
    change_states(node, executor, [fqn], T.TRANSITION_CONFIGURE)
    node.create_publisher(ReferenceSample, '/reference', qos_profile_sensor_data)
    node.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    assert spin_until(executor, lambda: node.count_publishers('/reference') == 2, 10.0)
    assert wait_for_matching(reports, node, executor, [fqn], 10.0, lambda: None) is None, \
        reports.matched
    assert reports.matched[fqn]['/reference'] == 2
    # A node that never says it stays unmatched, and the wait names it.
    assert wait_for_matching(reports, node, executor, ['/robot_9/nobody'], 0.3,
                             lambda: None) == '/robot_9/nobody: not heard'


def test_every_subscription_of_a_realtime_robot_is_volatile(ros_processes, ros_node, tmp_path):
    node, executor = ros_node
    start_robot_1(ros_processes, tmp_path, executables=(
        ('robot_sim_node', 'robot_sim'), ('formation_controller', 'formation_controller')))
    fqns = ['/robot_1/robot_sim', '/robot_1/formation_controller']
    change_states(node, executor, fqns, T.TRANSITION_CONFIGURE)
    expected = {(topic, 'formation_controller') for topic in (
        '/robot_1/odom', '/reference', '/robot_1/radio/neighbour_states',
        '/robot_1/radio/neighbour_broadcasts')}
    expected |= {(topic, 'robot_sim') for topic in (
        '/robot_1/cmd_wheel_torque', '/robot_1/safety_stop', '/e_stop')}
    seen = {}

    def looked():
        for topic, _ in expected:
            for info in node.get_subscriptions_info_by_topic(topic):
                if info.node_namespace == '/robot_1':
                    seen[topic, info.node_name] = info.qos_profile.durability
        return set(seen) >= expected
    assert spin_until(executor, looked, 10.0), seen
    assert set(seen.values()) == {DurabilityPolicy.VOLATILE}, seen


def test_each_node_says_once_a_second_how_it_is(ros_processes, ros_node, tmp_path):
    """diagnostic_updater's layout: the controller's status has its state, the rate and
    age of each input, its timeouts, Theta_hat and the neighbours it hears."""
    node, executor = ros_node
    scenario = start_robot_1(ros_processes, tmp_path)
    arrays = statuses(node)
    fqn = '/robot_1/formation_controller'
    change_states(node, executor, [fqn], T.TRANSITION_CONFIGURE)
    change_states(node, executor, [fqn], T.TRANSITION_ACTIVATE)
    reference = node.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    start = time.monotonic()
    while time.monotonic() - start < 4.2:
        reference.publish(reference_to_msg(scenario.reference.sample(time.monotonic() - start)))
        spin_until(executor, lambda: False, 0.05)
    mine = [status for array in arrays for status in array.status if status.name == fqn]
    # Once a second, and once at each of the two transitions.
    assert 4 <= len(mine) <= 8, len(mine)
    values = {kv.key: kv.value for kv in mine[-1].values}
    assert mine[-1].hardware_id == 'robot_1'
    assert values[names.LIFECYCLE_STATE_KEY] == 'active'
    assert float(values['rate /reference']) > 0.0
    assert float(values['age /reference']) < 1.5
    assert values['age /robot_1/odom'] == 'never'
    assert values['reference timeout [s]'] == '0.5' and values['state timeout [s]'] == '0.5'
    assert len(values['theta_hat'].split()) == 6
    assert values['neighbours heard'] == 'none'


def test_a_lockstep_trial_paused_at_its_clock_equals_the_unpaused_run(ros_processes, ros_node,
                                                                      tmp_path):
    """The runner runs the trial; the clock is deactivated for 2 s after t = 0.5 s."""
    node, executor = ros_node
    path = short_scenario(tmp_path, duration_s=2.0)
    out = tmp_path / 'trial'
    runner = ros_processes.start_module('formation_trials.programs.run', str(path), '--out',
                                        str(out), '--quiet', '--no-bag')
    clock = []
    node.create_subscription(Clock, names.CLOCK.name, clock.append, EXCHANGE_QOS)

    def now():
        return clock[-1].clock.sec + clock[-1].clock.nanosec * 1e-9 if clock else 0.0
    assert spin_until(executor, lambda: now() >= 0.5, 60.0)
    change_states(node, executor, ['/' + names.CLOCK_NODE], T.TRANSITION_DEACTIVATE)
    paused = now()
    spin_until(executor, lambda: False, 2.0)
    assert now() == paused
    change_states(node, executor, ['/' + names.CLOCK_NODE], T.TRANSITION_ACTIVATE)
    assert runner.wait(timeout=120) == 0, runner.log_path.read_text()[-3000:]
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) == 0.0


@pytest.mark.live
@pytest.mark.slow
def test_a_realtime_reference_paused_for_2_s_resumes_and_is_never_refused(
        ros_processes, ros_node, tmp_path):
    """Realtime trial; the reference generator is deactivated for 2 s: the reference's
    time goes on from where it paused, the controllers brake meanwhile and none refuses
    a reference; after it, the neighbours' states (on the trial's time, whose start
    moved by the pause) are as fresh as before, none is one from before the pause
    (which, on the new time, would be stamped after the instant it is used at), and
    the loops beside the motors take their set points on the new time."""
    node, executor = ros_node
    path = scenario_file(tmp_path, 'swap4_realtime', duration_s=8.0)
    out = tmp_path / 'trial'
    runner = ros_processes.start_module('formation_trials.programs.run', str(path), '--out',
                                        str(out), '--quiet', '--no-bag', '--realtime',
                                        *SUITE_RATE_BOUND)
    references, arrays, internals = [], statuses(node), []
    node.create_subscription(ReferenceSample, names.REFERENCE.name,
                             lambda msg: references.append(reference_from_msg(msg).t),
                             QoSProfile(depth=100))
    node.create_subscription(ControllerInternals, '/robot_1/internals',
                             lambda msg: internals.append(internals_from_msg(msg)),
                             QoSProfile(depth=100))
    assert spin_until(executor, lambda: references and references[-1] >= 2.0, 60.0)
    generator = ['/' + names.REFERENCE_GENERATOR_NODE]
    change_states(node, executor, generator, T.TRANSITION_DEACTIVATE)
    spin_until(executor, lambda: False, 2.0)
    paused = len(references)
    before = len(internals)
    change_states(node, executor, generator, T.TRANSITION_ACTIVATE)
    assert spin_until(executor, lambda: runner.poll() is not None, 120.0)
    after = [rec['neighbour_age_s'] for rec in internals[before:] if rec['neighbours_heard']]
    # A state from before the pause would be stamped after the instant it is used at
    # (ages from -2 s up, as before 2026-12-24). Beside the suite's other worker a
    # neighbour's state was 0.64 and 0.675 s old once (two runs, one with the fix, one
    # without): well under the 2 s of the pause.
    assert len(after) > 50 and max(after) < 1.0 and min(after) > -0.1, (min(after), max(after))
    assert len(references) > paused + 50
    steps = [b - a for a, b in zip(references, references[1:])]
    worst = steps.index(max(steps))
    # The pause is not in the reference's time: no step near its 2 s. (A busy machine
    # starves the generator for a few periods at times: 0.33 s once, beside the suite.)
    assert min(steps) > 0.0 and max(steps) < 1.0, references[max(worst - 3, 0):worst + 4]
    for rid in ROBOTS:
        status = latest_status(arrays, names.robot_node(rid, names.CONTROLLER_NODE))
        assert not [kv for kv in status.values if kv.key == 'rejected /reference'], rid
        # At most the set point or two a controller sent on the old time in the
        # milliseconds before it heard the new start (ahead of the new time: refused).
        refused = refusals(arrays, names.robot_node(rid, names.SIM_NODE))
        assert set(refused) <= {'rejected robot_loop/command'}, (rid, refused)
        assert sum(refused.values()) <= 2, (rid, refused)


class _Probe(ProjectNode):
    def configure(self):
        pass


def test_the_rclpy_workaround_still_reaches_what_it_needs(ros_domain):
    """guard_change_state and offered_transitions use LifecycleNode's private
    attributes (rclpy 7.1 has no public way); this fails first if rclpy changes them."""
    rclpy.init()
    try:
        probe = _Probe('lifecycle_probe')
        assert offered_transitions(probe) == {T.TRANSITION_CONFIGURE,
                                              T.TRANSITION_UNCONFIGURED_SHUTDOWN}
        guard_change_state(probe, lambda request, response, change_state: response)
        probe.destroy_node()
    finally:
        rclpy.shutdown()
