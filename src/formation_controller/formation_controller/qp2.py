"""The exact solution of a two-variable QP with linear inequality constraints, as a
kernel (:mod:`formation_loops.kernel`): the QP of the ``barrier_qp`` baseline
(:func:`formation_controller.baselines.barrier_filter`), the project's only QP solver,
in the nodes and in the compiled engine alike.

The problem: ``min |u - u_nom|^2`` over ``u`` in R^2 subject to
``a_m u_x + b_m u_y >= c_m`` for every constraint row ``(a_m, b_m, c_m)``.

The method is active-set enumeration. The objective is strictly convex, so the
solution ``u*`` is unique and is the point of the (convex) feasible set nearest
``u_nom``: every other feasible point is farther. ``u*`` is ``u_nom`` if that is
feasible; else it lies on the boundary of at least one constraint, and with at most
two independent normals in R^2 it is the projection of ``u_nom`` onto one
constraint's line or the intersection of two constraints' lines. So the candidates
are those points; the feasible one nearest ``u_nom`` is ``u*``, and no feasible
candidate means no feasible point at all. The cost is ``O(M^3)`` for ``M``
constraints (a pair's candidate is checked only if nearer than the best so far):
for the handful of neighbours a robot hears, about 20 microseconds in Python, a
fraction of that compiled.

Feasibility. ``u_nom`` is judged exactly (``a u_x + b u_y >= c``): where it meets
every constraint it is returned as given, with no solve. The other candidates are
computed points on constraint lines, whose residuals are rounding noise on their own
lines and near the lines they cross: a candidate meets a constraint it is not built
on when ``a u_x + b u_y - c >= -FEASIBILITY_TOLERANCE * (|a u_x| + |b u_y| + |c|)``,
i.e. within ``1e-12`` of the size of the terms the residual is made of (about
4500 times the rounding error of evaluating it). A solution may thus miss a
constraint by that relative amount, and a problem infeasible by less is solved.

Degenerate pairs. Two constraints whose normals are parallel, ``|a_1 b_2 - b_1 a_2|
<= PARALLEL_TOLERANCE |(a_1, b_1)| |(a_2, b_2)|`` (a sine below ``1e-12``: parallel
up to rounding), give no intersection candidate. Nothing is lost: parallel lines that
are distinct are never both active, and coincident ones (the same line, or the two
faces of a strip of zero width) have the projection onto either as their common
point. A constraint with a zero normal has no line: it is met everywhere (``c <= 0``)
or nowhere.
"""

import math

from formation_loops.kernel import kernel

#: :func:`solve_qp2` status: solved.
QP_SOLVED = 0
#: :func:`solve_qp2` status: the constraints have no common point (``u`` is then 0).
QP_INFEASIBLE = 1

#: Relative tolerance of a computed candidate's feasibility (module docstring).
FEASIBILITY_TOLERANCE = 1e-12
#: Below this sine of the angle between two normals the pair is parallel.
PARALLEL_TOLERANCE = 1e-12


@kernel
def meets(row, ux, uy):
    """Whether ``u`` meets constraint ``row = (a, b, c)`` up to the relative
    tolerance (module docstring)."""
    au = row[0] * ux
    bu = row[1] * uy
    return au + bu - row[2] >= -FEASIBILITY_TOLERANCE * (abs(au) + abs(bu) + abs(row[2]))


@kernel
def meets_others(rows, ux, uy, built_on, also_built_on):
    """Whether ``u`` meets, up to the tolerance, every constraint of ``rows`` but
    those of indices ``built_on`` and ``also_built_on`` (whose lines it lies on)."""
    for m in range(len(rows)):
        if m != built_on and m != also_built_on and not meets(rows[m], ux, uy):
            return False
    return True


@kernel
def meets_exactly(rows, ux, uy):
    """Whether ``u`` meets every constraint of ``rows`` exactly."""
    for m in range(len(rows)):
        if not rows[m][0] * ux + rows[m][1] * uy >= rows[m][2]:
            return False
    return True


@kernel
def solve_qp2(ux, uy, rows):
    """``argmin |u - u_nom|^2`` subject to ``a u_x + b u_y >= c`` for every row.

    Parameters
    ----------
    ux, uy : float
        ``u_nom``.
    rows : sequence of rows
        ``(a, b, c)`` per constraint (any number, none included).

    Returns
    -------
    tuple
        ``(u_x, u_y, status)``: :data:`QP_SOLVED` with the solution (``u_nom``
        itself where it meets every constraint), or :data:`QP_INFEASIBLE` with
        ``u = (0, 0)``.
    """
    if meets_exactly(rows, ux, uy):
        return ux, uy, QP_SOLVED
    found = False
    best = 0.0
    best_x = 0.0
    best_y = 0.0
    n = len(rows)
    for m in range(n):
        a = rows[m][0]
        b = rows[m][1]
        norm2 = a * a + b * b
        if norm2 == 0.0:
            continue
        t = (rows[m][2] - (a * ux + b * uy)) / norm2
        cx = ux + t * a
        cy = uy + t * b
        dist = (cx - ux) * (cx - ux) + (cy - uy) * (cy - uy)
        if (not found or dist < best) and meets_others(rows, cx, cy, m, m):
            found, best, best_x, best_y = True, dist, cx, cy
    for m in range(n):
        a1 = rows[m][0]
        b1 = rows[m][1]
        c1 = rows[m][2]
        for k in range(m + 1, n):
            a2 = rows[k][0]
            b2 = rows[k][1]
            c2 = rows[k][2]
            det = a1 * b2 - b1 * a2
            if abs(det) <= PARALLEL_TOLERANCE * math.sqrt((a1 * a1 + b1 * b1) * (a2 * a2 + b2 * b2)):
                continue
            cx = (c1 * b2 - b1 * c2) / det
            cy = (a1 * c2 - c1 * a2) / det
            dist = (cx - ux) * (cx - ux) + (cy - uy) * (cy - uy)
            if (not found or dist < best) and meets_others(rows, cx, cy, m, k):
                found, best, best_x, best_y = True, dist, cx, cy
    if not found:
        return 0.0, 0.0, QP_INFEASIBLE
    return best_x, best_y, QP_SOLVED
