"""Attacks through the real processes: a stranger's messages do not crash a trial and
do not reach its record (the attack driver is tests/attacks.py)."""

import json
import math
import subprocess
import sys
import time

import yaml
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray

from attacks import play
from formation_common.records import pack_records
from formation_controller.conversions import INTERNAL_FIELDS
from formation_controller.scenario import load_scenario
from formation_controller.simulation import simulate
from formation_trials.recorder import STILL_PUBLISHING_KEY
from robot_sim_node.conversions import odometry
from trial_checks import largest_difference, read_ros2_messages, short_scenario, \
    wait_for_subscribers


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
