"""Live that fails safe (issue 24), each through real processes since the process
boundary is the point: a robot's own proximity stop holds where the law would let
two robots through each other and no central monitor runs; and a trial starved of
CPU (pinned to one core beside two busy processes) either keeps its rate or is
ended with exit 4 and one line that says it could not keep real time, never a
collision and never exit 0 below the rate bound."""

import json
import subprocess
import sys

import pytest

from formation_trials.exit_status import EXIT_OK, EXIT_STARVED, EXIT_UNSAFE
from trial_checks import SUITE_RATE_BOUND, robot, scenario_data, scenario_file


def outcome(out):
    return json.loads((out / 'metrics.json').read_text())


@pytest.mark.live
def test_the_robots_own_proximity_stop_holds_where_the_law_lets_them_collide(ros_processes, tmp_path):
    """Robots 1 and 3 of swap4 under potential_field with (almost) no repulsion overlap
    from about 2.1 s on (tests/test_exit_status.py); realtime, without the collision
    monitor, each robot's own stop brakes it short of a_ij, and the runner says so."""
    data = scenario_data('swap4')
    path = scenario_file(tmp_path, 'swap4', duration_s=4.0, control_period_s=0.02,
                         controller={'type': 'potential_field', 'repulsion_gain': 1e-9},
                         robots=[robot(data, 1), robot(data, 3)])
    out = tmp_path / 'trial'
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out', str(out),
                                      '--realtime', '--quiet', '--no-bag',
                                      '--no-collision-monitor', *SUITE_RATE_BOUND, timeout=300)
    assert result.returncode == EXIT_UNSAFE, result.stderr[-3000:]
    assert 'its own proximity stop: proximity stop' not in result.stderr
    assert 'its own proximity stop: robot' in result.stderr
    metrics = outcome(out)
    assert metrics['collisions'] == 0
    assert metrics['min_clearance_m'] > 0.0


@pytest.mark.live
def test_a_starved_trial_keeps_its_rate_or_is_ended_saying_so(ros_processes, tmp_path):
    """The whole trial on one core beside two busy processes (taskset -c 0)."""
    path = scenario_file(tmp_path, 'swap4_realtime', duration_s=8.0,
                         torque_loop={'at': 'robot', 'period_s': 0.001}, neighbour_prediction=True)
    out = tmp_path / 'trial'
    pin = ['taskset', '-c', '0']
    busy = [subprocess.Popen([*pin, sys.executable, '-c', 'while True: pass']) for _ in range(2)]
    try:
        result = subprocess.run([*pin, sys.executable, '-m', 'formation_trials.programs.run',
                                 str(path), '--out', str(out), '--realtime', '--quiet', '--no-bag'],
                                env=ros_processes.env, capture_output=True, text=True,
                                timeout=300, check=False)
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
    metrics = outcome(out)
    timing = metrics['timing']
    rates = timing['control_rate_hz'].values()
    print(f'\nstarved: exit {result.returncode}, control rate {min(rates):.1f}-{max(rates):.1f} Hz, '
          f'worst lateness {timing["worst_lateness"]}')
    assert metrics.get('collisions', 0) == 0
    assert timing['worst_lateness'] is not None
    if result.returncode == EXIT_STARVED:
        lines = [line for line in result.stderr.splitlines() if 'could not keep real time' in line]
        assert len(lines) == 1 and 'formation_controller' in lines[0] and 'Hz of its 50 Hz' in lines[0]
        assert timing['starved'] in lines[0]
    else:
        assert result.returncode == EXIT_OK, result.stderr[-3000:]
        assert min(rates) >= 0.8 * 50.0
