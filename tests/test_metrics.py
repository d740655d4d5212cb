"""Metrics of a hand-made Trace (trial_checks.make_trace: three robots, one pair
colliding for 5 periods, a known convergence time, phi_II rising twice), of one robot
alone, with phi_II unknown or gappy; the wrap of headings; the sampled periods."""

import json

import numpy as np
import pytest

from formation_lab.metrics import (compute_metrics, convergence_time, sample_indices,
                                      wrap_angle)
from trial_checks import LYAPUNOV, PERIODS, make_trace, single_robot


def test_wrap_angle_lands_in_half_open_interval():
    assert wrap_angle(np.pi) == np.pi
    assert wrap_angle(-np.pi) == np.pi
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-0.5 - 4 * np.pi) == pytest.approx(-0.5)
    angles = np.linspace(-20.0, 20.0, 2001)
    wrapped = wrap_angle(angles)
    assert np.all((wrapped > -np.pi) & (wrapped <= np.pi))
    assert np.allclose(np.cos(wrapped), np.cos(angles))
    assert np.allclose(np.sin(wrapped), np.sin(angles))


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
    trace = make_trace(diverged={'robot': np.int64(2), 't_s': np.float64(1.0),
                                 'reason': 'w = 400 rad/s'})
    metrics = compute_metrics(trace)
    assert metrics['diverged'] == {'robot': 2, 't_s': 1.0, 'reason': 'w = 400 rad/s'}
    assert type(metrics['diverged']['robot']) is int
    assert list(sample_indices(trace)) == [0, 3, 6, 9, 10]
    assert list(sample_indices(make_trace())) == [0, 3, 6, 9]
    assert list(sample_indices(make_trace(diverged={'robot': 1}, sample_every=5))) == [0, 5, 10]
