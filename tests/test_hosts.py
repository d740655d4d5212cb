"""Robots on hosts of their own (formation_trials.hosts): each robot's nodes in a Linux
network namespace of its own, the shared nodes and the runner in another, Fast DDS
over UDP across a bridge. The plan and the environment in-process; trials across
hosts in real processes where namespaces can be made (root): lockstep equals the
centralized simulation with either discovery, a realtime trial is safe, and a robot
whose link goes down for 2 s brakes, is reported and rejoins."""

import json
import subprocess
import sys
import time

import pytest

from formation_lab.samples import read_samples_csv
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_trials.exit_status import EXIT_OK
from formation_trials.hosts import (
    SHARED_ADDRESS, HostsError, discovery_environment, host_of, hosts_refusal,
    namespaces_refusal, plan_hosts)
from trial_checks import (
    SUITE_RATE_BOUND, largest_difference, scenario_file, short_scenario, wait_for_line)

CANNOT = namespaces_refusal()
needs_namespaces = pytest.mark.skipif(CANNOT is not None, reason=CANNOT or '')


def test_each_robot_gets_a_host_of_its_own_and_the_rest_share_one():
    hosts = plan_hosts(7, [1, 2, 12])
    assert [(h.name, h.netns, h.address) for h in hosts.values()] == [
        ('shared', 'ft7-shared', SHARED_ADDRESS), ('robot_1', 'ft7-robot_1', '10.77.0.11'),
        ('robot_2', 'ft7-robot_2', '10.77.0.12'), ('robot_12', 'ft7-robot_12', '10.77.0.22')]
    assert host_of('/robot_12', hosts).name == 'robot_12'
    assert host_of('', hosts).name == host_of('/robot_99', hosts).name == 'shared'
    with pytest.raises(HostsError, match='id of 0 to 240'):
        plan_hosts(7, [241])


def test_hosts_talk_over_udp_only_and_discover_as_asked():
    assert discovery_environment('multicast') == {
        'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    server = discovery_environment('server', super_client=True)
    assert server['ROS_DISCOVERY_SERVER'] == f'{SHARED_ADDRESS}:11811'
    assert server['ROS_SUPER_CLIENT'] == 'TRUE'
    assert 'ROS_SUPER_CLIENT' not in discovery_environment('server')


def test_a_layout_that_cannot_be_split_over_hosts_is_refused():
    assert hosts_refusal(None, 'one', [3]) is None
    assert 'one process per node' in hosts_refusal('multicast', 'one', [])
    assert 'one process per node' in hosts_refusal('multicast', 'per-node', [2])


def run_trial(path, out, *extra, domain_id=None, timeout=300):
    command = [sys.executable, '-m', 'formation_trials.programs.run', str(path), '--out',
               str(out), '--quiet', '--hosts', 'namespaces', *extra]
    if domain_id is not None:
        command += ['--domain-id', str(domain_id)]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False)


@needs_namespaces
# In the live tests' group: 12 processes across namespaces load the machine as a live
# test does, so one never runs beside a live test.
@pytest.mark.xdist_group('live')
@pytest.mark.parametrize('discovery', ['multicast', 'server'])
def test_a_lockstep_trial_across_hosts_equals_the_centralized_simulation(tmp_path, discovery):
    path = short_scenario(tmp_path, duration_s=2.0)
    out = tmp_path / 'trial'
    result = run_trial(path, out, '--discovery', discovery)
    assert result.returncode == EXIT_OK, result.stderr[-3000:]
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) == 0.0
    hosts = json.loads((out / 'provenance.json').read_text())['hosts']
    assert [h['name'] for h in hosts] == ['shared', 'robot_1', 'robot_2', 'robot_3', 'robot_4']
    assert hosts[1]['nodes'] == ['/robot_1/robot_sim', '/robot_1/formation_controller']
    assert '/trial_recorder' in hosts[0]['nodes'] and '/trial_runner' in hosts[0]['nodes']
    assert ('fast-discovery-server' in hosts[0]['nodes']) == (discovery == 'server')
    # Its namespaces are gone (another test's trial may have its own meanwhile).
    domain = json.loads((out / 'provenance.json').read_text())['ros_domain_id']
    listed = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
    assert not [line for line in listed.splitlines() if line.startswith(f'ft{domain}-')]


@needs_namespaces
@pytest.mark.live
def test_a_realtime_trial_across_hosts_is_safe(tmp_path):
    path = scenario_file(tmp_path, 'swap4_realtime', duration_s=10.0)
    out = tmp_path / 'trial'
    result = run_trial(path, out, '--realtime', '--no-bag', *SUITE_RATE_BOUND)
    assert result.returncode == EXIT_OK, result.stderr[-3000:]
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['collisions'] == 0 and not metrics['diverged']
    assert metrics['duration_s'] >= 9.0


@needs_namespaces
@pytest.mark.live
def test_a_robot_whose_link_goes_down_for_2_s_brakes_is_reported_and_rejoins(tmp_path):
    """Robot 2's host loses its link to the bridge for 2 s, 3 s into a realtime trial:
    cut off from the reference and its neighbours, its controller stops it within the
    reference timeout (it brakes); the runner says robot 2 fell silent and came back;
    once the link is up the law runs again and the trial ends without collision."""
    path = scenario_file(tmp_path, 'swap4_realtime', duration_s=12.0)
    out, log = tmp_path / 'trial', tmp_path / 'runner.log'
    domain = 90 + (hash(str(tmp_path)) % 40)
    with open(log, 'w') as stream:
        runner = subprocess.Popen(
            [sys.executable, '-m', 'formation_trials.programs.run', str(path), '--out', str(out),
             '--hosts', 'namespaces', '--realtime', '--no-bag', '--no-collision-monitor',
             *SUITE_RATE_BOUND, '--domain-id', str(domain)],
            stdout=stream, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_for_line(log, 't =     0.0 s', 120.0, runner), log.read_text()[-3000:]
        time.sleep(3.0)
        link = ['ip', '-n', f'ft{domain}-shared', 'link', 'set', 'r2']
        subprocess.run([*link, 'down'], check=True)
        time.sleep(2.0)
        subprocess.run([*link, 'up'], check=True)
        runner.wait(180)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    output = log.read_text()
    assert runner.returncode in (EXIT_OK, 1), output[-3000:]
    controller = (out / 'logs' / 'robot_2.formation_controller.log').read_text()
    assert 'the reference is older than 0.5 s' in controller, controller[-2000:]
    assert 'law running again' in controller.split('the reference is older')[-1]
    assert 'robot 2: no odometry for' in output and 'robot 2: odometry again' in output, output
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['collisions'] == 0 and not metrics['diverged']
    samples = read_samples_csv(out / 'samples.csv')
    assert samples[2]['t'][-1] >= 11.0
