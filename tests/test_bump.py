"""Bump function h and collision potential beta: values, limits, exact derivatives."""

from fractions import Fraction
import math

import numpy as np
import pytest

from formation_controller.bump import Bump, SafetyRadiusViolation

A, B = 2.0, 12.5   # a_ij^2/2 and b_ij^2/2 for a_ij = 2 m, b_ij = 5 m


def h_by_quadrature(x, a, b, p):
    """Eq. (12) integrated numerically: 1 - int_a^x f(t-a) f(b-t) / int_a^b f f."""
    def area(upper):
        tau = np.linspace(a, upper, 20001)
        f = (tau - a) ** p * (b - tau) ** p
        return np.sum((f[1:] + f[:-1]) * np.diff(tau)) / 2.0
    return 1.0 - area(x) / area(b)


@pytest.mark.parametrize('p', [3, 4, 6])
def test_h_is_eq_12(p):
    bump = Bump(p)
    for x in np.linspace(A + 0.01, B - 0.01, 9):
        assert bump.h(x, A, B)[0] == pytest.approx(h_by_quadrature(x, A, B, p), abs=1e-7)


def test_h_bump_properties():
    bump = Bump(3)
    assert bump.h(0.0, A, B) == (1.0, 0.0)
    assert bump.h(A, A, B) == (1.0, 0.0)
    assert bump.h(B, A, B) == (0.0, 0.0)
    assert bump.h(100.0, A, B) == (0.0, 0.0)
    xs = np.linspace(A + 1e-6, B - 1e-6, 200)
    values = [bump.h(x, A, B)[0] for x in xs]
    assert all(0.0 < v < 1.0 for v in values)
    assert all(np.diff(values) < 0)


def test_h_p3_polynomial():
    s = 0.3
    assert Bump(3).h(A + s * (B - A), A, B)[0] == pytest.approx(
        1.0 - (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7), rel=1e-14)


@pytest.mark.parametrize('p', [3, 5])
def test_h_derivative_matches_finite_difference(p):
    bump = Bump(p)
    for x in np.linspace(A + 0.1, B - 0.1, 7):
        eps = 1e-4 * min(x - A, B - x)
        fd = (bump.h(x + eps, A, B)[0] - bump.h(x - eps, A, B)[0]) / (2 * eps)
        # Near a, h = 1 - O(1e-8): the difference quotient carries ~1e-16 / eps of
        # rounding, hence the absolute tolerance.
        assert bump.h(x, A, B)[1] == pytest.approx(fd, rel=1e-6, abs=5e-11)


@pytest.mark.parametrize('p', [3, 4, 7])
def test_beta_derivatives_match_finite_differences(p):
    bump = Bump(p)
    for x in np.linspace(A + 0.3, B - 0.05, 11):
        eps = 1e-4 * min(x - A, B - x)
        values = bump.beta(x, A, B)
        plus = bump.beta(x + eps, A, B)
        minus = bump.beta(x - eps, A, B)
        for n in range(3):
            fd = (plus[n] - minus[n]) / (2 * eps)
            assert values[n + 1] == pytest.approx(fd, rel=2e-6, abs=1e-9 * abs(values[n + 1]) + 1e-12), (x, n)


def test_beta_is_h_over_one_minus_h():
    bump = Bump(3)
    for x in np.linspace(A + 0.1, B - 0.1, 9):
        h = bump.h(x, A, B)[0]
        # h / (1 - h) itself cancels near a; bump.beta does not, hence 1e-8.
        assert bump.beta(x, A, B)[0] == pytest.approx(h / (1.0 - h), rel=1e-8)


def test_beta_vanishes_exactly_beyond_b():
    bump = Bump(3)
    assert bump.beta(B, A, B) == (0.0, 0.0, 0.0, 0.0)
    assert bump.beta(B * 3, A, B) == (0.0, 0.0, 0.0, 0.0)
    # Smoothly: every derivative goes to zero as x -> b from below.
    approach = [bump.beta(B - gap, A, B) for gap in (1e-2, 1e-4, 1e-6)]
    for n in range(4):
        magnitudes = [abs(terms[n]) for terms in approach]
        assert magnitudes[0] > magnitudes[1] > magnitudes[2]
        assert magnitudes[2] < 1e-6


def test_beta_raises_at_and_inside_a():
    bump = Bump(3)
    with pytest.raises(SafetyRadiusViolation):
        bump.beta(A, A, B)
    with pytest.raises(SafetyRadiusViolation):
        bump.beta(0.5 * A, A, B)


def exact_beta_terms(s, p, lam):
    """beta and derivatives from the naive quotient formula, in exact rationals."""
    s = Fraction(s)
    t = 1 - s
    k = Fraction(math.factorial(2 * p + 1), math.factorial(p) ** 2)
    G = s ** (p + 1) * sum(math.comb(p + j, j) * t ** j for j in range(p + 1))
    g = k * s ** p * t ** p
    g1 = k * p * (s * t) ** (p - 1) * (t - s)
    g2 = k * p * (s * t) ** (p - 2) * ((p - 1) * (t - s) ** 2 - 2 * s * t)
    beta = (1 - G) / G
    d1 = -g / G ** 2
    d2 = -(g1 * G - 2 * g * g) / G ** 3
    d3 = -(g2 * G * G - 6 * g * g1 * G + 6 * g ** 3) / G ** 4
    return [float(beta), float(d1 * lam), float(d2 * lam ** 2), float(d3 * lam ** 3)]


@pytest.mark.parametrize('s', ['1e-9', '1e-5', '0.001', '0.25', '0.75', '0.999'])
def test_beta_accurate_near_contact_and_edge(s):
    """Full relative accuracy where the quotient form cancels or overflows."""
    p = 3
    a, b = Fraction(2), Fraction(25, 2)
    x = float(a + Fraction(s) * (b - a))
    s_float = (x - 2.0) / (12.5 - 2.0)
    got = Bump(p).beta(x, 2.0, 12.5)
    want = exact_beta_terms(Fraction(s_float), p, Fraction(1) / (b - a))
    for g, w in zip(got, want):
        assert g == pytest.approx(w, rel=1e-12)


@pytest.mark.parametrize('p', [2, 0, 3.0, True, '3'])
def test_bad_order_refused(p):
    with pytest.raises(ValueError, match='p must be an integer >= 3'):
        Bump(p)
