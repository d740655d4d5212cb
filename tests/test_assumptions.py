"""The paper's assumptions a scenario must meet (assumptions): offset spacing (10),
initial clearance (7), the pair constants of (21) and the k0 bound (26), each refused
with the equation, the robots and both numbers. Each case breaks swap4 and parses the
whole scenario. Assumption 1.1 (Rc > R) and the bump order p >= 3 are checked while
the robots and gains are parsed: their refusals are in test_scenario.py."""

import pytest

from trial_checks import R2, refusal, refused, set_at

ASSUMPTION_REFUSALS = [
    # (7) initial clearance against a_ij
    refusal('initial-clearance', set_at((('robot', 3), 'initial_pose'), [12.5, -0.7, 1.5708]),
            'initial clearance (7): robots 1 and 3 start 1.80 m apart, '
            'not more than a_13 = 2.00 m'),
    refusal('initial-clearance-equal', set_at((('robot', 4), 'initial_pose'), [12.5, -0.5, 0.0]),
            'initial clearance (7)', 'robots 1 and 4', '2.00 m apart', 'a_14 = 2.00 m'),
    # (10) offset spacing
    refusal('offset-spacing-equal', set_at((R2, 'offset_m'), [0.5, 2.5]),
            'offset spacing (10)', 'robots 1 and 2', '2.00 m apart', 'R_1 + R_2 = 2.00 m'),
    refusal('offset-spacing-less', set_at((('robot', 4), 'offset_m'), [-1.5, -2.0]),
            'offset spacing (10)', 'robots 3 and 4'),
    # (26) k0 bound: 1 / (2 * 0.5 m/s) = 1
    refusal('k0-at-bound', set_at(('controller', 'k0'), 1.0),
            'k0 bound (26)', 'controller.k0 = 1.00', '= 1.00'),
    refusal('k0-above-bound', set_at(('controller', 'k0'), 1.5), 'k0 bound (26)', '0.500 m/s'),
    refusal('k0-faster-reference', set_at(('reference', 'speed_mps'), 0.6),
            'k0 bound (26)', '0.600 m/s'),
    # pair constants (21)
    refusal('a-too-small', set_at(('pairs',), [{'ids': [1, 2], 'a_m': 1.9}]),
            'pair constant a (21)', 'robots 1 and 2', 'a_12 = 1.90 m', 'R_1 + R_2 = 2.00 m'),
    refusal('b-above-spacing', set_at(('pairs',), [{'ids': [4, 3], 'b_m': 5.5}]),
            'pair constant b (21)', 'robots 3 and 4', 'b_34 = 5.50 m', '|l_3 - l_4|) = 5.00 m'),
    refusal('b-above-Rc', set_at(('pairs',), [{'ids': [1, 3], 'b_m': 6.5}]),
            'pair constant b (21)', 'robots 1 and 3', 'min(Rc_1, Rc_3', '= 6.00 m'),
    refusal('b-equal-a', set_at(('pairs',), [{'ids': [1, 2], 'a_m': 4.0, 'b_m': 4.0}]),
            'pair constants (21)', 'robots 1 and 2', 'b_12 = 4.00 m',
            'not more than a_12 = 4.00 m'),
    refusal('b-below-a', set_at(('pairs',), [{'ids': [1, 2], 'a_m': 4.5, 'b_m': 4.0}]),
            'pair constants (21)', 'robots 1 and 2'),
    refusal('b-below-a-by-default', set_at(('robot_defaults', 'comm_radius_m'), 1.5),
            'pair constants (21)', 'robots 1 and 2', 'b_12 = 1.50 m', 'a_12 = 2.00 m',
            'defaults'),
]


@pytest.mark.parametrize(('edit', 'fragments'), ASSUMPTION_REFUSALS)
def test_a_broken_assumption_is_refused_naming_equation_robots_and_numbers(swap4, edit,
                                                                           fragments):
    edit(swap4)
    refused(swap4, *fragments)
