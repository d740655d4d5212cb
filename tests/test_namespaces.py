"""Robots in namespaces other than ``/robot_<id>``: the scenario's ``robot_namespace``
reaches the runner, the nodes outside the robots (relay, clock, collision monitor:
their ``robot_namespace_format`` parameter), the containers, the recorder and the
tools."""

import re
import shlex
import subprocess
import sys

import pytest
import yaml

from formation_common import names
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_safety.e_stop import deliveries
from formation_tools.bag import bag_contents
from formation_trials.params import node_params
from trial_checks import largest_difference, short_scenario

FLEET = '/fleet/tb3_{id}'


def test_the_format_names_every_robot_and_refuses_what_cannot_be_a_namespace():
    robots = names.RobotNames(FLEET)
    assert robots.namespace(7) == '/fleet/tb3_7'
    assert robots.topic(7, names.ODOM) == '/fleet/tb3_7/odom'
    assert names.namespace_format_refusal(FLEET) is None
    for bad in ('/fleet/tb3', '/fleet/{id}', 'tb3_{id}', '/tb3_{id}/', '/a b_{id}', 3):
        assert names.namespace_format_refusal(bad), bad


def test_params_put_every_node_in_the_scenarios_namespaces(tmp_path):
    scenario = load_scenario(short_scenario(tmp_path, robot_namespace=FLEET))
    params = node_params(scenario, 'lockstep')
    assert '/fleet/tb3_3/formation_controller' in params and '/robot_3/robot_sim' not in params
    for node in (names.RELAY_NODE, names.CLOCK_NODE, names.COLLISION_MONITOR_NODE):
        assert params['/' + node][names.ROBOT_NAMESPACE_PARAM] == FLEET
    assert '/fleet/tb3_2/robot_sim' in params['/' + names.LIFECYCLE_MANAGER_NODE][
        names.MANAGER_NODE_NAMES_PARAM]
    assert deliveries('release', [2], names.RobotNames(FLEET)) == [
        ('/fleet/tb3_2/safety_stop', False)]


@pytest.mark.parametrize('layout', ['per-node', '2'])
def test_print_commands_start_the_robots_in_their_namespaces(tmp_path, layout):
    path = short_scenario(tmp_path, robot_namespace=FLEET)
    result = subprocess.run([sys.executable, '-m', 'formation_trials.programs.run', str(path),
                             '--out', str(tmp_path / 'out'), '--print-commands', '--processes',
                             layout], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert 'ros2 lifecycle set /fleet/tb3_4/formation_controller activate' in lines
    runs = [shlex.split(line) for line in lines if line.startswith('ros2 run ')]
    if layout == 'per-node':
        assert sum('__ns:=/fleet/tb3_1' in words for words in runs) == 2
    else:
        containers = [words for words in runs if words[3] == 'trial_container']
        assert len(containers) == 2
        assert all(words[words.index('--robot-namespace') + 1] == FLEET for words in containers)
    assert not any(re.search(r'/robot_\d', line) for line in lines)


def test_a_trial_in_other_namespaces_equals_the_centralized_simulation(ros_processes,
                                                                      tmp_path):
    """Lockstep, the robots two to a container: the same bits as the centralized
    simulation, every robot topic recorded in its namespace."""
    path = short_scenario(tmp_path, robot_namespace=FLEET)
    out = tmp_path / 'trial'
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out',
                                      str(out), '--quiet', '--processes', '2', timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) == 0.0
    topics = bag_contents(out / 'bag').topics
    assert topics['/fleet/tb3_1/odom'][1] > 0 and topics['/fleet/tb3_4/internals'][1] > 0
    assert not any(re.match(r'/robot_\d', topic) for topic in topics)
    params = yaml.safe_load((out / 'params.yaml').read_text())
    assert params['/range_relay']['ros__parameters'][names.ROBOT_NAMESPACE_PARAM] == FLEET
