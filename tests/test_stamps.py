"""The windows stamps are checked against (formation_common.stamps), without ROS."""

from formation_common.stamps import (
    AHEAD_LIMIT_S, StampWindow, ahead_refusal, period_refusal, relayed_refusal)


def test_realtime_a_stamp_far_ahead_of_its_sources_last_is_refused():
    assert ahead_refusal(5.0, None, 0.0) is None                 # nothing to hold it to
    assert ahead_refusal(10.0 + 2.0 + AHEAD_LIMIT_S, 10.0, 2.0) is None
    reason = ahead_refusal(1e9, 10.0, 0.02)
    assert 'stamp t = 1000000000.000 s is 999999990.000 s after the last taken' in reason
    assert 'which came 0.020 s ago (at most 0.5 s more is taken)' in reason
    assert ahead_refusal(10.2, 10.0, 0.0, limit_s=0.1) is not None


def test_a_window_holds_each_source_to_its_own_last_stamp_and_clock():
    window = StampWindow()
    # Sources on clocks that disagree (a robot's epoch stamps, a node's trial time).
    assert window.admit({'odom': 1.7e9, '/reference': 3.0}, 100.0) is None
    assert window.admit({'odom': 1.7e9 + 0.02}, 100.02) is None
    assert 'older than the last, 3.000 s' in window.admit({'/reference': 2.9}, 100.1)
    assert window.admit({'/reference': 2.9}, 100.1, in_order=False) is None
    # A stamp 60 s ahead of what 1 s of waiting allows is refused; nothing is taken.
    assert 'after the last taken' in window.admit({'/reference': 2.9, 'odom': 1.7e9 + 61.0},
                                                  101.0, in_order=False)
    assert window.admit({'/reference': 2.95}, 101.0) is None     # still held to 2.9
    assert window.admit({'odom': 1.7e9 + 1.5}, 101.0) is None     # 1 s since + 0.5 s


def test_lockstep_a_stamp_for_another_period_is_refused_and_says_which():
    assert period_refusal(0.12, 6, 0.02) is None
    assert period_refusal(0.119999999, 6, 0.02) is None           # a stamp's nanoseconds
    assert 'for a past period (the period now is t = 0.120 s)' in period_refusal(0.1, 6, 0.02)
    assert 'for a future period' in period_refusal(0.14, 6, 0.02)
    assert 'for a future period' in period_refusal(1e6, 6, 0.02)


def test_lockstep_relayed_records_may_be_old_but_not_stamped_after_the_period():
    assert relayed_refusal([], 1.0, 0.01) is None
    assert relayed_refusal([0.2, 1.0, 1.004], 1.0, 0.01) is None
    assert 'a record stamped t = 1.020 s, after the period now (t = 1.000 s)' in \
        relayed_refusal([0.2, 1.02], 1.0, 0.01)


def test_after_a_pause_the_next_stamps_on_the_new_time_are_in_order_and_old_ones_ahead():
    """A pause moves the trial's start 2 s later: a source's last stamp, 4.0 s on the
    old time, is 2.0 s on the new one."""
    window = StampWindow()
    assert window.admit({'robot 2': 4.0}, 100.0) is None
    window.shift(2.0)
    assert window.admit({'robot 2': 2.02}, 100.02) is None
    # One still on the old time (a sender that has not heard the new start yet).
    assert 'after the last taken' in window.admit({'robot 2': 4.04}, 100.04)
