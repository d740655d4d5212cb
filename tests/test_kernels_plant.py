"""The plant side's kernels (the physics substep, the torque law and its loop beside
the motors, the wheel-speed loop, the velocity limiter, the sanity bound) give the same
bits compiled by numba as in Python."""

import math

import numpy as np
import pytest

from formation_controller import velocity_output
from formation_lab.jit import compiled
from formation_loops import torque_law, torque_loop
from formation_robot import command_guard
from robot_sim_node import physics, wheel_speed_loop
from robot_sim_node.physics import PhysicalParams

NOTE_PARAMS = dict(r=0.15, b=0.75, a=0.3, mc=30.0, mw=1.0, Ic=15.625, Iw=0.005,
                   Im=0.0025, d11=5.0, d22=4.0)
TINY = 5e-324
#: Magnitudes the random inputs are drawn at, from the subnormal to the huge.
SCALES = (0.0, TINY, 1e-300, 1e-8, 1.0, 30.0, 1e6, 1e150)

_fast = {}


def fast(kernel):
    """``compiled(kernel)``, compiled once per test session."""
    if kernel not in _fast:
        _fast[kernel] = compiled(kernel)
    return _fast[kernel]


def same(a, b):
    """``a`` and ``b`` are the same result: equal floats (NaN as NaN, the sign of a
    zero included), equal ints and bools, and tuples of the same."""
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)
                and all(same(x, y) for x, y in zip(a, b)))
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, (bool, np.bool_)) and isinstance(b, (bool, np.bool_)) and a == b
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
    return False


def check(kernel, cases, convert=None):
    """The compiled ``kernel`` gives what the plain one gives for every case (with
    ``convert(args)`` what the compiled form is called with, when not ``args``)."""
    jitted = fast(kernel)
    count = 0
    for args in cases:
        expected = kernel(*args)
        got = jitted(*(convert(args) if convert else args))
        assert same(got, expected), (kernel.__name__, args, got, expected)
        count += 1
    assert count > 0


def floats(rng, size, scales=SCALES):
    """``size`` random floats of random sign, each at a random one of ``scales``."""
    return tuple(float(x) for x in rng.normal(size=size) * rng.choice(scales, size=size))


def constants(rng):
    """Plant constants of a robot with random parameters about the note's."""
    params = {name: value * rng.uniform(0.2, 5.0) for name, value in NOTE_PARAMS.items()}
    if rng.random() < 0.2:
        params['a'] = 0.0
    return PhysicalParams(**params).plant_constants()


def plant_cases(seed, n=300):
    """``(constants, state, tau1, tau2, h)`` at moderate and at extreme magnitudes
    (with a finite heading, which ``math.cos`` needs in Python)."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        state = floats(rng, 5, SCALES[:7])
        tau = floats(rng, 2, SCALES if k % 5 == 0 else SCALES[:6])
        h = float(rng.choice((1e-4, 1e-3, 0.01, 0.5)))
        yield constants(rng), state, tau[0], tau[1], h


def test_plant_constants_are_what_the_step_cached_before():
    p = PhysicalParams(**NOTE_PARAMS)
    assert p.plant_constants() == (0.5 * p.r, p.r / (2.0 * p.b), p.c, p.d11, p.d22,
                                   *p.mbar())


def test_body_speeds_and_rates():
    cases = list(plant_cases(1))
    check(physics.body_speeds, [(k, s[3], s[4]) for k, s, _, _, _ in cases])
    check(physics.plant_rates, [(k, s[2], s[3], s[4], t1, t2) for k, s, t1, t2, _ in cases])


def test_rk4_substep_with_the_constants_as_a_tuple_and_as_an_array():
    cases = list(plant_cases(2))
    check(physics.rk4_substep, cases)
    check(physics.rk4_substep, cases[:50], lambda args: (np.array(args[0]), *args[1:]))


def test_clip_torques_at_and_around_the_limit():
    rng = np.random.default_rng(3)
    cases = []
    for limit in (math.inf, 10.0, TINY, 150.0):
        for tau in (0.0, -0.0, limit, -limit, math.nextafter(limit, math.inf),
                    -math.nextafter(limit, math.inf), math.nextafter(limit, 0.0),
                    math.inf, -math.inf, math.nan):
            cases.append((limit, tau, -tau))
            cases.append((limit, 1.0, tau))
        cases += [(limit, *floats(rng, 2)) for _ in range(100)]
    check(physics.clip_torques, cases)


def test_state_status_of_finite_and_non_finite_states():
    rng = np.random.default_rng(4)
    cases = [(floats(rng, 5),) for _ in range(50)]
    for n in range(5):
        for bad in (math.inf, -math.inf, math.nan):
            state = list(floats(rng, 5))
            state[n] = bad
            cases.append((tuple(state),))
    check(physics.state_status, cases)
    assert physics.state_status((0.0, 1.0, 2.0, 3.0, math.nan)) == physics.STATE_NOT_FINITE


def test_loop_substep_clips_integrates_and_says_why_it_stops():
    cases = []
    for limit, (k, state, tau1, tau2, h) in zip((math.inf, 20.0, 1e-3) * 200,
                                                plant_cases(5, 600)):
        cases.append((k, limit, state, tau1, tau2, h))
    k, state = cases[0][0], cases[0][2]
    # (1e308, -1e308) would spin the heading to inf, where Python's math.cos raises.
    for tau1, tau2 in ((math.nan, 0.0), (0.0, math.inf), (-math.inf, math.nan),
                       (1e308, 1e308)):
        cases.append((k, math.inf, state, tau1, tau2, 1.0))
    statuses = {physics.loop_substep(*args)[0] for args in cases}
    # Every status is reached, the diverged one through overflow with a finite heading.
    assert statuses == {physics.STEP_OK, physics.TAU_RIGHT_NOT_FINITE,
                        physics.TAU_LEFT_NOT_FINITE, physics.STATE_NOT_FINITE}
    check(physics.loop_substep, cases)
    check(physics.loop_substep, cases[:50], lambda args: (np.array(args[0]), *args[1:]))


def law_cases(seed, n=400):
    """``(v, w, phi, command, l_diag, gamma_diag, r, b, theta_hat)`` at random, with
    overflowing ``w`` now and then."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        v, w, phi = floats(rng, 3, SCALES[:7])
        if k % 40 == 0:
            w = 1e160
        command = floats(rng, 7, SCALES[:7])
        yield (v, w, phi, command, tuple(float(x) for x in rng.uniform(0.1, 40.0, 2)),
               tuple(float(x) for x in rng.uniform(0.01, 5.0, 6)), float(rng.uniform(0.05, 0.3)),
               float(rng.uniform(0.2, 1.0)), floats(rng, 6, SCALES[:6]))


def test_law_torques_and_stopping_torques():
    cases = list(law_cases(6))
    check(torque_law.law_torques, cases)
    check(torque_law.stopping_torques, [(v, w, l_diag, r, b)
                                        for v, w, _, _, l_diag, _, r, b, _ in cases])


def test_law_torques_is_torque_law():
    for v, w, phi, c, l_diag, gamma, r, b, th in law_cases(7, 50):
        command = torque_law.KinematicCommand(*c[:4], (c[4], c[5]), c[6])
        out = torque_law.torque_law(v, w, phi, command, l_diag, gamma, r, b, th)
        assert same(torque_law.law_torques(v, w, phi, c, l_diag, gamma, r, b, th),
                    (out.tau_right, out.tau_left, out.theta_hat_dot, out.varpi_e))


def test_command_status_at_and_beyond_each_bound():
    bounds = tuple(default for default, _, _ in torque_loop.SET_POINT_BOUNDS.values())
    rng = np.random.default_rng(8)
    cases = [(0.0, floats(rng, 7, (0.0, 1.0, 30.0, 1e3)), bounds) for _ in range(300)]
    for n in range(7):
        bound = bounds[min(n, 4)]
        for value in (bound, -bound, math.nextafter(bound, math.inf), -math.nextafter(
                bound, math.inf), math.nan, math.inf):
            values = [0.0] * 7
            values[n] = value
            cases.append((1.5, tuple(values), bounds))
    cases.append((math.nan, (0.0,) * 7, bounds))
    cases.append((math.inf, (0.0,) * 7, bounds))
    codes = {torque_loop.command_status(*args)[0] for args in cases}
    assert codes == {torque_loop.COMMAND_NOT_FINITE, 0, 1, 2, 3, 4, 5}
    check(torque_loop.command_status, cases)


def test_held_alphas_before_at_and_beyond_the_hold():
    rng = np.random.default_rng(9)
    cases = []
    for _ in range(300):
        t_k = float(rng.uniform(0.0, 100.0))
        t = t_k + float(rng.choice((-0.01, 0.0, 0.013, 0.04, 0.25, 1e-12)))
        cases.append((floats(rng, 7, SCALES[:7]), t_k, 0.04, t))
    check(torque_loop.held_alphas, cases)


def test_torque_loop_step_advances_or_restarts_the_estimate():
    rng = np.random.default_rng(10)
    cases = []
    for v, w, phi, command, l_diag, gamma, r, b, theta in law_cases(11):
        t_k = float(rng.uniform(0.0, 10.0))
        t = t_k + float(rng.choice((0.0, 0.001, 0.03, 0.5)))
        theta0 = floats(rng, 6, (1.0,))
        cases.append((command, t_k, 0.04, t, v, w, phi, l_diag, gamma, r, b, theta, 0.001,
                      theta0))
    assert {torque_loop.torque_loop_step(*args)[0] for args in cases} == {False, True}
    check(torque_loop.torque_loop_step, cases)
    # The fast engine may hand the records as arrays.
    check(torque_loop.torque_loop_step, cases[:40],
          lambda a: (np.array(a[0]), *a[1:7], np.array(a[7]), np.array(a[8]), *a[9:11],
                     np.array(a[11]), a[12], np.array(a[13])))


def test_torques_sane_at_and_beyond_the_bound():
    bound = command_guard.TORQUE_SANITY_BOUND_NM
    values = (0.0, -0.0, bound, -bound, math.nextafter(bound, math.inf), math.inf,
              -math.inf, math.nan, 1.0, -2.19e16)
    cases = [(bound, a, b) for a in values for b in values]
    check(command_guard.torques_sane, cases)
    check(command_guard.torque_sane, [(bound, a) for a in values])


def test_set_point_status_and_wheel_speed_set_points():
    rng = np.random.default_rng(12)
    values = (0.0, 20.0, -20.0, math.nextafter(20.0, 21.0), 60.0, -60.5, math.inf, math.nan)
    cases = [(v, w, 20.0, 60.0) for v in values for w in values]
    cases += [(*floats(rng, 2, (1.0, 30.0)), 20.0, 60.0) for _ in range(100)]
    assert {wheel_speed_loop.set_point_status(*args) for args in cases} == {
        0, wheel_speed_loop.SET_POINT_NOT_FINITE, wheel_speed_loop.SET_POINT_BEYOND}
    check(wheel_speed_loop.set_point_status, cases)
    check(wheel_speed_loop.wheel_speed_set_points,
          [(float(rng.uniform(0.05, 0.3)), float(rng.uniform(0.2, 1.0)), *floats(rng, 2))
           for _ in range(200)])


def pi_cases(seed, n=500):
    """``pi_step`` arguments: fresh and running states, integrating or held, the
    torque within, at and beyond its limit, repeated and backward times."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        limit = float(rng.choice((150.0, 1.0, 1e6)))
        has_last = 0.0 if k % 10 == 0 else 1.0
        t_last = float(rng.uniform(0.0, 10.0))
        state = (has_last, t_last, *floats(rng, 2, (0.1, 10.0, 1e3)),
                 float(rng.integers(2)), float(rng.integers(2)),
                 *(float(x) for x in rng.uniform(-limit, limit, 2)))
        t = t_last + float(rng.choice((0.001, 0.0, -0.001, 0.5)))
        setpoints = floats(rng, 2, (0.0, 1.0, 10.0, 100.0))
        yield (40.0, 520.0, limit, setpoints, t, *floats(rng, 2, (0.0, 1.0, 10.0)), state)


def test_pi_step_and_its_parts():
    cases = list(pi_cases(13))
    check(wheel_speed_loop.pi_step, cases)
    # Chained: each call on the state the one before it returned.
    chained, state = [], wheel_speed_loop.PI_REST
    for args in cases:
        chained.append((*args[:7], state))
        state = wheel_speed_loop.pi_step(*chained[-1])[2]
    check(wheel_speed_loop.pi_step, chained)
    rng = np.random.default_rng(14)
    check(wheel_speed_loop._pi_wheel, [(40.0, 150.0, *floats(rng, 2, (0.0, 1.0, 10.0)))
                                       for _ in range(200)]
          + [(40.0, 150.0, 0.0, 150.0), (40.0, 150.0, 1.0, 150.0), (40.0, 150.0, -1.0, -150.0)])
    check(wheel_speed_loop._clip, [(value, 150.0) for value in (
        0.0, -0.0, 150.0, -150.0, 151.0, -1e300, math.inf, -math.inf, math.nan, TINY)])


def limiter_cases(seed, n=400):
    """``limit_set_point`` arguments under limits with and without zeros (none), from
    a fresh and a running state, the stamp repeated, late and early."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        limits = tuple(float(x) for x in rng.choice((0.0, 1.0, 2.0, 6.0, 60.0), size=4))
        t_last = float(rng.uniform(0.0, 100.0))
        state = (0.0 if k % 8 == 0 else 1.0, t_last, *floats(rng, 2, (0.0, 1.0, 10.0)))
        t = t_last + float(rng.choice((0.02, 0.0, 0.013, 0.05, -0.02)))
        yield (limits, 0.02, state, t, *floats(rng, 2, (0.0, 1.0, 10.0)))


def test_limit_set_point_and_its_parts():
    cases = list(limiter_cases(15))
    check(velocity_output.limit_set_point, cases)
    chained, state = [], velocity_output.LIMITER_REST
    for args in cases:
        chained.append((*args[:2], state, *args[3:]))
        state = velocity_output.limit_set_point(*chained[-1])[2]
    check(velocity_output.limit_set_point, chained)
    rng = np.random.default_rng(16)
    toward = [(*floats(rng, 2, (0.0, 1.0, 10.0)), float(rng.choice((0.0, 0.1, 1.0))))
              for _ in range(200)]
    toward += [(0.0, 1.0, 1.0), (0.0, -1.0, 1.0), (1.0, 1.0, 0.0), (0.5, 0.6, 0.1)]
    check(velocity_output._toward, toward)
    check(velocity_output._clamp, [(value, limit) for limit in (0.0, 2.0) for value in (
        0.0, -0.0, 2.0, -2.0, 2.5, -1e300, math.inf, math.nan)])


@pytest.mark.parametrize('kernel', [
    physics.body_speeds, physics.plant_rates, physics.rk4_substep, physics.clip_torques,
    physics.state_status, physics.loop_substep, torque_law.law_torques,
    torque_law.stopping_torques, torque_loop.command_status, torque_loop.held_alphas,
    torque_loop.torque_loop_step, command_guard.torque_sane, command_guard.torques_sane,
    wheel_speed_loop.set_point_status, wheel_speed_loop.wheel_speed_set_points,
    wheel_speed_loop.pi_step, wheel_speed_loop._pi_wheel, wheel_speed_loop._clip,
    velocity_output.limit_set_point, velocity_output._toward, velocity_output._clamp])
def test_every_kernel_here_is_registered(kernel):
    from formation_loops.kernel import KERNELS
    assert kernel in KERNELS
