"""The scalar geometry of the law (heading): A and V of (28) with the gradient and
Hessian of A and the gradient of V against finite differences, the solution of (27),
the sinc terms of (33) and their derivatives, and the wrap of angles."""

import math

import pytest

from formation_controller.heading import heading_terms, sinc_terms, wrap_angle

#: The position gain k0 the heading terms are evaluated with.
K0 = 0.6


def heading_vec(z):
    big_a, _, _, big_v, _ = heading_terms(z[0], z[1], z[2], z[3], K0)
    return big_a, big_v


@pytest.mark.parametrize('z', [(0.3, -0.7, 0.4, 0.5), (-2.0, 1.5, -2.9, 0.8),
                               (0.0, 0.0, 3.1, 0.3), (4.0, -4.0, 1.0, 0.82)])
def test_heading_gradients_and_hessian(z):
    _, grad_a, hess_a, _, grad_v = heading_terms(*z, K0)
    eps = 1e-6
    for n in range(4):
        zp = list(z)
        zm = list(z)
        zp[n] += eps
        zm[n] -= eps
        (ap, vp), (am, vm) = heading_vec(zp), heading_vec(zm)
        assert grad_a[n] == pytest.approx((ap - am) / (2 * eps), rel=1e-7, abs=1e-9)
        assert grad_v[n] == pytest.approx((vp - vm) / (2 * eps), rel=1e-7, abs=1e-9)
        gp = heading_terms(*zp, K0)[1]
        gm = heading_terms(*zm, K0)[1]
        for m in range(4):
            assert hess_a[m][n] == pytest.approx((gp[m] - gm[m]) / (2 * eps), rel=1e-6, abs=1e-8)


def test_heading_solves_eq_27():
    ox, oy, phi, u = 0.8, -1.7, 2.5, 0.7
    big_a, _, _, big_v, _ = heading_terms(ox, oy, phi, u, K0)
    ux = -K0 * u * u * math.tanh(ox) + math.cos(phi) * u
    uy = -K0 * u * u * math.tanh(oy) + math.sin(phi) * u
    assert math.cos(big_a) * big_v == pytest.approx(ux, rel=1e-14)
    assert math.sin(big_a) * big_v == pytest.approx(uy, rel=1e-14)
    # The branch through phi_od: alpha_phi stays within pi/2 of it.
    assert abs(big_a - phi) < math.pi / 2


@pytest.mark.parametrize('x', [-1.3, -0.2, -0.06, -0.049, -1e-3, 0.0, 1e-7, 0.03, 0.0499,
                               0.051, 0.7, 2.9])
def test_sinc_terms_values_and_derivatives(x):
    sx, cx, dsx, dcx = sinc_terms(x)
    if x != 0.0:
        assert sx == pytest.approx(math.sin(x) / x, rel=1e-13)
        # -2 sin^2(x/2) / x is (cos x - 1) / x without its cancellation.
        assert cx == pytest.approx(-2 * math.sin(x / 2) ** 2 / x, rel=1e-13)
    else:
        assert (sx, cx, dcx) == (1.0, 0.0, -0.5)
    eps = 1e-6
    plus, minus = sinc_terms(x + eps), sinc_terms(x - eps)
    assert dsx == pytest.approx((plus[0] - minus[0]) / (2 * eps), rel=1e-6, abs=1e-9)
    assert dcx == pytest.approx((plus[1] - minus[1]) / (2 * eps), rel=1e-6, abs=1e-9)


def test_sinc_terms_continuous_at_series_threshold():
    below = sinc_terms(math.nextafter(0.05, 0.0))
    above = sinc_terms(0.05)
    for lo, hi in zip(below, above):
        assert lo == pytest.approx(hi, rel=1e-13, abs=1e-16)


def test_wrap_angle_range():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)
