"""Attacks through the real processes: a stranger's messages do not crash a trial, do
not reach its record and do not reach a motor (the attack driver is tests/attacks.py)."""

import json
import math
import subprocess
import sys
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import Transition
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from formation_interfaces.msg import ControllerInternals, NeighbourBroadcasts, ReferenceSample

from attacks import answer, oversized_bundle, play
from formation_common import names
from formation_common.qos import EXCHANGE_QOS
from formation_common.codecs import (
    odometry, planar_state, reference_from_msg,
    reference_to_msg, seconds, stamp, wheel_command)
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_tools.lifecycle_client import change_states
from formation_lab.metrics import compute_metrics
from formation_lab.samples import read_samples_csv, write_samples_csv
from formation_trials.outputs import write_metrics_json
from formation_trials.recorder import STILL_PUBLISHING_KEY
from test_distributed import start_robot_1
from trial_checks import (DIAGNOSTICS_LISTEN_QOS, largest_difference, latest_status,
                          read_ros2_messages,
                          short_scenario, spin_until, wait_for_subscribers)


def refusals(diagnostics, node_name, topic):
    """The count of ``topic``'s refusals in the latest /diagnostics status of ``node_name``."""
    counts = [int(kv.value) for msg in diagnostics for status in msg.status
              if status.name == node_name for kv in status.values
              if kv.key == f'rejected {topic}']
    return counts[-1] if counts else 0


def active(diagnostics, node_name):
    """Whether the latest /diagnostics status of ``node_name`` says it is active."""
    status = latest_status(diagnostics, node_name)
    return status is not None and any(
        kv.key == names.LIFECYCLE_STATE_KEY and kv.value == 'active' for kv in status.values)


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
    """Issue 13, attack 4: a bundle of a million values (55,555 well-formed
    broadcasts) on /robot_1/radio/neighbour_broadcasts once replaced the relay's bundle
    and stalled the trial. The controller refuses it before decoding it (more
    broadcasts than the trial has robots), says so on /diagnostics, and the trial is
    the clean one."""
    node, executor = ros_node
    diagnostics = []
    node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, DIAGNOSTICS_LISTEN_QOS)
    path = short_scenario(tmp_path, duration_s=3.0)
    out = tmp_path / 'trial'
    runner = run_trial(path, out)
    topic = '/robot_1/radio/neighbour_broadcasts'
    try:
        # The controller and the recorder subscribe to it.
        assert wait_for_subscribers(node, executor, [topic], timeout=60.0, count=2)
        # An inactive node ignores its inputs: the attack must meet an active one.
        assert spin_until(executor, lambda: active(diagnostics, '/robot_1/formation_controller'),
                          60.0)
        stranger = play(node, executor, NeighbourBroadcasts, topic,
                        [oversized_bundle(fill=0.02 * k) for k in (1, 2)], 0.3)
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
                             DIAGNOSTICS_LISTEN_QOS)
    fqn = ['/robot_1/robot_sim']
    change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, Transition.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, ['/robot_1/cmd_wheel_torque'])
    return node, executor, heard


@pytest.mark.live
def test_a_torque_beyond_the_sanity_bound_never_reaches_a_running_robot(ros_processes, ros_node,
                                                                        tmp_path):
    """Realtime: torques of 2.19e16 N m (the divergence of issue 13's attack 2) and
    1e7 N m on cmd_wheel_torque are refused and counted; the robot, which has accepted
    nothing, applies zero torque and stays at rest; a 30 N m command then moves it."""
    node, executor, heard = robot_1_dynamics(ros_processes, ros_node, tmp_path, 'realtime')
    huge = [wheel_command(0.0, 2.19e16, 1.0), wheel_command(0.0, 5.0, -1e7)] * 10
    publisher = play(node, executor, JointState, '/robot_1/cmd_wheel_torque', huge, 0.05)
    # The count comes with the 1 Hz status: 5 s was too short twice under load.
    assert spin_until(executor, lambda: refusals(heard['diagnostics'], '/robot_1/robot_sim',
                                                 'cmd_wheel_torque') == 20, 15.0)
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


@pytest.mark.live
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
    stray = ControllerInternals(t_s=100.0)
    try:
        # The runner and the recorder subscribe to it.
        assert wait_for_subscribers(node, executor, ['/robot_1/internals'], timeout=60.0,
                                    count=2), log.read_text()
        play(node, executor, ControllerInternals, '/robot_1/internals',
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


# --- a second publisher on a topic of one trusted source --------------------------------

def start_runner(path, out, log_path):
    """The trial runner of ``path`` into ``out`` as its own process, its output in ``log_path``."""
    log = open(log_path, 'w')
    return subprocess.Popen([sys.executable, '-m', 'formation_trials.programs.run', str(path),
                             '--out', str(out), '--quiet'],
                            stdout=log, stderr=subprocess.STDOUT, text=True)


class Heard:
    """The latest trial time [s] the stranger heard, and whether the trial is over for
    it: the runner ended, or its last period has come (the stranger then leaves, as
    the recorder waits for a recorded topic's publishers to go before it closes)."""

    def __init__(self, runner, duration_s):
        self.runner = runner
        self.duration_s = duration_s
        self.t = 0.0

    def __call__(self):
        return self.runner.poll() is not None or self.t >= self.duration_s - 1e-9


def finish(runner, log_path, timeout=300):
    """Wait for the runner; its exit status and output."""
    try:
        runner.wait(timeout=timeout)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    return runner.returncode, Path(log_path).read_text()


def listen_to_diagnostics(node):
    """``{node name: [DiagnosticStatus, ...]}``, filled while the test spins."""
    heard = defaultdict(list)

    def on_diagnostics(msg):
        for status in msg.status:
            heard[status.name].append(status)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, DIAGNOSTICS_LISTEN_QOS)
    return heard


def reported(statuses, key):
    """The value of ``key`` in the last of ``statuses`` that has it, or None."""
    values = [v.value for status in statuses for v in status.values if v.key == key]
    return values[-1] if values else None


def equals_clean_run(out, path, tmp_path):
    """samples.csv is that of the centralized simulation (which a clean lockstep trial
    equals): every column bit for bit, but the heading, which the odometry carries as
    a quaternion; and so are the figures of metrics.json."""
    central = simulate(load_scenario(path))
    clean = tmp_path / 'clean'
    clean.mkdir()
    write_samples_csv(central, clean / 'samples.csv')
    trial, reference = read_samples_csv(out / 'samples.csv'), read_samples_csv(clean / 'samples.csv')
    assert sorted(trial) == sorted(reference)
    for rid, columns in reference.items():
        for name, values in columns.items():
            if name == 'yaw':
                assert np.allclose(trial[rid][name], values, rtol=0.0, atol=1e-12)
            else:
                assert np.array_equal(trial[rid][name], values), (rid, name)
    write_metrics_json(compute_metrics(central), clean / 'metrics.json')
    metrics = json.loads((out / 'metrics.json').read_text())
    for key, value in json.loads((clean / 'metrics.json').read_text()).items():
        assert same_figures(metrics[key], value), key


def same_figures(value, expected):
    """Whether two JSON values are equal, numbers to the last few bits."""
    if isinstance(expected, dict):
        return value.keys() == expected.keys() and all(
            same_figures(value[key], expected[key]) for key in expected)
    if isinstance(expected, list):
        return len(value) == len(expected) and all(map(same_figures, value, expected))
    if isinstance(expected, float) and isinstance(value, (int, float)):
        return value == pytest.approx(expected, rel=1e-9, abs=1e-12)
    return value == expected


def test_odometry_of_a_second_publisher_in_another_frame_is_refused_everywhere(ros_node, tmp_path):
    """The attack that once let the last message win: the real stamp, x + 3 m, frame
    'garbage', on /robot_1/odom, each right after the dynamics node's own."""
    node, executor = ros_node
    diagnostics = listen_to_diagnostics(node)
    # The stranger stays for 4.8 s of trial time, longer than a second of wall time
    # even at full lockstep speed: each node looks at its inputs' publishers once a
    # second (a 1.5 s stranger once came and went between two looks).
    path = short_scenario(tmp_path, duration_s=5.0)
    out, log = tmp_path / 'trial', tmp_path / 'runner.log'
    runner = start_runner(path, out, log)

    heard = Heard(runner, 5.0)

    def forged(msg):
        heard.t = seconds(msg.header.stamp)
        if heard.t < 0.2:
            return None
        msg.header.frame_id = 'garbage'
        msg.pose.pose.position.x += 3.0
        return msg
    sent = answer(node, executor, Odometry, '/robot_1/odom', Odometry, '/robot_1/odom', forged,
                  heard)
    status, output = finish(runner, log)
    assert status == 0, output[-3000:]
    assert sent > 10 and 'Traceback' not in output
    equals_clean_run(out, path, tmp_path)
    provenance = json.loads((out / 'provenance.json').read_text())
    assert provenance['runner_refused']['/robot_1/odom'] >= 1
    assert provenance['second_publishers'] == {'/robot_1/odom': ['/test_probe']}
    assert '/robot_1/odom has a second publisher: /test_probe' in output
    # Each node that takes it noticed the stranger and refused its messages.
    assert reported(diagnostics['/robot_1/formation_controller'], 'rejected odom')
    for name in ('/robot_1/formation_controller', '/range_relay', '/lockstep_clock'):
        assert reported(diagnostics[name], 'second publisher /robot_1/odom') == '/test_probe'
    for name in ('/range_relay', '/lockstep_clock'):
        assert reported(diagnostics[name], 'rejected /robot_1/odom')


def test_a_second_publisher_of_wheel_torques_brakes_the_robot_and_ends_the_trial(
        ros_node, tmp_path):
    """300 N m on /robot_2/cmd_wheel_torque, stamped for the period robot 2's dynamics
    node integrates next: within what the law itself commands, so no bound stops it.
    The second publisher does: the robot brakes, the runner exits 1 naming both."""
    node, executor = ros_node
    diagnostics = listen_to_diagnostics(node)
    path = short_scenario(tmp_path, duration_s=5.0)
    out, log = tmp_path / 'trial', tmp_path / 'runner.log'
    runner = start_runner(path, out, log)

    heard = Heard(runner, 5.0)

    def torque(msg):
        heard.t = seconds(msg.header.stamp)
        return wheel_command(heard.t, 300.0, 300.0) if heard.t >= 0.5 else None
    sent = answer(node, executor, Odometry, '/robot_2/odom', JointState,
                  '/robot_2/cmd_wheel_torque', torque, heard)
    status, output = finish(runner, log)
    assert status == 1, output[-3000:]
    assert sent >= 1 and 'Traceback' not in output
    assert ('UNSAFE: /robot_2/cmd_wheel_torque has a second publisher: /test_probe '
            '(expected only /robot_2/formation_controller)') in output
    statuses = diagnostics['/robot_2/robot_sim']
    # Statuses still queued while the test waited for the runner without spinning.
    spin_until(executor, lambda: reported(statuses, 'second publisher /robot_2/cmd_wheel_torque'),
               5.0)
    assert reported(statuses, 'second publisher /robot_2/cmd_wheel_torque') == '/test_probe'
    assert statuses[-1].level == DiagnosticStatus.ERROR
    # No stranger's torque reached the wheels: robot 2 was never faster than the law
    # drives it in the clean run, and the trial ended well before its end (as early as
    # the period the stranger joined in, t = 0.5 s, when its first look sees it).
    samples = read_samples_csv(out / 'samples.csv')[2]
    clean = simulate(load_scenario(path))
    assert 0.5 <= samples['t'][-1] < 5.0
    assert np.max(np.abs(samples['v'])) <= np.max(np.abs(clean.v[:, clean.robot_ids.index(2)])) + 1e-9
    provenance = json.loads((out / 'provenance.json').read_text())
    assert provenance['exit_status'] == 1
    assert provenance['second_publishers'] == {'/robot_2/cmd_wheel_torque': ['/test_probe']}


def test_a_spoofed_reference_is_refused_and_never_recorded(ros_node, tmp_path):
    """Each reference sample sent again 100 m off once the next one has come: the
    controllers refuse it (its period is past; the attack once reached the record
    only), and the runner keeps the first of each period, so the record is the
    clean run's, x_ref too. (An echo sent at once can beat the generator's own
    sample to a node of a loaded machine, and then wins the period: first valid is
    whichever came first.)"""
    node, executor = ros_node
    diagnostics = listen_to_diagnostics(node)
    path = short_scenario(tmp_path, duration_s=2.0)
    out, log = tmp_path / 'trial', tmp_path / 'runner.log'
    runner = start_runner(path, out, log)
    heard, previous = Heard(runner, 2.0), []

    def spoofed(msg):
        previous.append(reference_from_msg(msg))
        heard.t = previous[-1].t
        if len(previous) < 2 or previous[-2].t < 0.5:
            return None
        return reference_to_msg(replace(previous[-2], x=previous[-2].x + 100.0))
    sent = answer(node, executor, ReferenceSample, '/reference', ReferenceSample,
                  '/reference', spoofed, heard)
    status, output = finish(runner, log)
    assert status == 0, output[-3000:]
    assert sent > 10 and 'Traceback' not in output
    equals_clean_run(out, path, tmp_path)
    provenance = json.loads((out / 'provenance.json').read_text())
    assert provenance['runner_refused']['/reference'] >= 1
    assert provenance['second_publishers'] == {'/reference': ['/test_probe']}
    for rid in (1, 2, 3, 4):
        statuses = diagnostics[f'/robot_{rid}/formation_controller']
        assert reported(statuses, 'rejected /reference')
        assert reported(statuses, 'second publisher /reference') == '/test_probe'
