"""Attacks through the real processes: a stranger's messages do not crash a trial, do
not reach its record and do not reach a motor (the attack driver is tests/attacks.py)."""

import json
import math
import subprocess
import sys
import time

import yaml
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from attacks import oversized_record, play
from formation_common.qos import EXCHANGE_QOS
from formation_common.records import pack_records
from formation_controller.conversions import BROADCAST_FIELDS, INTERNAL_FIELDS
from formation_controller.scenario import load_scenario
from formation_controller.simulation import simulate
from formation_trials.lifecycle_client import change_states
from formation_trials.recorder import STILL_PUBLISHING_KEY
from robot_sim_node.conversions import odometry, planar_state, seconds, stamp, wheel_command
from test_distributed import start_robot_1
from trial_checks import largest_difference, read_ros2_messages, short_scenario, spin_until, \
    wait_for_subscribers


def refusals(diagnostics, node_name, topic):
    """The count of ``topic``'s refusals in the latest /diagnostics status of ``node_name``."""
    counts = [int(kv.value) for msg in diagnostics for status in msg.status
              if status.name == node_name for kv in status.values
              if kv.key == f'rejected {topic}']
    return counts[-1] if counts else 0


def run_trial(path, out):
    """The runner on scenario ``path`` into ``out``, as a process (output: stdout)."""
    return subprocess.Popen([sys.executable, '-m', 'formation_trials.programs.run', str(path),
                             '--out', str(out), '--quiet'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_nan_odometry_from_a_stranger_is_refused_and_the_trial_equals_the_clean_run(
        ros_node, tmp_path):
    node, executor = ros_node
    path = short_scenario(tmp_path, duration_s=3.0)
    out = tmp_path / 'trial'
    runner = subprocess.Popen([sys.executable, '-m', 'formation_trials.programs.run', str(path),
                               '--out', str(out), '--quiet'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # The controller, the relay, the clock and the runner each subscribe to it.
        assert wait_for_subscribers(node, executor, ['/robot_1/odom'], timeout=60.0, count=4)
        poisoned = [odometry(0.02 * k, '/robot_1', math.nan, 0.0, 0.0, math.nan, 0.0)
                    for k in range(1, 100, 7)]
        play(node, executor, Odometry, '/robot_1/odom', poisoned, 0.05)
        output, _ = runner.communicate(timeout=300)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    assert runner.returncode == 0, output[-3000:]
    assert 'Traceback' not in output
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) == 0.0
    provenance = json.loads((out / 'provenance.json').read_text())
    assert provenance['finished'] is True
    assert provenance['runner_refused'].get('/robot_1/odom', 0) >= 1


def test_a_million_values_on_the_relayed_broadcasts_are_refused_undecoded_and_the_trial_equals_the_clean_run(
        ros_node, tmp_path):
    """Issue 13, attack 4: a 999,990-value record with valid labels on
    /robot_1/radio/neighbour_broadcasts once replaced the relay's bundle and stalled the
    trial. The controller now refuses it before decoding it (more records than the
    trial has robots), says so on /diagnostics, and the trial is the clean one."""
    node, executor = ros_node
    diagnostics = []
    node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, EXCHANGE_QOS)
    path = short_scenario(tmp_path, duration_s=3.0)
    out = tmp_path / 'trial'
    runner = run_trial(path, out)
    topic = '/robot_1/radio/neighbour_broadcasts'
    try:
        # The controller and the recorder subscribe to it.
        assert wait_for_subscribers(node, executor, [topic], timeout=60.0, count=2)
        stranger = play(node, executor, Float64MultiArray, topic,
                        [oversized_record(BROADCAST_FIELDS, fill=0.02 * k) for k in (1, 2)],
                        0.3)
        # Gone, so that the recorder's drain does not wait for it (the NaN test has that).
        node.destroy_publisher(stranger)
        output, _ = runner.communicate(timeout=300)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    assert runner.returncode == 0, output[-3000:]
    assert 'Traceback' not in output
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) == 0.0
    spin_until(executor, lambda: refusals(diagnostics, '/robot_1/formation_controller',
                                          'radio/neighbour_broadcasts') >= 1, 5.0)
    assert refusals(diagnostics, '/robot_1/formation_controller',
                    'radio/neighbour_broadcasts') >= 1
    assert json.loads((out / 'provenance.json').read_text())['finished'] is True


def robot_1_dynamics(ros_processes, ros_node, tmp_path, mode, *overrides):
    """Robot 1's dynamics node (swap4_realtime_workaround: wheel torques, 40 N m limit)
    in ``mode``, active; returns the node, executor and what it publishes."""
    node, executor = ros_node
    args = ['-p', f'mode:={mode}', '-p', f'use_sim_time:={mode == "lockstep"}']
    for override in overrides:
        args += ['-p', override]
    start_robot_1(ros_processes, tmp_path, *args, executables=(('robot_sim_node', 'robot_sim'),))
    heard = {'odom': [], 'wheels': [], 'diagnostics': []}
    node.create_subscription(Odometry, '/robot_1/odom',
                             lambda msg: heard['odom'].append(planar_state(msg)), EXCHANGE_QOS)
    node.create_subscription(JointState, '/robot_1/joint_states', lambda msg: heard['wheels'].append(
        (seconds(msg.header.stamp), tuple(msg.effort))), EXCHANGE_QOS)
    node.create_subscription(DiagnosticArray, '/diagnostics', heard['diagnostics'].append,
                             EXCHANGE_QOS)
    fqn = ['/robot_1/robot_sim']
    change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, Transition.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, ['/robot_1/cmd_wheel_torque'])
    return node, executor, heard


def test_a_torque_beyond_the_sanity_bound_never_reaches_a_running_robot(ros_processes, ros_node,
                                                                        tmp_path):
    """Realtime: torques of 2.19e16 N m (the divergence of issue 13's attack 2) and
    1e7 N m on cmd_wheel_torque are refused and counted; the robot, which has accepted
    nothing, applies zero torque and stays at rest; a 30 N m command then moves it."""
    node, executor, heard = robot_1_dynamics(ros_processes, ros_node, tmp_path, 'realtime')
    huge = [wheel_command(0.0, 2.19e16, 1.0), wheel_command(0.0, 5.0, -1e7)] * 10
    publisher = play(node, executor, JointState, '/robot_1/cmd_wheel_torque', huge, 0.05)
    assert spin_until(executor, lambda: refusals(heard['diagnostics'], '/robot_1/robot_sim',
                                                 'cmd_wheel_torque') == 20, 5.0)
    assert len(heard['odom']) > 10
    assert all(v == 0.0 and w == 0.0 for *_, v, w in heard['odom'])
    assert all(effort == (0.0, 0.0) for _, effort in heard['wheels'])
    # Sent for a while (by the same publisher), so that a late timer tick does not find
    # the first one stale.
    for _ in range(10):
        publisher.publish(wheel_command(0.0, 30.0, 30.0))
        spin_until(executor, lambda: False, 0.05)
    assert spin_until(executor, lambda: any(v > 0.1 for *_, v, _ in heard['odom']), 5.0)


def test_lockstep_a_refused_torque_gives_its_period_the_last_accepted_one(ros_processes,
                                                                           ros_node, tmp_path):
    """Lockstep, bound 100 N m: the command of period 1 (500 N m) is refused and the
    period goes on under period 0's, as the centralized simulation runs it (no stall);
    the next one within the bound is taken."""
    node, executor, heard = robot_1_dynamics(ros_processes, ros_node, tmp_path, 'lockstep',
                                             'torque_sanity_bound_nm:=100.0')
    clock = node.create_publisher(Clock, '/clock', EXCHANGE_QOS)
    commands = node.create_publisher(JointState, '/robot_1/cmd_wheel_torque', EXCHANGE_QOS)
    assert wait_for_subscribers(node, executor, ['/clock'])
    clock.publish(Clock(clock=stamp(0.0)))

    def states_after(n):
        return spin_until(executor, lambda: min(len(heard['odom']), len(heard['wheels'])) >= n,
                          10.0)
    assert states_after(1)
    for k, torques in enumerate([(30.0, 30.0), (500.0, 30.0), (20.0, -20.0)]):
        commands.publish(wheel_command(0.02 * k, *torques))
        assert states_after(k + 2), heard['odom']
    assert [round(t, 3) for t, *_ in heard['odom'][:4]] == [0.0, 0.02, 0.04, 0.06]
    assert [effort for _, effort in heard['wheels'][1:4]] == [(30.0, 30.0), (30.0, 30.0),
                                                              (20.0, -20.0)]
    assert refusals(heard['diagnostics'], '/robot_1/robot_sim', 'cmd_wheel_torque') == 1


def until_after_exit(process, seconds, msg):
    """``msg`` again and again until ``seconds`` after ``process`` has exited."""
    end = None
    while end is None or time.monotonic() < end:
        if end is None and process.poll() is not None:
            end = time.monotonic() + seconds
        yield msg


def test_a_stranger_still_publishing_after_the_trial_does_not_hold_the_bag_open(
        ros_node, tmp_path):
    """A foreign publisher on a recorded topic (/robot_1/internals, every 50 ms, from the
    start of the trial until a second after the runner has exited; stamped outside the
    trial, so the runner refuses it): the recorder closes after its bounded drain, the
    bag is complete and readable, the runner exits 0 and names the busy topic instead of
    "every topic recorded", and the result equals the clean run."""
    node, executor = ros_node
    path = short_scenario(tmp_path, duration_s=3.0)
    out = tmp_path / 'trial'
    log = tmp_path / 'runner.log'
    with open(log, 'w') as stream:
        runner = subprocess.Popen([sys.executable, '-m', 'formation_trials.programs.run',
                                   str(path), '--out', str(out), '--quiet'],
                                  stdout=stream, stderr=subprocess.STDOUT, text=True)
    stray = pack_records(INTERNAL_FIELDS, [[100.0] + [0.0] * (len(INTERNAL_FIELDS) - 1)])
    try:
        # The runner and the recorder subscribe to it.
        assert wait_for_subscribers(node, executor, ['/robot_1/internals'], timeout=60.0,
                                    count=2), log.read_text()
        play(node, executor, Float64MultiArray, '/robot_1/internals',
             until_after_exit(runner, 1.0, stray), 0.05)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    output = log.read_text()
    assert runner.returncode == 0, output[-3000:]
    assert 'Traceback' not in output and 'every topic recorded' not in output
    said = [line for line in output.splitlines() if 'still publishing when it closed' in line]
    assert len(said) == 1 and said[0].endswith(': /robot_1/internals'), output[-3000:]
    metadata = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())
    busy = metadata['rosbag2_bagfile_information']['custom_data'][STILL_PUBLISHING_KEY]
    assert busy.split(',') == ['/robot_1/internals']
    odometry_count = sum(topic == '/robot_1/odom'
                         for topic, _ in read_ros2_messages(out / 'bag' / 'bag.mcap'))
    assert odometry_count >= 150
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) == 0.0
    provenance = json.loads((out / 'provenance.json').read_text())
    assert provenance['runner_refused'].get('/robot_1/internals', 0) >= 1
