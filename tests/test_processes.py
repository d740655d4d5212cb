"""The processes of a trial by hand (processes.by_hand, the runner's
``--print-commands``): the ``ros2 run`` line of every process as the runner starts
it, with the params files written where the runner writes them, and the lifecycle
lines in the runner's order; nothing started."""

import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_prefix

from formation_lab.scenario import load_scenario
from formation_trials.processes import trial_nodes
from trial_checks import ROOT

SWAP4 = ROOT / 'scenarios' / 'swap4.yaml'


def print_commands(out, *options):
    result = subprocess.run([sys.executable, '-m', 'formation_trials.programs.run', str(SWAP4),
                             '--out', str(out), '--print-commands', *options],
                            capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    return [line for line in result.stdout.splitlines() if not line.startswith('#')]


@pytest.mark.parametrize('layout', ['per-node', 'one'])
def test_print_commands_gives_the_runners_own_command_lines(tmp_path, layout):
    out = tmp_path / 'out'
    lines = print_commands(out, '--processes', layout, '--markers', '--domain-id', '42')
    assert lines[:2] == ['export ROS_DOMAIN_ID=42', 'export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST']
    runs = [shlex.split(line) for line in lines if line.startswith('ros2 run ')]
    # Nothing was started: no logs, no bag; the params files are where the runner puts them.
    assert sorted(p.name for p in out.iterdir()) == ['markers.yaml', 'params.yaml',
                                                      'provenance.json', 'recorder.yaml']
    params = out.resolve() / 'params.yaml'
    assert '/robot_1/formation_controller' in yaml.safe_load(params.read_text())
    expected = trial_nodes(load_scenario(SWAP4), 'lockstep', layout)
    assert [words[3] for words in runs] == ['trial_markers', 'trial_recorder'] + [
        proc.executable for proc in expected]
    for words, proc in zip(runs[2:], expected):
        package, executable = words[2], words[3]
        assert Path(get_package_prefix(package), 'lib', package, executable).is_file()
        assert words[4:] == proc.command(params)[1:]
    for words, tool in zip(runs[:2], ('markers.yaml', 'recorder.yaml')):
        assert words[4:] == ['--ros-args', '--params-file', str(out.resolve() / tool)]
    if layout == 'per-node':
        assert ['ros2', 'run', 'formation_controller', 'formation_controller', '--ros-args',
                '-r', '__ns:=/robot_2', '--params-file', str(params)] in runs
    lifecycle = [line.split()[3:] for line in lines if line.startswith('ros2 lifecycle set ')]
    nodes = {fqn for proc in expected for _, fqn in proc.hosted} | {'/trial_markers',
                                                                    '/trial_recorder'}
    configured = [fqn for fqn, transition in lifecycle if transition == 'configure']
    activated = [fqn for fqn, transition in lifecycle if transition == 'activate']
    assert len(lifecycle) == 2 * len(nodes)
    assert set(configured) == set(activated) == nodes
    assert lifecycle.index([activated[0], 'activate']) == len(nodes)
    assert activated[-2:] == ['/reference_generator', '/lockstep_clock']


def test_print_commands_leaves_a_directory_a_run_may_replace(tmp_path):
    out = tmp_path / 'out'
    print_commands(out)
    again = print_commands(out, '--force', '--realtime', '--network', '--no-bag')
    assert again[0] == 'unset ROS_AUTOMATIC_DISCOVERY_RANGE'
    assert not any('lockstep_clock' in line or 'trial_recorder' in line for line in again)
    assert not (out / 'recorder.yaml').exists()
    assert "mode: realtime" in (out / 'params.yaml').read_text()


def test_a_printed_line_starts_the_nodes_the_runner_would(ros_domain, tmp_path):
    """The container line of ``--processes one``, run by the venv's ``ros2``: its nodes
    come up unconfigured and configure with the params file written beside it."""
    shim = str(ROOT / 'scripts' / 'ros2_shim' / 'ros2')
    lines = print_commands(tmp_path / 'out', '--processes', 'one', '--no-bag')
    words = shlex.split(next(line for line in lines if line.startswith('ros2 run ')))
    log = open(tmp_path / 'container.log', 'w')
    container = subprocess.Popen([shim, *words[1:]], stdout=log, stderr=subprocess.STDOUT,
                                 stdin=subprocess.DEVNULL)

    def ros2(*args):
        return subprocess.run([shim, *args], capture_output=True, text=True, timeout=60,
                              check=False)
    try:
        node = '/robot_3/formation_controller'
        # Up to 20 s for the container to start on a loaded machine (its services then).
        state = ros2('lifecycle', 'get', node, '--spin-time', '20')
        assert state.stdout == 'unconfigured [1]\n', (state.stderr, (tmp_path / 'container.log')
                                                       .read_text()[-2000:])
        configured = ros2('lifecycle', 'set', node, 'configure')
        assert configured.stdout == 'Transitioning successful\n', configured.stderr
        assert ros2('param', 'get', node, 'robot_id').stdout == 'Integer value is: 3\n'
    finally:
        container.send_signal(signal.SIGINT)
        try:
            container.wait(20)
        except subprocess.TimeoutExpired:
            container.kill()
            container.wait()
        log.close()
