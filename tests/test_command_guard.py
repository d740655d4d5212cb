"""The sanity bound on wheel torques and the rule of the last accepted command, without
ROS (formation_robot.command_guard)."""

import math

import pytest

from formation_robot.command_guard import (
    COMMAND_TIMEOUT_PERIODS, TORQUE_SANITY_BOUND_NM, HeldCommand, check_sanity_bound,
    torque_refusal)


def test_a_torque_within_the_bound_is_taken_one_beyond_it_refused_naming_the_wheel():
    assert torque_refusal(500.0, 500.0, -500.0) is None
    assert torque_refusal(500.0, 0.0, 0.0) is None
    assert 'right wheel torque 500.001 N m' in torque_refusal(500.0, 500.001, 0.0)
    assert 'left wheel torque -2.19e+16 N m' in torque_refusal(500.0, 1.0, -2.19e16)
    assert 'beyond the sanity bound of 500 N m' in torque_refusal(500.0, 1.0, math.inf)
    assert torque_refusal(500.0, math.nan, 0.0) is not None


def test_the_default_bound_is_far_above_what_the_law_commands():
    # 504 N m is the largest torque of the paper's law in the shipped scenarios, 1164 N m
    # the single-rate workaround's (clipped at 40 N m), 91,469 N m the largest a run of
    # the suite commands as it diverges (docs/faults.md).
    assert TORQUE_SANITY_BOUND_NM > 10 * 91_469 > 1000 * 504
    assert COMMAND_TIMEOUT_PERIODS == 10


@pytest.mark.parametrize('bound, limit, match', [
    (0.0, None, 'finite number > 0'), (-1.0, None, '> 0'), (math.inf, None, 'finite'),
    (math.nan, None, 'finite'), (True, None, 'finite number'), ('1e6', None, 'finite number'),
    (40.0, 40.0, 'must be above the torque limit'), (30.0, 40.0, 'above the torque limit')])
def test_a_bound_that_is_not_positive_or_not_above_the_limit_is_refused(bound, limit, match):
    with pytest.raises(ValueError, match=match):
        check_sanity_bound(bound, limit)


def test_a_good_bound_comes_back_as_a_float():
    assert check_sanity_bound(1000, 40.0) == 1000.0 and check_sanity_bound(5, None) == 5.0


def test_the_last_accepted_command_holds_until_it_is_stale():
    held = HeldCommand(timeout_periods=3)
    assert held.at(0) is None                     # nothing accepted yet
    held.accept(4, (1.0, -1.0))
    assert [held.at(k) for k in range(4, 9)] == [(1.0, -1.0)] * 4 + [None]
    held.accept(6, (2.0, 2.0))
    assert held.at(9) == (2.0, 2.0) and held.at(10) is None
    held.timeout_periods = 4
    assert held.at(10) == (2.0, 2.0)
