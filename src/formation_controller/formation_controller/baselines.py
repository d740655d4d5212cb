"""Baseline controllers to compare the paper's law with: kinematic (velocity-level)
formation tracking, driven through each robot's own wheel-speed loop.

Two types, named by the scenario key ``controller.type`` (docs/baselines.md has the
equations and the sources):

- ``barrier_qp``: a nominal formation-tracking law filtered by decentralized
  control barrier functions on the neighbours the robot hears (Wang, Ames and
  Egerstedt 2017; the unicycle barrier certificates of the Robotarium, through a
  projection point): each robot solves ``min |u - u_nom|^2`` subject to its half
  of every pairwise constraint, exactly (:mod:`formation_controller.qp2`: active-set
  enumeration of a two-variable QP, in the same bits in every process);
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

The arithmetic is in kernels (:mod:`formation_loops.kernel`), which the compiled
engine calls too (:func:`baseline_phase1`, :func:`baseline_velocity`); the functions
on the project's values and :class:`BaselineController` unpack them and call them.

The module imports neither rclpy nor message types.
"""

import math
from dataclasses import dataclass, fields

from formation_loops.kernel import kernel
from formation_common.values import REFERENCE_FIELDS, reference_tuple
from formation_controller.config_fields import (
    ScenarioError, check_keys, expect_mapping, expect_number)
from formation_controller.heading import wrap_angle
from formation_controller.law import ControlOutput, LawError, LocalTerms, SharedTerms
from formation_controller.qp2 import QP_INFEASIBLE, QP_SOLVED, solve_qp2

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

#: The kernels' ``kind`` of each baseline type (:func:`baseline_velocity`).
BARRIER_QP, POTENTIAL_FIELD = 0, 1
BASELINE_KINDS = {'barrier_qp': BARRIER_QP, 'potential_field': POTENTIAL_FIELD}
#: The order of the gains tuple the kernels take (:func:`gains_tuple`): those both
#: types have, then ``barrier_qp``'s, then ``potential_field``'s.
GAINS_FIELDS = ('k_p', 'projection_m', 'max_speed_mps', 'barrier_gain', 'safety_margin_m',
                'repulsion_gain', 'repulsion_distance_m')
# Where the kernels find the reference's fields in its tuple.
_X, _Y, _VX, _VY, _PHI, _PHI_DOT = (REFERENCE_FIELDS.index(name)
                                    for name in ('x', 'y', 'vx', 'vy', 'phi', 'phi_dot'))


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


def gains_tuple(gains):
    """The float tuple of :data:`GAINS_FIELDS` the kernels take, from baseline ``gains``
    (:class:`BarrierQPGains` or :class:`PotentialFieldGains`): the gains the type
    lacks are 0."""
    return tuple(float(getattr(gains, name, 0.0)) for name in GAINS_FIELDS)


def neighbour_rows(neighbours):
    """The kernels' rows of :class:`~formation_controller.law.NeighbourState`
    ``neighbours``: ``(x, y, phi, v, w, a, b)`` each, in the order given."""
    return [(nb.x, nb.y, nb.phi, nb.v, nb.w, nb.a, nb.b) for nb in neighbours]


def slot_target(ref, offset, ell):
    """Where the projection point should be, and how fast it moves: ``(p_d, p_d_dot)``
    with ``p_d = q_od + l_i + ell h(phi_od)`` (:func:`slot_point`)."""
    pdx, pdy, pdx_dot, pdy_dot = slot_point(reference_tuple(ref), offset[0], offset[1], ell)
    return (pdx, pdy), (pdx_dot, pdy_dot)


def projection_point(state, ell):
    """``p_i = q_i + ell h(phi_i)`` (:func:`projection_xy`)."""
    return projection_xy(state.x, state.y, state.phi, ell)


def nominal(state, ref, offset, k_p, ell):
    """The nominal single-integrator input ``u = p_d_dot + k_p (p_d - p)``
    (:func:`nominal_input`)."""
    return nominal_input(state.x, state.y, state.phi, reference_tuple(ref), offset[0],
                         offset[1], k_p, ell)


def unicycle(state, u, ell):
    """``(v, w)`` that move the projection point with velocity ``u``
    (:func:`unicycle_command`)."""
    return unicycle_command(state.phi, u[0], u[1], ell)


def limit_speed(u, largest):
    """``u`` scaled down to at most ``largest`` in norm, direction kept
    (:func:`limit_norm`)."""
    return limit_norm(u[0], u[1], largest)


def barrier_filter(state, u_nom, neighbours, gains):
    """The ``barrier_qp`` input: ``u_nom`` filtered by robot ``i``'s half of the
    barrier constraint of each neighbour heard (:func:`barrier_input`).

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
    px, py = projection_xy(state.x, state.y, state.phi, ell)
    ux, uy, status = barrier_input(px, py, u_nom[0], u_nom[1], neighbour_rows(neighbours),
                                   ell, gains.barrier_gain, gains.safety_margin_m)
    return (ux, uy), status == QP_INFEASIBLE


def repulsion(state, neighbours, gains):
    """The ``potential_field`` repulsion on P0 from every neighbour closer than
    ``d_0`` (:func:`repulsion_input`)."""
    return repulsion_input(state.x, state.y, neighbour_rows(neighbours),
                           gains.repulsion_gain, gains.repulsion_distance_m)


@kernel
def slot_point(ref, off_x, off_y, ell):
    """``(p_d_x, p_d_y, p_d_dot_x, p_d_dot_y)``: ``p_d = q_od + l_i + ell h(phi_od)``
    and its time derivative, from the reference tuple ``ref``
    (:data:`~formation_common.values.REFERENCE_FIELDS`) and ``l_i = (off_x, off_y)``."""
    c = math.cos(ref[_PHI])
    s = math.sin(ref[_PHI])
    return (ref[_X] + off_x + ell * c, ref[_Y] + off_y + ell * s,
            ref[_VX] - ell * ref[_PHI_DOT] * s, ref[_VY] + ell * ref[_PHI_DOT] * c)


@kernel
def projection_xy(x, y, phi, ell):
    """``p = q + ell h(phi)`` of the P0 ``(x, y)`` and heading ``phi``: ``(p_x, p_y)``."""
    return x + ell * math.cos(phi), y + ell * math.sin(phi)


@kernel
def nominal_input(x, y, phi, ref, off_x, off_y, k_p, ell):
    """The nominal input ``u = p_d_dot + k_p (p_d - p)`` of the robot at ``(x, y, phi)``
    (:func:`slot_point` for the other arguments): ``(u_x, u_y)``."""
    px, py = projection_xy(x, y, phi, ell)
    pdx, pdy, pdx_dot, pdy_dot = slot_point(ref, off_x, off_y, ell)
    return pdx_dot + k_p * (pdx - px), pdy_dot + k_p * (pdy - py)


@kernel
def unicycle_command(phi, ux, uy, ell):
    """``(v, w)`` that move the projection point of a robot heading ``phi`` with
    velocity ``u``."""
    c = math.cos(phi)
    s = math.sin(phi)
    return c * ux + s * uy, (-s * ux + c * uy) / ell


@kernel
def limit_norm(ux, uy, largest):
    """``u`` scaled down to at most ``largest`` in norm (direction kept)."""
    norm = math.sqrt(ux * ux + uy * uy)
    if norm <= largest:
        return ux, uy
    return ux * largest / norm, uy * largest / norm


@kernel
def barrier_input(px, py, ux, uy, rows, ell, gamma, margin):
    """The QP of :func:`barrier_filter` for the projection point ``p`` and the input
    ``u_nom = (ux, uy)``, ``rows`` the neighbours (:func:`neighbour_rows`): returns
    :func:`~formation_controller.qp2.solve_qp2`'s ``(u_x, u_y, status)``."""
    constraints = [(0.0, 0.0, 0.0) for _ in range(0)]
    for m in range(len(rows)):
        nb = rows[m]
        qx, qy = projection_xy(nb[0], nb[1], nb[2], ell)
        dx = px - qx
        dy = py - qy
        reach = nb[5] + margin + 2.0 * ell
        h = dx * dx + dy * dy - reach * reach
        constraints.append((2.0 * dx, 2.0 * dy, -0.5 * gamma * (h * h * h)))
    return solve_qp2(ux, uy, constraints)


@kernel
def repulsion_input(x, y, rows, k_r, d0):
    """The ``potential_field`` repulsion on the P0 ``(x, y)`` from every neighbour of
    ``rows`` (:func:`neighbour_rows`) closer than ``d_0``: with the clearance
    ``s = d - a_ij`` and ``s_0 = d_0 - a_ij``, ``k_r (1/s - 1/s_0) / s^2`` along
    ``(q_i - q_j) / d`` (Khatib's FIRAS on the clearance, unbounded at contact), zero
    from ``d_0`` on (the switch). Returns ``(r_x, r_y)``."""
    rx = 0.0
    ry = 0.0
    for m in range(len(rows)):
        nb = rows[m]
        dx = x - nb[0]
        dy = y - nb[1]
        d = math.sqrt(dx * dx + dy * dy)
        if d >= d0 or d == 0.0:
            continue
        # Inside a_ij the clearance is taken as a small positive number: the robot
        # is pushed out at the largest speed the limit leaves.
        s = max(d - nb[5], 1e-3)
        s0 = d0 - nb[5]
        scale = k_r * (1.0 / s - 1.0 / s0) / (s * s * d)
        rx += scale * dx
        ry += scale * dy
    return rx, ry


@kernel
def baseline_velocity(kind, state, ref, off_x, off_y, gains, rows):
    """``(v, w, status)`` of :meth:`BaselineController.velocity`: the set point
    [m/s, rad/s], and :data:`~formation_controller.qp2.QP_INFEASIBLE` where the
    barrier QP had no solution (the robot stops), else 0.

    ``kind`` is :data:`BARRIER_QP` or :data:`POTENTIAL_FIELD`; ``state`` the robot's
    ``(x, y, phi, v, w)`` (``v``, ``w`` unused); ``ref`` the reference tuple
    (:data:`~formation_common.values.REFERENCE_FIELDS`); ``(off_x, off_y)`` is
    ``l_i``; ``gains`` the tuple of :data:`GAINS_FIELDS`; ``rows`` the neighbours
    heard, ``(x, y, phi, v, w, a, b)`` each, in ascending id order.
    """
    x = state[0]
    y = state[1]
    phi = state[2]
    k_p, ell, largest, gamma, margin, k_r, d0 = gains
    ux, uy = nominal_input(x, y, phi, ref, off_x, off_y, k_p, ell)
    status = QP_SOLVED
    if kind == BARRIER_QP:
        ux, uy = limit_norm(ux, uy, largest)
        px, py = projection_xy(x, y, phi, ell)
        ux, uy, status = barrier_input(px, py, ux, uy, rows, ell, gamma, margin)
    else:
        rx, ry = repulsion_input(x, y, rows, k_r, d0)
        ux, uy = limit_norm(ux + rx, uy + ry, largest)
    # Scaling the filtered input down keeps every half-constraint whose h >= 0.
    ux, uy = limit_norm(ux, uy, largest)
    v, w = unicycle_command(phi, ux, uy, ell)
    return v, w, status


@kernel
def baseline_phase1(kind, state, ref, off_x, off_y, gains, rows, phi_e_prev, has_prev):
    """The numbers of :meth:`BaselineController.phase1`: :func:`baseline_velocity`'s
    (same arguments) and the errors to the reference; ``phi_e_prev`` is the previous
    instant's ``phi_e``, read only if ``has_prev``.

    Returns
    -------
    tuple
        ``(v, w, status, omega_x, omega_y, phi_e, goal)``: the set point and status of
        :func:`baseline_velocity`; the position error ``q_i - q_od - l_i``; the
        heading error to ``phi_od``, continuous from ``phi_e_prev``; and
        ``|omega|^2 / 2``.
    """
    v, w, status = baseline_velocity(kind, state, ref, off_x, off_y, gains, rows)
    ex = state[0] - ref[_X] - off_x
    ey = state[1] - ref[_Y] - off_y
    raw = wrap_angle(state[2] - ref[_PHI])
    phi_e = phi_e_prev + wrap_angle(raw - phi_e_prev) if has_prev else raw
    return v, w, status, ex, ey, phi_e, 0.5 * (ex * ex + ey * ey)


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
        self._code = BASELINE_KINDS[self._kind]
        self._gains = gains_tuple(gains)

    def _arguments(self, state, ref, neighbours):
        """The arguments of :func:`baseline_velocity`."""
        return (self._code, (state.x, state.y, state.phi, state.v, state.w),
                reference_tuple(ref), self.offset[0], self.offset[1], self._gains,
                neighbour_rows(neighbours))

    def velocity(self, state, ref, neighbours):
        """The set point ``(v, w)`` [m/s, rad/s] from the robot's state, the reference
        and the neighbours it hears (:class:`~formation_controller.law.NeighbourState`;
        :func:`baseline_velocity`)."""
        v, w, status = baseline_velocity(*self._arguments(state, ref, neighbours))
        self.infeasible = status == QP_INFEASIBLE
        return v, w

    def phase1(self, state, ref, neighbours):
        """The set point, as phase-1 terms: ``alpha_v`` is ``v``; ``alpha_phi`` the
        reference heading, ``phi_e`` the heading error to it; ``Omega`` the position
        error (:func:`baseline_phase1`). Returns a
        :class:`~formation_controller.law.LocalTerms` whose ``pairs`` are empty (the
        baseline needs no neighbour terms in phase 2)."""
        v, w, status, ex, ey, phi_e, goal = baseline_phase1(
            *self._arguments(state, ref, neighbours),
            0.0 if self.phi_e is None else self.phi_e, self.phi_e is not None)
        self.infeasible = status == QP_INFEASIBLE
        self.phi_e = phi_e
        shared = SharedTerms(id=self.robot_id, omega=(ex, ey), omega_dot=(0.0, 0.0),
                             alpha_phi=ref.phi, alpha_v=v, alpha_v_dot=0.0,
                             phi_e_a_omega=(0.0, 0.0))
        self._w = w
        return LocalTerms(shared=shared, state=state, phi_e=phi_e, a_grad=(0.0,) * 4,
                          a_hess=((0.0,) * 4,) * 4, alpha_phi_dot=0.0, beta_sum=0.0,
                          goal=goal, pairs=(), ref=ref)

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
