"""Kernels: the arithmetic and the rules of the per-robot step, written once.

A kernel is a plain Python function marked with :func:`kernel`. The nodes and the
reference engine (the centralized simulation that drives the per-robot runtimes)
call it as ordinary Python; the fast study engine (:mod:`formation_lab.fast_engine`)
compiles the very same function with numba (``register_jitable``: compiled where a
compiled caller calls it, plain Python everywhere else). So there is one copy of
the law's and the physics' arithmetic and of every rule of the step, and the two
engines run the same operations in the same order: the same bits.

This module imports only ``math``, and numba least of all: a node never loads a
compiler.

What a kernel's body may use, so that numba compiles it and both forms agree:

- float, int and bool scalars (a variable keeps one type: ``0.0``, not ``0``),
  tuples, and sequences indexed as ``rows[m][c]`` with ``len(rows)`` (a list of
  tuples from Python, a 2-D numpy array from the fast engine); local lists of
  tuples of one type;
- ``math`` functions, ``abs``, ``min`` and ``max`` of two scalars; no ``**``
  (:func:`ipow`, or write the product: numba evaluates a power by repeated
  squaring where CPython calls ``pow``, and the last bit differs);
- calls to other kernels only; no objects, dicts, sets, strings, ``None``,
  generators, ``sum()`` or exceptions: a kernel returns a status code, and its
  Python caller raises the project's exception with the message.
"""

import math

#: Every kernel defined so far (the fast engine registers them all with numba).
KERNELS = []


def kernel(fn):
    """Mark ``fn`` as a kernel (module docstring); returns ``fn`` itself."""
    KERNELS.append(fn)
    return fn


@kernel
def ipow(x, n):
    """``x`` to the non-negative integer power ``n``, by ``n - 1`` multiplications in
    order (the same bits compiled or not)."""
    out = 1.0
    for _ in range(n):
        out *= x
    return out


# Veltkamp's splitting constant, 2^27 + 1, of :func:`hypot`.
_SPLIT = 134217729.0


def hypot(x, y):
    """``math.hypot(x, y)``: in Python ``math.hypot`` itself; compiled,
    :func:`cpython_hypot` (numba's own ``math.hypot``, the C library's, differs in the
    last bit for about 0.2 % of pairs). Kernels measure distances with it."""
    return math.hypot(x, y)


#: Functions that are plain Python where Python calls them and another kernel where
#: compiled code does (:mod:`formation_lab.jit` registers the pairs), the two equal
#: bit for bit (tested): ``{function: its compiled form}``.
COMPILED_AS = {}


@kernel
def cpython_hypot(x, y):
    """``math.hypot(x, y)``, bit for bit: the algorithm of the project's CPython 3.11
    (``vector_norm`` in ``Modules/mathmodule.c``; tests/test_kernels_links.py checks
    the equality) in float operations that numba compiles to the same bits. The
    squares are summed exactly in pieces (Veltkamp's split) with their rounding errors
    compensated, then the square root gets one correction step."""
    ax = abs(x)
    ay = abs(y)
    big = 0.0
    if ax > big:
        big = ax
    if ay > big:
        big = ay
    if math.isinf(big):
        return big
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    if big == 0.0:
        return big
    max_e = math.frexp(big)[1]
    csum = 1.0
    frac1 = 0.0
    if max_e < -1023:
        # A subnormal largest: divided by it rather than scaled (as CPython does).
        for v in (ax, ay):
            sq = v / big
            sq = sq * sq
            old = csum
            csum += sq
            frac1 += (old - csum) + sq
        return big * math.sqrt(csum - 1.0 + frac1)
    scale = math.ldexp(1.0, -max_e)
    frac2 = 0.0
    frac3 = 0.0
    for v in (ax, ay):
        x_s = v * scale
        t = x_s * _SPLIT
        hi = t - (t - x_s)
        lo = x_s - hi
        sq = hi * hi
        old = csum
        csum += sq
        frac1 += (old - csum) + sq
        sq = 2.0 * hi * lo
        old = csum
        csum += sq
        frac2 += (old - csum) + sq
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    t = h * _SPLIT
    hi = t - (t - h)
    lo = h - hi
    sq = -hi * hi
    old = csum
    csum += sq
    frac1 += (old - csum) + sq
    sq = -2.0 * hi * lo
    old = csum
    csum += sq
    frac2 += (old - csum) + sq
    sq = -lo * lo
    old = csum
    csum += sq
    frac3 += (old - csum) + sq
    sq = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + sq / (2.0 * h)) / scale


COMPILED_AS[hypot] = cpython_hypot
