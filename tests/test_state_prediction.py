"""The robot side's state prediction: odometry carried forward to the middle of the
plant's first update period after the step, along the rates of the last two states
(formation_robot.state_prediction)."""

import pytest

from formation_loops.robot_loop import LoopState
from formation_robot.state_prediction import MAX_LEAD_S, StatePredictor

R, B = 0.15, 0.75


def state(v, w, phi=0.3):
    return LoopState(1.0, 2.0, phi, v, w, (v + B * w) / R, (v - B * w) / R)


def test_a_first_state_is_carried_along_its_heading_only():
    predictor = StatePredictor(R, B)
    assert predictor.at(0.0, 0.005) is None
    predictor.take(1.0, state(0.5, 2.0))
    got = predictor.at(1.003, 0.004)   # the next update at 1.004, held to 1.008
    assert got.v == 0.5 and got.w == 2.0 and got.phi == pytest.approx(0.3 + 2.0 * 0.006)


def test_constant_accelerations_are_carried_exactly_and_the_wheels_follow():
    predictor = StatePredictor(R, B)
    predictor.take(1.000, state(0.50, 2.0))
    predictor.take(1.005, state(0.51, 2.1))
    got = predictor.at(1.007, 0.005)   # the next update at 1.010, held to 1.015
    lead = 0.0075
    assert got.v == pytest.approx(0.51 + 2.0 * lead) and got.w == pytest.approx(2.1 + 20.0 * lead)
    assert got.omega_right == pytest.approx((got.v + B * got.w) / R)
    assert got.omega_left == pytest.approx((got.v - B * got.w) / R)
    assert (got.x, got.y) == (1.0, 2.0)


def test_the_lead_is_bounded_and_a_gap_gives_no_rate():
    predictor = StatePredictor(R, B)
    predictor.take(1.0, state(0.5, 2.0))
    predictor.take(1.005, state(0.6, 2.0))
    assert predictor.at(5.0, 0.005).v == pytest.approx(0.6 + 20.0 * MAX_LEAD_S)
    predictor.take(1.5, state(0.7, 2.0))   # 0.495 s after the last: no rate from it
    assert predictor.at(1.5, 0.005).v == 0.7


def test_a_step_later_than_an_update_period_aims_at_the_update_after_it():
    predictor = StatePredictor(R, B)
    predictor.take(1.000, state(0.5, 2.0))
    # 6 ms after the stamp of a 5 ms plant: its update at 1.010, held to 1.015.
    assert predictor.at(1.006, 0.005).phi == pytest.approx(0.3 + 2.0 * MAX_LEAD_S)
    assert predictor.at(1.006, 0.002).phi == pytest.approx(0.3 + 2.0 * 0.007)
