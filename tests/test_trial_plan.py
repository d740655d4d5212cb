"""What a trial needs of the graph, and the runner's warning about the realization."""

import dataclasses
from pathlib import Path
from types import SimpleNamespace

from formation_common import names
from formation_lab.scenario import load_scenario
from formation_tools.bag import BagContents
from formation_trials.analyze import bag_odometry_topic
from formation_trials.recorder import trial_topics
from formation_trials.trial_plan import (MatchingReports, expected_endpoints, realization_warning,
                                         unmatched)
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


def test_with_external_plants_the_formation_reads_the_robot_sides_odometry():
    """The plant's odometry reaches its robot side and the monitor; the controller,
    the relay, the runner and the recorder read formation/odom."""
    swap4 = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    endpoints = dict((topic, (pubs, subs)) for topic, pubs, subs in expected_endpoints(
        swap4, 'realtime', recorded=True, monitor=True, plants='external'))
    assert endpoints[names.robot_topic(1, names.ODOM)] == (1, 2)
    assert endpoints[names.robot_topic(1, names.FORMATION_ODOM)] == (1, 4)
    assert endpoints[names.robot_topic(1, names.EFFORT_COMMANDS)] == (1, 1)
    own = dict((topic, (pubs, subs)) for topic, pubs, subs in expected_endpoints(
        swap4, 'realtime', recorded=True, monitor=True))
    assert own[names.robot_topic(1, names.ODOM)] == (1, 5)
    assert names.robot_topic(1, names.FORMATION_ODOM) not in own


def test_with_external_plants_the_bag_holds_the_formations_odometry_and_is_analysed_so():
    """formation/odom, one state per control period, in place of the plant's 200 Hz
    odom and efforts; the analysis takes a robot's odometry from whichever it holds."""
    swap4 = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    recorded = dict(trial_topics(swap4, 'realtime', monitor=True, plants='external'))
    assert recorded[names.robot_topic(1, names.FORMATION_ODOM)] == names.ODOM.type
    assert names.robot_topic(1, names.ODOM) not in recorded
    assert names.robot_topic(1, names.EFFORT_COMMANDS) not in recorded
    assert names.robot_topic(1, names.JOINT_STATES) not in recorded
    external = BagContents(Path('bag'), {'/robot_1/formation/odom': (names.ODOM.type, 400)},
                           0, 1, {})
    own = BagContents(Path('bag'), {'/robot_1/odom': (names.ODOM.type, 400)}, 0, 1, {})
    assert bag_odometry_topic(external, swap4, 1) == '/robot_1/formation/odom'
    assert bag_odometry_topic(own, swap4, 1) == '/robot_1/odom'


def test_a_node_short_of_the_publishers_the_runner_sees_is_named_with_its_counts():
    reports = MatchingReports()
    reports.take(SimpleNamespace(status=[SimpleNamespace(name='/robot_1/robot_sim', values=[
        SimpleNamespace(key=names.MATCHED_INPUTS_KEY, value='/e_stop=0 /robot_1/cmd_wheel_torque=1'),
        SimpleNamespace(key=names.LIFECYCLE_STATE_KEY, value='inactive')])]))
    runner = SimpleNamespace(count_publishers={'/e_stop': 0, '/robot_1/cmd_wheel_torque': 2}.get,
                             subscriptions=[])
    assert reports.matched == {'/robot_1/robot_sim': {'/e_stop': 0, '/robot_1/cmd_wheel_torque': 1}}
    assert unmatched(reports, runner, ['/robot_1/robot_sim', '/relay']) == {
        '/robot_1/robot_sim': '/robot_1/cmd_wheel_torque 1/2', '/relay': 'not heard'}
    runner = SimpleNamespace(count_publishers={'/e_stop': 0, '/robot_1/cmd_wheel_torque': 1}.get,
                             subscriptions=[])
    assert unmatched(reports, runner, ['/robot_1/robot_sim']) == {}


def test_the_runners_own_subscriptions_wait_for_their_publishers_too():
    matched = SimpleNamespace(topic_name='/clock', get_publisher_count=lambda: 1)
    late = SimpleNamespace(topic_name='/robot_1/odom', get_publisher_count=lambda: 0)
    runner = SimpleNamespace(count_publishers={'/clock': 1, '/robot_1/odom': 1}.get,
                             subscriptions=[matched, late],
                             get_fully_qualified_name=lambda: '/formation_trial')
    assert unmatched(MatchingReports(), runner, []) == {'/formation_trial': '/robot_1/odom 0/1'}
