"""The neighbour memory: which neighbours a robot uses when it did not hear them, and
neighbours predicted to the instant of use."""

import math

import pytest

from formation_controller.law import LawError, RobotState, SharedTerms
from formation_controller.neighbours import NeighbourMemory, terms_at_rest
from formation_common.trial_time import ClockOffset
from formation_controller.prediction import HORIZON_S, advance_state, advance_terms

PAIRS = {2: (2.0, 4.0), 3: (2.0, 4.0)}
#: A radio range well beyond b_ij = 4 m: the range test keeps every neighbour of the
#: tests that are not about it.
RC = 10.0


def at(x, y, v=0.0):
    """Robot i's own state: at (x, y), moving at v."""
    return RobotState(x, y, 0.0, v, 0.0)


HOME = at(0.0, 0.0)


def state(x, y, v=0.5):
    return RobotState(x, y, 0.0, v, 0.1)


def terms(robot_id, alpha_v=0.4):
    return SharedTerms(robot_id, (1.0, 2.0), (0.1, 0.2), 0.3, alpha_v, 0.05, (0.01, 0.02))


def test_heard_now_is_used_as_heard_and_waits_for_its_terms():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    known, forgotten = memory.select(0.0, HOME, {3: (0.0, state(3.0, 0.0)),
                                                        2: (0.0, state(0.0, 3.0))})
    assert [kn.neighbour.id for kn in known] == [2, 3]
    assert all(kn.terms is None and kn.source == 'heard' and kn.age == 0.0 for kn in known)
    assert known[0].neighbour.a == 2.0 and known[0].neighbour.b == 4.0
    assert forgotten == []


def test_a_lost_message_leaves_the_last_broadcast_in_use_until_the_hold_expires():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    memory.hear_broadcast(0.0, state(3.0, 0.0), terms(2))
    known, _ = memory.select(0.5, HOME)
    assert len(known) == 1
    kn = known[0]
    assert kn.source == 'broadcast' and kn.terms == terms(2) and kn.age == 0.5
    assert (kn.neighbour.x, kn.neighbour.v) == (3.0, 0.5)
    known, forgotten = memory.select(1.0 + 1e-9, HOME)
    assert known == [] and forgotten == [2]
    # Forgotten once, not again at every instant.
    assert memory.select(1.5, HOME) == ([], [])


def test_a_remembered_neighbour_beyond_b_is_dropped_without_a_word():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    memory.hear_broadcast(0.0, state(3.9, 0.0), terms(2))
    assert len(memory.select(0.1, HOME)[0]) == 1
    # The robot itself moved away: the potential is exactly zero there.
    assert memory.select(0.2, at(-0.2, 0.0)) == ([], [])
    # ... and the broadcast is still remembered should the robot come back.
    assert len(memory.select(0.3, HOME)[0]) == 1


def test_a_neighbour_whose_controller_is_silent_is_seen_at_its_relayed_state_at_rest():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    memory.hear_broadcast(0.0, state(3.0, 0.0), terms(2))
    memory.hear_state(0.2, 2, state(2.9, 0.0, v=0.3))
    assert memory.select(0.2, HOME)[0][0].source == 'broadcast'
    memory.hear_state(0.3, 2, state(2.8, 0.0, v=0.2))
    (kn,), _ = memory.select(0.3, HOME)
    assert kn.source == 'state' and kn.terms == terms_at_rest(2)
    assert (kn.neighbour.x, kn.neighbour.v) == (2.8, 0.2)
    assert kn.terms.alpha_v == kn.terms.alpha_v_dot == 0.0 and kn.terms.phi_e_a_omega == (0.0, 0.0)
    # A broadcast again: the controller is back.
    memory.hear_broadcast(0.35, state(2.75, 0.0), terms(2))
    assert memory.select(0.4, HOME)[0][0].source == 'broadcast'


def test_older_records_never_replace_newer_ones_and_strangers_are_ignored():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    memory.hear_broadcast(0.5, state(3.0, 0.0), terms(2, alpha_v=0.5))
    memory.hear_broadcast(0.4, state(1.0, 0.0), terms(2, alpha_v=0.1))
    memory.hear_broadcast(0.5, state(1.0, 0.0), terms(9))
    memory.hear_state(0.5, 9, state(1.0, 0.0))
    known, _ = memory.select(0.6, HOME, {9: (0.6, state(1.0, 1.0))})
    assert [(kn.neighbour.id, kn.terms.alpha_v) for kn in known] == [(2, 0.5)]


@pytest.mark.parametrize('hold, silent', [(0.0, 0.1), (math.nan, 0.1), (1.0, -1.0), (1.0, math.inf)])
def test_bad_hold_times_are_refused(hold, silent):
    with pytest.raises(LawError, match='must be finite and > 0'):
        NeighbourMemory(PAIRS, hold, silent, comm_radius=RC)


# --- prediction to the instant of use ----------------------------------------------

def on_arc(x0, y0, phi0, v, w, t):
    """The exact pose of a unicycle after ``t`` on an arc of constant v, w."""
    if w == 0.0:
        return RobotState(x0 + v * t * math.cos(phi0), y0 + v * t * math.sin(phi0), phi0, v, w)
    phi = phi0 + w * t
    return RobotState(x0 + v / w * (math.sin(phi) - math.sin(phi0)),
                      y0 - v / w * (math.cos(phi) - math.cos(phi0)), phi, v, w)


@pytest.mark.parametrize('v, w', [(0.5, 0.3), (1.2, -2.5), (0.7, 0.0), (-0.4, 1e-3), (0.0, 1.0)])
@pytest.mark.parametrize('dt', [0.02, 0.16, 1.5])
def test_prediction_is_exact_on_an_arc_of_constant_v_w(v, w, dt):
    start = on_arc(1.0, -2.0, 0.4, v, w, 0.0)
    predicted = advance_state(start, dt)
    expected = on_arc(1.0, -2.0, 0.4, v, w, dt)
    for name in ('x', 'y', 'phi', 'v', 'w'):
        assert getattr(predicted, name) == pytest.approx(getattr(expected, name), abs=1e-12)


def test_fresh_information_is_not_touched():
    s = state(1.0, 2.0)
    assert advance_state(s, 0.0) is s
    t = terms(2)
    assert advance_terms(t, 0.0) is t


def test_terms_advance_by_the_rates_they_carry_and_the_others_hold():
    t = advance_terms(terms(2), 0.5)
    assert t.omega == pytest.approx((1.05, 2.1)) and t.alpha_v == pytest.approx(0.425)
    assert (t.omega_dot, t.alpha_phi, t.alpha_v_dot, t.phi_e_a_omega) == (
        (0.1, 0.2), 0.3, 0.05, (0.01, 0.02))


def test_memory_predicts_heard_and_remembered_states_and_decides_on_the_prediction():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC, predict=True)
    moving = RobotState(3.0, 0.0, 0.0, 1.0, 0.0)   # straight along +x at 1 m/s
    known, _ = memory.select(0.5, HOME, {3: (0.4, moving)})
    assert known[0].age == pytest.approx(0.1) and known[0].ahead == known[0].age
    assert known[0].neighbour.x == pytest.approx(3.1) and known[0].terms is None
    memory.hear_broadcast(0.0, moving, terms(2))
    (kn,), _ = memory.select(0.5, HOME)
    assert kn.neighbour.x == pytest.approx(3.5)
    assert kn.terms == advance_terms(terms(2), 0.5)
    # Not beyond the horizon: older information is advanced by the horizon, then held.
    (kn,), _ = memory.select(0.5 + HORIZON_S, HOME)
    assert kn.neighbour.x == pytest.approx(3.0 + HORIZON_S)
    assert kn.terms == advance_terms(terms(2), HORIZON_S)
    # Predicted beyond b_ij = 4 m: dropped, although its last broadcast was within.
    memory.hear_broadcast(0.8, RobotState(3.0, 0.0, 0.0, 2.5, 0.0), terms(2))
    assert memory.select(1.2, HOME) == ([], [])
    # Without prediction the same broadcast is used where it was.
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    memory.hear_broadcast(0.0, moving, terms(2))
    (kn,), _ = memory.select(1.0, HOME)
    assert kn.neighbour.x == 3.0 and kn.terms == terms(2)


def test_with_prediction_a_newer_relayed_state_moves_a_remembered_broadcast():
    """Realtime: the neighbour's controller has not broadcast for 0.2 s, but its
    dynamics still publish: it is where its relayed state says (here braking to rest),
    with the terms of its last broadcast, each advanced from its own stamp."""
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC, predict=True)
    memory.hear_broadcast(0.0, RobotState(3.0, 0.0, 0.0, 1.0, 0.0), terms(2))
    memory.hear_state(0.2, 2, RobotState(3.1, 0.0, 0.0, 0.0, 0.0))
    (kn,), _ = memory.select(0.25, HOME)
    assert kn.source == 'broadcast' and kn.age == 0.25
    assert (kn.neighbour.x, kn.neighbour.v) == (3.1, 0.0)
    assert kn.terms == advance_terms(terms(2), 0.25)
    # Without prediction state and terms stay those of one broadcast.
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    memory.hear_broadcast(0.0, RobotState(3.0, 0.0, 0.0, 1.0, 0.0), terms(2))
    memory.hear_state(0.2, 2, RobotState(3.1, 0.0, 0.0, 0.0, 0.0))
    (kn,), _ = memory.select(0.25, HOME)
    assert (kn.neighbour.x, kn.neighbour.v, kn.terms) == (3.0, 1.0, terms(2))


def test_memory_with_prediction_changes_nothing_for_fresh_states():
    heard = {3: (0.7, state(3.0, 0.0)), 2: (0.7, state(0.0, 3.0))}
    plain = NeighbourMemory(PAIRS, 1.0, 0.25, comm_radius=RC).select(0.7, HOME, heard)
    predicted = NeighbourMemory(PAIRS, 1.0, 0.25, comm_radius=RC, predict=True).select(0.7, HOME, heard)
    assert predicted == plain


def test_a_clock_offset_is_the_least_latency_and_late_handling_never_moves_it():
    clock = ClockOffset()
    assert clock.local(1.0) is None
    clock.hear(10_003_000_000, 2.0)     # 3 ms of latency
    clock.hear(10_021_000_000, 2.02)    # 1 ms: the best so far
    clock.hear(10_500_000_000, 2.04)    # handled 460 ms late by a starved process
    assert clock.offset_ns == 8_001_000_000
    assert clock.local(2.1) == 10_101_000_000


# --- the range test: silence from a neighbour that may have left the radio range ---

def test_a_neighbour_that_leaves_the_range_is_forgotten_the_first_instant_it_is_not_heard():
    """A pair separating along x through Rc = b_ij = 4 m at 0.5 m/s each, 10 ms
    periods, a lossless radio (heard while within Rc): the memory keeps nothing at
    the first instant j is not heard, as the memory-free law does."""
    pairs, rc, dt = {2: (2.0, 4.0)}, 4.0, 0.01
    memory = NeighbourMemory(pairs, hold_s=3.0, silent_s=0.25, comm_radius=rc)
    for k in range(200):
        t = k * dt
        me = RobotState(-1.9 - 0.5 * t, 0.0, math.pi, 0.5, 0.0)
        j = RobotState(1.9 + 0.5 * t, 0.0, 0.0, 0.5, 0.0)
        heard = math.dist((me.x, me.y), (j.x, j.y)) <= rc
        known, forgotten = memory.select(t, me, {2: (t, j)} if heard else None)
        assert [kn.source for kn in known] == (['heard'] if heard else []), t
        assert forgotten == []
        if heard:
            memory.hear_broadcast(t, j, terms(2))
        else:
            break
    else:
        pytest.fail('the pair never separated')


@pytest.mark.parametrize('predict', [False, True])
def test_a_neighbour_within_range_whose_messages_are_lost_is_bridged(predict):
    """j 3 m away, b_ij = 4 m, Rc = 5 m: lost for 0.5 s it cannot have left the
    range (3 + (1 + 0.5) * 0.5 < 5), so its last broadcast is used, as before the
    range test; lost for 1.5 s it could have (3 + 1.5 * 1.5 > 5): forgotten, but
    only after a silence that long."""
    memory = NeighbourMemory({2: (2.0, 4.0)}, hold_s=3.0, silent_s=0.25, comm_radius=5.0,
                             predict=predict)
    heard = RobotState(3.0, 0.0, math.pi / 2, 0.5, 0.0)
    memory.hear_broadcast(0.0, heard, terms(2))
    me = at(0.0, 0.0, v=0.5)
    for t in (0.01, 0.1, 0.5):
        (kn,), forgotten = memory.select(t, me)
        assert kn.source == 'broadcast' and kn.age == t and forgotten == []
        expected = advance_state(heard, t) if predict else heard
        assert (kn.neighbour.x, kn.neighbour.y) == (expected.x, expected.y)
        assert kn.terms == (advance_terms(terms(2), t) if predict else terms(2))
    assert memory.select(1.5, me) == ([], [])


def test_the_range_test_reads_speeds_and_the_newest_state():
    memory = NeighbourMemory({2: (2.0, 4.0)}, hold_s=3.0, silent_s=0.25, comm_radius=4.0,
                             speed_bound=1.0)
    me = at(0.0, 0.0, v=1.0)
    # 3.9 m + (1 + 1) m/s * 0.05 s = 4.0 m: j cannot be beyond Rc before 0.05 s.
    assert memory.within_range(0.049, me, (0.0, state(3.9, 0.0, v=0.2)))
    assert not memory.within_range(0.051, me, (0.0, state(3.9, 0.0, v=0.2)))
    # A neighbour measured faster than the bound is taken at its own speed.
    assert memory.within_range(0.05, me, (0.0, state(3.7, 0.0, v=1.0)))
    assert not memory.within_range(0.05, me, (0.0, state(3.7, 0.0, v=-6.0)))
    # The newest of broadcast and relayed state decides: here the relayed one.
    memory.hear_broadcast(0.0, state(3.95, 0.0), terms(2))
    memory.hear_state(0.1, 2, state(2.5, 0.0))
    assert [kn.source for kn in memory.select(0.12, me)[0]] == ['broadcast']


@pytest.mark.parametrize('radius, bound', [(0.0, 1.0), (math.inf, 1.0), (5.0, 0.0),
                                           (5.0, math.nan)])
def test_bad_range_or_speed_bound_is_refused(radius, bound):
    with pytest.raises(LawError, match='must be finite and > 0'):
        NeighbourMemory(PAIRS, 1.0, 0.25, comm_radius=radius, speed_bound=bound)


def test_after_a_pause_a_neighbour_is_taken_from_its_broadcasts_on_the_new_time():
    """A pause moves the trial's start 2 s later. The broadcast of t = 4.0 on the old
    time is one of t = 2.0 on the new: the next, of t = 2.02, replaces it (held at
    4.0 it would be the newest for 2 s, and the neighbour used where it was before)."""
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25, comm_radius=RC)
    memory.hear_broadcast(4.0, state(3.0, 0.0), terms(2))
    memory.hear_state(4.0, 2, state(3.0, 0.0))
    memory.shift(2.0)
    known, _ = memory.select(2.01, HOME)
    assert [round(kn.age, 9) for kn in known] == [0.01]
    memory.hear_broadcast(2.02, state(2.5, 0.0), terms(2))
    memory.hear_state(2.02, 2, state(2.5, 0.0))
    known, _ = memory.select(2.04, HOME)
    assert [(kn.neighbour.x, round(kn.age, 9)) for kn in known] == [(2.5, 0.02)]
