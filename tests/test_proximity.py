"""The robot's own proximity stop: it engages inside a_ij plus a margin grown by the
speeds and the age of what it heard, says why, releases with hysteresis, forgets."""

import pytest

from formation_robot.proximity import ProximitySettings, ProximityStop

A = 2.0


def stop():
    return ProximityStop({2: A, 3: A})


def test_it_engages_inside_the_bound_and_says_who_and_why():
    s = stop()
    s.hear(1.0, 2, 2.5, 0.0, 0.0)
    # At rest, a fresh state: the bound is a_ij + 0.1 m + 0 m/s.
    assert s.check(1.0, 0.0, 0.0, 0.0) == (False, None)
    s.hear(1.0, 2, 2.05, 0.0, 0.0)
    engaged, line = s.check(1.0, 0.0, 0.0, 0.0)
    assert engaged and 'robot 2 at 2.050 m, inside 2.100 m' in line
    assert s.engaged is not None and s.last == s.engaged


def test_the_margin_grows_with_the_speeds_and_the_age_of_the_neighbours_state():
    s = stop()
    s.hear(1.0, 2, 2.25, 0.0, 1.0)
    # Fresh: 2 + 0.1 + (1 + 1) * 0.05 = 2.2 m: clear.
    assert s.check(1.0, 0.0, 0.0, 1.0)[0] is False
    # The same state 0.1 s old: what the neighbour may have moved since, 1 m/s * 0.1 s,
    # is added (the robot's own state is current): 2.3 m, engaged.
    assert s.check(1.1, 0.0, 0.0, 1.0)[0] is True
    assert '0.100 s old' in s.engaged


def test_it_releases_only_beyond_the_hysteresis():
    s = stop()
    s.hear(1.0, 2, 2.0, 0.0, 0.0)
    assert s.check(1.0, 0.0, 0.0, 0.0)[0]
    s.hear(1.02, 2, 2.15, 0.0, 0.0)
    assert s.check(1.02, 0.0, 0.0, 0.0) == (True, None)
    s.hear(1.04, 2, 2.3, 0.0, 0.0)
    engaged, line = s.check(1.04, 0.0, 0.0, 0.0)
    assert not engaged and 'released' in line
    assert s.engaged is None and 'robot 2' in s.last


def test_a_neighbour_not_heard_for_forget_s_is_forgotten():
    s = stop()
    s.hear(1.0, 3, 2.0, 0.0, 0.0)
    assert s.check(1.5, 0.0, 0.0, 0.0)[0]
    assert s.check(2.1, 0.0, 0.0, 0.0) == (False, 'proximity stop released: every neighbour is clear')


def test_strangers_stale_and_non_finite_states_are_not_taken():
    s = stop()
    s.hear(1.0, 9, 0.0, 0.0, 0.0)                 # not a pair of this robot
    s.hear(1.0, 2, float('nan'), 0.0, 0.0)
    assert s.check(1.0, 0.0, 0.0, 0.0) == (False, None)
    s.hear(2.0, 2, 5.0, 0.0, 0.0)
    s.hear(1.5, 2, 0.0, 0.0, 0.0)                 # older than the one held
    assert s.check(2.0, 0.0, 0.0, 0.0) == (False, None)


@pytest.mark.parametrize('name', ['margin_m', 'reaction_s', 'release_m', 'forget_s'])
def test_settings_that_mean_nothing_are_refused(name):
    with pytest.raises(ValueError, match=f'proximity.{name}'):
        ProximitySettings(**{name: -1.0})


def test_after_a_pause_the_neighbours_state_is_as_old_as_it_was_and_newer_ones_are_taken():
    """A pause moves the trial's start 2 s later: a state heard at t = 4.0 on the old
    time is one of t = 2.0 on the new one, replaced by the next, never forgotten early."""
    s = stop()
    s.hear(4.0, 2, 5.0, 0.0, 0.0)
    s.shift(2.0)
    s.hear(2.02, 2, 0.5, 0.0, 0.0)
    engaged, line = s.check(2.04, 0.0, 0.0, 0.0)
    assert engaged and 'robot 2' in line and 'its state 0.020 s old' in line
