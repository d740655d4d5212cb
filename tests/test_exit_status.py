"""One exit status (formation_trials.exit_status): the pure function's order, and
``provenance.json`` holding the status the process exits with, for the case that
is only found in the metrics, a collision without a divergence, centralized and in
a lockstep trial of real processes."""

import json
import subprocess
import sys

import pytest

from formation_trials.exit_status import (EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK,
                                          EXIT_STARVED, EXIT_UNSAFE, TrialOutcome,
                                          exit_status, finished)
from trial_checks import robot, scenario_data, scenario_file

DIVERGED = {'robot': 1, 't_s': 2.0, 'reason': 'speed'}


@pytest.mark.parametrize('outcome, status', [
    (TrialOutcome(), EXIT_OK),
    (TrialOutcome(collisions=3), EXIT_UNSAFE),
    (TrialOutcome(diverged=DIVERGED), EXIT_UNSAFE),
    (TrialOutcome(stops={'robot_1': 'clearance 0.1 m'}), EXIT_UNSAFE),
    (TrialOutcome(unsafe='second publisher'), EXIT_UNSAFE),
    (TrialOutcome(died=('robot_2/robot_sim',), collisions=3), EXIT_FAILURE),
    (TrialOutcome(unclean_stop=True), EXIT_FAILURE),
    (TrialOutcome(unclean_stop=True, diverged=DIVERGED), EXIT_UNSAFE),
    (TrialOutcome(failure='stalled at t = 1.0 s', collisions=1), EXIT_FAILURE),
    (TrialOutcome(interrupted=True, failure='stalled'), EXIT_INTERRUPTED),
    # What a starved trial recorded is the machine's: that outranks its unsafe end.
    (TrialOutcome(starved='could not keep real time', collisions=2,
                  stops={'robot_1': 'clearance'}), EXIT_STARVED),
    (TrialOutcome(starved='could not keep real time', died=('robot_2/robot_sim',)), EXIT_FAILURE),
])
def test_the_strongest_observation_decides(outcome, status):
    assert exit_status(outcome) == status
    assert finished(status) == (status in (EXIT_OK, EXIT_UNSAFE))


def colliding_pair(tmp_path):
    """Robots 1 and 3 of swap4 crossing under ``potential_field`` with (almost) no
    repulsion: they overlap from about 2.1 s on, and nothing diverges."""
    data = scenario_data('swap4')
    scenario = scenario_file(tmp_path, 'swap4', duration_s=3.0, control_period_s=0.02,
                             controller={'type': 'potential_field', 'repulsion_gain': 1e-9},
                             robots=[robot(data, 1), robot(data, 3)])
    return scenario


def run(program, scenario, out, *options):
    return subprocess.run([sys.executable, '-m', f'formation_trials.programs.{program}',
                           str(scenario), '--out', str(out), '--quiet', *options],
                          capture_output=True, text=True, timeout=300, check=False)


def outputs(out):
    return (json.loads((out / 'provenance.json').read_text()),
            json.loads((out / 'metrics.json').read_text()))


def test_a_collision_only_simulation_exits_1_and_says_so(tmp_path):
    done = run('simulate', colliding_pair(tmp_path), tmp_path / 'out')
    provenance, metrics = outputs(tmp_path / 'out')
    assert metrics['collisions'] > 0 and metrics['diverged'] is False
    assert done.returncode == provenance['exit_status'] == EXIT_UNSAFE, done.stderr[-2000:]
    assert 'COLLISION samples' in done.stderr


def test_a_collision_only_trial_exits_1_and_provenance_says_1(ros_domain, tmp_path):
    done = run('run', colliding_pair(tmp_path), tmp_path / 'out', '--no-bag')
    provenance, metrics = outputs(tmp_path / 'out')
    assert metrics['collisions'] > 0 and metrics['diverged'] is False
    assert done.returncode == provenance['exit_status'] == EXIT_UNSAFE, done.stderr[-2000:]
    assert provenance['finished'] is True
    assert 'COLLISION samples' in done.stderr and 'Traceback' not in done.stderr
