"""Typed fields of a scenario (config_fields): a value of the wrong type, length,
finiteness or sign is refused with a message naming where it is and what it got.
Each case breaks one field of swap4 and parses the whole scenario."""

import math

import pytest

from trial_checks import R2, refusal, refused, set_at

FIELD_REFUSALS = [
    # wrong types
    refusal('bool-duration', set_at(('duration_s',), True),
            'duration_s', 'must be a number', 'bool'),
    refusal('bool-k0', set_at(('controller', 'k0'), False), 'controller.k0', 'must be a number'),
    refusal('str-period', set_at(('control_period_s',), '0.01'),
            'control_period_s', 'must be a number'),
    refusal('yaml-exponent', set_at(('integration_step_s',), '1e-3'),
            'integration_step_s', '1.0e-3'),
    refusal('float-p', set_at(('controller', 'p'), 3.0), 'controller.p', 'must be an integer'),
    refusal('bool-p', set_at(('controller', 'p'), True), 'controller.p', 'must be an integer'),
    refusal('float-id', set_at((R2, 'id'), 2.0), 'robots[1].id', 'must be an integer'),
    refusal('float-pair-id', set_at(('pairs',), [{'ids': [1, 2.0]}]),
            'pairs[0].ids[1]', 'must be an integer'),
    refusal('list-controller', set_at(('controller',), [0.9, 1.0]),
            'controller', 'must be a mapping'),
    refusal('str-reference', set_at(('reference',), 'circle'), 'reference', 'must be a mapping'),
    refusal('list-robot', set_at(('robots',), [[1, 2]]), 'robots[0]', 'must be a mapping'),
    refusal('scalar-offset', set_at((R2, 'offset_m'), 2.5),
            'robot 2.offset_m', 'list of 2 numbers'),
    refusal('scalar-physical', set_at((R2, 'physical'), 3.0),
            'robot 2.physical', 'must be a mapping'),
    refusal('null-physical', set_at(('robot_defaults', 'physical', 'd11'), None),
            'robot_defaults.physical.d11', 'number'),
    refusal('str-torque-limit', set_at(('robot_defaults', 'torque_limit_nm'), 'none'),
            'torque_limit_nm', 'number'),
    # wrong list lengths
    refusal('len-offset', set_at((R2, 'offset_m'), [1.0, 2.0, 3.0]),
            'robot 2.offset_m', '2 entries'),
    refusal('len-pose', set_at((R2, 'initial_pose'), [17.5, -2.5]),
            'robot 2.initial_pose', '3 entries'),
    refusal('len-L', set_at(('controller', 'L_diag'), [20.0]), 'controller.L_diag', '2 entries'),
    refusal('len-gamma', set_at(('controller', 'gamma_diag'), [2] * 7),
            'controller.gamma_diag', '6 entries'),
    refusal('len-theta', set_at((R2, 'theta_hat0'), [0] * 5), 'robot 2.theta_hat0', '6 entries'),
    # non-finite numbers
    refusal('inf-duration', set_at(('duration_s',), math.inf), 'duration_s', 'finite'),
    refusal('nan-pose', set_at((R2, 'initial_pose'), [math.nan, 0.0, 0.0]),
            'robot 2.initial_pose[0]', 'finite'),
    refusal('inf-theta', set_at((R2, 'theta_hat0'), [0, 0, -math.inf, 0, 0, 0]),
            'robot 2.theta_hat0[2]', 'finite'),
    refusal('nan-mass', set_at((R2, 'physical'), {'mc': math.nan}),
            'robot 2.physical.mc', 'finite'),
    # non-positive durations, periods, radii, gains
    *[refusal(f'nonpositive-{key}-{value}', set_at((key,), value), key, 'positive')
      for key in ('duration_s', 'control_period_s', 'sample_period_s', 'integration_step_s')
      for value in (0.0, -1.0)],
    refusal('zero-R', set_at((R2, 'safety_radius_m'), 0.0),
            'robot 2.safety_radius_m', 'positive'),
    refusal('negative-Rc', set_at((R2, 'comm_radius_m'), -6.0),
            'robot 2.comm_radius_m', 'positive'),
    *[refusal(f'zero-{key}', set_at(('controller', key), 0.0), f'controller.{key}', 'positive')
      for key in ('k0', 'k_phi')],
    refusal('zero-L', set_at(('controller', 'L_diag'), [20.0, 0.0]),
            'controller.L_diag[1]', 'positive'),
    refusal('negative-gamma', set_at(('controller', 'gamma_diag'), [2, 2, 2, -2, 2, 2]),
            'controller.gamma_diag[3]', 'positive'),
    refusal('zero-divergence', set_at(('divergence', 'max_speed_mps'), 0),
            'divergence.max_speed_mps', 'positive'),
    refusal('zero-torque', set_at((R2, 'torque_limit_nm'), 0.0),
            'robot 2.torque_limit_nm', 'positive'),
    refusal('negative-b', set_at(('pairs',), [{'ids': [1, 2], 'b_m': -4.0}]),
            'pairs[0].b_m', 'positive'),
]


@pytest.mark.parametrize(('edit', 'fragments'), FIELD_REFUSALS)
def test_a_bad_value_is_refused_naming_where_it_is(swap4, edit, fragments):
    edit(swap4)
    refused(swap4, *fragments)
