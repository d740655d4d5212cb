"""Metrics, samples.csv, metrics.json, provenance.json and plots of a hand-made Trace.

The synthetic trial has three robots (R = 0.5 m) over 11 periods of 0.1 s. Robots 1
and 2 sit on the x axis at +-d/2 with d = 0.5 + 0.25 |k - 4|, so their clearance
d - 1 is -0.5 at k = 4, exactly 0 at k = 2 and 6, and the pair collides at
k = 2..6 (5 periods). Robot 3 stays 10 m away. The position errors are chosen so the
worst one drops below 0.1 m for good at k = 8, and phi_II rises twice, by 2.0 at most.
"""

import json
import math

import numpy as np
import pytest

from formation_trials import outputs
from formation_trials.metrics import (compute_metrics, convergence_time, sample_indices,
                                          wrap_angle)
from formation_trials.outputs import (read_samples_csv, write_metrics_json, write_provenance,
                                          write_samples_csv)
from formation_trials.plots import write_plots
from formation_controller.trace import Trace

PERIODS = 11
DT = 0.1
HEADING_REF = 0.1
LYAPUNOV = [16.0, 12.0, 8.0, 10.0, 6.0, 6.5, 4.0, 3.0, 2.0, 1.0, 0.5]


def make_trace(**changes) -> Trace:
    """The three-robot trial described in the module docstring."""
    k = np.arange(PERIODS)
    t = k * DT
    d = 0.5 + 0.25 * np.abs(k - 4)
    x = np.stack([-d / 2, d / 2, np.zeros(PERIODS)], axis=1)
    y = np.stack([np.zeros(PERIODS), np.zeros(PERIODS), np.full(PERIODS, 10.0)], axis=1)
    error = np.stack([
        np.where(k <= 6, 0.2, 0.05),
        np.where(k == 7, 0.15, 0.01),
        np.full(PERIODS, 0.05),
    ], axis=1)
    # Headings go around more than once so the wrap matters: at the end robot 1 is
    # 2 pi + 0.3 ahead of the reference, robot 2 0.2 behind, robot 3 2 pi - 0.1 behind.
    yaw = HEADING_REF + np.outer(np.linspace(0.0, 1.0, PERIODS),
                                 [2 * np.pi + 0.3, -0.2, -2 * np.pi + 0.1])
    theta_true = np.tile([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], (3, 1))
    approach = np.linspace(0.0, 1.0, PERIODS)[:, None, None]
    fields = dict(
        robot_ids=(1, 2, 3),
        safety_radius=np.full(3, 0.5),
        t=t,
        x=x,
        y=y,
        yaw=yaw,
        v=np.tile([0.5, 0.6, 0.7], (PERIODS, 1)),
        w=np.tile([0.1, -0.1, 0.0], (PERIODS, 1)),
        x_ref=x + error,
        y_ref=y.copy(),
        heading_ref=np.full(PERIODS, HEADING_REF),
        phi_e=yaw - HEADING_REF,
        theta_hat=approach * theta_true[None],
        theta_true=theta_true,
        torque=np.stack([np.sin(t)[:, None] * [1.0, 2.0, 3.0], np.cos(t)[:, None] * [1.0, 2.0, 3.0]], axis=2),
        lyapunov=np.array(LYAPUNOV),
        lyapunov_applies=True,
        torque_limit_hits=np.array([3, 0, 1]),
        sample_every=3,
        diverged=None,
    )
    fields.update(changes)
    return Trace(**fields)


def single_robot(trace: Trace) -> Trace:
    """The first robot of ``trace`` alone."""
    one = {name: getattr(trace, name) for name in Trace.__dataclass_fields__}
    for name in ('x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref', 'phi_e', 'theta_hat', 'torque'):
        one[name] = one[name][:, :1]
    for name in ('safety_radius', 'theta_true', 'torque_limit_hits'):
        one[name] = one[name][:1]
    one['robot_ids'] = trace.robot_ids[:1]
    return Trace(**one)


def test_wrap_angle_lands_in_half_open_interval():
    assert wrap_angle(np.pi) == np.pi
    assert wrap_angle(-np.pi) == np.pi
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-0.5 - 4 * np.pi) == pytest.approx(-0.5)
    angles = np.linspace(-20.0, 20.0, 2001)
    wrapped = wrap_angle(angles)
    assert np.all((wrapped > -np.pi) & (wrapped <= np.pi))
    assert np.allclose(np.cos(wrapped), np.cos(angles)) and np.allclose(np.sin(wrapped), np.sin(angles))


def test_metrics_of_the_synthetic_trial():
    metrics = compute_metrics(make_trace())
    assert metrics['min_clearance_m'] == -0.5
    assert metrics['min_clearance_pair'] == [1, 2]
    assert metrics['min_clearance_t_s'] == pytest.approx(0.4)
    assert metrics['collisions'] == 5
    assert metrics['final_position_error_m'] == pytest.approx(0.05)
    assert metrics['final_heading_error_rad'] == pytest.approx(0.3)
    assert metrics['convergence_time_s'] == pytest.approx(0.8)
    assert metrics['lyapunov_initial'] == 16.0
    assert metrics['lyapunov_final'] == 0.5
    assert metrics['lyapunov_max_increase'] == 2.0
    assert metrics['lyapunov_max_increase_relative'] == 0.125
    assert metrics['lyapunov_applies'] is True
    assert metrics['torque_limit_hits'] == 4
    assert metrics['torque_limit_hits_per_robot'] == {'1': 3, '2': 0, '3': 1}
    assert metrics['diverged'] is False
    assert metrics['duration_s'] == pytest.approx(1.0)
    assert metrics['periods'] == PERIODS
    assert metrics['robots'] == [1, 2, 3]


def test_metrics_are_plain_python_and_survive_json():
    metrics = compute_metrics(make_trace())
    assert json.loads(json.dumps(metrics, allow_nan=False)) == metrics

    def plain(value):
        if isinstance(value, dict):
            return all(isinstance(key, str) and plain(item) for key, item in value.items())
        if isinstance(value, list):
            return all(plain(item) for item in value)
        return value is None or type(value) in (bool, int, float, str)

    assert plain(metrics)


def test_metrics_of_one_robot_have_no_clearance():
    metrics = compute_metrics(single_robot(make_trace()))
    assert metrics['min_clearance_m'] is None
    assert metrics['min_clearance_pair'] is None
    assert metrics['min_clearance_t_s'] is None
    assert metrics['collisions'] == 0
    assert metrics['robots'] == [1]
    assert metrics['final_heading_error_rad'] == pytest.approx(0.3)


def test_lyapunov_metrics_when_unavailable_or_never_rising():
    unknown = compute_metrics(make_trace(lyapunov=np.full(PERIODS, np.nan), lyapunov_applies=False))
    for key in ('lyapunov_initial', 'lyapunov_final', 'lyapunov_max_increase',
                'lyapunov_max_increase_relative'):
        assert unknown[key] is None
    assert unknown['lyapunov_applies'] is False

    falling = compute_metrics(make_trace(lyapunov=np.linspace(5.0, 1.0, PERIODS)))
    assert falling['lyapunov_max_increase'] == 0.0
    assert falling['lyapunov_max_increase_relative'] == 0.0

    # A gap only hides the rises next to it; the 3.0 rise between known periods counts.
    gappy = np.array(LYAPUNOV)
    gappy[[0, 3]] = np.nan
    gappy[6] = 9.5
    partial = compute_metrics(make_trace(lyapunov=gappy))
    assert partial['lyapunov_initial'] is None
    assert partial['lyapunov_max_increase'] == 3.0
    assert partial['lyapunov_max_increase_relative'] is None


def test_convergence_time_cases():
    t = np.arange(5) * 1.0
    never_left = np.full((5, 2), 0.05)
    assert convergence_time(t, never_left, 0.1) == 0.0
    last_above = never_left.copy()
    last_above[-1, 1] = 0.1
    assert convergence_time(t, last_above, 0.1) is None
    never_below = np.full((5, 2), 1.0)
    assert convergence_time(t, never_below, 0.1) is None
    unknown = never_left.copy()
    unknown[2, 0] = np.nan
    assert convergence_time(t, unknown, 0.1) == 3.0


def test_diverged_trace_is_reported_and_its_last_period_sampled():
    trace = make_trace(diverged={'robot': np.int64(2), 't_s': np.float64(1.0), 'reason': 'w = 400 rad/s'})
    metrics = compute_metrics(trace)
    assert metrics['diverged'] == {'robot': 2, 't_s': 1.0, 'reason': 'w = 400 rad/s'}
    assert type(metrics['diverged']['robot']) is int
    assert list(sample_indices(trace)) == [0, 3, 6, 9, 10]
    assert list(sample_indices(make_trace())) == [0, 3, 6, 9]
    assert list(sample_indices(make_trace(diverged={'robot': 1}, sample_every=5))) == [0, 5, 10]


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
    assert set(record['packages']) == {'formation_common', 'reference_generator', 'robot_sim_node',
                                       'formation_controller', 'formation_trials'}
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


@pytest.mark.parametrize('variant', ['three robots', 'one robot, no phi_II'])
def test_write_plots_writes_six_pngs(tmp_path, variant):
    trace = make_trace()
    if variant != 'three robots':
        trace = single_robot(make_trace(lyapunov=np.full(PERIODS, np.nan), lyapunov_applies=False))
    written = write_plots(trace, tmp_path)
    assert [path.name for path in written] == ['paths.png', 'errors.png', 'clearance.png',
                                               'lyapunov.png', 'parameters.png', 'torques.png']
    for path in written:
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', path.name
