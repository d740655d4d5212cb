"""The windows stamps are checked against (formation_common.stamps), without ROS."""

from formation_common.stamps import AHEAD_LIMIT_S, ahead_refusal, period_refusal, relayed_refusal


def test_realtime_a_stamp_far_ahead_of_the_trial_time_here_is_refused():
    assert ahead_refusal(10.0 + AHEAD_LIMIT_S, 10.0) is None
    assert ahead_refusal(3.0, 10.0) is None                       # old: other rules decide
    reason = ahead_refusal(1e9, 10.0)
    assert 'stamp t = 1000000000.000 s is 999999990.000 s ahead' in reason
    assert ahead_refusal(10.2, 10.0, limit_s=0.1) is not None


def test_lockstep_a_stamp_for_another_period_is_refused_and_says_which():
    assert period_refusal(0.12, 6, 0.02) is None
    assert period_refusal(0.119999999, 6, 0.02) is None           # a stamp's nanoseconds
    assert 'for a past period (the period now is t = 0.120 s)' in period_refusal(0.1, 6, 0.02)
    assert 'for a future period' in period_refusal(0.14, 6, 0.02)
    assert 'for a future period' in period_refusal(1e6, 6, 0.02)


def test_relayed_records_may_be_old_but_not_stamped_after_the_window():
    assert relayed_refusal([], 1.0) is None
    assert relayed_refusal([0.2, 1.0, -5.0], 1.0, 0.0) is None
    assert 'a record stamped t = 1000000.000 s, 999999.000 s after' in \
        relayed_refusal([0.2, 1e6], 1.0)
    assert 'a record stamped t = 1.010 s' in relayed_refusal([1.0, 1.01], 1.0, 0.005)
    assert relayed_refusal([1.0 + AHEAD_LIMIT_S], 1.0) is None
