"""The heading and speed commands of (28) and the smooth sinc terms of (33): the
scalar geometry the law is built from, with the derivatives it needs."""

import math

from formation_loops.kernel import kernel

# Below this |phi_e| the series of sin(x)/x, (cos(x)-1)/x and their derivatives are
# used: the closed forms lose ~eps/x^2 relative accuracy, the series truncation
# error at 0.05 is ~1e-21.
_SERIES_BELOW = 0.05


@kernel
def wrap_angle(angle):
    """Wrap an angle to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


@kernel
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
    grad_a = (ax * gx[0] + ay * gy[0], ax * gx[1] + ay * gy[1],
              ax * gx[2] + ay * gy[2], ax * gx[3] + ay * gy[3])
    grad_v = (u_od * (px * gx[0] + py * gy[0]) / rho, u_od * (px * gx[1] + py * gy[1]) / rho,
              u_od * (px * gx[2] + py * gy[2]) / rho,
              u_od * (px * gx[3] + py * gy[3]) / rho + rho)
    rho4 = rho2 * rho2
    axx = 2.0 * px * py / rho4
    ayy = -axx
    axy = (py * py - px * px) / rho4
    # Second derivatives of Px, Py: only (0, 0), (0, 3), (2, 2) of Px and (1, 1),
    # (1, 3), (2, 2) of Py are non-zero; the Hessian is symmetric.
    ddtx = -2.0 * tx * dtx
    ddty = -2.0 * ty * dty
    h00 = _hessian_entry(gx[0], gy[0], gx[0], gy[0], axx, axy, ayy, ax, ay, -ku * ddtx, 0.0)
    h01 = _hessian_entry(gx[0], gy[0], gx[1], gy[1], axx, axy, ayy, ax, ay, 0.0, 0.0)
    h02 = _hessian_entry(gx[0], gy[0], gx[2], gy[2], axx, axy, ayy, ax, ay, 0.0, 0.0)
    h03 = _hessian_entry(gx[0], gy[0], gx[3], gy[3], axx, axy, ayy, ax, ay, -k0 * dtx, 0.0)
    h11 = _hessian_entry(gx[1], gy[1], gx[1], gy[1], axx, axy, ayy, ax, ay, 0.0, -ku * ddty)
    h12 = _hessian_entry(gx[1], gy[1], gx[2], gy[2], axx, axy, ayy, ax, ay, 0.0, 0.0)
    h13 = _hessian_entry(gx[1], gy[1], gx[3], gy[3], axx, axy, ayy, ax, ay, 0.0, -k0 * dty)
    h22 = _hessian_entry(gx[2], gy[2], gx[2], gy[2], axx, axy, ayy, ax, ay, -c, -s)
    h23 = _hessian_entry(gx[2], gy[2], gx[3], gy[3], axx, axy, ayy, ax, ay, 0.0, 0.0)
    h33 = _hessian_entry(gx[3], gy[3], gx[3], gy[3], axx, axy, ayy, ax, ay, 0.0, 0.0)
    rows = ((h00, h01, h02, h03), (h01, h11, h12, h13), (h02, h12, h22, h23),
            (h03, h13, h23, h33))
    return big_a, grad_a, rows, big_v, grad_v


@kernel
def _hessian_entry(gxm, gym, gxn, gyn, axx, axy, ayy, ax, ay, hxv, hyv):
    """One entry ``(m, n)`` of the Hessian of ``A``: ``gx``, ``gy`` the gradients of
    ``Px``, ``Py`` at ``m`` and ``n``, ``hxv``, ``hyv`` their second derivatives there."""
    return (axx * gxm * gxn + axy * (gxm * gyn + gym * gxn) + ayy * gym * gyn
            + ax * hxv + ay * hyv)


@kernel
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
