"""What a trial needs of the graph, and the runner's warning about the realization."""

import dataclasses

from formation_common import names
from formation_lab.scenario import load_scenario
from formation_trials.trial_plan import expected_endpoints, realization_warning
from trial_checks import ROOT


def test_the_runner_warns_of_the_single_rate_law_in_realtime_only():
    single = load_scenario(ROOT / 'scenarios' / 'swap4_realtime_workaround.yaml')
    assert 'single-rate' in realization_warning(single, 'realtime')
    assert realization_warning(single, 'lockstep') is None
    live = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    assert realization_warning(live, 'realtime') is None


def test_a_realtime_trial_without_prediction_is_warned_of():
    live = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    unpredicted = dataclasses.replace(live, neighbour_prediction=False)
    assert 'neighbour_prediction' in realization_warning(unpredicted, 'realtime')


def test_the_commands_a_trial_waits_for_follow_where_the_torque_loop_runs():
    single = dict((topic, (pubs, subs)) for topic, pubs, subs in expected_endpoints(
        load_scenario(ROOT / 'scenarios' / 'swap4.yaml'), 'lockstep'))
    assert single[names.robot_topic(1, names.CMD_WHEEL_TORQUE)] == (1, 1)
    assert names.robot_topic(1, names.LOOP_COMMAND) not in single
    assert single[names.CLOCK.name] == (1, 5)
    at_robot = dict((topic, (pubs, subs)) for topic, pubs, subs in expected_endpoints(
        load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml'), 'realtime', recorded=True))
    assert at_robot[names.robot_topic(1, names.LOOP_COMMAND)] == (1, 2)
    assert at_robot[names.robot_topic(1, names.LOOP_INTERNALS)] == (1, 2)
    assert names.robot_topic(1, names.CMD_WHEEL_TORQUE) not in at_robot
    assert names.CLOCK.name not in at_robot
