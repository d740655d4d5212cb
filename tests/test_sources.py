"""One trusted source per input (formation_common.sources): who is meant to publish each
topic, and which second publishers are news."""

from formation_common.sources import (
    UNKNOWN_NODE_NAME, Endpoint, Source, SourceWatch, endpoint, expected_publisher, reported)

ROBOT_SIM = Endpoint('/robot_2/robot_sim', 'aa')
CONTROLLER = Endpoint('/robot_2/formation_controller', 'bb')
STRANGER = Endpoint('/stranger', 'cc')


def test_each_input_has_the_node_of_the_trial_that_publishes_it():
    assert expected_publisher('/robot_1/robot_loop/internals') == Source('/robot_1/robot_sim')
    assert expected_publisher('/robot_1/radio/broadcast') == Source(
        '/robot_1/formation_controller')
    assert expected_publisher('/robot_3/radio/neighbour_states') == Source('/range_relay')
    assert expected_publisher('/robot_3/radio/neighbour_broadcasts') == Source('/range_relay')
    assert expected_publisher('/reference') == Source('/reference_generator')
    assert expected_publisher('/clock') == Source('/lockstep_clock')


def test_a_robot_command_is_a_motor_topic_whatever_the_namespace_format():
    for relative in ('cmd_wheel_torque', 'robot_loop/command', 'cmd_vel'):
        assert expected_publisher(f'/fleet/robot_7/{relative}') == Source(
            '/fleet/robot_7/formation_controller', motor=True)
    assert expected_publisher('/fleet/robot_7/effort_controller/commands') == Source(
        '/fleet/robot_7/robot_side', motor=True, also=('/fleet/robot_7/formation_controller',))
    assert expected_publisher('/fleet/robot_7/velocity_controller/commands') == Source(
        '/fleet/robot_7/robot_side', motor=True)
    assert not expected_publisher('/robot_1/odom').motor
    assert expected_publisher('/fleet/robot_7/formation/odom') == Source(
        '/fleet/robot_7/robot_side')


def test_odometry_has_one_publisher_of_any_name():
    """A real robot's driver publishes it under a name the project does not know."""
    assert expected_publisher('/robot_1/odom') == Source(None)
    watch = watched('/robot_2/odom')
    driver = Endpoint('/robot_2/diff_drive_controller', 'dd')
    assert watch.judge('/robot_2/odom', [driver]) is None
    found = watch.judge('/robot_2/odom', [driver, STRANGER])
    assert set(found.strangers) == {'/robot_2/diff_drive_controller', '/stranger'}
    assert found.text().endswith('(expected one publisher)')
    # Seen alone first, the driver is the trusted one and the newcomer the stranger.
    watch = watched('/robot_2/odom')
    assert watch.needs_incumbent('/robot_2/odom')
    watch.seen_alone('/robot_2/odom', driver)
    assert not watch.needs_incumbent('/robot_2/odom')
    assert watch.judge('/robot_2/odom', [STRANGER, driver]).strangers == ('/stranger',)


def test_either_the_robot_side_or_the_controller_may_publish_efforts_but_not_both():
    topic = '/robot_2/effort_controller/commands'
    side = Endpoint('/robot_2/robot_side', 'ee')
    watch = watched(topic)
    found = watch.judge(topic, [side, STRANGER])
    assert found.strangers == ('/stranger',)
    assert found.text().endswith('(expected only /robot_2/robot_side or '
                                 '/robot_2/formation_controller)')
    both = watched(topic).judge(topic, [side, CONTROLLER])
    assert set(both.strangers) == {'/robot_2/robot_side', '/robot_2/formation_controller'}


def test_topics_with_many_publishers_or_not_of_the_project_have_no_source():
    assert expected_publisher('/diagnostics') is None
    assert expected_publisher('/odom') is None
    assert expected_publisher('/robot_1/camera') is None


def test_an_endpoint_is_named_by_its_fully_qualified_node_name_or_marked_unknown():
    assert endpoint('robot_sim', '/robot_1', [1, 2, 255]) == Endpoint('/robot_1/robot_sim',
                                                                      '0102ff')
    assert endpoint('range_relay', '/', b'\x07') == Endpoint('/range_relay', '07')
    unknown = endpoint(UNKNOWN_NODE_NAME, '_NODE_NAMESPACE_UNKNOWN_', [9])
    assert unknown == Endpoint('', '09')
    assert 'no known node' in unknown.label() and '09' in unknown.label()


def watched(topic='/robot_2/cmd_wheel_torque', patience=2):
    watch = SourceWatch(patience)
    watch.watch(topic)
    return watch


def test_one_publisher_is_no_news_whoever_it_is():
    watch = watched()
    assert watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER]) is None
    assert watch.judge('/robot_2/cmd_wheel_torque', [STRANGER]) is None
    assert watch.judge('/robot_2/cmd_wheel_torque', []) is None
    assert not watch.crowded


def test_a_second_publisher_is_reported_once_naming_topic_and_stranger():
    watch = watched()
    found = watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, STRANGER])
    assert found.strangers == ('/stranger',)
    assert found.source == Source('/robot_2/formation_controller', motor=True)
    assert found.text() == ('/robot_2/cmd_wheel_torque has a second publisher: /stranger '
                            '(expected only /robot_2/formation_controller)')
    assert found.diagnostic() == ('second publisher /robot_2/cmd_wheel_torque', '/stranger')
    assert watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, STRANGER]) is None
    # It stays crowded after the stranger left: the robot keeps braking.
    assert watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER]) is None
    assert watch.crowded == {'/robot_2/cmd_wheel_torque'}


def test_a_report_on_diagnostics_reads_back_as_the_second_publisher_it_reports():
    found = watched().judge('/robot_2/cmd_wheel_torque', [CONTROLLER, STRANGER, ROBOT_SIM])
    assert reported(*found.diagnostic()) == found
    assert reported('rejected /robot_2/odom', '3') is None
    assert reported('second publisher /not_ours', '/stranger') is None
    assert reported('second publisher /robot_2/cmd_wheel_torque', '') is None


def test_a_new_stranger_is_news_and_the_report_names_every_stranger():
    watch = watched()
    watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, STRANGER])
    other = Endpoint('/other', 'dd')
    found = watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, STRANGER, other])
    assert found.strangers == ('/stranger', '/other')


def test_a_stranger_that_took_the_expected_name_is_still_a_second_publisher():
    watch = watched()
    impostor = Endpoint('/robot_2/formation_controller', 'ee')
    found = watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, impostor])
    assert found.strangers == ('/robot_2/formation_controller',) * 2


def test_a_stranger_without_a_node_name_waits_a_few_looks_for_it():
    watch = watched(patience=2)
    unnamed = Endpoint('', 'cc')
    assert watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, unnamed]) is None
    assert watch.crowded  # already known to be crowded, before it is reported
    found = watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, STRANGER])
    assert found.strangers == ('/stranger',)
    watch = watched(patience=2)
    for _ in range(2):
        assert watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, unnamed]) is None
    found = watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, unnamed])
    assert 'no known node' in found.strangers[0]


def test_the_last_look_reports_an_unnamed_stranger_at_once():
    watch = watched()
    found = watch.judge('/robot_2/cmd_wheel_torque', [CONTROLLER, Endpoint('', 'cc')], final=True)
    assert found is not None


def test_a_topic_of_unknown_source_expects_one_publisher_of_any_name():
    watch = watched('/robot_1/camera')
    found = watch.judge('/robot_1/camera', [ROBOT_SIM, STRANGER])
    assert found.strangers == ('/robot_2/robot_sim', '/stranger')
    assert 'expected one publisher' in found.text() and not found.source.motor
