"""The formation-tracking control law of K. D. Do, per robot, in two phases.

Everything robot ``i`` computes at one control instant (section 4 of
``design/control_law.md``) needs, from each neighbour ``j`` it hears, first ``j``'s
state, and then quantities that ``j`` can only compute once it has heard ITS
neighbours (``alpha_v_j``, ``alpha_v_dot_j``, ``phi_e_j A_Omega_j``). So one period
has two phases, in the centralized simulation and in the distributed nodes alike:

1. :func:`local_terms` from the robot's own state, the reference and its neighbours'
   states: ``Omega``, ``Omega_dot``, ``alpha_phi``, ``alpha_v``, ``alpha_v_dot``,
   ``phi_e``. Its :class:`SharedTerms` go to the neighbours.
2. :func:`kinematic_command` from those terms and the neighbours' :class:`SharedTerms`:
   ``alpha_w``, its exact time derivative and ``kappa``, which with ``alpha_v``,
   ``alpha_v_dot`` and ``phi_e`` make the :class:`KinematicCommand`; then the wheel
   torques (38) and the adaptive update of Theta_hat
   (:func:`formation_loops.torque_law.torque_law`), either here, once per period
   (:func:`control`, the single-rate law), or beside the robot every integration
   substep (:mod:`formation_loops.torque_loop`).

All arithmetic is scalar ``math`` on floats, with neighbours summed in the order
given (ascending id by convention): the same inputs give the same bits in any
process, which is what lets the distributed lockstep run reproduce the centralized
simulation exactly. The arithmetic itself is in kernels
(:mod:`formation_controller.law_terms`), which the fast study engine runs compiled;
this module gives them the project's values.
"""

import math
from dataclasses import dataclass

from formation_common.values import RobotState, SharedTerms, reference_tuple
from formation_controller.bump import Bump, SafetyRadiusViolation, beta_violation
from formation_controller.law_terms import kinematic_terms, lyapunov_share, phase1_terms
from formation_loops.torque_law import KinematicCommand, torque_law


class LawError(ValueError):
    """Invalid controller configuration or mismatched inputs."""


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the law.

    Attributes
    ----------
    k0 : float
        Position gain, ``0 < k0 < 1 / (2 u_od_max)`` (26).
    k_phi : float
        Heading gain ``k_i`` of (33), > 0.
    L_diag : tuple of float
        Diagonal of ``L_i`` in (38), both > 0.
    gamma_diag : tuple of float
        Diagonal of the adaptation gain ``Gamma_i``, 6 entries > 0.
    p : int
        Bump function order, >= 3.
    """

    k0: float
    k_phi: float
    L_diag: tuple
    gamma_diag: tuple
    p: int

    def __post_init__(self):
        for name in ('k0', 'k_phi'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise LawError(f'{name} must be a finite number > 0, got {value!r}')
        for name, size in (('L_diag', 2), ('gamma_diag', 6)):
            value = tuple(getattr(self, name))
            if len(value) != size or not all(
                    isinstance(g, (int, float)) and math.isfinite(g) and g > 0 for g in value):
                raise LawError(f'{name} must be {size} finite numbers > 0, got {value!r}')
            object.__setattr__(self, name, tuple(float(g) for g in value))
        if isinstance(self.p, bool) or not isinstance(self.p, int) or self.p < 3:
            raise LawError(f'p must be an integer >= 3, got {self.p!r}')


@dataclass(frozen=True)
class NeighbourState:
    """What robot ``i`` hears of neighbour ``j`` in phase 1.

    ``a`` and ``b`` are the pair constants ``a_ij``, ``b_ij`` [m], which both
    robots of the pair must use identically.
    """

    id: int
    x: float
    y: float
    phi: float
    v: float
    w: float
    a: float
    b: float


@dataclass(frozen=True)
class _Pair:
    id: int
    dx: float         # q_ij
    dy: float
    dvx: float        # d q_ij / dt
    dvy: float
    beta: float
    b1: float         # beta', beta'', beta''' in x = |q_ij|^2 / 2
    b2: float
    b3: float
    cos_j: float
    sin_j: float
    w_j: float


@dataclass(frozen=True)
class LocalTerms:
    """Phase-1 result of robot ``i``: its shared terms plus what phase 2 reuses."""

    shared: SharedTerms
    state: RobotState
    phi_e: float
    a_grad: tuple     # dA/d(Omega_x, Omega_y, phi_od, u_od)
    a_hess: tuple     # 4x4, same order, row-major tuple of tuples
    alpha_phi_dot: float
    beta_sum: float   # sum_j beta_ij over the neighbours heard
    goal: float       # gamma_i = |q_i - q_id|^2 / 2
    pairs: tuple
    ref: object


@dataclass(frozen=True)
class ControlOutput:
    """Phase-2 result: the wheel torques and everything worth logging.

    Attributes
    ----------
    tau_right, tau_left : float
        Wheel torques [N m]; the right wheel is wheel 1, speed ``(v + b w) / r``.
    theta_hat_dot : tuple of float
        ``Gamma Phi^T varpi_e`` (38).
    alpha_w, alpha_w_dot : float
    kappa : tuple of float
    varpi_e : tuple of float
        ``(v - alpha_v, w - alpha_w)``.
    """

    tau_right: float
    tau_left: float
    theta_hat_dot: tuple
    alpha_w: float
    alpha_w_dot: float
    kappa: tuple
    varpi_e: tuple


def shared_tuple(terms):
    """``terms`` (:class:`~formation_common.values.SharedTerms`) as a row of :data:`SHARED_FIELDS`."""
    return (*terms.omega, *terms.omega_dot, terms.alpha_phi, terms.alpha_v, terms.alpha_v_dot,
            *terms.phi_e_a_omega)


def shared_terms(robot_id, row):
    """The :class:`~formation_common.values.SharedTerms` of ``robot_id`` from a row of
    :data:`SHARED_FIELDS`."""
    return SharedTerms(id=robot_id, omega=(row[0], row[1]), omega_dot=(row[2], row[3]),
                       alpha_phi=row[4], alpha_v=row[5], alpha_v_dot=row[6],
                       phi_e_a_omega=(row[7], row[8]))


def pair_tuple(pair):
    """A ``_Pair`` as a row of :data:`PAIR_FIELDS`."""
    return (pair.dx, pair.dy, pair.dvx, pair.dvy, pair.beta, pair.b1, pair.b2, pair.b3,
            pair.cos_j, pair.sin_j, pair.w_j)


def local_terms(robot_id, offset, gains, bump, state, ref, neighbours, phi_e_prev):
    """Phase 1 of one control instant of robot ``i``.

    Parameters
    ----------
    robot_id : int
    offset : tuple of float
        ``l_i`` [m]: the robot's slot relative to the common reference.
    gains : ControllerGains
    bump : Bump
        Bump function of order ``gains.p``.
    state : RobotState
        The robot's own state.
    ref : reference_generator.trajectories.ReferenceSample
        The common reference at this instant.
    neighbours : sequence of NeighbourState
        Every robot heard, in ascending id order.
    phi_e_prev : float or None
        ``phi_e`` of the previous instant, None at the start: ``phi_e`` is wrapped
        once, then follows by continuity (a wrap inside the law would be a switch).

    Returns
    -------
    LocalTerms

    Raises
    ------
    SafetyRadiusViolation
        If a neighbour is within ``a_ij``.
    """
    rows = [(nb.x, nb.y, nb.phi, nb.v, nb.w, nb.a, nb.b) for nb in neighbours]
    (inside, shared, phi_e, grad_a, hess_a, alpha_phi_dot, beta_sum, goal,
     pairs) = phase1_terms((state.x, state.y, state.phi, state.v, state.w), reference_tuple(ref),
                           offset[0], offset[1], gains.k0, bump.p, bump.coefficients, bump.scale,
                           rows, 0.0 if phi_e_prev is None else phi_e_prev, phi_e_prev is not None)
    if inside >= 0:
        nb = neighbours[inside]
        dx, dy = state.x - nb.x, state.y - nb.y
        raise SafetyRadiusViolation(
            f'robot {robot_id} and robot {nb.id}: '
            f'{beta_violation(0.5 * (dx * dx + dy * dy), 0.5 * nb.a * nb.a)}')
    return LocalTerms(
        shared=shared_terms(robot_id, shared), state=state, phi_e=phi_e, a_grad=grad_a,
        a_hess=hess_a, alpha_phi_dot=alpha_phi_dot, beta_sum=beta_sum, goal=goal,
        pairs=tuple(_Pair(nb.id, *pair) for nb, pair in zip(neighbours, pairs)), ref=ref)


def kinematic_command(local, neighbour_terms, gains):
    """Phase 2, the network-rate part: ``alpha_w`` (33), its exact derivative and ``kappa``.

    Parameters
    ----------
    local : LocalTerms
        This robot's phase-1 result.
    neighbour_terms : sequence of SharedTerms
        The phase-1 terms of the neighbours of ``local``, same robots, same order.
    gains : ControllerGains

    Returns
    -------
    KinematicCommand
        What the torque law (38) tracks: ``alpha_v, alpha_w``, their exact time
        derivatives, ``kappa`` and ``phi_e``, all holding for the instant of ``local``.

    Raises
    ------
    LawError
        If ``neighbour_terms`` are not those of the phase-1 neighbours.
    """
    if tuple(n.id for n in neighbour_terms) != tuple(p.id for p in local.pairs):
        raise LawError(
            f'robot {local.shared.id}: phase-2 terms from {[n.id for n in neighbour_terms]} '
            f'do not match the phase-1 neighbours {[p.id for p in local.pairs]}')
    sh = local.shared
    values = kinematic_terms(
        (local.state.phi, local.state.w), reference_tuple(local.ref), shared_tuple(sh),
        local.phi_e, local.a_grad, local.a_hess, local.alpha_phi_dot,
        [pair_tuple(pr) for pr in local.pairs], [shared_tuple(nb) for nb in neighbour_terms],
        gains.k_phi)
    return KinematicCommand(alpha_v=values[0], alpha_w=values[1], alpha_v_dot=values[2],
                            alpha_w_dot=values[3], kappa=(values[4], values[5]),
                            phi_e=values[6])


def control(local, neighbour_terms, gains, wheel_radius, half_axle, theta_hat):
    """Phase 2 of the single-rate law: :func:`kinematic_command`, then the torques and
    update (38) from the same instant's state.

    Parameters
    ----------
    local : LocalTerms
        This robot's phase-1 result.
    neighbour_terms : sequence of SharedTerms
        The phase-1 terms of the neighbours of ``local``, same robots, same order.
    gains : ControllerGains
    wheel_radius, half_axle : float
        ``r`` and ``b`` [m]: the dimensions the controller knows (Assumption 1.3).
    theta_hat : sequence of float
        The current estimate Theta_hat (6 entries).

    Returns
    -------
    ControlOutput

    Raises
    ------
    LawError
        If ``neighbour_terms`` are not those of the phase-1 neighbours.
    """
    command = kinematic_command(local, neighbour_terms, gains)
    st = local.state
    out = torque_law(st.v, st.w, st.phi, command, gains.L_diag, gains.gamma_diag,
                     wheel_radius, half_axle, theta_hat)
    return ControlOutput(
        tau_right=out.tau_right, tau_left=out.tau_left, theta_hat_dot=out.theta_hat_dot,
        alpha_w=command.alpha_w, alpha_w_dot=command.alpha_w_dot, kappa=command.kappa,
        varpi_e=out.varpi_e)


def known_lyapunov_share(local):
    """Robot ``i``'s share of phi_II (37) that needs no true parameter
    (:func:`lyapunov_share`)."""
    return lyapunov_share(local.goal, local.beta_sum, local.phi_e)


class RobotController:
    """One robot's controller: the two phases plus the state they carry over.

    The state is ``phi_e`` of the previous instant (continuity of the heading
    error) and the estimate Theta_hat, advanced by forward Euler over each control
    period, as a sampled controller does.

    Parameters
    ----------
    robot_id : int
    offset : tuple of float
        ``l_i`` [m].
    gains : ControllerGains
    wheel_radius, half_axle : float
        ``r`` and ``b`` [m].
    theta_hat0 : sequence of float
        Initial estimate (6 entries).
    """

    def __init__(self, robot_id, offset, gains, wheel_radius, half_axle, theta_hat0):
        theta_hat0 = tuple(float(v) for v in theta_hat0)
        if len(theta_hat0) != 6 or not all(math.isfinite(v) for v in theta_hat0):
            raise LawError(f'theta_hat0 must be 6 finite numbers, got {theta_hat0!r}')
        for name, value in (('wheel_radius', wheel_radius), ('half_axle', half_axle)):
            if not (math.isfinite(value) and value > 0):
                raise LawError(f'{name} must be finite and > 0, got {value!r}')
        self.robot_id = robot_id
        self.offset = (float(offset[0]), float(offset[1]))
        self.gains = gains
        self.wheel_radius = wheel_radius
        self.half_axle = half_axle
        self.theta_hat = theta_hat0
        self.phi_e = None
        self._bump = Bump(gains.p)

    def phase1(self, state, ref, neighbours):
        """Run :func:`local_terms` and keep ``phi_e`` for continuity.

        Returns
        -------
        LocalTerms
        """
        local = local_terms(self.robot_id, self.offset, self.gains, self._bump,
                            state, ref, neighbours, self.phi_e)
        self.phi_e = local.phi_e
        return local

    def phase2(self, local, neighbour_terms, dt):
        """Run :func:`control` with the current estimate, then advance it by ``dt``.

        Returns
        -------
        tuple
            ``(ControlOutput, theta_hat)``: the output and the estimate it used.
        """
        out = control(local, neighbour_terms, self.gains, self.wheel_radius,
                      self.half_axle, self.theta_hat)
        used = self.theta_hat
        self.theta_hat = tuple(th + dt * d for th, d in zip(used, out.theta_hat_dot))
        return out, used

    def kinematic(self, local, neighbour_terms):
        """Run :func:`kinematic_command`: phase 2 when the torque law runs beside the
        robot (the estimate then lives there, and is left as it is here).

        Returns
        -------
        KinematicCommand
        """
        return kinematic_command(local, neighbour_terms, self.gains)
