"""The kernels of the baselines (formation_controller.baselines) and of their QP
(formation_controller.qp2): the QP against quadprog, its oracle, on random problems,
borderline and degenerate ones; and every kernel compiled by numba gives the bits of
the plain Python function."""

import math

import numpy as np
import pytest
import quadprog

from formation_common.values import REFERENCE_FIELDS, ReferenceSample, reference_tuple
from formation_controller import baselines, qp2
from formation_controller.baselines import (
    BARRIER_QP, POTENTIAL_FIELD, BarrierQPGains, BaselineController, PotentialFieldGains,
    gains_tuple)
from formation_controller.law import NeighbourState, RobotState
from formation_controller.qp2 import QP_INFEASIBLE, QP_SOLVED, solve_qp2

REACH = 2.0 + 0.2 + 2.0 * 0.3   # D_ij of the default barrier_qp gains, a_ij = 2 m


def oracle(u_nom, rows):
    """quadprog's solution of the problem of :func:`solve_qp2`, or None if it finds
    the constraints inconsistent."""
    c = np.array([r[:2] for r in rows], dtype=float).T
    b = np.array([r[2] for r in rows], dtype=float)
    try:
        return quadprog.solve_qp(np.eye(2), np.array(u_nom, dtype=float), c, b, 0)[0]
    except ValueError:
        return None


def generic_problem(rng):
    """1-6 constraints, each coefficient of its own magnitude (1e-3 to 1e3)."""
    m = int(rng.integers(1, 7))
    a = rng.standard_normal(m) * 10.0 ** rng.uniform(-3, 3, m)
    b = rng.standard_normal(m) * 10.0 ** rng.uniform(-3, 3, m)
    c = rng.standard_normal(m) * 10.0 ** rng.uniform(-3, 1, m)
    rows = [(float(x), float(y), float(z)) for x, y, z in zip(a, b, c)]
    return (float(rng.normal(0, 2)), float(rng.normal(0, 2))), rows


def barrier_problem(rng):
    """The constraints barrier_filter builds: rows 2 d, bounds -gamma h^3 / 2, for
    1-6 neighbours' projection points 2.3-4 m away (some inside D_ij), |u_nom| <= 1.5."""
    m = int(rng.integers(1, 7))
    gamma = 10.0 ** rng.uniform(-1, 1)
    rows = []
    for _ in range(m):
        angle = rng.uniform(-math.pi, math.pi)
        dist = rng.uniform(2.3, 4.0)
        dx, dy = dist * math.cos(angle), dist * math.sin(angle)
        h = dx * dx + dy * dy - REACH * REACH
        rows.append((2.0 * dx, 2.0 * dy, -0.5 * gamma * (h * h * h)))
    angle, speed = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 1.5)
    return (speed * math.cos(angle), speed * math.sin(angle)), rows


@pytest.mark.parametrize('family, seed', [(generic_problem, 1), (barrier_problem, 2)])
def test_qp2_equals_quadprog_on_random_problems(family, seed):
    """Measured (4000 problems each, 1040 and 369 of them infeasible): the generic
    family solves to within 2.9e-11 of quadprog relative to max(1, |u*|) (quadprog is
    the one off there: on pairs of normals ~1e-5 rad apart it missed the vertex,
    computed once in exact rational arithmetic, by up to 6e-7 where qp2 missed it by
    2e-12), the barrier family within 6.4e-14; no infeasibility verdict differs.
    Asserted: 1e-9 relative to max(1, |u*|) (absolute below 1), no verdict differs."""
    rng = np.random.default_rng(seed)
    verdicts = {QP_SOLVED: 0, QP_INFEASIBLE: 0}
    for _ in range(4000):
        u_nom, rows = family(rng)
        ux, uy, status = solve_qp2(u_nom[0], u_nom[1], rows)
        expected = oracle(u_nom, rows)
        verdicts[status] += 1
        assert (status == QP_INFEASIBLE) == (expected is None), (u_nom, rows)
        if expected is None:
            assert (ux, uy) == (0.0, 0.0)
            continue
        scale = max(1.0, math.hypot(*expected))
        assert abs(ux - expected[0]) <= 1e-9 * scale and abs(uy - expected[1]) <= 1e-9 * scale
    assert min(verdicts.values()) > 100   # both verdicts well represented


def test_qp2_returns_u_nom_itself_where_it_meets_every_constraint():
    rng = np.random.default_rng(4)
    for _ in range(500):
        u_nom, rows = barrier_problem(rng)
        if all(a * u_nom[0] + b * u_nom[1] >= c for a, b, c in rows):
            assert solve_qp2(u_nom[0], u_nom[1], rows) == (u_nom[0], u_nom[1], QP_SOLVED)
    assert solve_qp2(0.5, -0.25, []) == (0.5, -0.25, QP_SOLVED)


def borderline_problem(rng):
    """Three constraints whose lines meet at one point ``v`` and whose normals span
    the plane positively, each line moved by the same distance ``s`` (outwards for
    ``s > 0``): feasible exactly when ``s <= 0`` (Farkas), a point for ``s = 0``.
    Returns ``(u_nom, rows, s)``."""
    v = rng.standard_normal(2) * 10.0 ** rng.uniform(-1, 1)
    base = rng.uniform(-math.pi, math.pi)
    gap1 = rng.uniform(0.5, math.pi - 0.1)                 # every gap below pi
    gap2 = rng.uniform(max(0.5, math.pi - gap1 + 0.1), min(math.pi - 0.1, 2 * math.pi - gap1 - 0.5))
    s = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-17, -5))
    rows = []
    for angle in (base, base + gap1, base + gap1 + gap2):
        k = 10.0 ** rng.uniform(-2, 2)
        n = (k * math.cos(angle), k * math.sin(angle))
        rows.append((n[0], n[1], float(n[0] * v[0] + n[1] * v[1] + s * k)))
    u_nom = v + rng.standard_normal(2)
    return (float(u_nom[0]), float(u_nom[1])), rows, s, v


def test_qp2_decides_borderline_problems_right_outside_the_tolerance_band():
    """Measured (6000 problems, |s| from 1e-17 to 1e-5 m, half of each sign): qp2
    never refuses a feasible problem (its tolerance absorbs the rounding) and solves
    infeasible ones up to s = 7.9e-12 m (the band: the relative tolerance 1e-12 of
    terms of up to ~10 m); quadprog misjudged 459, with |s| up to 3.2e-14 m (27
    feasible ones refused, 432 infeasible ones solved). The verdicts differ in 813
    problems, all with |s| < 7.9e-12 m. Asserted: qp2 right for s <= 0 and for
    s > 1e-10 m, a verdict differing from quadprog's only for |s| < 1e-10 m."""
    rng = np.random.default_rng(5)
    disagreements = 0
    for _ in range(6000):
        u_nom, rows, s, v = borderline_problem(rng)
        ux, uy, status = solve_qp2(u_nom[0], u_nom[1], rows)
        if s <= 0.0:
            assert status == QP_SOLVED
        elif s > 1e-10:
            assert status == QP_INFEASIBLE
        if status == QP_SOLVED:      # the solution is on the small triangle around v
            assert math.hypot(ux - v[0], uy - v[1]) <= 1e-9 + 4.0 * abs(s) * 1e4
        if (status == QP_INFEASIBLE) != (oracle(u_nom, rows) is None):
            disagreements += 1
            assert abs(s) < 1e-10
    print(f'{disagreements} verdicts differ from quadprog\'s, all with |s| < 1e-10 m')


@pytest.mark.parametrize('u_nom, rows, expected', [
    ((0.0, 0.0), [(1.0, 0.0, 1.0), (1.0, 0.0, 1.0)], (1.0, 0.0, QP_SOLVED)),       # twice the same
    ((0.0, 0.0), [(1.0, 1.0, 1.0), (3.0, 3.0, 3.0)], (0.5, 0.5, QP_SOLVED)),       # same line, scaled
    ((0.0, 0.0), [(1.0, 0.0, 1.0), (-1.0, 0.0, -1.0)], (1.0, 0.0, QP_SOLVED)),     # strip of width 0
    ((0.0, 3.0), [(1.0, 0.0, 1.0), (-1.0, 0.0, -1.0), (0.0, -1.0, -1.0)], (1.0, 1.0, QP_SOLVED)),
    ((0.0, 0.0), [(1.0, 0.0, 1.0), (-1.0, 0.0, -0.5)], (0.0, 0.0, QP_INFEASIBLE)),  # empty strip
    ((0.0, 0.0), [(1.0, 0.0, 1.0), (2.0, 0.0, 4.0)], (2.0, 0.0, QP_SOLVED)),       # parallel, apart
    ((0.0, 0.0), [(0.0, 0.0, -1.0), (1.0, 0.0, 1.0)], (1.0, 0.0, QP_SOLVED)),      # zero row, met
    ((0.0, 0.0), [(0.0, 0.0, 0.0), (1.0, 0.0, 1.0)], (1.0, 0.0, QP_SOLVED)),
    ((0.0, 0.0), [(0.0, 0.0, 1.0), (1.0, 0.0, 1.0)], (0.0, 0.0, QP_INFEASIBLE)),   # zero row, unmet
])
def test_qp2_on_degenerate_problems_as_quadprog(u_nom, rows, expected):
    assert solve_qp2(u_nom[0], u_nom[1], rows) == expected
    solution = oracle(u_nom, rows)
    if expected[2] == QP_INFEASIBLE:
        assert solution is None
    else:
        assert tuple(solution) == pytest.approx(expected[:2], abs=1e-12)


def test_collinear_neighbours_give_parallel_rows_the_qp_solves():
    """Two neighbours on one line through the robot: rows parallel up to rounding."""
    gains = BarrierQPGains()
    me = RobotState(0.1, 0.2, 0.3, 0.0, 0.0)
    near = NeighbourState(2, 0.1 + 3.2 * math.cos(0.7), 0.2 + 3.2 * math.sin(0.7), 0.3,
                          0.0, 0.0, 2.0, 5.0)
    far = NeighbourState(3, 0.1 + 6.0 * math.cos(0.7), 0.2 + 6.0 * math.sin(0.7), 0.3,
                         0.0, 0.0, 2.0, 5.0)
    u_nom = (1.4 * math.cos(0.7), 1.4 * math.sin(0.7) + 0.1)
    u, infeasible = baselines.barrier_filter(me, u_nom, [near, far], gains)
    alone, _ = baselines.barrier_filter(me, u_nom, [near], gains)
    assert not infeasible
    assert u == pytest.approx(alone, abs=1e-12)


def test_a_robot_boxed_in_by_its_barriers_stops_and_says_so():
    ctrl = BaselineController(1, (0.0, 0.0), BarrierQPGains())
    me = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    ref = ReferenceSample(t=0.0, x=0.0, y=5.0, vx=0.5, vy=0.0, ax=0.0, ay=0.0, jx=0.0, jy=0.0,
                          phi=0.0, phi_dot=0.0, phi_ddot=0.0, u=0.5, u_dot=0.0, u_ddot=0.0)
    boxed = [NeighbourState(2, 2.3, 0.0, 0.0, 0.0, 0.0, 2.0, 5.0),
             NeighbourState(3, -1.7, 0.0, 0.0, 0.0, 0.0, 2.0, 5.0)]
    assert ctrl.velocity(me, ref, boxed) == (0.0, 0.0)
    assert ctrl.infeasible
    local = ctrl.phase1(me, ref, boxed[:1])
    assert not ctrl.infeasible
    assert local.shared.omega == (0.0 - 0.0, 0.0 - 5.0)


def test_the_kernels_tuples_follow_their_field_orders():
    sample = ReferenceSample(*(float(k) for k in range(15)))
    assert reference_tuple(sample) == tuple(getattr(sample, name) for name in REFERENCE_FIELDS)
    assert reference_tuple(sample) == tuple(float(k) for k in range(1, 15))
    assert gains_tuple(BarrierQPGains()) == (0.8, 0.3, 1.5, 1.0, 0.2, 0.0, 0.0)
    assert gains_tuple(PotentialFieldGains()) == (0.8, 0.3, 1.5, 0.0, 0.0, 1.0, 3.5)


# -- compiled == Python, bit for bit ----------------------------------------------

def same(a, b):
    """Equality of nested tuples of numbers, ``==`` on every one."""
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(same, a, b))
    return a == b


def edge_floats(rng, n):
    """Random floats with zeros, tiny ones and large ones mixed in."""
    x = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 2, n)
    pick = rng.random(n)
    x[pick < 0.1] = 0.0
    x[(pick >= 0.1) & (pick < 0.15)] *= 1e-300
    return x


def reference(rng):
    ref = list(rng.standard_normal(14))
    ref[8] = float(rng.choice([rng.uniform(-math.pi, math.pi), math.pi, -math.pi, 0.0]))
    return tuple(float(v) for v in ref)


def neighbours(rng, x, y):
    """An array of 0-6 neighbour rows near ``(x, y)``, with coincident ones and
    ones exactly at 3.5 m (the default repulsion distance)."""
    m = int(rng.integers(0, 7))
    rows = np.empty((m, 7))
    for k in range(m):
        angle = rng.uniform(-math.pi, math.pi)
        dist = float(rng.choice([rng.uniform(0.0, 5.0), 0.0, 3.5, 2.6]))
        if dist == 3.5:
            angle = 0.0
        rows[k] = (x + dist * math.cos(angle), y + dist * math.sin(angle),
                   rng.uniform(-math.pi, math.pi), rng.normal(), rng.normal(), 2.0, 5.0)
    return rows


def as_lists(rows):
    return [tuple(r) for r in rows.tolist()]


def gains(rng):
    base = (gains_tuple(BarrierQPGains()), gains_tuple(PotentialFieldGains()))[int(rng.integers(2))]
    scale = 1.0 if rng.random() < 0.5 else rng.uniform(0.5, 2.0)
    return tuple(g * scale for g in base)


def test_qp2_kernels_compiled_are_bit_identical(jit):
    rng = np.random.default_rng(10)
    for _ in range(1500):
        u_nom, rows = (generic_problem if rng.random() < 0.5 else barrier_problem)(rng)
        if rng.random() < 0.1:
            rows = rows + [rows[0], (0.0, 0.0, float(rng.normal()))]
        array = np.array(rows, dtype=float)
        assert same(jit(solve_qp2)(u_nom[0], u_nom[1], array), solve_qp2(u_nom[0], u_nom[1], rows))
        ux, uy = rng.normal(size=2)
        assert jit(qp2.meets_exactly)(array, ux, uy) == qp2.meets_exactly(rows, ux, uy)
        assert jit(qp2.meets)(rows[0], ux, uy) == qp2.meets(rows[0], ux, uy)
        skip = int(rng.integers(len(rows)))
        assert (jit(qp2.meets_others)(array, ux, uy, skip, 0)
                == qp2.meets_others(rows, ux, uy, skip, 0))
    on_line = (1.0, 2.0, 1.0 + 2.0 * 3.0)
    assert jit(qp2.meets)(on_line, 1.0, 3.0) and qp2.meets(on_line, 1.0, 3.0)


def test_geometry_kernels_compiled_are_bit_identical(jit):
    rng = np.random.default_rng(11)
    for _ in range(1500):
        x, y, phi, off_x, off_y, ux, uy = (float(v) for v in edge_floats(rng, 7))
        ell, k_p = float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.1, 2.0))
        ref = reference(rng)
        for fn, args in ((baselines.slot_point, (ref, off_x, off_y, ell)),
                         (baselines.projection_xy, (x, y, phi, ell)),
                         (baselines.nominal_input, (x, y, phi, ref, off_x, off_y, k_p, ell)),
                         (baselines.unicycle_command, (phi, ux, uy, ell))):
            assert same(jit(fn)(*args), fn(*args)), fn.__name__
        largest = float(rng.choice([1.5, math.hypot(ux, uy), rng.uniform(0.0, 3.0)]))
        for bound in (largest, math.nextafter(largest, 0.0), math.nextafter(largest, 9.0)):
            assert same(jit(baselines.limit_norm)(ux, uy, bound),
                        baselines.limit_norm(ux, uy, bound))


def test_barrier_and_repulsion_kernels_compiled_are_bit_identical(jit):
    rng = np.random.default_rng(12)
    for _ in range(1500):
        x, y = (float(v) for v in rng.uniform(-5, 5, 2))
        rows = neighbours(rng, x, y)
        listed = as_lists(rows)
        ux, uy = (float(v) for v in rng.uniform(-1.5, 1.5, 2))
        ell, gamma, margin = 0.3, float(10.0 ** rng.uniform(-1, 1)), 0.2
        k_r, d0 = float(rng.uniform(0.5, 2.0)), 3.5
        assert same(jit(baselines.barrier_input)(x, y, ux, uy, rows, ell, gamma, margin),
                    baselines.barrier_input(x, y, ux, uy, listed, ell, gamma, margin))
        assert same(jit(baselines.repulsion_input)(x, y, rows, k_r, d0),
                    baselines.repulsion_input(x, y, listed, k_r, d0))


def test_baseline_kernels_compiled_are_bit_identical(jit):
    rng = np.random.default_rng(13)
    statuses = set()
    for _ in range(1500):
        kind = int(rng.choice([BARRIER_QP, POTENTIAL_FIELD]))
        ref = reference(rng)
        state = (float(ref[0] + rng.normal(0, 3)), float(ref[1] + rng.normal(0, 3)),
                 float(rng.uniform(-4, 4)), float(rng.normal()), float(rng.normal()))
        rows = neighbours(rng, state[0], state[1])
        g = gains(rng)
        off_x, off_y = (float(v) for v in rng.normal(0, 2, 2))
        args = (kind, state, ref, off_x, off_y, g)
        got = jit(baselines.baseline_velocity)(*args, rows)
        assert same(got, baselines.baseline_velocity(*args, as_lists(rows)))
        statuses.add(got[2])
        prev = float(rng.choice([0.0, rng.uniform(-20, 20), math.pi]))
        for has_prev in (False, True):
            assert same(jit(baselines.baseline_phase1)(*args, rows, prev, has_prev),
                        baselines.baseline_phase1(*args, as_lists(rows), prev, has_prev))
    assert statuses == {QP_SOLVED, QP_INFEASIBLE}
