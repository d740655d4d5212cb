"""formation_common.trial_time: the start instant a realtime trial shares."""

from types import SimpleNamespace

import pytest

from formation_common.stamps import AHEAD_LIMIT_S
from formation_common.trial_time import TrialStart, nanoseconds

NOW = 1_765_000_000_123_456_789   # a ROS time [ns] of today's order


def test_trial_times_count_from_the_start_instant_heard():
    start = TrialStart()
    assert not start.known and start.trial_time(NOW) is None and start.ros_ns(1.0) is None
    assert start.hear(NOW - 2_500_000_000, NOW) is None
    assert start.trial_time(NOW) == pytest.approx(2.5, abs=1e-12)
    assert start.ros_ns(2.5) == NOW


def test_lockstep_starts_at_zero():
    start = TrialStart(0)
    assert start.known and start.trial_time(1_230_000_000) == pytest.approx(1.23)


def test_a_start_that_moves_later_is_taken_one_that_moves_back_is_refused():
    """A pause moves the start later; an earlier one would set every trial time ahead."""
    start = TrialStart()
    start.hear(NOW - 5_000_000_000, NOW)
    assert start.hear(NOW - 3_000_000_000, NOW) is None
    refused = start.hear(NOW - 4_000_000_000, NOW)
    assert 'before the one heard' in refused
    assert start.start_ns == NOW - 3_000_000_000


def test_a_start_in_the_future_is_refused():
    start = TrialStart()
    assert start.hear(NOW + round(AHEAD_LIMIT_S * 1e9), NOW) is None
    later = TrialStart()
    assert 'in the future' in later.hear(NOW + round(AHEAD_LIMIT_S * 1e9) + 1_000_000, NOW)
    assert not later.known


def test_nanoseconds_of_a_time_message_are_exact():
    assert nanoseconds(SimpleNamespace(sec=1_765_000_000, nanosec=123_456_789)) == NOW
