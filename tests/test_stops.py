"""The collision monitor's decisions (formation_safety.stops), without ROS: the
clearance threshold, the odometry timeout, releases and the e-stop."""

import math

import pytest

from formation_safety.stops import MonitorError, Stop, StopMonitor

#: Robots 1 and 2 of radius 1 m, robot 3 of 0.5 m: clearance of 1 and 2 at centre
#: distance d is d - 2.
RADII = {1: 1.0, 2: 1.0, 3: 0.5}


def monitor(clearance_m=0.5, odom_timeout_s=1.0):
    return StopMonitor(RADII, clearance_m, odom_timeout_s)


def test_a_pair_below_the_clearance_threshold_stops_both_its_robots_once():
    m = monitor()
    assert m.odometry(1, 0.0, 0.0, 0.0, 0.0, 0.0) == []
    # Clearance 2.6 - 2 = 0.6 m: outside the zone.
    assert m.odometry(2, 0.0, 0.0, 2.6, 0.0, 0.0) == []
    stops = m.odometry(2, 0.1, 0.1, 2.4, 0.0, 0.0)
    assert [stop.robot_id for stop in stops] == [1, 2]
    assert 'clearance 0.400 m to robot 2' in stops[0].reason
    assert 'clearance 0.400 m to robot 1' in stops[1].reason
    assert 'below 0.5 m' in stops[0].reason and 't = 0.100 s' in stops[0].reason
    # Closer still: the robots are stopped already, nothing new.
    assert m.odometry(1, 0.2, 0.2, 0.5, 0.0, 0.0) == []
    assert set(m.stopped) == {1, 2}
    # The third robot, far away, is not stopped.
    assert m.odometry(3, 0.2, 0.2, 20.0, 0.0, 0.0) == [] and 3 not in m.stopped


def test_the_threshold_is_strict_and_uses_each_robots_own_radius():
    m = monitor()
    # Clearance of 1 and 3 at d = 2.0: 2.0 - 1.0 - 0.5 = 0.5 m, not below 0.5 m.
    m.odometry(1, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert m.odometry(3, 0.0, 0.0, 0.0, 2.0, 0.0) == []
    stops = m.odometry(3, 0.1, 0.1, 0.0, 1.99, 0.0)
    assert stops == [Stop(1, m.stopped[1]), Stop(3, m.stopped[3])]


def test_a_state_older_than_its_partners_counts_the_way_it_may_have_come_since():
    """Robot 2's latest state is 0.5 s older than robot 1's, at 0.8 m/s: it may be
    0.4 m closer by now, so 0.6 m of clearance between those states is 0.2 m."""
    m = monitor()
    m.odometry(2, 0.0, 9.5, 2.6, 0.0, 0.8)
    stops = m.odometry(1, 0.0, 10.0, 0.0, 0.0, 0.0)
    assert [stop.robot_id for stop in stops] == [1, 2]
    assert 'clearance 0.200 m to robot 2 (0.400 m of it allowed for stale state)' in \
        stops[0].reason
    # The same states at the same stamp: outside the zone.
    same = monitor()
    same.odometry(2, 0.0, 10.0, 2.6, 0.0, 0.8)
    assert same.odometry(1, 0.0, 10.0, 0.0, 0.0, 0.0) == []
    # The newer robot's own speed does not count, whatever its sign.
    ahead = monitor()
    ahead.odometry(2, 0.0, 9.5, 2.6, 0.0, 0.0)
    assert ahead.odometry(1, 0.0, 10.0, 0.0, 0.0, -5.0) == []


def test_a_pair_first_seen_inside_the_zone_stops_its_robots():
    m = monitor()
    m.odometry(1, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert {stop.robot_id for stop in m.odometry(2, 0.0, 0.0, 1.0, 0.0, 0.0)} == {1, 2}


def test_a_released_robot_is_stopped_again_only_when_its_pair_reenters_the_zone():
    m = monitor()
    m.odometry(1, 0.0, 0.0, 0.0, 0.0, 0.0)
    m.odometry(2, 0.0, 0.0, 2.2, 0.0, 0.0)
    assert 'clearance' in m.release(1) and 'clearance' in m.release(2)
    assert m.release(2) is None
    assert m.stopped == {}
    # Still inside: a person released them there, so they may drive out.
    assert m.odometry(2, 0.1, 0.1, 2.1, 0.0, 0.0) == []
    # Out of the zone, then back in: stopped again.
    assert m.odometry(2, 0.2, 0.2, 2.6, 0.0, 0.0) == []
    assert {stop.robot_id for stop in m.odometry(2, 0.3, 0.3, 2.3, 0.0, 0.0)} == {1, 2}


def test_a_robot_whose_odometry_stops_is_stopped_once_per_gap():
    m = monitor(odom_timeout_s=1.0)
    m.odometry(1, 0.0, 0.0, 0.0, 0.0, 0.0)
    m.odometry(3, 0.0, 0.0, 10.0, 0.0, 0.0)
    m.odometry(3, 0.9, 0.9, 10.0, 0.0, 0.0)
    assert m.silence(1.0) == []
    stops = m.silence(1.05)
    assert stops == [Stop(1, m.stopped[1])]
    assert 'no odometry for 1.050 s (timeout 1 s)' in stops[0].reason
    # The gap goes on: said once.
    assert m.silence(5.0) == [Stop(3, m.stopped[3])]
    assert m.silence(6.0) == []
    # Odometry back: the stop holds (it is latched) ...
    m.odometry(1, 6.1, 6.1, 0.0, 0.0, 0.0)
    assert 1 in m.stopped
    # ... and once released, a new gap stops the robot again.
    m.release(1)
    assert m.silence(7.2) == [Stop(1, m.stopped[1])]


def test_a_robot_never_heard_is_not_timed_out():
    m = monitor()
    m.odometry(1, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert [stop.robot_id for stop in m.silence(10.0)] == [1]


def test_the_e_stop_is_reported_until_its_explicit_release():
    m = monitor()
    assert m.e_stop(True, 2.5) is True
    assert m.e_stop_since == 2.5
    # Repeated: no change, the first time stays.
    assert m.e_stop(True, 3.0) is False and m.e_stop_since == 2.5
    # The e-stop is not one of the monitor's own stops, which stay independent.
    assert m.stopped == {}
    assert m.e_stop(False, 4.0) is True and m.e_stop_since is None
    assert m.e_stop(False, 5.0) is False


@pytest.mark.parametrize('robot, t, x, speed', [
    (1, math.nan, 0.0, 0.0), (1, 0.0, math.inf, 0.0), (1, 0.0, 0.0, math.nan), (9, 0.0, 0.0, 0.0)])
def test_odometry_that_cannot_be_used_is_refused_and_changes_nothing(robot, t, x, speed):
    m = monitor()
    m.odometry(2, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(MonitorError):
        m.odometry(robot, t, t, x, 0.0, speed)
    assert m.stopped == {} and m.silence(0.5) == []


@pytest.mark.parametrize('radii, clearance, timeout, fragment', [
    ({1: 0.0}, 0.5, 1.0, 'safety radii'),
    ({1: math.nan}, 0.5, 1.0, 'safety radii'),
    (RADII, -0.1, 1.0, 'clearance_m'),
    (RADII, math.inf, 1.0, 'clearance_m'),
    (RADII, 0.5, 0.0, 'odom_timeout_s'),
    (RADII, 0.5, math.nan, 'odom_timeout_s'),
])
def test_a_monitor_with_bad_settings_is_refused(radii, clearance, timeout, fragment):
    with pytest.raises(MonitorError, match=fragment):
        StopMonitor(radii, clearance, timeout)
