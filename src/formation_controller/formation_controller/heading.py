"""The heading and speed commands of (28) and the smooth sinc terms of (33): the
scalar geometry the law is built from, with the derivatives it needs."""

import math

# Below this |phi_e| the series of sin(x)/x, (cos(x)-1)/x and their derivatives are
# used: the closed forms lose ~eps/x^2 relative accuracy, the series truncation
# error at 0.05 is ~1e-21.
_SERIES_BELOW = 0.05


def wrap_angle(angle):
    """Wrap an angle to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def heading_terms(omega_x, omega_y, phi_od, u_od, k0):
    """``A`` and ``V`` of (28), with the gradient and Hessian of ``A`` and gradient of ``V``.

    With ``P = [cos phi_od - k0 u psi(Omega_x), sin phi_od - k0 u psi(Omega_y)]``,
    (27) reads ``[cos A, sin A] V = u P``: ``A`` is the angle of ``P`` taken on the
    branch through ``phi_od`` (``Dn > 0`` by (26)), ``V = u |P|``.

    Parameters
    ----------
    omega_x, omega_y : float
        ``Omega_i``.
    phi_od, u_od : float
        Reference heading [rad] and speed [m/s].
    k0 : float
        Position gain.

    Returns
    -------
    tuple
        ``(A, grad_A, hess_A, V, grad_V)`` with derivatives in the variable order
        ``(Omega_x, Omega_y, phi_od, u_od)``; ``hess_A`` is a 4x4 tuple of tuples.
    """
    tx = math.tanh(omega_x)
    ty = math.tanh(omega_y)
    dtx = 1.0 - tx * tx
    dty = 1.0 - ty * ty
    c = math.cos(phi_od)
    s = math.sin(phi_od)
    ku = k0 * u_od
    px = c - ku * tx
    py = s - ku * ty
    # P rotated by -phi_od: numerator and denominator of the arctan in (28).
    dn = c * px + s * py
    nn = c * py - s * px
    rho2 = px * px + py * py
    rho = math.sqrt(rho2)
    big_a = phi_od + math.atan2(nn, dn)
    big_v = u_od * rho

    gx = (-ku * dtx, 0.0, -s, -k0 * tx)   # dPx/dz
    gy = (0.0, -ku * dty, c, -k0 * ty)    # dPy/dz
    ax = -py / rho2                       # dA/dPx
    ay = px / rho2                        # dA/dPy
    grad_a = tuple(ax * gx[n] + ay * gy[n] for n in range(4))
    grad_v = tuple(u_od * (px * gx[n] + py * gy[n]) / rho for n in range(4))
    grad_v = grad_v[:3] + (grad_v[3] + rho,)

    rho4 = rho2 * rho2
    axx = 2.0 * px * py / rho4
    ayy = -axx
    axy = (py * py - px * px) / rho4
    # Second derivatives of Px, Py: only these entries are non-zero.
    ddtx = -2.0 * tx * dtx
    ddty = -2.0 * ty * dty
    hx = {(0, 0): -ku * ddtx, (0, 3): -k0 * dtx, (2, 2): -c}
    hy = {(1, 1): -ku * ddty, (1, 3): -k0 * dty, (2, 2): -s}
    hess = [[0.0] * 4 for _ in range(4)]
    for m in range(4):
        for n in range(m, 4):
            value = (axx * gx[m] * gx[n] + axy * (gx[m] * gy[n] + gy[m] * gx[n])
                     + ayy * gy[m] * gy[n]
                     + ax * hx.get((m, n), 0.0) + ay * hy.get((m, n), 0.0))
            hess[m][n] = value
            hess[n][m] = value
    return big_a, grad_a, tuple(tuple(row) for row in hess), big_v, grad_v


def sinc_terms(x):
    """``sin(x)/x``, ``(cos(x)-1)/x`` and their derivatives, smooth through 0.

    Returns
    -------
    tuple of float
        ``(S, C, dS/dx, dC/dx)``.
    """
    if abs(x) < _SERIES_BELOW:
        x2 = x * x
        sx = 1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0)))
        cx = -x / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0))))
        dsx = -x / 3.0 * (1.0 - x2 / 10.0 * (1.0 - x2 / 28.0 * (1.0 - x2 / 54.0)))
        dcx = -0.5 * (1.0 - x2 / 4.0 * (1.0 - x2 / 18.0 * (1.0 - x2 / 40.0 * (1.0 - x2 / 70.0))))
        return sx, cx, dsx, dcx
    sin_x = math.sin(x)
    cos_x = math.cos(x)
    return (sin_x / x, (cos_x - 1.0) / x,
            (x * cos_x - sin_x) / (x * x), (1.0 - cos_x - x * sin_x) / (x * x))
