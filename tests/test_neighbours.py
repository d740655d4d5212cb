"""The neighbour memory: which neighbours a robot uses when it did not hear them."""

import math

import pytest

from formation_controller.law import LawError, RobotState, SharedTerms
from formation_controller.neighbours import NeighbourMemory, terms_at_rest

PAIRS = {2: (2.0, 4.0), 3: (2.0, 4.0)}


def state(x, y, v=0.5):
    return RobotState(x, y, 0.0, v, 0.1)


def terms(robot_id, alpha_v=0.4):
    return SharedTerms(robot_id, (1.0, 2.0), (0.1, 0.2), 0.3, alpha_v, 0.05, (0.01, 0.02))


def test_heard_now_is_used_as_heard_and_waits_for_its_terms():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25)
    known, forgotten = memory.select(0.0, (0.0, 0.0), {3: state(3.0, 0.0), 2: state(0.0, 3.0)})
    assert [kn.neighbour.id for kn in known] == [2, 3]
    assert all(kn.terms is None and kn.source == 'heard' and kn.age == 0.0 for kn in known)
    assert known[0].neighbour.a == 2.0 and known[0].neighbour.b == 4.0
    assert forgotten == []


def test_a_lost_message_leaves_the_last_broadcast_in_use_until_the_hold_expires():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25)
    memory.hear_broadcast(0.0, state(3.0, 0.0), terms(2))
    known, _ = memory.select(0.5, (0.0, 0.0))
    assert len(known) == 1
    kn = known[0]
    assert kn.source == 'broadcast' and kn.terms == terms(2) and kn.age == 0.5
    assert (kn.neighbour.x, kn.neighbour.v) == (3.0, 0.5)
    known, forgotten = memory.select(1.0 + 1e-9, (0.0, 0.0))
    assert known == [] and forgotten == [2]
    # Forgotten once, not again at every instant.
    assert memory.select(1.5, (0.0, 0.0)) == ([], [])


def test_a_remembered_neighbour_beyond_b_is_dropped_without_a_word():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25)
    memory.hear_broadcast(0.0, state(3.9, 0.0), terms(2))
    assert len(memory.select(0.1, (0.0, 0.0))[0]) == 1
    # The robot itself moved away: the potential is exactly zero there.
    assert memory.select(0.2, (-0.2, 0.0)) == ([], [])
    # ... and the broadcast is still remembered should the robot come back.
    assert len(memory.select(0.3, (0.0, 0.0))[0]) == 1


def test_a_neighbour_whose_controller_is_silent_is_seen_at_its_relayed_state_at_rest():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25)
    memory.hear_broadcast(0.0, state(3.0, 0.0), terms(2))
    memory.hear_state(0.2, 2, state(2.9, 0.0, v=0.3))
    assert memory.select(0.2, (0.0, 0.0))[0][0].source == 'broadcast'
    memory.hear_state(0.3, 2, state(2.8, 0.0, v=0.2))
    (kn,), _ = memory.select(0.3, (0.0, 0.0))
    assert kn.source == 'state' and kn.terms == terms_at_rest(2)
    assert (kn.neighbour.x, kn.neighbour.v) == (2.8, 0.2)
    assert kn.terms.alpha_v == kn.terms.alpha_v_dot == 0.0 and kn.terms.phi_e_a_omega == (0.0, 0.0)
    # A broadcast again: the controller is back.
    memory.hear_broadcast(0.35, state(2.75, 0.0), terms(2))
    assert memory.select(0.4, (0.0, 0.0))[0][0].source == 'broadcast'


def test_older_records_never_replace_newer_ones_and_strangers_are_ignored():
    memory = NeighbourMemory(PAIRS, hold_s=1.0, silent_s=0.25)
    memory.hear_broadcast(0.5, state(3.0, 0.0), terms(2, alpha_v=0.5))
    memory.hear_broadcast(0.4, state(1.0, 0.0), terms(2, alpha_v=0.1))
    memory.hear_broadcast(0.5, state(1.0, 0.0), terms(9))
    memory.hear_state(0.5, 9, state(1.0, 0.0))
    known, _ = memory.select(0.6, (0.0, 0.0), {9: state(1.0, 1.0)})
    assert [(kn.neighbour.id, kn.terms.alpha_v) for kn in known] == [(2, 0.5)]


@pytest.mark.parametrize('hold, silent', [(0.0, 0.1), (math.nan, 0.1), (1.0, -1.0), (1.0, math.inf)])
def test_bad_hold_times_are_refused(hold, silent):
    with pytest.raises(LawError, match='must be finite and > 0'):
        NeighbourMemory(PAIRS, hold, silent)
