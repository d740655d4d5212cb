"""The project's ``ros2`` (scripts/ros2_shim, formation_tools.programs.ros2) as a
user types it: put on PATH by scripts/env.sh only without a real ros2, every
supported verb against one running lockstep trial in real processes, and anything
else refused with one line."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
import yaml

from trial_checks import ROOT, scenario_file

SHIM = ROOT / 'scripts' / 'ros2_shim' / 'ros2'


def shim_env(domain):
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('ROS_LOCALHOST_ONLY', None)
    return env


def ros2(env, *words, timeout=60):
    """Run ``ros2 words`` to its end; the completed process."""
    return subprocess.run([str(SHIM), *words], env=env, capture_output=True, text=True,
                          timeout=timeout, check=False)


def until_line(proc, pattern, timeout):
    """Lines of ``proc``'s stdout read until one matches ``pattern``."""
    lines = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if re.search(pattern, line):
            return lines
    raise AssertionError(f'no line matching {pattern!r} in {"".join(lines)[-2000:]}')


def interrupt(proc):
    """SIGINT ``proc`` (by its PID) and wait; its exit code."""
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(20)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


@pytest.fixture(scope='module')
def trial(tmp_path_factory):
    """A lockstep swap4 trial (every node in one process, with the marker node),
    running for the whole module: ``{'env', 'domain', 'out'}``."""
    tmp = tmp_path_factory.mktemp('ros2_trial')
    scenario = scenario_file(tmp, 'swap4', duration_s=3600.0, control_period_s=0.02)
    log_path = tmp / 'runner.log'
    log = open(log_path, 'w')
    env = shim_env(0)
    env.pop('ROS_DOMAIN_ID')
    runner = subprocess.Popen(
        [sys.executable, '-m', 'formation_trials.programs.run', str(scenario), '--out',
         str(tmp / 'out'), '--processes', 'one', '--markers', '--no-bag'],
        env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while 'trial: t =' not in log_path.read_text():
            assert runner.poll() is None and time.monotonic() < deadline, log_path.read_text()
            time.sleep(0.2)
        domain = int(re.search(r'ROS_DOMAIN_ID=(\d+)', log_path.read_text()).group(1))
        yield {'env': shim_env(domain), 'domain': domain, 'out': tmp / 'out'}
        assert runner.poll() is None, 'the trial ended before the tests: ' + log_path.read_text()
    finally:
        interrupt(runner)
        log.close()


def test_env_sh_puts_ros2_on_path_only_where_there_is_none(tmp_path):
    found = subprocess.run(['bash', '-c', f'PATH=/usr/bin:/bin; source {ROOT}/scripts/env.sh; '
                            'command -v ros2'], capture_output=True, text=True, check=False)
    assert found.stdout.strip() == str(SHIM)
    real = tmp_path / 'bin' / 'ros2'
    real.parent.mkdir()
    real.write_text('#!/bin/sh\necho real\n')
    real.chmod(0o755)
    kept = subprocess.run(['bash', '-c', f'PATH={real.parent}:/usr/bin:/bin; '
                           f'source {ROOT}/scripts/env.sh; ros2'],
                          capture_output=True, text=True, check=False)
    assert kept.stdout.strip() == 'real'


@pytest.mark.parametrize('words', [['launch', 'formation_trials', 'trial.launch.py'],
                                   ['topic', 'pub', '/e_stop'], ['service', 'list'],
                                   ['param', 'dump', '/x']])
def test_anything_else_is_refused_with_one_line_naming_what_is_supported(words):
    result = ros2(dict(os.environ), *words)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    asked = ' '.join(words[:2] if words[0] in ('topic', 'param') else words[:1])
    assert len(lines) == 1 and lines[0].startswith(f"ros2: 'ros2 {asked}' is not supported")
    assert 'topic list|echo|hz|info' in lines[0] and 'bag info|play|record' in lines[0]


def test_run_execs_the_installed_executable_with_its_arguments(trial, simulated_bag):
    bag, _, _ = simulated_bag
    ran = ros2(dict(os.environ), 'run', 'formation_tools', 'baginfo', str(bag))
    assert ran.returncode == 0, ran.stderr
    info = ros2(dict(os.environ), 'bag', 'info', str(bag))
    assert info.returncode == 0 and info.stdout == ran.stdout
    assert '/robot_1/odom' in ran.stdout
    # In the trial's domain, a program on its graph.
    clock = ros2(trial['env'], 'run', 'formation_tools', 'topics', 'echo', '/clock',
                 '--count', '1')
    assert clock.returncode == 0, clock.stderr
    assert [d for d in yaml.safe_load_all(clock.stdout) if d][0]['clock']['sec'] >= 0
    missing = ros2(dict(os.environ), 'run', 'formation_trials', 'no_such_program')
    assert missing.returncode == 1 and 'No executable found' in missing.stderr


def test_node_and_topic_verbs_see_the_running_trial(trial):
    env = trial['env']
    expected = {'/lockstep_clock', '/range_relay', '/reference_generator', '/trial_markers',
                '/trial_runner', '/robot_1/formation_controller', '/robot_4/robot_sim'}
    # A listing sees what discovery found in its window: under load one missed the
    # runner's participant, which the next listing saw.
    for _ in range(3):
        nodes = ros2(env, 'node', 'list')
        assert nodes.returncode == 0, nodes.stderr
        if expected <= set(nodes.stdout.split()):
            break
    assert expected <= set(nodes.stdout.split())
    assert not any(name.rsplit('/', 1)[-1].startswith('_') for name in nodes.stdout.split())
    listing = ros2(env, 'topic', 'list', '-t')
    assert '/clock [rosgraph_msgs/msg/Clock]' in listing.stdout.splitlines()
    assert '/robot_2/odom [nav_msgs/msg/Odometry]' in listing.stdout.splitlines()
    info = ros2(env, 'topic', 'info', '/robot_1/odom')
    assert info.stdout.splitlines()[:2] == ['Type: nav_msgs/msg/Odometry', 'Publisher count: 1']
    verbose = ros2(env, 'topic', 'info', '/robot_1/odom', '-v')
    text = verbose.stdout
    assert 'Node name: robot_sim' in text and 'Node namespace: /robot_1' in text
    assert 'Endpoint type: PUBLISHER' in text and 'Reliability: RELIABLE' in text
    assert 'Durability: TRANSIENT_LOCAL' in text
    assert ros2(env, 'topic', 'info', '/no_such_topic').returncode == 1
    echo = ros2(env, 'topic', 'echo', '/robot_1/odom', '--once')
    assert echo.returncode == 0, echo.stderr
    documents = [d for d in yaml.safe_load_all(echo.stdout) if d]
    assert len(documents) == 1 and documents[0]['child_frame_id'] == 'robot_1/base_link'
    assert documents[0]['header']['frame_id'] == 'map'
    # The project's own types print by field name, as the real CLI prints them.
    internals = ros2(env, 'topic', 'echo', '/robot_1/internals', '--once')
    (fields,) = [d for d in yaml.safe_load_all(internals.stdout) if d]
    assert {'header', 't_s', 'lyapunov_share', 'kappa_x', 'theta_hat'} <= set(fields)
    assert len(fields['theta_hat']) == 6 and fields['header']['frame_id'] == 'map'
    hz = subprocess.Popen([str(SHIM), 'topic', 'hz', '/clock'], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = until_line(hz, r'window: \d+', 40)
    finally:
        code = interrupt(hz)
    assert code == 130
    rate = float(next(re.search(r'average rate: ([\d.]+)', line).group(1)
                      for line in lines if 'average rate' in line))
    assert rate > 0


def test_lifecycle_get_and_set_drive_a_node_of_the_trial(trial):
    env = trial['env']
    assert ros2(env, 'lifecycle', 'get', '/robot_1/formation_controller').stdout == 'active [3]\n'
    # The marker node is outside the lockstep exchange: pausing it leaves the trial running.
    paused = ros2(env, 'lifecycle', 'set', 'trial_markers', 'deactivate')
    assert (paused.returncode, paused.stdout) == (0, 'Transitioning successful\n'), paused.stderr
    assert ros2(env, 'lifecycle', 'get', '/trial_markers').stdout == 'inactive [2]\n'
    wrong = ros2(env, 'lifecycle', 'set', '/trial_markers', 'deactivate')
    assert wrong.returncode == 1
    assert wrong.stderr.startswith('Unknown transition requested, available ones are:')
    assert '- activate [3]' in wrong.stderr
    resumed = ros2(env, 'lifecycle', 'set', '/trial_markers', 'activate')
    assert resumed.stdout == 'Transitioning successful\n', resumed.stderr
    assert ros2(env, 'lifecycle', 'get', '/trial_markers').stdout == 'active [3]\n'


def test_param_verbs_on_an_active_controller(trial):
    env = trial['env']
    node = '/robot_1/formation_controller'
    listing = ros2(env, 'param', 'list', node)
    assert listing.returncode == 0, listing.stderr
    assert {'  robot_id', '  reference_timeout_s', '  mode'} <= set(listing.stdout.splitlines())
    assert ros2(env, 'param', 'get', node, 'robot_id').stdout == 'Integer value is: 1\n'
    assert ros2(env, 'param', 'get', node, 'mode').stdout == 'String value is: lockstep\n'
    described = ros2(env, 'param', 'describe', node, 'robot_id').stdout.splitlines()
    assert described[:2] == ['Parameter name: robot_id', '  Type: integer']
    assert '    Read only: true' in described
    refused = ros2(env, 'param', 'set', node, 'robot_id', '7')
    assert refused.returncode == 1 and refused.stdout.startswith('Setting parameter failed:')
    assert 'read-only' in refused.stdout.lower()
    taken = ros2(env, 'param', 'set', node, 'reference_timeout_s', '0.6')
    assert taken.stdout == 'Set parameter successful\n', taken.stderr
    assert ros2(env, 'param', 'get', node, 'reference_timeout_s').stdout == \
        'Double value is: 0.6\n'
    missing = ros2(env, 'param', 'get', node, 'no_such_parameter')
    assert missing.returncode == 1 and 'Parameter not set' in missing.stderr


def test_bag_record_info_and_play_of_the_trial(trial, tmp_path):
    env = trial['env']
    bag = tmp_path / 'rec'
    record = subprocess.Popen([str(SHIM), 'bag', 'record', '-o', str(bag), '/clock',
                               '/robot_1/odom'], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 40
        while not any(f.stat().st_size > 20_000 for f in bag.glob('*.mcap')):
            assert record.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
    finally:
        assert interrupt(record) == 0
    info = ros2(env, 'bag', 'info', str(bag))
    assert info.returncode == 0, info.stderr
    assert '/robot_1/odom' in info.stdout and '/clock' in info.stdout
    # Played into a domain of its own, not into the running trial.
    elsewhere = shim_env(101 + trial['domain'] % 20)
    echo = subprocess.Popen([str(SHIM), 'topic', 'echo', '/robot_1/odom', '--once'], env=elsewhere,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        play = subprocess.Popen([str(SHIM), 'bag', 'play', str(bag), '--topics', '/robot_1/odom',
                                 '-l'], env=elsewhere, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            out, _ = echo.communicate(timeout=40)
        finally:
            interrupt(play)
    finally:
        if echo.poll() is None:
            interrupt(echo)
    documents = [d for d in yaml.safe_load_all(out) if d]
    assert documents and documents[0]['child_frame_id'] == 'robot_1/base_link'
