"""The arithmetic of the law's two phases, as kernels (:mod:`formation_loops.kernel`).

:func:`phase1_terms` and :func:`kinematic_terms` are what
:func:`formation_controller.law.local_terms` and
:func:`formation_controller.law.kinematic_command` compute, on tuples and rows of
floats: the controller node and the reference engine call them through those
functions, the fast study engine (:mod:`formation_lab.fast_periods`) compiled on its
arrays. All arithmetic is scalar ``math`` on floats, neighbours summed in the order
given (ascending id by convention): the same inputs give the same bits.
"""

import math

from formation_loops.kernel import kernel
from formation_controller.bump import beta_terms
from formation_controller.heading import heading_terms, sinc_terms, wrap_angle

#: The phase-1 terms a robot shares, as a kernel's row: the fields of
#: :class:`~formation_common.values.SharedTerms` after ``id``, flattened.
SHARED_FIELDS = ('omega_x', 'omega_y', 'omega_dot_x', 'omega_dot_y', 'alpha_phi', 'alpha_v',
                 'alpha_v_dot', 'phi_e_a_omega_x', 'phi_e_a_omega_y')
#: One neighbour's pair terms, as a kernel's row: the fields of ``_Pair`` after ``id``.
PAIR_FIELDS = ('dx', 'dy', 'dvx', 'dvy', 'beta', 'b1', 'b2', 'b3', 'cos_j', 'sin_j', 'w_j')
_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_ZERO9 = (0.0,) * 9
_ZERO44 = (_ZERO4,) * 4



@kernel
def phase1_terms(state, ref, off_x, off_y, k0, p, q, k, rows, phi_e_prev, has_prev):
    """The arithmetic of :func:`local_terms`.

    Parameters
    ----------
    state : tuple
        ``(x, y, phi, v, w)``.
    ref : tuple
        The reference (:data:`formation_common.values.REFERENCE_FIELDS`).
    off_x, off_y : float
        ``l_i``.
    k0 : float
    p, q, k : int, sequence, float
        The bump's order, coefficients and scale (:class:`~formation_controller.bump.Bump`).
    rows : sequence of rows
        ``(x, y, phi, v, w, a_ij, b_ij)`` of every neighbour, in ascending id order.
    phi_e_prev : float
        ``phi_e`` of the previous instant, read only if ``has_prev``.

    Returns
    -------
    tuple
        ``(inside, shared, phi_e, grad_A, hess_A, alpha_phi_dot, beta_sum, goal,
        pairs)``: ``inside`` the index of the first neighbour within ``a_ij`` (the
        rest is then not to be used), else -1; ``shared`` the 9 numbers of
        :data:`SHARED_FIELDS`; ``pairs`` one row of :data:`PAIR_FIELDS` per neighbour.
    """
    x, y, phi, v, w = state
    cphi = math.cos(phi)
    sphi = math.sin(phi)
    vix = v * cphi
    viy = v * sphi
    ex = x - ref[0] - off_x
    ey = y - ref[1] - off_y
    om_x, om_y = ex, ey
    od_x = vix - ref[2]
    od_y = viy - ref[3]
    beta_sum = 0.0
    pairs = []
    for m in range(len(rows)):
        nb = rows[m]
        dx = x - nb[0]
        dy = y - nb[1]
        cj = math.cos(nb[2])
        sj = math.sin(nb[2])
        dvx = vix - nb[3] * cj
        dvy = viy - nb[3] * sj
        inside, beta, b1, b2, b3 = beta_terms(0.5 * (dx * dx + dy * dy), 0.5 * nb[5] * nb[5],
                                              0.5 * nb[6] * nb[6], p, q, k)
        if inside:
            return m, _ZERO9, 0.0, _ZERO4, _ZERO44, 0.0, 0.0, 0.0, pairs
        beta_sum += beta
        om_x += b1 * dx
        om_y += b1 * dy
        # J_ij q_ij_dot with J_ij = beta' I + beta'' q_ij q_ij^T
        proj = b2 * (dx * dvx + dy * dvy)
        od_x += b1 * dvx + proj * dx
        od_y += b1 * dvy + proj * dy
        pairs.append((dx, dy, dvx, dvy, beta, b1, b2, b3, cj, sj, nb[4]))

    big_a, grad_a, hess_a, big_v, grad_v = heading_terms(om_x, om_y, ref[8], ref[11], k0)
    raw = wrap_angle(phi - big_a)
    phi_e = phi_e_prev + wrap_angle(raw - phi_e_prev) if has_prev else raw
    zdot = (od_x, od_y, ref[9], ref[12])
    alpha_v_dot = 0.0
    alpha_phi_dot = 0.0
    for n in range(4):
        alpha_v_dot += grad_v[n] * zdot[n]
    for n in range(4):
        alpha_phi_dot += grad_a[n] * zdot[n]
    shared = (om_x, om_y, od_x, od_y, big_a, big_v, alpha_v_dot,
              phi_e * grad_a[0], phi_e * grad_a[1])
    return (-1, shared, phi_e, grad_a, hess_a, alpha_phi_dot, beta_sum,
            0.5 * (ex * ex + ey * ey), pairs)


@kernel
def kinematic_terms(own, ref, shared, phi_e, a_grad, a_hess, alpha_phi_dot, pairs, terms, k_phi):
    """The arithmetic of :func:`kinematic_command`.

    ``own`` is the robot's ``(phi, w)``; ``ref`` the reference
    (:data:`formation_common.values.REFERENCE_FIELDS`); ``shared``, ``phi_e``,
    ``a_grad``, ``a_hess``, ``alpha_phi_dot`` and ``pairs`` its phase-1 result
    (:func:`phase1_terms`); ``terms`` one row of :data:`SHARED_FIELDS` per
    neighbour, in the order of ``pairs``. Returns ``(alpha_v, alpha_w, alpha_v_dot,
    alpha_w_dot, kappa_x, kappa_y, phi_e)``, the fields of
    :class:`~formation_loops.torque_law.KinematicCommand`.
    """
    phi, w = own
    cphi = math.cos(phi)
    sphi = math.sin(phi)
    av = shared[5]
    avd = shared[6]
    a_ox, a_oy, a_ph, a_u = a_grad
    om_x = shared[0]
    om_y = shared[1]
    od_x = shared[2]
    od_y = shared[3]

    # nu_k = [cos phi_k, sin phi_k] alpha_v_k and its time derivative.
    nu_x = cphi * av
    nu_y = sphi * av
    nud_x = -sphi * w * av + cphi * avd
    nud_y = cphi * w * av + sphi * avd

    # S = nu_i - q_od_dot + sum_j J_ij (nu_i - nu_j), and dS/dt.
    s_x = nu_x - ref[2]
    s_y = nu_y - ref[3]
    sd_x = nud_x - ref[4]
    sd_y = nud_y - ref[5]
    # kappa = Omega - phi_e A_Omega - sum_j J_ij (phi_e A_Omega - phi_e_j A_Omega_j)
    pe_ax = phi_e * a_ox
    pe_ay = phi_e * a_oy
    k_x = om_x - pe_ax
    k_y = om_y - pe_ay
    for m in range(len(pairs)):
        pr = pairs[m]
        dx, dy, dvx, dvy, b1, b2, b3 = pr[0], pr[1], pr[2], pr[3], pr[5], pr[6], pr[7]
        cos_j, sin_j, w_j = pr[8], pr[9], pr[10]
        nb = terms[m]
        avj = nb[5]
        dnu_x = nu_x - cos_j * avj
        dnu_y = nu_y - sin_j * avj
        dnud_x = nud_x - (-sin_j * w_j * avj + cos_j * nb[6])
        dnud_y = nud_y - (cos_j * w_j * avj + sin_j * nb[6])
        qdn = dx * dnu_x + dy * dnu_y
        s_x += b1 * dnu_x + b2 * qdn * dx
        s_y += b1 * dnu_y + b2 * qdn * dy
        # d/dt J_ij = beta'' xdot I + beta''' xdot q q^T + beta'' (qdot q^T + q qdot^T),
        # xdot = q . qdot
        xdot = dx * dvx + dy * dvy
        qdnd = dx * dnud_x + dy * dnud_y
        qddn = dvx * dnu_x + dvy * dnu_y
        sd_x += (b2 * xdot * dnu_x + b3 * xdot * qdn * dx
                 + b2 * (dvx * qdn + dx * qddn)
                 + b1 * dnud_x + b2 * qdnd * dx)
        sd_y += (b2 * xdot * dnu_y + b3 * xdot * qdn * dy
                 + b2 * (dvy * qdn + dy * qddn)
                 + b1 * dnud_y + b2 * qdnd * dy)
        gx = pe_ax - nb[7]
        gy = pe_ay - nb[8]
        qg = dx * gx + dy * gy
        k_x -= b1 * gx + b2 * qg * dx
        k_y -= b1 * gy + b2 * qg * dy

    # Delta1 / phi_e = ((R(phi_e) - I) / phi_e) [cos alpha_phi, sin alpha_phi] alpha_v
    sx, cx, dsx, dcx = sinc_terms(phi_e)
    ca = math.cos(shared[4])
    sa = math.sin(shared[4])
    g_x = (cx * ca - sx * sa) * av
    g_y = (sx * ca + cx * sa) * av
    phi_e_dot = w - alpha_phi_dot
    apd = alpha_phi_dot
    gd_x = ((dcx * ca - dsx * sa) * phi_e_dot * av + (-cx * sa - sx * ca) * apd * av
            + (cx * ca - sx * sa) * avd)
    gd_y = ((dsx * ca + dcx * sa) * phi_e_dot * av + (-sx * sa + cx * ca) * apd * av
            + (sx * ca + cx * sa) * avd)

    alpha_w = (-k_phi * phi_e - (om_x * g_x + om_y * g_y)
               + a_ox * s_x + a_oy * s_y + a_ph * ref[9] + a_u * ref[12])
    zdot = (od_x, od_y, ref[9], ref[12])
    hz = (_dot4(a_hess[0], zdot), _dot4(a_hess[1], zdot), _dot4(a_hess[2], zdot),
          _dot4(a_hess[3], zdot))
    alpha_w_dot = (-k_phi * phi_e_dot
                   - (od_x * g_x + od_y * g_y) - (om_x * gd_x + om_y * gd_y)
                   + hz[0] * s_x + hz[1] * s_y + a_ox * sd_x + a_oy * sd_y
                   + hz[2] * ref[9] + a_ph * ref[10]
                   + hz[3] * ref[12] + a_u * ref[13])
    return av, alpha_w, avd, alpha_w_dot, k_x, k_y, phi_e


@kernel
def _dot4(row, z):
    """``sum_n row[n] z[n]``, in order from 0."""
    acc = 0.0
    for n in range(4):
        acc += row[n] * z[n]
    return acc


@kernel
def lyapunov_share(goal, beta_sum, phi_e):
    """``gamma_i + beta_i / 2 + phi_e_i^2 / 2``: robot ``i``'s share of phi_II (37)
    that needs no true parameter."""
    return goal + 0.5 * beta_sum + 0.5 * (phi_e * phi_e)
