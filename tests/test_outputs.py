"""samples.csv, metrics.json and provenance.json of a hand-made Trace
(trial_checks.make_trace)."""

import json
import math

import numpy as np
import pytest

from formation_trials import outputs
from formation_lab.metrics import compute_metrics, wrap_angle
from formation_lab.samples import read_samples_csv, write_samples_csv
from formation_trials.outputs import write_metrics_json, write_provenance
from trial_checks import PERIODS, make_trace
from test_layout import PACKAGES


def test_samples_csv_header_rows_and_exact_round_trip(tmp_path):
    trace = make_trace(diverged={'robot': 1, 't_s': 1.0, 'reason': 'test'})
    path = tmp_path / 'samples.csv'
    write_samples_csv(trace, path)
    lines = path.read_text().splitlines()
    assert lines[0] == 't,id,x,y,yaw,v,w,x_ref,y_ref'
    assert len(lines) == 1 + 3 * 5

    samples = read_samples_csv(path)
    assert sorted(samples) == [1, 2, 3]
    keep = [0, 3, 6, 9, 10]
    for n, robot_id in enumerate(trace.robot_ids):
        columns = samples[robot_id]
        assert set(columns) == {'t', 'x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref'}
        assert np.array_equal(columns['t'], trace.t[keep])
        for name in ('x', 'y', 'v', 'w', 'x_ref', 'y_ref'):
            assert np.array_equal(columns[name], getattr(trace, name)[keep, n]), name
        assert np.array_equal(columns['yaw'], wrap_angle(trace.yaw[keep, n]))
        assert np.all((columns['yaw'] > -np.pi) & (columns['yaw'] <= np.pi))
    # The unwrapped yaw of robot 1 passes pi, so the wrap did something.
    assert not np.array_equal(samples[1]['yaw'], trace.yaw[keep, 0])


def test_samples_csv_refuses_non_finite_values(tmp_path):
    x = make_trace().x.copy()
    x[3, 1] = np.nan
    with pytest.raises(ValueError, match='robot 2 .* non-finite x'):
        write_samples_csv(make_trace(x=x), tmp_path / 'samples.csv')


def test_read_samples_csv_refuses_a_wrong_header(tmp_path):
    path = tmp_path / 'samples.csv'
    path.write_text('t,id,x,y\n0,1,0,0\n')
    with pytest.raises(ValueError, match='header'):
        read_samples_csv(path)


def test_metrics_json_loads_and_holds_no_nan(tmp_path):
    trace = make_trace(lyapunov=np.full(PERIODS, np.nan))
    metrics = compute_metrics(trace)
    path = tmp_path / 'metrics.json'
    write_metrics_json(metrics, path)
    text = path.read_text()
    assert 'NaN' not in text and 'Infinity' not in text
    assert json.loads(text) == metrics
    assert list(json.loads(text)) == sorted(metrics)
    with pytest.raises(ValueError):
        write_metrics_json({'bad': math.nan}, tmp_path / 'bad.json')


def test_provenance_has_its_keys(tmp_path):
    path = tmp_path / 'provenance.json'
    written = write_provenance(path, command_line=['simulate', 'my scenario.yaml', '--out', 'x'],
                               mode='centralized', extra={'scenario': 'swap4'})
    record = json.loads(path.read_text())
    assert record == written
    for key in ('commit', 'dirty', 'packages', 'versions', 'python', 'machine',
                'timestamp_utc', 'command_line', 'mode', 'scenario'):
        assert key in record, key
    assert record['command_line'] == "simulate 'my scenario.yaml' --out x"
    assert record['mode'] == 'centralized' and record['scenario'] == 'swap4'
    # Every package a trial runs (the studies' is not one).
    assert set(record['packages']) == set(PACKAGES) - {'formation_studies'}
    assert {'numpy', 'matplotlib', 'PyYAML', 'rclpy'} <= set(record['versions'])
    assert record['versions']['numpy'] == np.__version__
    assert set(record['machine']) == {'node', 'platform', 'cpu_count'}
    assert record['timestamp_utc'].endswith('+00:00')
    if record['commit'] is not None:
        assert len(record['commit']) == 40 and isinstance(record['dirty'], bool)


def test_provenance_outside_a_git_checkout(tmp_path, monkeypatch):
    monkeypatch.setattr(outputs, '_SOURCE_DIR', tmp_path)
    record = write_provenance(tmp_path / 'provenance.json', command_line='run', mode='test')
    assert record['commit'] is None and record['dirty'] is None


def test_a_trial_that_ended_before_its_first_row_still_writes_its_timing(tmp_path):
    """A realtime trial starved before its first row: metrics.json holds the timing,
    provenance.json the status; there are no samples and no plots."""
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text('name: x\n')
    timing = {'timing': {'starved': 'could not keep real time: ...', 'worst_lateness': None}}
    outputs.write_trial_outputs(None, timing, scenario, tmp_path / 'out', command_line=['trial'],
                                mode='realtime', extra={'exit_status': 4})
    out = tmp_path / 'out'
    assert json.loads((out / 'metrics.json').read_text()) == timing
    assert json.loads((out / 'provenance.json').read_text())['exit_status'] == 4
    assert not (out / 'samples.csv').exists() and not list(out.glob('*.png'))
