"""The control law: every analytic derivative against finite differences, and the
Lyapunov identities of stages I and II at one instant for a whole group."""

import math

import numpy as np
import pytest

from formation_controller.bump import Bump, SafetyRadiusViolation
from formation_controller.heading import wrap_angle
from formation_controller.law import (
    ControllerGains, LawError, NeighbourState, RobotController, RobotState,
    control, local_terms)
from reference_generator.trajectories import Circle, FigureEight
from robot_sim_node.physics import PhysicalParams

GAINS = ControllerGains(k0=0.6, k_phi=1.3, L_diag=(20.0, 15.0),
                        gamma_diag=(2.0, 1.0, 3.0, 2.5, 0.5, 1.5), p=3)
PHYS = PhysicalParams(r=0.15, b=0.75, a=0.3, mc=30.0, mw=1.0, Ic=15.625, Iw=0.005,
                      Im=0.0025, d11=5.0, d22=5.0)
TRAJ = FigureEight(center=(1.0, -2.0), size=20.0, period=200.0)

# (id, offset, x0, y0, phi0, v, w): four robots close enough that every pair
# interacts (a = 2 m, b = 5 m or 6 m), on arcs of constant v and w.
ROBOTS = (
    (1, (2.5, 2.5), 1.2, 0.3, 0.4, 0.7, 0.3),
    (2, (-2.5, 2.5), -1.6, 0.9, 2.0, 0.4, -0.5),
    (3, (-2.5, -2.5), -0.9, -2.4, -1.0, 0.9, 0.8),
    (4, (2.5, -2.5), 2.2, -2.9, 1.1, 0.2, -0.2),
)
THETA_HAT = {1: (0.1, 4.0, 0.5, 0.0, 3.0, 0.2), 2: (0.0,) * 6,
             3: (-0.2, 6.0, 0.3, 0.1, 5.0, 0.5), 4: (0.3, 5.0, 0.4, -0.1, 4.0, 0.4)}


def pair_b(i, j):
    return 6.0 if abs(i - j) == 2 else 5.0


def arc(robot, t):
    _, _, x0, y0, phi0, v, w = robot
    phi = phi0 + w * t
    return RobotState(x=x0 + v / w * (math.sin(phi) - math.sin(phi0)),
                      y=y0 - v / w * (math.cos(phi) - math.cos(phi0)), phi=phi, v=v, w=w)


def group(t, robots=ROBOTS):
    """Both phases for every robot at time t; each hears all the others."""
    bump = Bump(GAINS.p)
    ref = TRAJ.sample(t)
    states = {r[0]: arc(r, t) for r in robots}
    locals_ = {}
    for rid, offset, *_ in robots:
        nbrs = [NeighbourState(j, s.x, s.y, s.phi, s.v, s.w, 2.0, pair_b(rid, j))
                for j, s in states.items() if j != rid]
        locals_[rid] = local_terms(rid, offset, GAINS, bump, states[rid], ref, nbrs, None)
    outs = {rid: control(loc, [locals_[p.id].shared for p in loc.pairs], GAINS,
                         PHYS.r, PHYS.b, THETA_HAT[rid])
            for rid, loc in locals_.items()}
    return ref, states, locals_, outs


def central(fn, t=0.0, h=1e-5):
    return (np.asarray(fn(t + h)) - np.asarray(fn(t - h))) / (2 * h)


def test_every_pair_interacts():
    _, _, locals_, _ = group(0.0)
    for loc in locals_.values():
        assert len(loc.pairs) == 3
        assert all(p.b1 != 0.0 for p in loc.pairs)


@pytest.mark.parametrize('t', [0.0, 0.4])
def test_omega_alpha_time_derivatives_along_motion(t):
    """Omega_dot, alpha_v_dot, alpha_phi_dot, alpha_w_dot: exact total derivatives."""
    _, _, locals_, outs = group(t)
    for rid, loc in locals_.items():
        fd_omega = central(lambda s: group(s)[2][rid].shared.omega, t)
        assert loc.shared.omega_dot == pytest.approx(tuple(fd_omega), rel=1e-6, abs=1e-8)
        fd_av = central(lambda s: group(s)[2][rid].shared.alpha_v, t)
        assert loc.shared.alpha_v_dot == pytest.approx(float(fd_av), rel=1e-6, abs=1e-8)
        fd_aphi = central(lambda s: group(s)[2][rid].shared.alpha_phi, t)
        assert loc.alpha_phi_dot == pytest.approx(float(fd_aphi), rel=1e-6, abs=1e-8)
        fd_aw = central(lambda s: group(s)[3][rid].alpha_w, t)
        assert outs[rid].alpha_w_dot == pytest.approx(float(fd_aw), rel=1e-6, abs=1e-7)


def stage_one(t):
    """phi_I2 of (31): sum_i gamma_i + beta_i / 2 + phi_e_i^2 / 2."""
    _, _, locals_, _ = group(t)
    return sum(loc.goal + 0.5 * loc.beta_sum + 0.5 * loc.phi_e ** 2 for loc in locals_.values())


def dissipation_stage_one(ref, locals_):
    k0u2 = GAINS.k0 * ref.u ** 2
    return -sum(k0u2 * (loc.shared.omega[0] * math.tanh(loc.shared.omega[0])
                        + loc.shared.omega[1] * math.tanh(loc.shared.omega[1]))
                + GAINS.k_phi * loc.phi_e ** 2 for loc in locals_.values())


def test_stage_one_lyapunov_identity():
    """(34): d phi_I2/dt = -k0 u^2 sum Omega.psi - k sum phi_e^2 + sum (phi_e w_e + kappa.c v_e),
    for ANY v, w: this checks alpha_w and kappa against each other and the bump terms."""
    ref, states, locals_, outs = group(0.0)
    predicted = dissipation_stage_one(ref, locals_)
    for rid, out in outs.items():
        st = states[rid]
        ve, we = out.varpi_e
        predicted += locals_[rid].phi_e * we + (out.kappa[0] * math.cos(st.phi)
                                               + out.kappa[1] * math.sin(st.phi)) * ve
    assert float(central(stage_one)) == pytest.approx(predicted, rel=1e-7)


def test_stage_two_lyapunov_identity():
    """(39): with the reduced dynamics, the torque (38) and the update law,
    d phi_II/dt = -(k0 u^2 sum Omega.psi + k sum phi_e^2 + sum varpi_e^T (D + L) varpi_e)."""
    ref, states, locals_, outs = group(0.0)
    m1, m2 = PHYS.mbar()
    d = PHYS.d11
    theta = PHYS.true_theta()
    gamma = GAINS.gamma_diag
    l1, l2 = GAINS.L_diag
    rate = float(central(stage_one))
    expected = dissipation_stage_one(ref, locals_)
    for rid, out in outs.items():
        st = states[rid]
        v, w = st.v, st.w
        c = PHYS.c
        # B^-1 tau and the reduced model of section 2
        f1 = PHYS.r / 2 * (out.tau_right + out.tau_left)
        f2 = PHYS.r / (2 * PHYS.b) * (out.tau_right - out.tau_left)
        v_dot = (PHYS.b * c * w * w - d * v + f1) / m1
        w_dot = (-(c / PHYS.b) * v * w - d * w + f2) / m2
        ve, we = out.varpi_e
        ve_dot = v_dot - locals_[rid].shared.alpha_v_dot
        we_dot = w_dot - out.alpha_w_dot
        theta_tilde = [th - hat for th, hat in zip(theta, THETA_HAT[rid])]
        rate += m1 * ve * ve_dot + m2 * we * we_dot
        rate -= sum(tt * hd / g for tt, hd, g in zip(theta_tilde, out.theta_hat_dot, gamma))
        expected -= (d + l1) * ve * ve + (d + l2) * we * we
    assert rate == pytest.approx(expected, rel=1e-7)


def test_neighbours_beyond_b_change_nothing():
    """A neighbour heard beyond b_ij contributes exact zeros: no switching, bit for bit."""
    bump = Bump(3)
    ref = TRAJ.sample(1.0)
    me = RobotState(0.0, 0.0, 0.3, 0.5, 0.1)
    far = NeighbourState(9, 5.5, 0.0, 1.0, 0.4, 0.2, 2.0, 5.0)
    alone = local_terms(1, (1.0, 1.0), GAINS, bump, me, ref, [], None)
    with_far = local_terms(1, (1.0, 1.0), GAINS, bump, me, ref, [far], None)
    assert with_far.shared == alone.shared
    out_alone = control(alone, [], GAINS, 0.15, 0.75, (0.0,) * 6)
    far_terms = local_terms(9, (6.5, 1.0), GAINS, bump, RobotState(5.5, 0.0, 1.0, 0.4, 0.2), ref,
                            [], None).shared
    out_far = control(with_far, [far_terms], GAINS, 0.15, 0.75, (0.0,) * 6)
    assert (out_far.tau_right, out_far.tau_left) == (out_alone.tau_right, out_alone.tau_left)


def test_phase_two_refuses_other_neighbours():
    ref, _, locals_, _ = group(0.0)
    loc = locals_[1]
    wrong = [locals_[2].shared, locals_[4].shared, locals_[3].shared]
    with pytest.raises(LawError, match='do not match'):
        control(loc, wrong, GAINS, 0.15, 0.75, (0.0,) * 6)


def test_contact_raises_with_robot_ids():
    bump = Bump(3)
    ref = TRAJ.sample(0.0)
    me = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    touching = NeighbourState(7, 1.5, 0.0, 0.0, 0.0, 0.0, 2.0, 5.0)
    with pytest.raises(SafetyRadiusViolation, match='robot 1 and robot 7'):
        local_terms(1, (0.0, 0.0), GAINS, bump, me, ref, [touching], None)


def test_phi_e_follows_by_continuity():
    """Once started, phi_e never jumps by 2 pi, whatever the heading's branch."""
    ctrl = RobotController(1, (0.0, 0.0), GAINS, 0.15, 0.75, (0.0,) * 6)
    traj = Circle(center=(0.0, 0.0), radius=1.0, speed=0.4)
    values = []
    for k in range(200):
        t = 0.1 * k
        ref = traj.sample(t)
        # A robot on its slot, spinning slowly backwards: the error grows past pi.
        phi = wrap_angle(ref.phi - 0.05 * k)
        ctrl.phase1(RobotState(ref.x, ref.y, phi, 0.0, 0.0), ref, [])
        values.append(ctrl.phi_e)
    assert max(abs(b - a) for a, b in zip(values, values[1:])) < 0.2
    assert values[-1] < -3 * math.pi


def test_theta_hat_forward_euler():
    ctrl = RobotController(1, (0.0, 0.0), GAINS, 0.15, 0.75, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
    ref = TRAJ.sample(0.0)
    local = ctrl.phase1(RobotState(1.0, 2.0, 0.3, 0.2, 0.1), ref, [])
    out, used = ctrl.phase2(local, [], 0.01)
    assert used == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert ctrl.theta_hat == tuple(u + 0.01 * d for u, d in zip(used, out.theta_hat_dot))


@pytest.mark.parametrize('kwargs, match', [
    ({'k0': 0.0}, 'k0'), ({'k_phi': -1.0}, 'k_phi'), ({'k0': float('nan')}, 'k0'),
    ({'L_diag': (1.0,)}, 'L_diag'), ({'gamma_diag': (1.0,) * 5}, 'gamma_diag'),
    ({'gamma_diag': (1.0, 1.0, 1.0, 1.0, 1.0, 0.0)}, 'gamma_diag'), ({'p': 2}, 'p must'),
])
def test_bad_gains_refused(kwargs, match):
    base = dict(k0=0.9, k_phi=1.0, L_diag=(20.0, 20.0), gamma_diag=(2.0,) * 6, p=3)
    base.update(kwargs)
    with pytest.raises(LawError, match=match):
        ControllerGains(**base)
