"""The simulate program: every output of a short run, and a scenario it cannot run
refused in one line with status 2."""

import json
import subprocess
import sys

import yaml

from formation_controller.scenario import load_scenario
from trial_checks import scenario_data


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
