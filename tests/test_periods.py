"""PeriodLog: what the runner and the analysis keep of each period, and what they refuse."""

import math

from formation_lab.scenario import parse_scenario
from formation_trials.periods import PeriodLog
from reference_generator.trajectories import ReferenceSample
from trial_checks import scenario_data

SCENARIO = parse_scenario({**scenario_data('swap4'), 'duration_s': 1.0})


def reference(t, x):
    fields = ReferenceSample.__dataclass_fields__
    return ReferenceSample(**{name: 0.5 for name in fields} | {'t': t, 'x': x})


def test_in_lockstep_the_first_valid_value_of_a_period_is_kept():
    log = PeriodLog(SCENARIO, first_valid=True)
    assert log.add_odom(1, 0.01, (1.0, 2.0, 0.0, 0.5, 0.0)) is None
    # The same message again (a transient-local re-delivery) is taken silently ...
    assert log.add_odom(1, 0.01, (1.0, 2.0, 0.0, 0.5, 0.0)) is None
    # ... a stranger's different one is refused, and the first stays.
    refused = log.add_odom(1, 0.01, (4.0, 2.0, 0.0, 0.5, 0.0))
    assert 'second, different value for t = 0.010 s' in refused
    assert log.odom[1][1] == (1.0, 2.0, 0.0, 0.5, 0.0)
    assert log.add_reference(reference(0.0, 15.0)) is None
    assert log.add_reference(reference(0.0, 115.0)) is not None
    assert log.reference[0].x == 15.0


def test_non_finite_values_and_stamps_outside_the_trial_are_refused_in_both_modes():
    for first_valid in (True, False):
        log = PeriodLog(SCENARIO, first_valid=first_valid)
        assert 'non-finite' in log.add_odom(1, 0.0, (math.nan, 0.0, 0.0, 0.0, 0.0))
        assert 'non-finite' in log.add_odom(1, math.inf, (0.0, 0.0, 0.0, 0.0, 0.0))
        assert 'outside the trial' in log.add_odom(1, 5.0, (0.0, 0.0, 0.0, 0.0, 0.0))
        assert log.add_odom(1, 1.01, (0.0, 0.0, 0.0, 0.0, 0.0)) is None   # after the last command
        assert 'outside the trial' in log.add_odom(1, 1.03, (0.0, 0.0, 0.0, 0.0, 0.0))
        assert 'outside the trial' in log.add_reference(reference(-1.0, 15.0))
        assert list(log.odom) == [101] and not log.reference


def test_realtime_stamps_may_run_past_the_end_by_the_overrun_only():
    log = PeriodLog(SCENARIO, overrun_s=2.0)
    assert log.add_odom(1, 2.9, (0.0, 0.0, 0.0, 0.0, 0.0)) is None
    assert 'outside the trial (0 to 3.01 s)' in log.add_odom(1, 3.5, (0.0, 0.0, 0.0, 0.0, 0.0))


def test_without_the_first_valid_rule_a_later_value_replaces_an_earlier_one():
    log = PeriodLog(SCENARIO)
    log.add_odom(2, 0.5, (1.0, 1.0, 0.0, 0.0, 0.0))
    assert log.add_odom(2, 0.5, (3.0, 1.0, 0.0, 0.0, 0.0)) is None
    assert log.odom[50][2] == (3.0, 1.0, 0.0, 0.0, 0.0)


def test_a_stamp_too_far_ahead_of_the_trial_time_is_refused_while_the_trial_runs():
    log = PeriodLog(SCENARIO, first_valid=True)
    # Read afterwards (a bag): no trial time, only the trial's span counts.
    assert log.add_odom(1, 0.9, (1.0, 2.0, 0.0, 0.5, 0.0)) is None
    log.now_s, log.ahead_s = 0.2, 0.1
    assert log.add_odom(2, 0.3, (1.0, 2.0, 0.0, 0.5, 0.0)) is None
    refused = log.add_odom(2, 0.31, (1.0, 2.0, 0.0, 0.5, 0.0))
    assert 'stamp t = 0.310 s is more than 0.1 s ahead of the trial time here (0.200 s)' in refused
    # A stranger cannot fill a future period before the trial's own node does.
    assert 31 not in log.odom and log.add_reference(reference(0.5, 15.0)) is not None
    assert 50 not in log.reference


def test_the_control_rate_counts_law_instants_even_two_in_one_period():
    """An external plant's law instants jitter about the grid (0.029 s and 0.031 s
    both file as period 3 of 10 ms): each counts once, a re-delivery does not."""
    log = PeriodLog(SCENARIO)
    for t in (0.0, 0.011, 0.029, 0.031, 0.031):
        assert log.add_internals(1, {'t': t, 'neighbours_heard': 0.0}) is None
    assert log.control_steps[1] == 4
    assert log.timing(1.0)['control_rate_hz']['1'] == 4.0


def realtime_log():
    log = PeriodLog(SCENARIO)
    for rid in log.ids:
        log.placeholder['law'][rid] = {'t': 0.0}
    return log


def test_a_realtime_row_holds_each_robot_at_its_own_instant_never_a_later_one():
    """Robot 2's states come late: row 2 holds its state of period 1 until its state
    of period 2 comes, and never takes its state of period 3, which came first."""
    log = realtime_log()
    for k in range(4):
        log.add_reference(reference(k * log.period, float(k)))
    for rid in log.ids:
        log.add_odom(rid, 0.0, (0.0, float(rid), 0.0, 0.0, 0.0))
    for k in (1, 2, 3):
        log.add_odom(1, k * log.period, (float(k), 1.0, 0.0, 0.0, 0.0))
    log.add_odom(2, 1 * log.period, (1.0, 2.0, 0.0, 0.0, 0.0))
    log.add_odom(2, 3 * log.period, (3.0, 2.0, 0.0, 0.0, 0.0))
    for rid in (3, 4):
        log.add_odom(rid, 3 * log.period, (3.0, float(rid), 0.0, 0.0, 0.0))
    assert all(log.sample_row(k) for k in range(3))
    assert log.odom[2][1] == (2.0, 1.0, 0.0, 0.0, 0.0)
    assert log.odom[2][2] == (1.0, 2.0, 0.0, 0.0, 0.0)   # held from period 1
    assert log.odom[2][3] == (0.0, 3.0, 0.0, 0.0, 0.0)   # held from period 0
    assert log.reference[2].x == 2.0
    # Robot 2's state of period 2 comes after its row was made: it replaces the held one.
    log.add_odom(2, 2 * log.period, (2.0, 2.0, 0.0, 0.0, 0.0))
    assert log.odom[2][2] == (2.0, 2.0, 0.0, 0.0, 0.0)


def test_a_realtime_row_waits_until_every_stream_has_a_value():
    log = realtime_log()
    assert not log.sample_row(0)
    log.add_reference(reference(0.0, 0.0))
    for rid in log.ids[:-1]:
        log.add_odom(rid, 0.0, (0.0, 0.0, 0.0, 0.0, 0.0))
    assert not log.sample_row(0)
    # A stream that begins after the period: its first value stands for the ones before.
    log.add_odom(log.ids[-1], 2 * log.period, (5.0, 0.0, 0.0, 0.0, 0.0))
    assert log.sample_row(0)
    assert log.odom[0][log.ids[-1]] == (5.0, 0.0, 0.0, 0.0, 0.0)
