"""The true wheel-level physics of robot_sim_node (design note, sections 1 and 2)."""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from robot_sim_node.physics import PhysicalParams, PhysicsError, RobotPhysics

NOTE_PARAMS = dict(r=0.15, b=0.75, a=0.3, mc=30.0, mw=1.0, Ic=15.625, Iw=0.005,
                   Im=0.0025, d11=5.0, d22=5.0)


def make_params(**changes):
    return PhysicalParams(**{**NOTE_PARAMS, **changes})


def b_matrix(p):
    return np.array([[1.0, p.b], [1.0, -p.b]]) / p.r


def kinetic_energy(robot):
    p = robot.params
    w1, w2 = robot.state.omega_right, robot.state.omega_left
    return 0.5 * (p.m11 * (w1 * w1 + w2 * w2) + 2.0 * p.m12 * w1 * w2)


def as_tuple(robot):
    s = robot.state
    return (s.x, s.y, s.phi, s.omega_right, s.omega_left)


# --- derived values -----------------------------------------------------------------

def test_derived_values_match_hand_computation():
    p = make_params()
    # m = 30 + 2; I = 30*0.09 + 2*0.5625 + 15.625 + 0.005; c = 0.0225*30*0.3/1.5;
    # m11 = 0.0225*(32*0.5625 + I)/2.25 + 0.005; m12 = 0.0225*(32*0.5625 - I)/2.25
    assert p.m == pytest.approx(32.0, rel=1e-14)
    assert p.I == pytest.approx(19.455, rel=1e-14)
    assert p.c == pytest.approx(0.135, rel=1e-14)
    assert p.m11 == pytest.approx(0.37955, rel=1e-13)
    assert p.m12 == pytest.approx(-0.01455, rel=1e-12)
    assert p.mbar() == pytest.approx((0.365, 0.3941), rel=1e-13)
    assert p.true_theta() == pytest.approx((0.10125, 5.0, 0.365, 0.18, 5.0, 0.3941),
                                           rel=1e-13)


def test_mbar_is_similarity_transform_of_m():
    p = make_params()
    b = b_matrix(p)
    m = np.array([[p.m11, p.m12], [p.m12, p.m11]])
    np.testing.assert_allclose(np.linalg.solve(b, m @ b), np.diag(p.mbar()),
                               rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize('d11, d22', [(5.0, 5.0), (5.0, 8.0), (0.0, 3.0), (7.5, 0.5)])
def test_dbar_is_similarity_transform_of_d(d11, d22):
    p = make_params(d11=d11, d22=d22)
    b = b_matrix(p)
    expected = np.linalg.solve(b, np.diag([d11, d22]) @ b)
    np.testing.assert_allclose(np.array(p.dbar()), expected, rtol=1e-12, atol=1e-13)
    theta = p.true_theta()
    assert (theta[1], theta[4]) == pytest.approx((expected[0, 0], expected[1, 1]), rel=1e-12)


def test_params_are_frozen_floats():
    p = PhysicalParams(**{**NOTE_PARAMS, 'mc': 30})
    assert type(p.mc) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.mc = 31.0


# --- agreement with the reduced model of section 2 -----------------------------------

def reduced_model_final_state(p, x, y, phi, v, w, tau, duration, h):
    """Integrate eta_dot = [v cos phi, v sin phi, w] and
    Mbar varpi_dot = -Cbar varpi - Dbar varpi + B^-1 tau with a numpy RK4."""
    mbar = np.array(p.mbar())
    dbar = np.array(p.dbar())
    bbar_tau = np.linalg.solve(b_matrix(p), np.asarray(tau, dtype=float))
    bc, c_over_b = p.b * p.c, p.c / p.b

    def rates(z):
        _, _, ph, vv, ww = z
        varpi = np.array([vv, ww])
        cbar_varpi = np.array([-bc * ww * ww, c_over_b * vv * ww])
        varpi_dot = (-cbar_varpi - dbar @ varpi + bbar_tau) / mbar
        return np.array([vv * math.cos(ph), vv * math.sin(ph), ww, *varpi_dot])

    z = np.array([x, y, phi, v, w], dtype=float)
    for _ in range(round(duration / h)):
        k1 = rates(z)
        k2 = rates(z + 0.5 * h * k1)
        k3 = rates(z + 0.5 * h * k2)
        k4 = rates(z + h * k3)
        z = z + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return z


@pytest.mark.parametrize('d11, d22', [(5.0, 5.0), (5.0, 9.0)])
@pytest.mark.parametrize('tau', [(40.0, 25.0), (-10.0, 30.0)])
def test_agrees_with_reduced_model(d11, d22, tau):
    p = make_params(d11=d11, d22=d22)
    start = dict(x=1.0, y=-2.0, phi=0.4, v=0.5, w=-0.2)
    robot = RobotPhysics(p, **start)
    for _ in range(300):
        robot.step(*tau, dt=0.01, substeps=10)
    expected = reduced_model_final_state(p, *start.values(), tau=tau, duration=3.0, h=5e-4)
    actual = np.array([robot.state.x, robot.state.y, robot.state.phi, robot.v, robot.w])
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-9)
    # Far from the start, so the agreement is not that of two robots at rest.
    assert abs(robot.state.phi - start['phi']) > 0.3
    assert math.hypot(robot.state.x - 1.0, robot.state.y + 2.0) > 0.25


# --- integrator ------------------------------------------------------------------------

def test_rk4_converges_at_fourth_order():
    p = make_params(d22=8.0)

    def final(substeps):
        robot = RobotPhysics(p, x=0.0, y=0.0, phi=0.0, v=1.0, w=1.5)
        robot.step(30.0, 10.0, dt=0.2, substeps=substeps)
        return np.array(as_tuple(robot))

    reference = final(2048)
    errors = [np.max(np.abs(final(n) - reference)) for n in (16, 32, 64)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert errors[-1] > 1e-12  # still well above round-off
    for ratio in ratios:
        assert 14.0 < ratio < 18.0, (errors, ratios)


def test_substeps_split_the_period():
    """One step of dt with n substeps equals n steps of dt/n with one substep each."""
    p = make_params(d22=6.0)
    one, many = (RobotPhysics(p, x=0.0, y=0.0, phi=2.0, v=0.3, w=0.7) for _ in range(2))
    one.step(12.0, -3.0, dt=0.04, substeps=4)
    for _ in range(4):
        many.step(12.0, -3.0, dt=0.01, substeps=1)
    np.testing.assert_allclose(as_tuple(one), as_tuple(many), rtol=1e-13, atol=1e-15)


def test_bit_identical_in_another_process():
    p = make_params(d22=7.0)
    script = (
        'from robot_sim_node.physics import PhysicalParams, RobotPhysics\n'
        f'robot = RobotPhysics(PhysicalParams(**{dict(NOTE_PARAMS, d22=7.0)!r}),'
        ' 0.5, -1.0, 3.0, v=0.2, w=-0.4)\n'
        'for k in range(50):\n'
        '    robot.step(20.0 - k, 5.0 + 0.5 * k, 0.01, 10)\n'
        's = robot.state\n'
        'print(*(v.hex() for v in (s.x, s.y, s.phi, s.omega_right, s.omega_left)))\n'
    )
    out = subprocess.run([sys.executable, '-c', script], check=True, capture_output=True,
                         text=True).stdout.split()
    robot = RobotPhysics(p, 0.5, -1.0, 3.0, v=0.2, w=-0.4)
    for k in range(50):
        robot.step(20.0 - k, 5.0 + 0.5 * k, 0.01, 10)
    assert out == [v.hex() for v in as_tuple(robot)]


# --- qualitative behaviour ---------------------------------------------------------------

def test_zero_torque_dissipates_energy_and_coasts_to_rest():
    robot = RobotPhysics(make_params(d22=3.0), x=0.0, y=0.0, phi=0.0, v=1.2, w=-0.8)
    energies = [kinetic_energy(robot)]
    positions = [(robot.state.x, robot.state.y)]
    for _ in range(500):
        robot.step(0.0, 0.0, dt=0.01, substeps=10)
        energies.append(kinetic_energy(robot))
        positions.append((robot.state.x, robot.state.y))
    assert all(later < earlier for earlier, later in zip(energies, energies[1:]))
    assert energies[-1] < 1e-25 * energies[0]
    assert abs(robot.v) < 1e-12 and abs(robot.w) < 1e-12
    assert math.dist(positions[-1], positions[-100]) < 1e-15
    assert math.hypot(*positions[-1]) > 0.05


def test_equal_torques_drive_straight():
    robot = RobotPhysics(make_params(), x=0.0, y=0.0, phi=0.7)
    for _ in range(200):
        robot.step(15.0, 15.0, dt=0.01, substeps=10)
    assert robot.state.phi == 0.7
    assert robot.w == 0.0
    assert robot.v > 0.1
    assert math.atan2(robot.state.y, robot.state.x) == pytest.approx(0.7, abs=1e-12)


def test_right_wheel_harder_turns_left():
    robot = RobotPhysics(make_params(), x=0.0, y=0.0, phi=0.0)
    robot.step(8.0, 2.0, dt=0.01, substeps=10)
    assert robot.state.omega_right > robot.state.omega_left > 0.0
    assert robot.w > 0.0 and robot.v > 0.0
    assert robot.state.phi > 0.0


def test_initial_velocity_sets_named_wheel_speeds():
    p = make_params()
    robot = RobotPhysics(p, x=0.0, y=0.0, phi=0.0, v=1.0, w=0.4)
    assert robot.state.omega_right == pytest.approx((1.0 + 0.75 * 0.4) / 0.15, rel=1e-15)
    assert robot.state.omega_left == pytest.approx((1.0 - 0.75 * 0.4) / 0.15, rel=1e-15)
    assert (robot.v, robot.w) == pytest.approx((1.0, 0.4), rel=1e-14)


def test_heading_is_never_wrapped():
    robot = RobotPhysics(make_params(), x=0.0, y=0.0, phi=3.0, w=2.0)
    for _ in range(300):
        robot.step(40.0, -40.0, dt=0.01, substeps=10)
    assert robot.state.phi > 2.0 * math.pi


# --- torque limit ----------------------------------------------------------------------

def test_clipped_torque_moves_like_the_limit():
    p = make_params(d22=6.0)
    limited = RobotPhysics(p, x=0.0, y=0.0, phi=0.3, v=0.1, torque_limit=10.0)
    at_limit = RobotPhysics(p, x=0.0, y=0.0, phi=0.3, v=0.1)
    for _ in range(20):
        limited.step(25.0, -30.0, dt=0.01, substeps=10)
        at_limit.step(10.0, -10.0, dt=0.01, substeps=10)
    assert as_tuple(limited) == as_tuple(at_limit)
    assert limited.torque_limit_hits == 40
    assert at_limit.torque_limit_hits == 0


def test_hits_count_each_clipped_wheel():
    robot = RobotPhysics(make_params(), x=0.0, y=0.0, phi=0.0, torque_limit=10.0)
    for taus, hits in [((5.0, 12.0), 1), ((-11.0, 3.0), 1), ((10.0, -10.0), 0),
                       ((50.0, -50.0), 2), ((0.0, 0.0), 0)]:
        before = robot.torque_limit_hits
        robot.step(*taus, dt=0.01, substeps=2)
        assert robot.torque_limit_hits - before == hits, taus
    assert robot.torque_limit_hits == 4


def test_no_limit_never_counts():
    for limit in (None, math.inf):
        robot = RobotPhysics(make_params(), x=0.0, y=0.0, phi=0.0, torque_limit=limit)
        robot.step(1e6, -1e6, dt=1e-4, substeps=1)
        assert robot.torque_limit_hits == 0
        assert robot.torque_limit == limit


# --- invalid input -----------------------------------------------------------------------

@pytest.mark.parametrize('field, value', [
    ('mc', -30.0), ('mw', -1.0), ('mw', 0.0), ('r', 0.0), ('b', 0.0), ('b', -0.75),
    ('a', -0.1), ('Ic', -1.0), ('Iw', -0.005), ('Im', -1e-3), ('d11', -5.0), ('d22', -1.0),
    ('mc', math.nan), ('Iw', math.nan), ('r', math.inf), ('d22', -math.inf),
    ('a', '0.3'), ('b', None), ('mw', True),
])
def test_invalid_params_name_the_field(field, value):
    with pytest.raises(PhysicsError, match=rf'^{field} '):
        make_params(**{field: value})


def test_mbar_not_positive_definite_is_rejected():
    # The sign checks make Mbar positive definite in exact arithmetic; only floating
    # point can break it, here by r^2 underflowing to zero.
    with pytest.raises(PhysicsError, match='Mbar'):
        make_params(r=1e-200, Iw=0.0)


@pytest.mark.parametrize('changes', [dict(mc=1e200, a=1e200), dict(b=1e-300),
                                     dict(d11=1e308, d22=-0.0, b=10.0)])
def test_overflowing_derived_values_are_rejected(changes):
    with pytest.raises(PhysicsError, match='not finite'):
        make_params(**changes)


@pytest.mark.parametrize('kwargs, field', [
    (dict(x=math.nan), 'x'), (dict(phi=math.inf), 'phi'), (dict(v=math.nan), 'v'),
    (dict(w=-math.inf), 'w'), (dict(torque_limit=0.0), 'torque_limit'),
    (dict(torque_limit=-5.0), 'torque_limit'), (dict(torque_limit=math.nan), 'torque_limit'),
    (dict(torque_limit='10'), 'torque_limit'),
])
def test_invalid_initial_values_name_the_field(kwargs, field):
    start = {'x': 0.0, 'y': 0.0, 'phi': 0.0, **kwargs}
    with pytest.raises(PhysicsError, match=rf'^{field} '):
        RobotPhysics(make_params(), **start)


def test_params_must_be_physical_params():
    with pytest.raises(PhysicsError, match='params'):
        RobotPhysics(NOTE_PARAMS, x=0.0, y=0.0, phi=0.0)


@pytest.mark.parametrize('args, field', [
    ((math.nan, 0.0, 0.01, 10), 'tau_right'), ((0.0, math.inf, 0.01, 10), 'tau_left'),
    ((0.0, -math.inf, 0.01, 10), 'tau_left'), ((1.0, 1.0, 0.0, 10), 'dt'),
    ((1.0, 1.0, -0.01, 10), 'dt'), ((1.0, 1.0, math.nan, 10), 'dt'),
    ((1.0, 1.0, 0.01, 0), 'substeps'), ((1.0, 1.0, 0.01, 2.0), 'substeps'),
    ((1.0, 1.0, 0.01, True), 'substeps'),
])
def test_invalid_step_arguments_name_the_field_and_change_nothing(args, field):
    robot = RobotPhysics(make_params(), x=1.0, y=2.0, phi=0.5, v=0.3, torque_limit=0.5)
    before = as_tuple(robot)
    with pytest.raises(PhysicsError, match=rf'^{field} '):
        robot.step(*args)
    assert as_tuple(robot) == before
    assert robot.torque_limit_hits == 0


def test_divergence_raises_and_keeps_the_state():
    robot = RobotPhysics(make_params(), x=1.0, y=2.0, phi=0.5, v=0.3)
    before = as_tuple(robot)
    with pytest.raises(PhysicsError, match='diverged'):
        robot.step(1e308, 1e308, dt=0.01, substeps=10)
    assert as_tuple(robot) == before


def test_wheel_angles_follow_the_distance_and_the_heading_turned():
    """The angles joint_states carries: their mean is the distance P0 travelled over r,
    their difference the heading turned times 2 b / r (up to the trapezoid rule)."""
    p = make_params()
    robot = RobotPhysics(p, x=0.0, y=0.0, phi=0.0, v=0.5, w=0.2)
    distance = 0.0
    for _ in range(200):
        v_before = robot.v
        robot.step(1.0, 2.0, 0.01, 10)
        distance += 0.005 * (v_before + robot.v)
    right, left = robot.wheel_angles
    assert math.isclose(p.r * (right + left) / 2.0, distance, rel_tol=1e-9)
    assert math.isclose(p.r * (right - left) / (2.0 * p.b), robot.state.phi, abs_tol=1e-4)


def test_a_loop_whose_torques_blow_the_state_up_is_said_as_divergence():
    """A loop beside the motors is asked every substep: torques that overflow the
    state within the period are the integration's divergence, said with the state the
    period started from, not the loop's non-finite torque at the next substep."""
    robot = RobotPhysics(make_params(), x=1.0, y=2.0, phi=0.5, v=0.3)
    before = as_tuple(robot)
    asked = []

    def torques(t, state):
        asked.append(state)
        return (1e306 * (1 + state.v ** 2), 1e306)
    with pytest.raises(PhysicsError, match=r'diverged: .* substep \d+ of 10 .* v = 0\.3 m/s'):
        robot.step_with_loop(torques, 0.0, 0.01, 10)
    assert as_tuple(robot) == before
    assert all(math.isfinite(state.v) for state in asked)
