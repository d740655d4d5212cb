"""The p-times differentiable bump function and the collision potential beta.

Eq. (12)-(13) of the paper define ``h(x, a, b)`` through an integral; for integer
``p`` it is the regularized incomplete beta function, a polynomial::

    s = (x - a) / (b - a),   t = 1 - s,   Q(z) = sum_{k=0..p} C(p+k, k) z^k
    1 - h = I_s(p+1, p+1) = s^(p+1) Q(t),      h = t^(p+1) Q(s)

and eq. (21) sets ``beta = h / (1 - h)``. Its derivatives in ``x`` blow up like
``s^-(p+2+n)`` as two robots approach ``a``. They are written here with the powers
of ``s`` factored out of polynomial numerators, so they keep full relative accuracy
down to contact instead of cancelling or underflowing.
"""

import math

from formation_loops.kernel import ipow, kernel


class SafetyRadiusViolation(ArithmeticError):
    """Two robots reached ``x <= a``: ``beta`` is infinite there.

    The continuous-time law never gets there (Theorem 1); a sampled or
    disturbed one can. Callers report it as a safety violation.
    """


class Bump:
    """``h`` and ``beta = h / (1 - h)`` of eq. (12), (21) for an integer ``p >= 3``.

    Parameters
    ----------
    p : int
        Differentiability order; ``beta`` needs three derivatives, so ``p >= 3``.

    Attributes
    ----------
    coefficients : tuple of float
        ``C(p+k, k)``, ``k = 0..p``: the coefficients of ``Q`` (small integers, exact).
    scale : float
        ``1 / B(p+1, p+1)``: the derivative of ``I_s(p+1, p+1)`` is this times
        ``s^p t^p``.

    Raises
    ------
    ValueError
        If ``p`` is not an integer of at least 3.
    """

    def __init__(self, p):
        if isinstance(p, bool) or not isinstance(p, int) or p < 3:
            raise ValueError(f'bump order p must be an integer >= 3, got {p!r}')
        self.p = p
        self.coefficients = tuple(float(math.comb(p + k, k)) for k in range(p + 1))
        self.scale = math.factorial(2 * p + 1) / math.factorial(p) ** 2

    def h(self, x, a, b):
        """Return ``h(x, a, b)`` and ``dh/dx``.

        Parameters
        ----------
        x, a, b : float
            Argument and the two knots, ``0 <= a < b``.

        Returns
        -------
        tuple of float
            ``(h, dh/dx)``: 1 and 0 for ``x <= a``, 0 and 0 for ``x >= b``.
        """
        if x <= a:
            return 1.0, 0.0
        if x >= b:
            return 0.0, 0.0
        s = (x - a) / (b - a)
        t = 1.0 - s
        p = self.p
        return (ipow(t, p + 1) * bump_poly(self.coefficients, s),
                -self.scale * ipow(s * t, p) / (b - a))

    def beta(self, x, a, b):
        """Return ``beta`` and its first three derivatives with respect to ``x``
        (:func:`beta_terms`).

        Parameters
        ----------
        x : float
            ``|q_ij|^2 / 2``.
        a, b : float
            ``a_ij^2 / 2`` and ``b_ij^2 / 2``, ``0 <= a < b``.

        Returns
        -------
        tuple of float
            ``(beta, beta', beta'', beta''')``, all exactly 0 for ``x >= b``.

        Raises
        ------
        SafetyRadiusViolation
            If ``x <= a``.
        """
        inside, value, d1, d2, d3 = beta_terms(x, a, b, self.p, self.coefficients, self.scale)
        if inside:
            raise SafetyRadiusViolation(beta_violation(x, a))
        return value, d1, d2, d3


def beta_violation(x, a):
    """What :class:`SafetyRadiusViolation` says at ``x <= a``."""
    return f'beta is infinite: |q_ij|^2/2 = {x:.6g} <= a_ij^2/2 = {a:.6g}'


@kernel
def bump_poly(q, z):
    """``Q(z) = sum_k q[k] z^k`` by Horner's rule (``q``: :attr:`Bump.coefficients`)."""
    acc = 0.0
    for m in range(len(q) - 1, -1, -1):
        acc = acc * z + q[m]
    return acc


@kernel
def beta_terms(x, a, b, p, q, k):
    """``beta`` of order ``p`` and its first three derivatives in ``x``
    (:meth:`Bump.beta`; ``q``, ``k``: :attr:`Bump.coefficients`, :attr:`Bump.scale`).

    Returns ``(inside, beta, beta', beta'', beta''')``: ``inside`` is True for
    ``x <= a``, where beta is infinite (the values are then 0).
    """
    if x >= b:
        return False, 0.0, 0.0, 0.0, 0.0
    if x <= a:
        return True, 0.0, 0.0, 0.0, 0.0
    lam = 1.0 / (b - a)
    s = (x - a) * lam
    t = 1.0 - s
    qt = bump_poly(q, t)
    ts = t - s
    # The powers of t and s, each from the one below it.
    tp2 = ipow(t, p - 2)
    tp1 = tp2 * t
    tp = tp1 * t
    sp1 = ipow(s, p + 1)
    sp2 = sp1 * s
    sp3 = sp2 * s
    qt2 = qt * qt
    value = tp * t * bump_poly(q, s) / (sp1 * qt)
    d1 = -k * tp / (sp2 * qt2)
    d2 = -(k * p * tp1 * ts * qt - 2.0 * k * k * tp * tp) / (sp3 * qt2 * qt)
    d3 = -(k * p * tp2 * ((p - 1) * ts * ts - 2.0 * s * t) * qt2
           - 6.0 * k * k * p * (tp * tp1) * ts * qt
           + 6.0 * k * k * k * tp * tp * tp) / (sp3 * s * qt2 * qt2)
    return False, value, d1 * lam, d2 * lam * lam, d3 * lam * lam * lam
