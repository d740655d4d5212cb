"""The ``simulate`` program: exit statuses and what it writes."""

import json

import yaml

from formation_trials.programs.simulate import main as simulate_main
from trial_checks import ROOT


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
