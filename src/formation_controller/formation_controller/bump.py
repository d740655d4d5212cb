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

    Raises
    ------
    ValueError
        If ``p`` is not an integer of at least 3.
    """

    def __init__(self, p):
        if isinstance(p, bool) or not isinstance(p, int) or p < 3:
            raise ValueError(f'bump order p must be an integer >= 3, got {p!r}')
        self.p = p
        self._q = tuple(math.comb(p + k, k) for k in range(p + 1))
        # 1 / B(p+1, p+1): the derivative of I_s(p+1, p+1) is this times s^p t^p.
        self._k = math.factorial(2 * p + 1) / math.factorial(p) ** 2

    def _poly(self, z):
        acc = 0.0
        for coef in reversed(self._q):
            acc = acc * z + coef
        return acc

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
        return t ** (p + 1) * self._poly(s), -self._k * (s * t) ** p / (b - a)

    def beta(self, x, a, b):
        """Return ``beta`` and its first three derivatives with respect to ``x``.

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
        if x >= b:
            return 0.0, 0.0, 0.0, 0.0
        if x <= a:
            raise SafetyRadiusViolation(
                f'beta is infinite: |q_ij|^2/2 = {x:.6g} <= a_ij^2/2 = {a:.6g}')
        p = self.p
        k = self._k
        lam = 1.0 / (b - a)
        s = (x - a) * lam
        t = 1.0 - s
        qt = self._poly(t)
        ts = t - s
        tp = t ** p
        value = t ** (p + 1) * self._poly(s) / (s ** (p + 1) * qt)
        d1 = -k * tp / (s ** (p + 2) * qt * qt)
        d2 = -(k * p * t ** (p - 1) * ts * qt - 2.0 * k * k * tp * tp) / (s ** (p + 3) * qt ** 3)
        d3 = -(k * p * t ** (p - 2) * ((p - 1) * ts * ts - 2.0 * s * t) * qt * qt
               - 6.0 * k * k * p * t ** (2 * p - 1) * ts * qt
               + 6.0 * k ** 3 * tp * tp * tp) / (s ** (p + 4) * qt ** 4)
        return value, d1 * lam, d2 * lam * lam, d3 * lam * lam * lam
