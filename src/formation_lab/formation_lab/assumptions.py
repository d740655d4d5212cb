"""The assumptions of the paper a configuration must meet before a trial may start:
offset spacing (10), initial clearance (7), the pair constants of (21) and the k0
bound (26). Each check raises a :class:`ScenarioError` naming the equation, the
robots and both numbers, with as many digits as it takes to tell them apart."""

import math

from formation_controller.config_fields import ScenarioError, quote_names


def check_offset_spacing(robots):
    for k, ri in enumerate(robots):
        for rj in robots[k + 1:]:
            spacing = math.hypot(ri.offset[0] - rj.offset[0], ri.offset[1] - rj.offset[1])
            contact = ri.safety_radius + rj.safety_radius
            if spacing <= contact:
                shown, bound = _distinct(spacing, contact)
                raise ScenarioError(
                    f'offset spacing (10): robots {ri.id} and {rj.id} have slots {shown} m apart, '
                    f'not more than R_{ri.id} + R_{rj.id} = {bound} m')


def check_pair(i, j, constants, widest, overridden):
    sub = _subscript(i, j)
    origin = f' (set in pairs: {quote_names(sorted(overridden))})' if overridden else ' (defaults)'
    if constants.a < widest.a:
        shown, bound = _distinct(constants.a, widest.a)
        raise ScenarioError(
            f'pair constant a (21): robots {i} and {j} have a_{sub} = {shown} m, '
            f'less than R_{i} + R_{j} = {bound} m{origin}')
    if constants.b > widest.b:
        shown, bound = _distinct(constants.b, widest.b)
        raise ScenarioError(
            f'pair constant b (21): robots {i} and {j} have b_{sub} = {shown} m, '
            f'more than min(Rc_{i}, Rc_{j}, |l_{i} - l_{j}|) = {bound} m{origin}')
    if constants.b <= constants.a:
        shown_b, shown_a = _distinct(constants.b, constants.a)
        raise ScenarioError(
            f'pair constants (21), Definition 1: robots {i} and {j} have b_{sub} = {shown_b} m, '
            f'not more than a_{sub} = {shown_a} m{origin}')


def check_initial_clearance(robots, pairs):
    for k, ri in enumerate(robots):
        for rj in robots[k + 1:]:
            gap = math.hypot(ri.initial_pose[0] - rj.initial_pose[0],
                             ri.initial_pose[1] - rj.initial_pose[1])
            a = pairs[(ri.id, rj.id)].a
            if gap <= a:
                shown, bound = _distinct(gap, a)
                raise ScenarioError(
                    f'initial clearance (7): robots {ri.id} and {rj.id} start {shown} m apart, '
                    f'not more than a_{_subscript(ri.id, rj.id)} = {bound} m')


def check_k0(k0, max_speed):
    # psi = tanh, whose bound is 1, so (26) reads k0 < 1 / (2 u_od_max).
    bound = 1.0 / (2.0 * max_speed)
    if k0 >= bound:
        shown, limit = _distinct(k0, bound)
        raise ScenarioError(
            f'k0 bound (26): controller.k0 = {shown} is not below 1 / (2 u_od_max) = {limit}, '
            f"u_od_max = {max_speed:.3f} m/s being the reference's maximum speed "
            f'(the gain is shared by all robots)')


def _subscript(i, j):
    # a_13 is unambiguous only while both ids are single digits.
    return f'{i}{j}' if i < 10 and j < 10 else f'{i},{j}'


def _distinct(*values):
    """Format values with two decimals, or more where two would hide a difference."""
    for digits in range(2, 17):
        texts = [f'{value:.{digits}f}' for value in values]
        if len(set(texts)) == len(set(values)):
            return texts
    return [repr(value) for value in values]
