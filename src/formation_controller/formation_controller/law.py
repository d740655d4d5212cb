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
simulation exactly.
"""

import math
from dataclasses import dataclass

from formation_common.values import RobotState, SharedTerms
from formation_controller.bump import Bump
from formation_controller.heading import heading_terms, sinc_terms, wrap_angle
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
    cphi = math.cos(state.phi)
    sphi = math.sin(state.phi)
    vix = state.v * cphi
    viy = state.v * sphi
    ex = state.x - ref.x - offset[0]
    ey = state.y - ref.y - offset[1]
    om_x, om_y = ex, ey
    od_x = vix - ref.vx
    od_y = viy - ref.vy
    beta_sum = 0.0
    pairs = []
    for nb in neighbours:
        dx = state.x - nb.x
        dy = state.y - nb.y
        cj = math.cos(nb.phi)
        sj = math.sin(nb.phi)
        dvx = vix - nb.v * cj
        dvy = viy - nb.v * sj
        try:
            beta, b1, b2, b3 = bump.beta(0.5 * (dx * dx + dy * dy), 0.5 * nb.a * nb.a, 0.5 * nb.b * nb.b)
        except ArithmeticError as err:
            raise type(err)(f'robot {robot_id} and robot {nb.id}: {err}') from None
        beta_sum += beta
        om_x += b1 * dx
        om_y += b1 * dy
        # J_ij q_ij_dot with J_ij = beta' I + beta'' q_ij q_ij^T
        proj = b2 * (dx * dvx + dy * dvy)
        od_x += b1 * dvx + proj * dx
        od_y += b1 * dvy + proj * dy
        pairs.append(_Pair(nb.id, dx, dy, dvx, dvy, beta, b1, b2, b3, cj, sj, nb.w))

    big_a, grad_a, hess_a, big_v, grad_v = heading_terms(om_x, om_y, ref.phi, ref.u, gains.k0)
    raw = wrap_angle(state.phi - big_a)
    phi_e = raw if phi_e_prev is None else phi_e_prev + wrap_angle(raw - phi_e_prev)
    zdot = (od_x, od_y, ref.phi_dot, ref.u_dot)
    alpha_v_dot = sum(grad_v[n] * zdot[n] for n in range(4))
    alpha_phi_dot = sum(grad_a[n] * zdot[n] for n in range(4))
    shared = SharedTerms(
        id=robot_id, omega=(om_x, om_y), omega_dot=(od_x, od_y),
        alpha_phi=big_a, alpha_v=big_v, alpha_v_dot=alpha_v_dot,
        phi_e_a_omega=(phi_e * grad_a[0], phi_e * grad_a[1]))
    return LocalTerms(
        shared=shared, state=state, phi_e=phi_e, a_grad=grad_a, a_hess=hess_a,
        alpha_phi_dot=alpha_phi_dot, beta_sum=beta_sum, goal=0.5 * (ex * ex + ey * ey),
        pairs=tuple(pairs), ref=ref)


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
    st = local.state
    ref = local.ref
    sh = local.shared
    cphi = math.cos(st.phi)
    sphi = math.sin(st.phi)
    av = sh.alpha_v
    avd = sh.alpha_v_dot
    phi_e = local.phi_e
    a_ox, a_oy, a_ph, a_u = local.a_grad
    om_x, om_y = sh.omega
    od_x, od_y = sh.omega_dot

    # nu_k = [cos phi_k, sin phi_k] alpha_v_k and its time derivative.
    nu_x = cphi * av
    nu_y = sphi * av
    nud_x = -sphi * st.w * av + cphi * avd
    nud_y = cphi * st.w * av + sphi * avd

    # S = nu_i - q_od_dot + sum_j J_ij (nu_i - nu_j), and dS/dt.
    s_x = nu_x - ref.vx
    s_y = nu_y - ref.vy
    sd_x = nud_x - ref.ax
    sd_y = nud_y - ref.ay
    # kappa = Omega - phi_e A_Omega - sum_j J_ij (phi_e A_Omega - phi_e_j A_Omega_j)
    pe_ax = phi_e * a_ox
    pe_ay = phi_e * a_oy
    k_x = om_x - pe_ax
    k_y = om_y - pe_ay
    for pr, nb in zip(local.pairs, neighbour_terms):
        avj = nb.alpha_v
        dnu_x = nu_x - pr.cos_j * avj
        dnu_y = nu_y - pr.sin_j * avj
        dnud_x = nud_x - (-pr.sin_j * pr.w_j * avj + pr.cos_j * nb.alpha_v_dot)
        dnud_y = nud_y - (pr.cos_j * pr.w_j * avj + pr.sin_j * nb.alpha_v_dot)
        qdn = pr.dx * dnu_x + pr.dy * dnu_y
        s_x += pr.b1 * dnu_x + pr.b2 * qdn * pr.dx
        s_y += pr.b1 * dnu_y + pr.b2 * qdn * pr.dy
        # d/dt J_ij = beta'' xdot I + beta''' xdot q q^T + beta'' (qdot q^T + q qdot^T),
        # xdot = q . qdot
        xdot = pr.dx * pr.dvx + pr.dy * pr.dvy
        qdnd = pr.dx * dnud_x + pr.dy * dnud_y
        qddn = pr.dvx * dnu_x + pr.dvy * dnu_y
        sd_x += (pr.b2 * xdot * dnu_x + pr.b3 * xdot * qdn * pr.dx
                 + pr.b2 * (pr.dvx * qdn + pr.dx * qddn)
                 + pr.b1 * dnud_x + pr.b2 * qdnd * pr.dx)
        sd_y += (pr.b2 * xdot * dnu_y + pr.b3 * xdot * qdn * pr.dy
                 + pr.b2 * (pr.dvy * qdn + pr.dy * qddn)
                 + pr.b1 * dnud_y + pr.b2 * qdnd * pr.dy)
        gx = pe_ax - nb.phi_e_a_omega[0]
        gy = pe_ay - nb.phi_e_a_omega[1]
        qg = pr.dx * gx + pr.dy * gy
        k_x -= pr.b1 * gx + pr.b2 * qg * pr.dx
        k_y -= pr.b1 * gy + pr.b2 * qg * pr.dy

    # Delta1 / phi_e = ((R(phi_e) - I) / phi_e) [cos alpha_phi, sin alpha_phi] alpha_v
    sx, cx, dsx, dcx = sinc_terms(phi_e)
    ca = math.cos(sh.alpha_phi)
    sa = math.sin(sh.alpha_phi)
    g_x = (cx * ca - sx * sa) * av
    g_y = (sx * ca + cx * sa) * av
    phi_e_dot = st.w - local.alpha_phi_dot
    apd = local.alpha_phi_dot
    gd_x = ((dcx * ca - dsx * sa) * phi_e_dot * av + (-cx * sa - sx * ca) * apd * av
            + (cx * ca - sx * sa) * avd)
    gd_y = ((dsx * ca + dcx * sa) * phi_e_dot * av + (-sx * sa + cx * ca) * apd * av
            + (sx * ca + cx * sa) * avd)

    k_phi = gains.k_phi
    alpha_w = (-k_phi * phi_e - (om_x * g_x + om_y * g_y)
               + a_ox * s_x + a_oy * s_y + a_ph * ref.phi_dot + a_u * ref.u_dot)
    zdot = (od_x, od_y, ref.phi_dot, ref.u_dot)
    hz = [sum(local.a_hess[m][n] * zdot[n] for n in range(4)) for m in range(4)]
    alpha_w_dot = (-k_phi * phi_e_dot
                   - (od_x * g_x + od_y * g_y) - (om_x * gd_x + om_y * gd_y)
                   + hz[0] * s_x + hz[1] * s_y + a_ox * sd_x + a_oy * sd_y
                   + hz[2] * ref.phi_dot + a_ph * ref.phi_ddot
                   + hz[3] * ref.u_dot + a_u * ref.u_ddot)

    return KinematicCommand(alpha_v=av, alpha_w=alpha_w, alpha_v_dot=avd,
                            alpha_w_dot=alpha_w_dot, kappa=(k_x, k_y), phi_e=phi_e)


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
    """Robot ``i``'s share of phi_II (37) that needs no true parameter:
    ``gamma_i + beta_i / 2 + phi_e_i^2 / 2``."""
    return local.goal + 0.5 * local.beta_sum + 0.5 * local.phi_e ** 2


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
