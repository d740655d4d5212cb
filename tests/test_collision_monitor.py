"""The collision monitor node and the e-stop (formation_safety.node, .e_stop,
formation_common.codecs) through the real processes of a trial: a pair that crosses the
threshold is stopped and why is recorded; the e-stop stops every robot of a running
trial until it is released; a clean lockstep trial with the monitor equals the
centralized simulation."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml
from lifecycle_msgs.msg import Transition
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from formation_common import names
from formation_common.qos import EXCHANGE_QOS, STOP_QOS
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_common.codecs import (
    monitor_state_msg, seconds, stop_msg, stops_of_state, stops_status)
from formation_safety.stops import StopMonitor
from formation_tools.lifecycle_client import TransitionFailed, change_states
from formation_lab.samples import read_samples_csv, write_samples_csv
from formation_trials.params import node_params
from formation_trials.processes import trial_nodes
from formation_trials.recorder import trial_topics
from formation_trials.trial_plan import expected_endpoints
from formation_safety.stops import MonitorSettings
from trial_checks import ROOT, largest_difference, read_ros2_messages, short_scenario, spin_until

#: At rest: what zero torque leaves of v and w half a second after a stop [m/s, rad/s].
AT_REST = 0.01


def run_trial(path, out, *options, timeout=300):
    return subprocess.run([sys.executable, '-m', 'formation_trials.programs.run', str(path),
                           '--out', str(out), '--quiet', *options],
                          capture_output=True, text=True, timeout=timeout, check=False)


def stop_time(reason):
    """The trial time a stop's reason gives (``... at t = 1.230 s``)."""
    return float(re.search(r't = ([0-9.]+) s', reason).group(1))


def bag_messages(out, topic):
    return [msg for name, msg in read_ros2_messages(out / 'bag' / 'bag.mcap') if name == topic]


def monitor_statuses(out):
    return [status for msg in bag_messages(out, names.DIAGNOSTICS.name) for status in msg.status
            if status.name == '/' + names.COLLISION_MONITOR_NODE + names.STOPS_STATUS_SUFFIX]


def test_the_monitor_state_carries_each_stop_its_reason_and_since_when_to_the_runner():
    monitor = StopMonitor({1: 1.0, 2: 1.0, 3: 1.0}, 0.5, 1.0)
    assert stops_of_state(monitor_state_msg(monitor, {}, 10**9)) == {}
    monitor.odometry(1, 0.0, 0.0, 0.0, 0.0, 0.0)
    monitor.odometry(2, 0.5, 0.5, 2.2, 0.0, 0.0)
    monitor.e_stop(True, 0.7)
    state = monitor_state_msg(monitor, {1: 5 * 10**9, 'e_stop': 7 * 10**9}, 8 * 10**9)
    assert [(stop.id, seconds(stop.since)) for stop in state.stops] == [(1, 5.0), (2, 8.0)]
    assert state.e_stop and seconds(state.e_stop_since) == 7.0 and seconds(state.header.stamp) == 8.0
    found = stops_of_state(state)
    assert set(found) == {'robot_1', 'robot_2', 'e_stop'}
    assert 'clearance 0.200 m to robot 2' in found['robot_1']
    assert found['e_stop'] == 'engaged at t = 0.700 s: every robot is stopped'
    # The same stops on /diagnostics, for diagnostic tools.
    status = stops_status('/collision_monitor', monitor)
    assert status.level == status.ERROR and 'robot_1, robot_2, e_stop' in status.message


def test_the_runner_plans_the_monitor_only_when_asked():
    """With the monitor: its own process (also when every other node shares one), the
    stop topics waited for and recorded, its parameters from the scenario; without
    it, none of that but its parameters (so that it can be started by hand)."""
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    for layout in ('per-node', 'one', 2):
        plain = trial_nodes(scenario, 'realtime', layout)
        watched = trial_nodes(scenario, 'realtime', layout, monitor=True)
        assert [proc.fqn for proc in watched] == [proc.fqn for proc in plain] + [
            '/collision_monitor']
    stop = names.robot_topic(3, names.SAFETY_STOP)
    plan = {topic: (pubs, subs) for topic, pubs, subs in expected_endpoints(
        scenario, 'realtime', recorded=True, monitor=True)}
    bare = {topic: (pubs, subs) for topic, pubs, subs in expected_endpoints(
        scenario, 'realtime', recorded=True)}
    assert plan[stop] == (1, 3) and stop not in bare
    odom = names.robot_topic(3, names.ODOM)
    assert plan[odom] == (bare[odom][0], bare[odom][1] + 1)
    assert names.E_STOP.name not in plan
    recorded = dict(trial_topics(scenario, 'realtime', monitor=True))
    assert recorded[stop] == 'std_msgs/msg/Bool' and names.E_STOP.name in recorded
    assert stop not in dict(trial_topics(scenario, 'realtime'))
    monitor = node_params(scenario, 'realtime', monitor=MonitorSettings(0.4, 2.0))[
        '/collision_monitor']
    assert monitor['robot_ids'] == [1, 2, 3, 4] and monitor['safety_radii_m'] == [1.0] * 4
    assert (monitor['clearance_m'], monitor['odom_timeout_s']) == (0.4, 2.0)
    assert node_params(scenario)['/collision_monitor']['clearance_m'] == 0.25


@pytest.mark.parametrize('overrides, said', [
    (('robot_ids:=[1, 2]', 'safety_radii_m:=[1.0]'), 'give one radius each'),
    (('robot_ids:=[1, 1]', 'safety_radii_m:=[1.0, 1.0]'), 'must be distinct'),
    (('clearance_m:=-0.5',), 'clearance_m'),
    (('odom_timeout_s:=0.0',), 'odom_timeout_s'),
])
def test_the_monitor_refuses_parameters_it_cannot_use(ros_processes, ros_node, tmp_path,
                                                      overrides, said):
    node, executor = ros_node
    args = [arg for override in overrides for arg in ('-p', override)]
    ros_processes.start('formation_safety', 'collision_monitor', *args)
    with pytest.raises(TransitionFailed):
        change_states(node, executor, ['/collision_monitor'], Transition.TRANSITION_CONFIGURE)
    log = next(tmp_path.glob('collision_monitor-*.log'))
    assert spin_until(executor, lambda: 'configuration refused' in log.read_text(), 10)
    assert said in log.read_text()


@pytest.mark.live
def test_a_pair_below_the_threshold_is_stopped_and_why_is_recorded(ros_domain, tmp_path):
    """swap4 with a stop zone of 2.5 m between safety circles: robots 1 and 2 enter it
    first (at about 0.6 s): the monitor stops them, their dynamics nodes brake them to
    rest, the trial runs to its end, and the stop and its reason are in the runner's
    output, provenance.json, the log and the bag. Until the stop the trial equals the
    centralized simulation: the monitor changes nothing before it acts."""
    path = short_scenario(tmp_path, duration_s=2.0)
    out = tmp_path / 'trial'
    result = run_trial(path, out, '--collision-monitor', '--monitor-clearance-m', '2.5')
    assert result.returncode == 1, result.stderr[-3000:]
    assert 'Traceback' not in result.stderr
    assert 'STOP robot_1: clearance' in result.stderr and 'STOPPED' in result.stderr
    provenance = json.loads((out / 'provenance.json').read_text())
    stops = provenance['safety_stops']
    assert provenance['exit_status'] == 1
    assert 'to robot 2' in stops['robot_1'] and 'to robot 1' in stops['robot_2']
    first = stop_time(stops['robot_1'])
    assert stop_time(stops['robot_2']) == first == min(stop_time(r) for r in stops.values())
    assert 0.3 < first < 1.0
    samples = read_samples_csv(out / 'samples.csv')
    for rid in (1, 2):
        assert np.all(np.abs(samples[rid]['v'][samples[rid]['t'] > first + 0.6]) < AT_REST)
    (tmp_path / 'central').mkdir()
    write_samples_csv(simulate(load_scenario(path)), tmp_path / 'central' / 'samples.csv')
    central = read_samples_csv(tmp_path / 'central' / 'samples.csv')
    for rid, robot in samples.items():
        before = robot['t'] <= first
        for column in ('x', 'y', 'v'):
            assert np.array_equal(robot[column][before], central[rid][column][before])
    assert 'STOPPED by /robot_1/safety_stop' in (out / 'logs' / 'robot_1.robot_sim.log').read_text()
    assert [msg.data for msg in bag_messages(out, '/robot_1/safety_stop')] == [True]
    reasons = {value.key: value.value for status in monitor_statuses(out)
               for value in status.values}
    assert reasons['robot_1'] == stops['robot_1']


@pytest.mark.live
def test_the_e_stop_stops_every_robot_of_a_running_trial_until_released(ros_node, tmp_path):
    """Lockstep with the monitor: True on /e_stop once the trial has run 1 s, False a
    trial second after it took hold. Every robot's dynamics node brakes it to rest,
    the robots move again once released, and the runner reports the e-stop. (A
    publisher of the test's own, matched before the trial starts, so that the trial
    times of both are known whatever the machine's load; the e_stop tool is
    tests/test_e_stop.py's.)"""
    node, executor = ros_node
    path = short_scenario(tmp_path, duration_s=5.0)
    out = tmp_path / 'trial'
    runner = subprocess.Popen([sys.executable, '-m', 'formation_trials.programs.run', str(path),
                               '--out', str(out), '--quiet', '--collision-monitor'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    clock = []
    node.create_subscription(Clock, names.CLOCK.name, lambda msg: clock.append(
        seconds(msg.clock)), EXCHANGE_QOS)
    e_stop = node.create_publisher(Bool, names.E_STOP.name, STOP_QOS)
    try:
        # The four dynamics nodes, the monitor and the recorder.
        assert spin_until(executor, lambda: e_stop.get_subscription_count() >= 6, 120)
        assert spin_until(executor, lambda: clock and clock[-1] >= 1.0, 300)
        e_stop.publish(stop_msg(True))
        sent_on = clock[-1]
        assert spin_until(executor, lambda: clock[-1] >= sent_on + 1.0, 300)
        e_stop.publish(stop_msg(False))
        sent_off = clock[-1]
        output, _ = runner.communicate(timeout=600)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    assert runner.returncode == 1, output[-3000:]
    assert 'STOP e_stop: engaged at t = ' in output
    t_on = stop_time(json.loads((out / 'provenance.json').read_text())['safety_stops']['e_stop'])
    # The monitor's clock and the test's may be a period or two apart.
    assert abs(t_on - sent_on) <= 0.1
    samples = read_samples_csv(out / 'samples.csv')
    for rid, robot in samples.items():
        at_rest = (robot['t'] > t_on + 0.5) & (robot['t'] <= sent_off)
        assert np.max(np.abs(robot['v'][robot['t'] < t_on])) > 0.2, rid
        assert np.any(at_rest) and np.all(np.abs(robot['v'][at_rest]) < AT_REST), rid
        assert np.all(np.abs(robot['w'][at_rest]) < AT_REST), rid
        assert np.max(np.abs(robot['v'][robot['t'] > sent_off + 1.0])) > 0.2, rid
        log = (out / 'logs' / f'robot_{rid}.robot_sim.log').read_text()
        assert 'STOPPED by /e_stop' in log and '/e_stop released' in log
    assert [msg.data for msg in bag_messages(out, names.E_STOP.name)] == [True, False]


def test_a_clean_lockstep_trial_with_the_monitor_equals_the_centralized_simulation(
        ros_domain, tmp_path):
    """The monitor is outside the lockstep exchange and stops nobody here: the trial
    equals the centralized simulation bit for bit, and the bag holds the stop topics
    (empty) and the monitor's status (no robot stopped)."""
    path = short_scenario(tmp_path, duration_s=3.0)
    out = tmp_path / 'trial'
    result = run_trial(path, out, '--collision-monitor')
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'collision monitor: clearance 0.25 m, odometry timeout 1 s' in result.stderr
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) == 0.0
    assert json.loads((out / 'provenance.json').read_text())['safety_stops'] == {}
    metadata = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())
    recorded = {entry['topic_metadata']['name'] for entry in
                metadata['rosbag2_bagfile_information']['topics_with_message_count']}
    assert {'/robot_1/safety_stop', '/robot_4/safety_stop', '/e_stop'} <= recorded
    statuses = monitor_statuses(out)
    assert statuses and all(status.message == 'no robot stopped' for status in statuses)
