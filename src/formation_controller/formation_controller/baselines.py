"""Baseline controllers to compare the paper's law with: kinematic (velocity-level)
formation tracking, driven through each robot's own wheel-speed loop.

Two types, named by the scenario key ``controller.type`` (docs/baselines.md has the
equations and the sources):

- ``barrier_qp``: a nominal formation-tracking law filtered by decentralized
  control barrier functions on the neighbours the robot hears (Wang, Ames and
  Egerstedt 2017; the unicycle barrier certificates of the Robotarium, through a
  projection point): each robot solves ``min |u - u_nom|^2`` subject to its half
  of every pairwise constraint, with quadprog (dense active set: the exact solution
  of a two-variable QP, in the same bits in every process);
- ``potential_field``: the same nominal law plus a repulsion from every heard
  neighbour closer than ``repulsion_distance_m``, switched on at that distance, and
  no adaptation.

Both control the projection point ``p_i = q_i + ell [cos phi_i, sin phi_i]`` as a
single integrator ``p_i_dot = u_i`` and turn ``u_i`` into ``(v, w)`` through the
near-identity map ``v = h(phi)^T u``, ``w = h_perp(phi)^T u / ell``. The slot the
projection point is sent to is ``q_od + l_i + ell h(phi_od)``: once the heading
settles on the reference's, the robot's own point P0 is on its slot.

A baseline runs behind the interface of :class:`formation_controller.law.RobotController`
(``phase1``, ``phase2``, ``kinematic``), so the centralized simulation and the
controller node run it as they run the law: the command is computed in phase 1
(it needs only the neighbours' states), broadcast as ``alpha_v`` with the terms of a
robot the others need not account for, and phase 2 hands out ``alpha_w``. The
robots are velocity-controlled (``output: velocity``).

The module imports neither rclpy nor message types.
"""

import math
from dataclasses import dataclass, fields

import numpy as np

from formation_controller.config_fields import (
    ScenarioError, check_keys, expect_mapping, expect_number)
from formation_controller.heading import wrap_angle
from formation_controller.law import ControlOutput, LawError, LocalTerms, SharedTerms

#: The paper's law; every other type is a baseline of this module.
PAPER_LAW = 'do_backstepping'


@dataclass(frozen=True)
class BarrierQPGains:
    """Gains of ``barrier_qp`` (defaults: docs/baselines.md says why).

    Attributes
    ----------
    k_p : float
        Gain of the nominal law on the projection point's error [1/s].
    projection_m : float
        ``ell``, distance of the projection point ahead of P0 [m].
    barrier_gain : float
        ``gamma`` of the class-K function ``gamma h^3`` [1/(m^4 s)].
    safety_margin_m : float
        Added to ``a_ij`` (and twice ``ell``) in the barrier's distance [m].
    max_speed_mps : float
        Largest speed of the projection point [m/s]; a larger ``u`` is scaled down.
    """

    k_p: float = 0.8
    projection_m: float = 0.3
    barrier_gain: float = 1.0
    safety_margin_m: float = 0.2
    max_speed_mps: float = 1.5


@dataclass(frozen=True)
class PotentialFieldGains:
    """Gains of ``potential_field``.

    Attributes
    ----------
    k_p, projection_m, max_speed_mps : float
        As in :class:`BarrierQPGains`.
    repulsion_gain : float
        ``k_r`` of the repulsion [m^4/s].
    repulsion_distance_m : float
        ``d_0``: the repulsion acts on P0 distances below it [m]; more than every
        ``a_ij``.
    """

    k_p: float = 0.8
    projection_m: float = 0.3
    repulsion_gain: float = 1.0
    repulsion_distance_m: float = 3.5
    max_speed_mps: float = 1.5


#: Gains class of each baseline type.
BASELINE_GAINS = {'barrier_qp': BarrierQPGains, 'potential_field': PotentialFieldGains}
#: Every controller type a scenario may name.
CONTROLLER_TYPES = (PAPER_LAW, *BASELINE_GAINS)
#: The ``L_i`` diagonal of the torques that stop a baseline robot (a baseline has no
#: ``L_i`` of its own): the paper's law's, which the node's ``gains.L_diag`` defaults to.
BASELINE_STOPPING_GAINS = (20.0, 20.0)


def is_baseline(gains):
    """Whether ``gains`` are those of a baseline (not of the paper's law)."""
    return isinstance(gains, tuple(BASELINE_GAINS.values()))


def baseline_type(gains):
    """The type name of baseline ``gains``."""
    for name, cls in BASELINE_GAINS.items():
        if isinstance(gains, cls):
            return name
    raise LawError(f'not the gains of a baseline: {gains!r}')


def parse_baseline(block, type_name):
    """The gains of baseline ``type_name`` from its ``controller`` block; every key
    but ``type`` is a gain of that type and defaults as in its class.

    Raises
    ------
    ScenarioError
        For a key the type does not use, or a gain that is not a positive number.
    """
    cls = BASELINE_GAINS[type_name]
    block = expect_mapping(block, 'controller')
    names = [f.name for f in fields(cls)]
    try:
        check_keys(block, f'controller (type {type_name})', ('type',), names)
    except ScenarioError as err:
        raise ScenarioError(f'{err}; a type refuses the gains of the others') from None
    return cls(**{name: expect_number(block[name], f'controller.{name}', positive=True)
                  for name in names if name in block})


def check_baseline(gains, pairs):
    """Refuse a ``potential_field`` whose repulsion distance is not beyond every pair's
    ``a_ij`` (its clearance would never be positive where the repulsion acts).

    Parameters
    ----------
    gains : BarrierQPGains or PotentialFieldGains
    pairs : Mapping
        ``{(i, j): PairConstants}``.

    Raises
    ------
    ScenarioError
    """
    if not isinstance(gains, PotentialFieldGains):
        return
    for (i, j), constants in pairs.items():
        if gains.repulsion_distance_m <= constants.a:
            raise ScenarioError(
                f'controller.repulsion_distance_m = {gains.repulsion_distance_m:g} m is not '
                f'beyond a_{i}{j} = {constants.a:g} m of robots {i} and {j}')


def baseline_parameters(gains=None):
    """``{name: value}`` of the controller node's parameters of the baselines' gains
    (``baseline.<gain>``): every gain of every baseline at its default, those of
    ``gains`` (a baseline's) at their values."""
    out = {}
    for cls in BASELINE_GAINS.values():
        for f in fields(cls):
            out.setdefault(f'baseline.{f.name}', f.default)
    if gains is not None:
        out.update({f'baseline.{f.name}': getattr(gains, f.name) for f in fields(gains)})
    return out


def gains_from_parameters(type_name, values):
    """The gains of baseline ``type_name`` from node parameter ``values``
    (``{'baseline.<gain>': value}``, :func:`baseline_parameters`)."""
    cls = BASELINE_GAINS[type_name]
    return cls(**{f.name: float(values[f'baseline.{f.name}']) for f in fields(cls)})


def slot_target(ref, offset, ell):
    """Where the projection point should be, and how fast it moves: ``(p_d, p_d_dot)``
    with ``p_d = q_od + l_i + ell h(phi_od)``."""
    c, s = math.cos(ref.phi), math.sin(ref.phi)
    p_d = (ref.x + offset[0] + ell * c, ref.y + offset[1] + ell * s)
    p_d_dot = (ref.vx - ell * ref.phi_dot * s, ref.vy + ell * ref.phi_dot * c)
    return p_d, p_d_dot


def projection_point(state, ell):
    """``p_i = q_i + ell h(phi_i)``."""
    return state.x + ell * math.cos(state.phi), state.y + ell * math.sin(state.phi)


def nominal(state, ref, offset, k_p, ell):
    """The nominal single-integrator input ``u = p_d_dot + k_p (p_d - p)``."""
    p = projection_point(state, ell)
    p_d, p_d_dot = slot_target(ref, offset, ell)
    return p_d_dot[0] + k_p * (p_d[0] - p[0]), p_d_dot[1] + k_p * (p_d[1] - p[1])


def unicycle(state, u, ell):
    """``(v, w)`` that move the projection point with velocity ``u``."""
    c, s = math.cos(state.phi), math.sin(state.phi)
    return c * u[0] + s * u[1], (-s * u[0] + c * u[1]) / ell


def limit_speed(u, largest):
    """``u`` scaled down to at most ``largest`` in norm (direction kept)."""
    norm = math.hypot(*u)
    return u if norm <= largest else (u[0] * largest / norm, u[1] * largest / norm)


def barrier_filter(state, u_nom, neighbours, gains):
    """The ``barrier_qp`` input: ``u_nom`` filtered by robot ``i``'s half of the
    barrier constraint of each neighbour heard.

    With ``d = p_i - p_j`` and ``h_ij = |d|^2 - D_ij^2``, ``D_ij = a_ij + margin +
    2 ell``, the pair is safe when ``h_ij_dot >= -gamma h_ij^3``; robot ``i`` takes
    half: ``2 d^T u_i >= -gamma h_ij^3 / 2``. P0 is ``ell`` from the projection point,
    so ``h_ij >= 0`` keeps the P0 of the pair at least ``a_ij + margin >= R_i + R_j +
    margin`` apart (pair constant (21)).

    Parameters
    ----------
    state : formation_controller.law.RobotState
    u_nom : tuple of float
    neighbours : sequence of formation_controller.law.NeighbourState
        Heard (or remembered), with their pair constant ``a_ij``.
    gains : BarrierQPGains

    Returns
    -------
    tuple
        ``(u, infeasible)``: the input, and whether the QP had no solution (robot ``i``
        already inside a barrier its constraints cannot all leave), in which case
        ``u = (0, 0)``: the robot stops, which keeps every constraint whose
        ``h >= 0``.
    """
    ell = gains.projection_m
    p = projection_point(state, ell)
    rows, bounds = [], []
    for nb in neighbours:
        q = projection_point(nb, ell)
        d = (p[0] - q[0], p[1] - q[1])
        reach = nb.a + gains.safety_margin_m + 2.0 * ell
        h = d[0] * d[0] + d[1] * d[1] - reach * reach
        rows.append((2.0 * d[0], 2.0 * d[1]))
        bounds.append(-0.5 * gains.barrier_gain * h ** 3)
    # Where u_nom meets every constraint it is the QP's solution: no solve needed.
    if all(r[0] * u_nom[0] + r[1] * u_nom[1] >= bound for r, bound in zip(rows, bounds)):
        return u_nom, False
    # Imported here: a robot that runs the paper's law or potential_field needs neither
    # quadprog nor its wheel. It solves min 1/2 x^T G x - a^T x subject to C^T x >= b.
    import quadprog
    try:
        solution = quadprog.solve_qp(np.eye(2), np.array(u_nom, dtype=float),
                                     np.array(rows, dtype=float).T,
                                     np.array(bounds, dtype=float), 0)[0]
    except ValueError:
        return (0.0, 0.0), True
    return (float(solution[0]), float(solution[1])), False


def repulsion(state, neighbours, gains):
    """The ``potential_field`` repulsion on P0 from every neighbour closer than
    ``d_0``: with the clearance ``s = d - a_ij`` and ``s_0 = d_0 - a_ij``,
    ``k_r (1/s - 1/s_0) / s^2`` along ``(q_i - q_j) / d`` (Khatib's FIRAS on the
    clearance, unbounded at contact), zero from ``d_0`` on (the switch)."""
    rx = ry = 0.0
    d0 = gains.repulsion_distance_m
    for nb in neighbours:
        dx, dy = state.x - nb.x, state.y - nb.y
        d = math.hypot(dx, dy)
        if d >= d0 or d == 0.0:
            continue
        # Inside a_ij the clearance is taken as a small positive number: the robot
        # is pushed out at the largest speed the limit leaves.
        s = max(d - nb.a, 1e-3)
        s0 = d0 - nb.a
        scale = gains.repulsion_gain * (1.0 / s - 1.0 / s0) / (s * s * d)
        rx += scale * dx
        ry += scale * dy
    return rx, ry


class BaselineController:
    """One robot's baseline controller, behind the interface of
    :class:`formation_controller.law.RobotController`.

    Parameters
    ----------
    robot_id : int
    offset : tuple of float
        ``l_i`` [m].
    gains : BarrierQPGains or PotentialFieldGains
    """

    def __init__(self, robot_id, offset, gains):
        self.robot_id = robot_id
        self.offset = (float(offset[0]), float(offset[1]))
        self.gains = gains
        self.theta_hat = (0.0,) * 6
        self.phi_e = None
        self.infeasible = False
        self._w = 0.0
        self._kind = baseline_type(gains)

    def velocity(self, state, ref, neighbours):
        """The set point ``(v, w)`` [m/s, rad/s] from the robot's state, the reference
        and the neighbours it hears (:class:`~formation_controller.law.NeighbourState`)."""
        g = self.gains
        ell = g.projection_m
        u = nominal(state, ref, self.offset, g.k_p, ell)
        if self._kind == 'barrier_qp':
            u = limit_speed(u, g.max_speed_mps)
            u, self.infeasible = barrier_filter(state, u, neighbours, g)
        else:
            r = repulsion(state, neighbours, g)
            u = limit_speed((u[0] + r[0], u[1] + r[1]), g.max_speed_mps)
        # Scaling the filtered input down keeps every half-constraint whose h >= 0.
        return unicycle(state, limit_speed(u, g.max_speed_mps), ell)

    def phase1(self, state, ref, neighbours):
        """The set point, as phase-1 terms: ``alpha_v`` is ``v``; ``alpha_phi`` the
        reference heading, ``phi_e`` the heading error to it; ``Omega`` the position
        error. Returns a :class:`~formation_controller.law.LocalTerms` whose
        ``pairs`` are empty (the baseline needs no neighbour terms in phase 2)."""
        v, w = self.velocity(state, ref, neighbours)
        ex = state.x - ref.x - self.offset[0]
        ey = state.y - ref.y - self.offset[1]
        raw = wrap_angle(state.phi - ref.phi)
        self.phi_e = raw if self.phi_e is None else self.phi_e + wrap_angle(raw - self.phi_e)
        shared = SharedTerms(id=self.robot_id, omega=(ex, ey), omega_dot=(0.0, 0.0),
                             alpha_phi=ref.phi, alpha_v=v, alpha_v_dot=0.0,
                             phi_e_a_omega=(0.0, 0.0))
        self._w = w
        return LocalTerms(shared=shared, state=state, phi_e=self.phi_e, a_grad=(0.0,) * 4,
                          a_hess=((0.0,) * 4,) * 4, alpha_phi_dot=0.0, beta_sum=0.0,
                          goal=0.5 * (ex * ex + ey * ey), pairs=(), ref=ref)

    def phase2(self, local, neighbour_terms, dt):
        """``alpha_w`` of the set point of ``local``; no torque (the robot's velocity
        loop makes its own), no estimate. Returns ``(ControlOutput, theta_hat)``."""
        st = local.state
        out = ControlOutput(tau_right=0.0, tau_left=0.0, theta_hat_dot=(0.0,) * 6,
                            alpha_w=self._w, alpha_w_dot=0.0, kappa=(0.0, 0.0),
                            varpi_e=(st.v - local.shared.alpha_v, st.w - self._w))
        return out, self.theta_hat

    def kinematic(self, local, neighbour_terms):
        """Refused: a baseline has no torque law to run beside the robot."""
        raise LawError(f'{self._kind} is a kinematic baseline: it drives a velocity-controlled '
                       'robot and has no torque loop')
