"""The per-agent figures of a run (formation_studies.agent_figures), their per-cell
rates (summary.agent_rates) and the clustered interval they carry, on hand-made
traces whose answers are known (tests/trial_checks.make_trace: robots 1 and 2 within
a_ij = 1 m of each other at periods 2 to 6, at 0.5 m apart at period 4)."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from formation_studies.agent_figures import (
    SAFETY_VIOLATION, agent_figures, deadlocked_agents, pair_bounds, time_to_formation)
from formation_studies.intervals import clustered_wilson_interval, wilson_interval
from formation_studies.summary import agent_rates
from trial_checks import DT, make_trace

BOUNDS = np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]])


def test_agents_within_a_ij_are_unsafe_and_those_at_their_slots_finish():
    figures = agent_figures(make_trace(), BOUNDS, 0.1)
    assert figures == {'agents': 3, 'agents_safe': 1, 'agents_finished': 3,
                       'agents_succeeded': 1, 'agents_deadlocked': 0,
                       'min_pair_distance_m': pytest.approx(0.5),
                       'time_to_formation_s': pytest.approx(8 * DT)}
    # At 0.03 m only robot 2 (0.01 m off at the end) finishes, and it was unsafe.
    tight = agent_figures(make_trace(), BOUNDS, 0.03)
    assert (tight['agents_finished'], tight['agents_succeeded']) == (1, 0)
    assert tight['time_to_formation_s'] is None


def test_a_smaller_a_ij_makes_the_pair_safe():
    # Closest approach 0.5 m: a_ij = 0.5 is still inside (<=), 0.49 is not.
    assert agent_figures(make_trace(), BOUNDS * 0.5, 0.1)['agents_safe'] == 1
    assert agent_figures(make_trace(), BOUNDS * 0.49, 0.1)['agents_safe'] == 3


def test_a_diverged_run_finishes_no_agent_and_its_stopped_robot_is_unsafe():
    stop = {'robot': 3, 't_s': 1.0, 'reason': 'robot 3 and robot 1: x <= a',
            'kind': SAFETY_VIOLATION}
    figures = agent_figures(make_trace(diverged=stop), BOUNDS, 0.1)
    assert (figures['agents_safe'], figures['agents_finished']) == (0, 0)
    assert figures['time_to_formation_s'] is None
    speed = {'robot': 3, 't_s': 1.0, 'reason': 'speed 30 m/s beyond 20 m/s'}
    assert agent_figures(make_trace(diverged=speed), BOUNDS, 0.1)['agents_safe'] == 1


def test_an_agent_at_rest_away_from_its_slot_for_the_stated_time_is_deadlocked():
    # Robot 3 at rest from period 5 on (0.5 s: six periods), 0.05 m off its slot.
    v = np.tile([0.5, 0.6, 0.7], (11, 1))
    v[5:, 2] = 0.0
    w = np.zeros((11, 3))
    trace = make_trace(v=v, w=w)
    assert deadlocked_agents(trace, 0.03, deadlock_s=0.5).tolist() == [False, False, True]
    assert not deadlocked_agents(trace, 0.03, deadlock_s=0.6).any()
    # Within its success distance a robot at rest is where it should be.
    assert not deadlocked_agents(trace, 0.1, deadlock_s=0.5).any()


def test_time_to_formation_is_when_every_agent_stays_within_the_distance():
    assert time_to_formation(make_trace(), 0.1) == pytest.approx(0.8)
    assert time_to_formation(make_trace(), 0.5) == pytest.approx(0.0)


def test_pair_bounds_are_the_scenarios_a_ij():
    pairs = {(1, 2): SimpleNamespace(a=2.0), (1, 3): SimpleNamespace(a=2.5),
             (2, 3): SimpleNamespace(a=3.0)}
    scenario = SimpleNamespace(robots=[SimpleNamespace(id=i) for i in (1, 2, 3)],
                               pair=lambda i, j: pairs[(min(i, j), max(i, j))])
    assert pair_bounds(scenario).tolist() == [[0.0, 2.0, 2.5], [2.0, 0.0, 3.0],
                                              [2.5, 3.0, 0.0]]


def test_the_clustered_interval_lies_between_one_trial_per_run_and_independent_agents():
    # Every run all or nothing: the agents tell no more than the runs.
    runs = [4, 0, 4, 4, 0, 4, 4, 4, 4, 4]
    assert clustered_wilson_interval(runs, [4] * 10) == pytest.approx(wilson_interval(8, 10))
    # Every run the same share: nothing between runs, the agents count as independent.
    same = [3] * 10
    assert clustered_wilson_interval(same, [4] * 10) == pytest.approx(wilson_interval(30, 40))
    # At 0 or 1 the spread cannot be told: one trial per run.
    assert clustered_wilson_interval([4] * 10, [4] * 10) == pytest.approx(wilson_interval(10, 10))
    assert clustered_wilson_interval([0] * 10, [4] * 10) == pytest.approx(wilson_interval(0, 10))
    mixed = [4, 3, 4, 2, 4, 4, 3, 4, 1, 4]
    low, high = clustered_wilson_interval(mixed, [4] * 10)
    narrow, wide = wilson_interval(33, 40), wilson_interval(8, 10)
    assert wide[0] <= narrow[0] and narrow[1] <= wide[1]
    assert low <= 33 / 40 <= high
    assert narrow[1] - narrow[0] <= high - low <= 0.5


@pytest.mark.parametrize(('successes', 'sizes'), [([], []), ([5], [4]), ([-1], [4]),
                                                  ([1, 2], [4]), ([0], [0])])
def test_the_clustered_interval_refuses_impossible_counts(successes, sizes):
    with pytest.raises(ValueError):
        clustered_wilson_interval(successes, sizes)


def test_a_cells_agent_rates_pool_its_runs():
    group = pd.DataFrame({'agents': [4, 4, 4], 'agents_safe': [4, 4, 3],
                          'agents_finished': [4, 2, 3], 'agents_succeeded': [4, 2, 2],
                          'agents_deadlocked': [0, 2, 0],
                          'min_pair_distance_m': [2.5, 1.9, 2.1]})
    rates = agent_rates(group)
    assert rates['agents'] == 12
    assert rates['agent_safe_rate'] == pytest.approx(11 / 12)
    assert rates['agent_finish_rate'] == pytest.approx(9 / 12)
    assert rates['agent_success_rate'] == pytest.approx(8 / 12)
    assert (rates['agent_success_low'], rates['agent_success_high']) == pytest.approx(
        clustered_wilson_interval([4, 2, 2], [4, 4, 4]))
    assert (rates['deadlock_runs'], rates['deadlocked_agents']) == (1, 2)
    assert rates['min_pair_distance_m'] == pytest.approx(1.9)
    # Rows of a journal written before the figures existed have none.
    assert agent_rates(group.drop(columns='agents')) == {}
