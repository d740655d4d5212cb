"""RealTimeWatch: a realtime trial that cannot keep real time is said to, and when."""

import pytest

from formation_trials.realtime_watch import RateBound, RealTimeWatch, SilentRobots

PERIOD = 0.02


def watch():
    return RealTimeWatch(PERIOD, {1: '/robot_1/formation_controller', 2: '/robot_2/formation_controller'},
                         {1: '/robot_1/robot_sim', 2: '/robot_2/robot_sim'})


def run(w, until, rate_of, start=0.0):
    """Feed both robots' law instants and states up to trial time ``until``, robot r
    running its law at ``rate_of(r, t)`` Hz; the first line said, and when."""
    t = start
    next_law = {1: start, 2: start}
    while t <= until:
        for rid in (1, 2):
            w.state(rid, t)
            if t >= next_law[rid] - 1e-9:
                w.law(rid, t)
                next_law[rid] = t + 1.0 / rate_of(rid, t)
        said = w.check(t)
        if said:
            return said, t
        t = round(t + PERIOD, 9)
    return None, None


def test_a_trial_at_its_rate_is_never_starved():
    w = watch()
    assert run(w, 10.0, lambda rid, t: 50.0) == (None, None)
    timing = w.timing()
    assert timing['starved'] is None
    assert timing['lowest_control_rate_hz']['/robot_1/formation_controller'] == pytest.approx(50.0, abs=1.0)
    assert timing['worst_lateness']['seconds'] < 1e-6


def test_a_controller_below_the_bound_for_a_window_is_named_with_its_rate():
    w = watch()
    said, when = run(w, 10.0, lambda rid, t: 50.0 if rid == 1 or t < 3.0 else 25.0)
    assert 'could not keep real time' in said and '/robot_2/formation_controller' in said
    assert 'not the law' in said and 'Hz of its 50 Hz' in said
    # The rate over the last second falls below the bound (40 Hz) once more than
    # 0.4 s of it ran at 25 Hz, and stays below for a second more.
    assert 4.4 <= when <= 4.4 + 2 * PERIOD
    assert w.timing()['starved'] == said
    assert w.timing()['worst_lateness']['node'] == '/robot_2/formation_controller'
    assert w.timing()['worst_lateness']['seconds'] == pytest.approx(PERIOD, abs=1e-6)
    assert w.check(when + 1.0) is None   # said once


def test_a_short_stall_within_the_bound_is_not_starvation():
    w = watch()
    # 0.1 s without the law is 5 of 50 instants a second: 90 % of the rate.
    said, _ = run(w, 5.0, lambda rid, t: 10.0 if 2.0 <= t < 2.1 else 50.0)
    assert said is None
    assert w.lateness()['/robot_1/formation_controller'] == pytest.approx(0.08, abs=1e-6)


def test_odometry_behind_the_runner_is_reported_not_judged():
    w = watch()
    run(w, 2.0, lambda rid, t: 50.0)
    # The runner's own lateness is in it: no verdict, only the figure.
    assert w.check(2.15) is None
    assert w.odometry_lag()['/robot_1/robot_sim'] == pytest.approx(0.15)
    assert w.timing()['odometry_lag_s']['/robot_2/robot_sim'] == pytest.approx(0.15)


def test_a_dip_shorter_than_the_window_is_not_starvation():
    w = watch()
    # 0.8 s at 25 Hz: the rate over a second is below 40 Hz for 0.4 s only.
    said, _ = run(w, 6.0, lambda rid, t: 25.0 if 2.0 <= t < 2.8 else 50.0)
    assert said is None
    assert w.timing()['lowest_control_rate_hz']['/robot_1/formation_controller'] < 40.0


def test_a_controller_that_does_not_run_the_law_is_not_judged_while_silent():
    """Dead (the runner reports it) or braking while the reference is paused (the
    trial's time pauses with it): its windows are on its own instants' time."""
    w = watch()
    run(w, 3.0, lambda rid, t: 50.0)
    # Robot 2 silent while the runner's time goes on; robot 1 at its rate.
    for k in range(1, 150):
        w.law(1, 3.0 + k * PERIOD)
        assert w.check(3.0 + k * PERIOD) is None
    # Robot 2 goes on after a pause of its trial time: contiguous instants.
    for k in range(1, 100):
        w.law(2, 3.0 + k * PERIOD)
    assert w.check(6.0) is None


def test_no_verdict_before_a_whole_window_was_run():
    w = watch()
    w.law(1, 0.0)
    w.law(2, 0.0)
    assert w.check(0.5) is None


@pytest.mark.parametrize('fraction, window', [(0.0, 1.0), (1.5, 1.0), (0.8, 0.0), (0.8, float('nan'))])
def test_a_bound_that_means_nothing_is_refused(fraction, window):
    with pytest.raises(ValueError, match='rate'):
        RateBound(fraction, window)


def test_no_trial_ends_clean_below_the_bound():
    w = watch()
    assert w.whole_trial({1: 49.0, 2: 41.0}) is None
    said = w.whole_trial({1: 49.0, 2: 39.0})
    assert 'could not keep real time' in said and '/robot_2/formation_controller' in said
    assert 'over the whole trial' in said and w.starved == said


def test_a_physics_more_than_a_fifth_of_a_window_late_is_starvation():
    w = watch()
    w.physics_late('/robot_1/robot_sim', 0.15)
    assert w.starved is None
    w.physics_late('/robot_1/robot_sim', 0.25)
    assert 'could not keep real time' in w.starved and '/robot_1/robot_sim' in w.starved
    assert w.check(1.0) == w.starved and w.check(1.1) is None


def test_a_robot_whose_odometry_stops_is_said_silent_once_and_heard_again():
    said = []
    silent = SilentRobots(said.append, silent_s=0.5)
    for now in (0.0, 0.02, 0.04):
        silent.heard(2, now)
        silent.check(now)
    silent.check(0.5)
    assert said == []
    silent.check(0.6)
    silent.check(1.5)
    assert said == ['robot 2: no odometry for 0.56 s (its host or its link down, or its plant '
                    'stopped)']
    silent.heard(2, 2.54)
    assert said[-1] == 'robot 2: odometry again after 2.50 s'
    assert silent.silences == {2: [2.5]}
