"""Compiling kernels (:mod:`formation_loops.kernel`) with numba.

:func:`compiled` gives the numba form of a kernel, or of any function that calls
kernels: every kernel defined so far is registered with numba first
(``numba.extending.register_jitable``), so that a compiled caller compiles the
kernels it calls, while Python callers keep calling the plain functions.
"""

import inspect

from formation_loops.kernel import COMPILED_AS, KERNELS

_registered = set()
_math_installed = []


def _install_math():
    """Give numba ``math.remainder`` (which it lacks; :func:`formation_controller.
    heading.wrap_angle` uses it): a call of the C library's ``remainder``, by its
    symbol, so that the compiled code can be cached. Both are IEEE remainders,
    exact, so compiled and Python agree bit for bit."""
    import ctypes.util
    import math

    from llvmlite import binding, ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic, overload

    binding.load_library_permanently(ctypes.util.find_library('m'))

    @intrinsic
    def c_remainder(typingctx, x, y):
        def codegen(context, builder, signature, args):
            double = ir.DoubleType()
            fn = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(double, [double, double]), 'remainder')
            return builder.call(fn, args)
        return types.float64(types.float64, types.float64), codegen

    @overload(math.remainder)
    def _remainder(x, y):
        def impl(x, y):
            return c_remainder(float(x), float(y))
        return impl
    _math_installed.append(True)


def register_kernels():
    """Register with numba every kernel not registered yet."""
    from numba.extending import overload, register_jitable
    if not _math_installed:
        _install_math()
    for fn in KERNELS:
        if id(fn) not in _registered:
            register_jitable(fn)
            _registered.add(id(fn))
    for fn, impl in COMPILED_AS.items():
        if id(fn) not in _registered:
            overload(fn)(_returning(impl))
            _registered.add(id(fn))


def _returning(impl):
    """An overload's typing function that always gives ``impl`` (numba asks the two to
    have the same parameters)."""
    def typer(*args):
        return impl
    typer.__signature__ = inspect.signature(impl)
    return typer


def compiled(fn, **options):
    """``fn`` compiled in numba's nopython mode (``options`` go to ``numba.njit``)."""
    import numba
    register_kernels()
    return numba.njit(**options)(fn)
