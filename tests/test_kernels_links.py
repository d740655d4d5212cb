"""The kernels of the radio's link rules, of the neighbour memory's rules and of
prediction: compiled (numba) and plain Python give the same bits; the distance is
``math.hypot``'s; the counter-based loss draws are uniform and independent."""

import math

import numpy as np
import pytest

from formation_controller.law import RobotState
from formation_controller.neighbours import (
    RECALL_AT_REST, RECALL_BROADCAST, RECALL_BROADCAST_RELAYED, RECALL_NONE, ahead_s,
    beyond_b, range_kept, recall_rule)
from formation_loops.kernel import cpython_hypot as hypot
from formation_controller.prediction import HORIZON_S, advanced_state, advanced_terms
from formation_network.radio import RadioLinks, hears_xy, link_lost, loss_uniform

TWO64 = 1 << 64


def same(a, b):
    """Equal bits, NaN included (any NaN is one value here)."""
    if isinstance(a, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b and type(a) is type(b) and math.copysign(1.0, a) == math.copysign(1.0, b)


def floats(rng, n):
    """``n`` floats of every scale, with their signs, and the edge cases."""
    out = (rng.standard_normal(n) * 10.0 ** rng.integers(-12, 12, n)).tolist()
    return out + [0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e300, math.inf, -math.inf, math.nan]


def pair_cases(rng, n):
    """Pairs ``(x, y)``: both of one scale, one far smaller, zeros, subnormals, huge."""
    big = floats(rng, n)
    ratio = rng.choice([1.0, 1e-3, 1e-9, 1e-200, 0.0], len(big)) * rng.standard_normal(len(big))
    cases = [(x, x * r) for x, r in zip(big, ratio.tolist())]
    cases += [(y, x) for x, y in cases[:n // 2]]
    cases += [(5e-324 * k, 5e-324 * m) for k in (1, 3, 1000) for m in (0, 1, 7, 2 ** 40)]
    cases += [(3.0, 4.0), (-3.0, 4.0), (1e308, 1e308), (math.inf, math.nan), (math.nan, 1.0)]
    return cases


def test_hypot_is_math_hypot_compiled_and_not(jit):
    rng = np.random.default_rng(1)
    fast = jit(hypot)
    for x, y in pair_cases(rng, 20000):
        expected = math.hypot(x, y)
        assert same(hypot(x, y), expected), (x, y)
        assert same(fast(x, y), expected), (x, y)
        # math.dist, which the memory used, is the same norm of the differences.
        if math.isfinite(x) and math.isfinite(y):
            assert math.dist((x, 0.0), (0.0, -y)) == expected


def test_hears_xy_compiled_equals_python_also_at_and_next_to_the_radius(jit):
    rng = np.random.default_rng(2)
    fast = jit(hears_xy)
    cases = []
    for _ in range(3000):
        rx, ry = rng.uniform(-1e4, 1e4, 2).tolist()
        radius = float(rng.choice([0.5, 1.0 / 3.0, 5.0, 7.3, 30.0]))
        angle = rng.uniform(0.0, 2.0 * math.pi)
        sx, sy = rx + radius * math.cos(angle), ry + radius * math.sin(angle)
        for ux, uy in ((sx, sy), (math.nextafter(sx, math.inf), sy), (sx, math.nextafter(sy, -math.inf)),
                       (rx, ry), (rx + radius, ry), (rx + 2.0 * radius, ry)):
            cases.append((rx, ry, ux, uy, radius))
    cases += [(0.0, 0.0, 3.0, 4.0, 5.0), (0.0, 0.0, math.nextafter(6.0, math.inf), 0.0, 6.0),
              (0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 2.0, 1.0, 2.0, 0.0)]
    verdicts = set()
    for case in cases:
        rx, ry, sx, sy, radius = case
        py = hears_xy(*case)
        assert py is fast(*case), case
        assert py == (math.hypot(rx - sx, ry - sy) <= radius), case
        verdicts.add(py)
    assert verdicts == {True, False}


def int_cases(rng, n):
    """Integer 4-tuples in [0, 2^64): random, small counters, and the 2^63 and 2^64 edges."""
    cases = [tuple(int(v) for v in row) for row in rng.integers(0, TWO64, (n, 4), dtype=np.uint64)]
    cases += [tuple(int(v) for v in row) for row in rng.integers(0, 50, (n // 4, 4))]
    edges = (0, 1, 2 ** 32 - 1, 2 ** 32, 2 ** 63 - 1, 2 ** 63, TWO64 - 1)
    cases += [(a, b, c, d) for a in edges for b in edges[:3] for c in edges[-3:] for d in edges[::3]]
    return cases


def test_loss_draws_compiled_equal_python_on_uint64_int64_and_python_ints(jit):
    rng = np.random.default_rng(3)
    fast_u = jit(loss_uniform)
    fast_lost = jit(link_lost)
    for case in int_cases(rng, 4000):
        py = loss_uniform(*case)
        assert 0.0 <= py < 1.0 and (py * 2.0 ** 53).is_integer()
        assert fast_u(*(np.uint64(v) for v in case)) == py, case
        # The same bits as int64 (two's complement), which numba types Python ints as.
        signed = tuple(v - TWO64 if v >= 2 ** 63 else v for v in case)
        assert fast_u(*signed) == py, case
        assert loss_uniform(*signed) == py, case
        for loss in (0.0, py, math.nextafter(py, 1.0), 0.3, 1.0):
            lost = link_lost(*case, loss)
            assert lost is (py < loss)
            assert fast_lost(*signed, loss) is lost, (case, loss)


def test_any_python_int_is_taken_modulo_two_to_the_64():
    for seed in (-1, -12345, 2 ** 64, 2 ** 64 + 7, 3 ** 100, -(5 ** 90)):
        assert loss_uniform(seed, -2, 2 ** 70 + 5, -9) == loss_uniform(
            seed % TWO64, -2 % TWO64, (2 ** 70 + 5) % TWO64, -9 % TWO64)
    radius = {1: 5.0, 2: 5.0, 3: 5.0}
    positions = {1: (0.0, 0.0), 2: (1.0, 0.0), 3: (2.0, 0.0)}
    for seed in (-1, 3 ** 100):
        a = RadioLinks(radius, loss_probability=0.5, seed=seed, period=0.01)
        b = RadioLinks(radius, loss_probability=0.5, seed=seed % TWO64, period=0.01)
        for k in range(40):
            a.decide(k, positions)
            b.decide(k, positions)
            assert all(a.deliveries(i, k) == b.deliveries(i, k) for i in radius)


def chi_square(cells, bins=100):
    """Pearson's statistic of integer ``cells`` in [0, bins) against equal counts."""
    counts = np.bincount(cells, minlength=bins)
    expected = len(cells) / bins
    return float(((counts - expected) ** 2 / expected).sum())


def ks_distance(u):
    u = np.sort(np.asarray(u))
    n = len(u)
    grid = np.arange(1, n + 1) / n
    return float(max((grid - u).max(), (u - (grid - 1.0 / n)).max()))


@pytest.mark.parametrize('vary', ['period', 'sender', 'seed'])
def test_loss_draws_are_uniform_and_neighbouring_counters_independent(vary):
    """1e5 draws along one counter: chi-square over 100 bins (99 degrees of freedom:
    mean 99, standard deviation 14) and the Kolmogorov-Smirnov distance (its 1 %
    level is 1.63 / sqrt(n)) at loose levels; the correlation of neighbouring
    counters (the next period, sender or seed) is about 1 / sqrt(n) = 0.003."""
    n = 100_000
    args = {'period': lambda m: (11, 2, 1, m), 'sender': lambda m: (11, m, 1, 7),
            'seed': lambda m: (m, 2, 1, 7)}[vary]
    u = np.array([loss_uniform(*args(m)) for m in range(n + 1)])
    assert chi_square(np.floor(u[:n] * 100).astype(int)) < 160.0
    assert ks_distance(u[:n]) < 1.63 / math.sqrt(n)
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.015
    # And the pairs (this draw, the next) fill the 10 x 10 cells of the unit square evenly.
    tenth = np.floor(u * 10).astype(int)
    assert chi_square(tenth[:-1] * 10 + tenth[1:]) < 160.0


def test_loss_rate_and_the_two_ends():
    draws = [link_lost(5, j, i, k, 0.1) for j in range(1, 6) for i in range(1, 6) if i != j
             for k in range(2000)]
    assert abs(sum(draws) / len(draws) - 0.1) < 0.005
    assert not any(link_lost(5, 1, 2, k, 0.0) for k in range(1000))
    assert all(link_lost(5, 1, 2, k, 1.0) for k in range(1000))


def test_range_and_b_tests_compiled_equal_python(jit):
    rng = np.random.default_rng(4)
    fast_range, fast_b = jit(range_kept), jit(beyond_b)
    verdicts = set()
    for _ in range(6000):
        own_x, own_y, x_j, y_j = (rng.standard_normal(4) * rng.choice([1e-9, 1.0, 10.0, 1e4])).tolist()
        t_j = float(rng.uniform(0.0, 10.0))
        t = t_j + float(rng.choice([0.0, 1e-12, -0.02, rng.uniform(0.0, 2.0)]))
        own_v, v_j = (rng.standard_normal(2) * rng.choice([0.0, 1e-12, 1.0])).tolist()
        speed_bound = float(rng.choice([1.0, 1e-12, rng.uniform(0.1, 3.0)]))
        gap = math.hypot(own_x - x_j, own_y - y_j)
        reach = (max(abs(v_j), speed_bound) + abs(own_v)) * max(t - t_j, 0.0)
        # Radii at the test's threshold, one ulp either side, and random.
        at = gap + reach
        for radius in (at, math.nextafter(at, 0.0), math.nextafter(at, math.inf),
                       float(rng.uniform(0.0, 2.0 * at + 1.0))):
            args = (t, own_x, own_y, own_v, t_j, x_j, y_j, v_j, speed_bound, radius)
            py = range_kept(*args)
            assert fast_range(*args) is py, args
            verdicts.add(py)
        for b in (gap, math.nextafter(gap, 0.0), math.nextafter(gap, math.inf), 0.0):
            py = beyond_b(own_x, own_y, x_j, y_j, b)
            assert py == (gap >= b)
            assert fast_b(own_x, own_y, x_j, y_j, b) is py
    assert verdicts == {True, False}


def test_recall_rule_compiled_equals_python_and_covers_every_code(jit):
    rng = np.random.default_rng(5)
    fast = jit(recall_rule)
    codes = set()
    hold, silent = 0.5, 0.25
    for _ in range(6000):
        t = float(rng.uniform(0.0, 10.0))
        # Stamps at the hold and the silence thresholds, and either side, and random.
        offsets = [0.0, hold, math.nextafter(hold, 0.0), math.nextafter(hold, 1.0),
                   float(rng.uniform(0.0, 1.0))]
        bc_t = t - float(rng.choice(offsets))
        st_t = float(rng.choice([t - float(rng.choice(offsets)), bc_t + silent,
                                 math.nextafter(bc_t + silent, math.inf), bc_t]))
        has_bc, has_st, predict = (bool(v) for v in rng.integers(0, 2, 3))
        args = (t, has_bc, bc_t, has_st, st_t, hold, silent, predict)
        py = recall_rule(*args)
        assert fast(*args) == py, args
        codes.add(py)
    assert codes == {RECALL_NONE, RECALL_BROADCAST, RECALL_BROADCAST_RELAYED, RECALL_AT_REST}
    # A stamp whose flag is False is not read.
    assert recall_rule(1.0, False, math.nan, True, 0.9, hold, silent, True) == RECALL_AT_REST
    assert recall_rule(1.0, True, 0.9, False, math.nan, hold, silent, True) == RECALL_BROADCAST


def test_ahead_compiled_equals_python(jit):
    fast = jit(ahead_s)
    rng = np.random.default_rng(6)
    ages = rng.uniform(0.0, 2.0, 500).tolist() + [
        0.0, -0.0, 1e-300, HORIZON_S, math.nextafter(HORIZON_S, 0.0),
        math.nextafter(HORIZON_S, 1.0), math.inf]
    for age in ages:
        for predict in (False, True):
            assert same(fast(age, predict), ahead_s(age, predict)), (age, predict)
    assert ahead_s(0.3, True) == 0.3 and ahead_s(0.7, True) == HORIZON_S
    assert ahead_s(0.3, False) == 0.0


def test_advanced_state_and_terms_compiled_equal_python(jit):
    rng = np.random.default_rng(7)
    fast_state, fast_terms = jit(advanced_state), jit(advanced_terms)
    for _ in range(4000):
        x, y = (rng.standard_normal(2) * 100.0).tolist()
        phi = float(rng.uniform(-math.pi, math.pi))
        v = float(rng.choice([0.0, 1e-12, rng.standard_normal()]))
        dt = float(rng.choice([0.0, 1e-12, 0.02, rng.uniform(0.0, HORIZON_S), -0.01]))
        # Turn rates putting w dt / 2 on either side of the sinc series' 0.05 bound.
        w = float(rng.choice([0.0, -1e-12, rng.standard_normal() * 3.0,
                              0.1 / dt if dt else 1.0, math.nextafter(0.1 / dt, 0.0) if dt else 2.0]))
        state = (x, y, phi, v, w)
        py = advanced_state(state, dt)
        assert same(fast_state(state, dt), py), (state, dt)
        terms = tuple(rng.standard_normal(9).tolist())
        py_terms = advanced_terms(terms, dt)
        assert same(fast_terms(terms, dt), py_terms), (terms, dt)
        if dt == 0.0:
            assert py is state and py_terms is terms
    # The arc: a quarter turn of radius 1.
    x, y, phi, _, _ = advanced_state((0.0, 0.0, 0.0, 1.0, 1.0), math.pi / 2)
    assert (x, y, phi) == pytest.approx((1.0, 1.0, math.pi / 2), abs=1e-15)


def test_the_wrappers_unpack_and_pack_in_the_kernels_order():
    from formation_controller.prediction import advance_state, advance_terms
    from formation_common.values import SharedTerms
    state = RobotState(1.0, 2.0, 0.3, 0.5, 0.2)
    assert advance_state(state, 0.1) == RobotState(*advanced_state((1.0, 2.0, 0.3, 0.5, 0.2), 0.1))
    terms = SharedTerms(4, (1.0, 2.0), (0.1, 0.2), 0.3, 0.4, 0.05, (0.01, 0.02))
    moved = advance_terms(terms, 0.1)
    row = advanced_terms((1.0, 2.0, 0.1, 0.2, 0.3, 0.4, 0.05, 0.01, 0.02), 0.1)
    assert (moved.id, *moved.omega, *moved.omega_dot, moved.alpha_phi, moved.alpha_v,
            moved.alpha_v_dot, *moved.phi_e_a_omega) == (4, *row)
    assert advance_state(state, 0.0) is state and advance_terms(terms, 0.0) is terms
