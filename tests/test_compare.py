"""compare: two simulate runs side by side, as a table, a CSV and a figure."""

import json

import yaml

from formation_trials.programs import compare
from trial_checks import short_scenario


def test_compare_puts_runs_side_by_side(tmp_path, capsys):
    from formation_trials.programs.simulate import main as simulate_main
    base = short_scenario(tmp_path, duration_s=0.4)
    other = tmp_path / 'other.yaml'
    data = yaml.safe_load(base.read_text())
    data['controller']['k_phi'] = 2.0
    other.write_text(yaml.safe_dump(data))
    for name, path in (('a', base), ('b', other)):
        assert simulate_main([str(path), '--out', str(tmp_path / name), '--quiet']) == 0
    capsys.readouterr()
    out = tmp_path / 'cmp'
    assert compare.main([str(tmp_path / 'a'), str(tmp_path / 'b'), '--labels', 'k1', 'k2',
                         '--out', str(out)]) == 0
    table = capsys.readouterr().out
    assert table.splitlines()[0] == '| metric | k1 | k2 |'
    rows = {line.split(' | ')[0].strip('| '): line for line in table.splitlines()[2:]}
    expected = json.loads((tmp_path / 'b' / 'metrics.json').read_text())['min_clearance_m']
    assert f'{expected:.4g}' in rows['min clearance [m]']
    assert (out / 'comparison.png').stat().st_size > 0
    assert (out / 'comparison.csv').read_text().startswith('metric,k1,k2\n')
    assert compare.main([str(tmp_path / 'a'), str(tmp_path), '--out', str(out)]) == 2
