"""The simulate program: every output of a short run, a scenario it cannot run refused
in one line with status 2, a robot alone, and outputs of two runs never mixed."""

import json
import subprocess
import sys

import yaml

from formation_lab.scenario import load_scenario
from formation_trials.programs.simulate import main as simulate_main
from trial_checks import ROOT, scenario_data


def test_simulate_command_writes_every_output(tmp_path):
    data = scenario_data('swap4')
    data['duration_s'] = 1.0
    scenario = tmp_path / 'short.yaml'
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / 'out'
    result = subprocess.run(
        [sys.executable, '-m', 'formation_trials.programs.simulate', str(scenario),
         '--out', str(out), '--quiet'], capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    for name in ('metrics.json', 'samples.csv', 'scenario.yaml', 'provenance.json', 'paths.png',
                 'errors.png', 'clearance.png', 'lyapunov.png', 'parameters.png', 'torques.png'):
        assert (out / name).stat().st_size > 0, name
    lines = (out / 'samples.csv').read_text().splitlines()
    assert lines[0] == 't,id,x,y,yaw,v,w,x_ref,y_ref'
    assert len(lines) == 1 + 4 * 11
    provenance = json.loads((out / 'provenance.json').read_text())
    assert provenance['mode'] == 'centralized'
    assert load_scenario(out / 'scenario.yaml').name == 'swap4'


def test_simulate_command_refuses_bad_scenario_in_one_line(tmp_path):
    data = scenario_data('swap4')
    data['controller']['k0'] = 1.5
    scenario = tmp_path / 'bad.yaml'
    scenario.write_text(yaml.safe_dump(data))
    result = subprocess.run(
        [sys.executable, '-m', 'formation_trials.programs.simulate', str(scenario), '--out',
         str(tmp_path / 'out')], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 2
    assert '(26)' in result.stderr
    assert 'Traceback' not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_robot_alone_is_simulated_and_exits_0(tmp_path, capsys):
    data = yaml.safe_load((ROOT / 'scenarios' / 'swap4.yaml').read_text())
    data.update(name='alone', duration_s=2.0, robots=data['robots'][:1])
    path = tmp_path / 'alone.yaml'
    path.write_text(yaml.safe_dump(data))
    assert simulate_main([str(path), '--out', str(tmp_path / 'out'), '--quiet']) == 0
    assert 'min clearance none (one robot)' in capsys.readouterr().err
    metrics = json.loads((tmp_path / 'out' / 'metrics.json').read_text())
    assert metrics['min_clearance_m'] is None and metrics['collisions'] == 0
    assert (tmp_path / 'out' / 'provenance.json').exists()


def test_outputs_of_two_runs_never_mix(tmp_path, capsys):
    scenario = ROOT / 'scenarios' / 'swap4.yaml'
    data = yaml.safe_load(scenario.read_text())
    data.update(duration_s=1.0)
    path = tmp_path / 'short.yaml'
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / 'out'
    assert simulate_main([str(path), '--out', str(out), '--quiet']) == 0
    assert json.loads((out / 'provenance.json').read_text())['finished'] is True
    assert simulate_main([str(path), '--out', str(out), '--quiet']) == 2
    assert 'not empty' in capsys.readouterr().err
    assert simulate_main([str(path), '--out', str(out), '--quiet', '--force']) == 0
    capsys.readouterr()
    (tmp_path / 'a_file').write_text('x')
    assert simulate_main([str(path), '--out', str(tmp_path / 'a_file'), '--quiet']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f'simulate: --out {tmp_path / "a_file"}: exists and is not a directory']
