"""Attacks through the real processes: a stranger's messages do not crash a trial and
do not reach its record (the attack driver is tests/attacks.py)."""

import json
import math
import subprocess
import sys

from nav_msgs.msg import Odometry

from attacks import play
from formation_controller.scenario import load_scenario
from formation_controller.simulation import simulate
from robot_sim_node.conversions import odometry
from trial_checks import largest_difference, short_scenario, wait_for_subscribers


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
