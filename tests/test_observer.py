"""The runner's observer takes the second publishers the nodes report on
``/diagnostics`` as its own (a stranger may come and go between two of its looks)."""

from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from formation_lab.scenario import load_scenario
from formation_trials.observer import TrialObserver

ROOT = Path(__file__).resolve().parents[1]


def report(key, value):
    msg = DiagnosticArray()
    msg.status.append(DiagnosticStatus(name='/robot_1/formation_controller',
                                       values=[KeyValue(key=key, value=value)]))
    return msg


def observer(node):
    said = []
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4.yaml')
    return TrialObserver(node, scenario, said.append), said


def test_a_reported_stranger_on_a_state_topic_is_kept_and_said_once(ros_node):
    node, _ = ros_node
    seen, said = observer(node)
    seen.take_reports(report('second publisher /robot_1/odom', '/test_probe'))
    seen.take_reports(report('second publisher /robot_1/odom', '/test_probe'))
    assert seen.second_publishers == {'/robot_1/odom': ['/test_probe']}
    assert seen.unsafe is None
    assert len(said) == 1 and said[0].startswith('/robot_1/odom has a second publisher: /test_probe')


def test_a_reported_stranger_on_a_command_topic_makes_the_trial_unsafe(ros_node):
    node, _ = ros_node
    seen, said = observer(node)
    seen.take_reports(report('second publisher /robot_2/cmd_wheel_torque', '/test_probe'))
    assert seen.second_publishers == {'/robot_2/cmd_wheel_torque': ['/test_probe']}
    assert seen.unsafe is not None and said[0].startswith('UNSAFE')


def test_other_values_and_topics_not_the_projects_are_not_reports(ros_node):
    node, _ = ros_node
    seen, said = observer(node)
    seen.take_reports(report('second publisher /chatter', '/test_probe'))
    seen.take_reports(report('messages refused', '3'))
    assert seen.second_publishers == {} and said == []
