"""ROS_DOMAIN_ID claims: one trial per domain on this machine."""

import random

import pytest

from formation_trials.domains import DRAWN, DomainError, check_domain, claim_domain


def test_a_domain_held_by_a_running_trial_is_refused_and_free_again_once_released(tmp_path):
    first = claim_domain(42, lock_dir=tmp_path)
    with pytest.raises(DomainError, match='ROS_DOMAIN_ID 42 is in use by a trial running on '
                                          r'this machine \(pid \d+\)'):
        claim_domain(42, lock_dir=tmp_path)
    first.release()
    claim_domain('42', lock_dir=tmp_path).release()


def test_a_drawn_domain_skips_those_held(tmp_path):
    held = [claim_domain(d, lock_dir=tmp_path) for d in DRAWN if d != 57]
    drawn = claim_domain(None, lock_dir=tmp_path, rng=random.Random(1))
    assert drawn.domain_id == 57
    with pytest.raises(DomainError, match='every ROS_DOMAIN_ID of 1-100 is in use'):
        claim_domain(None, lock_dir=tmp_path)
    for claim in [*held, drawn]:
        claim.release()


@pytest.mark.parametrize('value', [-1, 233, 999, 'x', None])
def test_a_domain_outside_0_232_is_refused_in_one_line(value):
    with pytest.raises(DomainError) as info:
        check_domain(value)
    assert '\n' not in str(info.value)
    assert check_domain(232) == 232 and check_domain('0') == 0
